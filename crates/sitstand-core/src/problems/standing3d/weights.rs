//! Seed 001's diagonal weight matrices from Table 2: eqs. 4-7 for intact
//! subjects, eqs. 8-11 for trans-femoral amputees.

use crate::papers::kuzelicki2005::Table2Row;

/// The diagonal weight matrices.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights3d {
    /// E_τ: the effort weights of the eleven joint torques (C₁), per (N·m)².
    pub e_tau: [f64; 11],
    /// D_τ: the torque-rate weights (C₂), per (N·m/s)².
    pub d_tau: [f64; 11],
    /// Over the six components of λ_L (intact) or its two optimised ones (amputee: x₁₁, z₁₁).
    pub e_lambda: Vec<f64>,
    /// D_λ: the rate weights of the same components (C₂).
    pub d_lambda: Vec<f64>,
    /// Over λ_L − λ_R (intact only).
    pub s: [f64; 6],
}

/// Eqs. 4-7 (intact, E₀ = 1). `S(2) = −E₀` as printed would make C₃ unbounded below
/// (a diagonal weight on a square): sitstand reads it as +E₀, the weight that
/// equalises the vertical forces of both legs (docs/reproduction.md).
pub fn intact(p: &Table2Row) -> Weights3d {
    let e0 = 1.0;
    let mut e_tau = [0.0; 11];
    let mut d_tau = [0.0; 11];
    let mut e_lambda = vec![0.0; 6];
    let mut d_lambda = vec![0.0; 6];
    for i in [2, 3, 6, 7, 8, 9] {
        e_tau[i - 1] = e0; // eq. 4, the non-sagittal joints
    }
    e_lambda[3] = e0;
    e_lambda[4] = e0;
    let (d_hp, d_kn, d_ak) = (p.d_hp * e0, p.d_kn * p.d_hp * e0, p.d_ak * p.d_hp * e0); // eq. 5
    d_tau[4] = d_hp;
    d_tau[9] = d_hp;
    d_tau[3] = d_kn;
    d_tau[10] = d_kn;
    d_tau[0] = d_ak;
    d_lambda[5] = d_ak;
    e_tau[4] = p.e_hp * d_hp; // eq. 6
    e_tau[9] = p.e_hp * d_hp;
    e_tau[3] = p.e_kn * d_kn;
    e_tau[10] = p.e_kn * d_kn;
    e_tau[0] = p.e_ak * d_ak;
    e_lambda[5] = p.e_ak * d_ak;
    let mut s = [0.0; 6];
    s[0] = e0; // eq. 7
    s[1] = e0;
    Weights3d {
        e_tau,
        d_tau,
        e_lambda,
        d_lambda,
        s,
    }
}

/// Eqs. 8-11 (amputee, D₀ = 1): no C₃, the prosthetic knee and ankle torques
/// zero, λ_L reduced to its x₁₁ and z₁₁ components.
pub fn amputee(p: &Table2Row) -> Weights3d {
    let d0 = 1.0;
    let mut e_tau = [0.0; 11];
    let mut d_tau = [0.0; 11];
    for i in [2, 3, 6, 7, 8, 9, 10] {
        d_tau[i - 1] = d0; // eq. 10
    }
    // joints 1, 4, 5 as eqs. 5-6, with D₀ for E₀
    let (d_hp, d_kn, d_ak) = (p.d_hp * d0, p.d_kn * p.d_hp * d0, p.d_ak * p.d_hp * d0);
    d_tau[4] = d_hp;
    d_tau[3] = d_kn;
    d_tau[0] = d_ak;
    e_tau[4] = p.e_hp * d_hp;
    e_tau[3] = p.e_kn * d_kn;
    e_tau[0] = p.e_ak * d_ak;
    let d_gnd = p.d_gnd * d0; // eq. 11
    Weights3d {
        e_tau,
        d_tau,
        e_lambda: vec![p.e_gnd * d_gnd, 0.0],
        d_lambda: vec![d_gnd, d_gnd],
        s: [0.0; 6],
    }
}
