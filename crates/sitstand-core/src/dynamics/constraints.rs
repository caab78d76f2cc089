//! Holonomic constraints (loop closures) and constrained forward dynamics.
//!
//! The constrained Lagrangian of Rakshit & Akella (seed 000, eqs. 2 and 9) adds
//! `λᵀ φ(q)` to the Lagrangian; its multipliers are the constraint forces. Here
//! `M q̈ + C v + g = τ + Jᵀ λ` with `J = ∂φ/∂q`, so `λ` is the force (and, for an
//! angle constraint, the moment) that the world or the partner body applies to
//! the constrained body at the constrained point.

use super::{Data, ExternalForce, crba, kinematics, linalg, rnea};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::scalar::Scalar;

/// One holonomic constraint.
#[derive(Clone, Debug, PartialEq)]
pub enum Constraint {
    /// A body point held at a world point (2 rows: x, y). A hand on a fixed grab
    /// bar, an ankle pinned to the ground.
    PointToWorld {
        /// The constrained body.
        body: usize,
        /// The point in the body's frame (m).
        point: [f64; 2],
        /// The world point it is held at (m).
        target: [f64; 2],
    },
    /// A point of body `a` coincides with a point of body `b` (2 rows). A hand
    /// holding a device's arm rest. `λ` acts on `a`; `−λ` on `b`.
    PointToPoint {
        /// The body `λ` acts on.
        body_a: usize,
        /// The point in `body_a`'s frame (m).
        point_a: [f64; 2],
        /// The partner body, which receives `−λ`.
        body_b: usize,
        /// The point in `body_b`'s frame (m).
        point_b: [f64; 2],
    },
    /// The absolute angle of a body held fixed (1 row). The forearm kept horizontal.
    Angle {
        /// The constrained body.
        body: usize,
        /// Its absolute angle from the world x axis (rad, counter-clockwise).
        angle: f64,
    },
}

impl Constraint {
    /// Number of scalar equations (rows of `φ` and `J`): 2 for a point, 1 for an angle.
    pub fn rows(&self) -> usize {
        match self {
            Constraint::Angle { .. } => 1,
            _ => 2,
        }
    }
}

/// A validated list of constraints on a model.
#[derive(Clone, Debug)]
pub struct ConstraintSet {
    /// The constraints, stacked in this order in `φ`, `J` and `λ`.
    pub constraints: Vec<Constraint>,
    /// Total number of rows.
    pub nc: usize,
}

impl ConstraintSet {
    /// The constraints on `model`; fails if one refers to a body the model lacks.
    pub fn new(model: &Model, constraints: Vec<Constraint>) -> Result<Self> {
        let nb = model.nbodies();
        for c in &constraints {
            let bodies: Vec<usize> = match c {
                Constraint::PointToWorld { body, .. } | Constraint::Angle { body, .. } => {
                    vec![*body]
                }
                Constraint::PointToPoint { body_a, body_b, .. } => vec![*body_a, *body_b],
            };
            if let Some(b) = bodies.iter().find(|&&b| b >= nb) {
                return Err(Error::Model(format!(
                    "constraint refers to body {b}, the model has {nb}"
                )));
            }
        }
        let nc = constraints.iter().map(|c| c.rows()).sum();
        Ok(ConstraintSet { constraints, nc })
    }
}

/// Scratch for constrained dynamics.
#[derive(Clone, Debug)]
pub struct ConstraintData<T> {
    /// Residual `φ(q)`.
    pub phi: Vec<T>,
    /// Jacobian `J`, `nc × nq` row-major.
    pub jac: Vec<T>,
    /// `J̇ q̇`.
    pub gamma: Vec<T>,
    /// Multipliers `λ`.
    pub lambda: Vec<T>,
    /// Constrained joint accelerations `q̈`.
    pub qdd: Vec<T>,
    kkt: Vec<T>,
    rhs: Vec<T>,
    pj: Vec<T>,
}

impl<T: Scalar> ConstraintData<T> {
    /// Scratch sized for `model` and `set`, allocated once.
    pub fn new(model: &Model, set: &ConstraintSet) -> Self {
        let (n, nc) = (model.nq, set.nc);
        ConstraintData {
            phi: vec![T::zero(); nc],
            jac: vec![T::zero(); nc * n],
            gamma: vec![T::zero(); nc],
            lambda: vec![T::zero(); nc],
            qdd: vec![T::zero(); n],
            kkt: vec![T::zero(); (n + nc) * (n + nc)],
            rhs: vec![T::zero(); n + nc],
            pj: vec![T::zero(); 3 * n],
        }
    }
}

