//! Rigid-body dynamics in three dimensions (seed 001), on the design of the planar
//! core: a [`Model3`] describes bodies and joints, a [`Data3`] holds scratch space,
//! and the algorithms are free functions generic over the scalar.
//!
//! Spatial vectors are written in world axes about the world origin (the
//! fixed-frame form of Featherstone's algebra): a twist is `(ω, v_O)`, the angular
//! velocity and the velocity of the body point at the origin; a wrench is
//! `(n_O, f)`. Joints are revolute about an axis fixed in the parent's frame, or
//! fixed; a spherical joint is three revolutes on massless bodies, as seed 001
//! parameterises it (its singularity is that of the chosen Euler sequence: the
//! first and third axes aligned).

use crate::error::{Error, Result};
use crate::scalar::Scalar;

type V3<T> = [T; 3];
type M3<T> = [[T; 3]; 3];

fn cross<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn add<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale<T: Scalar>(a: &V3<T>, s: T) -> V3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot<T: Scalar>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn mat_vec<T: Scalar>(m: &M3<T>, v: &V3<T>) -> V3<T> {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}
fn mat_mul<T: Scalar>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    let mut r = [[T::c(0.0); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}

/// Rotation by `angle` about the unit `axis` (Rodrigues).
pub fn axis_angle<T: Scalar>(axis: [f64; 3], angle: T) -> M3<T> {
    let (s, c) = (angle.sin(), angle.cos());
    let t = -c + 1.0;
    let [x, y, z] = axis;
    [
        [t * (x * x) + c, t * (x * y) - s * z, t * (x * z) + s * y],
        [t * (x * y) + s * z, t * (y * y) + c, t * (y * z) - s * x],
        [t * (x * z) - s * y, t * (y * z) + s * x, t * (z * z) + c],
    ]
}

/// A twist `(ω, v_O)` or a wrench `(n_O, f)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spatial<T> {
    pub top: V3<T>,
    pub bottom: V3<T>,
}

impl<T: Scalar> Spatial<T> {
    pub fn zero() -> Self {
        Spatial {
            top: [T::c(0.0); 3],
            bottom: [T::c(0.0); 3],
        }
    }
    fn add(&self, o: &Self) -> Self {
        Spatial {
            top: add(&self.top, &o.top),
            bottom: add(&self.bottom, &o.bottom),
        }
    }
    fn scale(&self, s: T) -> Self {
        Spatial {
            top: scale(&self.top, s),
            bottom: scale(&self.bottom, s),
        }
    }
    /// Motion cross motion: `(ω₁ × ω₂, ω₁ × v₂ + v₁ × ω₂)`.
    fn cross_motion(&self, m: &Self) -> Self {
        Spatial {
            top: cross(&self.top, &m.top),
            bottom: add(&cross(&self.top, &m.bottom), &cross(&self.bottom, &m.top)),
        }
    }
    /// Motion cross force: `(ω × n + v × f, ω × f)`.
    fn cross_force(&self, f: &Self) -> Self {
        Spatial {
            top: add(&cross(&self.top, &f.top), &cross(&self.bottom, &f.bottom)),
            bottom: cross(&self.top, &f.bottom),
        }
    }
    /// Power pairing of a twist with a wrench.
    fn pair(&self, f: &Self) -> T {
        dot(&self.top, &f.top) + dot(&self.bottom, &f.bottom)
    }
}

/// How a body hangs on its parent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Joint3 {
    /// Rotation about a unit axis of the joint frame.
    Revolute {
        axis: [f64; 3],
    },
    Fixed,
}

/// A body of a spatial tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Body3 {
    pub name: String,
    pub parent: Option<usize>,
    pub joint: Joint3,
    /// Joint frame in the parent's frame: rotation and origin.
    pub placement_rotation: [[f64; 3]; 3],
    pub placement: [f64; 3],
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: [f64; 3],
    /// Inertia about the centre of mass, body axes.
    pub inertia: [[f64; 3]; 3],
}

/// A spatial tree, bodies ordered parents first.
#[derive(Clone, Debug, PartialEq)]
pub struct Model3 {
    pub bodies: Vec<Body3>,
    pub gravity: [f64; 3],
    pub nq: usize,
    q_index: Vec<Option<usize>>,
}

