//! The scenario format: one TOML file describes the subject, the model, the method
//! and its settings, and the outputs. See `docs/scenario.md` for every field.
//!
//! Errors name the file, the line and the field: `examples/x.toml:7: subject.mass: must be > 0 kg`.
//!
//! Every choice among names (the method, weight presets, integrators, closure kinds,
//! device kinds…) is an enum, read once here: an unknown name is an error at load,
//! and the pipelines match on the enums.

/// A choice among fixed names, read from a TOML string and written back as it.
/// `$noun` names the choice in the error for an unknown name:
/// `unknown preset `athlete` (known: healthy, …)`.
macro_rules! choice {
    (
        $(#[$meta:meta])*
        pub enum $name:ident ($noun:literal) {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal, )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[$vmeta])* $variant, )+
        }

        impl $name {
            /// Every name, in the order of the documentation.
            pub const NAMES: &'static [&'static str] = &[$($text),+];

            /// The name as written in a scenario file.
            pub fn name(self) -> &'static str {
                match self {
                    $( Self::$variant => $text, )+
                }
            }

            /// The choice a name stands for.
            pub fn from_name(s: &str) -> Option<Self> {
                match s {
                    $( $text => Some(Self::$variant), )+
                    _ => None,
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                let s = String::deserialize(d)?;
                Self::from_name(&s).ok_or_else(|| {
                    serde::de::Error::custom(format!(
                        "unknown {} `{s}` (known: {})",
                        $noun,
                        Self::NAMES.join(", ")
                    ))
                })
            }
        }
    };
}

mod chair;
mod codesign;
mod ddp;
mod device;
mod direct;
mod fit;
mod limits;
mod locate;
mod moved;
mod orthosis;
mod output;
mod simulate;
mod standing3d;
mod subject;
mod task;

pub use chair::ChairSpec;
pub use codesign::{CodesignSpec, CodesignSubject, CohortObjective, DesignPart, Formulation};
pub use ddp::{
    AssistPoint, AssistSpec, DdpSpec, FirstTorque, HandleSpec, IntegratorName, JointLimits,
    LegsSpec, Refine, ShootingName, SmoothnessName,
};
pub use device::{DeviceEntry, LiftGuide};
pub use direct::DirectSpec;
pub use fit::{FitSpec, SyntheticSpec};
pub use locate::locate;
use locate::{Ctx, OwnedCtx, check_n};
pub use orthosis::{
    AllocationSpec, HalfWidths, LcCenter, LqrSpec, MonteCarloSpec, OrthosisSpec, ProfileName,
};
pub use output::OutputSpec;
pub use simulate::{ControllerSpec, SimulateSpec};
pub use standing3d::{ClosureKind, Standing3dSpec, Standing3dWeights};
pub use task::{FreeTimeSpec, Horizon, TaskSpec, WeightOverrides, WeightPreset};

use crate::error::{Error, Result};
use crate::io::line_at;
use crate::model::human::Human;
use serde::Deserialize;
use std::path::{Path, PathBuf};

choice! {
    /// The methods `sitstand run` knows, by name (the `method` key).
    pub enum MethodName ("method") {
        /// Forward dynamics under a torque law (`[simulate]`).
        Simulate = "simulate",
        /// Seed 002's CoM-space tracking controller of a powered orthosis (`[controller]`).
        Controller = "controller",
        /// Seed 003's shooting problem solved by box-DDP (`[ddp]`).
        Ddp = "ddp",
        /// Seed 000's direct transcription (B-splines) solved by SQP (`[direct]`).
        Direct = "direct",
        /// Seed 001's 3D five-segment chain, quintic B-splines and SQP (`[3d]`).
        Standing3d = "3d",
    }
}

/// The methods `sitstand run` knows.
pub const METHODS: [&str; 5] = ["simulate", "controller", "ddp", "direct", "3d"];

