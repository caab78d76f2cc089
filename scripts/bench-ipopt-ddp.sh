#!/usr/bin/env bash
# Side by side in one run: IPOPT (CasADi, ../shared/peers/geravand_exact.py: the exact
# rebuild of sitstand's seed-003 problem, hard limits on, its gravity start) and
# sitstand's DDP + Newton refinement (the shipped run; timing.json's solve_seconds,
# min over REPS, 1 and 2 threads) on the four assisted cases, whose limits are active.
# Needs the peers' virtual environment (PY, never in CI) and a release build.
#   PY=/work/venv-peers/bin/python bash scripts/bench-ipopt-ddp.sh
set -euo pipefail
PY=${PY:-/work/venv-peers/bin/python}
BIN=${SITSTAND_BIN:-target/release/sitstand}
REPS=${REPS:-3}
PEERS=${PEERS:-../shared/peers}
CASES=${CASES:-maximal_assist_a maximal_assist_b moderate_assist_a moderate_assist_b}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| case | sitstand objective (violation) | IPOPT objective | sitstand 1 / 2 threads | of which refinement (1 thread) | IPOPT (1 thread), iterations | IPOPT / sitstand (1 thread) |"
echo "|---|---|---|---|---|---|---|"
for c in $CASES; do
  n="ddp_$c"
  for threads in 1 2; do
    : > "$out/$n-$threads.txt"
    for i in $(seq "$REPS"); do
      RAYON_NUM_THREADS=$threads "$BIN" run "examples/$n.toml" --out "$out/$n-$threads" --quiet >/dev/null 2>&1 || [ $? -eq 3 ]
      python3 -c "import json;print(json.load(open('$out/$n-$threads/timing.json'))['solve_seconds'])" >> "$out/$n-$threads.txt"
    done
  done
  OMP_NUM_THREADS=1 SITSTAND="$BIN" "$PY" "$PEERS/geravand_exact.py" "$c" --json "$out/$c-ipopt.json" > /dev/null
  python3 - "$out" "$n" "$c" <<'PY'
import json, sys
d, n, c = sys.argv[1:4]
s1 = min(float(x) for x in open(f"{d}/{n}-1.txt"))
s2 = min(float(x) for x in open(f"{d}/{n}-2.txt"))
sm = json.load(open(f"{d}/{n}-1/summary.json"))
r = sm["metrics"].get("refinement") or {}
rt = json.load(open(f"{d}/{n}-1/timing.json")).get("refinement_seconds", float("nan"))
ip = json.load(open(f"{d}/{c}-ipopt.json"))["ipopt"]
print(f"| {c} | {sm['objective']:.3f} ({r.get('constraint_violation', float('nan')):.1e}) | {ip['cost']:.3f} | "
      f"{s1:.2f} / {s2:.2f} s | {rt:.2f} s | {ip['wall_s']:.1f} s, {ip['iterations']} | {ip['wall_s']/s1:.1f}× |")
PY
done