impl Model3 {
    pub fn new(bodies: Vec<Body3>, gravity: [f64; 3]) -> Result<Self> {
        let mut q_index = vec![];
        let mut nq = 0;
        for (i, b) in bodies.iter().enumerate() {
            if b.parent.is_some_and(|p| p >= i) {
                return Err(Error::Model(format!(
                    "body {i} `{}`: its parent must come before it",
                    b.name
                )));
            }
            if !(b.mass >= 0.0 && b.mass.is_finite()) {
                return Err(Error::Model(format!(
                    "body `{}`: mass must be >= 0",
                    b.name
                )));
            }
            match b.joint {
                Joint3::Revolute { axis } => {
                    let n = dot(&axis, &axis).sqrt();
                    if (n - 1.0).abs() > 1e-9 {
                        return Err(Error::Model(format!(
                            "body `{}`: joint axis must be a unit vector",
                            b.name
                        )));
                    }
                    q_index.push(Some(nq));
                    nq += 1;
                }
                Joint3::Fixed => q_index.push(None),
            }
        }
        Ok(Model3 {
            bodies,
            gravity,
            nq,
            q_index,
        })
    }
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }
}

/// Scratch space.
#[derive(Clone, Debug)]
pub struct Data3<T> {
    /// World rotation and origin of every body frame.
    pub rotation: Vec<M3<T>>,
    pub origin: Vec<V3<T>>,
    /// World motion subspace of every joint (zero for fixed joints).
    pub s: Vec<Spatial<T>>,
    pub v: Vec<Spatial<T>>,
    pub a: Vec<Spatial<T>>,
    pub f: Vec<Spatial<T>>,
    pub tau: Vec<T>,
}

impl<T: Scalar> Data3<T> {
    pub fn new(m: &Model3) -> Self {
        let n = m.bodies.len();
        Data3 {
            rotation: vec![[[T::c(0.0); 3]; 3]; n],
            origin: vec![[T::c(0.0); 3]; n],
            s: vec![Spatial::zero(); n],
            v: vec![Spatial::zero(); n],
            a: vec![Spatial::zero(); n],
            f: vec![Spatial::zero(); n],
            tau: vec![T::c(0.0); m.nq],
        }
    }
}

fn lift<T: Scalar>(m: &[[f64; 3]; 3]) -> M3<T> {
    [
        [T::c(m[0][0]), T::c(m[0][1]), T::c(m[0][2])],
        [T::c(m[1][0]), T::c(m[1][1]), T::c(m[1][2])],
        [T::c(m[2][0]), T::c(m[2][1]), T::c(m[2][2])],
    ]
}
fn lift_v<T: Scalar>(v: &[f64; 3]) -> V3<T> {
    [T::c(v[0]), T::c(v[1]), T::c(v[2])]
}

/// Poses and joint subspaces at `q`.
pub fn forward_kinematics<T: Scalar>(m: &Model3, d: &mut Data3<T>, q: &[T]) {
    for (i, b) in m.bodies.iter().enumerate() {
        let (rp, op) = match b.parent {
            Some(p) => (d.rotation[p], d.origin[p]),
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
                let k = m.q_index[i].expect("revolute");
                d.rotation[i] = mat_mul(&rj, &axis_angle(axis, q[k]));
                let aw = mat_vec(&rj, &lift_v(&axis));
                d.s[i] = Spatial {
                    top: aw,
                    bottom: cross(&o, &aw),
                };
            }
            Joint3::Fixed => {
                d.rotation[i] = rj;
                d.s[i] = Spatial::zero();
            }
        }
        d.origin[i] = o;
    }
}

/// The momentum `I v` of body `i` (world axes, about the origin).
fn momentum<T: Scalar>(m: &Model3, d: &Data3<T>, i: usize, v: &Spatial<T>) -> Spatial<T> {
    let b = &m.bodies[i];
    let r = &d.rotation[i];
    let c = add(&d.origin[i], &mat_vec(r, &lift_v(&b.com)));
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

/// An external wrench on a body: force at a point of the body frame, and a moment (world axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench3<T> {
    pub body: usize,
    pub point: [f64; 3],
    pub force: [T; 3],
    pub moment: [T; 3],
}

