//! Assistive devices as parts: each one file with its bodies and joints (its own
//! multibody [`Model`], if it has dynamics), how it attaches to the person and the
//! closure that imposes, the path constraints it puts on the attachment point, and
//! its actuator forces by inverse dynamics given the attachment's path and the
//! interaction wrench.
//!
//! The problems and pipelines see a device only through the [`Device`] trait.
//! Its constraint methods are generic over the scalar (the SQP differentiates them
//! with dual numbers), which a trait object cannot be: the devices are therefore
//! the variants of one enum, [`AnyDevice`], written by the `devices!` list below
//! (one line per device, as `ocp/terms`' `library!` does for the cost terms), which
//! dispatches every method to the device's own file.
//!
//! | device | seed | file |
//! |---|---|---|
//! | device D: rotary base, telescopic shaft | 000 (Rakshit & Akella) | `device_d.rs` |
//! | vertical lift: a grab bar on a vertical guide | 000 | `vertical_lift.rs` |
//! | handle robot: 2-DOF arm whose handles the hands hold | 003 (Geravand et al.) | `handle_robot.rs` |
//! | orthosis: hip torque, with a crutch force at the shoulder | 002 (Narváez-Aroche et al.) | `orthosis.rs` |
//! | wall bar: a fixed horizontal rail the hand slides along | docs/extending.md | `wall_bar.rs` |
//!
//! A device serves two kinds of method. Seed 000's direct transcription holds the
//! closure (its [`Device::close`] solves angles, [`Device::path`] and
//! [`Device::knot`] bound the attachment on the grid and at the knots). A shooting
//! method (seed 003's DDP) leaves the person free and couples them to the device
//! only through the interaction wrench in the control: there the device gives
//! [`Device::hold`] (inequalities on the attachment point alone) and
//! [`Device::wrench_bounds`]. Each device reads its own scenario keys
//! ([`FromTable`]), so [`from_table`] builds any device with no parser of its own.
//!
//! A device's file implements [`Device`], [`FromTable`] and [`Parametric`] (an
//! empty `impl` where nothing is designed); its one line in `devices!` makes it
//! a variant of [`AnyDevice`], gives it its scenario name in [`DEVICES`] and its
//! arm in [`from_table`].

pub mod device_d;
pub mod handle_robot;
pub mod orthosis;
pub mod spring;
pub mod vertical_lift;
pub mod wall_bar;

pub use device_d::DeviceD;
pub use handle_robot::HandleRobot;
pub use orthosis::Orthosis;
pub use spring::JointSpring;
pub use vertical_lift::VerticalLift;
pub use wall_bar::WallBar;

use crate::model::{JointType, Model};
use crate::ocp::terms::Args;
use crate::scalar::Scalar;
use serde_json::{Map, Value};

/// One design parameter of a device: what co-design may change (SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// The parameter's name in `[codesign]` and `metrics.codesign` (`l_i`,
    /// `base_x`, `stiffness`…).
    pub name: &'static str,
    /// Its current value, in `unit`.
    pub value: f64,
    /// Its SI unit as written in the summary (`m`, `N·m/rad`, `rad`).
    pub unit: &'static str,
}

impl Parameter {
    /// The parameter `name` at `value` (in `unit`).
    pub fn new(name: &'static str, value: f64, unit: &'static str) -> Parameter {
        Parameter { name, value, unit }
    }
}

/// A part whose geometry or stiffness co-design may change: it lists its
/// parameters (names, values, units, in a fixed order) and takes new values in
/// the same order, so that the co-design pipeline needs no device-specific code.
/// A part with nothing to design keeps the defaults (no parameters).
pub trait Parametric {
    /// The design parameters with their current values, in a fixed order.
    fn parameters(&self) -> Vec<Parameter> {
        vec![]
    }
    /// Sets the parameters, `p` in the order of [`Parametric::parameters`].
    fn set_parameters(&mut self, p: &[f64]) {
        let _ = p;
    }
}

/// What the scene knows where a device is placed: the device's own keys give its
/// place, and a key left out takes its default from here (a grab bar at the
/// sitting grip).
#[derive(Clone, Copy, Debug)]
pub struct Placement<'a> {
    /// The human model that holds the device.
    pub human: &'a Model,
    /// Where the hand (the attachment point) is in the sitting pose (world, m).
    pub grip: [f64; 2],
    /// The seat's front edge on its surface (world, m), where the scene has a seat.
    pub seat: Option<[f64; 2]>,
}

