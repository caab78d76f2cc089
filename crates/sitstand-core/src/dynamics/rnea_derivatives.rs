//! Analytic derivatives of the inverse dynamics, `∂τ/∂q` and `∂τ/∂v` of
//! [`rnea_with_fext`](super::rnea_with_fext), after Carpentier & Mansard (2018,
//! "Analytical derivatives of rigid body dynamics algorithms", RSS), written
//! for the planar world-frame RNEA of this crate.
//!
//! Why world frame makes them short: turning joint `j` moves every body of its
//! subtree rigidly about the joint's axis, so the derivative of any world-frame
//! quantity fixed to such a body is the joint's motion subspace acting on it:
//! `∂S_k/∂q_j = S_j × S_k`, `∂(I_k m)/∂q_j = S_j ×* (I_k m) − I_k (S_j × m)`
//! (`j ≼ k`). Summing the kinematic recursions then gives closed forms
//! (`λ(j)` is the body before joint `j`):
//!
//! - `∂v_i/∂q_j = S_j × (v_i − v_λ(j))`, `∂v_i/∂v_j = S_j`;
//! - `∂a_i/∂q_j = S_j × (a_i − a_λ(j)) − (S_j × v_λ(j)) × (v_i − v_λ(j))`
//!   (the Jacobi identity folds the velocity-product terms);
//! - `∂a_i/∂v_j = S_j × v_i − 2 S_j × v_λ(j)`;
//!
//! and the body forces `f_i = I_i (a_i + a_g) + v_i ×* I_i v_i − f_ext` are
//! differentiated term by term, summed over subtrees as RNEA sums them, and
//! projected: `∂τ_i/∂q_j = S_i · ∂F_i/∂q_j + (S_j × S_i) · F_i` for `j ≺ i`.
//! External forces are fixed in world axes at a point of their body (the
//! point moves with `q`, the force does not). Revolute joints only (the
//! shipped human models); a prismatic joint is refused. Tests hold the result
//! equal to dual-number RNEA.

use super::{Data, ExternalForce, point_position};
use crate::model::{JointType, Model};
use crate::spatial::{Force, Motion};

/// `∂τ/∂q` into `dq` and `∂τ/∂v` into `dv` (`nq × nq`, row-major) at the state
/// `data` holds after `rnea_with_fext(q, v, a, fext)` with the same `fext`.
/// `df` is scratch of one force per body. False (nothing written) for a model
/// with a prismatic joint.
pub fn rnea_derivatives(
    model: &Model,
    data: &Data<f64>,
    fext: &[ExternalForce<f64>],
    dq: &mut [f64],
    dv: &mut [f64],
    df: &mut [Force<f64>],
) -> bool {
    if model
        .bodies
        .iter()
        .any(|b| matches!(b.joint, JointType::Prismatic))
    {
        return false;
    }
    let (n, nb) = (model.nq, model.nbodies());
    let ag = Motion::new(0.0, 0.0, model.gravity);
    for j in 0..nb {
        let Some(cj) = model.q_index[j] else {
            continue;
        };
        let sj = data.s[j];
        let (vl, al) = match model.bodies[j].parent {
            Some(p) => (data.v[p], data.a[p]),
            None => (Motion::zero(), Motion::zero()),
        };
        let moved = |i: usize| model.support[i].contains(&j);
        // joint j's angle
        for i in 0..nb {
            df[i] = if moved(i) {
                let (vi, ii) = (data.v[i], data.inertia[i]);
                let dvq = sj.cross_motion(&(vi - vl));
                let daq = sj.cross_motion(&(data.a[i] - al))
                    - sj.cross_motion(&vl).cross_motion(&(vi - vl));
                // the inertia turning with the body
                let turned =
                    |m: &Motion<f64>| sj.cross_force(&ii.apply(m)) - ii.apply(&sj.cross_motion(m));
                turned(&(data.a[i] + ag))
                    + ii.apply(&daq)
                    + dvq.cross_force(&ii.apply(&vi))
                    + vi.cross_force(&(turned(&vi) + ii.apply(&dvq)))
            } else {
                Force::zero()
            };
        }
        for e in fext {
            if moved(e.body) {
                let dp = sj.point_velocity(point_position(data, e.body, e.point));
                let dn = dp[0] * e.force[1] - dp[1] * e.force[0];
                df[e.body] = df[e.body] - Force::new(dn, 0.0, 0.0);
            }
        }
        project(model, data, j, df, Some(&sj), &mut |r, t| {
            dq[r * n + cj] = t
        });
        // joint j's rate
        for i in 0..nb {
            df[i] = if moved(i) {
                let (vi, ii) = (data.v[i], data.inertia[i]);
                let dav = sj.cross_motion(&vi) - sj.cross_motion(&vl) * 2.0;
                ii.apply(&dav) + sj.cross_force(&ii.apply(&vi)) + vi.cross_force(&ii.apply(&sj))
            } else {
                Force::zero()
            };
        }
        project(model, data, j, df, None, &mut |r, t| dv[r * n + cj] = t);
    }
    true
}

/// Sums the body-force derivatives `df` over subtrees (as RNEA sums the
/// forces) and projects them on the joint axes, `put(coordinate, value)`;
/// with `sj`, adds the turning axes' term `(S_j × S_i) · F_i`.
fn project(
    model: &Model,
    data: &Data<f64>,
    j: usize,
    df: &mut [Force<f64>],
    sj: Option<&Motion<f64>>,
    put: &mut dyn FnMut(usize, f64),
) {
    for i in (0..model.nbodies()).rev() {
        if let Some(p) = model.bodies[i].parent {
            let fi = df[i];
            df[p] += fi;
        }
    }
    for i in 0..model.nbodies() {
        let Some(r) = model.q_index[i] else {
            continue;
        };
        let mut t = data.s[i].dot(&df[i]);
        if let Some(sj) = sj
            && i != j
            && model.support[i].contains(&j)
        {
            t += sj.cross_motion(&data.s[i]).dot(&data.f[i]);
        }
        put(r, t);
    }
}