/// Weight presets of seed 003, Table 2.
pub const DDP_WEIGHT_PRESETS: [&str; 6] = [
    "healthy",
    "unassisted_elderly",
    "assisted_elderly",
    "sts_sb_natural",
    "sts_sb_momentum_transfer",
    "sts_sb_natural_four",
];

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    method: MethodName,
    subject: subject::RawSubject,
    simulate: Option<SimulateSpec>,
    controller: Option<OrthosisSpec>,
    ddp: Option<DdpSpec>,
    direct: Option<DirectSpec>,
    #[serde(rename = "3d")]
    three_d: Option<Standing3dSpec>,
    device: Option<toml::Table>,
    #[serde(default)]
    task: task::RawTask,
    chair: Option<chair::ChairSpec>,
    codesign: Option<CodesignSpec>,
    fit: Option<fit::FitSpec>,
    #[serde(default)]
    output: OutputSpec,
    #[serde(default)]
    cost: Vec<toml::Spanned<toml::Table>>,
}

/// The method of a scenario with its settings: the `method` key and its table.
// parsed once per scenario and moved rarely: the size of the largest
// variant (`ddp`'s many optional settings) costs nothing worth a box
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// `method = "simulate"` with its `[simulate]` table.
    Simulate(SimulateSpec),
    /// `method = "controller"` with its `[controller]` table.
    Controller(OrthosisSpec),
    /// `method = "ddp"` with its `[ddp]` table.
    Ddp(DdpSpec),
    /// `method = "direct"` with its `[direct]` table.
    Direct(DirectSpec),
    /// `method = "3d"` with its `[3d]` table.
    Standing3d(Standing3dSpec),
}

impl Method {
    /// The method's name, as in `method = "…"` and `summary.json`.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// The method without its settings.
    pub fn kind(&self) -> MethodName {
        match self {
            Method::Simulate(_) => MethodName::Simulate,
            Method::Controller(_) => MethodName::Controller,
            Method::Ddp(_) => MethodName::Ddp,
            Method::Direct(_) => MethodName::Direct,
            Method::Standing3d(_) => MethodName::Standing3d,
        }
    }
}

/// One `[[cost]]` table as written: the terms are read by the cost-term library,
/// which reports its errors as `file:line: cost[i].field: …` with this line.
#[derive(Clone, Debug, PartialEq)]
pub struct CostEntry {
    /// The entry's keys and values as written (`term`, `weight`, …).
    pub table: toml::Table,
    /// Line (1-based) of the entry's `[[cost]]` header (or of the inline table).
    pub line: usize,
}

/// A parsed and validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The file it was read from: errors and relative paths (`subjects_csv`)
    /// start from it.
    pub path: PathBuf,
    /// The run's name (`name`, else the file name without `.toml`): results go
    /// to `results/<name>/`.
    pub name: String,
    /// Free text (`description`).
    pub description: Option<String>,
    /// The method and its settings.
    pub method: Method,
    /// The human model `[subject]` describes.
    pub human: Human,
    /// `[subject.limits]`: the joint limits stated in clinical words, per joint
    /// and side (empty if none); each method maps them to its coordinates
    /// (`model::limits::Limits::bounds`, `bounds_3d`).
    pub limits: crate::model::limits::Limits,
    /// `[output]`: how the trajectory is sampled.
    pub output: OutputSpec,
    /// The task (`[task]`): movement time, target, cost preset, with the
    /// method's defaults where the file is silent.
    pub task: TaskSpec,
    /// The assistive device (`[device]`), as written: the method builds it
    /// (`devices::from_table`), which reads and checks its keys.
    pub device: Option<DeviceEntry>,
    /// User-listed cost terms (`[[cost]]`, `ddp` only), not yet interpreted.
    pub cost: Vec<CostEntry>,
    /// The chair the person starts on (`[chair]`, `ddp` only).
    pub chair: Option<chair::ChairSpec>,
    /// Device parameters designed with the motion (`[codesign]`, `ddp` only).
    pub codesign: Option<CodesignSpec>,
    /// What `sitstand fit` identifies (`[fit]`, `ddp` only).
    pub fit: Option<fit::FitSpec>,
    /// The file's text, kept so that a method building its problem can name the
    /// line of the field it refuses ([`Scenario::error_at`]): the place travels
    /// as data (section and key), never as a prefix of the message.
    source: std::sync::Arc<str>,
}

