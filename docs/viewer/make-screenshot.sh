#!/usr/bin/env bash
# The README's 3D screenshot (docs/figures/live-3d.png), from a real viewer: Foxglove Studio 1.48's
# open-source core (@foxglove/studio-base 1.48.0 from npm, MPL-2.0, its prebuilt browser bundle)
# mounted by index.html/main.js, served locally (serve.py, with the HTTP ranges its remote-file
# source needs), opened on a recording with its 3D panel and captured by headless Chromium
# (software WebGL, puppeteer-core: shoot.js).
#
#   docs/viewer/make-screenshot.sh                      records launch/scenarios/to-push.toml first
#                                                       (--realtime: a lockstep recording lacks the
#                                                       push arrow, see the README)
#   docs/viewer/make-screenshot.sh REC.mcap [OUT.png]   an existing recording
#
# Environment: TIME_S (sim time shown, default 2.55: inside the 2.5 s push), CAM
# (distance,phi,thetaOffset,x,y,z; see main.js), CHROMIUM (default /usr/bin/chromium),
# SETTLE_MS (wait after the panel appears, default 20000), AEROBOT_BIN (folder of the built
# binaries, default target/release). Needs node/npm (installs
# node_modules here on first use), python3, chromium (apt-get install chromium).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
rec="${1:-}"
out="${2:-$root/docs/figures/live-3d.png}"
time_s="${TIME_S:-2.55}"
bin="${AEROBOT_BIN:-$root/target/release}"

command -v "${CHROMIUM:-chromium}" >/dev/null || { echo "make-screenshot: no chromium (apt-get install -y chromium)" >&2; exit 1; }
if [ ! -d "$here/node_modules/@foxglove/studio-base/assets" ] || [ ! -d "$here/node_modules/puppeteer-core" ]; then
  (cd "$here" && npm install --no-audit --no-fund)
fi
if [ -z "$rec" ]; then
  tmp="$(mktemp -d)"
  (cd "$root" && "$bin/aerobot-launch" run launch/scenarios/to-push.toml --realtime --out "$tmp" >"$tmp/launch.log" 2>&1) \
    || { cat "$tmp/launch.log" >&2; exit 1; }
  rec="$tmp/to-push/recording.mcap"
fi
[ -f "$rec" ] || { echo "make-screenshot: no recording $rec" >&2; exit 1; }
mkdir -p "$(dirname "$out")"

port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
python3 "$here/serve.py" "$port" "$here" "recording.mcap=$rec" &
server=$!
trap 'kill "$server" 2>/dev/null || true' EXIT
for _ in $(seq 50); do curl -sf -o /dev/null "http://127.0.0.1:$port/index.html" && break; sleep 0.1; done

# The recording's log times are sim time from 0, i.e. 1970-01-01 in Foxglove's clock.
t="$(python3 -c "import sys; ns = round(float(sys.argv[1]) * 1e9); print('1970-01-01T%02d:%02d:%02d.%09dZ' % (ns // 3600000000000, ns // 60000000000 % 60, ns // 1000000000 % 60, ns % 1000000000))" "$time_s")"
url="http://127.0.0.1:$port/index.html?ds=remote-file&ds.url=http://127.0.0.1:$port/recording.mcap&layoutId=aerobot&time=$t"
[ -n "${CAM:-}" ] && url="$url&cam=$CAM"
node "$here/shoot.js" "$url" "$out" 1600 900
