//! The continuous-time algebraic Riccati equation and LQR gains,
//!
//! ```text
//! Aᵀ X + X A − X B R⁻¹ Bᵀ X + Q = 0,     K = R⁻¹ Bᵀ X,
//! ```
//!
//! for any stabilisable and detectable `(A, B, Q, R)`, by the matrix sign function of
//! the Hamiltonian `[A, −B R⁻¹ Bᵀ; −Q, −Aᵀ]` (Roberts 1971; Byers' determinant
//! scaling), then Newton-Kleinman refinement (each step a Lyapunov equation, solved
//! through its Kronecker form, which is fine for the handful of states this is for).

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// Cap on the iterations of the SVD and Schur decompositions inside [`care`]
/// (nalgebra's defaults iterate until convergence, which never comes on matrices
/// with entries near the overflow limit); a well-posed problem of the handful of
/// states this is for needs a few dozen.
const MAX_DECOMPOSITION_ITERATIONS: usize = 10_000;

/// A stabilising solution of the CARE.
#[derive(Clone, Debug)]
pub struct CareSolution {
    /// The symmetric solution `X`.
    pub x: DMatrix<f64>,
    /// The optimal gain `K = R⁻¹ Bᵀ X` (the control is `u = −K x`).
    pub k: DMatrix<f64>,
    /// Largest absolute entry of the Riccati residual.
    pub residual: f64,
    /// Sign-function iterations plus Newton refinements.
    pub iterations: usize,
    /// Largest real part of the closed-loop eigenvalues (negative: stable).
    pub closed_loop_abscissa: f64,
}

/// Solve the CARE. Errors if the dimensions disagree, `R` is not positive definite,
/// or no stabilising solution exists (the Hamiltonian has imaginary-axis eigenvalues).
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<CareSolution> {
    let n = a.nrows();
    check_inputs(a, b, q, r)?;
    let r_chol = r
        .clone()
        .cholesky()
        .ok_or_else(|| Error::Numerical("CARE: R is not positive definite".into()))?;
    let rinv_bt = r_chol.solve(&b.transpose());
    let g = b * &rinv_bt;
    let (z, mut iterations) = hamiltonian_sign(a, &g, q)?;
    let mut x = stable_subspace_solution(&z, n)?;
    iterations += newton_kleinman(a, &g, q, &mut x);
    let residual = (a.transpose() * &x + &x * a - &x * &g * &x + q).abs().max();
    let k = &rinv_bt * &x;
    if !(x.iter().chain(k.iter()).all(|v| v.is_finite())) {
        return Err(no_solution("the solution is not finite"));
    }
    let closed_loop_abscissa = closed_loop_abscissa(a, b, &k)?;
    Ok(CareSolution {
        x,
        k,
        residual,
        iterations,
        closed_loop_abscissa,
    })
}

