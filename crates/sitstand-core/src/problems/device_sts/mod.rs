//! Seed 000's sit-to-stand with an assistive device (Sec. IV), transcribed with
//! cubic B-splines for the [`Sqp`](crate::solvers::sqp::Sqp) solver.
//!
//! The human is the five-link chain hinged at the ankle; the hand holds the
//! device's grab bar and the forearm stays horizontal (θ₅ = π, absolute). The
//! variables are the interior control points of the absolute angles θ₁…θ₄ (the
//! end points hold the sitting and standing poses at rest: zero velocity and
//! acceleration) and all control points of the interaction wrench (F_x, F_y, T_c)
//! the device applies to the hand. Human torques come from inverse dynamics with
//! that wrench (the constrained Lagrangian's eq. 13 is RNEA with an external
//! wrench). The objective is Σ τ² over the human joints summed on a time grid,
//! plus a small wrench regularisation. An injured knee's reaction bound and the
//! human's torque limits are inequalities at every grid point, on the true
//! reaction and torques.
//!
//! The device is any [`Device`] (`crate::devices`): it says where it holds the
//! person, which angles its closure solves (the vertical lift's θ₄), and the
//! constraints it puts on the attachment point (device D's reach, the lift's
//! guide); the problem knows no device by name.
//!
//! Everything at one time depends only on the free angles, their rates and
//! accelerations and the wrench at that time (at most 3·4 + 3 = 15 numbers), and
//! each of those on at most four control points (a cubic's support). The problem
//! therefore gives the SQP its derivatives itself
//! ([`NlpProblem::derivatives`]): one 16-direction dual pass per grid point over
//! those local inputs, chained with the B-spline basis, instead of dual passes
//! over all the variables at every grid point.
//!
//! Co-design ([`DesignedDeviceSts`], docs/codesign.md) appends the device's
//! design parameters (device D: l_I, l_II, base) to the variables, bounded: they
//! enter the device's path inequalities only ([`Device::path_designed`]), and
//! their Jacobian columns come from a second, four-direction dual pass per grid
//! point with the hand held. With no design the arithmetic is unchanged.

use crate::devices::{AnyDevice, Device};
use crate::dynamics::{self, Data, ExternalForce, SeatContact};
use crate::model::Model;
use crate::ocp::terms::Effort;
use crate::ocp::{CostSum, CostTerm, Knot, Term};
use crate::scalar::Scalar;
use crate::solvers::sqp::{Derivatives, NlpProblem};
use crate::splines::BSpline;
use num_dual::DualSVec64;

mod codesign;
mod derivatives;

pub use codesign::{DesignedDeviceSts, DeviceDesign};

/// Directions of the local dual pass: the local inputs of one time (≤ 15).
const LOCAL: usize = 16;
type Dl = DualSVec64<LOCAL>;
/// Directions of the design's dual pass: a device's parameters (device D: 4).
pub const DESIGN: usize = 4;
type Dp = DualSVec64<DESIGN>;

/// The human at one time of the transcription.
pub struct PointState<T> {
    /// Human joint torques by inverse dynamics with the wrench on the hand (N·m).
    pub tau: [T; 5],
    /// The reaction force at the knee (world x, y; N): what an injured knee bounds.
    pub knee: [T; 2],
    /// Where the hand (the device's attachment) is (world, m).
    pub hand: [T; 2],
    /// Relative joint angles (rad), rates (rad/s) and accelerations (rad/s²).
    pub q: [T; 5],
    /// See `q`.
    pub v: [T; 5],
    /// See `q`.
    pub a: [T; 5],
    /// The closure's reach residual from [`Device::close`]: `≤ 0` where the arm can
    /// meet the device's closure (the lift's guide), `> 0` where it cannot (m).
    pub reach: T,
    /// The wrench the device applies to the hand, `(F_x, F_y, T_c)` (N, N, N·m).
    pub wrench: [T; 3],
    /// The seat's force on the hip (world x, y; N): zero without a seat and
    /// once the hip has left it.
    pub seat: [T; 2],
}

/// Where the zero-moment point must stay: `window` `[p_min, p_max]` (m, world
/// x) on the floor `y = ground_y` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support {
    /// `[p_min, p_max]` (m).
    pub window: [f64; 2],
    /// The floor's height (m, world y; below the ankle).
    pub ground_y: f64,
}

