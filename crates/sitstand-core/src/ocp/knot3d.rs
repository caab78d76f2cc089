//! What a term of seed 001's 3D chain sees at one grid point: the eleven joint
//! angles, the torques that inverse dynamics gives with the left ankle's wrench
//! applied, both ankle wrenches and the spline components of the left one with
//! their rates.
//!
//! Why a second knot beside the planar [`Knot`](super::Knot) rather than one knot
//! generic over the model: the planar knot computes its inverse dynamics itself
//! (the seat and the assist are known forces), but seed 001's left-ankle wrench is
//! partly an unknown of the inverse dynamics (the prosthesis's force across the
//! shank is the one that zeroes the knee torque), which only the transcription
//! knows how to solve. So the transcription computes τ, λ_L and λ_R once per grid
//! point and hands them to the knot; the terms read them, and only the kinematics
//! (for the closure at collocation points) are computed lazily, as in the planar
//! knot. The cost layer over both, [`CostSum`](super::CostSum), is the same,
//! through [`TermLibrary`](super::TermLibrary).

use super::residual::AtKnot;
use crate::dynamics::spatial3d::{self, Data3};
use crate::model::human3d::FiveSegment3d;
use crate::scalar::Scalar;

/// One grid point (cost) or collocation point (closure) of seed 001's
/// transcription. Quantities a point does not have are empty slices: the
/// previous torques at the first grid point, everything but `q` at a collocation
/// point.
pub struct Knot3d<'a, T> {
    /// The five-segment chain (its model, the left shank and ankle).
    pub chain: &'a FiveSegment3d,
    /// The model's scratch; holds the kinematics of `q` once computed.
    pub data: &'a mut Data3<T>,
    /// Grid point index from the start of the horizon.
    pub k: usize,
    /// Time between grid points (s): the torque rate's difference quotient.
    pub dt: f64,
    /// The eleven joint angles (rad), seed 001's order.
    pub q: &'a [T],
    /// Joint torques by inverse dynamics with λ_L applied (N·m).
    pub tau: &'a [T],
    /// The previous grid point's torques (N·m); empty at the first.
    pub tau_prev: &'a [T],
    /// The spline components of λ_L: all six (intact), or the force along the
    /// shank and along the knee axis (prosthesis) (N, N·m).
    pub lambda: &'a [T],
    /// Their rates (N/s, N·m/s).
    pub lambda_rate: &'a [T],
    /// The ground's wrench on the left and on the right ankle: force then moment
    /// about the ankle, ground axes (N, N·m).
    pub lambda_l: &'a [T],
    /// See `lambda_l`.
    pub lambda_r: &'a [T],
    kinematics_done: bool,
}

impl<'a, T: Scalar> Knot3d<'a, T> {
    /// A knot with the joint angles only; the rest empty until set.
    pub fn new(chain: &'a FiveSegment3d, data: &'a mut Data3<T>, q: &'a [T]) -> Self {
        Knot3d {
            chain,
            data,
            k: 0,
            dt: 0.0,
            q,
            tau: &[],
            tau_prev: &[],
            lambda: &[],
            lambda_rate: &[],
            lambda_l: &[],
            lambda_r: &[],
            kinematics_done: false,
        }
    }

    /// Declares that `data` already holds the kinematics of `q` (the inverse
    /// dynamics computed them), so that terms reuse them.
    pub fn with_kinematics(mut self) -> Self {
        self.kinematics_done = true;
        self
    }

    /// Body poses of `q`.
    pub fn kinematics(&mut self) -> &Data3<T> {
        if !self.kinematics_done {
            spatial3d::forward_kinematics(&self.chain.model, self.data, self.q);
            self.kinematics_done = true;
        }
        self.data
    }

    /// Where the left ankle is (world, m).
    pub fn left_ankle(&mut self) -> [T; 3] {
        let (body, point) = (self.chain.left_shank, self.chain.left_ankle);
        spatial3d::point_position(self.kinematics(), body, point)
    }
}

impl<T> AtKnot for Knot3d<'_, T> {
    #[inline]
    fn knot_index(&self) -> usize {
        self.k
    }
}
