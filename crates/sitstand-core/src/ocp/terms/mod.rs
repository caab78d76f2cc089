//! The library of terms: every residual the four seeds use, and what a user needs
//! to fit and to extend them. A term is one file with a struct implementing
//! [`Residual`] and [`FromArgs`], and one line in the `library!` list below: that
//! line makes it a variant of [`Term`], gives it its scenario name, and puts it in
//! the finite-difference test that checks every term (tests/ocp_terms.rs).

mod args;
mod assist;
mod balance;
mod com;
mod effort;
mod point;
mod reaction;
mod smoothness;
mod state;

pub use args::{Args, FromArgs};
pub use assist::AssistWrench;
pub use balance::{GroundForce, Zmp};
pub use com::{Com, ComPath};
pub use effort::{Effort, TorqueChange};
pub use point::Point;
pub use reaction::JointReaction;
pub use smoothness::{Acceleration, Jerk};
pub use state::{JointAngles, JointPath, JointSpeeds};

use super::knot::Knot;
use super::residual::{Needs, Residual, TermLibrary};
use crate::model::Model;
use crate::scalar::Scalar;

macro_rules! library {
    ($($variant:ident($ty:ty) = $name:literal, $doc:literal;)*) => {
        /// Any term of the library (static dispatch: the residuals stay generic
        /// over the scalar, which a trait object could not be).
        #[derive(Clone, Debug)]
        pub enum Term {
            $(#[doc = $doc] $variant($ty),)*
        }

        /// Scenario names of every term, with a line of what each penalises.
        pub const TERMS: &[(&str, &str)] = &[$(($name, $doc),)*];

        impl Term {
            /// The term's scenario name (`term = "..."` in a `[[cost]]` table).
            pub fn kind(&self) -> &'static str {
                match self { $(Term::$variant(_) => $name,)* }
            }
            /// Builds a term by its scenario name from its keys.
            pub fn from_args(kind: &str, args: &mut Args, model: &Model) -> Result<Term, String> {
                match kind {
                    $($name => <$ty as FromArgs>::from_args(args, model).map(Term::$variant),)*
                    _ => Err(format!(
                        "unknown term `{kind}`; the terms are {}",
                        TERMS.iter().map(|t| t.0).collect::<Vec<_>>().join(", ")
                    )),
                }
            }
        }

        impl TermLibrary for Term {
            type Knot<'a, T: 'a> = Knot<'a, T>;
            fn dim(&self) -> usize {
                Residual::dim(self)
            }
            fn needs(&self) -> Needs {
                Residual::needs(self)
            }
            fn kind(&self) -> &'static str {
                Term::kind(self)
            }
            #[inline]
            fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
                Residual::eval(self, knot, r)
            }
        }

        impl Residual for Term {
            fn dim(&self) -> usize {
                match self { $(Term::$variant(t) => t.dim(),)* }
            }
            fn needs(&self) -> Needs {
                match self { $(Term::$variant(t) => t.needs(),)* }
            }
            fn eval<T: Scalar>(&self, knot: &mut Knot<T>, r: &mut [T]) {
                match self { $(Term::$variant(t) => t.eval(knot, r),)* }
            }
        }
    };
}

library! {
    Effort(Effort) = "effort", "joint torques τ (N·m): effort, seed 003 C4, seed 000's Σ τ²";
    TorqueChange(TorqueChange) = "torque_change", "torque change (τ − τ₋)/Δt (N·m/s), seed 003 C3";
    Acceleration(Acceleration) = "acceleration", "joint accelerations q̈ (rad/s²), seed 003 C2 as printed";
    Jerk(Jerk) = "jerk", "true jerk (q̈ − q̈₋)/Δt (rad/s³)";
    Zmp(Zmp) = "zmp", "zero-moment point x (m); with lower/upper, seed 003 C1's window";
    GroundForce(GroundForce) = "ground_force", "vertical ground force as a share of body weight, minus `share`";
    Com(Com) = "com", "centre of mass minus `target` (m), seed 003's final CoM";
    ComPath(ComPath) = "com_path", "centre of mass minus a recorded path at the knot's time (m)";
    JointAngles(JointAngles) = "joint_angles", "joint angles minus `reference` (rad); with lower/upper, joint limits";
    JointPath(JointPath) = "joint_path", "joint angles minus a recorded path at the knot's time (rad)";
    JointSpeeds(JointSpeeds) = "joint_speeds", "joint rates q̇ (rad/s); final rest, speed limits";
    Point(Point) = "point", "a body point minus `target` (m); with lower/upper, a handle's box";
    AssistWrench(AssistWrench) = "assist_wrench", "the assistive wrench (F_x, F_y, M_z) (N, N·m), seed 003 C6";
    JointReaction(JointReaction) = "joint_reaction", "reaction force at a body's joint (N), seed 000's injured knee";
}

/// Length check shared by the terms' constructors.
pub(crate) fn check_len(what: &str, v: &[f64], n: usize) -> Result<(), String> {
    if v.len() == n {
        Ok(())
    } else {
        Err(format!("{what}: {} values for {n}", v.len()))
    }
}
