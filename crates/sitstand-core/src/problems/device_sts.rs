//! Seed 000's sit-to-stand with an assistive device (Sec. IV), transcribed with
//! cubic B-splines for the [`Sqp`](crate::solvers::sqp::Sqp) solver.
//!
//! The human is the five-link chain hinged at the ankle; the hand holds the
//! device's grab bar and the forearm stays horizontal (θ₅ = π, absolute). The
//! variables are the interior control points of the absolute angles θ₁…θ₄ (the
//! end points hold the sitting and standing poses at rest: zero velocity and
//! acceleration) and all control points of the interaction wrench (F_x, F_y, T_c)
//! the device applies to the hand (and, for an injured knee, of the knee reaction).
//! Human torques come from inverse dynamics with that wrench (the constrained
//! Lagrangian's eq. 13 is RNEA with an external wrench). The objective is Σ τ² over
//! the human joints summed on a time grid, plus a small wrench regularisation.
//!
//! The device is any [`Device`] (`crate::devices`): it says where it holds the
//! person, which angles its closure solves (the vertical lift's θ₄), and the
//! constraints it puts on the attachment point (device D's reach, the lift's
//! guide); the problem knows no device by name.

use crate::devices::{AnyDevice, Device};
use crate::dynamics::{self, Data, ExternalForce};
use crate::model::Model;
use crate::ocp::terms::Effort;
use crate::ocp::{CostSum, CostTerm, Knot, Term};
use crate::scalar::Scalar;
use crate::solvers::sqp::NlpProblem;
use crate::splines::BSpline;

/// The human at one time of the transcription.
struct PointState<T> {
    tau: [T; 5],
    knee: [T; 2],
    hand: [T; 2],
    q: [T; 5],
    v: [T; 5],
    a: [T; 5],
    reach: T,
    wrench: [T; 3],
}

#[derive(Clone, Debug)]
pub struct DeviceStsProblem {
    pub model: Model,
    pub spline: BSpline,
    /// Times at which the dynamics, objective and path constraints are evaluated.
    pub grid: Vec<f64>,
    /// Absolute angles θ₁…θ₄ (rad) sitting and standing; θ₅ = π throughout.
    pub sit: [f64; 4],
    pub stand: [f64; 4],
    /// The device the hand holds.
    pub device: AnyDevice,
    /// The hip (end of the thigh) stays at or above this height (m).
    pub seat_y: f64,
    /// Relative joint ranges (rad) for the five coordinates.
    pub q_min: [f64; 5],
    pub q_max: [f64; 5],
    /// Weight of Σ |F|² of the interaction wrench control points.
    pub wrench_regularisation: f64,
    /// Injured knee: bound (N) on both components of the knee reaction.
    pub knee_bound: Option<f64>,
    /// The running cost, evaluated at every grid point with the torques of the
    /// inverse dynamics (unit quadrature weights, as the paper sums): by default
    /// seed 000's Σ τ², the same `effort` term seed 003's DDP uses.
    pub cost: CostSum,
}

impl DeviceStsProblem {
    /// Seed 000's objective: Σ τ² over the human joints.
    pub fn default_cost(nq: usize) -> Result<CostSum, crate::Error> {
        let mut c = CostSum::new();
        c.add(CostTerm::new("effort", Term::Effort(Effort { nq }), 1.0))
            .map_err(crate::Error::Model)?;
        Ok(c)
    }

    /// The cost's residuals at grid point `k`, each times √weight, into `r`
    /// (`cost.dim()` values); leaves the inverse dynamics of that point in `data`.
    fn cost_residuals<T: Scalar>(&self, data: &mut Data<T>, x: &[T], k: usize, r: &mut [T]) {
        let t = self.grid[k];
        let st = self.point_state(data, x, t);
        let at = self.device.attachment(&self.model);
        let mut knot = Knot::new(&self.model, data, &st.q, &st.v).with_computed(true, true);
        knot.k = k;
        knot.time = t;
        knot.qdd = &st.a;
        knot.tau = &st.tau;
        knot.assist = Some(ExternalForce {
            body: at.body,
            point: at.point,
            force: [st.wrench[0], st.wrench[1]],
            moment: st.wrench[2],
        });
        self.cost.weighted_residuals(&mut knot, 1.0, r);
    }

