//! Numerical solvers. They know nothing of people: matrices and functions in,
//! solutions and a status out.

pub mod al_newton;
pub mod autodiff;
pub mod bounded_lm;
pub mod box_qp;
pub mod ddp;
pub mod dense_qp;
pub mod qp;
pub mod riccati;
pub mod scalar;
pub mod sensitivity;
pub mod sqp;
