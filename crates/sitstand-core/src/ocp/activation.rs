//! Activations: how a residual becomes the quantity that is squared and weighted
//! (Crocoddyl's `ActivationModel*`). The solvers here take costs as weighted
//! squared residuals `Σ wᵢ rᵢ²`, so an activation is a map of residuals: the
//! identity for a quadratic, a hinge `max(0, ·)` for a one-sided bound, both
//! hinges for a box. The hinges are C¹ in `r²`, which is what Gauss-Newton needs.

use crate::scalar::Scalar;

/// How a term's residual `r` is shaped before it is weighted and squared; the
/// bounds have one value per residual element, in the residual's units.
#[derive(Clone, Debug, PartialEq)]
pub enum Activation {
    /// `r` itself: the cost is `w r²`.
    Quadratic,
    /// `max(0, r − upper)`: zero below the bound.
    HingeAbove(Vec<f64>),
    /// `max(0, lower − r)`: zero above the bound.
    HingeBelow(Vec<f64>),
    /// Both hinges, `[max(0, r − upper) for every element, max(0, lower − r) for
    /// every element]`: zero inside the box. Twice the residual's length.
    Box {
        /// Lower bound of each element.
        lower: Vec<f64>,
        /// Upper bound of each element, at least the lower one.
        upper: Vec<f64>,
    },
}

#[inline(always)]
pub(crate) fn hinge<T: Scalar>(e: T) -> T {
    if e.val() > 0.0 { e } else { T::c(0.0) }
}

impl Activation {
    /// Length of the activated vector for a residual of length `n`.
    pub fn dim(&self, n: usize) -> usize {
        match self {
            Activation::Box { .. } => 2 * n,
            _ => n,
        }
    }

    /// Bounds that fit a residual of length `n`, or what is wrong.
    pub fn check(&self, n: usize) -> Result<(), String> {
        let len = |v: &Vec<f64>, what: &str| {
            if v.len() == n {
                Ok(())
            } else {
                Err(format!("{what} has {} values, the residual {n}", v.len()))
            }
        };
        match self {
            Activation::Quadratic => Ok(()),
            Activation::HingeAbove(u) => len(u, "upper"),
            Activation::HingeBelow(l) => len(l, "lower"),
            Activation::Box { lower, upper } => {
                len(lower, "lower")?;
                len(upper, "upper")?;
                match (0..n).find(|&i| !(lower[i] <= upper[i])) {
                    Some(i) => Err(format!(
                        "lower[{i}] = {} is not at most upper[{i}] = {}",
                        lower[i], upper[i]
                    )),
                    None => Ok(()),
                }
            }
        }
    }

    /// Activates in place: `r[..n]` holds the residual, `r[..dim(n)]` receives
    /// the activated vector.
    pub fn apply<T: Scalar>(&self, n: usize, r: &mut [T]) {
        match self {
            Activation::Quadratic => {}
            Activation::HingeAbove(u) => (0..n).for_each(|i| r[i] = hinge(r[i] - u[i])),
            Activation::HingeBelow(l) => (0..n).for_each(|i| r[i] = hinge(-r[i] + l[i])),
            Activation::Box { lower, upper } => {
                for i in 0..n {
                    let e = r[i];
                    r[i] = hinge(e - upper[i]);
                    r[n + i] = hinge(-e + lower[i]);
                }
            }
        }
    }

    /// As constraints `g ≤ 0` (no hinge): `r − upper`, `lower − r`.
    pub fn apply_as_constraint<T: Scalar>(&self, n: usize, r: &mut [T]) {
        match self {
            Activation::Quadratic => {}
            Activation::HingeAbove(u) => (0..n).for_each(|i| r[i] -= u[i]),
            Activation::HingeBelow(l) => (0..n).for_each(|i| r[i] = -r[i] + l[i]),
            Activation::Box { lower, upper } => {
                for i in 0..n {
                    let e = r[i];
                    r[i] = e - upper[i];
                    r[n + i] = -e + lower[i];
                }
            }
        }
    }
}