    fn nc(&self) -> usize {
        self.spline.n_ctrl
    }
    /// θ₁…θ₄ less those the device's closure solves.
    fn free_angles(&self) -> usize {
        4 - self.device.dependent_angles()
    }
    /// Free interior control points per angle (the first and last three hold the
    /// end poses at rest).
    fn free_per_angle(&self) -> usize {
        self.nc() - 6
    }
    fn n_angle_vars(&self) -> usize {
        self.free_angles() * self.free_per_angle()
    }
    /// Offsets of the wrench and knee-force variables.
    pub fn wrench_offset(&self) -> usize {
        self.n_angle_vars()
    }
    pub fn knee_offset(&self) -> usize {
        self.n_angle_vars() + 3 * self.nc()
    }
    /// Control points of angle `j` from the variables.
    fn angle_ctrl<T: Scalar>(&self, x: &[T], j: usize, out: &mut [T]) {
        let nc = self.nc();
        let (a, b) = (T::c(self.sit[j]), T::c(self.stand[j]));
        for i in 0..3 {
            out[i] = a;
            out[nc - 1 - i] = b;
        }
        let f = self.free_per_angle();
        for i in 0..f {
            out[3 + i] = x[j * f + i];
        }
    }

    /// A first guess: interior points on the straight line between the poses, no wrench.
    pub fn initial_guess(&self) -> Vec<f64> {
        let mut x = vec![0.0; self.n()];
        let f = self.free_per_angle();
        for j in 0..self.free_angles() {
            for i in 0..f {
                let s = (i + 1) as f64 / (f + 1) as f64;
                x[j * f + i] = self.sit[j] + s * (self.stand[j] - self.sit[j]);
            }
        }
        x
    }

    /// θ, θ̇, θ̈ (absolute, five links) at time `t`, and the device's closure
    /// residual (`> 0` where the lift's guide cannot be met: the arm cannot reach).
    pub fn absolute<T: Scalar>(&self, x: &[T], t: f64) -> ([T; 5], [T; 5], [T; 5], T) {
        let nc = self.nc();
        let mut c = vec![T::c(0.0); nc];
        let mut th = [T::c(0.0); 5];
        let mut thd = [T::c(0.0); 5];
        let mut thdd = [T::c(0.0); 5];
        for j in 0..self.free_angles() {
            self.angle_ctrl(x, j, &mut c);
            th[j] = self.spline.eval(&c, t, 0);
            thd[j] = self.spline.eval(&c, t, 1);
            thdd[j] = self.spline.eval(&c, t, 2);
        }
        th[4] = T::c(std::f64::consts::PI);
        // the angles the device's closure fixes (the lift's θ₄), and its reach
        let reach = self.device.close(&self.model, &mut th, &mut thd, &mut thdd);
        (th, thd, thdd, reach)
    }

    /// Wrench on the hand (device → human) at `t`.
    pub fn wrench<T: Scalar>(&self, x: &[T], t: f64) -> [T; 3] {
        let nc = self.nc();
        let o = self.wrench_offset();
        let mut w = [T::c(0.0); 3];
        for k in 0..3 {
            w[k] = self.spline.eval(&x[o + k * nc..o + (k + 1) * nc], t, 0);
        }
        w
    }

    /// Seat, joint ranges and the device's reach on the grid; the lift's guide
    /// and the knee collocation at the knots.
    fn path_constraints<T: Scalar>(&self, data: &mut Data<T>, x: &[T], ce: &mut [T], ci: &mut [T]) {
        let (_, ni) = self.per_point();
        let nc = self.nc();
        for (k, &t) in self.grid.iter().enumerate() {
            let (_, _, hand, q, reach) = self.dynamics_at(data, x, t);
            let mut r = k * ni;
            // seat: the hip no lower than the seat
            let hip = dynamics::point_position(data, 1, [self.model.bodies[1].length, 0.0]);
            ci[r] = -hip[1] + self.seat_y;
            r += 1;
            for j in 0..5 {
                ci[r] = q[j] - self.q_max[j];
                ci[r + 1] = -q[j] + self.q_min[j];
                r += 2;
            }
            let np = self.device.n_path();
            self.device.path(hand, reach, &mut ci[r..r + np]);
        }
        let mut e0 = 0;
        let nk = self.device.n_knot();
        if nk > 0 {
            let knots = self.spline.breakpoints();
            for &t in &knots[1..knots.len() - 1] {
                let (_, _, hand, _, _) = self.dynamics_at(data, x, t);
                self.device.knot(hand, &mut ce[e0..e0 + nk]);
                e0 += nk;
            }
        }
        if self.knee_bound.is_some() {
            let o = self.knee_offset();
            for (k, t) in self.spline.breakpoints().into_iter().enumerate() {
                let (_, knee, ..) = self.dynamics_at(data, x, t);
                for c in 0..2 {
                    let s = self.spline.eval(&x[o + c * nc..o + (c + 1) * nc], t, 0);
                    ce[e0 + 2 * k + c] = s - knee[c];
                }
            }
        }
    }

