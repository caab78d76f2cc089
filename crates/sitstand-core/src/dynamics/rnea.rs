//! Recursive Newton-Euler inverse dynamics (Luh, Walker & Paul 1980; Featherstone
//! 2008, table 5.1) in the world frame.

use super::{Data, ExternalForce, crba, kinematics::update_kinematics, linalg};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Motion};

/// Joint forces `τ = M(q) a + C(q, v) v + g(q)` with no external force.
pub fn rnea<'d, T: Scalar>(
    model: &Model,
    data: &'d mut Data<T>,
    q: &[T],
    v: &[T],
    a: &[T],
) -> &'d [T] {
    rnea_with_fext(model, data, q, v, a, &[])
}

/// Joint forces with external forces: `τ = M a + C v + g − Σ Jᵢᵀ fᵢ`.
/// After it, `data.f[i]` holds the wrench body `i` receives through its joint.
pub fn rnea_with_fext<'d, T: Scalar>(
    model: &Model,
    data: &'d mut Data<T>,
    q: &[T],
    v: &[T],
    a: &[T],
    fext: &[ExternalForce<T>],
) -> &'d [T] {
    update_kinematics(model, data, q, v, a);
    // Gravity as a fictitious upward acceleration of the base, uniform in the world frame.
    let ag = Motion::new(T::zero(), T::zero(), T::c(model.gravity));
    for i in 0..model.nbodies() {
        let inertia = data.inertia[i];
        let vi = data.v[i];
        data.f[i] = inertia.apply(&(data.a[i] + ag)) + vi.cross_force(&inertia.apply(&vi));
    }
    for e in fext {
        let p = super::point_position(data, e.body, e.point);
        data.f[e.body] = data.f[e.body] - Force::at_point(p, e.force, e.moment);
    }
    for i in (0..model.nbodies()).rev() {
        if let Some(k) = model.q_index[i] {
            data.tau[k] = data.s[i].dot(&data.f[i]);
        }
        if let Some(p) = model.bodies[i].parent {
            let fi = data.f[i];
            data.f[p] += fi;
        }
    }
    &data.tau
}

/// Bias forces `C(q, v) v + g(q)` (RNEA with zero acceleration).
pub fn bias_forces<'d, T: Scalar>(
    model: &Model,
    data: &'d mut Data<T>,
    q: &[T],
    v: &[T],
) -> &'d [T] {
    let zero = std::mem::take(&mut data.zero_qdd);
    rnea(model, data, q, v, &zero);
    data.zero_qdd = zero;
    &data.tau
}

/// Gravity torques `g(q)` (RNEA at rest).
pub fn gravity_torques<'d, T: Scalar>(model: &Model, data: &'d mut Data<T>, q: &[T]) -> &'d [T] {
    let zero = std::mem::take(&mut data.zero_qdd);
    rnea(model, data, q, &zero, &zero);
    data.zero_qdd = zero;
    &data.tau
}

/// Forward dynamics `q̈ = M⁻¹ (τ + Σ Jᵀ f − C v − g)`, by RNEA bias and CRBA with Cholesky.
pub fn forward_dynamics<'d, T: Scalar>(
    model: &Model,
    data: &'d mut Data<T>,
    q: &[T],
    v: &[T],
    tau: &[T],
    fext: &[ExternalForce<T>],
) -> Result<&'d [T]> {
    let zero = std::mem::take(&mut data.zero_qdd);
    rnea_with_fext(model, data, q, v, &zero, fext);
    data.zero_qdd = zero;
    for k in 0..model.nq {
        data.qdd[k] = tau[k] - data.tau[k];
    }
    crba::crba_from_kinematics(model, data);
    let n = model.nq;
    data.chol.copy_from_slice(&data.m);
    if !linalg::cholesky_in_place(&mut data.chol, n) {
        return Err(Error::Singular(
            "mass matrix is not positive definite (a massless chain?)".into(),
        ));
    }
    linalg::cholesky_solve(&data.chol, n, &mut data.qdd);
    Ok(&data.qdd)
}

/// The wrench a body receives from its parent (or the world) through its joint,
/// with the moment taken about the joint centre. World axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointWrench<T> {
    /// Force along world x (N).
    pub fx: T,
    /// Force along world y (N).
    pub fy: T,
    /// Moment about the joint centre (for a revolute joint: the joint torque).
    pub moment: T,
}

/// Joint reaction of `body` after `rnea_with_fext` (include constraint forces as
/// external forces to get the constrained reactions).
pub fn joint_wrench<T: Scalar>(model: &Model, data: &Data<T>, body: usize) -> JointWrench<T> {
    let b = &model.bodies[body];
    let parent = match b.parent {
        Some(p) => data.pose[p],
        None => crate::spatial::Pose::identity(),
    };
    let o = parent.apply([T::c(b.placement.x), T::c(b.placement.y)]);
    let f = data.f[body];
    JointWrench {
        fx: f.fx,
        fy: f.fy,
        moment: f.moment_about(o),
    }
}