/// A device built from its own scenario keys: each read removes its key, so that
/// [`from_table`] refuses a key no device read (a misspelt key is an error, not a
/// silent default). The errors name the key.
pub trait FromTable: Sized {
    /// The device from its keys, the missing ones defaulted from `place`.
    fn from_args(args: &mut Args, place: &Placement) -> std::result::Result<Self, String>;
}

/// Half-width (m) of the band a knot equality becomes under [`Device::hold`]: an
/// exact equality as two opposite inequalities leaves an augmented Lagrangian no
/// interior to work in (both rows always active, their multipliers fighting), and
/// a millimetre is below what a hand on a bar can be said to hold to.
pub const HOLD_BAND: f64 = 1e-3;

/// A number array `key` of two values, `None` where absent.
pub(crate) fn pair(args: &mut Args, key: &str) -> std::result::Result<Option<[f64; 2]>, String> {
    Ok(args.vec_of(key, 2)?.map(|v| [v[0], v[1]]))
}

/// A positive, finite number `key`, `default` where absent.
pub(crate) fn positive(
    args: &mut Args,
    key: &str,
    default: f64,
) -> std::result::Result<f64, String> {
    let v = args.f64(key)?.unwrap_or(default);
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{key}: must be a finite number > 0, found {v}"))
    }
}

/// A finite number `key` (a position, m), `default` where absent.
pub(crate) fn finite(args: &mut Args, key: &str, default: f64) -> std::result::Result<f64, String> {
    let v = args.f64(key)?.unwrap_or(default);
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{key}: must be finite, found {v}"))
    }
}

/// Which wrench components the attachment transmits between device and person.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Closure {
    /// A rigid grip (force and moment, `(F_x, F_y, T_c)`): seed 000's grab bar,
    /// the forearm held horizontal; seed 003's handles.
    Weld,
    /// A pin: force only, no moment (seed 002's crutch at the shoulder).
    Pin,
}

/// Where the device holds the person.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attachment {
    /// The human body it holds (index in the human model).
    pub body: usize,
    /// The point on that body, in the body's frame (m).
    pub point: [f64; 2],
    /// Which wrench components the grip transmits.
    pub closure: Closure,
}

impl Attachment {
    /// The distal end of the human chain's last body: the hand of seed 000's
    /// five-link chain.
    pub fn hand(human: &Model) -> Attachment {
        let body = human.bodies.len() - 1;
        Attachment {
            body,
            point: [human.bodies[body].length, 0.0],
            closure: Closure::Weld,
        }
    }
}

/// The attachment point's motion in the world frame (m, m/s, m/s²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMotion {
    /// Position (m).
    pub p: [f64; 2],
    /// Velocity (m/s).
    pub v: [f64; 2],
    /// Acceleration (m/s²).
    pub a: [f64; 2],
}

/// One actuated joint of the device at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatedJoint {
    /// The joint's name in the device's model (`device_rotation`, …).
    pub name: &'static str,
    /// Revolute (coordinate in rad, a torque) or prismatic (m, a force).
    pub joint: JointType,
    /// Coordinate (rad or m).
    pub q: f64,
    /// Actuator torque (N·m) or force (N).
    pub force: f64,
}

/// The device's actuation at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Actuation {
    /// Every actuated joint, in the device model's order.
    pub joints: Vec<ActuatedJoint>,
    /// The moment about z the device bears (N·m): its rotary actuator's torque or,
    /// where it has none, the grip's moment its structure carries.
    pub moment: f64,
    /// Distance from the device's end effector (or its guide) to the attachment
    /// point (m): zero when the closure holds.
    pub closure: f64,
    /// The same torque and force from the device's paper as printed, where it
    /// prints them (device D: eqs. 15 and 14), for comparison.
    pub printed: Option<[f64; 2]>,
}

impl Actuation {
    /// The first joint of a type: (coordinate, force), NaN if there is none.
    pub fn first(&self, joint: JointType) -> [f64; 2] {
        self.joints
            .iter()
            .find(|j| j.joint == joint)
            .map_or([f64::NAN; 2], |j| [j.q, j.force])
    }
}