    /// Human torques, the knee reaction (force on the thigh from the shank) and the
    /// hand position at `t`.
    pub fn dynamics_at<T: Scalar>(
        &self,
        data: &mut Data<T>,
        x: &[T],
        t: f64,
    ) -> ([T; 5], [T; 2], [T; 2], [T; 5], T) {
        let s = self.point_state(data, x, t);
        (s.tau, s.knee, s.hand, s.q, s.reach)
    }

    /// Everything at `t`: relative coordinates, rates, accelerations, torques,
    /// the knee reaction, the hand and the guide residual.
    fn point_state<T: Scalar>(&self, data: &mut Data<T>, x: &[T], t: f64) -> PointState<T> {
        let (th, thd, thdd, reach) = self.absolute(x, t);
        let mut q = [T::c(0.0); 5];
        let mut v = [T::c(0.0); 5];
        let mut a = [T::c(0.0); 5];
        for j in 0..5 {
            let (p, pd, pdd) = if j == 0 {
                (T::c(0.0), T::c(0.0), T::c(0.0))
            } else {
                (th[j - 1], thd[j - 1], thdd[j - 1])
            };
            q[j] = th[j] - p;
            v[j] = thd[j] - pd;
            a[j] = thdd[j] - pdd;
        }
        let w = self.wrench(x, t);
        let at = self.device.attachment(&self.model);
        let f = ExternalForce {
            body: at.body,
            point: at.point,
            force: [w[0], w[1]],
            moment: w[2],
        };
        let tau = dynamics::rnea_with_fext(&self.model, data, &q, &v, &a, &[f]);
        let mut tt = [T::c(0.0); 5];
        tt.copy_from_slice(tau);
        let kn = dynamics::joint_wrench(&self.model, data, 1);
        let p = dynamics::point_position(data, at.body, at.point);
        PointState {
            tau: tt,
            knee: [kn.fx, kn.fy],
            hand: p,
            q,
            v,
            a,
            reach,
            wrench: w,
        }
    }

    fn per_point(&self) -> (usize, usize) {
        // inequalities: seat, 10 joint ranges, the device's (D's reach, the lift's)
        (0, 1 + 10 + self.device.n_path())
    }
}

impl NlpProblem for DeviceStsProblem {
    type Scratch<T: Scalar> = Data<T>;
    fn scratch<T: Scalar>(&self) -> Data<T> {
        Data::new(&self.model)
    }
    fn n(&self) -> usize {
        self.n_angle_vars()
            + 3 * self.nc()
            + if self.knee_bound.is_some() {
                2 * self.nc()
            } else {
                0
            }
    }
    fn n_eq(&self) -> usize {
        // the knee force spline meets the true reaction at the knots (collocation);
        // the device's at the interior knots (the lift's guide)
        let knots = self.spline.breakpoints().len();
        let knee = if self.knee_bound.is_some() {
            2 * knots
        } else {
            0
        };
        let guide = self.device.n_knot() * (knots - 2);
        knee + guide
    }
    fn n_ineq(&self) -> usize {
        self.per_point().1 * self.grid.len()
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        if let Some(b) = self.knee_bound {
            // the convex hull: bounds on the control points bound the curve
            let o = self.knee_offset();
            for i in o..o + 2 * self.nc() {
                lo[i] = -b;
                hi[i] = b;
            }
        }
    }
    fn evaluate<T: Scalar>(&self, data: &mut Data<T>, x: &[T], ce: &mut [T], ci: &mut [T]) -> T {
        let mut f = T::c(0.0);
        let mut rc = vec![T::c(0.0); self.cost.dim()];
        for k in 0..self.grid.len() {
            self.cost_residuals(data, x, k, &mut rc);
            for &r in &rc {
                f += r * r;
            }
        }
        self.path_constraints(data, x, ce, ci);
        let o = self.wrench_offset();
        let mut reg = T::c(0.0);
        for i in o..o + 3 * self.nc() {
            reg += x[i] * x[i];
        }
        f + reg * self.wrench_regularisation
    }
    fn constraints<T: Scalar>(&self, data: &mut Data<T>, x: &[T], ce: &mut [T], ci: &mut [T]) {
        self.path_constraints(data, x, ce, ci);
    }
    fn n_residuals(&self) -> usize {
        self.cost.dim() * self.grid.len() + 3 * self.nc()
    }
    /// The objective as least squares: the cost's residuals on the grid (by
    /// default every τ), and √w·F of the wrench.
    fn residuals<T: Scalar>(&self, data: &mut Data<T>, x: &[T], r: &mut [T]) {
        let nr = self.cost.dim();
        for k in 0..self.grid.len() {
            self.cost_residuals(data, x, k, &mut r[nr * k..nr * (k + 1)]);
        }
        let o = self.wrench_offset();
        let w = self.wrench_regularisation.sqrt();
        let base = nr * self.grid.len();
        for i in 0..3 * self.nc() {
            r[base + i] = x[o + i] * w;
        }
    }
}
