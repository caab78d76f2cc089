//! Seed 001's terms over the 3D chain ([`Knot3d`]): the three parts of its cost
//! functional C = (1/T)∫(C₁ + T²C₂ + C₃) dt (eq. 1) and the closure c(q) = 0 that
//! holds the left ankle (eq. 3). The weights (Table 2, eqs. 4-11) are the cost
//! terms' element weights; T², the running quadrature's Δt/T and the square roots
//! of a least-squares form are the cost sum's, so a term here is only its residual.

use super::knot3d::Knot3d;
use super::residual::{Needs, TermLibrary};
use crate::scalar::Scalar;

/// Any term of the 3D chain (static dispatch, as the planar [`Term`](super::Term)).
#[derive(Clone, Debug, PartialEq)]
pub enum Term3d {
    /// Joint torques τ (N·m): C₁'s τᵀE_ττ.
    JointTorques,
    /// The spline components of λ_L (N, N·m), `n` of them: C₁'s λ_LᵀE_λλ_L.
    AnkleLoad {
        /// How many components are splines (6 intact, 2 prosthesis).
        n: usize,
    },
    /// Their rates λ̇_L (N/s, N·m/s): C₂'s λ̇_LᵀD_λλ̇_L.
    AnkleLoadRate {
        /// As in `AnkleLoad`.
        n: usize,
    },
    /// Torque rate (τ − τ₋)/Δt between grid points (N·m/s): C₂'s τ̇ᵀD_ττ̇. Needs
    /// the previous grid point's torques.
    TorqueRate,
    /// λ_L − λ_R, left minus right ankle wrench (N, N·m): C₃, the symmetry of an
    /// intact subject's legs.
    LegSymmetry,
    /// The left ankle minus where it stands (m): the closure c(q) that an
    /// equality holds at zero.
    AnkleClosure {
        /// The left ankle's place on the floor (world, m).
        target: [f64; 3],
    },
}

/// Degrees of freedom of the chain.
const NQ: usize = 11;

impl TermLibrary for Term3d {
    type Knot<'a, T: 'a> = Knot3d<'a, T>;
    fn dim(&self) -> usize {
        match self {
            Term3d::JointTorques | Term3d::TorqueRate => NQ,
            Term3d::AnkleLoad { n } | Term3d::AnkleLoadRate { n } => *n,
            Term3d::LegSymmetry => 6,
            Term3d::AnkleClosure { .. } => 3,
        }
    }
    fn needs(&self) -> Needs {
        let torque = !matches!(self, Term3d::AnkleClosure { .. });
        Needs {
            torque,
            torque_memory: *self == Term3d::TorqueRate,
            ..Needs::STATE
        }
    }
    fn kind(&self) -> &'static str {
        match self {
            Term3d::JointTorques => "joint_torques",
            Term3d::AnkleLoad { .. } => "ankle_load",
            Term3d::AnkleLoadRate { .. } => "ankle_load_rate",
            Term3d::TorqueRate => "torque_rate",
            Term3d::LegSymmetry => "leg_symmetry",
            Term3d::AnkleClosure { .. } => "ankle_closure",
        }
    }
    #[inline]
    fn eval<T: Scalar>(&self, knot: &mut Knot3d<T>, r: &mut [T]) {
        match self {
            Term3d::JointTorques => r[..NQ].copy_from_slice(&knot.tau[..NQ]),
            Term3d::AnkleLoad { n } => r[..*n].copy_from_slice(&knot.lambda[..*n]),
            Term3d::AnkleLoadRate { n } => r[..*n].copy_from_slice(&knot.lambda_rate[..*n]),
            Term3d::TorqueRate => {
                for i in 0..NQ {
                    r[i] = (knot.tau[i] - knot.tau_prev[i]) / knot.dt;
                }
            }
            Term3d::LegSymmetry => {
                for k in 0..6 {
                    r[k] = knot.lambda_l[k] - knot.lambda_r[k];
                }
            }
            Term3d::AnkleClosure { target } => {
                let la = knot.left_ankle();
                for c in 0..3 {
                    r[c] = la[c] - target[c];
                }
            }
        }
    }
}
