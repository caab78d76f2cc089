//! Composite rigid body algorithm for the joint-space mass matrix (Walker & Orin 1982).

use super::{Data, kinematics::forward_kinematics};
use crate::model::Model;
use crate::scalar::Scalar;

/// Fills `data.m` with `M(q)`, assuming `forward_kinematics` already ran for `q`.
pub fn crba_from_kinematics<T: Scalar>(model: &Model, data: &mut Data<T>) {
    let n = model.nq;
    for i in 0..model.nbodies() {
        data.ic[i] = data.inertia[i];
    }
    // composite inertias: in the world frame at the origin they simply add
    for i in (0..model.nbodies()).rev() {
        if let Some(p) = model.bodies[i].parent {
            let ci = data.ic[i];
            data.ic[p] += ci;
        }
    }
    for i in 0..model.nbodies() {
        let Some(ki) = model.q_index[i] else { continue };
        let fi = data.ic[i].apply(&data.s[i]);
        for &j in &model.support[i] {
            let kj = model.q_index[j].unwrap();
            let mij = data.s[j].dot(&fi);
            data.m[ki * n + kj] = mij;
            data.m[kj * n + ki] = mij;
        }
    }
}

/// `M(q)` into `data.m` (row-major), running forward kinematics first.
pub fn crba<'d, T: Scalar>(model: &Model, data: &'d mut Data<T>, q: &[T]) -> &'d [T] {
    forward_kinematics(model, data, q);
    crba_from_kinematics(model, data);
    &data.m
}

/// Alias of [`crba`] under the quantity's name.
pub fn mass_matrix<'d, T: Scalar>(model: &Model, data: &'d mut Data<T>, q: &[T]) -> &'d [T] {
    crba(model, data, q)
}
