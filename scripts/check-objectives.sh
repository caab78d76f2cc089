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
  # issue 27 (one scene, any method) added these from 87818d5, the commit before
  # the redesign: the chair, the two legs, the co-design, the weak-knee cases of
  # every method and the fits (`fit:` runs `sitstand fit`; its objective is the
  # upper-level cost)
  [chair_rise]=15328.710425195102
  [chair_rise_natural]=10253.211915224443
  [elderly_weak_knee_two_legs]=461.9535149781476
  [elderly_weak_knee_ddp]=465.99693702153286
  [elderly_weak_knee_device]=38051.0802610756
  [elderly_weak_knee_standing3d]=16246.391935189478
  [ddp_custom_cost]=821.1422748749626
  [ddp_crocoddyl_three_link]=68.9141894681264
  [codesign_knee_spring]=103.8549749530087
  [codesign_knee_spring_cohort]=120.88345274049284
  [codesign_handle_robot]=251930.70386302212
  [codesign_device_d]=97421.05414324575
  [sweep_elderly]=288903.53621424787
  [fit:ioc_synthetic]=0.004298993551940382
  [fit:ioc_sts_sb]=0.32492459037918126
)
# the status each run ends with (issue 27: status and objective unchanged)
declare -A want=(
  # issue 28 added checks, not objectives: the direct method's balance (seed
  # 000's optimum rests the ZMP behind the heel: device_d, vertical_lift,
  # device_d_injured_knee) and co-design's person checks (the knee spring
  # raises the hip's peak torque): those five warn now
  [ddp_healthy]=converged
  [ddp_elderly]=converged
  [ddp_maximal_assist_a]=converged_with_warnings
  [ddp_maximal_assist_b]=converged_with_warnings
  [ddp_moderate_assist_a]=converged_with_warnings
  [ddp_moderate_assist_b]=converged_with_warnings
  [ddp_healthy_paper_start]=converged_with_warnings
  [device_d]=converged_with_warnings
  [vertical_lift]=converged_with_warnings
  [device_d_injured_knee]=converged_with_warnings
  [standing3d_intact]=converged_with_warnings
  [standing3d_amputee]=converged_with_warnings
  [chair_rise]=converged
  [chair_rise_natural]=converged
  [elderly_weak_knee_two_legs]=converged
  [elderly_weak_knee_ddp]=converged
  [elderly_weak_knee_device]=converged
  [elderly_weak_knee_standing3d]=converged_with_warnings
  [ddp_custom_cost]=converged
  [ddp_crocoddyl_three_link]=converged_with_warnings
  [codesign_knee_spring]=converged_with_warnings
  [codesign_knee_spring_cohort]=converged_with_warnings
  [codesign_handle_robot]=converged_with_warnings
  [codesign_device_d]=converged
  [sweep_elderly]=converged_with_warnings
  [fit:ioc_synthetic]=converged
  [fit:ioc_sts_sb]=converged
)
names=("$@")
[ ${#names[@]} -eq 0 ] && names=(ddp_healthy ddp_elderly ddp_maximal_assist_a ddp_maximal_assist_b ddp_moderate_assist_a ddp_moderate_assist_b ddp_healthy_paper_start device_d vertical_lift device_d_injured_knee standing3d_intact standing3d_amputee
  chair_rise chair_rise_natural elderly_weak_knee_two_legs elderly_weak_knee_ddp elderly_weak_knee_device elderly_weak_knee_standing3d
  ddp_custom_cost ddp_crocoddyl_three_link codesign_knee_spring codesign_knee_spring_cohort codesign_handle_robot codesign_device_d sweep_elderly
  fit:ioc_synthetic fit:ioc_sts_sb)
# the measured recordings `fit:ioc_sts_sb` is fitted to
data=${SITSTAND_DATA:-../shared/data/sts_sb}
bin=${SITSTAND_BIN:-target/release/sitstand}
out=$(mktemp -d)
bad=0
for n in "${names[@]}"; do
  case $n in
    fit:ioc_sts_sb) "$bin" fit "examples/${n#fit:}.toml" --recorded "$data" --out "$out/$n" >/dev/null 2>&1 ;;
    fit:*) "$bin" fit "examples/${n#fit:}.toml" --out "$out/$n" >/dev/null 2>&1 ;;
    *) "$bin" run "examples/$n.toml" --out "$out/$n" >/dev/null 2>&1 ;;
  esac
  python3 - "$out/$n/summary.json" "$n" "${ref[$n]}" "${want[$n]}" <<'PY' || bad=1
import json, sys
s = json.load(open(sys.argv[1])); r = float(sys.argv[3])
o = s["objective"]; rel = abs(o - r) / abs(r)
ok = rel <= 1e-9 and s["status"] == sys.argv[4]
print(f"{'ok ' if ok else 'BAD'} {sys.argv[2]:28s} {s['status']:24s} {o:.16g}  rel {rel:.1e}")
sys.exit(0 if ok else 1)
PY
done
rm -rf "$out"
exit $bad
