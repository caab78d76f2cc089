//! [`Closure::Exact`]: the three dependent coordinates solved from c(q) = 0 at
//! every instant, by Newton's method in f64 and one exact step in the scalar (the
//! implicit function theorem's derivatives).

use super::*;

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

impl Standing3dProblem {
    /// [`Closure::Exact`]: fill in the dependent coordinates, rates and
    /// accelerations. Newton's method in f64 from the straight line between the
    /// poses (steps capped at 0.25 rad), then one Newton step in `T`, which carries
    /// the exact derivatives of the root (implicit function theorem). `false` if
    /// Newton does not converge, ends more than a radian from the straight line
    /// (another branch), or meets a singular Jacobian.
    pub(super) fn solve_dependent<T: Scalar>(&self, q: &mut [[T; 11]; 3], t: f64) -> bool {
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
}
