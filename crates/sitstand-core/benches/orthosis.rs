//! Seed 002's orthosis pipeline: the allocation QP, the CARE, one closed-loop run
//! (3.5 s at 1 kHz, controller at every RK4 stage) and the 200-run ensemble.

use criterion::{Criterion, criterion_group, criterion_main};
use sitstand_core::control::feedback_linearization::{TrackingController, TrackingSettings};
use sitstand_core::dynamics::three_link::ThreeLink;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::methods::controller::{self, LoopConfig};
use sitstand_core::model::presets::NARVAEZ_2017_PRECISE;
use sitstand_core::outcome::Silent;
use sitstand_core::planning::com_space::JointState;
use sitstand_core::solvers::riccati::double_integrator_lqr;
use std::hint::black_box;
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    Scenario::load(&p).unwrap()
}

fn benches(c: &mut Criterion) {
    let model = ThreeLink::new(NARVAEZ_2017_PRECISE).unwrap();
    let ctrl = TrackingController::new(model, TrackingSettings::default()).unwrap();
    let r = JointState {
        q: [1.4, -1.3, 1.2],
        v: [0.1, -0.2, 0.1],
        a: [0.3, 0.1, -0.2],
    };
    c.bench_function("orthosis/controller_with_allocation_qp", |b| {
        b.iter(|| {
            ctrl.input(
                black_box(&[1.41, -1.29, 1.21]),
                black_box(&[0.1, -0.2, 0.1]),
                &r,
            )
        })
    });
    c.bench_function("orthosis/care_6_states", |b| {
        b.iter(|| double_integrator_lqr(3, black_box(1.0), 0.01).unwrap())
    });
    for name in ["orthosis_sts1.toml", "orthosis_sts2.toml"] {
        let sc = scenario(name);
        let spec = sc.controller().cloned().unwrap();
        let plan = controller::plan(&NARVAEZ_2017_PRECISE, &spec).unwrap();
        let cfg = LoopConfig {
            hold_steps: None,
            record_every: Some(10),
            final_tolerance: 0.05,
            heel_x: sc.human.foot.heel_x,
            toe_x: sc.human.foot.toe_x,
        };
        let stem = name.trim_end_matches(".toml");
        c.bench_function(&format!("orthosis/{stem}/plan_reference"), |b| {
            b.iter(|| controller::plan(&NARVAEZ_2017_PRECISE, black_box(&spec)).unwrap())
        });
        c.bench_function(&format!("orthosis/{stem}/closed_loop_run"), |b| {
            b.iter(|| controller::closed_loop(&model, &ctrl, black_box(&plan), &cfg))
        });
        let mc = spec.monte_carlo.clone().unwrap();
        let mut g = c.benchmark_group(format!("orthosis/{stem}"));
        g.sample_size(10);
        g.bench_function("ensemble_200_runs", |b| {
            b.iter(|| {
                controller::monte_carlo(
                    &NARVAEZ_2017_PRECISE,
                    &mc,
                    true,
                    &ctrl,
                    &plan,
                    &cfg,
                    &Silent,
                )
            })
        });
        g.bench_function("pipeline_end_to_end", |b| {
            b.iter(|| sitstand_core::pipelines::run(black_box(&sc)).unwrap())
        });
        g.finish();
    }
}

criterion_group!(orthosis_benches, benches);
criterion_main!(orthosis_benches);
