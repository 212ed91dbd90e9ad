#!/usr/bin/env bash
# Monte-Carlo over seeded plants around launch/plants/realistic.toml (issue 19): per controller,
# the fraction of stand/sit cycles completed (both contacts kept, no tip, both heights reached)
# and the distribution
# of the smallest ZMP margin to the support's ends.
#
#   launch/mc.sh                  50 plants × the three controllers' stand/sit experiments
#   launch/mc.sh --quick          1 plant × the same three experiments (the test suite's smoke run)
#   launch/mc.sh --plants N       N plants; --seed S the first plant's seed (default 1)
#   launch/mc.sh --out DIR        output folder (default results/mc)
#   launch/mc.sh --bin-dir DIR    the binaries (default $CARGO_TARGET_DIR/release or target/release)
#   launch/mc.sh --plan-start M   the controllers' plan start state, rest (default) or measured
#                                 (aerobot-launch run --plan-start)
#   launch/mc.sh --jobs N         N runs at a time (default: the number of CPUs, nproc; a
#                                 lockstep run uses about one core). The runs are independent
#                                 (each launcher its own iceoryx2 prefix) and lockstep, so the
#                                 results do not depend on N, except where the TO planner's SQP
#                                 outlasts the controller's 30 s plan timeout on a loaded machine
#                                 (the run then fails to run, and is counted as not run)
#
# Plant i: every link's mass × U(0.9, 1.1), its COM moved by U(−2, 2) cm in x and z, the
# realistic plant's actuators and sensors with sensor seed i (its shank IMU with a pitch bias of
# U(−10, 10) mrad and a gyro bias of U(−5, 5) mrad/s), μ = 0.6; drawn by Python's
# random.Random(i) (reproducible). Writes DIR/plants/plant-<i>.toml, DIR/<i>/<experiment>/ and
# DIR/README.md. Exit 1 if a run could not be run or reported, 2 on a usage error. Assumes the
# binaries are built (launch/run.sh or cargo build --release --bins).
set -euo pipefail
cd "$(dirname "$0")/.."

plants=50
seed=1
out=results/mc
bin=
jobs=
plan_start=rest
scenarios=(to tsid-slow improved-slow)
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) plants=1; shift ;;
    --bin-dir) [ $# -ge 2 ] || { echo "mc.sh: --bin-dir needs a folder" >&2; exit 2; }
      bin="$2"; shift 2 ;;
    --plants) [ $# -ge 2 ] || { echo "mc.sh: --plants needs a number" >&2; exit 2; }
      plants="$2"; shift 2 ;;
    --seed) [ $# -ge 2 ] || { echo "mc.sh: --seed needs a number" >&2; exit 2; }
      seed="$2"; shift 2 ;;
    --out) [ $# -ge 2 ] || { echo "mc.sh: --out needs a folder" >&2; exit 2; }
      out="$2"; shift 2 ;;
    --plan-start) [ $# -ge 2 ] || { echo "mc.sh: --plan-start needs measured or rest" >&2; exit 2; }
      case "$2" in measured|rest) ;; *) echo "mc.sh: --plan-start $2: expected measured or rest" >&2; exit 2 ;; esac
      plan_start="$2"; shift 2 ;;
    --jobs) [ $# -ge 2 ] || { echo "mc.sh: --jobs needs a number" >&2; exit 2; }
      jobs="$2"; shift 2 ;;
    -h|--help) sed -n 2,26p "$0"; exit 0 ;;
    *) echo "mc.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ "$plants" =~ ^[1-9][0-9]*$ ]] || { echo "mc.sh: --plants $plants: expected a count >= 1" >&2; exit 2; }
[[ "$seed" =~ ^[0-9]+$ ]] || { echo "mc.sh: --seed $seed: expected a number >= 0" >&2; exit 2; }
[ -n "$jobs" ] || jobs=$(nproc 2>/dev/null || echo 1)
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "mc.sh: --jobs $jobs: expected a count >= 1" >&2; exit 2; }
[ -n "$bin" ] || bin="${CARGO_TARGET_DIR:-target}/release"
for b in aerobot-launch aerobot-record; do
  [ -x "$bin/$b" ] || { echo "mc.sh: $bin/$b missing: build first (cargo build --release --locked --bins)" >&2; exit 1; }
done
mkdir -p "$out/plants"

# The plants.
python3 - "$out/plants" "$seed" "$plants" <<'PY'
import random, sys, pathlib
folder, first, n = pathlib.Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
links = ["shank", "drive_wheel", "stabiliser", "castor", "thigh", "torso", "head", "left_arm", "right_arm"]
for i in range(first, first + n):
    r = random.Random(i)
    lines = [f'name = "mc-{i}"', "ground_mu = 0.6", ""]
    for link in links:
        lines += [f"[links.{link}]", f"mass_scale = {r.uniform(0.9, 1.1):.4f}",
                  f"com_offset = [{r.uniform(-0.02, 0.02):.4f}, {r.uniform(-0.02, 0.02):.4f}]", ""]
    lines += ["[actuators]", "delay_ticks = 1", "bandwidth_hz = 200.0", "",
              "[sensors]", f"seed = {i}", "delay_ticks = 1", "counts_per_rev = 16384",
              "q_noise = 1e-4", "v_noise = 5e-3", "",
              "[sensors.imu]", "pitch_noise = 1e-3", "rate_noise = 3e-3",
              f"pitch_bias = {r.uniform(-0.01, 0.01):.4f}", f"rate_bias = {r.uniform(-0.005, 0.005):.4f}", ""]
    (folder / f"plant-{i}.toml").write_text("\n".join(lines))
PY

