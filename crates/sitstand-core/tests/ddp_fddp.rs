//! Feasibility-driven multiple shooting (FDDP) in the DDP solver.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::pipelines::ddp;
use sitstand_core::solvers::ddp::{Ddp, IterationLog, Shooting};
use std::path::PathBuf;

fn example(name: &str) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"));
    Scenario::load(&path).unwrap()
}

#[test]
#[ignore]
fn debug_log() {
    let name = std::env::var("EX").unwrap_or("ddp_crocoddyl_three_link".into());
    let sc = example(&name);
    let setup = ddp::setup(&sc).unwrap();
    let mut settings = ddp::settings(sc.ddp().unwrap());
    if std::env::var("SHOOT").is_ok() {
        settings.shooting = Shooting::Multiple;
    }
    let log = |it: &IterationLog| {
        eprintln!(
            "{:3} {:2} {:.10e} a={:.4} rho={:.1e} v={:.1e}",
            it.iteration, it.outer, it.cost, it.step, it.regularization, it.violation
        )
    };
    let mut d = Ddp::new(&setup.problem, settings);
    let xr = d.rollout(&setup.x0, &setup.u0).unwrap();
    let nx = setup.x0.len();
    let dev = (0..xr.len()).map(|i| (xr[i] - setup.x0[i % nx]).abs()).fold(0.0, f64::max);
    eprintln!("initial cost {:.6e}, rollout drift {:.3e}", d.trajectory_cost(&setup.x0, &setup.u0).unwrap(), dev);
    d.observer = Some(&log);
    let s = d.solve(&setup.x0, &setup.u0);
    eprintln!("{:?} cost {:.10} it {} grad {:.2e}", s.status, s.cost, s.iterations, s.gradient);
}
