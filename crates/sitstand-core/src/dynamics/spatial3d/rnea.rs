//! Recursive Newton-Euler inverse dynamics in 3D (Featherstone 2008, table 5.1,
//! in the fixed world frame), bias forces and forward dynamics.

use super::algebra::{Spatial, add, cross, lift_v, mat_vec, scale};
use super::kinematics::{forward_kinematics, momentum};
use super::{Data3, Model3, Wrench3, crba};
use crate::dynamics::linalg;
use crate::error::{Error, Result};
use crate::scalar::Scalar;

/// Joint forces `τ = M(q) a + C(q, v) v + g(q)` with no external force.
pub fn rnea<'d, T: Scalar>(
    model: &Model3,
    data: &'d mut Data3<T>,
    q: &[T],
    v: &[T],
    a: &[T],
) -> &'d [T] {
    rnea_with_fext(model, data, q, v, a, &[])
}

/// Joint forces with external wrenches: `τ = M a + C v + g − Σ Jᵢᵀ fᵢ`. After it,
/// `data.f[i]` holds the wrench body `i` receives through its joint and
/// [`base_wrench`] the one the world applies to the roots.
pub fn rnea_with_fext<'d, T: Scalar>(
    model: &Model3,
    data: &'d mut Data3<T>,
    q: &[T],
    v: &[T],
    a: &[T],
    fext: &[Wrench3<T>],
) -> &'d [T] {
    forward_kinematics(model, data, q);
    // gravity as a fictitious upward acceleration of the base, uniform in the world frame
    let g = lift_v::<T>(&model.gravity);
    let a0 = Spatial {
        top: [T::c(0.0); 3],
        bottom: scale(&g, T::c(-1.0)),
    };
    for i in 0..model.bodies.len() {
        let (vp, ap) = match model.bodies[i].parent {
            Some(p) => (data.v[p], data.a[p]),
            None => (Spatial::zero(), a0),
        };
        let (vi, ai) = match model.q_index[i] {
            Some(k) => {
                let sv = data.s[i].scale(v[k]);
                let vi = vp.add(&sv);
                (
                    vi,
                    ap.add(&data.s[i].scale(a[k])).add(&vi.cross_motion(&sv)),
                )
            }
            None => (vp, ap),
        };
        data.v[i] = vi;
        data.a[i] = ai;
        let h = momentum(model, data, i, &vi);
        data.f[i] = momentum(model, data, i, &ai).add(&vi.cross_force(&h));
    }
    for w in fext {
        let b = w.body;
        let p = add(
            &data.origin[b],
            &mat_vec(&data.rotation[b], &lift_v(&w.point)),
        );
        let fe = Spatial {
            top: add(&w.moment, &cross(&p, &w.force)),
            bottom: w.force,
        };
        data.f[b] = data.f[b].add(&fe.scale(T::c(-1.0)));
    }
    for i in (0..model.bodies.len()).rev() {
        if let Some(k) = model.q_index[i] {
            data.tau[k] = data.s[i].pair(&data.f[i]);
        }
        if let Some(p) = model.bodies[i].parent {
            let fi = data.f[i];
            data.f[p] = data.f[p].add(&fi);
        }
    }
    &data.tau
}

/// The wrench the world applies to the roots (world axes, about the origin), after `rnea`.
pub fn base_wrench<T: Scalar>(model: &Model3, data: &Data3<T>) -> Spatial<T> {
    let mut w = Spatial::zero();
    for (i, b) in model.bodies.iter().enumerate() {
        if b.parent.is_none() {
            w = w.add(&data.f[i]);
        }
    }
    w
}

/// Bias forces `C(q, v) v + g(q)` (RNEA with zero acceleration).
pub fn bias_forces<'d, T: Scalar>(
    model: &Model3,
    data: &'d mut Data3<T>,
    q: &[T],
    v: &[T],
) -> &'d [T] {
    let zero = std::mem::take(&mut data.zero_qdd);
    rnea(model, data, q, v, &zero);
    data.zero_qdd = zero;
    &data.tau
}

/// Gravity torques `g(q)` (RNEA at rest).
pub fn gravity_torques<'d, T: Scalar>(model: &Model3, data: &'d mut Data3<T>, q: &[T]) -> &'d [T] {
    let zero = std::mem::take(&mut data.zero_qdd);
    rnea(model, data, q, &zero, &zero);
    data.zero_qdd = zero;
    &data.tau
}

/// Forward dynamics `a = M⁻¹ (τ + Σ Jᵀ f_ext − C v − g)`, by RNEA bias and CRBA
/// with Cholesky (Featherstone 2008, §6.1), into `data.qdd`. No allocation.
pub fn forward_dynamics<'d, T: Scalar>(
    model: &Model3,
    data: &'d mut Data3<T>,
    q: &[T],
    v: &[T],
    tau: &[T],
    fext: &[Wrench3<T>],
) -> Result<&'d [T]> {
    let zero = std::mem::take(&mut data.zero_qdd);
    rnea_with_fext(model, data, q, v, &zero, fext);
    data.zero_qdd = zero;
    for k in 0..model.nq {
        data.qdd[k] = tau[k] - data.tau[k];
    }
    // the poses are those of q already: RNEA ran forward kinematics
    crba::crba_from_kinematics(model, data);
    let n = model.nq;
    data.chol.copy_from_slice(&data.m);
    if !linalg::cholesky_in_place(&mut data.chol, n) {
        return Err(Error::Singular(
            "the 3D mass matrix is not positive definite".into(),
        ));
    }
    linalg::cholesky_solve(&data.chol, n, &mut data.qdd);
    Ok(&data.qdd)
}
