//! Seed 003's cost (eq. 6) and constraints as named terms: the default running
//! and terminal sums, the user's extra terms, the hard limits and the handle
//! robot's workspace.

use super::*;

impl StsProblem {
    /// What a running knot of this problem provides to its terms.
    pub fn running_provides(&self) -> Needs {
        Needs {
            acceleration: true,
            torque: true,
            torque_memory: true,
            acceleration_memory: self.jerk(),
            assist: self.assist.is_some(),
        }
    }

    /// Composes [`StsProblem::cost`] from the settings: seed 003's eq. 6 (unless
    /// `replace_default_cost`), then the user's terms. The terms are stacked in a
    /// fixed order, so the residual vector, and with it every sum the solver
    /// forms, is the same on every run.
    pub fn build_cost(&mut self) -> Result<(), String> {
        self.check_held()?;
        let mut cost = StsCost::default();
        if !self.replace_default_cost {
            self.default_running(&mut cost.running)?;
            self.default_terminal(&mut cost.terminal)?;
        }
        for (stage, term) in &self.extra_terms {
            match stage {
                Stage::Running => cost.running.add(term.clone())?,
                Stage::Terminal => cost.terminal.add(term.clone())?,
            }
        }
        cost.running
            .check_needs(self.running_provides(), "running")?;
        cost.terminal.check_needs(Needs::STATE, "terminal")?;
        self.constraints(&mut cost.constraints)?;
        self.cost = cost;
        Ok(())
    }