impl Scenario {
    /// A bad-input error at `section.key` of this scenario, as
    /// `file:line: section.key: msg`: for what only the method can check, when it
    /// builds its problem from the scenario (a joint without an anatomical range,
    /// LQR weights whose Riccati equation has no solution).
    pub fn error_at(&self, section: &str, key: &str, msg: impl Into<String>) -> Error {
        self.locator().ctx().err(section, key, msg)
    }

    /// A bad-input error in the `[[cost]]` terms as a whole (two terms of one
    /// name): on the first entry's line, else on the method's table.
    pub fn cost_error(&self, msg: impl Into<String>) -> Error {
        match self.cost.first() {
            Some(first) => {
                Error::input(format!("{}:{}: cost", self.path.display(), first.line), msg)
            }
            None => self.method_error(msg),
        }
    }

    /// An error of the method's own table (`[ddp]`, `[controller]`, …) as a
    /// whole: on the table's line.
    pub fn method_error(&self, msg: impl Into<String>) -> Error {
        let m = self.method.name();
        self.locator().ctx().err_field(m, "", m, msg)
    }

    /// The scenario's file name and text, for the error helpers.
    pub(in crate::io::scenario) fn locator(&self) -> OwnedCtx {
        OwnedCtx {
            file: self.path.display().to_string(),
            src: self.source.clone(),
        }
    }

    /// The `[simulate]` settings, if the method is `simulate`.
    pub fn simulate(&self) -> Option<&SimulateSpec> {
        match &self.method {
            Method::Simulate(s) => Some(s),
            _ => None,
        }
    }

    /// The `[controller]` settings, if the method is `controller`.
    pub fn controller(&self) -> Option<&OrthosisSpec> {
        match &self.method {
            Method::Controller(s) => Some(s),
            _ => None,
        }
    }

    /// The `[ddp]` settings, if the method is `ddp`.
    pub fn ddp(&self) -> Option<&DdpSpec> {
        match &self.method {
            Method::Ddp(s) => Some(s),
            _ => None,
        }
    }

    /// The `[direct]` settings, if the method is `direct`.
    pub fn direct(&self) -> Option<&DirectSpec> {
        match &self.method {
            Method::Direct(s) => Some(s),
            _ => None,
        }
    }

    /// The `[3d]` settings, if the method is `3d`.
    pub fn standing3d(&self) -> Option<&Standing3dSpec> {
        match &self.method {
            Method::Standing3d(s) => Some(s),
            _ => None,
        }
    }
}

/// Largest joint or segment angle a scenario may give (rad): a full turn. Beyond it
/// an angle is a typo (degrees written as radians), not a pose.
pub const MAX_ANGLE: f64 = std::f64::consts::TAU;

/// Largest cost weight, gain or regularisation a scenario may give: past it the
/// Hessians' entries near the overflow limit and the solvers cannot converge.
pub const MAX_WEIGHT: f64 = 1e12;

/// Largest distance of a point a scenario places from the origin (m).
pub const MAX_DISTANCE: f64 = 10.0;

impl Scenario {
    /// Reads and checks the scenario file at `path`.
    pub fn load(path: &Path) -> Result<Scenario> {
        let src = crate::io::read_text(path)?;
        Self::parse(&src, path)
    }

