//! Forward kinematics, point and centre-of-mass kinematics and Jacobians.

use super::Data;
use crate::model::{JointType, Model};
use crate::scalar::Scalar;
use crate::spatial::{Inertia, Motion, Pose};

/// Positions only: body poses, joint motion subspaces and body inertias.
pub fn forward_kinematics<T: Scalar>(model: &Model, data: &mut Data<T>, q: &[T]) {
    debug_assert_eq!(q.len(), model.nq);
    for (i, b) in model.bodies.iter().enumerate() {
        let parent = match b.parent {
            Some(p) => data.pose[p],
            None => Pose::identity(),
        };
        let pl = Pose::new(
            T::c(b.placement.angle),
            T::c(b.placement.x),
            T::c(b.placement.y),
        );
        let joint_frame = parent.compose(&pl);
        let (pose, s) = match (b.joint, model.q_index[i]) {
            (JointType::Revolute, Some(k)) => {
                // axis through the joint origin o: S = (1, o_y, -o_x)
                (
                    joint_frame.rotated(q[k]),
                    Motion::new(T::one(), joint_frame.y, -joint_frame.x),
                )
            }
            (JointType::Prismatic, Some(k)) => (
                joint_frame.translated_x(q[k]),
                Motion::new(T::zero(), joint_frame.c, joint_frame.s),
            ),
            _ => (joint_frame, Motion::zero()),
        };
        data.pose[i] = pose;
        data.s[i] = s;
        let c = pose.apply([T::c(b.com[0]), T::c(b.com[1])]);
        data.inertia[i] = Inertia::from_body(b.mass, c, b.inertia);
    }
}

/// Positions, velocities and accelerations (gravity-free) of every body.
pub fn update_kinematics<T: Scalar>(model: &Model, data: &mut Data<T>, q: &[T], v: &[T], a: &[T]) {
    forward_kinematics(model, data, q);
    for (i, b) in model.bodies.iter().enumerate() {
        let (vp, ap) = match b.parent {
            Some(p) => (data.v[p], data.a[p]),
            None => (Motion::zero(), Motion::zero()),
        };
        match model.q_index[i] {
            Some(k) => {
                let s = data.s[i];
                let vi = vp + s * v[k];
                data.v[i] = vi;
                data.a[i] = ap + s * a[k] + vi.cross_motion(&s) * v[k];
            }
            None => {
                data.v[i] = vp;
                data.a[i] = ap;
            }
        }
    }
}

/// World position of a point given in a body's frame. Needs `forward_kinematics`.
pub fn point_position<T: Scalar>(data: &Data<T>, body: usize, point: [f64; 2]) -> [T; 2] {
    data.pose[body].apply([T::c(point[0]), T::c(point[1])])
}

/// World velocity of a body point. Needs `update_kinematics`.
pub fn point_velocity<T: Scalar>(data: &Data<T>, body: usize, point: [f64; 2]) -> [T; 2] {
    data.v[body].point_velocity(point_position(data, body, point))
}

/// World (classical) acceleration of a body point. Needs `update_kinematics`.
pub fn point_acceleration<T: Scalar>(data: &Data<T>, body: usize, point: [f64; 2]) -> [T; 2] {
    let p = point_position(data, body, point);
    let v = data.v[body];
    let vp = v.point_velocity(p);
    let ap = data.a[body].point_velocity(p);
    // classical = spatial linear part at p + w z x v_p
    [ap[0] - v.w * vp[1], ap[1] + v.w * vp[0]]
}

/// Jacobian of a body point: rows (angular velocity of the body, x, y), `3 × nq`
/// row-major into `out`. Needs `forward_kinematics`.
pub fn point_jacobian<T: Scalar>(
    model: &Model,
    data: &Data<T>,
    body: usize,
    point: [f64; 2],
    out: &mut [T],
) {
    let n = model.nq;
    debug_assert_eq!(out.len(), 3 * n);
    out.iter_mut().for_each(|x| *x = T::zero());
    let p = point_position(data, body, point);
    for &j in &model.support[body] {
        let k = model.q_index[j].unwrap();
        let s = data.s[j];
        let pv = s.point_velocity(p);
        out[k] = s.w;
        out[n + k] = pv[0];
        out[2 * n + k] = pv[1];
    }
}

/// Whole-body centre of mass. Needs `forward_kinematics`.
pub fn center_of_mass<T: Scalar>(model: &Model, data: &Data<T>) -> [T; 2] {
    let mut hx = T::zero();
    let mut hy = T::zero();
    for i in 0..model.nbodies() {
        hx += data.inertia[i].hx;
        hy += data.inertia[i].hy;
    }
    let m = model.total_mass();
    [hx / m, hy / m]
}

/// Centre-of-mass velocity. Needs `update_kinematics`.
pub fn com_velocity<T: Scalar>(model: &Model, data: &Data<T>) -> [T; 2] {
    let mut out = [T::zero(); 2];
    for (i, b) in model.bodies.iter().enumerate() {
        let v = point_velocity(data, i, b.com);
        out[0] += v[0] * b.mass;
        out[1] += v[1] * b.mass;
    }
    let m = model.total_mass();
    [out[0] / m, out[1] / m]
}

/// Centre-of-mass acceleration. Needs `update_kinematics`.
pub fn com_acceleration<T: Scalar>(model: &Model, data: &Data<T>) -> [T; 2] {
    let mut out = [T::zero(); 2];
    for (i, b) in model.bodies.iter().enumerate() {
        let a = point_acceleration(data, i, b.com);
        out[0] += a[0] * b.mass;
        out[1] += a[1] * b.mass;
    }
    let m = model.total_mass();
    [out[0] / m, out[1] / m]
}

/// Centre-of-mass Jacobian, `2 × nq` row-major. Needs `forward_kinematics`.
pub fn com_jacobian<T: Scalar>(model: &Model, data: &Data<T>, out: &mut [T]) {
    let n = model.nq;
    debug_assert_eq!(out.len(), 2 * n);
    out.iter_mut().for_each(|x| *x = T::zero());
    let mt = model.total_mass();
    for (i, b) in model.bodies.iter().enumerate() {
        if b.mass == 0.0 {
            continue;
        }
        let p = point_position(data, i, b.com);
        let w = b.mass / mt;
        for &j in &model.support[i] {
            let k = model.q_index[j].unwrap();
            let pv = data.s[j].point_velocity(p);
            out[k] += pv[0] * w;
            out[n + k] += pv[1] * w;
        }
    }
}