/// Inverse dynamics `τ = M q̈ + h − Σ Jᵀ f_ext` by the recursive Newton-Euler algorithm.
pub fn rnea<'d, T: Scalar>(
    m: &Model3,
    d: &'d mut Data3<T>,
    q: &[T],
    qd: &[T],
    qdd: &[T],
    fext: &[Wrench3<T>],
) -> &'d [T] {
    forward_kinematics(m, d, q);
    let g = lift_v::<T>(&m.gravity);
    let a0 = Spatial {
        top: [T::c(0.0); 3],
        bottom: scale(&g, T::c(-1.0)),
    };
    for i in 0..m.bodies.len() {
        let (vp, ap) = match m.bodies[i].parent {
            Some(p) => (d.v[p], d.a[p]),
            None => (Spatial::zero(), a0),
        };
        let (v, a) = match m.q_index[i] {
            Some(k) => {
                let sv = d.s[i].scale(qd[k]);
                let v = vp.add(&sv);
                (v, ap.add(&d.s[i].scale(qdd[k])).add(&v.cross_motion(&sv)))
            }
            None => (vp, ap),
        };
        d.v[i] = v;
        d.a[i] = a;
        let h = momentum(m, d, i, &v);
        d.f[i] = momentum(m, d, i, &a).add(&v.cross_force(&h));
    }
    for w in fext {
        let b = w.body;
        let p = add(&d.origin[b], &mat_vec(&d.rotation[b], &lift_v(&w.point)));
        let fe = Spatial {
            top: add(&w.moment, &cross(&p, &w.force)),
            bottom: w.force,
        };
        d.f[b] = d.f[b].add(&fe.scale(T::c(-1.0)));
    }
    for i in (0..m.bodies.len()).rev() {
        if let Some(k) = m.q_index[i] {
            d.tau[k] = d.s[i].pair(&d.f[i]);
        }
        if let Some(p) = m.bodies[i].parent {
            let fi = d.f[i];
            d.f[p] = d.f[p].add(&fi);
        }
    }
    &d.tau
}

/// The wrench the world applies to the roots (world axes, about the origin), after `rnea`.
pub fn base_wrench<T: Scalar>(m: &Model3, d: &Data3<T>) -> Spatial<T> {
    let mut w = Spatial::zero();
    for (i, b) in m.bodies.iter().enumerate() {
        if b.parent.is_none() {
            w = w.add(&d.f[i]);
        }
    }
    w
}

/// The joint-space mass matrix, row-major, by unit accelerations through RNEA
/// without gravity or velocity.
pub fn mass_matrix<T: Scalar>(m: &Model3, d: &mut Data3<T>, q: &[T]) -> Vec<T> {
    let n = m.nq;
    let mut out = vec![T::c(0.0); n * n];
    let zero = vec![T::c(0.0); n];
    let mut m0 = m.clone();
    m0.gravity = [0.0; 3];
    for j in 0..n {
        let mut e = zero.clone();
        e[j] = T::c(1.0);
        let col = rnea(&m0, d, q, &zero, &e, &[]);
        for i in 0..n {
            out[i * n + j] = col[i];
        }
    }
    out
}

/// World position of a body point.
pub fn point_position<T: Scalar>(d: &Data3<T>, body: usize, point: [f64; 3]) -> [T; 3] {
    add(
        &d.origin[body],
        &mat_vec(&d.rotation[body], &lift_v(&point)),
    )
}

/// Kinetic energy (after `rnea` or velocities set).
pub fn kinetic_energy<T: Scalar>(m: &Model3, d: &Data3<T>) -> T {
    let mut e = T::c(0.0);
    for i in 0..m.bodies.len() {
        let h = momentum(m, d, i, &d.v[i]);
        e += d.v[i].pair(&h) * 0.5;
    }
    e
}

