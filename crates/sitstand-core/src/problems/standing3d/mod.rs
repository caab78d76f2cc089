//! Seed 001's cost functional weights (eqs. 4-11, from Table 2 in
//! [`crate::papers::kuzelicki2005`]) and its optimisation.
//!
//! Coordinates are numbered as the paper numbers them (1-based there, 0-based here):
//! τ₁ right ankle flexion, τ₂, τ₃ its other axes, τ₄ right knee, τ₅ right hip
//! flexion, τ₆, τ₇ its other axes, τ₈, τ₉ left hip rotation and adduction, τ₁₀ left
//! hip flexion, τ₁₁ left knee; λ = (f_x, f_y, f_z, m_x, m_y, m_z) in ground axes.
//! The cost is C = (1/T)∫(C₁ + T²C₂ + C₃) dt with C₁ = τᵀE_ττ + λ_LᵀE_λλ_L,
//! C₂ = τ̇ᵀD_ττ̇ + λ̇_LᵀD_λλ̇_L, C₃ = (λ_L − λ_R)ᵀS(λ_L − λ_R).
//!
//! The cost is composed of named terms ([`Standing3dProblem::cost`]): seed 001's
//! C₁, C₂ and C₃ as [`Term3d`](crate::ocp::Term3d) residuals over a
//! [`Knot3d`](crate::ocp::Knot3d) (the grid point's τ and
//! ankle wrenches, from the inverse dynamics with λ_L), stacked by the same
//! [`CostSum`](crate::ocp::CostSum) as the planar problems, with Table 2's diagonals as element
//! weights; the closure c(q) = 0 is the named equality of
//! [`Standing3dProblem::closure_constraints`].

// Tables 1 and 2 are data, in `papers`; re-exported here for the code (scenario
// validation, tests) that reads them through the problem.
pub use crate::papers::kuzelicki2005::{SUBJECTS, Table2Row, table2};

mod closure;
mod nlp;
mod poses;
mod weights;

pub use poses::{Unreachable, centre_of_mass, default_bounds, default_poses, project_pose};
pub use weights::{Weights3d, amputee, intact};

use crate::dynamics::spatial3d::{self, Data3, Wrench3};
use crate::model::human3d::FiveSegment3d;
use crate::scalar::Scalar;
use crate::solvers::sqp::NlpProblem;
use crate::splines::BSpline;

/// What acts at the left ankle, the chain's free end.
#[derive(Clone, Debug, PartialEq)]
pub enum LeftAnkle {
    /// Intact (eq. 3): the six components of λ_L in ground axes are splines.
    Intact,
    /// A passive prosthesis (eqs. 8-9): no moment at the ankle and no knee torque.
    /// Two force components are splines fixed at both ends: along the shank (its
    /// local y, from knee to ankle: seed 001's x₁₁) and along the knee axis (local
    /// z, pointing laterally: z₁₁). The third, across the shank in the sagittal
    /// plane (local x: y₁₁), is found by inverse dynamics as the one that makes the
    /// prosthetic knee torque zero.
    Prosthesis {
        /// The two spline components `[along, lateral]` at seat-off (N), measured
        /// in seed 001 (eq. 9).
        start: [f64; 2],
        /// The same standing (N).
        end: [f64; 2],
    },
}

impl LeftAnkle {
    /// How many λ_L components are splines.
    pub fn n_components(&self) -> usize {
        match self {
            LeftAnkle::Intact => 6,
            LeftAnkle::Prosthesis { .. } => 2,
        }
    }
}

/// How the left ankle is held at its place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Closure {
    /// c(q) = 0 at the collocation points (seed 001's transcription): all eleven
    /// coordinates are splines.
    Collocation,
    /// At every instant: the three coordinates of [`DEPENDENT`] follow from the
    /// other eight by Newton's method on c(q) = 0, their rates from J q̇ = 0 and
    /// their accelerations from J q̈ + J̇q̇ = 0; only their bounds remain, on the grid.
    Exact,
}

