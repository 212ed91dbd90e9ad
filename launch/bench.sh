#!/usr/bin/env bash
# Latency benchmarks: builds the stack in release and runs aerobot-bench — the transport
# micro-benchmark (iceoryx2 wait strategies vs a Unix-socket baseline vs crossbeam), the full
# 1 kHz loop in several real-time configurations against its floor (the same chain, pure
# compute only), a perf breakdown of where each loop process's CPU goes, and the lockstep
# throughput — then writes the report (report.md, bench.json, latency.svg) under the output folder.
#
#   launch/bench.sh                  everything: transport, 14 loop configurations x 60 s, perf
#                                    profiles, lockstep throughput, a 600 s soak of `default`
#   launch/bench.sh --quick          a short variant that checks the machinery (~20 s after the build)
#   launch/bench.sh --duration S     seconds per loop configuration (default 60)
#   launch/bench.sh --soak S         soak length of the `default` configuration (default 600; 0: none)
#   launch/bench.sh --out DIR        output folder (default results/bench)
#   launch/bench.sh --no-build       use the binaries already in target/release
# Any other option is passed to `aerobot-bench all` (see aerobot-bench all --help), e.g.
#   launch/bench.sh --configs default,split-fifo --samples sensor
#   launch/bench.sh --kernel-trace   (root) read each soak miss against a kernel trace; with
#                                    launch/rt-host.sh apply first, the loop CPU kept for the loop
#   launch/bench.sh --configs floor,default --duration 60 --inject-stall-ms 3
#                                    (root) stall the loop CPU 3 ms about every second: what a
#                                    host stall costs the loop and how fast it recovers
set -euo pipefail
cd "$(dirname "$0")/.."

out=results/bench
quick=0
build=1
duration=
soak=600
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1; shift ;;
    --out) out="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --soak) soak="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n 2,18p "$0"; exit 0 ;;
    *) extra+=("$1"); shift ;;
  esac
done

target="${CARGO_TARGET_DIR:-target}"
bin="$target/release"
if [ "$build" = 1 ]; then
  echo "== building (release)"
  cargo build --release --locked --workspace --bins
fi
for b in aerobot-bench aerobot-launch aerobot-physics aerobot-estimator aerobot-controller aerobot-planner aerobot-record aerobot-ctl aerobot-disturb; do
  if [ ! -x "$bin/$b" ]; then
    echo "bench.sh: $bin/$b is missing (build with cargo build --release --workspace --bins)" >&2
    exit 2
  fi
done

echo "== machine: $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg)"
args=(all --out "$out" --bin-dir "$bin")
if [ "$quick" = 1 ]; then
  args+=(--quick)
  soak=0
else
  args+=(--profile 5)
fi
if [ -n "$duration" ]; then args+=(--duration "$duration"); fi
args+=(--soak "$soak")
"$bin/aerobot-bench" "${args[@]}" "${extra[@]+"${extra[@]}"}"
echo "== report: $out/report.md"