#[derive(Clone, Debug)]
/// Seed 000's transcription: cubic B-splines of the free absolute angles and
/// of the hand's wrench, the human's torques by inverse dynamics, Σ τ² on a grid,
/// the device's constraints on the hand (see the module doc).
pub struct DeviceStsProblem {
    /// The five-link human chain hinged at the ankle.
    pub model: Model,
    /// The cubic B-spline basis shared by every angle and wrench component.
    pub spline: BSpline,
    /// Times at which the dynamics, objective and path constraints are evaluated.
    pub grid: Vec<f64>,
    /// Absolute angles θ₁…θ₄ (rad) sitting and standing; θ₅ = π throughout.
    pub sit: [f64; 4],
    /// See `sit`.
    pub stand: [f64; 4],
    /// The device the hand holds.
    pub device: AnyDevice,
    /// The hip (end of the thigh) stays at or above this height (m).
    pub seat_y: f64,
    /// A compliant seat under the hip (a scene's `[chair]`): its force joins
    /// the inverse dynamics, so the seat, the floor and the device share the
    /// seated load as the motion asks; `None`: seed 000's problem, no seat.
    pub seat: Option<SeatContact>,
    /// The zero-moment point held inside `window` (m, world x) on the floor
    /// `y = ground_y` at every grid point: the base of support less a stated
    /// margin (a scene with a chair or a `balance_margin`); `None`: seed 000's
    /// problem, which has no balance constraint.
    pub support: Option<Support>,
    /// Relative joint ranges (rad) for the five coordinates.
    pub q_min: [f64; 5],
    /// See `q_min`.
    pub q_max: [f64; 5],
    /// Weight of Σ |F|² of the interaction wrench control points.
    pub wrench_regularisation: f64,
    /// Injured knee: bound (N) on both components of the knee reaction, at every
    /// grid point.
    pub knee_bound: Option<f64>,
    /// The human's torque limits: |τ_j| ≤ `tau_max[j]` (N·m) at every grid point;
    /// infinite for none.
    pub tau_max: [f64; 5],
    /// Largest change of an angle control point in one SQP step (rad; infinite
    /// for none).
    pub max_angle_step: f64,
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

    fn nc(&self) -> usize {
        self.spline.n_ctrl
    }
    /// θ₁…θ₄ less those the device's closure solves.
    pub fn free_angles(&self) -> usize {
        4 - self.device.dependent_angles()
    }
    /// Free interior control points per angle (the first and last three hold the
    /// end poses at rest).
    pub fn free_per_angle(&self) -> usize {
        self.nc() - 6
    }
    fn n_angle_vars(&self) -> usize {
        self.free_angles() * self.free_per_angle()
    }
    /// Offset of the wrench variables.
    pub fn wrench_offset(&self) -> usize {
        self.n_angle_vars()
    }
    /// Number of local inputs at one time: free angles, rates, accelerations, wrench.
    fn n_local(&self) -> usize {
        3 * self.free_angles() + 3
    }

