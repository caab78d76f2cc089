//! How a run ended and what it says: the [`Status`] every method maps its
//! solver's onto, the [`Summary`] written as `summary.json`, the physics
//! [`checks`] a clinician reads, and the DDP trajectory's seat phase and checks
//! ([`ddp`]). Methods and studies build these; reports read them.

pub mod balance;
pub mod checks;
pub mod ddp;

use crate::io::csv::Table;
use serde::Serialize;

/// How a run ended. Solvers map their own statuses onto these.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// An optimisation met its convergence tests.
    Converged,
    /// A simulation reached its end time.
    Completed,
    /// The optimiser converged, but a physics check of the result failed
    /// (`summary.checks`): an answer to the problem posed, not a motion to trust.
    ConvergedWithWarnings,
    /// The simulation reached its end time, but a physics check failed.
    CompletedWithWarnings,
    /// The problem has no feasible point (or a constraint could not be met).
    Infeasible,
    /// The iteration limit was reached before convergence.
    IterationLimit,
    /// A non-finite number or a singular matrix stopped the computation.
    NumericalFailure,
}

impl Status {
    /// Whether the run produced an answer (and its trajectory may be written as one).
    pub fn is_success(self) -> bool {
        matches!(
            self,
            Status::Converged
                | Status::Completed
                | Status::ConvergedWithWarnings
                | Status::CompletedWithWarnings
        )
    }

    /// Whether a physics check failed on an otherwise successful run.
    pub fn has_warnings(self) -> bool {
        matches!(
            self,
            Status::ConvergedWithWarnings | Status::CompletedWithWarnings
        )
    }
}

/// `summary.json`: fixed keys that scripts can rely on, and a free `metrics` object.
/// It holds only what the scenario determines, so the same scenario gives the same
/// bytes; wall-clock times go to `timing.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// The scenario's name (its `name` key, else the file's stem).
    pub scenario: String,
    /// The method that ran, as `method = "…"` names it.
    pub method: String,
    /// How the run ended.
    pub status: Status,
    /// The optimised objective in the method's own units (`null` where the method
    /// optimises nothing, or where the run ended before an objective existed).
    pub objective: Option<f64>,
    /// Iterations of the method's main loop (solver iterations, integrator steps).
    pub iterations: usize,
    /// Wall-clock time of the whole run (s); written to `timing.json`.
    #[serde(skip)]
    pub solve_seconds: f64,
    /// Why the run did not succeed, if it did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// Everything else the method measured, by name (docs/scenario.md lists them).
    pub metrics: serde_json::Map<String, serde_json::Value>,
    /// Physics checks of the result ([`checks::Check`]); empty where a pipeline
    /// has none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub checks: Vec<checks::Check>,
    /// Further wall-clock times of the run's parts (s); written to `timing.json`.
    #[serde(skip)]
    pub timing: serde_json::Map<String, serde_json::Value>,
}

/// What a pipeline returns.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// What `summary.json` holds.
    pub summary: Summary,
    /// The trajectory; `None` when the run failed before producing one.
    pub trajectory: Option<Table>,
    /// Further tables, by file name (for example `ensemble.csv`).
    pub extra: Vec<(String, Table)>,
}

/// Progress of a long pipeline (independent runs), for a progress bar. Must be `Sync`:
/// runs report from rayon's threads.
pub trait Progress: Sync {
    /// `total` units of work named `what` begin.
    fn start(&self, _total: u64, _what: &str) {}
    /// One unit is done.
    fn advance(&self) {}
    /// All of them are done.
    fn finish(&self) {}
    /// A live status line (an optimiser's iteration), replacing the previous one.
    fn message(&self, _line: &str) {}
}

/// Reports nothing.
pub struct Silent;
impl Progress for Silent {}

