//! Closed-form equations of motion of seed 002's three-link orthosis model,
//! `M(θ) θ̈ + F(θ, θ̇) = A_τ(θ) u` with `u = [τ₁, τ₂, F_x, F_y]`: hip torque,
//! shoulder torque, and the crutch force at the shoulder.
//!
//! These are the report's printed M, F and A_τ, written out for speed: a closed-loop
//! run evaluates them fourteen thousand times for the controller and as many for the
//! plant. Tests hold them equal to the general CRBA, RNEA and external-wrench
//! Jacobians of the same [`Model`](crate::model::Model).

use crate::error::{Error, Result};
use crate::model::GRAVITY;
use crate::model::presets::ThreeLinkParams;

/// `M`, `F` and `A_τ` at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThreeLinkTerms {
    /// Mass matrix `M(θ)` (kg m²).
    pub m: [[f64; 3]; 3],
    /// `F(θ, θ̇)`: Coriolis, centrifugal and gravity terms (N m), on the left of
    /// `M θ̈ + F = A_τ u`.
    pub f: [f64; 3],
    /// Input matrix `A_τ(θ)`: generalised force per unit of
    /// `u = [τ₁, τ₂, F_x, F_y]` (1 for torques, m for forces).
    pub a_tau: [[f64; 4]; 3],
}

/// The three-link model with its constants `k₁, k₂, k₃` precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThreeLink {
    /// Masses, inertias, lengths and centre-of-mass distances of the links.
    pub params: ThreeLinkParams,
    /// Gravitational acceleration (m/s²), along −y.
    pub gravity: f64,
    k: [f64; 3],
}

impl ThreeLink {
    /// Masses, inertias and lengths must be positive and finite; `0 ≤ l_c ≤ l`.
    pub fn new(params: ThreeLinkParams) -> Result<Self> {
        let p = &params;
        for i in 0..3 {
            let ok = |v: f64| v.is_finite() && v > 0.0;
            if !(ok(p.m[i]) && ok(p.i[i]) && ok(p.l[i])) {
                return Err(Error::Model(format!(
                    "three-link link {}: mass, inertia and length must be positive, got m = {}, I = {}, l = {}",
                    i + 1,
                    p.m[i],
                    p.i[i],
                    p.l[i]
                )));
            }
            if !(p.lc[i].is_finite() && p.lc[i] >= 0.0 && p.lc[i] <= p.l[i]) {
                return Err(Error::Model(format!(
                    "three-link link {}: l_c = {} m is not on the link (0..{} m)",
                    i + 1,
                    p.lc[i],
                    p.l[i]
                )));
            }
        }
        let k = [
            p.lc[0] * p.m[0] + p.l[0] * (p.m[1] + p.m[2]),
            p.lc[1] * p.m[1] + p.l[1] * p.m[2],
            p.lc[2] * p.m[2],
        ];
        Ok(ThreeLink {
            params,
            gravity: GRAVITY,
            k,
        })
    }

    /// Sum of the link masses (kg).
    pub fn total_mass(&self) -> f64 {
        self.params.m.iter().sum()
    }

    /// M, F and A_τ (the report's eqs., entry by entry).
    #[inline]
    pub fn terms(&self, q: &[f64; 3], v: &[f64; 3]) -> ThreeLinkTerms {
        self.terms_at(&Trig::new(q), v)
    }

    /// [`ThreeLink::terms`] with the sines and cosines of `q` already computed (a
    /// controller and a plant at the same state share them).
    #[inline]
    pub fn terms_at(&self, trig: &Trig, v: &[f64; 3]) -> ThreeLinkTerms {
        let p = &self.params;
        let [m1, m2, m3] = p.m;
        let [i1, i2, i3] = p.i;
        let [l1, l2, l3] = p.l;
        let [lc1, lc2, lc3] = p.lc;
        let [k1, k2, k3] = self.k;
        let g = self.gravity;
        let Trig {
            s1,
            c1,
            s2,
            c2,
            s3,
            c3,
            s12,
            c12,
            s23,
            c23,
            s123,
            c123,
        } = *trig;

        let m33 = i3 + lc3 * lc3 * m3;
        let m23 = m33 + lc3 * m3 * l2 * c3;
        let m22 = i2 + lc2 * lc2 * m2 + m3 * (l2 * l2 + 2.0 * l2 * lc3 * c3) + m33;
        let m13 = m23 + lc3 * m3 * l1 * c23;
        let m12 = m22 + lc2 * m2 * l1 * c2 + m3 * (l1 * l2 * c2 + l1 * lc3 * c23);
        let m11 = i1
            + lc1 * lc1 * m1
            + l1 * l1 * (m2 + m3)
            + 2.0 * l1 * (lc2 * m2 * c2 + m3 * (l2 * c2 + lc3 * c23))
            + m22;
        let m = [[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]];

        let w = [
            v[0] * v[0],
            (v[0] + v[1]) * (v[0] + v[1]),
            (v[0] + v[1] + v[2]) * (v[0] + v[1] + v[2]),
        ];
        let a = l1 * (k2 * s2 + k3 * s23);
        let bq = k3 * l2 * s3;
        let f = [
            a * w[0]
                + (-k2 * l1 * s2 + bq) * w[1]
                + (-k3 * l1 * s23 - bq) * w[2]
                + g * (k1 * c1 + k2 * c12 + k3 * c123),
            a * w[0] + bq * w[1] - bq * w[2] + g * (k2 * c12 + k3 * c123),
            l1 * k3 * s23 * w[0] + bq * w[1] + g * k3 * c123,
        ];

        let (x3, y3) = (l3 * c123, l3 * s123);
        let (x2, y2) = (l2 * c12 + x3, l2 * s12 + y3);
        let (x1, y1) = (l1 * c1 + x2, l1 * s1 + y2);
        let a_tau = [
            [0.0, -1.0, -y1, x1],
            [0.0, -1.0, -y2, x2],
            [1.0, -1.0, -y3, x3],
        ];
        ThreeLinkTerms { m, f, a_tau }
    }

