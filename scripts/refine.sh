#!/usr/bin/env bash
# Refinement study of a scene with an exact solution: runs `nlgeo solve SCENE` at each spacing h
# (delta, epsilon follow when the scene writes them in units of h) and prints the errors of
# report.json with their observed orders.
#   bash scripts/refine.sh data/scenes/manufactured_bob.toml 0.08 0.06 0.04 0.03
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: bash scripts/refine.sh SCENE H1 H2 [H3...]   (at least two spacings, coarse first)" >&2
  exit 2
fi
here="$(cd "$(dirname "$0")/.." && pwd)"
nlgeo="${NLGEO:-$here/build/apps/nlgeo}"
scene="$1"; shift
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
reports=()
for h in "$@"; do
  "$nlgeo" solve "$scene" --set "discretization.h=$h" --out "$work/h$h" --quiet
  reports+=("$work/h$h/report.json")
done
python3 - "${reports[@]}" <<'PY'
import json, math, sys
rows = []
for path in sys.argv[1:]:
    r = json.load(open(path))
    e = r["errors"]
    rows.append((r["parameters"]["discretization"]["h"], r["points"], e["l1"], e["l2"], e["linf"], r["seconds"]))
print(f"{'h':>8} {'points':>9} {'L1':>10} {'L2':>10} {'Linf':>10} {'order L2':>9} {'seconds':>8}")
for i, (h, n, l1, l2, li, s) in enumerate(rows):
    order = "" if i == 0 else f"{math.log(rows[i-1][3] / l2) / math.log(rows[i-1][0] / h):9.2f}"
    print(f"{h:8.4g} {n:9d} {l1:10.3e} {l2:10.3e} {li:10.3e} {order:>9} {s:8.1f}")
PY