    /// Parses and checks the scenario text `src`; `path` names it in errors
    /// and is where relative paths start.
    pub fn parse(src: &str, path: &Path) -> Result<Scenario> {
        let file = path.display().to_string();
        let cx = Ctx { file: &file, src };
        let doc: toml::Table = toml::from_str(src).map_err(|e| cx.toml_err(&e))?;
        moved::check(&cx, &doc)?;
        let raw: RawScenario = toml::from_str(src).map_err(|e| cx.toml_err(&e))?;
        let human = subject::build(&cx, &raw.subject)?;
        let task = task(&cx, &raw, doc.get("task").and_then(|t| t.as_table()))?;
        let limits = subject::limits(&cx, &raw.subject)?;
        let method = method(&cx, &raw, &task, &human)?;
        // every method but 3d moves the planar (lumped) model
        if !matches!(method, Method::Standing3d(_)) {
            limits::check_planar(&cx, &limits, &human.model)?;
        }
        let sampled = match &method {
            Method::Direct(_) | Method::Standing3d(_) => Some(task.fixed(&cx, method.name())?),
            _ => None,
        };
        let device = raw
            .device
            .as_ref()
            .map(|t| device::entry(&cx, t))
            .transpose()?;
        scene_tables_read(&cx, &method, device.as_ref(), &limits, &task)?;
        output::check(&cx, &raw.output, sampled)?;
        let cost = cost_entries(&cx, &raw.cost, &method)?;
        if let Some(c) = &raw.chair {
            if !matches!(method, Method::Ddp(_) | Method::Direct(_)) {
                return Err(cx.err(
                    "chair",
                    "height",
                    format!(
                        "[chair] is for the ddp and direct methods (this scenario's method is `{}`)",
                        method.name()
                    ),
                ));
            }
            chair::check(&cx, c, &human)?;
        }
        if let Method::Direct(d) = &method {
            direct_seat(&cx, d, raw.chair.is_some())?;
        }
        let mut codesign = raw.codesign.clone();
        if let Some(c) = &mut codesign {
            let ddp = match &method {
                Method::Ddp(d) => Some(d),
                _ => None,
            };
            let direct = match &method {
                Method::Direct(d) => Some(d),
                _ => None,
            };
            codesign::check(&cx, c, &human, ddp, direct, device.as_ref())?;
            c.source = src.to_string();
        }
        let name = raw.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
        // the name becomes a folder under results/: a path would write (and first
        // clear files) elsewhere
        if let Some(why) = bad_name(&name) {
            return Err(cx.err("", "name", format!("`{name}` {why}")));
        }
        let sc = Scenario {
            path: path.to_path_buf(),
            name,
            description: raw.description,
            method,
            human,
            limits,
            output: raw.output,
            task,
            device,
            cost,
            chair: raw.chair,
            codesign,
            fit: raw.fit,
            source: src.into(),
        };
        if let Some(f) = &sc.fit {
            if sc.ddp().is_none() {
                return Err(cx.err("fit", "identify", "[fit] is for the ddp method"));
            }
            fit::check(&cx, f)?;
        }
        Ok(sc)
    }
}

/// The direct method's sitting pose and seat: `[direct] sit` and
/// `seat_height` without a `[chair]`, the chair's own with one (never both).
fn direct_seat(cx: &Ctx, d: &DirectSpec, chair: bool) -> Result<()> {
    match (chair, &d.sit) {
        (false, None) => Err(cx.err(
            "direct",
            "sit",
            "the sitting pose is needed without a [chair]: `sit = [shank, thigh, trunk, upper arm]` (absolute angles, rad)",
        )),
        (true, Some(_)) => Err(cx.err(
            "direct",
            "sit",
            "the [chair] builds the sitting pose (the upper arm 34° below the horizontal, forward, as seed 000's): leave `sit` out",
        )),
        (true, None) if d.seat_height.is_some() => Err(cx.err(
            "direct",
            "seat_height",
            "the [chair] is the seat (its `height`, above the floor): leave `seat_height` (the hip's lower bound of seed 000's seatless problem) out",
        )),
        _ => Ok(()),
    }
}

/// The task, with the method's default movement time (`controller` has none:
/// it needs one), and only the keys the method reads.
fn task(cx: &Ctx, raw: &RawScenario, table: Option<&toml::Table>) -> Result<TaskSpec> {
    let default = match raw.method {
        MethodName::Ddp => Some(1.5),
        MethodName::Direct => Some(4.0),
        MethodName::Standing3d => Some(1.6),
        MethodName::Controller | MethodName::Simulate => None,
    };
    let default = if raw.method == MethodName::Simulate {
        // simulate has its own `duration` and reads no task: any horizon will do
        Some(1.0)
    } else {
        default
    };
    let task = TaskSpec::build(cx, raw.task.clone(), table, default)?;
    let name = raw.method.name();
    match raw.method {
        MethodName::Ddp => Ok(task),
        MethodName::Direct => {
            task.only(cx, name, &["horizon", "balance_margin"])?;
            task.fixed(cx, name)?;
            Ok(task)
        }
        MethodName::Standing3d | MethodName::Controller => {
            task.only(cx, name, &["horizon"])?;
            task.fixed(cx, name)?;
            Ok(task)
        }
        MethodName::Simulate => {
            task.only(cx, name, &[])?;
            Ok(task)
        }
    }
}

