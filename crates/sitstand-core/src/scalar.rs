//! The scalar type every dynamics algorithm is generic over.
//!
//! `f64` for speed, `num_dual::Dual64` (or any other `num_dual` type) for exact
//! derivatives: the same code runs in both, as Pinocchio's templated algorithms do.

use num_dual::DualNum;

/// A real number or a dual number over `f64`.
pub trait Scalar: DualNum<Primitive = f64> + Copy {
    /// Lift a constant.
    #[inline(always)]
    fn c(x: f64) -> Self {
        Self::from(x)
    }
    /// The real part (the value without derivatives).
    #[inline(always)]
    fn val(&self) -> f64 {
        self.re()
    }
}

impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}