    /// Control point `c` of free angle `j` (fixed at the ends).
    fn angle_point<T: Scalar>(&self, x: &[T], j: usize, c: usize) -> T {
        let nc = self.nc();
        if c < 3 {
            T::c(self.sit[j])
        } else if c >= nc - 3 {
            T::c(self.stand[j])
        } else {
            x[j * self.free_per_angle() + c - 3]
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

    /// The local inputs at `t` (free θ, θ̇, θ̈, then the wrench) into `z`, from the
    /// basis `(i0, ders)` of the spline at `t`.
    fn local_inputs<T: Scalar>(&self, x: &[T], basis: &(usize, Vec<Vec<f64>>), z: &mut [T]) {
        let (i0, ders) = basis;
        let nf = self.free_angles();
        let nc = self.nc();
        let o = self.wrench_offset();
        for v in z.iter_mut() {
            *v = T::c(0.0);
        }
        for (b, _) in ders[0].iter().enumerate() {
            let c = i0 + b;
            for j in 0..nf {
                let p = self.angle_point(x, j, c);
                for d in 0..3 {
                    z[d * nf + j] += p * ders[d][b];
                }
            }
            for k in 0..3 {
                z[3 * nf + k] += x[o + k * nc + c] * ders[0][b];
            }
        }
    }

    /// The state at one time from its local inputs `z`; leaves the inverse
    /// dynamics in `data`.
    fn state_from_local<T: Scalar>(&self, data: &mut Data<T>, z: &[T]) -> PointState<T> {
        let nf = self.free_angles();
        let mut th = [T::c(0.0); 5];
        let mut thd = [T::c(0.0); 5];
        let mut thdd = [T::c(0.0); 5];
        for j in 0..nf {
            th[j] = z[j];
            thd[j] = z[nf + j];
            thdd[j] = z[2 * nf + j];
        }
        th[4] = T::c(std::f64::consts::PI);
        // the angles the device's closure fixes (the lift's θ₄), and its reach
        let reach = self.device.close(&self.model, &mut th, &mut thd, &mut thdd);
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
        let w = [z[3 * nf], z[3 * nf + 1], z[3 * nf + 2]];
        let at = self.device.attachment(&self.model);
        let f = ExternalForce {
            body: at.body,
            point: at.point,
            force: [w[0], w[1]],
            moment: w[2],
        };
        let seat = self.seat.map(|s| s.external(&self.model, data, &q, &v));
        let seat_force = seat.map_or([T::zero(), T::zero()], |s| s.force);
        let fext = [f, seat.unwrap_or(ExternalForce::none())];
        let tau = dynamics::rnea_with_fext(
            &self.model,
            data,
            &q,
            &v,
            &a,
            &fext[..1 + usize::from(seat.is_some())],
        );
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
            seat: seat_force,
        }
    }

    /// Everything at `t`: relative coordinates, rates, accelerations, torques,
    /// the knee reaction (force on the thigh from the shank), the hand and the
    /// closure residual.
    pub fn state<T: Scalar>(&self, data: &mut Data<T>, x: &[T], t: f64) -> PointState<T> {
        let basis = self.spline.basis(t, 2);
        let mut z = vec![T::c(0.0); self.n_local()];
        self.local_inputs(x, &basis, &mut z);
        self.state_from_local(data, &z)
    }

    /// θ, θ̇, θ̈ (absolute, five links) at time `t`, and the device's closure
    /// residual (`> 0` where the lift's guide cannot be met: the arm cannot reach).
    pub fn absolute<T: Scalar>(&self, x: &[T], t: f64) -> ([T; 5], [T; 5], [T; 5], T) {
        let mut data = Data::new(&self.model);
        let s = self.state(&mut data, x, t);
        let (mut th, mut thd, mut thdd) = ([T::c(0.0); 5], [T::c(0.0); 5], [T::c(0.0); 5]);
        for j in 0..5 {
            th[j] = s.q[j] + if j > 0 { th[j - 1] } else { T::c(0.0) };
            thd[j] = s.v[j] + if j > 0 { thd[j - 1] } else { T::c(0.0) };
            thdd[j] = s.a[j] + if j > 0 { thdd[j - 1] } else { T::c(0.0) };
        }
        (th, thd, thdd, s.reach)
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

    /// Human torques, the knee reaction (force on the thigh from the shank), the
    /// hand position, the relative coordinates and the closure residual at `t`.
    pub fn dynamics_at<T: Scalar>(
        &self,
        data: &mut Data<T>,
        x: &[T],
        t: f64,
    ) -> ([T; 5], [T; 2], [T; 2], [T; 5], T) {
        let s = self.state(data, x, t);
        (s.tau, s.knee, s.hand, s.q, s.reach)
    }

    /// The cost's residuals at grid point `k` (`cost.dim()` values, each times
    /// √weight) into `r`, from the state `st` whose inverse dynamics is in `data`.
    fn cost_residuals<T: Scalar>(
        &self,
        data: &mut Data<T>,
        st: &PointState<T>,
        k: usize,
        r: &mut [T],
    ) {
        let at = self.device.attachment(&self.model);
        let mut knot = Knot::new(&self.model, data, &st.q, &st.v).with_computed(true, true);
        knot.k = k;
        knot.time = self.grid[k];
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

    /// Joints with a torque limit.
    fn limited(&self) -> impl Iterator<Item = usize> + '_ {
        (0..5).filter(|&j| self.tau_max[j].is_finite())
    }

    /// Inequalities at one grid point (`≤ 0` when met), into `ci` (`per_point`
    /// values): the seat, the joint ranges, the device's, the knee reaction, the
    /// torque limits.
    fn point_inequalities<T: Scalar>(
        &self,
        data: &Data<T>,
        st: &PointState<T>,
        design: &[T],
        ci: &mut [T],
    ) {
        // seat: the hip no lower than the seat
        let hip = dynamics::point_position(data, 1, [self.model.bodies[1].length, 0.0]);
        ci[0] = -hip[1] + self.seat_y;
        let mut r = 1;
        for j in 0..5 {
            ci[r] = st.q[j] - self.q_max[j];
            ci[r + 1] = -st.q[j] + self.q_min[j];
            r += 2;
        }
        let np = self.device.n_path();
        if design.is_empty() {
            self.device.path(st.hand, st.reach, &mut ci[r..r + np]);
        } else {
            self.device
                .path_designed(st.hand, st.reach, design, &mut ci[r..r + np]);
        }
        r += np;
        if let Some(b) = self.knee_bound {
            for c in 0..2 {
                ci[r] = st.knee[c] - b;
                ci[r + 1] = -st.knee[c] - b;
                r += 2;
            }
        }
        for j in self.limited() {
            ci[r] = st.tau[j] - self.tau_max[j];
            ci[r + 1] = -st.tau[j] - self.tau_max[j];
            r += 2;
        }
        if let Some(s) = &self.support {
            // p_min ≤ (n + f_x y_g) / f_y ≤ p_max, multiplied out by f_y (which
            // both rows then keep ≥ 0): the floor's moment about the window's ends
            let g = dynamics::ground_reaction(&self.model, data);
            let m = g.n + g.fx * s.ground_y;
            ci[r] = m - g.fy * s.window[1];
            ci[r + 1] = g.fy * s.window[0] - m;
        }
    }

    /// Whether the seat, joint ranges and device inequalities hold at every grid
    /// point (those that do not depend on the wrench): a start of the global search.
    pub fn kinematically_feasible(&self, x: &[f64]) -> bool {
        let mut data = Data::new(&self.model);
        let nk = 11 + self.device.n_path();
        let mut ci = vec![0.0; self.per_point()];
        self.grid.iter().all(|&t| {
            let st = self.state(&mut data, x, t);
            self.point_inequalities(&data, &st, &[], &mut ci);
            ci[..nk].iter().all(|v| *v <= 0.0)
        })
    }

    /// Row of the device's first path inequality within a grid point's (after
    /// the seat and the ten joint-range rows).
    const PATH_ROW: usize = 11;

    /// Inequalities per grid point.
    pub fn per_point(&self) -> usize {
        1 + 10
            + self.device.n_path()
            + if self.knee_bound.is_some() { 4 } else { 0 }
            + 2 * self.limited().count()
            + if self.support.is_some() { 2 } else { 0 }
    }

    /// The interior knots, where the device's equalities (the lift's guide at the
    /// knots) are imposed.
    fn interior_knots(&self) -> Vec<f64> {
        let k = self.spline.breakpoints();
        k[1..k.len() - 1].to_vec()
    }
}

impl NlpProblem for DeviceStsProblem {
    type Scratch<T: Scalar> = Data<T>;
    fn scratch<T: Scalar>(&self) -> Data<T> {
        Data::new(&self.model)
    }
    fn n(&self) -> usize {
        self.n_angle_vars() + 3 * self.nc()
    }
    fn n_eq(&self) -> usize {
        // the device's at the interior knots (the lift's guide)
        self.device.n_knot() * self.interior_knots().len()
    }
    fn n_ineq(&self) -> usize {
        self.per_point() * self.grid.len()
    }
    fn bounds(&self, _lo: &mut [f64], _hi: &mut [f64]) {}
    fn evaluate<T: Scalar>(&self, data: &mut Data<T>, x: &[T], ce: &mut [T], ci: &mut [T]) -> T {
        let mut r = vec![T::c(0.0); self.n_residuals()];
        self.all_outputs(data, x, &[], &mut r, ce, ci);
        r.iter().fold(T::c(0.0), |a, v| a + *v * *v)
    }
    fn constraints<T: Scalar>(&self, data: &mut Data<T>, x: &[T], ce: &mut [T], ci: &mut [T]) {
        self.all_outputs(data, x, &[], &mut [], ce, ci);
    }
    fn n_residuals(&self) -> usize {
        self.cost.dim() * self.grid.len() + 3 * self.nc()
    }
    /// The objective as least squares: the cost's residuals on the grid (by
    /// default every τ), and √w·F of the wrench.
    fn residuals<T: Scalar>(&self, data: &mut Data<T>, x: &[T], r: &mut [T]) {
        self.all_outputs(data, x, &[], r, &mut [], &mut []);
    }
    /// Angle control points move at most `max_angle_step` (rad) per step; the
    /// wrench freely (the torques are affine in it).
    fn step_limits(&self, limits: &mut [f64]) {
        let o = self.wrench_offset();
        for (i, v) in limits.iter_mut().enumerate() {
            *v = if i < o {
                self.max_angle_step
            } else {
                f64::INFINITY
            };
        }
    }
    /// Local dual passes chained with the spline basis (module docs).
    fn derivatives(&self, x: &[f64]) -> Option<Derivatives> {
        self.derivatives_with(x, 0, 0)
    }
}