    pub(super) fn limit_terms(&self) -> [(&'static str, Term, Activation); 2] {
        let n = self.nq();
        [
            (
                "joint_limits",
                Term::JointAngles(JointAngles {
                    reference: vec![0.0; n],
                }),
                Activation::Box {
                    lower: self.q_min.clone(),
                    upper: self.q_max.clone(),
                },
            ),
            (
                "speed_limits",
                Term::JointSpeeds(JointSpeeds { nq: n }),
                Activation::Box {
                    lower: self.v_min.clone(),
                    upper: self.v_max.clone(),
                },
            ),
        ]
    }

    pub(super) fn default_running(&self, c: &mut CostSum) -> Result<(), String> {
        let n = self.nq();
        let zmp = Term::Zmp(Zmp {
            ground_y: self.ground_y,
            min_vertical_force: self.min_vertical_force,
        });
        let window = Activation::Box {
            lower: vec![self.zmp_window[0]],
            upper: vec![self.zmp_window[1]],
        };
        c.add(CostTerm::new("zmp", zmp, self.weights.zmp).with_activation(window))?;
        let smooth = if self.jerk() {
            Term::Jerk(Jerk { nq: n })
        } else {
            Term::Acceleration(Acceleration { nq: n })
        };
        let first = usize::from(self.jerk());
        c.add(
            CostTerm::new("smoothness", smooth, 1.0)
                .with_element_weights(self.weights.smoothness.clone())
                .from_knot(first),
        )?;
        let first = usize::from(!self.penalise_first_torque_change);
        c.add(
            CostTerm::new(
                "torque_change",
                Term::TorqueChange(TorqueChange { nq: n }),
                1.0,
            )
            .with_element_weights(self.weights.torque_change.clone())
            .from_knot(first),
        )?;
        c.add(
            CostTerm::new("effort", Term::Effort(Effort { nq: n }), 1.0)
                .with_element_weights(self.weights.effort.clone()),
        )?;
        for (name, term, bound) in self.limit_terms() {
            c.add(CostTerm::new(name, term, self.weights.limits).with_activation(bound))?;
        }
        if let Some(a) = &self.assist {
            c.add(
                CostTerm::new("assist", Term::AssistWrench(AssistWrench), 1.0)
                    .with_element_weights(a.weights.to_vec()),
            )?;
        }
        let posture = Term::JointAngles(JointAngles {
            reference: self.q_ref.clone(),
        });
        c.add(CostTerm::new("posture", posture, self.weights.posture))?;
        let reg = Term::Effort(Effort { nq: n });
        c.add(CostTerm::new(
            "torque_regularisation",
            reg,
            self.weights.torque_regularisation,
        ))?;
        if self.seat.is_some() {
            self.seated_balance(c)?;
        }
        Ok(())
    }

    /// Balance where the motion starts on a seat: the seed's W1 is a preference,
    /// set for a start already over the feet; from a chair it lets the optimum
    /// rise with the ZMP far behind the heel (the welded foot pulling on the
    /// floor). Here the support is a limit, weighted like the joint limits (W5):
    /// the ZMP inside the foot's window, and the floor pushing, never pulling.
    pub(super) fn seated_balance(&self, c: &mut CostSum) -> Result<(), String> {
        let zmp = Term::Zmp(Zmp {
            ground_y: self.ground_y,
            min_vertical_force: self.min_vertical_force,
        });
        let window = Activation::Box {
            lower: vec![self.zmp_window[0]],
            upper: vec![self.zmp_window[1]],
        };
        c.add(
            CostTerm::new("support_zmp", zmp, self.weights.limits * 100.0).with_activation(window),
        )?;
        let body_weight = self.model.total_mass() * self.model.gravity;
        let push = Term::GroundForce(GroundForce {
            share: 0.0,
            body_weight,
        });
        c.add(
            CostTerm::new("support_push", push, self.weights.limits * 100.0)
                .with_activation(Activation::HingeBelow(vec![0.0])),
        )
    }

    pub(super) fn default_terminal(&self, c: &mut CostSum) -> Result<(), String> {
        let n = self.nq();
        let com = Term::Com(Com {
            target: self.com_target,
        });
        c.add(CostTerm::new("final_com", com, self.weights.final_com))?;
        let rest = Term::JointSpeeds(JointSpeeds { nq: n });
        c.add(CostTerm::new(
            "final_velocity",
            rest,
            self.weights.final_velocity,
        ))?;
        for (name, term, bound) in self.limit_terms() {
            c.add(CostTerm::new(name, term, self.weights.limits).with_activation(bound))?;
        }
        let posture = Term::JointAngles(JointAngles {
            reference: self.q_ref.clone(),
        });
        c.add(CostTerm::new(
            "posture",
            posture,
            self.weights.posture_final,
        ))
    }

    pub(super) fn constraints(&self, c: &mut ConstraintManager) -> Result<(), String> {
        if self.hard_limits {
            for (name, term, bound) in self.limit_terms() {
                c.add(name, term, bound)?;
            }
        }
        if let Some(w) = &self.workspace {
            // one box per axis, x then y, so that each coordinate's two bounds
            // are neighbours in g
            for (axis, name) in ["workspace_x", "workspace_y"].into_iter().enumerate() {
                let p = Term::Point(Point {
                    body: w.body,
                    point: w.point,
                    target: [0.0, 0.0],
                    axis: Some(axis),
                });
                let bound = Activation::Box {
                    lower: vec![w.lower[axis]],
                    upper: vec![w.upper[axis]],
                };
                c.add(name, p, bound)?;
            }
        }
        Ok(())
    }

    /// The running residuals once `s.qdd` holds q̈ at this knot.
    pub(super) fn running_at_qdd<T: Scalar>(
        &self,
        s: &mut StsScratch<T>,
        k: usize,
        x: &[T],
        u: &[T],
        r: &mut [T],
    ) {
        let n = self.nq();
        let mut knot = Knot::new(&self.model, &mut s.data, &x[..n], &x[n..2 * n]);
        knot.k = k;
        knot.time = k as f64 * self.dt;
        knot.dt = self.dt;
        knot.qdd = &s.qdd;
        knot.tau = &u[..n];
        knot.tau_prev = &x[2 * n..3 * n];
        if self.jerk() {
            knot.qdd_prev = &x[3 * n..4 * n];
        }
        knot.assist = self.fext(u);
        knot.seat = self.seat_force(knot.data, &x[..n], &x[n..2 * n]);
        let d = self.cost.running.dim();
        self.cost.running.residuals(&mut knot, &mut r[..d]);
        // the design's step, weighted at knot 0 only (zero after by its bounds)
        let (o, m) = (n + self.nf(), self.design_dim());
        r[d..d + m].copy_from_slice(&u[o..o + m]);
    }

    /// The robot's workspace rows at state `x` into `g`: inactive (−1) at knot 0
    /// of a free design, whose state there still holds the start design (the
    /// design control acts from knot 0 on; knot 1 holds the same pose under the
    /// explicit Euler step from rest).
    pub(super) fn robot_constraints<T: Scalar>(&self, knot: &mut Knot<T>, x: &[T], g: &mut [T]) {
        let Some(w) = &self.design.robot else {
            return;
        };
        if knot.k == 0 && self.design.free.is_some() {
            g.iter_mut().for_each(|v| *v = T::c(-1.0));
            return;
        }
        let par = self.params(x, None);
        let o = 2 * self.design.springs.len();
        let p = knot.point(w.body, w.point);
        let l = [par[o], par[o + 1]];
        let base = [par[o + 2], par[o + 3]];
        workspace_constraints(p, l, base, w.margin, g);
    }
}
