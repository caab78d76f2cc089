//! Spatial algebra in three dimensions (Featherstone 2008, ch. 2), in the
//! fixed-frame form the planar [`crate::spatial`] uses: every vector in world axes
//! about the world origin, so that the recursions need no coordinate transforms
//! and composite inertias are plain sums.

use crate::scalar::Scalar;

pub(super) type V3<T> = [T; 3];
pub(super) type M3<T> = [[T; 3]; 3];

pub(super) fn cross<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub(super) fn add<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(super) fn scale<T: Scalar>(a: &V3<T>, s: T) -> V3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(super) fn dot<T: Scalar>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(super) fn mat_vec<T: Scalar>(m: &M3<T>, v: &V3<T>) -> V3<T> {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}
pub(super) fn mat_mul<T: Scalar>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    let mut r = [[T::c(0.0); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}
pub(super) fn lift<T: Scalar>(m: &[[f64; 3]; 3]) -> M3<T> {
    [
        [T::c(m[0][0]), T::c(m[0][1]), T::c(m[0][2])],
        [T::c(m[1][0]), T::c(m[1][1]), T::c(m[1][2])],
        [T::c(m[2][0]), T::c(m[2][1]), T::c(m[2][2])],
    ]
}
pub(super) fn lift_v<T: Scalar>(v: &[f64; 3]) -> V3<T> {
    [T::c(v[0]), T::c(v[1]), T::c(v[2])]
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
    /// Angular part: `ω` (rad/s) of a twist, `n_O` (N m, about the world origin)
    /// of a wrench.
    pub top: V3<T>,
    /// Linear part: `v_O` (m/s) of a twist, `f` (N) of a wrench.
    pub bottom: V3<T>,
}

impl<T: Scalar> Spatial<T> {
    /// The zero twist or wrench.
    pub fn zero() -> Self {
        Spatial {
            top: [T::c(0.0); 3],
            bottom: [T::c(0.0); 3],
        }
    }
    pub(super) fn add(&self, o: &Self) -> Self {
        Spatial {
            top: add(&self.top, &o.top),
            bottom: add(&self.bottom, &o.bottom),
        }
    }
    pub(super) fn scale(&self, s: T) -> Self {
        Spatial {
            top: scale(&self.top, s),
            bottom: scale(&self.bottom, s),
        }
    }
    /// Motion cross motion: `(ω₁ × ω₂, ω₁ × v₂ + v₁ × ω₂)`.
    pub(super) fn cross_motion(&self, m: &Self) -> Self {
        Spatial {
            top: cross(&self.top, &m.top),
            bottom: add(&cross(&self.top, &m.bottom), &cross(&self.bottom, &m.top)),
        }
    }
    /// Motion cross force: `(ω × n + v × f, ω × f)`.
    pub(super) fn cross_force(&self, f: &Self) -> Self {
        Spatial {
            top: add(&cross(&self.top, &f.top), &cross(&self.bottom, &f.bottom)),
            bottom: cross(&self.top, &f.bottom),
        }
    }
    /// Power pairing of a twist with a wrench.
    pub(super) fn pair(&self, f: &Self) -> T {
        dot(&self.top, &f.top) + dot(&self.bottom, &f.bottom)
    }
}

/// A spatial inertia in world axes about the world origin (Featherstone 2008,
/// §2.13): the mass `m` (kg), the first moment `h = m c` (kg m) and the rotational
/// inertia about the origin `I_O = I_c + m (|c|² 1 − c cᵀ)` (kg m²). In this form
/// the inertias of bodies rigidly joined simply add, which is what the composite
/// rigid-body algorithm needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia3<T> {
    /// Mass `m` (kg).
    pub mass: T,
    /// First moment `h = m c` (kg m), world axes.
    pub h: V3<T>,
    /// Rotational inertia about the world origin `I_O` (kg m²), world axes.
    pub i: M3<T>,
}

impl<T: Scalar> Inertia3<T> {
    /// No mass: the neutral element of the composite sums.
    pub fn zero() -> Self {
        Inertia3 {
            mass: T::c(0.0),
            h: [T::c(0.0); 3],
            i: [[T::c(0.0); 3]; 3],
        }
    }
    /// A body of mass `mass` whose centre of mass is at `c` (world) and whose frame
    /// has world rotation `r`, with `inertia` about the centre of mass in body axes.
    pub fn from_body(mass: f64, c: V3<T>, r: &M3<T>, inertia: &[[f64; 3]; 3]) -> Self {
        // world inertia about the CoM, R I Rᵀ, then the parallel axes to the origin
        let ri = mat_mul(r, &lift(inertia));
        let mut i = [[T::c(0.0); 3]; 3];
        let cc = dot(&c, &c);
        for a in 0..3 {
            for b in 0..3 {
                let rirt = ri[a][0] * r[b][0] + ri[a][1] * r[b][1] + ri[a][2] * r[b][2];
                let shift = if a == b {
                    cc - c[a] * c[b]
                } else {
                    -c[a] * c[b]
                };
                i[a][b] = rirt + shift * mass;
            }
        }
        Inertia3 {
            mass: T::c(mass),
            h: scale(&c, T::c(mass)),
            i,
        }
    }
    /// The momentum `I v = (I_O ω + h × v_O, m v_O − h × ω)` of a twist.
    pub fn apply(&self, v: &Spatial<T>) -> Spatial<T> {
        let hv = cross(&self.h, &v.bottom);
        let hw = cross(&self.h, &v.top);
        let iw = mat_vec(&self.i, &v.top);
        Spatial {
            top: add(&iw, &hv),
            bottom: [
                self.mass * v.bottom[0] - hw[0],
                self.mass * v.bottom[1] - hw[1],
                self.mass * v.bottom[2] - hw[2],
            ],
        }
    }
}

impl<T: Scalar> std::ops::AddAssign for Inertia3<T> {
    fn add_assign(&mut self, o: Self) {
        self.mass += o.mass;
        for a in 0..3 {
            self.h[a] += o.h[a];
            for b in 0..3 {
                self.i[a][b] += o.i[a][b];
            }
        }
    }
}