/// The coordinates [`Closure::Exact`] solves for: right ankle adduction (it moves
/// the left ankle up and down), left hip adduction (sideways) and left hip flexion
/// (fore and aft). Their 3 × 3 Jacobian stays regular from sitting to standing,
/// straight knees included, where the left leg alone could not move its ankle
/// along itself.
pub const DEPENDENT: [usize; 3] = [1, 8, 9];

/// One instant of a solution.
#[derive(Clone, Copy, Debug)]
pub struct Sample3<T> {
    /// Joint torques (N m).
    pub tau: [T; 11],
    /// The ground's wrench on the right and the left ankle: force, then moment
    /// about the ankle, ground axes.
    pub lambda_r: [T; 6],
    /// See `lambda_r`.
    pub lambda_l: [T; 6],
    /// Where the left ankle is.
    pub left_ankle: [T; 3],
}

/// Seed 001's optimisation (eq. 3 with the cost above): quintic B-splines for the
/// eleven coordinates (values and rates fixed at both ends) and for the spline
/// components of the left-ankle wrench λ_L (see [`LeftAnkle`]); τ by inverse
/// dynamics with λ_L applied at the left ankle; λ_R from the base reaction; the
/// closure at collocation points, the joint bounds on the control points. τ̇ is
/// the difference quotient of τ between grid points. `weights` should match
/// `left_ankle` ([`intact`] has six λ weights, [`amputee`] two); a missing
/// weight counts as zero.
#[derive(Clone, Debug)]
pub struct Standing3dProblem {
    /// The five-segment 3D chain from the right ankle to the left ankle.
    pub chain: FiveSegment3d,
    /// The quintic B-spline basis of every coordinate and λ_L component; its span is the rise [t₀, t_F].
    pub spline: BSpline,
    /// Where the cost is sampled (equal weights, τ̇ between neighbours).
    pub grid: Vec<f64>,
    /// Where the closure c(q) = 0 is imposed with [`Closure::Collocation`] (the
    /// scenario's `collocation_points`, the grid by default); unused when exact.
    pub collocation: Vec<f64>,
    /// The seated pose at seat-off (rad), at rest.
    pub q0: [f64; 11],
    /// The standing pose (rad), at rest.
    pub qf: [f64; 11],
    /// Table 2's diagonal weights, built by [`intact`] or [`amputee`].
    pub weights: Weights3d,
    /// What acts at the left ankle: an intact ankle's six splines or the prosthesis.
    pub left_ankle: LeftAnkle,
    /// How the left ankle is held at its place.
    pub closure: Closure,
    /// Where the left ankle stands (world, m): c(q) = 0 holds it there.
    pub left_ankle_world: [f64; 3],
    /// Lower joint bounds (rad), imposed on the control points.
    pub q_min: [f64; 11],
    /// Upper joint bounds (rad).
    pub q_max: [f64; 11],
    /// `|τ_j| ≤ tau_max[j]` (N·m) on the grid, for the finite entries: a subject's
    /// strength as bounds, not as a cost; `None` for no limit.
    pub tau_max: Option<[f64; 11]>,
}