impl Summary {
    /// The summary of `scenario`'s run by `method` that ended with `status`,
    /// before anything is measured: no objective, no iterations, no metrics, no
    /// checks. The `with_*` methods fill it in; [`Summary::checked`] applies the
    /// physics checks last, since a failed check changes the status.
    pub fn new(scenario: &str, method: &str, status: Status) -> Summary {
        Summary {
            scenario: scenario.to_string(),
            method: method.to_string(),
            status,
            objective: None,
            iterations: 0,
            solve_seconds: 0.0,
            message: None,
            metrics: serde_json::Map::new(),
            checks: vec![],
            timing: serde_json::Map::new(),
        }
    }

    /// With the objective (`None` where there is none).
    pub fn with_objective(mut self, objective: Option<f64>) -> Summary {
        self.objective = objective;
        self
    }

    /// With the iterations of the method's main loop.
    pub fn with_iterations(mut self, iterations: usize) -> Summary {
        self.iterations = iterations;
        self
    }

    /// With the wall-clock time of the whole run (s), for `timing.json`.
    pub fn with_seconds(mut self, seconds: f64) -> Summary {
        self.solve_seconds = seconds;
        self
    }

    /// With why the run did not succeed (or a note on how it did).
    pub fn with_message(mut self, message: Option<String>) -> Summary {
        self.message = message;
        self
    }

    /// With the method's metrics.
    pub fn with_metrics(mut self, metrics: serde_json::Map<String, serde_json::Value>) -> Summary {
        self.metrics = metrics;
        self
    }

    /// With the wall-clock times of the run's parts (s), for `timing.json`.
    pub fn with_timing(mut self, timing: serde_json::Map<String, serde_json::Value>) -> Summary {
        self.timing = timing;
        self
    }

    /// With the physics checks applied ([`checks::apply`]): a failed one turns
    /// a success into a success with warnings and is named in the message.
    pub fn checked(mut self, checks: Vec<checks::Check>) -> Summary {
        checks::apply(&mut self, checks);
        self
    }
}

/// The run's status and note from a DDP solve's: the one map every method and
/// study that runs the DDP uses, so that a status reads the same everywhere.
pub fn ddp_outcome(s: &crate::solvers::ddp::DdpStatus) -> (Status, Option<String>) {
    use crate::solvers::ddp::DdpStatus;
    match s {
        DdpStatus::Converged => (Status::Converged, None),
        DdpStatus::IterationLimit => (
            Status::IterationLimit,
            Some("DDP reached its iteration limit before converging".into()),
        ),
        DdpStatus::ConstraintsUnmet { violation } => (
            Status::Infeasible,
            Some(format!(
                "infeasible: no motion was found that keeps the hard limits (the joint ranges, and the robot's workspace where one is imposed) within the torque limits, if any: \
                 largest violation {violation:.3e} (in the constraint's own unit: rad for a joint range) when the augmented-Lagrangian loop stopped (a local verdict)"
            )),
        ),
        DdpStatus::NumericalFailure(why) | DdpStatus::InvalidInput(why) => {
            (Status::NumericalFailure, Some(why.clone()))
        }
    }
}

/// The run's status and note from an SQP solve's: an acceptable-level solve is
/// an answer, and says so.
pub fn sqp_outcome(s: &crate::solvers::sqp::SqpStatus) -> (Status, Option<String>) {
    use crate::solvers::sqp::SqpStatus;
    match s {
        SqpStatus::Converged => (Status::Converged, None),
        SqpStatus::Acceptable { kkt_residual } => (
            Status::Converged,
            Some(format!(
                "SQP converged to the acceptable level only: KKT residual {kkt_residual:.2e}, \
                 within 1000 × the tolerance, the objective settled"
            )),
        ),
        SqpStatus::Infeasible { .. } => (
            Status::Infeasible,
            Some(format!("SQP ended {s:?}: the trajectory is not an optimum")),
        ),
        SqpStatus::IterationLimit => (
            Status::IterationLimit,
            Some(format!("SQP ended {s:?}: the trajectory is not an optimum")),
        ),
        SqpStatus::LineSearchFailure
        | SqpStatus::NumericalFailure(_)
        | SqpStatus::InvalidInput(_) => (
            Status::NumericalFailure,
            Some(format!("SQP ended {s:?}: the trajectory is not an optimum")),
        ),
    }
}