/// An assistive device. Constraint values are `≤ 0` when met (inequalities) or
/// `= 0` (equalities), in metres, on the attachment point `p` in the world frame.
pub trait Device {
    /// The device's scenario name.
    fn name(&self) -> &'static str;
    /// Its bodies and joints, if it has dynamics of its own.
    fn model(&self) -> Option<&Model> {
        None
    }
    /// Which wrench components its attachment transmits: a rigid grip by default.
    fn closure(&self) -> Closure {
        Closure::Weld
    }
    /// Where it holds the person: by default the chain's distal end (the hand),
    /// with [`Device::closure`].
    fn attachment(&self, human: &Model) -> Attachment {
        Attachment {
            closure: self.closure(),
            ..Attachment::hand(human)
        }
    }
    /// Inequalities it imposes on the attachment point at every grid point.
    fn n_path(&self) -> usize {
        0
    }
    /// Writes them into `out` (`n_path` values). `closure` is the residual of
    /// [`Device::close`] at that point (the guide's reach, for the lift).
    fn path<T: Scalar>(&self, p: [T; 2], closure: T, out: &mut [T]) {
        let _ = (p, closure, out);
    }
    /// [`Device::path`] with the device's design parameters as variables
    /// (`design`, in [`Parametric`] order): co-design differentiates the path
    /// inequalities in the design as well as in `p`. A device whose design does
    /// not enter its path keeps the default, which ignores them.
    fn path_designed<T: Scalar>(&self, p: [T; 2], closure: T, design: &[T], out: &mut [T]) {
        let _ = design;
        self.path(p, closure, out);
    }
    /// Equalities on the attachment point at the spline's interior knots.
    fn n_knot(&self) -> usize {
        0
    }
    /// Writes them into `out` (`n_knot` values, `= 0` when met) for the
    /// attachment point at `p` (world, m).
    fn knot<T: Scalar>(&self, p: [T; 2], out: &mut [T]) {
        let _ = (p, out);
    }
    /// Inequalities on the attachment point alone (`≤ 0` when met, m), for a
    /// method in which the person moves freely and holds the device only through
    /// the interaction wrench (a shooting DDP: no angle is solved from the
    /// closure, every knot is a grid point). By default the [`Device::path`] rows
    /// with a zero closure residual (no closure is solved, so there is none to
    /// bound) and every [`Device::knot`] equality as a two-sided band of
    /// [`HOLD_BAND`], imposed wherever the method imposes the rows (a DDP: at
    /// every knot, not only the spline's knots). A device whose path row *is*
    /// its closure (the exact lift) overrides both.
    fn n_hold(&self) -> usize {
        self.n_path() + 2 * self.n_knot()
    }
    /// Writes them into `out` (`n_hold` values) for the attachment point at `p`
    /// (world, m).
    fn hold<T: Scalar>(&self, p: [T; 2], out: &mut [T]) {
        let (np, nk) = (self.n_path(), self.n_knot());
        self.path(p, T::c(0.0), &mut out[..np]);
        // the equalities first into the band's place, then spread in place from
        // the last (row i moves to np + 2i, never over a row not yet read)
        self.knot(p, &mut out[np..np + nk]);
        for i in (0..nk).rev() {
            let e = out[np + i];
            out[np + 2 * i] = e - HOLD_BAND;
            out[np + 2 * i + 1] = -e - HOLD_BAND;
        }
    }
    /// Lower and upper bounds of the interaction wrench `(F_x, F_y, M_z)` it can
    /// apply (N, N, N·m): by default from the closure, a weld free, a pin with no
    /// moment.
    fn wrench_bounds(&self) -> ([f64; 3], [f64; 3]) {
        let inf = f64::INFINITY;
        match self.closure() {
            Closure::Weld => ([-inf; 3], [inf; 3]),
            Closure::Pin => ([-inf, -inf, 0.0], [inf, inf, 0.0]),
        }
    }
    /// How many of the human's last independent absolute angles the closure fixes
    /// (solved by [`Device::close`] instead of being variables).
    fn dependent_angles(&self) -> usize {
        0
    }
    /// Solves the dependent absolute angles of the human chain (`th`, rates `thd`,
    /// accelerations `thdd`) from the closure, in place; returns the closure's
    /// reach residual (`≤ 0` where the chain can meet it).
    fn close<T: Scalar>(
        &self,
        human: &Model,
        th: &mut [T; 5],
        thd: &mut [T; 5],
        thdd: &mut [T; 5],
    ) -> T {
        let _ = (human, th, thd, thdd);
        T::c(0.0)
    }
    /// Adjusts an end pose (absolute angles θ₁…θ₄) so that the closure holds
    /// there; an error where it cannot.
    fn end_pose(&self, human: &Model, pose: &mut [f64; 4]) -> std::result::Result<(), String> {
        let _ = (human, pose);
        Ok(())
    }
    /// Device-specific entries of the run's summary; `closure` is the largest
    /// closure residual on the output grid (m).
    fn summary(&self, closure: f64, metrics: &mut Map<String, Value>) {
        let _ = (closure, metrics);
    }
    /// Whether a vertical lift's optimum is also a start for this device (its reach
    /// contains the lift's hand path and it has one free angle more).
    fn starts_from_lift(&self) -> bool {
        false
    }
    /// The actuator forces by inverse dynamics: the device follows `path` (the
    /// attachment point's motion) while applying `wrench` = (F_x, F_y, T_c), the
    /// device's wrench on the person at that point (N, N·m).
    fn actuator_wrenches(&self, path: &PointMotion, wrench: [f64; 3]) -> Actuation;
}

