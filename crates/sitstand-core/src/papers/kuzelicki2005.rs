//! Seed 001 (Kuželički et al. 2005, 3D standing-up of intact subjects and
//! trans-femoral amputees): its Table 1 (the subjects) and Table 2 (the cost
//! weightings), as printed. The weight matrices built from Table 2 (eqs. 4-11)
//! belong to the problem (`problems::standing3d`), which reads this module; data
//! here imports nothing.

/// Table 2's parameters of one subject group or amputee (dimensionless ratios of
/// the cost weights; see eqs. 5-6 and 10-11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table2Row {
    /// D_HP: the hips' torque-rate weight relative to E₀ (intact) or D₀ (amputee).
    pub d_hp: f64,
    /// D_KN: the knees' torque-rate weight relative to the hips'.
    pub d_kn: f64,
    /// D_AK: the ankles' torque-rate weight (and the λ_L moment's, m_z) relative
    /// to the hips'.
    pub d_ak: f64,
    /// E_HP: the hips' effort weight relative to their torque-rate weight.
    pub e_hp: f64,
    /// E_KN: the knees' effort weight relative to their torque-rate weight.
    pub e_kn: f64,
    /// E_AK: the ankles' effort weight relative to their torque-rate weight.
    pub e_ak: f64,
    /// D_GND: the prosthetic ankle's force-rate weight relative to D₀ (amputees
    /// only, eq. 11; zero for intact).
    pub d_gnd: f64,
    /// E_GND: its force weight relative to D_GND (amputees only, eq. 11).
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

/// Table 1: subjects (name, mass kg, height m); all male. I1-I5 intact, A1-A5
/// trans-femoral amputees.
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