/// Errors unless `A` is `n × n`, `B` `n × m`, `Q` `n × n`, `R` `m × m`, all finite.
fn check_inputs(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<()> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(Error::Numerical(format!(
            "CARE: inconsistent sizes A {:?}, B {:?}, Q {:?}, R {:?}",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    let finite = |x: &DMatrix<f64>| x.iter().all(|v| v.is_finite());
    if !(finite(a) && finite(b) && finite(q) && finite(r)) {
        return Err(Error::Numerical(
            "CARE: a matrix has a non-finite entry".into(),
        ));
    }
    Ok(())
}

/// The sign of the Hamiltonian `[A, −G; −Q, −Aᵀ]`, `G = B R⁻¹ Bᵀ`, by the
/// Newton iteration `Z ← (Z / c + c Z⁻¹) / 2` with Byers' determinant scaling
/// `c = |det Z|^{1/2n}`, at most 100 steps; and the steps taken.
fn hamiltonian_sign(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, usize)> {
    let n = a.nrows();
    // Hamiltonian and its sign
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let mut iterations = 0;
    let mut converged = false;
    for _ in 0..100 {
        iterations += 1;
        let lu = z.clone().lu();
        let det = lu.determinant();
        let zinv = lu
            .try_inverse()
            .ok_or_else(|| no_solution("the Hamiltonian is singular"))?;
        let c = if det.is_finite() && det != 0.0 {
            det.abs().powf(1.0 / (2 * n) as f64)
        } else {
            1.0
        };
        let next = (&z / c + &zinv * c) * 0.5;
        let change = (&next - &z).abs().max();
        let size = next.abs().max();
        z = next;
        if !size.is_finite() {
            return Err(no_solution("the sign iteration diverged"));
        }
        if change <= 1e-13 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(no_solution("the sign iteration did not converge"));
    }
    Ok((z, iterations))
}

/// The symmetric `X` of the stable invariant subspace of the sign `W = sign(H)`:
/// `[W12; W22 + I] X = −[W11 + I; W21]`, in the least-squares sense (SVD).
fn stable_subspace_solution(z: &DMatrix<f64>, n: usize) -> Result<DMatrix<f64>> {
    // [W12; W22 + I] X = −[W11 + I; W21], in the least-squares sense
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-z.view((n, 0), (n, n))));
    let x = nalgebra::SVD::try_new(lhs, true, true, f64::EPSILON, MAX_DECOMPOSITION_ITERATIONS)
        .ok_or_else(|| no_solution("the SVD of the stable subspace did not converge"))?
        .solve(&rhs, 1e-12)
        .map_err(no_solution)?;
    if !x.iter().all(|v| v.is_finite()) {
        return Err(no_solution("the stable-subspace solution is not finite"));
    }
    Ok((&x + x.transpose()) * 0.5)
}

/// At most three Newton-Kleinman refinements of `x` in place, each the
/// Lyapunov equation `(A − G X)ᵀ X⁺ + X⁺ (A − G X) = −(Q + X G X)`, stopping
/// when the change is at rounding; the refinements made.
fn newton_kleinman(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    x: &mut DMatrix<f64>,
) -> usize {
    let mut iterations = 0;
    for _ in 0..3 {
        let ac = a - g * &*x;
        let rhs = -(q + &*x * g * &*x);
        let Some(xn) = lyapunov(&ac, &rhs) else { break };
        iterations += 1;
        let xn = (&xn + xn.transpose()) * 0.5;
        let done = (&xn - &*x).abs().max() <= 1e-15 * xn.abs().max().max(1.0);
        *x = xn;
        if done {
            break;
        }
    }
    iterations
}

/// The largest real part of the eigenvalues of `A − B K`; an error unless it is
/// negative (the solution is not stabilising).
fn closed_loop_abscissa(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>) -> Result<f64> {
    let closed_loop_abscissa =
        nalgebra::Schur::try_new(a - b * k, f64::EPSILON, MAX_DECOMPOSITION_ITERATIONS)
            .ok_or_else(|| no_solution("the closed-loop eigenvalues did not converge"))?
            .complex_eigenvalues()
            .iter()
            .map(|e| e.re)
            .fold(f64::NEG_INFINITY, f64::max);
    if !(closed_loop_abscissa < 0.0) {
        return Err(no_solution(format!(
            "the solution is not stabilising (closed-loop abscissa {closed_loop_abscissa:.3e})"
        )));
    }
    Ok(closed_loop_abscissa)
}

/// `Aᵀ X + X A = C` through `(I ⊗ Aᵀ + Aᵀ ⊗ I) vec X = vec C`.
fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let at = a.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    let big = eye.kronecker(&at) + at.kronecker(&eye);
    let vec_c = DMatrix::from_column_slice(n * n, 1, c.as_slice());
    let v = big.lu().solve(&vec_c)?;
    Some(DMatrix::from_column_slice(n, n, v.as_slice()))
}

fn no_solution(why: impl std::fmt::Display) -> Error {
    Error::Numerical(format!("CARE: no stabilising solution: {why}"))
}

/// LQR gains for `n` decoupled double integrators `ë = v` with state `[e; ė]`,
/// weights `Q = q I₂ₙ` and `R = r Iₙ`, through the general [`care`]: returns
/// `(Kp, Kd)`, `n × n` each, with `v = −Kp e − Kd ė`.
pub fn double_integrator_lqr(
    n: usize,
    q: f64,
    r: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>, CareSolution)> {
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    a.view_mut((0, n), (n, n))
        .copy_from(&DMatrix::identity(n, n));
    let mut b = DMatrix::zeros(2 * n, n);
    b.view_mut((n, 0), (n, n))
        .copy_from(&DMatrix::identity(n, n));
    let s = care(
        &a,
        &b,
        &(DMatrix::identity(2 * n, 2 * n) * q),
        &(DMatrix::identity(n, n) * r),
    )?;
    let kp = s.k.view((0, 0), (n, n)).into_owned();
    let kd = s.k.view((0, n), (n, n)).into_owned();
    Ok((kp, kd, s))
}