macro_rules! devices {
    ($($variant:ident($ty:ty) = $name:literal, $doc:literal;)*) => {
        /// Any device (static dispatch: the constraints stay generic over the
        /// scalar, which a trait object could not be).
        #[derive(Clone, Debug, PartialEq)]
        pub enum AnyDevice {
            $(#[doc = $doc] $variant($ty),)*
        }

        /// Names of every device, with a line of what each is.
        pub const DEVICES: &[(&str, &str)] = &[$(($name, $doc),)*];

        $(impl From<$ty> for AnyDevice {
            fn from(d: $ty) -> Self {
                AnyDevice::$variant(d)
            }
        })*

        impl Device for AnyDevice {
            fn name(&self) -> &'static str {
                match self { $(AnyDevice::$variant(d) => d.name(),)* }
            }
            fn model(&self) -> Option<&Model> {
                match self { $(AnyDevice::$variant(d) => d.model(),)* }
            }
            fn closure(&self) -> Closure {
                match self { $(AnyDevice::$variant(d) => d.closure(),)* }
            }
            fn attachment(&self, human: &Model) -> Attachment {
                match self { $(AnyDevice::$variant(d) => d.attachment(human),)* }
            }
            fn n_hold(&self) -> usize {
                match self { $(AnyDevice::$variant(d) => d.n_hold(),)* }
            }
            fn hold<T: Scalar>(&self, p: [T; 2], out: &mut [T]) {
                match self { $(AnyDevice::$variant(d) => d.hold(p, out),)* }
            }
            fn wrench_bounds(&self) -> ([f64; 3], [f64; 3]) {
                match self { $(AnyDevice::$variant(d) => d.wrench_bounds(),)* }
            }
            fn n_path(&self) -> usize {
                match self { $(AnyDevice::$variant(d) => d.n_path(),)* }
            }
            fn path<T: Scalar>(&self, p: [T; 2], closure: T, out: &mut [T]) {
                match self { $(AnyDevice::$variant(d) => d.path(p, closure, out),)* }
            }
            fn path_designed<T: Scalar>(&self, p: [T; 2], closure: T, design: &[T], out: &mut [T]) {
                match self { $(AnyDevice::$variant(d) => d.path_designed(p, closure, design, out),)* }
            }
            fn n_knot(&self) -> usize {
                match self { $(AnyDevice::$variant(d) => d.n_knot(),)* }
            }
            fn knot<T: Scalar>(&self, p: [T; 2], out: &mut [T]) {
                match self { $(AnyDevice::$variant(d) => d.knot(p, out),)* }
            }
            fn dependent_angles(&self) -> usize {
                match self { $(AnyDevice::$variant(d) => d.dependent_angles(),)* }
            }
            fn close<T: Scalar>(
                &self,
                human: &Model,
                th: &mut [T; 5],
                thd: &mut [T; 5],
                thdd: &mut [T; 5],
            ) -> T {
                match self { $(AnyDevice::$variant(d) => d.close(human, th, thd, thdd),)* }
            }
            fn end_pose(&self, human: &Model, pose: &mut [f64; 4]) -> std::result::Result<(), String> {
                match self { $(AnyDevice::$variant(d) => d.end_pose(human, pose),)* }
            }
            fn summary(&self, closure: f64, metrics: &mut Map<String, Value>) {
                match self { $(AnyDevice::$variant(d) => d.summary(closure, metrics),)* }
            }
            fn starts_from_lift(&self) -> bool {
                match self { $(AnyDevice::$variant(d) => d.starts_from_lift(),)* }
            }
            fn actuator_wrenches(&self, path: &PointMotion, wrench: [f64; 3]) -> Actuation {
                match self { $(AnyDevice::$variant(d) => d.actuator_wrenches(path, wrench),)* }
            }
        }

        impl Parametric for AnyDevice {
            fn parameters(&self) -> Vec<Parameter> {
                match self { $(AnyDevice::$variant(d) => d.parameters(),)* }
            }
            fn set_parameters(&mut self, p: &[f64]) {
                match self { $(AnyDevice::$variant(d) => d.set_parameters(p),)* }
            }
        }

        /// The device of scenario name `kind` from its own keys (`table`, without
        /// `kind` and the method's keys), the keys it leaves out defaulted from
        /// `place`: an error for an unknown kind (listing the known ones), a bad
        /// value (naming its key) and a key no device read.
        pub fn from_table(
            kind: &str,
            table: toml::Table,
            place: &Placement,
        ) -> std::result::Result<AnyDevice, String> {
            let mut args = Args::new(table);
            let device = match kind {
                $($name => AnyDevice::$variant(<$ty as FromTable>::from_args(&mut args, place)?),)*
                _ => {
                    return Err(format!(
                        "unknown device `{kind}`; the devices are {}",
                        DEVICES.iter().map(|d| d.0).collect::<Vec<_>>().join(", ")
                    ))
                }
            };
            args.finish_for(&format!("device `{kind}`"))?;
            Ok(device)
        }
    };
}

