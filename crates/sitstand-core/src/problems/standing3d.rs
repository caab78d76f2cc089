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

use crate::model::human3d::FiveSegment3d;
use crate::scalar::Scalar;
use crate::solvers::sqp::NlpProblem;
use crate::spatial3d::{self, Data3, Wrench3};
use crate::splines::BSpline;

/// Seed 001's optimisation for an intact subject (eq. 3 with the cost above):
/// quintic B-splines for the eleven coordinates (values and rates fixed at both
/// ends) and for the six components of the left-ankle wrench λ_L; τ by inverse
/// dynamics with λ_L applied at the left ankle; λ_R from the base reaction; the
/// closure and the joint bounds on a grid. τ̇ is the difference quotient of τ
/// between grid points.
#[derive(Clone, Debug)]
pub struct Standing3dProblem {
    pub chain: FiveSegment3d,
    pub spline: BSpline,
    pub grid: Vec<f64>,
    pub q0: [f64; 11],
    pub qf: [f64; 11],
    pub weights: Weights3d,
    pub left_ankle_world: [f64; 3],
    pub q_min: [f64; 11],
    pub q_max: [f64; 11],
}

impl Standing3dProblem {
    fn free(&self) -> usize {
        self.spline.n_ctrl - 4
    }
    pub fn lambda_offset(&self) -> usize {
        11 * self.free()
    }
    fn ctrl<T: Scalar>(&self, x: &[T], j: usize, out: &mut [T]) {
        let n = self.spline.n_ctrl;
        let f = self.free();
        out[0] = T::c(self.q0[j]);
        out[1] = T::c(self.q0[j]);
        out[n - 2] = T::c(self.qf[j]);
        out[n - 1] = T::c(self.qf[j]);
        for i in 0..f {
            out[2 + i] = x[j * f + i];
        }
    }
    /// Straight lines between the poses, no left-ankle load.
    pub fn initial_guess(&self) -> Vec<f64> {
        let f = self.free();
        let mut x = vec![0.0; self.n()];
        for j in 0..11 {
            for i in 0..f {
                let s = (i + 1) as f64 / (f + 1) as f64;
                x[j * f + i] = self.q0[j] + s * (self.qf[j] - self.q0[j]);
            }
        }
        x
    }
    /// q, q̇, q̈ and λ_L, λ̇_L at `t`.
    pub fn state<T: Scalar>(&self, x: &[T], t: f64) -> ([[T; 11]; 3], [[T; 6]; 2]) {
        let n = self.spline.n_ctrl;
        let mut c = vec![T::c(0.0); n];
        let mut q = [[T::c(0.0); 11]; 3];
        for j in 0..11 {
            self.ctrl(x, j, &mut c);
            for d in 0..3 {
                q[d][j] = self.spline.eval(&c, t, d);
            }
        }
        let o = self.lambda_offset();
        let mut l = [[T::c(0.0); 6]; 2];
        for k in 0..6 {
            for d in 0..2 {
                l[d][k] = self.spline.eval(&x[o + k * n..o + (k + 1) * n], t, d);
            }
        }
        (q, l)
    }
    /// τ, λ_R (about the right ankle, ground axes) and the left ankle's position.
    pub fn dynamics_at<T: Scalar>(
        &self,
        d: &mut Data3<T>,
        x: &[T],
        t: f64,
    ) -> ([T; 11], [T; 6], [T; 6], [T; 3]) {
        let ([q, qd, qdd], [l, _]) = self.state(x, t);
        let m = &self.chain.model;
        let w = Wrench3 {
            body: self.chain.left_shank,
            point: self.chain.left_ankle,
            force: [l[0], l[1], l[2]],
            moment: [l[3], l[4], l[5]],
        };
        let tau = spatial3d::rnea(m, d, &q, &qd, &qdd, &[w]);
        let mut tt = [T::c(0.0); 11];
        tt.copy_from_slice(tau);
        let b = spatial3d::base_wrench(m, d);
        // about the right ankle (0, 0, w): m_R = n_O − p × f
        let pz = T::c(self.chain.half_hip_width);
        let f = b.bottom;
        let mr = [b.top[0] + pz * f[1], b.top[1] - pz * f[0], b.top[2]];
        let la = spatial3d::point_position(d, self.chain.left_shank, self.chain.left_ankle);
        (tt, [f[0], f[1], f[2], mr[0], mr[1], mr[2]], l, la)
    }
}

