//! Ledger experiment (docs/reproduction.md, "Maximal assist b against IPOPT"):
//! the augmented-Lagrangian DDP restarted from maximal assist b's shipped
//! solution with other penalty schedules, to see whether a polish reaches
//! IPOPT's 698 888.04. Prints one line per schedule.
//!
//!     cargo run --profile fast -p sitstand-core --example al_polish
use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp::{settings, setup};
use sitstand_core::solvers::ddp::{Ddp, DdpSettings};
use std::path::Path;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let sc = Scenario::load(&root.join("ddp_maximal_assist_b.toml")).unwrap();
    let s = setup(&sc).unwrap();
    let base = settings(sc.ddp().unwrap());
    let sol = Ddp::new(&s.problem, base.clone()).solve(&s.x0, &s.u0);
    println!(
        "shipped {:?} {} it {} viol {:e}",
        sol.status, sol.cost, sol.iterations, sol.constraint_violation
    );
    for (mu0, fac, tol, kkt) in [
        (1e2, 10.0, 1e-6, 0.0),
        (1e3, 10.0, 1e-6, 0.0),
        (1e4, 10.0, 1e-6, 0.0),
        (1e5, 10.0, 1e-6, 0.0),
        (1e3, 10.0, 1e-6, 1e-12),
        (1e4, 3.0, 1e-6, 1e-12),
        (1e3, 1.0, 1e-6, 0.0),
        (1e4, 1.0, 1e-6, 0.0),
        (3e4, 1.0, 1e-6, 0.0),
        (1e3, 2.0, 1e-6, 0.0),
        (1e2, 2.0, 1e-6, 0.0),
        (1e3, 1.5, 1e-6, 0.0),
    ] {
        let set = DdpSettings {
            penalty_init: mu0,
            penalty_factor: fac,
            constraint_tolerance: tol,
            kkt_tolerance: kkt,
            max_iterations: 3000,
            max_outer_iterations: 80,
            ..base.clone()
        };
        let p = Ddp::new(&s.problem, set).solve(&s.x0, &sol.u);
        println!(
            "mu0 {mu0:e} fac {fac} tol {tol:e} kkt {kkt:e}: {:?} {:.4} it {} viol {:e}",
            p.status, p.cost, p.iterations, p.constraint_violation
        );
    }
}