/// The 6 × n Jacobian of a body (rows: ω, then the velocity of the body point
/// `point`), world axes, row-major, after `forward_kinematics`.
pub fn frame_jacobian<T: Scalar>(
    m: &Model3,
    d: &Data3<T>,
    body: usize,
    point: [f64; 3],
    out: &mut [T],
) {
    let n = m.nq;
    debug_assert_eq!(out.len(), 6 * n);
    out.iter_mut().for_each(|x| *x = T::c(0.0));
    let p = point_position(d, body, point);
    let mut i = Some(body);
    while let Some(b) = i {
        if let Some(k) = m.q_index[b] {
            let s = d.s[b];
            // velocity of p from the joint's twist: v_O + ω × p
            let vp = add(&s.bottom, &cross(&s.top, &p));
            for r in 0..3 {
                out[r * n + k] = s.top[r];
                out[(3 + r) * n + k] = vp[r];
            }
        }
        i = m.bodies[b].parent;
    }
}

/// The acceleration of a body point (world axes) when q̈ = 0 and without gravity:
/// the `J̇q̇` of the point, so that its whole acceleration is `J q̈ + J̇q̇`. Runs
/// forward kinematics and a velocity pass; leaves `d.v` and `d.a` set.
pub fn point_bias_acceleration<T: Scalar>(
    m: &Model3,
    d: &mut Data3<T>,
    body: usize,
    point: [f64; 3],
    q: &[T],
    qd: &[T],
) -> [T; 3] {
    forward_kinematics(m, d, q);
    for i in 0..m.bodies.len() {
        let (vp, ap) = match m.bodies[i].parent {
            Some(p) => (d.v[p], d.a[p]),
            None => (Spatial::zero(), Spatial::zero()),
        };
        let (v, a) = match m.q_index[i] {
            Some(k) => {
                let sv = d.s[i].scale(qd[k]);
                let v = vp.add(&sv);
                (v, ap.add(&v.cross_motion(&sv)))
            }
            None => (vp, ap),
        };
        d.v[i] = v;
        d.a[i] = a;
    }
    // classical acceleration of a body-fixed point from the spatial one:
    // p̈ = a_O + ω × v_O + ω̇ × p + ω × (ω × p)
    let p = point_position(d, body, point);
    let (v, a) = (d.v[body], d.a[body]);
    let w = v.top;
    add(
        &add(&a.bottom, &cross(&w, &v.bottom)),
        &add(&cross(&a.top, &p), &cross(&w, &cross(&w, &p))),
    )
}

/// The generalised force `Jᵀ f` of a force `force` (world axes) at a body point,
/// into `out` (length `nq`), after `forward_kinematics`; also the force as a
/// wrench about the world origin, which is what it adds to the base reaction.
/// No allocation: the chain is walked from the body to the root.
pub fn point_force_generalised<T: Scalar>(
    m: &Model3,
    d: &Data3<T>,
    body: usize,
    point: [f64; 3],
    force: [T; 3],
    out: &mut [T],
) -> Spatial<T> {
    out.iter_mut().for_each(|x| *x = T::c(0.0));
    let p = point_position(d, body, point);
    let w = Spatial {
        top: cross(&p, &force),
        bottom: force,
    };
    let mut i = Some(body);
    while let Some(b) = i {
        if let Some(k) = m.q_index[b] {
            out[k] = d.s[b].pair(&w);
        }
        i = m.bodies[b].parent;
    }
    w
}

/// Forward dynamics `q̈ = M⁻¹(τ + Σ Jᵀ f_ext − h)`.
pub fn forward_dynamics<T: Scalar>(
    m: &Model3,
    d: &mut Data3<T>,
    q: &[T],
    qd: &[T],
    tau: &[T],
    fext: &[Wrench3<T>],
) -> Result<Vec<T>> {
    let n = m.nq;
    let zero = vec![T::c(0.0); n];
    let h = rnea(m, d, q, qd, &zero, fext).to_vec();
    let mut mm = mass_matrix(m, d, q);
    let mut rhs: Vec<T> = (0..n).map(|i| tau[i] - h[i]).collect();
    if !crate::dynamics::linalg::cholesky_in_place(&mut mm, n) {
        return Err(Error::Singular(
            "the 3D mass matrix is not positive definite".into(),
        ));
    }
    crate::dynamics::linalg::cholesky_solve(&mm, n, &mut rhs);
    Ok(rhs)
}
