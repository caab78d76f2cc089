#!/usr/bin/env bash
# Side by side in one run: Crocoddyl 3.2.1 Box-FDDP (../shared/peers/croc_three_link.py)
# and sitstand's DDP on the identical three-link problem
# (examples/ddp_crocoddyl_three_link.toml), 1 and 2 threads, solve time only
# (min and median over REPS solves; sitstand's from timing.json's solve_seconds).
# Needs the peers' virtual environment (PY, never in CI) and a release build.
#   PY=/work/venv-peers/bin/python bash scripts/bench-crocoddyl.sh
set -euo pipefail
PY=${PY:-/work/venv-peers/bin/python}
BIN=${SITSTAND_BIN:-target/release/sitstand}
REPS=${REPS:-10}
PEERS=${PEERS:-../shared/peers}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for threads in 1 2; do
  OMP_NUM_THREADS=$threads "$PY" "$PEERS/croc_three_link.py" --reps "$REPS" --threads "$threads" > "$out/croc.json"
  for i in $(seq "$REPS"); do
    RAYON_NUM_THREADS=$threads "$BIN" run examples/ddp_crocoddyl_three_link.toml --out "$out/s" --quiet >/dev/null 2>&1 || [ $? -eq 3 ]
    python3 -c "import json;print(json.load(open('$out/s/timing.json'))['solve_seconds'])" >> "$out/s$threads.txt"
    cp "$out/s/summary.json" "$out/summary.json"
  done
  python3 - "$out" "$threads" <<'PY'
import json, statistics, sys
d, threads = sys.argv[1], sys.argv[2]
c = json.load(open(f"{d}/croc.json"))
s = [float(x) for x in open(f"{d}/s{threads}.txt")]
sm = json.load(open(f"{d}/summary.json"))
cmin, cmed = c["solve_time_s"]["min"], c["solve_time_s"]["median"]
print(f"| {threads} | Crocoddyl {c['crocoddyl']} | {c['iterations']} | {c['final_cost']:.5f} | {1e3*cmin:.1f} | {1e3*cmed:.1f} | {1e3*cmin/c['iterations']:.2f} |")
print(f"| {threads} | sitstand | {sm['iterations']} | {sm['objective']:.5f} | {1e3*min(s):.1f} | {1e3*statistics.median(s):.1f} | {1e3*min(s)/sm['iterations']:.2f} |")
print(f"| {threads} | ratio sitstand / Crocoddyl (min) | | | {min(s)/cmin:.2f} | {statistics.median(s)/cmed:.2f} | |")
PY
done