    /// `θ̈ = M⁻¹ (A_τ u − F)`; `None` if M is not positive definite (bad parameters).
    #[inline]
    pub fn forward_dynamics(&self, q: &[f64; 3], v: &[f64; 3], u: &[f64; 4]) -> Option<[f64; 3]> {
        self.forward_dynamics_at(&Trig::new(q), v, u)
    }

    /// [`ThreeLink::forward_dynamics`] with the trigonometry of `q` given.
    #[inline]
    pub fn forward_dynamics_at(&self, trig: &Trig, v: &[f64; 3], u: &[f64; 4]) -> Option<[f64; 3]> {
        let t = self.terms_at(trig, v);
        let mut r = [0.0; 3];
        for i in 0..3 {
            r[i] = t.a_tau[i].iter().zip(u).map(|(a, b)| a * b).sum::<f64>() - t.f[i];
        }
        solve_spd3(&t.m, &r)
    }

    /// Centre of mass (eqs. 3-4 of the report).
    pub fn com(&self, q: &[f64; 3]) -> [f64; 2] {
        let k0 = 1.0 / self.total_mass();
        let [k1, k2, k3] = self.k;
        let (a1, a12, a123) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
        [
            k0 * (k1 * a1.cos() + k2 * a12.cos() + k3 * a123.cos()),
            k0 * (k1 * a1.sin() + k2 * a12.sin() + k3 * a123.sin()),
        ]
    }

    /// Centre-of-mass velocity.
    pub fn com_velocity(&self, q: &[f64; 3], v: &[f64; 3]) -> [f64; 2] {
        let k0 = 1.0 / self.total_mass();
        let [k1, k2, k3] = self.k;
        let (a1, a12, a123) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
        let (w1, w12, w123) = (v[0], v[0] + v[1], v[0] + v[1] + v[2]);
        [
            -k0 * (k1 * w1 * a1.sin() + k2 * w12 * a12.sin() + k3 * w123 * a123.sin()),
            k0 * (k1 * w1 * a1.cos() + k2 * w12 * a12.cos() + k3 * w123 * a123.cos()),
        ]
    }
}

/// Sines and cosines of the link angles and their sums, for one joint pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trig {
    /// `sin θ₁`.
    pub s1: f64,
    /// `cos θ₁`.
    pub c1: f64,
    /// `sin θ₂`.
    pub s2: f64,
    /// `cos θ₂`.
    pub c2: f64,
    /// `sin θ₃`.
    pub s3: f64,
    /// `cos θ₃`.
    pub c3: f64,
    /// `sin(θ₁ + θ₂)`, the thigh's absolute angle.
    pub s12: f64,
    /// `cos(θ₁ + θ₂)`.
    pub c12: f64,
    /// `sin(θ₂ + θ₃)`.
    pub s23: f64,
    /// `cos(θ₂ + θ₃)`.
    pub c23: f64,
    /// `sin(θ₁ + θ₂ + θ₃)`, the trunk's absolute angle.
    pub s123: f64,
    /// `cos(θ₁ + θ₂ + θ₃)`.
    pub c123: f64,
}

impl Trig {
    /// The sines and cosines at `q = θ` (rad), the sums by the addition formulas.
    #[inline]
    pub fn new(q: &[f64; 3]) -> Self {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s3, c3) = q[2].sin_cos();
        // angle sums by the addition formulas: three sincos instead of six
        let (s12, c12) = (s1 * c2 + c1 * s2, c1 * c2 - s1 * s2);
        let (s23, c23) = (s2 * c3 + c2 * s3, c2 * c3 - s2 * s3);
        let (s123, c123) = (s12 * c3 + c12 * s3, c12 * c3 - s12 * s3);
        Trig {
            s1,
            c1,
            s2,
            c2,
            s3,
            c3,
            s12,
            c12,
            s23,
            c23,
            s123,
            c123,
        }
    }
}

/// `M x = r` for a symmetric positive-definite 3 × 3 `M`, by Cholesky.
#[inline]
pub fn solve_spd3(m: &[[f64; 3]; 3], r: &[f64; 3]) -> Option<[f64; 3]> {
    let l00 = m[0][0];
    if !(l00 > 0.0) {
        return None;
    }
    let l00 = l00.sqrt();
    let l10 = m[1][0] / l00;
    let l20 = m[2][0] / l00;
    let d1 = m[1][1] - l10 * l10;
    if !(d1 > 0.0) {
        return None;
    }
    let l11 = d1.sqrt();
    let l21 = (m[2][1] - l20 * l10) / l11;
    let d2 = m[2][2] - l20 * l20 - l21 * l21;
    if !(d2 > 0.0) {
        return None;
    }
    let l22 = d2.sqrt();
    let y0 = r[0] / l00;
    let y1 = (r[1] - l10 * y0) / l11;
    let y2 = (r[2] - l20 * y0 - l21 * y1) / l22;
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    Some([x0, x1, x2])
}
