//! Seed 002's tracking controller: feedback linearisation of
//! `M(θ) θ̈ + F(θ, θ̇) = A_τ(θ) u` with LQR gains on the error double integrator, and
//! control allocation of the underdetermined `A_τ u = b` by a bounded weighted
//! least-squares QP (eq. 14 and the program after it).

use crate::devices::Orthosis;
use crate::dynamics::three_link::{ThreeLink, Trig};
use crate::error::{Error, Result};
use crate::planning::com_space::JointState;
use crate::solvers::qp::{DenseQp, QpStatus};
use crate::solvers::riccati;

/// Controller settings, as in the report by default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingSettings {
    /// `Q = q I₆` of the LQR design.
    pub lqr_q: f64,
    /// `R = r I₃` of the LQR design.
    pub lqr_r: f64,
    /// Diagonal of W in `½‖W ξ‖²`, for `[τ₁, τ₂, F_x, F_y]`.
    pub weights: [f64; 4],
    /// Lower bounds of the allocation `[τ₁ (N m), τ₂ (N m), F_x (N), F_y (N)]`
    /// (`-∞` where free).
    pub lower: [f64; 4],
    /// Upper bounds of the allocation, same order and units (`+∞` where free).
    pub upper: [f64; 4],
}

impl Default for TrackingSettings {
    /// `Q = I₆`, `R = I₃/100`, and the orthosis's allocation: `W = diag(1, 1, 10, 1)`,
    /// `F_y ≥ 0`, the rest free.
    fn default() -> Self {
        let o = Orthosis::default();
        TrackingSettings {
            lqr_q: 1.0,
            lqr_r: 0.01,
            weights: o.weights,
            lower: o.lower,
            upper: o.upper,
        }
    }
}

/// One evaluation of the controller.
#[derive(Clone, Copy, Debug)]
pub struct Allocation {
    /// How the allocation QP ended; anything but `Optimal` means the bounds
    /// cannot deliver the generalised force `b`.
    pub status: QpStatus,
    /// `[τ₁, τ₂, F_x, F_y]`; meaningful only when `status` is `Optimal`.
    pub u: [f64; 4],
    /// The generalised force the feedback law asks for.
    pub b: [f64; 3],
}

/// The controller, on a nominal model.
#[derive(Clone, Debug)]
pub struct TrackingController {
    /// The nominal model the law linearises (its `M`, `F` and `A_τ`).
    pub model: ThreeLink,
    /// LQR position gain (1/s²): the commanded acceleration is
    /// `θ̄̈ − K_p (θ − θ̄) − K_d (θ̇ − θ̄̇)`.
    pub kp: [[f64; 3]; 3],
    /// LQR velocity gain (1/s), see [`Self::kp`].
    pub kd: [[f64; 3]; 3],
    /// The settings the gains and the allocation were made from.
    pub settings: TrackingSettings,
    qp: DenseQp<4>,
}

impl TrackingController {
    /// The controller on `model`: LQR gains of the error double integrator for
    /// `Q = q I₆`, `R = r I₃`, and the allocation QP for the weights; fails if the
    /// Riccati equation has no solution or a weight is not positive.
    pub fn new(model: ThreeLink, settings: TrackingSettings) -> Result<Self> {
        let (kp_m, kd_m, _) = riccati::double_integrator_lqr(3, settings.lqr_q, settings.lqr_r)?;
        let mut kp = [[0.0; 3]; 3];
        let mut kd = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                kp[i][j] = kp_m[(i, j)];
                kd[i][j] = kd_m[(i, j)];
            }
        }
        let qp = DenseQp::weighted_least_squares(settings.weights).ok_or_else(|| {
            Error::Numerical(format!(
                "allocation weights {:?} must be positive",
                settings.weights
            ))
        })?;
        Ok(TrackingController {
            model,
            kp,
            kd,
            settings,
            qp,
        })
    }

    /// `u(t)` at state `(θ, θ̇)` for the reference point `r = (θ̄, θ̄̇, θ̄̈)`.
    #[inline]
    pub fn input(&self, q: &[f64; 3], v: &[f64; 3], r: &JointState) -> Allocation {
        self.input_at(&Trig::new(q), q, v, r)
    }

    /// [`TrackingController::input`] with the trigonometry of `q` given.
    #[inline]
    pub fn input_at(&self, trig: &Trig, q: &[f64; 3], v: &[f64; 3], r: &JointState) -> Allocation {
        let t = self.model.terms_at(trig, v);
        let e = [q[0] - r.q[0], q[1] - r.q[1], q[2] - r.q[2]];
        let ed = [v[0] - r.v[0], v[1] - r.v[1], v[2] - r.v[2]];
        let mut acc = [0.0; 3];
        for i in 0..3 {
            acc[i] = r.a[i];
            for j in 0..3 {
                acc[i] -= self.kp[i][j] * e[j] + self.kd[i][j] * ed[j];
            }
        }
        let mut b = t.f;
        for i in 0..3 {
            for j in 0..3 {
                b[i] += t.m[i][j] * acc[j];
            }
        }
        let s = self.qp.solve(
            &[0.0; 4],
            &t.a_tau,
            &b,
            &self.settings.lower,
            &self.settings.upper,
        );
        Allocation {
            status: s.status,
            u: s.x,
            b,
        }
    }
}
