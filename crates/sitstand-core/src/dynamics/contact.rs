//! A seat as a compliant, unilateral contact: the Hunt-Crossley law (Hunt &
//! Crossley 1975; the form of OpenSim's `HuntCrossleyForce` and Simbody's
//! contact), `F_n = k p^{3/2} (1 + 3/2 c ṗ)` for a penetration `p > 0`, zero
//! otherwise and never pulling, with a regularised Coulomb friction
//! `F_t = −μ F_n tanh(v_t / v_s)`.
//!
//! Why a compliant contact rather than a phase switch or a complementarity
//! constraint: seat-off is then a property of the dynamics (the force decays to
//! zero as the hips lift), so DDP needs no switching time and no mode sequence;
//! the force is C¹ in the state (`p^{3/2}` has a zero slope at `p = 0`), so its
//! exact dual-number derivatives are what the solver needs; and it stores elastic
//! energy `0.4 k p^{5/2}` that the damping term only removes, which a test checks
//! (no energy is created by the contact).

use super::{Data, ExternalForce, forward_kinematics, point_position, point_velocity};
use crate::model::Model;
use crate::scalar::Scalar;

/// A horizontal seat surface touching one point of one body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeatContact {
    /// The body the seat pushes on.
    pub body: usize,
    /// The contact point in that body's frame (m).
    pub point: [f64; 2],
    /// World height (m) of the contact point when the seat is just touched.
    pub surface_y: f64,
    /// `k` (N/m^{3/2}).
    pub stiffness: f64,
    /// Hunt-Crossley damping `c` (s/m).
    pub damping: f64,
    /// Coulomb friction coefficient μ (0: a frictionless seat).
    pub friction: f64,
    /// Slip speed `v_s` (m/s) of the tanh regularisation.
    pub slip_speed: f64,
}

impl SeatContact {
    /// The seat of `chair` under `model`'s hip joint centre (the thigh's distal
    /// end), touching at the chair's `hip_above_seat` above the seat surface,
    /// the floor `ankle_height` below the ankle; `None` for a model without a
    /// `thigh`. The contact's law: `stiffness` k, `damping` c, `friction` μ and
    /// `slip_speed` v_s. Every method that seats a person builds its seat here.
    pub fn of_chair(
        model: &Model,
        chair: &crate::model::chair::Chair,
        ankle_height: f64,
        [stiffness, damping, friction, slip_speed]: [f64; 4],
    ) -> Option<SeatContact> {
        let thigh = model.body("thigh")?;
        Some(SeatContact {
            body: thigh,
            point: [model.bodies[thigh].length, 0.0],
            surface_y: chair.seat_y(ankle_height) + chair.hip_above_seat,
            stiffness,
            damping,
            friction,
            slip_speed,
        })
    }

    /// The seat's force `(F_x, F_y)` on the point at `pos` moving at `vel`.
    pub fn force<T: Scalar>(&self, pos: [T; 2], vel: [T; 2]) -> [T; 2] {
        let p = T::c(self.surface_y) - pos[1];
        if p.val() <= 0.0 {
            return [T::zero(), T::zero()];
        }
        let pdot = -vel[1];
        let mut fy = p * p.sqrt() * self.stiffness * (T::one() + pdot * (1.5 * self.damping));
        if fy.val() < 0.0 {
            // a fast separation: the damping term would pull, a seat cannot
            fy = T::zero();
        }
        let fx = if self.friction > 0.0 {
            -(fy * self.friction) * (vel[0] / self.slip_speed).tanh()
        } else {
            T::zero()
        };
        [fx, fy]
    }

    /// Elastic energy stored in the seat at height `y` of the contact point (J).
    pub fn elastic_energy(&self, y: f64) -> f64 {
        let p = (self.surface_y - y).max(0.0);
        0.4 * self.stiffness * p * p * p.sqrt()
    }

    /// The penetration `p` (m) that carries a vertical load `f` at rest.
    pub fn penetration_for(&self, f: f64) -> f64 {
        (f.max(0.0) / self.stiffness).powf(2.0 / 3.0)
    }

    /// The seat's force on the body at state `(q, v)`, as an external force.
    /// Leaves the positions and velocities of `q, v` in `data` (the
    /// accelerations there are not meaningful).
    pub fn external<T: Scalar>(
        &self,
        model: &Model,
        data: &mut Data<T>,
        q: &[T],
        v: &[T],
    ) -> ExternalForce<T> {
        // velocities only: `v` stands in for the accelerations, which are unused
        super::update_kinematics(model, data, q, v, v);
        let pos = point_position(data, self.body, self.point);
        let vel = point_velocity(data, self.body, self.point);
        ExternalForce {
            body: self.body,
            point: self.point,
            force: self.force(pos, vel),
            moment: T::zero(),
        }
    }

    /// World height of the contact point of pose `q`.
    pub fn point_height<T: Scalar>(&self, model: &Model, data: &mut Data<T>, q: &[T]) -> T {
        forward_kinematics(model, data, q);
        point_position(data, self.body, self.point)[1]
    }
}