impl ConstraintSet {
    /// `φ(q)`, `J(q)` and `J̇ q̇`, from kinematics computed with zero joint acceleration.
    pub fn evaluate<T: Scalar>(&self, model: &Model, data: &Data<T>, cd: &mut ConstraintData<T>) {
        let n = model.nq;
        let mut row = 0;
        for c in &self.constraints {
            match *c {
                Constraint::PointToWorld {
                    body,
                    point,
                    target,
                } => {
                    let p = kinematics::point_position(data, body, point);
                    let a = kinematics::point_acceleration(data, body, point);
                    kinematics::point_jacobian(model, data, body, point, &mut cd.pj);
                    for d in 0..2 {
                        cd.phi[row + d] = p[d] - target[d];
                        cd.gamma[row + d] = a[d];
                        cd.jac[(row + d) * n..(row + d + 1) * n]
                            .copy_from_slice(&cd.pj[(d + 1) * n..(d + 2) * n]);
                    }
                    row += 2;
                }
                Constraint::PointToPoint {
                    body_a,
                    point_a,
                    body_b,
                    point_b,
                } => {
                    let pa = kinematics::point_position(data, body_a, point_a);
                    let pb = kinematics::point_position(data, body_b, point_b);
                    let aa = kinematics::point_acceleration(data, body_a, point_a);
                    let ab = kinematics::point_acceleration(data, body_b, point_b);
                    kinematics::point_jacobian(model, data, body_a, point_a, &mut cd.pj);
                    for d in 0..2 {
                        cd.phi[row + d] = pa[d] - pb[d];
                        cd.gamma[row + d] = aa[d] - ab[d];
                        cd.jac[(row + d) * n..(row + d + 1) * n]
                            .copy_from_slice(&cd.pj[(d + 1) * n..(d + 2) * n]);
                    }
                    kinematics::point_jacobian(model, data, body_b, point_b, &mut cd.pj);
                    for d in 0..2 {
                        for k in 0..n {
                            let t = cd.pj[(d + 1) * n + k];
                            cd.jac[(row + d) * n + k] -= t;
                        }
                    }
                    row += 2;
                }
                Constraint::Angle { body, angle } => {
                    cd.phi[row] = data.pose[body].angle - angle;
                    cd.gamma[row] = data.a[body].w;
                    kinematics::point_jacobian(model, data, body, [0.0, 0.0], &mut cd.pj);
                    cd.jac[row * n..(row + 1) * n].copy_from_slice(&cd.pj[..n]);
                    row += 1;
                }
            }
        }
    }

    /// The constraint forces as external forces on the bodies (for reactions by RNEA).
    pub fn external_forces<T: Scalar>(&self, lambda: &[T]) -> Vec<ExternalForce<T>> {
        let mut out = Vec::new();
        let mut row = 0;
        for c in &self.constraints {
            match *c {
                Constraint::PointToWorld { body, point, .. } => {
                    out.push(ExternalForce {
                        body,
                        point,
                        force: [lambda[row], lambda[row + 1]],
                        moment: T::zero(),
                    });
                    row += 2;
                }
                Constraint::PointToPoint {
                    body_a,
                    point_a,
                    body_b,
                    point_b,
                } => {
                    let f = [lambda[row], lambda[row + 1]];
                    out.push(ExternalForce {
                        body: body_a,
                        point: point_a,
                        force: f,
                        moment: T::zero(),
                    });
                    out.push(ExternalForce {
                        body: body_b,
                        point: point_b,
                        force: [-f[0], -f[1]],
                        moment: T::zero(),
                    });
                    row += 2;
                }
                Constraint::Angle { body, .. } => {
                    out.push(ExternalForce {
                        body,
                        point: [0.0, 0.0],
                        force: [T::zero(); 2],
                        moment: lambda[row],
                    });
                    row += 1;
                }
            }
        }
        out
    }
}

/// The state and the applied loads a forward-dynamics evaluation starts from:
/// configuration `q`, velocity `v`, joint torques `τ` and external forces `fₑ`.
#[derive(Clone, Copy, Debug)]
pub struct DynamicsInputs<'a, T> {
    /// Configuration (rad, or m for prismatic joints), `nq` values.
    pub q: &'a [T],
    /// Velocity (rad/s, m/s), `nq` values.
    pub v: &'a [T],
    /// Joint torques (N m) or forces (N), `nq` values.
    pub tau: &'a [T],
    /// External forces on the bodies.
    pub fext: &'a [ExternalForce<T>],
}

/// Constrained forward dynamics: solves
/// `[M Jᵀ; J 0] [q̈; −λ] = [τ − C v − g + Σ Jₑᵀ fₑ; −J̇ q̇ − 2α J q̇ − β² φ]`
/// (with Baumgarte stabilisation `(α, β)` when given; `None` for the exact index-3 system).
/// Writes `q̈` to `cd.qdd` and the multipliers to `cd.lambda`.
pub fn constrained_forward_dynamics<T: Scalar>(
    model: &Model,
    data: &mut Data<T>,
    set: &ConstraintSet,
    cd: &mut ConstraintData<T>,
    inputs: DynamicsInputs<'_, T>,
    baumgarte: Option<(f64, f64)>,
) -> Result<()> {
    let DynamicsInputs { q, v, tau, fext } = inputs;
    let (n, nc) = (model.nq, set.nc);
    let zero = std::mem::take(&mut data.zero_qdd);
    rnea::rnea_with_fext(model, data, q, v, &zero, fext);
    data.zero_qdd = zero;
    set.evaluate(model, data, cd);
    crba::crba_from_kinematics(model, data);
    let m = n + nc;
    for i in 0..n {
        for j in 0..n {
            cd.kkt[i * m + j] = data.m[i * n + j];
        }
        cd.rhs[i] = tau[i] - data.tau[i];
    }
    for r in 0..nc {
        let mut jv = T::zero();
        for k in 0..n {
            let jrk = cd.jac[r * n + k];
            cd.kkt[(n + r) * m + k] = jrk;
            cd.kkt[k * m + n + r] = jrk;
            jv += jrk * v[k];
        }
        for c in 0..nc {
            cd.kkt[(n + r) * m + n + c] = T::zero();
        }
        let mut rhs = -cd.gamma[r];
        if let Some((alpha, beta)) = baumgarte {
            rhs -= jv * (2.0 * alpha) + cd.phi[r] * (beta * beta);
        }
        cd.rhs[n + r] = rhs;
    }
    if !linalg::lu_solve(&mut cd.kkt, m, &mut cd.rhs, 1e-13) {
        return Err(Error::Singular(
            "constraint Jacobian is rank deficient (redundant constraints or a singular configuration)".into(),
        ));
    }
    cd.qdd.copy_from_slice(&cd.rhs[..n]);
    for r in 0..nc {
        cd.lambda[r] = -cd.rhs[n + r];
    }
    Ok(())
}
