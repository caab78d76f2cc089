//! Seed 001's cost functional weights (eqs. 4-11, Table 2) and subjects (Table 1).
//!
//! Coordinates are numbered as the paper numbers them (1-based there, 0-based here):
//! τ₁ right ankle flexion, τ₂, τ₃ its other axes, τ₄ right knee, τ₅ right hip
//! flexion, τ₆, τ₇ its other axes, τ₈, τ₉ left hip rotation and adduction, τ₁₀ left
//! hip flexion, τ₁₁ left knee; λ = (f_x, f_y, f_z, m_x, m_y, m_z) in ground axes.
//! The cost is C = (1/T)∫(C₁ + T²C₂ + C₃) dt with C₁ = τᵀE_ττ + λ_LᵀE_λλ_L,
//! C₂ = τ̇ᵀD_ττ̇ + λ̇_LᵀD_λλ̇_L, C₃ = (λ_L − λ_R)ᵀS(λ_L − λ_R).

/// Table 2's parameters of one subject group or amputee.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table2Row {
    pub d_hp: f64,
    pub d_kn: f64,
    pub d_ak: f64,
    pub e_hp: f64,
    pub e_kn: f64,
    pub e_ak: f64,
    /// Amputees only.
    pub d_gnd: f64,
    pub e_gnd: f64,
}

/// Table 2 by name: `intact`, `amputee_a1` … `amputee_a5`.
pub fn table2(name: &str) -> Option<Table2Row> {
    let r = |d_hp, d_kn, d_ak, e_hp, e_kn, e_ak, d_gnd, e_gnd| Table2Row {
        d_hp,
        d_kn,
        d_ak,
        e_hp,
        e_kn,
        e_ak,
        d_gnd,
        e_gnd,
    };
    Some(match name {
        "intact" => r(0.5, 0.01, 0.01, 0.1, 1.0, 1.0, 0.0, 0.0),
        "amputee_a1" => r(0.01, 10.0, 1.0, 0.05, 0.1, 0.1, 10.0, 0.007),
        "amputee_a2" => r(0.01, 10.0, 1.0, 0.05, 0.05, 0.05, 10.0, 0.011),
        "amputee_a3" => r(0.01, 1.0, 1.0, 0.4, 0.4, 0.1, 10.0, 0.015),
        "amputee_a4" => r(0.1, 1.0, 1.0, 0.4, 0.2, 0.2, 10.0, 0.01),
        "amputee_a5" => r(0.01, 1.0, 1.0, 0.3, 0.3, 0.3, 10.0, 0.007),
        _ => return None,
    })
}

/// Table 1: subjects (mass kg, height m); all male.
pub const SUBJECTS: [(&str, f64, f64); 10] = [
    ("I1", 67.0, 1.92),
    ("I2", 77.0, 1.72),
    ("I3", 65.0, 1.74),
    ("I4", 77.0, 1.82),
    ("I5", 74.0, 1.73),
    ("A1", 90.0, 1.72),
    ("A2", 85.0, 1.79),
    ("A3", 80.0, 1.84),
    ("A4", 94.0, 1.70),
    ("A5", 77.0, 1.77),
];

/// The diagonal weight matrices.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights3d {
    pub e_tau: [f64; 11],
    pub d_tau: [f64; 11],
    /// Over the six components of λ_L (intact) or its two optimised ones (amputee: x₁₁, z₁₁).
    pub e_lambda: Vec<f64>,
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
