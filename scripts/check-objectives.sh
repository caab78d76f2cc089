#!/usr/bin/env bash
# Runs every shipped optimisation example and compares status and objective with
# the reference values recorded when the problem layer was made composable (issue
# 12): a refactor must keep them to 1e-9 relative. Usage: scripts/check-objectives.sh
# [name ...] (default: all). Needs a release build (cargo build --release).
set -uo pipefail
cd "$(dirname "$0")/.."
declare -A ref=(
  [ddp_healthy]=632.6509820911926
  [ddp_elderly]=247.1390416982908
  # issue 15 added the Newton refinement to a KKT point (solvers/al_newton.rs)
  # where the hard limits were active: before, 557061.6005887272,
  # 700219.5286807948, 254765.48531606162 (violation 5.8e-5 rad) and
  # 532282.5227263 (violation 6.0e-4 rad); IPOPT on the identical problems
  # 557048.505, 698888.04, 254766.316, 532363.19 (the moderate ones rise: their
  # limits now hold to 1e-7 rad)
  [ddp_maximal_assist_a]=557048.5107290823
  [ddp_maximal_assist_b]=698888.0495983409
  [ddp_moderate_assist_a]=254766.326707051
  [ddp_moderate_assist_b]=532363.2012837892
  [ddp_healthy_paper_start]=825.0114424423647
  # issue 15 changed the device SQP (sparse derivatives, active-set QP, structured
  # Hessian, global search) and the knee bound: device_d 97857.89692665052 before
  # (the same optimum, 3e-15 lower now); vertical_lift 100770.06499972755 before
  # (the global search finds the better optimum, knee forward, trunk upright);
  # device_d_injured_knee 100755.93184365863 before, when the bound held only on
  # spline control points (the true reaction reached 374 N): the true reaction
  # bounded at every grid point costs +0.76 %
  [device_d]=97857.89692665025
  [vertical_lift]=99695.56497584053
  [device_d_injured_knee]=101526.02608239285
  [standing3d_intact]=799.6746560007749
  [standing3d_amputee]=19973.10799033643
)
names=("$@")
[ ${#names[@]} -eq 0 ] && names=(ddp_healthy ddp_elderly ddp_maximal_assist_a ddp_maximal_assist_b ddp_moderate_assist_a ddp_moderate_assist_b ddp_healthy_paper_start device_d vertical_lift device_d_injured_knee standing3d_intact standing3d_amputee)
bin=${SITSTAND_BIN:-target/release/sitstand}
out=$(mktemp -d)
bad=0
for n in "${names[@]}"; do
  "$bin" run "examples/$n.toml" --out "$out/$n" >/dev/null 2>&1
  python3 - "$out/$n/summary.json" "$n" "${ref[$n]}" <<'PY' || bad=1
import json, sys
s = json.load(open(sys.argv[1])); r = float(sys.argv[3])
o = s["objective"]; rel = abs(o - r) / abs(r)
ok = rel <= 1e-9
print(f"{'ok ' if ok else 'BAD'} {sys.argv[2]:26s} {s['status']:12s} {o:.16g}  rel {rel:.1e}")
sys.exit(0 if ok else 1)
PY
done
rm -rf "$out"
exit $bad
