#!/usr/bin/env bash
# A soak that loses nothing (issue 17): the real process set in realtime for 10 minutes,
# stand/sit cycles (TO), a 100 N hip push every 5 s from a live injector, the recorder on.
# Every process's VmRSS (/proc/<pid>/status) and open descriptors (/proc/<pid>/fd) are sampled
# once a second; afterwards the recording is read back. It passes when every topic's seq is
# contiguous, the recorder dropped nothing, every process's RSS grew by at most 1 MB after the
# warm-up (a quarter of the run, 10-60 s) and its descriptors are back at their warm-up count.
#
#   launch/soak.sh                 600 s (about 11 min with the build and the start)
#   launch/soak.sh --quick         40 s: the same checks, as CI runs them
#                                  (cargo test --release -p aerobot-tests --test soak)
#   launch/soak.sh --seconds N     N s
#   launch/soak.sh --out DIR       the run and the report in DIR (default results/soak)
#
# Writes DIR/soak.md and DIR/soak.json (per process: RSS and fds at the warm-up, at the end,
# the maximum; per topic: samples and seq gaps), DIR/soak/ (the run: recording, logs) and
# DIR/launch.log. Exit status 0 when every check passed, 1 otherwise, 2 on a usage error.
# The logic is the Rust test tests/tests/soak.rs; this script builds and runs it.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=600
out=results/soak
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) seconds=40 ;;
    --seconds) seconds="${2:?--seconds needs a value}"; shift ;;
    --out) out="${2:?--out needs a folder}"; shift ;;
    -h|--help) sed -n 2,18p "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
case "$seconds" in
  ''|*[!0-9]*) echo "soak.sh: --seconds $seconds: expected a whole number of seconds" >&2; exit 2 ;;
esac
mkdir -p "$out"
out="$(cd "$out" && pwd)"

echo "== building (release)"
cargo build --release --locked --workspace --bins
echo "== soak: ${seconds} s realtime, report in $out/soak.md"
AEROBOT_SOAK_S="$seconds" AEROBOT_SOAK_OUT="$out" \
  cargo test --release --locked -p aerobot-tests --test soak -- --nocapture
