#!/usr/bin/env bash
# Compares two results folders written by launch/run.sh (lockstep, hence deterministic):
# every BASE_DIR/<experiment>/summary.json against NEW_DIR/<experiment>/summary.json, and the
# two README.md tables if both folders have one.
#
#   launch/compare-summaries.sh BASE_DIR NEW_DIR
#
# Ignored, because they are wall-clock measurements and differ from run to run even in
# lockstep: the summaries' `solve_time_p50_us`, `solve_time_p99_us`, `solve_time_max_us` (the
# controller's measured tick time) and the table's "solve time p50 / p99 (µs)" column.
# Everything else must be equal, floats bit for bit (compared as the JSON text's numbers).
#
# Prints one line per difference (experiment, field path, both values) and exits 1 if there is
# any (or an experiment is missing on either side), 0 if all are identical, 2 on a usage error.
set -euo pipefail
if [ $# -ne 2 ] || [ ! -d "$1" ] || [ ! -d "$2" ]; then
  echo "usage: $0 BASE_DIR NEW_DIR (two results folders of launch/run.sh)" >&2
  exit 2
fi
exec python3 - "$1" "$2" <<'EOF'
import json, pathlib, re, sys

WALL_CLOCK = {"solve_time_p50_us", "solve_time_p99_us", "solve_time_max_us"}
TABLE_WALL_CLOCK_COLUMN = "solve time p50 / p99 (µs)"

base, new = (pathlib.Path(a) for a in sys.argv[1:3])
diffs = []

def exps(d):
    return {p.parent.name: p for p in sorted(d.glob("*/summary.json"))}

def compare(path, a, b, exp):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in WALL_CLOCK:
                continue
            if k not in a or k not in b:
                diffs.append(f"{exp}: {path}{k}: only in {'new' if k in b else 'base'}")
                continue
            compare(f"{path}{k}.", a[k], b[k], exp)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            diffs.append(f"{exp}: {path.rstrip('.')}: {len(a)} vs {len(b)} entries")
        for i, (x, y) in enumerate(zip(a, b)):
            compare(f"{path.rstrip('.')}[{i}].", x, y, exp)
    elif type(a) is not type(b) or a != b:
        diffs.append(f"{exp}: {path.rstrip('.')}: {a!r} (base) vs {b!r} (new)")

eb, en = exps(base), exps(new)
if not eb:
    diffs.append(f"no {base}/*/summary.json")
for name in sorted(set(eb) | set(en)):
    if name not in eb or name not in en:
        diffs.append(f"{name}: summary.json only in {'new' if name in en else 'base'}")
        continue
    # Floats parsed as exact decimal text: equal text, equal value.
    load = lambda p: json.loads(p.read_text(), parse_float=str)
    compare("", load(eb[name]), load(en[name]), name)

def table(p):
    lines = p.read_text().splitlines()
    col = None
    out = []
    for line in lines:
        if line.startswith("| experiment |"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)]
            col = cells.index(TABLE_WALL_CLOCK_COLUMN) if TABLE_WALL_CLOCK_COLUMN in cells else None
        if col is not None and line.startswith("| "):
            cells = re.split(r"(?<!\\)\|", line)
            if len(cells) > col and not line.startswith("|---"):
                cells[col] = " * "
            line = "|".join(cells)
        out.append(line)
    return out

tb, tn = base / "README.md", new / "README.md"
if tb.is_file() and tn.is_file():
    a, b = table(tb), table(tn)
    for i in range(max(len(a), len(b))):
        x = a[i] if i < len(a) else "<none>"
        y = b[i] if i < len(b) else "<none>"
        if x != y:
            diffs.append(f"README.md line {i + 1}:\n  base: {x}\n  new:  {y}")

for d in diffs:
    print(d)
n = len(set(eb) & set(en))
if diffs:
    print(f"compare-summaries: {len(diffs)} difference(s) over {n} experiment(s)", file=sys.stderr)
    sys.exit(1)
print(f"compare-summaries: {n} summaries identical (ignoring {', '.join(sorted(WALL_CLOCK))})"
      + ("; README.md tables identical (ignoring the solve time column)" if tb.is_file() and tn.is_file() else ""))
EOF
