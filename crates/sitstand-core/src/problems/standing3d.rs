//! Seed 001's cost functional weights (eqs. 4-11, from Table 2 in
//! [`crate::papers::kuzelicki2005`]) and its optimisation.
//!
//! Coordinates are numbered as the paper numbers them (1-based there, 0-based here):
//! τ₁ right ankle flexion, τ₂, τ₃ its other axes, τ₄ right knee, τ₅ right hip
//! flexion, τ₆, τ₇ its other axes, τ₈, τ₉ left hip rotation and adduction, τ₁₀ left
//! hip flexion, τ₁₁ left knee; λ = (f_x, f_y, f_z, m_x, m_y, m_z) in ground axes.
//! The cost is C = (1/T)∫(C₁ + T²C₂ + C₃) dt with C₁ = τᵀE_ττ + λ_LᵀE_λλ_L,
//! C₂ = τ̇ᵀD_ττ̇ + λ̇_LᵀD_λλ̇_L, C₃ = (λ_L − λ_R)ᵀS(λ_L − λ_R).

// Tables 1 and 2 are data, in `papers`; re-exported here for the code (scenario
// validation, tests) that reads them through the problem.
pub use crate::papers::kuzelicki2005::{SUBJECTS, Table2Row, table2};

/// The diagonal weight matrices.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights3d {
    /// E_τ: the effort weights of the eleven joint torques (C₁), per (N·m)².
    pub e_tau: [f64; 11],
    /// D_τ: the torque-rate weights (C₂), per (N·m/s)².
    pub d_tau: [f64; 11],
    /// Over the six components of λ_L (intact) or its two optimised ones (amputee: x₁₁, z₁₁).
    pub e_lambda: Vec<f64>,
    /// D_λ: the rate weights of the same components (C₂).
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

use crate::dynamics::spatial3d::{self, Data3, Model3, Wrench3};
use crate::model::human3d::FiveSegment3d;
use crate::ocp::{ConstraintManager, CostSum, CostTerm, Knot3d, Term3d};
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

/// The left ankle's position rows of a 6 × 11 frame Jacobian, in the columns of
/// [`DEPENDENT`].
fn dependent_block<T: Scalar>(jac: &[T; 66]) -> [[T; 3]; 3] {
    std::array::from_fn(|c| std::array::from_fn(|k| jac[(3 + c) * 11 + DEPENDENT[k]]))
}

