//! End poses and bounds: the default seated and standing poses, the joint
//! bounds, and the projection of a pose onto the closure (and a lateral centre of
//! mass).

use crate::dynamics::spatial3d::{self, Data3, Model3};
use crate::model::human3d::FiveSegment3d;

/// Whole-body centre of mass (world), after `forward_kinematics`.
pub fn centre_of_mass(m: &Model3, d: &Data3<f64>) -> [f64; 3] {
    let mut c = [0.0; 3];
    for (i, b) in m.bodies.iter().enumerate() {
        let p = spatial3d::point_position(d, i, b.com);
        for k in 0..3 {
            c[k] += b.mass * p[k] / m.total_mass();
        }
    }
    c
}

/// Why a pose could not be made to keep the left ankle at its place.
#[derive(Clone, Debug, PartialEq)]
pub struct Unreachable {
    /// What was still wrong at the end: the largest constraint error (m).
    pub residual: f64,
    /// Gauss-Newton steps taken.
    pub iterations: usize,
}

/// The pose nearest `q` (Gauss-Newton with minimum-norm steps in the coordinate
/// changes, so the nearest one to first order) with the left ankle at `target` and,
/// if `com_lateral` is given, the whole-body centre of mass at that lateral
/// position `z`. Ends when the constraints hold to 1e-12 m; fails if they have not
/// after 50 steps, or if a step is singular.
pub fn project_pose(
    chain: &FiveSegment3d,
    q: &[f64; 11],
    target: [f64; 3],
    com_lateral: Option<f64>,
) -> std::result::Result<[f64; 11], Unreachable> {
    use nalgebra::{DMatrix, DVector};
    let m = &chain.model;
    let mut d = Data3::<f64>::new(m);
    let rows = 3 + com_lateral.is_some() as usize;
    let mut g = |q: &[f64; 11]| -> Vec<f64> {
        spatial3d::forward_kinematics(m, &mut d, q);
        let la = spatial3d::point_position(&d, chain.left_shank, chain.left_ankle);
        let mut v = vec![la[0] - target[0], la[1] - target[1], la[2] - target[2]];
        if let Some(z) = com_lateral {
            v.push(centre_of_mass(m, &d)[2] - z);
        }
        v
    };
    let mut q = *q;
    let worst = |r: &[f64]| r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for it in 0..50 {
        let r = g(&q);
        let e = worst(&r);
        if !e.is_finite() {
            break;
        }
        if e < 1e-12 {
            return Ok(q);
        }
        let h = 1e-7;
        let mut j = DMatrix::zeros(rows, 11);
        for c in 0..11 {
            let (mut a, mut b) = (q, q);
            a[c] += h;
            b[c] -= h;
            let (ga, gb) = (g(&a), g(&b));
            for k in 0..rows {
                j[(k, c)] = (ga[k] - gb[k]) / (2.0 * h);
            }
        }
        let jjt = &j * j.transpose();
        let Some(y) = jjt.lu().solve(&DVector::from_vec(r)) else {
            return Err(Unreachable {
                residual: e,
                iterations: it,
            });
        };
        let dq = j.transpose() * y;
        for c in 0..11 {
            q[c] -= dq[c];
        }
    }
    let e = worst(&g(&q));
    if e < 1e-12 {
        return Ok(q);
    }
    Err(Unreachable {
        residual: e,
        iterations: 50,
    })
}

/// A seated and a standing pose for an intact subject, both legs alike: sitting
/// with the shank 10° forward, the knee at 100° and the hip at 90° of flexion (the
/// thigh near horizontal, the seat at about 90 % of knee height for adult
/// proportions); standing straight. Seed 001 used measured poses; these are the
/// plausible ones the issue asks for.
pub fn default_poses() -> ([f64; 11], [f64; 11]) {
    let d = std::f64::consts::PI / 180.0;
    let mut q0 = [0.0; 11];
    q0[0] = 10.0 * d;
    q0[3] = -100.0 * d;
    q0[4] = 90.0 * d;
    q0[9] = 90.0 * d;
    q0[10] = -100.0 * d;
    (q0, [0.0; 11])
}

/// Joint bounds (rad): sagittal joints ±170°, the others ±0.6 rad.
pub fn default_bounds() -> ([f64; 11], [f64; 11]) {
    let big = 170f64.to_radians();
    let mut lo = [-0.6; 11];
    let mut hi = [0.6; 11];
    for i in [0, 3, 4, 9, 10] {
        lo[i] = -big;
        hi[i] = big;
    }
    (lo, hi)
}