/// A device's error `e` on its `[device]` table, placed: a device's message
/// names its key first (`guide: unknown guide …`), and the error is put on that
/// key's line (`kind` on the kind's), else on the table's.
fn located(
    entry: &crate::io::scenario::DeviceEntry,
    path: &std::path::Path,
    e: String,
) -> crate::error::Error {
    let at = |line: usize, field: &str, msg: String| {
        crate::error::Error::input(format!("{}:{line}: {field}", path.display()), msg)
    };
    let keyed = e.split_once(": ").and_then(|(k, msg)| {
        let line = if k == "kind" {
            entry.kind_line
        } else {
            *entry.key_lines.get(k)?
        };
        Some(at(line, &format!("device.{k}"), msg.to_string()))
    });
    keyed.unwrap_or_else(|| at(entry.line, "device", e))
}

/// The scene's `[device]` (`entry`) built at `place`, for a method that holds
/// it: an unknown kind is an error at `device.kind` naming the known ones, as
/// is a joint device (a spring is not held); a bad or unread key one at its
/// line (`path`: the scenario file, for the message).
pub fn from_entry(
    entry: &crate::io::scenario::DeviceEntry,
    place: &Placement,
    path: &std::path::Path,
) -> crate::error::Result<AnyDevice> {
    if let Some((_, joint, _)) = spring::JOINT_DEVICES.iter().find(|d| d.0 == entry.kind) {
        return Err(located(
            entry,
            path,
            format!(
                "kind: the {} acts across the {joint} and is not held: the ddp method adds it to the torque balance, this method cannot",
                entry.kind
            ),
        ));
    }
    if !DEVICES.iter().any(|d| d.0 == entry.kind) {
        let known: Vec<&str> = DEVICES
            .iter()
            .map(|d| d.0)
            .chain(spring::JOINT_DEVICES.iter().map(|d| d.0))
            .collect();
        return Err(located(
            entry,
            path,
            format!(
                "kind: unknown device `{}` (known: {})",
                entry.kind,
                known.join(", ")
            ),
        ));
    }
    from_table(&entry.kind, entry.table.clone(), place).map_err(|e| located(entry, path, e))
}

/// The scene's `[device]` as a joint device on `model` (a spring across a
/// joint), `None` when its kind is not one ([`spring::JOINT_DEVICES`]); its
/// errors placed as [`from_entry`]'s.
pub fn joint_device(
    entry: &crate::io::scenario::DeviceEntry,
    model: &crate::model::Model,
    path: &std::path::Path,
) -> Option<crate::error::Result<JointSpring>> {
    JointSpring::from_table(&entry.kind, entry.table.clone(), model)
        .map(|r| r.map_err(|e| located(entry, path, e)))
}

devices! {
    D(DeviceD) = "d", "device D: rotary base and telescopic shaft, seed 000";
    VerticalLift(VerticalLift) = "vertical_lift", "a grab bar on a vertical guide, seed 000";
    HandleRobot(HandleRobot) = "handle_robot", "a 2-DOF arm whose handles the hands hold, seed 003";
    Orthosis(Orthosis) = "orthosis", "a hip torque with a crutch force at the shoulder, seed 002";
    WallBar(WallBar) = "wall_bar", "a fixed horizontal rail the hand slides along";
}