/// The method's table, checked against the subject's model.
fn method(cx: &Ctx, raw: &RawScenario, task: &TaskSpec, human: &Human) -> Result<Method> {
    fn needs<T: Clone>(cx: &Ctx, table: &Option<T>, name: &str, article: &str) -> Result<T> {
        table.clone().ok_or_else(|| {
            cx.err(
                "",
                name,
                format!("method `{name}` needs {article} [{name}] table"),
            )
        })
    }
    Ok(match raw.method {
        MethodName::Simulate => {
            let s = needs(cx, &raw.simulate, "simulate", "a")?;
            simulate::check(cx, &s, human.model.nq)?;
            Method::Simulate(s)
        }
        MethodName::Controller => {
            let mut s = needs(cx, &raw.controller, "controller", "a")?;
            s.tf = task.fixed(cx, "controller")?;
            orthosis::check(cx, &s, human)?;
            Method::Controller(s)
        }
        MethodName::Ddp => {
            let s = needs(cx, &raw.ddp, "ddp", "a")?;
            ddp::check(cx, &s, task, human, raw.chair.is_some())?;
            Method::Ddp(s)
        }
        MethodName::Direct => {
            let mut s = needs(cx, &raw.direct, "direct", "a")?;
            s.duration = task.fixed(cx, "direct")?;
            direct::check(cx, &s, human)?;
            Method::Direct(s)
        }
        MethodName::Standing3d => {
            let mut s = needs(cx, &raw.three_d, "3d", "a")?;
            s.duration = task.fixed(cx, "3d")?;
            standing3d::from_subject(cx, &mut s, &raw.subject)?;
            standing3d::check(cx, &s)?;
            Method::Standing3d(s)
        }
    })
}

/// The scene's tables a method does not read are errors, not silent no-ops: a
/// `[device]` outside ddp and direct, `[subject.limits]` outside ddp, direct
/// and 3d, a held device's weight with no device.
fn scene_tables_read(
    cx: &Ctx,
    method: &Method,
    device: Option<&DeviceEntry>,
    limits: &crate::model::limits::Limits,
    task: &TaskSpec,
) -> Result<()> {
    let holds = matches!(method, Method::Ddp(_) | Method::Direct(_));
    if device.is_some() && !holds {
        return Err(cx.err(
            "device",
            "",
            format!(
                "the {} method holds no device: [device] is read by the ddp and direct methods",
                method.name()
            ),
        ));
    }
    if task.weight.assist.is_some() && device.is_none() {
        return Err(cx.err(
            "task.weight",
            "assist",
            "weighs the wrench of a held [device], and the scene has none (seed 003's [ddp.assist] has its own `weights`)",
        ));
    }
    let bounded = matches!(
        method,
        Method::Ddp(_) | Method::Direct(_) | Method::Standing3d(_)
    );
    if !limits.is_empty() && !bounded {
        return Err(cx.err(
            "subject.limits",
            "",
            format!(
                "the {} method reads no limits: [subject.limits] bounds the ddp, direct and 3d methods",
                method.name()
            ),
        ));
    }
    Ok(())
}

/// Why `name` cannot be a results folder's name, if it cannot.
fn bad_name(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("is empty")
    } else if name.contains(['/', '\\', '\0']) {
        Some("contains a path separator: a name, not a path")
    } else if name.starts_with('.') {
        Some("starts with a dot: a name, not a hidden file or a parent folder")
    } else {
        None
    }
}

