//! The composite-rigid-body algorithm for the 3D joint-space mass matrix
//! (Walker & Orin 1982; Featherstone 2008, table 6.2), in the fixed world frame.
//!
//! Why not unit accelerations through RNEA: that costs `nq` inverse dynamics
//! (each with its forward kinematics) for what one backward sweep of summed
//! inertias gives. In world axes about the origin the inertia of a subtree is the
//! plain sum of its bodies' ([`Inertia3`]), and `M[i][j] = S_jᵀ I^c_i S_i` for
//! every joint `j` on the path from joint `i` to the root; every other entry of a
//! tree's mass matrix is zero.

use super::algebra::{Inertia3, add, lift_v, mat_vec};
use super::kinematics::forward_kinematics;
use super::{Data3, Model3};
use crate::scalar::Scalar;

/// Fills `data.m` with `M(q)`, assuming `forward_kinematics` already ran for `q`.
pub(super) fn crba_from_kinematics<T: Scalar>(model: &Model3, data: &mut Data3<T>) {
    let n = model.nq;
    let nb = model.bodies.len();
    for (i, b) in model.bodies.iter().enumerate() {
        // the massless links of a spherical joint add nothing: skip their algebra
        data.ic[i] = if b.mass == 0.0 && b.inertia == [[0.0; 3]; 3] {
            Inertia3::zero()
        } else {
            let r = &data.rotation[i];
            let c = add(&data.origin[i], &mat_vec(r, &lift_v(&b.com)));
            Inertia3::from_body(b.mass, c, r, &b.inertia)
        };
    }
    // composite inertias, leaves first: in the world frame at the origin they simply add
    for i in (0..nb).rev() {
        if let Some(p) = model.bodies[i].parent {
            let ci = data.ic[i];
            data.ic[p] += ci;
        }
    }
    data.m.iter_mut().for_each(|x| *x = T::c(0.0));
    for i in 0..nb {
        let Some(ki) = model.q_index[i] else { continue };
        // the wrench that accelerates joint i's subtree at unit rate
        let fi = data.ic[i].apply(&data.s[i]);
        let mut j = Some(i);
        while let Some(b) = j {
            if let Some(kj) = model.q_index[b] {
                let mij = data.s[b].pair(&fi);
                data.m[ki * n + kj] = mij;
                data.m[kj * n + ki] = mij;
            }
            j = model.bodies[b].parent;
        }
    }
}

/// `M(q)` into `data.m` (row-major `nq × nq`, kg m² for revolute joints), running
/// forward kinematics first. No allocation.
pub fn crba<'d, T: Scalar>(model: &Model3, data: &'d mut Data3<T>, q: &[T]) -> &'d [T] {
    forward_kinematics(model, data, q);
    crba_from_kinematics(model, data);
    &data.m
}

/// Alias of [`crba`] under the quantity's name.
pub fn mass_matrix<'d, T: Scalar>(model: &Model3, data: &'d mut Data3<T>, q: &[T]) -> &'d [T] {
    crba(model, data, q)
}
