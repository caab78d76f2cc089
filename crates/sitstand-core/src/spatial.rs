//! Planar spatial algebra (Featherstone, "Rigid Body Dynamics Algorithms", ch. 2,
//! restricted to the x-y plane).
//!
//! Every spatial quantity here is expressed in the world frame at the world
//! origin (Featherstone's fixed-frame formulation). In the plane that makes
//! composite inertias plain sums and transforms unnecessary in the recursions.
//!
//! * [`Motion`] `(w, vx, vy)`: angular velocity about z and the velocity of the
//!   body-fixed point that currently coincides with the world origin.
//! * [`Force`] `(n, fx, fy)`: moment about the world origin (z) and force.
//! * [`Inertia`]: mass, first moment `m c` and rotational inertia about the origin.

use crate::scalar::Scalar;
use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// A planar spatial motion vector (twist or spatial acceleration), world frame at the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion<T> {
    /// Angular velocity about z (rad/s; rad/s² for an acceleration),
    /// counter-clockwise positive.
    pub w: T,
    /// x velocity (m/s) of the body-fixed point at the world origin.
    pub vx: T,
    /// y velocity (m/s) of that point.
    pub vy: T,
}

/// A planar spatial force vector (wrench), world frame at the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Force<T> {
    /// Moment about the world origin, about z (N m), counter-clockwise positive.
    pub n: T,
    /// Force along x (N).
    pub fx: T,
    /// Force along y (N).
    pub fy: T,
}

impl<T: Scalar> Motion<T> {
    /// The twist `(w, vx, vy)`, see the fields.
    #[inline(always)]
    pub fn new(w: T, vx: T, vy: T) -> Self {
        Self { w, vx, vy }
    }
    /// No motion.
    #[inline(always)]
    pub fn zero() -> Self {
        Self::new(T::zero(), T::zero(), T::zero())
    }
    /// Motion cross motion, `self ×ₘ m` (the derivative of `m` moving with velocity `self`).
    #[inline(always)]
    pub fn cross_motion(&self, m: &Motion<T>) -> Motion<T> {
        // (w1, v1) x (w2, v2) = (0, w1 z x v2 - w2 z x v1), z x (a, b) = (-b, a)
        Motion::new(
            T::zero(),
            -self.w * m.vy + m.w * self.vy,
            self.w * m.vx - m.w * self.vx,
        )
    }
    /// Motion cross force, `self ×* f`.
    #[inline(always)]
    pub fn cross_force(&self, f: &Force<T>) -> Force<T> {
        // (w, v) x* (n, f) = (v x f, w z x f)
        Force {
            n: self.vx * f.fy - self.vy * f.fx,
            fx: -self.w * f.fy,
            fy: self.w * f.fx,
        }
    }
    /// Power pairing `self · f`.
    #[inline(always)]
    pub fn dot(&self, f: &Force<T>) -> T {
        self.w * f.n + self.vx * f.fx + self.vy * f.fy
    }
    /// Classical (linear) velocity of the world point `p` moving with this twist.
    #[inline(always)]
    pub fn point_velocity(&self, p: [T; 2]) -> [T; 2] {
        [self.vx - self.w * p[1], self.vy + self.w * p[0]]
    }
    /// Every component times `s`.
    pub fn scale(&self, s: T) -> Motion<T> {
        Motion::new(self.w * s, self.vx * s, self.vy * s)
    }
}

impl<T: Scalar> Force<T> {
    /// The wrench `(n, fx, fy)`, see the fields.
    #[inline(always)]
    pub fn new(n: T, fx: T, fy: T) -> Self {
        Self { n, fx, fy }
    }
    /// No force.
    #[inline(always)]
    pub fn zero() -> Self {
        Self::new(T::zero(), T::zero(), T::zero())
    }
    /// The wrench of a force `f` acting at world point `p` plus a pure moment `m`.
    #[inline(always)]
    pub fn at_point(p: [T; 2], f: [T; 2], m: T) -> Self {
        Self::new(m + p[0] * f[1] - p[1] * f[0], f[0], f[1])
    }
    /// Moment of this wrench about world point `p`.
    #[inline(always)]
    pub fn moment_about(&self, p: [T; 2]) -> T {
        self.n - (p[0] * self.fy - p[1] * self.fx)
    }
}

macro_rules! impl_vec_ops {
    ($t:ident, $a:ident, $b:ident, $c:ident) => {
        impl<T: Scalar> Add for $t<T> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                $t {
                    $a: self.$a + o.$a,
                    $b: self.$b + o.$b,
                    $c: self.$c + o.$c,
                }
            }
        }
        impl<T: Scalar> Sub for $t<T> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                $t {
                    $a: self.$a - o.$a,
                    $b: self.$b - o.$b,
                    $c: self.$c - o.$c,
                }
            }
        }
        impl<T: Scalar> AddAssign for $t<T> {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                self.$a += o.$a;
                self.$b += o.$b;
                self.$c += o.$c;
            }
        }
        impl<T: Scalar> Neg for $t<T> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                $t {
                    $a: -self.$a,
                    $b: -self.$b,
                    $c: -self.$c,
                }
            }
        }
        impl<T: Scalar> Mul<T> for $t<T> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, s: T) -> Self {
                $t {
                    $a: self.$a * s,
                    $b: self.$b * s,
                    $c: self.$c * s,
                }
            }
        }
    };
}
impl_vec_ops!(Motion, w, vx, vy);
impl_vec_ops!(Force, n, fx, fy);

