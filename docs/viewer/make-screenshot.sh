#!/usr/bin/env bash
# The README's 3D screenshots, from a real viewer: Foxglove Studio 1.48's open-source core
# (@foxglove/studio-base 1.48.0 from npm, MPL-2.0, its prebuilt browser bundle) mounted by
# index.html/main.js, served locally (serve.py, with the HTTP ranges its remote-file source
# needs), captured by headless Chromium (software WebGL) through puppeteer-core.
#
#   docs/viewer/make-screenshot.sh --live [OUT.png]      live: a realtime run of SCENARIO served
#       with --live, Studio connected to it through relay.js (Studio 1.48 speaks the subprotocol
#       foxglove.websocket.v1, the SDK 0.30 server only foxglove.sdk.v1); of the screenshots taken
#       while the run goes, the one with most of the robot and the push arrow (shoot-live.js).
#       Default OUT docs/figures/live-3d.png.
#   docs/viewer/make-screenshot.sh [REC.mcap [OUT.png]]  a recording opened by URL, at TIME_S
#       (shoot.js); without REC it records to-push --realtime first (a lockstep recording lacks
#       the push arrow, see the README). Default OUT docs/figures/recording-3d.png.
#
# Environment: SCENARIO (live, default to-push), LIVE_RATE_HZ (live, default 10: software WebGL
# on a busy machine keeps up with less than the server's default 50), LIVE_DELAY (live: s after
# the launch when the captures start, default 3), LIVE_SECONDS (live: capture limit, default 14),
# TIME_S (recording, default 2.55: inside the push), CAM (distance,phi,thetaOffset,x,y,z; see
# main.js), CHROMIUM (default /usr/bin/chromium), SETTLE_MS (recording: wait after the panel
# appears, default 20000), AEROBOT_BIN (folder of the built binaries, default target/release).
# Needs node/npm (installs node_modules here on first use), python3, curl, chromium
# (apt-get install chromium).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${AEROBOT_BIN:-$root/target/release}"
mode=recording
if [ "${1:-}" = "--live" ]; then mode=live; shift; fi

command -v "${CHROMIUM:-chromium}" >/dev/null || { echo "make-screenshot: no chromium (apt-get install -y chromium)" >&2; exit 1; }
if [ ! -d "$here/node_modules/@foxglove/studio-base/assets" ] || [ ! -d "$here/node_modules/puppeteer-core" ] || [ ! -d "$here/node_modules/ws" ]; then
  (cd "$here" && npm install --no-audit --no-fund)
fi
tmp="$(mktemp -d)"
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done' EXIT
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
serve() {  # serve.py on a free port ($port), with extra NAME=FILE arguments
  port="$(free_port)"
  python3 "$here/serve.py" "$port" "$here" "$@" &
  pids+=($!)
  for _ in $(seq 50); do curl -sf -o /dev/null "http://127.0.0.1:$port/index.html" && return; sleep 0.1; done
  echo "make-screenshot: the page server did not start" >&2; exit 1
}
cam=""
[ -n "${CAM:-}" ] && cam="&cam=$CAM"

if [ "$mode" = live ]; then
  out="${1:-$root/docs/figures/live-3d.png}"
  scenario="${SCENARIO:-to-push}"
  mkdir -p "$(dirname "$out")"
  serve
  relay_port="$(free_port)"
  live_port="$(free_port)"
  node "$here/relay.js" "$relay_port" "ws://127.0.0.1:$live_port" &
  pids+=($!)
  # The browser yields to the realtime stack.
  nice -n 10 node "$here/shoot-live.js" "http://127.0.0.1:$port/index.html?ds=foxglove-websocket&ds.url=ws://127.0.0.1:$relay_port&layoutId=aerobot$cam" \
    "$out" "$tmp/ready" "${LIVE_SECONDS:-14}" &
  shooter=$!
  for _ in $(seq 2400); do [ -f "$tmp/ready" ] && break; kill -0 "$shooter" 2>/dev/null || break; sleep 0.1; done
  [ -f "$tmp/ready" ] || { echo "make-screenshot: the viewer did not come up" >&2; exit 1; }
  sleep 1
  (cd "$root" && "$bin/aerobot-launch" run "launch/scenarios/$scenario.toml" --realtime --live "127.0.0.1:$live_port" \
    --live-rate-hz "${LIVE_RATE_HZ:-10}" --out "$tmp") >"$tmp/launch.log" 2>&1 &
  run=$!
  sleep "${LIVE_DELAY:-3}"
  touch "$tmp/ready.go"
  while kill -0 "$run" 2>/dev/null; do
    grep -q "physics: finished" "$tmp/launch.log" && touch "$tmp/ready.stop"
    sleep 0.1
  done
  touch "$tmp/ready.stop"
  wait "$run" || { cat "$tmp/launch.log" >&2; exit 1; }
  grep -o '"overruns":[0-9]*\|"missed_commands":[0-9]*' "$tmp/launch.log" | tr '\n' ' ' >&2; echo "(the run, beside the browser)" >&2
  wait "$shooter"
  exit
fi

rec="${1:-}"
out="${2:-$root/docs/figures/recording-3d.png}"
time_s="${TIME_S:-2.55}"
if [ -z "$rec" ]; then
  (cd "$root" && "$bin/aerobot-launch" run launch/scenarios/to-push.toml --realtime --out "$tmp") >"$tmp/launch.log" 2>&1 \
    || { cat "$tmp/launch.log" >&2; exit 1; }
  rec="$tmp/to-push/recording.mcap"
fi
[ -f "$rec" ] || { echo "make-screenshot: no recording $rec" >&2; exit 1; }
mkdir -p "$(dirname "$out")"
serve "recording.mcap=$rec"
# The recording's log times are sim time from 0, i.e. 1970-01-01 in Foxglove's clock.
t="$(python3 -c "import sys; ns = round(float(sys.argv[1]) * 1e9); print('1970-01-01T%02d:%02d:%02d.%09dZ' % (ns // 3600000000000, ns // 60000000000 % 60, ns // 1000000000 % 60, ns % 1000000000))" "$time_s")"
node "$here/shoot.js" "http://127.0.0.1:$port/index.html?ds=remote-file&ds.url=http://127.0.0.1:$port/recording.mcap&layoutId=aerobot&time=$t$cam" "$out" 1600 900