impl Standing3dProblem {
    /// The coordinates with a finite torque limit.
    pub fn limited(&self) -> Vec<usize> {
        self.tau_max
            .map_or(vec![], |l| (0..11).filter(|&j| l[j].is_finite()).collect())
    }
    /// The closure's inequality rows (exact closure: the dependent coordinates'
    /// bounds on the grid); the torque limits follow them.
    fn n_ineq_closure(&self) -> usize {
        match self.closure {
            Closure::Collocation => 0,
            Closure::Exact => 6 * self.grid.len(),
        }
    }
    /// `τ_j / τ_max,j − 1 ≤ 0` and `−τ_j / τ_max,j − 1 ≤ 0` at every grid point:
    /// dimensionless rows, so that a 40 N·m knee and a 300 N·m hip weigh alike.
    fn torque_rows<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], ci: &mut [T]) {
        let (Some(l), limited) = (self.tau_max, self.limited()) else {
            return;
        };
        let mut r = 0;
        for &t in &self.grid {
            let tau = self.dynamics_at(d, x, t).tau;
            for &j in &limited {
                ci[r] = tau[j] / T::c(l[j]) - T::c(1.0);
                ci[r + 1] = -tau[j] / T::c(l[j]) - T::c(1.0);
                r += 2;
            }
        }
    }
    fn free(&self) -> usize {
        self.spline.n_ctrl - 4
    }
    /// Index of the first λ_L control point in the variables (after the coordinates').
    pub fn lambda_offset(&self) -> usize {
        self.splined().len() * self.free()
    }
    /// The coordinates that are splines.
    pub fn splined(&self) -> Vec<usize> {
        (0..11)
            .filter(|j| self.closure == Closure::Collocation || !DEPENDENT.contains(j))
            .collect()
    }
    /// Σ of the free control points' basis functions at `t` (1 inside, 0 at the
    /// ends, where the poses fix q).
    pub fn free_share(&self, t: f64) -> f64 {
        let n = self.spline.n_ctrl;
        let (i0, ders) = self.spline.basis(t, 0);
        ders[0]
            .iter()
            .enumerate()
            .filter(|(k, _)| (2..n - 2).contains(&(i0 + k)))
            .map(|(_, b)| b)
            .sum()
    }
    /// Free control points of each λ_L spline.
    fn lambda_free(&self) -> usize {
        match self.left_ankle {
            LeftAnkle::Intact => self.spline.n_ctrl,
            LeftAnkle::Prosthesis { .. } => self.spline.n_ctrl - 2,
        }
    }
    /// Control points of coordinate `j`, the `k`-th spline.
    fn ctrl<T: Scalar>(&self, x: &[T], k: usize, j: usize, out: &mut [T]) {
        let n = self.spline.n_ctrl;
        let f = self.free();
        out[0] = T::c(self.q0[j]);
        out[1] = T::c(self.q0[j]);
        out[n - 2] = T::c(self.qf[j]);
        out[n - 1] = T::c(self.qf[j]);
        for i in 0..f {
            out[2 + i] = x[k * f + i];
        }
    }
    fn lambda_ctrl<T: Scalar>(&self, x: &[T], k: usize, out: &mut [T]) {
        let n = self.spline.n_ctrl;
        let lf = self.lambda_free();
        let o = self.lambda_offset() + k * lf;
        match &self.left_ankle {
            LeftAnkle::Intact => out[..n].copy_from_slice(&x[o..o + n]),
            LeftAnkle::Prosthesis { start, end } => {
                // clamped splines take their end control points' values
                out[0] = T::c(start[k]);
                out[n - 1] = T::c(end[k]);
                out[1..n - 1].copy_from_slice(&x[o..o + lf]);
            }
        }
    }
    /// Straight lines between the poses; λ_L zero (intact) or straight between
    /// its fixed ends (prosthesis).
    pub fn initial_guess(&self) -> Vec<f64> {
        let f = self.free();
        let mut x = vec![0.0; self.n()];
        for (k, j) in self.splined().into_iter().enumerate() {
            for i in 0..f {
                let s = (i + 1) as f64 / (f + 1) as f64;
                x[k * f + i] = self.q0[j] + s * (self.qf[j] - self.q0[j]);
            }
        }
        if let LeftAnkle::Prosthesis { start, end } = &self.left_ankle {
            let lf = self.lambda_free();
            for k in 0..2 {
                for i in 0..lf {
                    let s = (i + 1) as f64 / (lf + 1) as f64;
                    x[self.lambda_offset() + k * lf + i] = start[k] + s * (end[k] - start[k]);
                }
            }
        }
        x
    }
    /// q, q̇, q̈ and the spline components of λ_L with their rates at `t` (the
    /// prosthesis uses the first two of six).
    pub fn state<T: Scalar>(&self, x: &[T], t: f64) -> ([[T; 11]; 3], [[T; 6]; 2]) {
        let n = self.spline.n_ctrl;
        let mut buf = [T::c(0.0); 32];
        let mut heap = Vec::new();
        let c = if n <= buf.len() {
            &mut buf[..n]
        } else {
            heap.resize(n, T::c(0.0));
            &mut heap[..]
        };
        // the basis once for all thirteen curves
        let (i0, ders) = self.spline.basis(t, 2);
        let at = |c: &[T], d: usize| {
            ders[d]
                .iter()
                .enumerate()
                .fold(T::c(0.0), |a, (k, w)| a + c[i0 + k] * *w)
        };
        let mut q = [[T::c(0.0); 11]; 3];
        for (k, j) in self.splined().into_iter().enumerate() {
            self.ctrl(x, k, j, c);
            for d in 0..3 {
                q[d][j] = at(c, d);
            }
        }
        if self.closure == Closure::Exact && !self.solve_dependent(&mut q, t) {
            q = [[T::c(f64::NAN); 11]; 3];
        }
        let mut l = [[T::c(0.0); 6]; 2];
        for k in 0..self.left_ankle.n_components() {
            self.lambda_ctrl(x, k, c);
            for d in 0..2 {
                l[d][k] = at(c, d);
            }
        }
        (q, l)
    }

    /// τ, both ankle wrenches and the left ankle's position at `t`.
    pub fn dynamics_at<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], t: f64) -> Sample3<T> {
        let (q, l) = self.state(x, t);
        self.dynamics_of(d, &q, &l[0])
    }
    /// The same from a state given by [`Self::state`].
    fn dynamics_of<T: Scalar>(&self, d: &mut Data3<T>, q: &[[T; 11]; 3], l: &[T; 6]) -> Sample3<T> {
        let [q, qd, qdd] = q;
        let m = &self.chain.model;
        let (body, point) = (self.chain.left_shank, self.chain.left_ankle);
        let mut tau = [T::c(0.0); 11];
        let (force, moment, base) = match self.left_ankle {
            LeftAnkle::Intact => {
                let w = Wrench3 {
                    body,
                    point,
                    force: [l[0], l[1], l[2]],
                    moment: [l[3], l[4], l[5]],
                };
                tau.copy_from_slice(spatial3d::rnea_with_fext(m, d, q, qd, qdd, &[w]));
                (
                    [l[0], l[1], l[2]],
                    [l[3], l[4], l[5]],
                    spatial3d::base_wrench(m, d),
                )
            }
            LeftAnkle::Prosthesis { .. } => {
                // one RNEA without the ankle force, then its two parts as Jᵀf: the
                // known one and a unit force across the shank, scaled so that the
                // prosthetic knee (the last joint) carries no torque
                tau.copy_from_slice(spatial3d::rnea(m, d, q, qd, qdd));
                let mut base = spatial3d::base_wrench(m, d);
                let r = d.rotation[body];
                let col = |c: usize| [r[0][c], r[1][c], r[2][c]];
                let (ex, ey, ez) = (col(0), col(1), col(2));
                let known: [T; 3] = std::array::from_fn(|i| ey[i] * l[0] + ez[i] * l[1]);
                let mut gk = [T::c(0.0); 11];
                let mut ge = [T::c(0.0); 11];
                let wk = spatial3d::point_force_generalised(m, d, body, point, known, &mut gk);
                let we = spatial3d::point_force_generalised(m, d, body, point, ex, &mut ge);
                let knee = 10;
                let across = (tau[knee] - gk[knee]) / ge[knee];
                for i in 0..11 {
                    tau[i] = tau[i] - gk[i] - ge[i] * across;
                }
                for i in 0..3 {
                    base.top[i] = base.top[i] - wk.top[i] - we.top[i] * across;
                    base.bottom[i] = base.bottom[i] - wk.bottom[i] - we.bottom[i] * across;
                }
                let f: [T; 3] = std::array::from_fn(|i| known[i] + ex[i] * across);
                (f, [T::c(0.0); 3], base)
            }
        };
        // about the right ankle (0, 0, w): m_R = n_O − p × f
        let pz = T::c(self.chain.half_hip_width);
        let f = base.bottom;
        let mr = [
            base.top[0] + pz * f[1],
            base.top[1] - pz * f[0],
            base.top[2],
        ];
        let la = spatial3d::point_position(d, body, point);
        Sample3 {
            tau,
            lambda_r: [f[0], f[1], f[2], mr[0], mr[1], mr[2]],
            lambda_l: [
                force[0], force[1], force[2], moment[0], moment[1], moment[2],
            ],
            left_ankle: la,
        }
    }
}