/// Planar spatial inertia about the world origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia<T> {
    /// Mass (kg).
    pub m: T,
    /// First moment of mass `m c_x` (kg m; c: centre of mass, world).
    pub hx: T,
    /// First moment of mass `m c_y` (kg m).
    pub hy: T,
    /// Rotational inertia about the world origin, `I_c + m |c|²`.
    pub io: T,
}

impl<T: Scalar> Inertia<T> {
    /// No mass: the neutral element of the composite-inertia sums.
    pub fn zero() -> Self {
        Self {
            m: T::zero(),
            hx: T::zero(),
            hy: T::zero(),
            io: T::zero(),
        }
    }
    /// Inertia of a body of mass `m`, centre of mass `c` (world) and inertia `ic` about `c`.
    #[inline(always)]
    pub fn from_body(m: f64, c: [T; 2], ic: f64) -> Self {
        let hx = c[0] * m;
        let hy = c[1] * m;
        Self {
            m: T::c(m),
            hx,
            hy,
            io: (c[0] * c[0] + c[1] * c[1]) * m + ic,
        }
    }
    /// Momentum `I v`.
    #[inline(always)]
    pub fn apply(&self, v: &Motion<T>) -> Force<T> {
        // f = m v + w z x h ; n = io w + h x v
        Force {
            n: self.io * v.w + self.hx * v.vy - self.hy * v.vx,
            fx: self.m * v.vx - v.w * self.hy,
            fy: self.m * v.vy + v.w * self.hx,
        }
    }
}

impl<T: Scalar> Add for Inertia<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            m: self.m + o.m,
            hx: self.hx + o.hx,
            hy: self.hy + o.hy,
            io: self.io + o.io,
        }
    }
}
impl<T: Scalar> AddAssign for Inertia<T> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

/// A planar rigid transform: rotation by angle (stored as cos, sin) then translation.
/// Maps local coordinates to the frame it is expressed in: `p = R p_local + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<T> {
    /// `cos` of the rotation angle.
    pub c: T,
    /// `sin` of the rotation angle.
    pub s: T,
    /// Translation along x (m): the local origin in the outer frame.
    pub x: T,
    /// Translation along y (m).
    pub y: T,
    /// The rotation angle itself (kept so that absolute segment angles are exact).
    pub angle: T,
}

impl<T: Scalar> Pose<T> {
    /// No rotation, no translation.
    pub fn identity() -> Self {
        Self {
            c: T::one(),
            s: T::zero(),
            x: T::zero(),
            y: T::zero(),
            angle: T::zero(),
        }
    }
    /// Rotation by `angle` (rad, counter-clockwise), then translation `(x, y)` (m).
    pub fn new(angle: T, x: T, y: T) -> Self {
        let (s, c) = angle.sin_cos();
        Self { c, s, x, y, angle }
    }
    /// A point given in local coordinates, in the outer frame.
    #[inline(always)]
    pub fn apply(&self, p: [T; 2]) -> [T; 2] {
        [
            self.c * p[0] - self.s * p[1] + self.x,
            self.s * p[0] + self.c * p[1] + self.y,
        ]
    }
    /// A direction given in local coordinates, in the outer frame.
    #[inline(always)]
    pub fn rotate(&self, d: [T; 2]) -> [T; 2] {
        [self.c * d[0] - self.s * d[1], self.s * d[0] + self.c * d[1]]
    }
    /// `self * other`.
    #[inline(always)]
    pub fn compose(&self, o: &Pose<T>) -> Pose<T> {
        let p = self.apply([o.x, o.y]);
        Pose {
            c: self.c * o.c - self.s * o.s,
            s: self.s * o.c + self.c * o.s,
            x: p[0],
            y: p[1],
            angle: self.angle + o.angle,
        }
    }
    /// Compose with a pure rotation by `q` (a revolute joint), using its sin and cos.
    #[inline(always)]
    pub fn rotated(&self, q: T) -> Pose<T> {
        let (s, c) = q.sin_cos();
        Pose {
            c: self.c * c - self.s * s,
            s: self.s * c + self.c * s,
            x: self.x,
            y: self.y,
            angle: self.angle + q,
        }
    }
    /// Compose with a translation by `d` along the local x axis (a prismatic joint).
    #[inline(always)]
    pub fn translated_x(&self, d: T) -> Pose<T> {
        Pose {
            x: self.x + self.c * d,
            y: self.y + self.s * d,
            ..*self
        }
    }
}
