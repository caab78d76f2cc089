//! Forward kinematics, point kinematics, Jacobians and kinetic energy in 3D.

use super::algebra::{Spatial, add, cross, lift, lift_v, mat_mul, mat_vec, scale};
use super::{Data3, Joint3, Model3};
use crate::scalar::Scalar;

/// Poses and joint subspaces at `q`.
pub fn forward_kinematics<T: Scalar>(model: &Model3, data: &mut Data3<T>, q: &[T]) {
    debug_assert_eq!(q.len(), model.nq);
    for (i, b) in model.bodies.iter().enumerate() {
        let (rp, op) = match b.parent {
            Some(p) => (data.rotation[p], data.origin[p]),
            None => {
                let mut id = [[T::c(0.0); 3]; 3];
                for k in 0..3 {
                    id[k][k] = T::c(1.0);
                }
                (id, [T::c(0.0); 3])
            }
        };
        let rj = mat_mul(&rp, &lift(&b.placement_rotation));
        let o = add(&op, &mat_vec(&rp, &lift_v(&b.placement)));
        match b.joint {
            Joint3::Revolute { axis } => {
                let k = model.q_index[i].expect("revolute");
                data.rotation[i] = mat_mul(&rj, &super::axis_angle(axis, q[k]));
                let aw = mat_vec(&rj, &lift_v(&axis));
                // the axis through the joint origin o: S = (a, o × a)
                data.s[i] = Spatial {
                    top: aw,
                    bottom: cross(&o, &aw),
                };
            }
            Joint3::Fixed => {
                data.rotation[i] = rj;
                data.s[i] = Spatial::zero();
            }
        }
        data.origin[i] = o;
    }
}

/// The momentum `I v` of body `i` (world axes, about the origin), straight from
/// its pose: what `rnea` uses, one body at a time.
pub(super) fn momentum<T: Scalar>(
    model: &Model3,
    data: &Data3<T>,
    i: usize,
    v: &Spatial<T>,
) -> Spatial<T> {
    let b = &model.bodies[i];
    let r = &data.rotation[i];
    let c = add(&data.origin[i], &mat_vec(r, &lift_v(&b.com)));
    let mass = T::c(b.mass);
    let lin = scale(&add(&v.bottom, &cross(&v.top, &c)), mass);
    // world inertia about the CoM: R I Rᵀ
    let ib = lift(&b.inertia);
    let w_body = [
        r[0][0] * v.top[0] + r[1][0] * v.top[1] + r[2][0] * v.top[2],
        r[0][1] * v.top[0] + r[1][1] * v.top[1] + r[2][1] * v.top[2],
        r[0][2] * v.top[0] + r[1][2] * v.top[1] + r[2][2] * v.top[2],
    ];
    let ang_c = mat_vec(r, &mat_vec(&ib, &w_body));
    Spatial {
        top: add(&ang_c, &cross(&c, &lin)),
        bottom: lin,
    }
}

/// World position (m) of a point given in a body's frame. Needs `forward_kinematics`.
pub fn point_position<T: Scalar>(data: &Data3<T>, body: usize, point: [f64; 3]) -> [T; 3] {
    add(
        &data.origin[body],
        &mat_vec(&data.rotation[body], &lift_v(&point)),
    )
}

/// Kinetic energy (J), after `rnea` or with the velocities otherwise set.
pub fn kinetic_energy<T: Scalar>(model: &Model3, data: &Data3<T>) -> T {
    let mut e = T::c(0.0);
    for i in 0..model.bodies.len() {
        let h = momentum(model, data, i, &data.v[i]);
        e += data.v[i].pair(&h) * 0.5;
    }
    e
}

/// The 6 × n Jacobian of a body (rows: ω, then the velocity of the body point
/// `point`), world axes, row-major, after `forward_kinematics`.
pub fn frame_jacobian<T: Scalar>(
    model: &Model3,
    data: &Data3<T>,
    body: usize,
    point: [f64; 3],
    out: &mut [T],
) {
    let n = model.nq;
    debug_assert_eq!(out.len(), 6 * n);
    out.iter_mut().for_each(|x| *x = T::c(0.0));
    let p = point_position(data, body, point);
    let mut i = Some(body);
    while let Some(b) = i {
        if let Some(k) = model.q_index[b] {
            let s = data.s[b];
            // velocity of p from the joint's twist: v_O + ω × p
            let vp = add(&s.bottom, &cross(&s.top, &p));
            for r in 0..3 {
                out[r * n + k] = s.top[r];
                out[(3 + r) * n + k] = vp[r];
            }
        }
        i = model.bodies[b].parent;
    }
}

/// The acceleration of a body point (world axes) when the joint accelerations are
/// zero and without gravity: the `J̇v` of the point, so that its whole acceleration
/// is `J a + J̇v`. Runs forward kinematics and a velocity pass; leaves `data.v` and
/// `data.a` set.
pub fn point_bias_acceleration<T: Scalar>(
    model: &Model3,
    data: &mut Data3<T>,
    body: usize,
    point: [f64; 3],
    q: &[T],
    v: &[T],
) -> [T; 3] {
    forward_kinematics(model, data, q);
    for i in 0..model.bodies.len() {
        let (vp, ap) = match model.bodies[i].parent {
            Some(p) => (data.v[p], data.a[p]),
            None => (Spatial::zero(), Spatial::zero()),
        };
        let (vi, ai) = match model.q_index[i] {
            Some(k) => {
                let sv = data.s[i].scale(v[k]);
                let vi = vp.add(&sv);
                (vi, ap.add(&vi.cross_motion(&sv)))
            }
            None => (vp, ap),
        };
        data.v[i] = vi;
        data.a[i] = ai;
    }
    // classical acceleration of a body-fixed point from the spatial one:
    // p̈ = a_O + ω × v_O + ω̇ × p + ω × (ω × p)
    let p = point_position(data, body, point);
    let (vb, ab) = (data.v[body], data.a[body]);
    let w = vb.top;
    add(
        &add(&ab.bottom, &cross(&w, &vb.bottom)),
        &add(&cross(&ab.top, &p), &cross(&w, &cross(&w, &p))),
    )
}

/// The generalised force `Jᵀ f` of a force `force` (N, world axes) at a body
/// point, into `out` (length `nq`), after `forward_kinematics`; also the force as a
/// wrench about the world origin, which is what it adds to the base reaction.
/// No allocation: the chain is walked from the body to the root.
pub fn point_force_generalised<T: Scalar>(
    model: &Model3,
    data: &Data3<T>,
    body: usize,
    point: [f64; 3],
    force: [T; 3],
    out: &mut [T],
) -> Spatial<T> {
    out.iter_mut().for_each(|x| *x = T::c(0.0));
    let p = point_position(data, body, point);
    let w = Spatial {
        top: cross(&p, &force),
        bottom: force,
    };
    let mut i = Some(body);
    while let Some(b) = i {
        if let Some(k) = model.q_index[b] {
            out[k] = data.s[b].pair(&w);
        }
        i = model.bodies[b].parent;
    }
    w
}
