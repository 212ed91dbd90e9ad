#!/usr/bin/env bash
# The push-recovery map (issue 13): builds the stack in release, then runs aerobot-sweep, which
# finds by bisection over lockstep runs of the whole process set the largest hip push survived
# per controller × direction (toward wheel +fx, toward castor −fx) × phase (standing, mid
# stand-up, mid sit-down) × duration (0.1 s, 0.5 s). Writes results/push-sweep/README.md (the
# table in N and N·s, the paper's 300 N marked), sweep.json (every trial), figure.svg/.png.
#
#   launch/push-sweep.sh                 the full map (≤ 327 runs, 2 at a time)
#   launch/push-sweep.sh --quick         the machinery only: one cell, ≤ 3 runs (CI)
#   launch/push-sweep.sh --out DIR       another output folder
#   launch/push-sweep.sh --plant launch/plants/realistic.toml --push-limits margin --out DIR
#                                        the map on another plant (issue 19), with the margins
#   launch/push-sweep.sh --controller tsid:slow --jobs 1 ...   any aerobot-sweep option
#                                        (launch/push-sweep.sh --help lists them)
#
# One progress line per run: cell, force, survived or not, wall time. Exit status 1 if a trial
# could not be run (launcher or report error; named with its log), 2 on a usage error.
set -euo pipefail
cd "$(dirname "$0")/.."

bin="${CARGO_TARGET_DIR:-target}/release"
case "${1:-}" in
  -h|--help)
    sed -n 2,17p "$0"
    if [ -x "$bin/aerobot-sweep" ]; then echo; "$bin/aerobot-sweep" --help; fi
    exit 0 ;;
esac

echo "== building (release)"
cargo build --release --locked --workspace --bins
exec "$bin/aerobot-sweep" --bin-dir "$bin" "$@"
