//! Planning in centre-of-mass space (seed 002): the map `h(z, ż, z̈)` from
//! `z = [θ₂, x_CoM, y_CoM]` to the joint angles `θ = [θ₁, θ₂, θ₃]` of a three-link
//! chain, with its rates and accelerations.
//!
//! Positions follow the seed's law-of-cosines construction: the CoM is
//! `k₀ R₁₂ e(θ₁ + γ) + k₀ k₃ e(θ₁ + θ₂ + θ₃)` with `k₁ + k₂ e^{iθ₂} = R₁₂ e^{iγ}`,
//! so `|p|` fixes the angle `δ = θ₂ + θ₃ − γ` between `r₁ + r₂` and `r₃`, hence the
//! seed's angles `ϕ` (between `r₁ + r₂` and `p`) and `ψ = δ − ϕ` (between `p` and
//! `r₃`); the direction of `p` (a two-argument arctangent, the seed's β) fixes θ₁.
//! Of the two mirror solutions, the hip-flexed one (`δ > 0`) is the standing-up branch.
//! Rates and accelerations solve `V [θ̇₁, θ̇₃]ᵀ = ṗ − J₂ θ̇₂` and
//! `V [θ̈₁, θ̈₃]ᵀ = p̈ − J₂ θ̈₂ − J̇ θ̇`, with `V` the CoM Jacobian's first and third
//! columns, computed by the general kinematics (so any parameters work).
//!
//! `V` is singular when `ψ = 0`: every fully straightened trunk-on-legs pose at the
//! given θ₂, not only the upright one. Near it the map returns an error.

use crate::dynamics::{self, Data};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::model::presets::ThreeLinkParams;

/// Joint angles, rates and accelerations of the three-link chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    /// Angles `θ = [θ₁, θ₂, θ₃]` (rad): the shank's absolute angle, then the
    /// knee and hip relative to their parents.
    pub q: [f64; 3],
    /// Rates `θ̇` (rad/s).
    pub v: [f64; 3],
    /// Accelerations `θ̈` (rad/s²).
    pub a: [f64; 3],
}

/// The map between CoM space and joint space for one three-link model.
#[derive(Clone, Debug)]
pub struct ComSpaceMap {
    model: Model,
    data: Data<f64>,
    k: [f64; 4],
    /// Smallest ψ (rad) accepted; closer to a straightened (or folded) pose is an error.
    pub min_psi: f64,
}

impl ComSpaceMap {
    /// `model` must be a serial chain of three revolute joints with centres of mass on
    /// the link axes, hinged at the world origin (seed 002's model).
    pub fn new(model: &Model) -> Result<Self> {
        let p = ThreeLinkParams::from_model(model).map_err(|e| {
            Error::Model(format!(
                "CoM-space planning: {}",
                e.to_string().trim_start_matches("model: ")
            ))
        })?;
        let (m, l, lc) = (p.m, p.l, p.lc);
        let k0 = 1.0 / (m[0] + m[1] + m[2]);
        let k = [
            k0,
            lc[0] * m[0] + l[0] * (m[1] + m[2]),
            lc[1] * m[1] + l[1] * m[2],
            lc[2] * m[2],
        ];
        Ok(ComSpaceMap {
            model: model.clone(),
            data: Data::new(model),
            k,
            min_psi: 1e-3,
        })
    }

    /// `z = [θ₂, x, y]`, `ż`, `z̈` from a joint state, by forward kinematics.
    pub fn to_com_space(&mut self, s: &JointState) -> ([f64; 3], [f64; 3], [f64; 3]) {
        dynamics::update_kinematics(&self.model, &mut self.data, &s.q, &s.v, &s.a);
        let p = dynamics::center_of_mass(&self.model, &self.data);
        let v = dynamics::com_velocity(&self.model, &self.data);
        let a = dynamics::com_acceleration(&self.model, &self.data);
        (
            [s.q[1], p[0], p[1]],
            [s.v[1], v[0], v[1]],
            [s.a[1], a[0], a[1]],
        )
    }

    /// The seed's ψ of a joint pose: the angle between the CoM vector `p` and `r₃`
    /// (zero when the trunk is in line with the legs' CoM vector).
    pub fn psi(&self, q: &[f64; 3]) -> f64 {
        let [k0, k1, k2, k3] = self.k;
        let w = (k1 + k2 * q[1].cos(), k2 * q[1].sin());
        let gamma = w.1.atan2(w.0);
        let delta = q[1] + q[2] - gamma;
        let delta = delta.sin().atan2(delta.cos());
        let (a, b) = (k0 * (w.0 * w.0 + w.1 * w.1).sqrt(), k0 * k3);
        delta - (b * delta.sin()).atan2(a + b * delta.cos())
    }

