#!/usr/bin/env bash
# The main job: builds the stack in release and runs the scenarios of launch/scenarios/ with the
# whole process set (physics, estimator, controller, planner, recorder; pushes and motions
# injected by aerobot-disturb and aerobot-ctl), writing each run to results/<scenario>/.
#
#   launch/run.sh                 every scenario, lockstep (deterministic)
#   launch/run.sh hold            one scenario (by name)
#   launch/run.sh --realtime      wall-clock 1 kHz instead
#   launch/run.sh --out DIR       another output folder
set -euo pipefail
cd "$(dirname "$0")/.."

out=results
extra=()
names=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --realtime) extra+=(--realtime); shift ;;
    -h|--help) sed -n 2,10p "$0"; exit 0 ;;
    -*) echo "run.sh: unknown option $1" >&2; exit 2 ;;
    *) names+=("$1"); shift ;;
  esac
done

echo "== building (release)"
cargo build --release --locked --workspace --bins

if [ ${#names[@]} -eq 0 ]; then
  for f in launch/scenarios/*.toml; do names+=("$(basename "$f" .toml)"); done
fi
for name in "${names[@]}"; do
  file="launch/scenarios/$name.toml"
  if [ ! -f "$file" ]; then
    echo "run.sh: no scenario $file (have: $(ls launch/scenarios | sed 's/\.toml//' | tr '\n' ' '))" >&2
    exit 2
  fi
  echo "== scenario $name"
  target/release/aerobot-launch run "$file" --out "$out" "${extra[@]}"
done
echo "== results in $out/"