# One run: plant $1, experiment $2; prints one line; status 1 if it could not be run or reported.
one_run() {
  local i=$1 s=$2 line run="$out/$1/$2"
  if ! "$bin/aerobot-launch" run "launch/scenarios/$s.toml" --plant "$out/plants/plant-$i.toml" \
      --out "$out/$i" --bin-dir "$bin" --plan-start "$plan_start" >"$out/$i/$s.launch.log" 2>&1; then
    echo "plant $i $s: FAILED TO RUN (see $out/$i/$s.launch.log)"
    return 1
  fi
  if ! line=$("$bin/aerobot-record" report "$run/recording.mcap" --out "$run" --name "$s" 2>"$run/report.log"); then
    echo "plant $i $s: REPORT FAILED"
    return 1
  fi
  # The true ZMP margin: the centre of pressure of the measured contact forces (the plant's),
  # for two point contacts L·min(F_wheel, F_castor)/(F_wheel + F_castor) from the nearer end
  # of the support of length L (the estimate's ZMP, which the summary's margin uses, carries the
  # differentiated, noisy accelerations: 40-100 mm RMS error on the realistic plant).
  python3 - "$run/timeseries.csv" >"$run/true_margin.json" <<'PY'
import csv, json, sys
m = None
for r in csv.DictReader(open(sys.argv[1])):
    fw, fc = float(r["wheel_fz_n"]), float(r["castor_fz_n"])
    length = float(r["support_max_m"]) - float(r["support_min_m"])
    if fw + fc <= 0:
        continue  # before the first physics step: no contact force yet
    margin = length * min(fw, fc) / (fw + fc)
    if m is None or margin < m:
        m = margin
print(json.dumps({"min_true_zmp_margin_m": m}))
PY
  # Only the summary is kept: the recordings of 150 runs would fill the disk.
  rm -f "$run/recording.mcap" "$run/timeseries.csv"
  echo "plant $i $s: $(sed -n 's/.*"success":\([a-z]*\).*/success \1/p' <<<"$line")"
}

# The runs, `jobs` at a time; each writes its line and its status to files read in order after.
status_dir="$out/.status"
rm -rf "$status_dir"
mkdir -p "$status_dir"
start=$(date +%s)
for ((i = seed; i < seed + plants; i++)); do
  for s in "${scenarios[@]}"; do
    mkdir -p "$out/$i"
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do
      wait -n || true
    done
    ( if one_run "$i" "$s" >"$status_dir/$i.$s.line" 2>&1; then echo 0; else echo 1; fi \
        >"$status_dir/$i.$s.rc"; cat "$status_dir/$i.$s.line" ) &
  done
done
wait
failed=0
for ((i = seed; i < seed + plants; i++)); do
  for s in "${scenarios[@]}"; do
    [ "$(cat "$status_dir/$i.$s.rc" 2>/dev/null)" = 0 ] || failed=1
  done
done
rm -rf "$status_dir"
echo "mc.sh: $((plants * ${#scenarios[@]})) runs, $jobs at a time, in $(( $(date +%s) - start )) s"

python3 - "$out" "$seed" "$plants" "$plan_start" "${scenarios[@]}" <<'PY'
import json, sys, pathlib, statistics
out, first, n, plan_start, scenarios = (pathlib.Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]),
                                        sys.argv[4], sys.argv[5:])
rows = ["| experiment | cycles completed | contacts kept, no tip | min true ZMP margin (mm): min / 10 % / median | min castor force (N): min / median |",
        "|---|---:|---:|---:|---:|"]
for s in scenarios:
    done, kept, margins, castor, ran = 0, 0, [], [], 0
    for i in range(first, first + n):
        f = out / str(i) / s / "summary.json"
        if not f.is_file():
            continue
        d = json.loads(f.read_text())
        ran += 1
        # A completed cycle: both contacts kept, no tip, and every motion (stand, sit) reached
        # its target height within the analysis' reach tolerance.
        tol = d["reach_tolerance_m"]
        reached = bool(d["motions"]) and all(
            m.get("target_error_m") is not None and abs(m["target_error_m"]) <= tol
            and m.get("time_to_height_s") is not None for m in d["motions"])
        done += 1 if d["success"] and reached else 0
        kept += 1 if d["success"] else 0
        margins.append(json.loads((out / str(i) / s / "true_margin.json").read_text())["min_true_zmp_margin_m"] * 1e3)
        castor.append(d["min_castor_normal_force_n"]["value"])
    if not ran:
        rows.append(f"| {s} | 0/0 | — | — | — |")
        continue
    margins.sort()
    p10 = margins[int(0.1 * (len(margins) - 1))]
    rows.append(f"| {s} | {done}/{ran} ({100 * done / ran:.0f} %) | {kept}/{ran} | {margins[0]:.1f} / {p10:.1f} / "
                f"{statistics.median(margins):.1f} | {min(castor):.1f} / {statistics.median(castor):.1f} |")
text = ("# Monte-Carlo over seeded plants\n\n"
        f"Generated by `launch/mc.sh`: plants {first}..{first + n - 1} (`plants/`), each link's mass "
        "× U(0.9, 1.1) and COM ± 2 cm, the realistic plant's actuators and sensors; the plans "
        f"start from the `{plan_start}` state (`--plan-start`). A cycle is "
        "completed when the run keeps both contacts, does not tip and reaches both target heights. "
        "The ZMP margin is the true one (the centre of pressure of the plant's contact forces) to "
        "the nearer end of the support, the smallest of each run.\n\n" + "\n".join(rows) + "\n")
(out / "README.md").write_text(text)
print(text)
PY
exit $failed
