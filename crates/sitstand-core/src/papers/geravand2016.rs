//! Seed 003: Geravand, Korondi, Werner, Hauer & Peer, "Human sit-to-stand
//! transfer modeling towards intuitive and biologically-inspired robot
//! assistance". Table 2: the cost weights of eq. 6 identified from recordings
//! (§2.5) for three groups. Subject S1's body parameters (Table 1) are a preset
//! (`model::presets::GERAVAND_S1`), since they build a model.

/// The names of Table 2's weights as scenarios, presets and the fit address
/// them, in the table's order: the effort weight per joint of the leg, the
/// terminal weights per newton of body weight as the table gives them.
pub const WEIGHT_NAMES: [&str; 9] = [
    "zmp",
    "smoothness",
    "torque_change",
    "effort_ankle",
    "effort_knee",
    "effort_hip",
    "limits",
    "final_com",
    "final_velocity",
];

/// One column of Table 2: W1 (ZMP), W2 (smoothness), W3 (torque change), W4 per
/// leg joint (ankle, knee, hip), W5 (limits), and the terminal weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Table2 {
    /// W1: the ZMP outside the base of support.
    pub zmp: f64,
    /// W2: the smoothness term C2 (printed as |q̈|²), every joint alike.
    pub smoothness: f64,
    /// W3: the torque change C3, every joint alike.
    pub torque_change: f64,
    /// W4 per leg joint: ankle, knee, hip (C4, effort).
    pub effort: [f64; 3],
    /// W5: the joint-limit hinges.
    pub limits: f64,
    /// W_f1 / w and W_f2 / w, with w the body weight in newtons: the table gives
    /// the terminal weights per newton of body weight.
    pub final_com_per_newton: f64,
    /// See `final_com_per_newton`.
    pub final_velocity_per_newton: f64,
}

/// Table 2's columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Column {
    /// Healthy young adults.
    Healthy,
    /// Elderly subjects rising without help.
    UnassistedElderly,
    /// Elderly subjects rising with the assistive robot.
    AssistedElderly,
}

impl Column {
    /// The three columns in the table's order.
    pub const ALL: [Column; 3] = [
        Column::Healthy,
        Column::UnassistedElderly,
        Column::AssistedElderly,
    ];
    /// The column's name as scenarios write it.
    pub fn name(self) -> &'static str {
        match self {
            Column::Healthy => "healthy",
            Column::UnassistedElderly => "unassisted_elderly",
            Column::AssistedElderly => "assisted_elderly",
        }
    }
}

/// A column of Table 2. W3, W5 and the terminal weights are the same in every
/// column.
pub fn table2(column: Column) -> Table2 {
    let (zmp, smoothness, effort) = match column {
        Column::Healthy => (188.9, 18.2, [15e-3, 2e-3, 0.5e-3]),
        Column::UnassistedElderly => (57.2, 1.012, [60e-3, 6e-3, 3e-3]),
        Column::AssistedElderly => (236.6, 26.21, [63e-3, 62e-3, 67e-3]),
    };
    Table2 {
        zmp,
        smoothness,
        torque_change: 1e-3,
        effort,
        limits: 1e5,
        final_com_per_newton: 1e5,
        final_velocity_per_newton: 1e2,
    }
}
