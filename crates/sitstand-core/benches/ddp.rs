//! Seed 003's DDP: one expansion of a knot, and every shipped case end to end.

use criterion::{Criterion, criterion_group, criterion_main};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::ddp::{settings, setup};
use sitstand_core::solvers::ddp::{Ddp, DdpSettings, DualPath, OptimalControlProblem};
use std::hint::black_box;
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(format!("{name}.toml"));
    Scenario::load(&p).unwrap()
}

fn benches(c: &mut Criterion) {
    let st = setup(&scenario("ddp_healthy")).unwrap();
    let ddp = Ddp::new(&st.problem, DdpSettings::default());
    let nu = st.problem.control_dim();
    c.bench_function("ddp/healthy/knot_expansion", |b| {
        b.iter(|| ddp.expansion(black_box(10), &st.x0, &st.u0[10 * nu..11 * nu]))
    });
    // per iteration: 20 iterations of the problem's own knot derivatives (the
    // forward dynamics from their exact Jacobians) against the dual path, one
    // thread, back to back
    let mut it = c.benchmark_group("ddp_per_iteration");
    it.sample_size(10);
    for name in [
        "ddp_crocoddyl_three_link",
        "ddp_healthy",
        "ddp_maximal_assist_b",
    ] {
        let st = setup(&scenario(name)).unwrap();
        let set = DdpSettings {
            parallel: false,
            max_iterations: 20,
            ..DdpSettings::default()
        };
        it.bench_function(format!("{name}/20_iterations/analytic"), |b| {
            b.iter(|| Ddp::new(&st.problem, set.clone()).solve(&st.x0, &st.u0))
        });
        it.bench_function(format!("{name}/20_iterations/dual"), |b| {
            b.iter(|| Ddp::new(&DualPath(&st.problem), set.clone()).solve(&st.x0, &st.u0))
        });
    }
    it.finish();
    let mut g = c.benchmark_group("ddp");
    g.sample_size(10);
    for name in [
        "ddp_healthy",
        "ddp_elderly",
        "ddp_maximal_assist_a",
        "ddp_maximal_assist_b",
        "ddp_moderate_assist_a",
        "ddp_moderate_assist_b",
    ] {
        // the shipped run's settings: maximal assist b needs 236 iterations,
        // above the solver's default cap of 200
        let sc = scenario(name);
        let st = setup(&sc).unwrap();
        let set = settings(sc.ddp().unwrap());
        g.bench_function(format!("{name}/solve"), |b| {
            b.iter(|| Ddp::new(&st.problem, set.clone()).solve(&st.x0, &st.u0))
        });
    }
    // the Newton refinement to the KKT point (solvers/al_newton.rs) from the
    // DDP's end, on the case whose DDP stops 0.19 % above IPOPT's optimum
    {
        let sc = scenario("ddp_maximal_assist_b");
        let st = setup(&sc).unwrap();
        let start = Ddp::new(&st.problem, settings(sc.ddp().unwrap())).solve(&st.x0, &st.u0);
        assert!(start.status == sitstand_core::solvers::ddp::DdpStatus::Converged);
        let rs = sitstand_core::solvers::al_newton::AlNewtonSettings::default();
        g.bench_function("ddp_maximal_assist_b/refine", |b| {
            b.iter(|| {
                sitstand_core::solvers::al_newton::refine(&st.problem, &st.x0, &start, &rs).unwrap()
            })
        });
    }
    // the whole chair rise, free time included (several warm-started solves)
    let chair = scenario("chair_rise");
    g.bench_function("chair_rise/run", |b| {
        b.iter(|| sitstand_core::pipelines::run(black_box(&chair)).unwrap())
    });
    g.finish();
}

criterion_group!(ddp_benches, benches);
criterion_main!(ddp_benches);