/// The `[[cost]]` entries with their lines; only the `ddp` method takes them.
fn cost_entries(
    cx: &Ctx,
    raw: &[toml::Spanned<toml::Table>],
    method: &Method,
) -> Result<Vec<CostEntry>> {
    let entries: Vec<CostEntry> = raw
        .iter()
        .map(|t| CostEntry {
            table: t.get_ref().clone(),
            line: line_at(cx.src, t.span().start),
        })
        .collect();
    if let Some(first) = entries.first()
        && !matches!(method, Method::Ddp(_))
    {
        return Err(Error::input(
            format!("{}:{}: cost", cx.file, first.line),
            format!(
                "[[cost]] terms are for the ddp method only (this scenario's method is `{}`)",
                method.name()
            ),
        ));
    }
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_are_the_choice_names() {
        assert_eq!(MethodName::NAMES, METHODS);
        assert_eq!(WeightPreset::NAMES, DDP_WEIGHT_PRESETS);
    }

    /// Issue 19: about one bad input in ten gave an error without a line or a
    /// field (syntax errors, missing keys, tables left out).
    #[test]
    fn every_error_has_a_line_and_a_field() {
        let base = "method = \"simulate\"\n[subject]\npreset = \"narvaez2017\"\n[simulate]\nduration = 1.0\ndt = 0.01\nq0 = [1.6, -1.5, 1.4]\n[simulate.controller]\nkind = \"passive\"\n";
        let err = |src: &str| {
            Scenario::parse(src, Path::new("e.toml"))
                .unwrap_err()
                .to_string()
        };
        assert!(Scenario::parse(base, Path::new("e.toml")).is_ok());
        let e = err(&base.replace("dt = 0.01", "dt = 0.0.1"));
        assert!(e.starts_with("e.toml:6: simulate.dt: "), "{e}");
        let e = err(&base.replace("q0 = [1.6, -1.5, 1.4]\n", ""));
        assert!(
            e.starts_with("e.toml:4: simulate.q0: missing field `q0`"),
            "{e}"
        );
        // `[simulate.controller]` still makes a `simulate` table, without its keys
        let e = err(&base.replace("[simulate]", "[simulation]"));
        assert!(
            e.starts_with("e.toml:8: simulate.duration: missing field `duration`"),
            "{e}"
        );
        let e = err(&base.replace("kind = \"passive\"", "kind = \"passive\"\nkp = [1, 1, 1]"));
        assert!(
            e.starts_with("e.toml:8: simulate.controller: unknown field `kp`"),
            "{e}"
        );
        let only = "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\n";
        assert_eq!(err(only), "e.toml:1: ddp: method `ddp` needs a [ddp] table");
        // an array element names its index, and a number is not written in 300 digits
        let e = err(&base.replace("q0 = [1.6,", "q0 = [1e300,"));
        assert_eq!(
            e,
            "e.toml:7: simulate.q0[0]: 1e300 is not between -6.283185307179586 and 6.283185307179586 rad (a full turn)"
        );
    }

    #[test]
    fn cost_entries_keep_their_lines() {
        let src = "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\n[task]\nreplace_default_cost = true\n[ddp]\nq0 = [1.6, -1.6, 1.5]\n\n[[cost]]\nterm = \"effort\"\nweight = 2.0\n\n# the second\n[[cost]]\nterm = \"zmp\"\n";
        let sc = Scenario::parse(src, Path::new("c.toml")).unwrap();
        assert_eq!(sc.cost.len(), 2);
        assert_eq!(sc.cost[0].line, 9);
        assert_eq!(sc.cost[1].line, 14);
        assert_eq!(sc.cost[1].table["term"].as_str(), Some("zmp"));
        assert!(sc.task.replace_default_cost);
        let sim = "method = \"simulate\"\n[subject]\nmass = 70.0\nheight = 1.75\nsex = \"male\"\n[simulate]\nduration = 0.1\ndt = 0.001\nq0 = [1.6, -1.5, 1.4]\n[simulate.controller]\nkind = \"passive\"\n[[cost]]\nterm = \"effort\"\n";
        let e = Scenario::parse(sim, Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.toml:12: cost") && e.contains("ddp method only"),
            "{e}"
        );
    }
}