impl NlpProblem for Standing3dProblem {
    type Scratch<T: Scalar> = Data3<T>;
    fn scratch<T: Scalar>(&self) -> Data3<T> {
        Data3::new(&self.chain.model)
    }
    fn n(&self) -> usize {
        11 * self.free() + 6 * self.spline.n_ctrl
    }
    fn n_eq(&self) -> usize {
        3 * self.grid.len()
    }
    fn n_ineq(&self) -> usize {
        22 * self.grid.len()
    }
    fn bounds(&self, _lo: &mut [f64], _hi: &mut [f64]) {}
    fn evaluate<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], ce: &mut [T], ci: &mut [T]) -> T {
        let mut r = vec![T::c(0.0); self.n_residuals()];
        self.residuals(d, x, &mut r);
        for (k, &t) in self.grid.iter().enumerate() {
            let ([q, ..], _) = self.state(x, t);
            let m = &self.chain.model;
            spatial3d::forward_kinematics(m, d, &q);
            let la = spatial3d::point_position(d, self.chain.left_shank, self.chain.left_ankle);
            for c in 0..3 {
                ce[3 * k + c] = la[c] - self.left_ankle_world[c];
            }
            for j in 0..11 {
                ci[22 * k + 2 * j] = q[j] - self.q_max[j];
                ci[22 * k + 2 * j + 1] = -q[j] + self.q_min[j];
            }
        }
        r.iter().fold(T::c(0.0), |a, v| a + *v * *v)
    }
    fn n_residuals(&self) -> usize {
        // per grid point: τ (11), λ_L (6), λ̇_L (6), λ_L − λ_R (6); τ̇ between points (11)
        let g = self.grid.len();
        g * 29 + (g - 1) * 11
    }
    fn residuals<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], r: &mut [T]) {
        let g = self.grid.len();
        let tt = self.spline.t1 - self.spline.t0;
        let dt = tt / (g - 1) as f64;
        let w = &self.weights;
        let mut prev: Option<[T; 11]> = None;
        let mut o = 0;
        for &t in &self.grid {
            let (tau, lr, l, _) = self.dynamics_at(d, x, t);
            let (_, [_, ld]) = self.state(x, t);
            let s = dt / tt;
            for i in 0..11 {
                r[o + i] = tau[i] * (w.e_tau[i] * s).sqrt();
            }
            o += 11;
            for k in 0..6 {
                r[o + k] = l[k] * (w.e_lambda[k] * s).sqrt();
                r[o + 6 + k] = ld[k] * (tt * tt * w.d_lambda[k] * s).sqrt();
                r[o + 12 + k] = (l[k] - lr[k]) * (w.s[k] * s).sqrt();
            }
            o += 18;
            if let Some(p) = prev {
                for i in 0..11 {
                    r[o + i] = (tau[i] - p[i]) / dt * (tt * tt * w.d_tau[i] * s).sqrt();
                }
                o += 11;
            }
            prev = Some(tau);
        }
    }
}

/// A seated and a standing pose for an intact subject, both legs alike: sitting
/// with the shank 10° forward, the knee at 100° and the hip at 90° of flexion (the
/// thigh near horizontal, the seat at about 90 % of knee height for adult
/// proportions); standing straight. Seed 001 used measured poses; these are the
/// plausible ones the issue asks for.
pub fn default_poses() -> ([f64; 11], [f64; 11]) {
    let d = std::f64::consts::PI / 180.0;
    let mut q0 = [0.0; 11];
    q0[0] = 10.0 * d;
    q0[3] = -100.0 * d;
    q0[4] = 90.0 * d;
    q0[9] = 90.0 * d;
    q0[10] = -100.0 * d;
    (q0, [0.0; 11])
}

/// Joint bounds (rad): sagittal joints ±170°, the others ±0.6 rad.
pub fn default_bounds() -> ([f64; 11], [f64; 11]) {
    let big = 170f64.to_radians();
    let mut lo = [-0.6; 11];
    let mut hi = [0.6; 11];
    for i in [0, 3, 4, 9, 10] {
        lo[i] = -big;
        hi[i] = big;
    }
    (lo, hi)
}
