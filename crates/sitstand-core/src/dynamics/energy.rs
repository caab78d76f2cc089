//! Mechanical energy. Potential energy is measured from `y = 0`.

use super::Data;
use crate::model::Model;
use crate::scalar::Scalar;

/// `½ Σ vᵢ · (Iᵢ vᵢ)`, body by body (independent of the mass matrix). Needs `update_kinematics`.
pub fn kinetic_energy<T: Scalar>(model: &Model, data: &Data<T>) -> T {
    let mut k = T::zero();
    for i in 0..model.nbodies() {
        k += data.v[i].dot(&data.inertia[i].apply(&data.v[i]));
    }
    k * 0.5
}

/// `Σ mᵢ g yᵢ`. Needs `forward_kinematics`.
pub fn potential_energy<T: Scalar>(model: &Model, data: &Data<T>) -> T {
    let mut u = T::zero();
    for i in 0..model.nbodies() {
        u += data.inertia[i].hy * model.gravity;
    }
    u
}

/// Kinetic plus potential energy. Needs `update_kinematics`.
pub fn mechanical_energy<T: Scalar>(model: &Model, data: &Data<T>) -> T {
    kinetic_energy(model, data) + potential_energy(model, data)
}