    /// `h(z, ż, z̈)`: joint angles, rates and accelerations.
    pub fn to_joint_space(
        &mut self,
        z: [f64; 3],
        zd: [f64; 3],
        zdd: [f64; 3],
    ) -> Result<JointState> {
        if z.iter().chain(&zd).chain(&zdd).any(|x| !x.is_finite()) {
            return Err(Error::Numerical("CoM-space point is not finite".into()));
        }
        let [k0, k1, k2, k3] = self.k;
        let th2 = z[0];
        let (px, py) = (z[1], z[2]);
        let w = (k1 + k2 * th2.cos(), k2 * th2.sin());
        let gamma = w.1.atan2(w.0);
        let a = k0 * (w.0 * w.0 + w.1 * w.1).sqrt();
        let b = k0 * k3;
        let d2 = px * px + py * py;
        let c = (d2 - a * a - b * b) / (2.0 * a * b);
        if !(c.abs() <= 1.0) {
            return Err(Error::Singular(format!(
                "unreachable: the CoM at ({px:.4}, {py:.4}) m is {:.4} m from the ankle, outside [{:.4}, {:.4}] m for θ2 = {th2:.4} rad",
                d2.sqrt(),
                (a - b).abs(),
                a + b
            )));
        }
        let delta = c.acos(); // hip-flexed branch, δ ∈ [0, π]
        let phi = (b * delta.sin()).atan2(a + b * delta.cos());
        let psi = delta - phi;
        if psi < self.min_psi || std::f64::consts::PI - delta < self.min_psi {
            return Err(Error::Singular(format!(
                "CoM-space map singular: ψ = {psi:.2e} rad, δ = {delta:.4} rad: the trunk is in line with the legs' CoM vector (a fully straightened or folded pose at θ2 = {th2:.4} rad)"
            )));
        }
        let beta = py.atan2(px);
        let th1 = beta - gamma - phi;
        let th3 = delta + gamma - th2;
        let q = [th1, th2, th3];
        // rates and accelerations through the CoM Jacobian
        let n = 3;
        dynamics::forward_kinematics(&self.model, &mut self.data, &q);
        let mut j = [0.0; 6];
        dynamics::com_jacobian(&self.model, &self.data, &mut j);
        let solve = |r: [f64; 2]| {
            // V = [J₁ J₃]
            let (v11, v12, v21, v22) = (j[0], j[2], j[n], j[n + 2]);
            let det = v11 * v22 - v12 * v21;
            [
                (r[0] * v22 - v12 * r[1]) / det,
                (v11 * r[1] - v21 * r[0]) / det,
            ]
        };
        let r = [zd[1] - j[1] * zd[0], zd[2] - j[n + 1] * zd[0]];
        let x = solve(r);
        let v = [x[0], zd[0], x[1]];
        dynamics::update_kinematics(&self.model, &mut self.data, &q, &v, &[0.0; 3]);
        let bias = dynamics::com_acceleration(&self.model, &self.data); // J̇ θ̇
        let r = [
            zdd[1] - j[1] * zdd[0] - bias[0],
            zdd[2] - j[n + 1] * zdd[0] - bias[1],
        ];
        let x = solve(r);
        Ok(JointState {
            q,
            v,
            a: [x[0], zdd[0], x[1]],
        })
    }
}

/// The rest-to-rest cubic of seed 002, `Φ(t, t_f) = 3 (t/t_f)² − 2 (t/t_f)³`, with its
/// first and second time derivatives; clamped to 0 before the start and 1 after the end.
/// At `t = 0` and `t = t_f` the acceleration is the one-sided limit inside the
/// movement (`±6/t_f²`), the value an integrator stage at those instants needs.
pub fn rest_to_rest_cubic(t: f64, tf: f64) -> (f64, f64, f64) {
    if t < 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if t > tf {
        return (1.0, 0.0, 0.0);
    }
    let s = t / tf;
    (
        3.0 * s * s - 2.0 * s * s * s,
        (6.0 * s - 6.0 * s * s) / tf,
        (6.0 - 12.0 * s) / (tf * tf),
    )
}

/// The minimum-jerk rest-to-rest quintic `10 s³ − 15 s⁴ + 6 s⁵`, `s = t/t_f`, with its
/// first and second time derivatives (zero velocity and acceleration at both ends).
pub fn rest_to_rest_quintic(t: f64, tf: f64) -> (f64, f64, f64) {
    if t < 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if t > tf {
        return (1.0, 0.0, 0.0);
    }
    let s = t / tf;
    let s2 = s * s;
    (
        s2 * s * (10.0 - 15.0 * s + 6.0 * s2),
        30.0 * s2 * (1.0 - 2.0 * s + s2) / tf,
        60.0 * s * (1.0 - 3.0 * s + 2.0 * s2) / (tf * tf),
    )
}

/// The time law `Φ(t, t_f)` of a rest-to-rest reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// `3 s² − 2 s³`: the report's choice (zero velocity at both ends).
    #[default]
    Cubic,
    /// `10 s³ − 15 s⁴ + 6 s⁵`: zero velocity and acceleration at both ends.
    Quintic,
}

impl Profile {
    /// `(Φ, Φ̇, Φ̈)` at time `t` (s) of a motion lasting `tf` (s): 0 before the
    /// start, 1 after the end, with its first and second time derivatives.
    pub fn eval(self, t: f64, tf: f64) -> (f64, f64, f64) {
        match self {
            Profile::Cubic => rest_to_rest_cubic(t, tf),
            Profile::Quintic => rest_to_rest_quintic(t, tf),
        }
    }
}

/// `z̄(t) = z₀ + Φ(t, t_f) (z_f − z₀)` and its derivatives (the report's eq. for z̄).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComReference {
    /// Start `z₀ = [θ₂ (rad), x_CoM (m), y_CoM (m)]`.
    pub z0: [f64; 3],
    /// End `z_f`, same coordinates.
    pub zf: [f64; 3],
    /// Duration `t_f` (s).
    pub tf: f64,
    /// The time law `Φ`.
    pub profile: Profile,
}

impl ComReference {
    /// `(z̄, z̄̇, z̄̈)` at time `t` (s), held at the ends outside `[0, t_f]`.
    pub fn at(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let (p, pd, pdd) = self.profile.eval(t, self.tf);
        let mut z = [0.0; 3];
        let mut zd = [0.0; 3];
        let mut zdd = [0.0; 3];
        for i in 0..3 {
            let d = self.zf[i] - self.z0[i];
            z[i] = self.z0[i] + p * d;
            zd[i] = pd * d;
            zdd[i] = pdd * d;
        }
        (z, zd, zdd)
    }
}
