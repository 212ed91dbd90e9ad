#!/usr/bin/env bash
# Compares the summary.json of every experiment in BASE_DIR with the one in NEW_DIR: the
# lockstep runs are deterministic, so a pure refactoring must leave them identical.
#
#   launch/compare-summaries.sh BASE_DIR NEW_DIR
#
# Ignored (wall-clock dependent: the controller's measured solve time): solve_time_p50_us,
# solve_time_p99_us, solve_time_max_us. Every other field must be equal, numbers bit for bit.
# Exit status 0: identical; 1: a difference or an experiment missing on one side; 2: usage.
set -euo pipefail
if [ $# -ne 2 ] || [ ! -d "$1" ] || [ ! -d "$2" ]; then
  echo "usage: $0 BASE_DIR NEW_DIR (two results folders of launch/run.sh)" >&2
  exit 2
fi
exec python3 - "$1" "$2" <<'PY'
import json, pathlib, sys

IGNORED = {"solve_time_p50_us", "solve_time_p99_us", "solve_time_max_us"}
base, new = (pathlib.Path(p) for p in sys.argv[1:3])

def names(d):
    return {p.parent.name for p in d.glob("*/summary.json")}

def diff(a, b, path, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in IGNORED:
                continue
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'new' if k in b else 'base'}")
            else:
                diff(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            diff(x, y, f"{path}[{i}]", out)
    elif a != b or type(a) is not type(b):
        out.append(f"{path}: {a!r} -> {b!r}")

failed = False
for name in sorted(names(base) | names(new)):
    if name not in names(base) or name not in names(new):
        print(f"{name}: summary.json only in {'new' if name in names(new) else 'base'}")
        failed = True
        continue
    out = []
    a, b = (json.loads((d / name / "summary.json").read_text()) for d in (base, new))
    diff(a, b, name, out)
    print(f"{name}: {'identical' if not out else f'{len(out)} difference(s)'}")
    for line in out:
        print(f"  {line}")
    failed |= bool(out)
if not names(base):
    print(f"no */summary.json in {base}")
    failed = True
print("summaries identical (ignoring " + ", ".join(sorted(IGNORED)) + ")" if not failed else "summaries DIFFER")
sys.exit(1 if failed else 0)
PY
