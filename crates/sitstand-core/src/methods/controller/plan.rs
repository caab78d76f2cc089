//! The reference a closed-loop run tracks: the centre-of-mass path mapped to
//! joint space at every half step.

use crate::error::{Error, Result};
use crate::io::scenario::{OrthosisSpec, ProfileName};
use crate::model::presets::ThreeLinkParams;
use crate::planning::com_space::{ComReference, ComSpaceMap, JointState, Profile};

/// The joint-space reference at every half step, `t = j dt / 2`, so that every RK4
/// stage has its exact reference point; and `z̄` at every step.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The integration step (s).
    pub dt: f64,
    /// Steps from rest to the end of the run.
    pub steps: usize,
    /// The start pose (rad): ankle, knee, hip.
    pub q0: [f64; 3],
    /// The joint-space reference `(q̄, q̄̇, q̄̈)` at `t = j dt / 2`, `j = 0..=2 steps`.
    pub half_steps: Vec<JointState>,
    /// The centre-of-mass space reference `z̄` (the trunk angle, then the CoM's
    /// x and y) at every step.
    pub z: Vec<[f64; 3]>,
}

/// Build the reference. Fails, with the time, where h is singular or unreachable.
pub fn plan(nominal: &ThreeLinkParams, spec: &OrthosisSpec) -> Result<Plan> {
    let model = nominal.model("nominal")?;
    let mut map = ComSpaceMap::new(&model)?;
    let q0 = [spec.q0[0], spec.q0[1], spec.q0[2]];
    let (z0, _, _) = map.to_com_space(&JointState {
        q: q0,
        v: [0.0; 3],
        a: [0.0; 3],
    });
    let reference = ComReference {
        z0,
        zf: [spec.z_final[0], spec.z_final[1], spec.z_final[2]],
        tf: spec.tf,
        profile: match spec.profile {
            ProfileName::Cubic => Profile::Cubic,
            ProfileName::Quintic => Profile::Quintic,
        },
    };
    let duration = spec.duration.unwrap_or(spec.tf);
    let steps = (duration / spec.dt).round() as usize;
    let mut half_steps = Vec::with_capacity(2 * steps + 1);
    let mut zs = Vec::with_capacity(steps + 1);
    for j in 0..=2 * steps {
        let t = j as f64 * spec.dt / 2.0;
        let (z, zd, zdd) = reference.at(t);
        let s = map.to_joint_space(z, zd, zdd).map_err(|e| {
            Error::Singular(format!(
                "the reference cannot be mapped to joint angles at t = {t:.4} s: {}",
                e.to_string().trim_start_matches("singular: ")
            ))
        })?;
        if j == 0 {
            let off = (0..3).map(|i| (s.q[i] - q0[i]).abs()).fold(0.0, f64::max);
            if off > 1e-6 {
                return Err(Error::Singular(format!(
                    "q0 lies on the hip-extended branch of h (h(z(0)) differs from q0 by {off:.3e} rad); the planner follows the hip-flexed branch"
                )));
            }
        }
        if j % 2 == 0 {
            zs.push(z);
        }
        half_steps.push(s);
    }
    Ok(Plan {
        dt: spec.dt,
        steps,
        q0,
        half_steps,
        z: zs,
    })
}
