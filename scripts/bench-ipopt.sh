#!/usr/bin/env bash
# Side by side in one run: IPOPT (CasADi, ../shared/peers/ipopt_device.py, on the exact
# rebuild of sitstand's problem, the knee reaction bounded on the grid as sitstand does)
# and sitstand's SQP on seed 000's device problems. sitstand: whole shipped run on 1 and
# 2 threads (timing.json's solve_seconds, min over REPS) and per start (1 thread: whole
# run / starts); IPOPT: median per start over its 4 sitstand-like and 4 random starts.
# Needs the peers' virtual environment (PY, never in CI) and a release build.
#   PY=/work/venv-peers/bin/python bash scripts/bench-ipopt.sh
set -euo pipefail
PY=${PY:-/work/venv-peers/bin/python}
BIN=${SITSTAND_BIN:-target/release/sitstand}
REPS=${REPS:-5}
PEERS=${PEERS:-../shared/peers}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| problem | sitstand best | IPOPT best | sitstand starts | sitstand whole run, 1 / 2 threads | sitstand per start (1 thread) | IPOPT per start (median) | ratio per start |"
echo "|---|---|---|---|---|---|---|---|"
for n in device_d vertical_lift device_d_injured_knee; do
  for threads in 1 2; do
    : > "$out/$n-$threads.txt"
    for i in $(seq "$REPS"); do
      RAYON_NUM_THREADS=$threads "$BIN" run "examples/$n.toml" --out "$out/$n" --quiet >/dev/null 2>&1 || [ $? -eq 3 ]
      python3 -c "import json;print(json.load(open('$out/$n/timing.json'))['solve_seconds'])" >> "$out/$n-$threads.txt"
    done
  done
  "$PY" "$PEERS/ipopt_device.py" "examples/$n.toml" "$out/$n" --multistart 4 --reps 3 --knee-mode grid > "$out/$n-ipopt.txt"
  python3 - "$out" "$n" <<'PY'
import json, sys
d, n = sys.argv[1], sys.argv[2]
s1 = min(float(x) for x in open(f"{d}/{n}-1.txt"))
s2 = min(float(x) for x in open(f"{d}/{n}-2.txt"))
sm = json.load(open(f"{d}/{n}/summary.json"))
starts = len(sm["metrics"]["starts_iterations"])
ip = json.loads(open(f"{d}/{n}-ipopt.txt").read().strip().splitlines()[-1])
per = s1 / starts
print(f"| {n} | {sm['objective']:.7e} | {ip['best_f']:.7e} | {starts} | {1e3*s1:.0f} / {1e3*s2:.0f} ms | {1e3*per:.1f} ms | {1e3*ip['median_start_s']:.0f} ms | {ip['median_start_s']/per:.1f}× |")
PY
done
