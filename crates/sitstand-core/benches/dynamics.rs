//! RNEA, mass matrix and forward dynamics on the 3-, 5- and 6-body models, in f64
//! and in dual numbers; and the two pipelines of the core (simulate, inverse dynamics).

use criterion::{Criterion, criterion_group, criterion_main};
use num_dual::Dual64;
use sitstand_core::dynamics::{self, Data, DynamicsDerivatives};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::model::Model;
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human::{self, SegmentSet};
use sitstand_core::pipelines;
use std::hint::black_box;

fn models() -> Vec<(&'static str, Model)> {
    vec![
        (
            "3body",
            human::build(74.0, 1.72, Sex::Male, SegmentSet::ThreeLink)
                .unwrap()
                .model,
        ),
        (
            "5body",
            human::build(74.0, 1.72, Sex::Male, SegmentSet::FiveLink)
                .unwrap()
                .model,
        ),
        (
            "6body",
            human::build(74.0, 1.72, Sex::Male, SegmentSet::SixBody)
                .unwrap()
                .model,
        ),
    ]
}

fn state(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q = (0..n).map(|k| 0.3 + 0.2 * k as f64).collect();
    let v = (0..n).map(|k| 0.5 - 0.1 * k as f64).collect();
    let a = (0..n).map(|k| -1.0 + 0.4 * k as f64).collect();
    (q, v, a)
}

fn bench_algorithms(c: &mut Criterion) {
    for (name, model) in models() {
        let n = model.nq;
        let (q, v, a) = state(n);
        let mut d = Data::<f64>::new(&model);
        c.bench_function(&format!("rnea/{name}/f64"), |b| {
            b.iter(|| black_box(dynamics::rnea(&model, &mut d, black_box(&q), &v, &a)[0]))
        });
        c.bench_function(&format!("crba/{name}/f64"), |b| {
            b.iter(|| black_box(dynamics::crba(&model, &mut d, black_box(&q))[0]))
        });
        let tau = dynamics::rnea(&model, &mut d, &q, &v, &a).to_vec();
        c.bench_function(&format!("forward_dynamics/{name}/f64"), |b| {
            b.iter(|| {
                black_box(
                    dynamics::forward_dynamics(&model, &mut d, black_box(&q), &v, &tau, &[])
                        .unwrap()[0],
                )
            })
        });
        let dual = |x: &[f64]| -> Vec<Dual64> { x.iter().map(|&y| Dual64::new(y, 1.0)).collect() };
        let (qd, vd, ad, taud) = (dual(&q), dual(&v), dual(&a), dual(&tau));
        let mut dd = Data::<Dual64>::new(&model);
        c.bench_function(&format!("rnea/{name}/dual"), |b| {
            b.iter(|| black_box(dynamics::rnea(&model, &mut dd, black_box(&qd), &vd, &ad)[0]))
        });
        c.bench_function(&format!("crba/{name}/dual"), |b| {
            b.iter(|| black_box(dynamics::crba(&model, &mut dd, black_box(&qd))[0]))
        });
        c.bench_function(&format!("forward_dynamics/{name}/dual"), |b| {
            b.iter(|| {
                black_box(
                    dynamics::forward_dynamics(&model, &mut dd, black_box(&qd), &vd, &taud, &[])
                        .unwrap()[0],
                )
            })
        });
        let mut der = DynamicsDerivatives::new(&model);
        c.bench_function(&format!("forward_dynamics_derivatives/{name}"), |b| {
            b.iter(|| {
                der.forward_dynamics(&model, black_box(&q), &v, &tau)
                    .unwrap()
            })
        });
    }
}

fn bench_pipelines(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let sc = Scenario::load(&root.join("pd_rise.toml")).unwrap();
    c.bench_function("pipeline/simulate/pd_rise (3 s at 1 kHz, RK4)", |b| {
        b.iter(|| black_box(pipelines::run(&sc).unwrap()))
    });
    let traj = pipelines::run(&sc).unwrap().trajectory.unwrap();
    c.bench_function("pipeline/inverse_dynamics/301 rows", |b| {
        b.iter(|| {
            black_box(
                sitstand_core::studies::inverse_dynamics::inverse_dynamics(
                    &sc.human, &traj, "bench",
                )
                .unwrap(),
            )
        })
    });
}

criterion_group!(benches, bench_algorithms, bench_pipelines);
criterion_main!(benches);
