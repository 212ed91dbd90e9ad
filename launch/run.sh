#!/usr/bin/env bash
# The main job: builds the stack in release and runs the scenarios of launch/scenarios/ with the
# whole process set (physics, estimator, controller, planner, recorder; pushes and motions
# injected by aerobot-disturb and aerobot-ctl), writing each run to results/<scenario>/, then
# turns each recording into its results (summary.json, timeseries.csv, figure.svg/.png) and
# writes results/README.md, the table over every experiment in the folder.
#
#   launch/run.sh                 every scenario, lockstep (deterministic)
#   launch/run.sh hold            one scenario (by name; several names work too)
#   launch/run.sh --realtime      wall-clock 1 kHz instead
#   launch/run.sh --out DIR       another output folder
#   launch/run.sh --plant NAME    every experiment on the plant launch/plants/NAME.toml (or a
#                                 plant file path) instead of the ideal one; default output
#                                 results/plant-NAME/
#   launch/run.sh --push-limits margin   the push response with margins for a plant that is
#                                 not the model (aerobot-launch run --push-limits; default model)
#   launch/run.sh --plan-start measured  motions from hold plan from the measured q̇, q̈ (before
#                                 2026-12-17) instead of from rest (aerobot-launch run
#                                 --plan-start; default rest)
#
# One progress line per experiment: name, success (both contacts kept, no tip), whether that is
# the outcome the scenario documents (`expect`, default "survives"), hip height change of its
# first motion, wall time. Exit status 1 if any experiment could not be run or reported, or
# showed another outcome than its `expect` (the others still run), 2 on a usage error.
set -euo pipefail
cd "$(dirname "$0")/.."

out=
plant=
extra=()
names=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out)
      [ $# -ge 2 ] || { echo "run.sh: --out needs a folder" >&2; exit 2; }
      out="$2"; shift 2 ;;
    --realtime) extra+=(--realtime); shift ;;
    --plant)
      [ $# -ge 2 ] || { echo "run.sh: --plant needs a plant name or file" >&2; exit 2; }
      plant="$2"; shift 2 ;;
    --push-limits)
      [ $# -ge 2 ] || { echo "run.sh: --push-limits needs model or margin" >&2; exit 2; }
      case "$2" in model|margin) ;; *) echo "run.sh: --push-limits $2: expected model or margin" >&2; exit 2 ;; esac
      extra+=(--push-limits "$2"); shift 2 ;;
    --plan-start)
      [ $# -ge 2 ] || { echo "run.sh: --plan-start needs measured or rest" >&2; exit 2; }
      case "$2" in measured|rest) ;; *) echo "run.sh: --plan-start $2: expected measured or rest" >&2; exit 2 ;; esac
      extra+=(--plan-start "$2"); shift 2 ;;
    -h|--help) sed -n 2,24p "$0"; exit 0 ;;
    -*) echo "run.sh: unknown option $1" >&2; exit 2 ;;
    *) names+=("$1"); shift ;;
  esac
done

if [ -n "$plant" ]; then
  plant_file="$plant"
  [ -f "$plant_file" ] || plant_file="launch/plants/$plant.toml"
  if [ ! -f "$plant_file" ]; then
    echo "run.sh: no plant $plant (have: $(ls launch/plants | sed 's/\.toml//' | tr '\n' ' '))" >&2
    exit 2
  fi
  extra+=(--plant "$plant_file")
  [ -n "$out" ] || out="results/plant-$(basename "$plant_file" .toml)"
fi
[ -n "$out" ] || out=results
if [ ${#names[@]} -eq 0 ]; then
  for f in launch/scenarios/*.toml; do names+=("$(basename "$f" .toml)"); done
fi
for name in "${names[@]}"; do
  if [ ! -f "launch/scenarios/$name.toml" ]; then
    echo "run.sh: no scenario launch/scenarios/$name.toml (have: $(ls launch/scenarios | sed 's/\.toml//' | tr '\n' ' '))" >&2
    exit 2
  fi
done

echo "== building (release)"
cargo build --release --locked --workspace --bins
bin="${CARGO_TARGET_DIR:-target}/release"

mkdir -p "$out"
now() { date +%s%N; }
# `"key":value` of a one-line JSON object (numbers, true/false/null).
field() { sed -n "s/.*\"$2\":\([^,}]*\).*/\1/p" <<<"$1"; }

failed=()
unexpected=()
for name in "${names[@]}"; do
  file="launch/scenarios/$name.toml"
  run_dir="$out/$name"
  log=$(mktemp)
  start=$(now)
  if ! "$bin/aerobot-launch" run "$file" --out "$out" --bin-dir "$bin" ${extra[@]+"${extra[@]}"} >"$log" 2>&1; then
    wall=$(( ($(now) - start) / 1000000 ))
    mkdir -p "$run_dir" && mv "$log" "$run_dir/launch.log"
    printf '%-24s  FAILED TO RUN (launcher exit; see %s)  wall %d.%03d s\n' \
      "$name" "$run_dir/launch.log" $((wall / 1000)) $((wall % 1000))
    failed+=("$name")
    continue
  fi
  mv "$log" "$run_dir/launch.log"
  if ! line=$("$bin/aerobot-record" report "$run_dir/recording.mcap" --out "$run_dir" --name "$name" 2>"$run_dir/report.log"); then
    printf '%-24s  REPORT FAILED: %s\n' "$name" "$(tail -n 1 "$run_dir/report.log")"
    failed+=("$name")
    continue
  fi
  wall=$(( ($(now) - start) / 1000000 ))
  success=$(field "$line" success)
  dh=$(field "$line" height_change_m)
  if [ "$dh" = null ] || [ -z "$dh" ]; then dh="—"; else dh=$(printf '%+.3f m' "$dh"); fi
  # The outcome the scenario documents: `expect = "tips"` for the paper's controllers under a
  # push they were not made for; every other experiment must survive.
  expected=true
  if grep -Eq '^expect *= *"tips"' "$file"; then expected=false; fi
  verdict="as expected"
  if [ "$success" != "$expected" ]; then
    verdict="UNEXPECTED (expected success $expected)"
    unexpected+=("$name")
  fi
  printf '%-26s  success %-5s  %-11s  height change %-9s  wall %d.%03d s\n' \
    "$name" "$success" "$verdict" "$dh" $((wall / 1000)) $((wall % 1000))
done

if ls "$out"/*/summary.json >/dev/null 2>&1; then
  "$bin/aerobot-record" table "$out" >/dev/null
  echo "== results in $out/ (table: $out/README.md)"
  # A plant's folder inside a results folder: that folder's table gets the plant's column.
  parent=$(dirname "$out")
  if [ -n "$plant" ] && [[ "$(basename "$out")" == plant-* ]] && ls "$parent"/*/summary.json >/dev/null 2>&1; then
    "$bin/aerobot-record" table "$parent" >/dev/null
    echo "== $parent/README.md: the plants side by side"
  fi
fi
status=0
if [ ${#failed[@]} -gt 0 ]; then
  echo "run.sh: not run or not reported: ${failed[*]}" >&2
  status=1
fi
if [ ${#unexpected[@]} -gt 0 ]; then
  echo "run.sh: outcome other than the scenario's expect: ${unexpected[*]}" >&2
  status=1
fi
exit $status
