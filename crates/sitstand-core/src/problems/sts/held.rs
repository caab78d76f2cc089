//! A device the person holds in seed 003's shooting problem: any
//! [`crate::devices::Device`], coupled to the freely moving person only through
//! the interaction wrench in the control (at its attachment, within its
//! [`Device::wrench_bounds`]), its [`Device::hold`] rows on the attachment point
//! hard constraints at every knot, and its actuation along a solution by its own
//! inverse dynamics.

use super::*;

impl HeldDevice {
    /// `device` held where it attaches to `model` ([`Device::attachment`]).
    pub fn new(device: AnyDevice, model: &Model) -> HeldDevice {
        let at = device.attachment(model);
        HeldDevice {
            device,
            body: at.body,
            point: at.point,
        }
    }

    /// The interaction wrench as the problem's control: at the attachment,
    /// bounded by the device's [`Device::wrench_bounds`], weighted by `weights`
    /// (W6 for `(F_x, F_y, M_z)`).
    pub fn assist(&self, weights: [f64; 3]) -> Assist {
        let (lower, upper) = self.device.wrench_bounds();
        Assist {
            body: self.body,
            point: self.point,
            weights,
            lower,
            upper,
        }
    }
}

impl StsProblem {
    /// Holds `held`: its interaction wrench becomes the control's assist
    /// ([`HeldDevice::assist`] with W6 `weights`, in place of any assist) and
    /// its hold rows join the constraints. Call [`StsProblem::build_cost`] after,
    /// as after any setting but a weight.
    pub fn hold_device(&mut self, held: HeldDevice, weights: [f64; 3]) {
        self.assist = Some(held.assist(weights));
        self.design.held = Some(held);
    }

    /// Rows of the handle robot's workspace (co-design) in the constraints.
    pub(super) fn robot_rows(&self) -> usize {
        if self.design.robot.is_some() { 4 } else { 0 }
    }

    /// Rows of the held device's hold in the constraints.
    pub(super) fn held_rows(&self) -> usize {
        self.design.held.as_ref().map_or(0, |h| h.device.n_hold())
    }

    /// A held device needs its wrench in the control at its attachment (what
    /// [`StsProblem::hold_device`] sets) and a body of the model.
    pub(super) fn check_held(&self) -> Result<(), String> {
        let Some(h) = &self.design.held else {
            return Ok(());
        };
        let name = h.device.name();
        if h.body >= self.model.nbodies() {
            return Err(format!(
                "held device `{name}`: body {} is not in the model ({} bodies)",
                h.body,
                self.model.nbodies()
            ));
        }
        match &self.assist {
            Some(a) if a.body == h.body && a.point == h.point => Ok(()),
            _ => Err(format!(
                "held device `{name}`: the interaction wrench must be the control's assist at its attachment (body {}, point {:?} m); hold it with StsProblem::hold_device",
                h.body, h.point
            )),
        }
    }

    /// The held device's rows at the knot into `g` (`held_rows` values).
    pub(super) fn held_constraints<T: Scalar>(&self, knot: &mut Knot<T>, g: &mut [T]) {
        if let Some(h) = &self.design.held {
            let p = knot.point(h.body, h.point);
            h.device.hold(p, g);
        }
    }

    /// The held device's actuation at every control knot `k = 0..N` of a
    /// solution (states `x`, `(N + 1) × nx`; controls `u`, `N × nu`): its
    /// [`Device::actuator_wrenches`] with the attachment point's position,
    /// velocity and acceleration (the forward dynamics' q̈ at the knot) and the
    /// wrench the control applies there. None when nothing is held.
    pub fn held_actuation(&self, x: &[f64], u: &[f64]) -> Option<Vec<Actuation>> {
        let h = self.design.held.as_ref()?;
        self.assist.as_ref()?;
        let (nx, nu, n) = (self.state_dim(), self.control_dim(), self.nq());
        let mut s = self.scratch::<f64>();
        let acts = (0..self.knots)
            .map(|k| {
                let (xk, uk) = (&x[k * nx..(k + 1) * nx], &u[k * nu..(k + 1) * nu]);
                self.accel(&mut s, xk, uk);
                let (q, v) = (&xk[..n], &xk[n..2 * n]);
                dynamics::update_kinematics(&self.model, &mut s.data, q, v, &s.qdd);
                let path = PointMotion {
                    p: dynamics::point_position(&s.data, h.body, h.point),
                    v: dynamics::point_velocity(&s.data, h.body, h.point),
                    a: dynamics::point_acceleration(&s.data, h.body, h.point),
                };
                h.device
                    .actuator_wrenches(&path, [uk[n], uk[n + 1], uk[n + 2]])
            })
            .collect();
        Some(acts)
    }
}