/// `A x = b` for 3 × 3, by Cramer's rule; `None` when nearly singular.
fn solve3<T: Scalar>(a: &[[T; 3]; 3], b: &[T; 3]) -> Option<[T; 3]> {
    let det3 = |m: &[[T; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(a);
    if !(d.val().abs() > 1e-12) {
        return None;
    }
    Some(std::array::from_fn(|c| {
        let mut m = *a;
        for r in 0..3 {
            m[r][c] = b[r];
        }
        det3(&m) / d
    }))
}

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
    /// [`Closure::Exact`]: fill in the dependent coordinates, rates and
    /// accelerations. Newton's method in f64 from the straight line between the
    /// poses (steps capped at 0.25 rad), then one Newton step in `T`, which carries
    /// the exact derivatives of the root (implicit function theorem). `false` if
    /// Newton does not converge, ends more than a radian from the straight line
    /// (another branch), or meets a singular Jacobian.
    fn solve_dependent<T: Scalar>(&self, q: &mut [[T; 11]; 3], t: f64) -> bool {
        let m = &self.chain.model;
        let (body, point) = (self.chain.left_shank, self.chain.left_ankle);
        let target = self.left_ankle_world;
        let s = (t - self.spline.t0) / (self.spline.t1 - self.spline.t0);
        let mut qv: [f64; 11] = std::array::from_fn(|j| q[0][j].val());
        for &j in &DEPENDENT {
            qv[j] = self.q0[j] + s * (self.qf[j] - self.q0[j]);
        }
        let mut df = Data3::<f64>::new(m);
        let mut jac = [0.0; 66];
        let mut converged = false;
        for _ in 0..60 {
            spatial3d::forward_kinematics(m, &mut df, &qv);
            let la = spatial3d::point_position(&df, body, point);
            let r: [f64; 3] = std::array::from_fn(|c| la[c] - target[c]);
            if r.iter().all(|v| v.abs() < 1e-13) {
                converged = true;
                break;
            }
            spatial3d::frame_jacobian(m, &df, body, point, &mut jac);
            let a = dependent_block(&jac);
            let Some(step) = solve3(&a, &r) else {
                return false;
            };
            // damped: at most 0.25 rad a step, so that Newton stays on the branch
            // it starts on instead of leaping to a far root
            let big = step.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let scale = if big > 0.25 { 0.25 / big } else { 1.0 };
            for k in 0..3 {
                qv[DEPENDENT[k]] -= scale * step[k];
            }
        }
        // a root more than a radian from the straight line is another branch
        if !converged
            || DEPENDENT
                .iter()
                .any(|&j| (qv[j] - (self.q0[j] + s * (self.qf[j] - self.q0[j]))).abs() > 1.0)
        {
            return false;
        }
        // one Newton step in T from the f64 root
        for &j in &DEPENDENT {
            q[0][j] = T::c(qv[j]);
        }
        let mut d = Data3::<T>::new(m);
        let mut jt = [T::c(0.0); 66];
        spatial3d::forward_kinematics(m, &mut d, &q[0]);
        let la = spatial3d::point_position(&d, body, point);
        spatial3d::frame_jacobian(m, &d, body, point, &mut jt);
        let r: [T; 3] = std::array::from_fn(|c| la[c] - T::c(target[c]));
        let Some(step) = solve3(&dependent_block(&jt), &r) else {
            return false;
        };
        for k in 0..3 {
            q[0][DEPENDENT[k]] -= step[k];
        }
        // rates and accelerations at the root: J q̇ = 0, J q̈ + J̇q̇ = 0
        spatial3d::forward_kinematics(m, &mut d, &q[0]);
        spatial3d::frame_jacobian(m, &d, body, point, &mut jt);
        let a = dependent_block(&jt);
        for &j in &DEPENDENT {
            q[1][j] = T::c(0.0);
            q[2][j] = T::c(0.0);
        }
        let lin = |jt: &[T; 66], v: &[T; 11]| -> [T; 3] {
            std::array::from_fn(|c| {
                (0..11).fold(T::c(0.0), |acc, j| acc + jt[(3 + c) * 11 + j] * v[j])
            })
        };
        let v = lin(&jt, &q[1]);
        let Some(vd) = solve3(&a, &v) else {
            return false;
        };
        for k in 0..3 {
            q[1][DEPENDENT[k]] = -vd[k];
        }
        let bias = spatial3d::point_bias_acceleration(m, &mut d, body, point, &q[0], &q[1]);
        let acc = lin(&jt, &q[2]);
        let rhs: [T; 3] = std::array::from_fn(|c| acc[c] + bias[c]);
        let Some(ad) = solve3(&a, &rhs) else {
            return false;
        };
        for k in 0..3 {
            q[2][DEPENDENT[k]] = -ad[k];
        }
        true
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

/// The name of C₂'s torque-rate term, which the first grid point lacks.
const TORQUE_RATE: &str = "torque_rate";

impl Standing3dProblem {
    /// Seed 001's cost functional as named terms, in the order of its residual
    /// rows at a grid point: `effort` (C₁'s τᵀE_ττ), `ankle_load` (C₁'s
    /// λ_LᵀE_λλ_L), `ankle_load_rate` (T²C₂'s λ̇_LᵀD_λλ̇_L), `leg_symmetry` (C₃,
    /// intact only) and `torque_rate` (T²C₂'s τ̇ᵀD_ττ̇, from the second grid point).
    /// Table 2's diagonal weights are the element weights and T² the rate terms'
    /// weight; the transcription scales each grid point by Δt/T. A λ weight
    /// missing from `weights` counts as zero.
    pub fn cost(&self) -> CostSum<Term3d> {
        let w = &self.weights;
        let n = self.left_ankle.n_components();
        let tt = self.spline.t1 - self.spline.t0;
        let padded = |v: &[f64]| (0..n).map(|k| v.get(k).copied().unwrap_or(0.0)).collect();
        let mut terms = vec![
            CostTerm::new("effort", Term3d::JointTorques, 1.0)
                .with_element_weights(w.e_tau.to_vec()),
            CostTerm::new("ankle_load", Term3d::AnkleLoad { n }, 1.0)
                .with_element_weights(padded(&w.e_lambda)),
            CostTerm::new("ankle_load_rate", Term3d::AnkleLoadRate { n }, tt * tt)
                .with_element_weights(padded(&w.d_lambda)),
        ];
        if n == 6 {
            terms.push(
                CostTerm::new("leg_symmetry", Term3d::LegSymmetry, 1.0)
                    .with_element_weights(w.s.to_vec()),
            );
        }
        terms.push(
            CostTerm::new(TORQUE_RATE, Term3d::TorqueRate, tt * tt)
                .with_element_weights(w.d_tau.to_vec()),
        );
        let mut cost = CostSum::new();
        for t in terms {
            // Table 2's weights (eqs. 4-11) are finite and not negative
            if let Err(e) = cost.add(t) {
                panic!("standing3d cost: {e}");
            }
        }
        cost
    }

    /// The closure c(q) = 0 of eq. 3 as a named equality, `ankle_closure`: the left
    /// ankle at [`Self::left_ankle_world`]. [`Closure::Collocation`] imposes it at
    /// the collocation points; [`Closure::Exact`] solves it inside [`Self::state`].
    pub fn closure_constraints(&self) -> ConstraintManager<Term3d> {
        let mut c = ConstraintManager::new();
        let target = self.left_ankle_world;
        if let Err(e) = c.add_equality("ankle_closure", Term3d::AnkleClosure { target }) {
            panic!("standing3d closure: {e}");
        }
        c
    }
}

impl NlpProblem for Standing3dProblem {
    type Scratch<T: Scalar> = Data3<T>;
    fn scratch<T: Scalar>(&self) -> Data3<T> {
        Data3::new(&self.chain.model)
    }
    fn n(&self) -> usize {
        self.lambda_offset() + self.left_ankle.n_components() * self.lambda_free()
    }
    fn n_eq(&self) -> usize {
        match self.closure {
            Closure::Collocation => 3 * self.collocation.len(),
            Closure::Exact => 0,
        }
    }
    fn n_ineq(&self) -> usize {
        self.n_ineq_closure() + 2 * self.limited().len() * self.grid.len()
    }
    /// The joint bounds on the control points: a B-spline lies in the convex hull
    /// of its control points, so q(t) keeps them at every t, not only on the grid.
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        let f = self.free();
        for (k, j) in self.splined().into_iter().enumerate() {
            for i in 0..f {
                lo[k * f + i] = self.q_min[j];
                hi[k * f + i] = self.q_max[j];
            }
        }
    }
    fn evaluate<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], ce: &mut [T], ci: &mut [T]) -> T {
        let mut r = vec![T::c(0.0); self.n_residuals()];
        self.residuals(d, x, &mut r);
        self.constraints(d, x, ce, ci);
        r.iter().fold(T::c(0.0), |a, v| a + *v * *v)
    }
    fn constraints<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], ce: &mut [T], ci: &mut [T]) {
        let (ci, ci_tau) = ci.split_at_mut(self.n_ineq_closure());
        self.torque_rows(d, x, ci_tau);
        if self.closure == Closure::Exact {
            for (k, &t) in self.grid.iter().enumerate() {
                let ([q, ..], _) = self.state(x, t);
                for (i, &j) in DEPENDENT.iter().enumerate() {
                    ci[6 * k + 2 * i] = q[j] - self.q_max[j];
                    ci[6 * k + 2 * i + 1] = -q[j] + self.q_min[j];
                }
            }
            return;
        }
        let closure = self.closure_constraints();
        for (k, &t) in self.collocation.iter().enumerate() {
            let ([q, ..], _) = self.state(x, t);
            let mut knot = Knot3d::new(&self.chain, d, &q);
            knot.k = k;
            let row = &mut ce[3 * k..3 * k + 3];
            closure.equality_values(&mut knot, row);
            // scaled by the free control points' share of q(t) there: near the
            // fixed ends the closure moves little with them, and unscaled rows would
            // take huge multipliers (and a merit function that refuses every step)
            let wk = self.free_share(t);
            let sc = if wk > 1e-6 { 1.0 / wk } else { 1.0 };
            for v in row {
                *v *= sc;
            }
        }
    }
    fn n_residuals(&self) -> usize {
        // the first grid point has no torque rate (no previous point)
        let mut cost = self.cost();
        let all = cost.dim();
        cost.set_active(TORQUE_RATE, false);
        cost.dim() + (self.grid.len() - 1) * all
    }
    fn residuals<T: Scalar>(&self, d: &mut Data3<T>, x: &[T], r: &mut [T]) {
        let g = self.grid.len();
        let tt = self.spline.t1 - self.spline.t0;
        let dt = tt / (g - 1) as f64;
        let nl = self.left_ankle.n_components();
        let mut cost = self.cost();
        let mut prev: Option<[T; 11]> = None;
        let mut o = 0;
        for (k, &t) in self.grid.iter().enumerate() {
            let (qs, [l, ld]) = self.state(x, t);
            let sm = self.dynamics_of(d, &qs, &l);
            cost.set_active(TORQUE_RATE, prev.is_some());
            let mut knot = Knot3d::new(&self.chain, d, &qs[0]);
            knot.k = k;
            knot.dt = dt;
            knot.tau = &sm.tau;
            knot.tau_prev = prev.as_ref().map_or(&[], |p| &p[..]);
            knot.lambda = &l[..nl];
            knot.lambda_rate = &ld[..nl];
            knot.lambda_l = &sm.lambda_l;
            knot.lambda_r = &sm.lambda_r;
            // the grid's quadrature of (1/T)∫: every point weighs Δt/T
            let m = cost.dim();
            cost.weighted_residuals(&mut knot, dt / tt, &mut r[o..o + m]);
            o += m;
            prev = Some(sm.tau);
        }
    }
}

