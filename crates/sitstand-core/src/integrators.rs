//! Fixed-step integrators, generic over the scalar ([`crate::scalar::Scalar`]) so
//! that the same step runs in `f64` for a simulation and in dual numbers inside a
//! DDP stage (whose Jacobians are then exact), and allocation-free: the caller owns
//! the scratch ([`Rk4`], [`Rk4Stages`]), built once.
//!
//! - [`Rk4::step`]: the classical fourth-order Runge-Kutta method for a first-order
//!   system `ẋ = f(t, x)` (Hairer, Nørsett & Wanner 1993, Sec. II.1).
//! - [`rk4_second_order`]: the same method for a mechanical system
//!   `q̇ = v, v̇ = a(q, v)` with `x = [q, v]` and an acceleration callback (a
//!   forward dynamics at a held control), as a DDP knot's dynamics.
//!
//! Both keep the operation order of the code they replaced, so that `f64` results
//! are bit-identical.

use crate::scalar::Scalar;

/// The classical fourth-order Runge-Kutta method; the struct is its scratch.
#[derive(Clone, Debug)]
pub struct Rk4<T = f64> {
    k1: Vec<T>,
    k2: Vec<T>,
    k3: Vec<T>,
    k4: Vec<T>,
    tmp: Vec<T>,
}

impl<T: Scalar> Rk4<T> {
    /// Scratch for systems of dimension `n`.
    pub fn new(n: usize) -> Self {
        let z = vec![T::c(0.0); n];
        Rk4 {
            k1: z.clone(),
            k2: z.clone(),
            k3: z.clone(),
            k4: z.clone(),
            tmp: z,
        }
    }

    /// One step of size `h` (s) from `(t, x)`, in place. `f(t, x, dx)` writes `ẋ` and
    /// may fail.
    pub fn step<E>(
        &mut self,
        t: f64,
        h: f64,
        x: &mut [T],
        mut f: impl FnMut(f64, &[T], &mut [T]) -> Result<(), E>,
    ) -> Result<(), E> {
        let n = x.len();
        f(t, x, &mut self.k1)?;
        for i in 0..n {
            self.tmp[i] = x[i] + self.k1[i] * (0.5 * h);
        }
        f(t + 0.5 * h, &self.tmp, &mut self.k2)?;
        for i in 0..n {
            self.tmp[i] = x[i] + self.k2[i] * (0.5 * h);
        }
        f(t + 0.5 * h, &self.tmp, &mut self.k3)?;
        for i in 0..n {
            self.tmp[i] = x[i] + self.k3[i] * h;
        }
        f(t + h, &self.tmp, &mut self.k4)?;
        for i in 0..n {
            x[i] += (self.k1[i] + self.k2[i] * 2.0 + self.k3[i] * 2.0 + self.k4[i]) * (h / 6.0);
        }
        Ok(())
    }
}

/// Scratch of [`rk4_second_order`] for `n` coordinates: the stage velocities and
/// accelerations and the stage point. After a step, [`Self::acceleration`]`(0)` is
/// the acceleration at the start (a DDP problem's running cost may want it: no
/// second forward dynamics).
#[derive(Clone, Debug)]
pub struct Rk4Stages<T> {
    kv: [Vec<T>; 4],
    ka: [Vec<T>; 4],
    q: Vec<T>,
    v: Vec<T>,
}

/// Empty, for `std::mem::take`: allocates nothing.
impl<T> Default for Rk4Stages<T> {
    fn default() -> Self {
        Rk4Stages {
            kv: Default::default(),
            ka: Default::default(),
            q: Vec::new(),
            v: Vec::new(),
        }
    }
}

impl<T: Scalar> Rk4Stages<T> {
    /// Scratch for `n` coordinates, allocated once: steps reuse it.
    pub fn new(n: usize) -> Self {
        let z = vec![T::c(0.0); n];
        Rk4Stages {
            kv: [z.clone(), z.clone(), z.clone(), z.clone()],
            ka: [z.clone(), z.clone(), z.clone(), z.clone()],
            q: z.clone(),
            v: z,
        }
    }

    /// The acceleration (rad/s² or m/s²) of stage `s` (0..4) of the last step.
    pub fn acceleration(&self, s: usize) -> &[T] {
        &self.ka[s]
    }
}

/// One RK4 step of size `h` (s) of `q̇ = v, v̇ = a(q, v)` from `(q, v)` into
/// `(q_next, v_next)`; `accel(q, v, a)` writes the acceleration and may fail. The
/// control of a DDP stage is held over the step (it lives in the callback).
///
/// Stages: `k₁ = (v, a(q, v))`, `k₂`, `k₃` at the half step, `k₄` at the full step
/// along the previous stage, and `x⁺ = x + (k₁ + 2k₂ + 2k₃ + k₄) h/6`.
///
/// The callback may need the same mutable scratch as the caller that owns
/// `stages` (a problem's `Scratch<T>`, say): keep the `Rk4Stages` in that scratch
/// and `std::mem::take` it for the step, then put it back; that moves three
/// pointers and allocates nothing.
pub fn rk4_second_order<T: Scalar, E>(
    h: f64,
    q: &[T],
    v: &[T],
    stages: &mut Rk4Stages<T>,
    mut accel: impl FnMut(&[T], &[T], &mut [T]) -> Result<(), E>,
    q_next: &mut [T],
    v_next: &mut [T],
) -> Result<(), E> {
    let n = q.len();
    let Rk4Stages {
        kv,
        ka,
        q: qs,
        v: vs,
    } = stages;
    accel(q, v, &mut ka[0])?;
    kv[0].copy_from_slice(v);
    for stage in 1..4 {
        let c = if stage == 3 { h } else { 0.5 * h };
        for j in 0..n {
            qs[j] = q[j] + kv[stage - 1][j] * c;
            vs[j] = v[j] + ka[stage - 1][j] * c;
        }
        accel(qs, vs, &mut ka[stage])?;
        kv[stage].copy_from_slice(vs);
    }
    for j in 0..n {
        q_next[j] = q[j] + (kv[0][j] + kv[1][j] * 2.0 + kv[2][j] * 2.0 + kv[3][j]) * (h / 6.0);
        v_next[j] = v[j] + (ka[0][j] + ka[1][j] * 2.0 + ka[2][j] * 2.0 + ka[3][j]) * (h / 6.0);
    }
    Ok(())
}
