//! One knot's forward dynamics: the assistive wrench, the springs of a passive
//! device, the seat while it carries the body, and `M q̈ + h = τ + Jᵀ F` solved
//! for q̈.

use super::*;

impl StsProblem {
    pub(super) fn fext<T: Scalar>(&self, u: &[T]) -> Option<ExternalForce<T>> {
        let n = self.nq();
        self.assist.as_ref().map(|a| ExternalForce {
            body: a.body,
            point: a.point,
            force: [u[n], u[n + 1]],
            moment: u[n + 2],
        })
    }

    /// `q̈` at state `x` under control `u`, into `s.qdd`.
    pub(super) fn accel<T: Scalar>(&self, s: &mut StsScratch<T>, x: &[T], u: &[T]) {
        let n = self.nq();
        let par = self.spring_params(x, u);
        let (q, v) = (&x[..n], &x[n..2 * n]);
        match s.fd.as_deref_mut().filter(|f| f.on) {
            Some(f) => self.accel_by_jacobian(f, q, v, u, &mut s.qdd),
            None => self.accel_into(&mut s.data, q, v, u, &par, &mut s.qdd),
        }
    }

    /// The parameters the springs need (none without springs: the seed's
    /// problem allocates nothing more).
    pub(super) fn spring_params<T: Scalar>(&self, x: &[T], u: &[T]) -> Vec<T> {
        if self.design.springs.is_empty() {
            vec![]
        } else {
            self.params(x, Some(u))
        }
    }

    /// The seat's force at `(q, v)`, when there is a seat.
    pub fn seat_force<T: Scalar>(
        &self,
        data: &mut Data<T>,
        q: &[T],
        v: &[T],
    ) -> Option<ExternalForce<T>> {
        self.seat
            .as_ref()
            .map(|s| s.external(&self.model, data, q, v))
    }

    /// The external forces at `(q, v)` under control `u`: the assist, then the
    /// seat; `(forces, how many)`, on the stack.
    pub(super) fn externals<T: Scalar>(
        &self,
        data: &mut Data<T>,
        q: &[T],
        v: &[T],
        u: &[T],
    ) -> ([ExternalForce<T>; 2], usize) {
        let mut f = [ExternalForce::none(); 2];
        let mut k = 0;
        for e in [self.fext(u), self.seat_force(data, q, v)]
            .into_iter()
            .flatten()
        {
            f[k] = e;
            k += 1;
        }
        (f, k)
    }

    /// `q̈` into `out`; NaN where the mass matrix is singular, so that the
    /// solver's line search rejects the step instead of the problem panicking.
    /// (During a knot's dual pass with [`StsProblem::jacobian_with_exact_dynamics`] the
    /// callers take `accel_by_jacobian` instead.)
    pub(super) fn accel_into<T: Scalar>(
        &self,
        data: &mut Data<T>,
        q: &[T],
        v: &[T],
        u: &[T],
        par: &[T],
        out: &mut [T],
    ) {
        let n = self.nq();
        let (f, k) = self.externals(data, q, v, u);
        let fext = &f[..k];
        let with_springs;
        let tau = if self.design.springs.is_empty() {
            &u[..n]
        } else {
            let mut t = u[..n].to_vec();
            self.add_springs(q, par, &mut t);
            with_springs = t;
            &with_springs[..]
        };
        match dynamics::forward_dynamics(&self.model, data, q, v, tau, fext) {
            Ok(a) => out.copy_from_slice(a),
            Err(_) => out.iter_mut().for_each(|a| *a = T::c(f64::NAN)),
        }
    }

    /// Centre of mass of pose `q`.
    pub fn com<T: Scalar>(&self, s: &mut StsScratch<T>, q: &[T]) -> [T; 2] {
        dynamics::forward_kinematics(&self.model, &mut s.data, q);
        dynamics::center_of_mass(&self.model, &s.data)
    }
}