/// Whole-body centre of mass (world), after `forward_kinematics`.
pub fn centre_of_mass(m: &Model3, d: &Data3<f64>) -> [f64; 3] {
    let mut c = [0.0; 3];
    for (i, b) in m.bodies.iter().enumerate() {
        let p = spatial3d::point_position(d, i, b.com);
        for k in 0..3 {
            c[k] += b.mass * p[k] / m.total_mass();
        }
    }
    c
}

/// Why a pose could not be made to keep the left ankle at its place.
#[derive(Clone, Debug, PartialEq)]
pub struct Unreachable {
    /// What was still wrong at the end: the largest constraint error (m).
    pub residual: f64,
    /// Gauss-Newton steps taken.
    pub iterations: usize,
}

/// The pose nearest `q` (Gauss-Newton with minimum-norm steps in the coordinate
/// changes, so the nearest one to first order) with the left ankle at `target` and,
/// if `com_lateral` is given, the whole-body centre of mass at that lateral
/// position `z`. Ends when the constraints hold to 1e-12 m; fails if they have not
/// after 50 steps, or if a step is singular.
pub fn project_pose(
    chain: &FiveSegment3d,
    q: &[f64; 11],
    target: [f64; 3],
    com_lateral: Option<f64>,
) -> std::result::Result<[f64; 11], Unreachable> {
    use nalgebra::{DMatrix, DVector};
    let m = &chain.model;
    let mut d = Data3::<f64>::new(m);
    let rows = 3 + com_lateral.is_some() as usize;
    let mut g = |q: &[f64; 11]| -> Vec<f64> {
        spatial3d::forward_kinematics(m, &mut d, q);
        let la = spatial3d::point_position(&d, chain.left_shank, chain.left_ankle);
        let mut v = vec![la[0] - target[0], la[1] - target[1], la[2] - target[2]];
        if let Some(z) = com_lateral {
            v.push(centre_of_mass(m, &d)[2] - z);
        }
        v
    };
    let mut q = *q;
    let worst = |r: &[f64]| r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for it in 0..50 {
        let r = g(&q);
        let e = worst(&r);
        if !e.is_finite() {
            break;
        }
        if e < 1e-12 {
            return Ok(q);
        }
        let h = 1e-7;
        let mut j = DMatrix::zeros(rows, 11);
        for c in 0..11 {
            let (mut a, mut b) = (q, q);
            a[c] += h;
            b[c] -= h;
            let (ga, gb) = (g(&a), g(&b));
            for k in 0..rows {
                j[(k, c)] = (ga[k] - gb[k]) / (2.0 * h);
            }
        }
        let jjt = &j * j.transpose();
        let Some(y) = jjt.lu().solve(&DVector::from_vec(r)) else {
            return Err(Unreachable {
                residual: e,
                iterations: it,
            });
        };
        let dq = j.transpose() * y;
        for c in 0..11 {
            q[c] -= dq[c];
        }
    }
    let e = worst(&g(&q));
    if e < 1e-12 {
        return Ok(q);
    }
    Err(Unreachable {
        residual: e,
        iterations: 50,
    })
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
