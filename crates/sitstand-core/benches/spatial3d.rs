//! 3D RNEA, CRBA mass matrix and forward dynamics of seed 001's 11-DOF
//! five-segment chain, f64 and dual.

use criterion::{Criterion, criterion_group, criterion_main};
use num_dual::Dual64;
use sitstand_core::dynamics::spatial3d::{Data3, crba, forward_dynamics, mass_matrix, rnea};
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human3d::five_segment;
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let h = five_segment(74.0, 1.72, Sex::Male).unwrap();
    let m = &h.model;
    let q: Vec<f64> = (0..11).map(|k| 0.1 * k as f64 - 0.4).collect();
    let v: Vec<f64> = (0..11).map(|k| 0.3 - 0.05 * k as f64).collect();
    let a: Vec<f64> = (0..11).map(|k| 0.2 * k as f64 - 1.0).collect();
    let mut d = Data3::<f64>::new(m);
    c.bench_function("spatial3d/rnea_11dof_f64", |b| {
        b.iter(|| rnea(m, &mut d, black_box(&q), &v, &a).to_vec())
    });
    c.bench_function("spatial3d/mass_matrix_11dof_f64", |b| {
        b.iter(|| mass_matrix(m, &mut d, black_box(&q))[0])
    });
    // the composite-rigid-body algorithm itself (mass_matrix is its alias), and
    // forward dynamics through it
    c.bench_function("spatial3d/crba_11dof_f64", |b| {
        b.iter(|| crba(m, &mut d, black_box(&q))[0])
    });
    let tau: Vec<f64> = (0..11).map(|k| 5.0 - k as f64).collect();
    c.bench_function("spatial3d/forward_dynamics_11dof_f64", |b| {
        b.iter(|| forward_dynamics(m, &mut d, black_box(&q), &v, &tau, &[]).unwrap()[0])
    });
    let mut dd = Data3::<Dual64>::new(m);
    let qd: Vec<Dual64> = q
        .iter()
        .enumerate()
        .map(|(i, x)| {
            if i == 0 {
                Dual64::from(*x).derivative()
            } else {
                Dual64::from(*x)
            }
        })
        .collect();
    let vd: Vec<Dual64> = v.iter().map(|x| Dual64::from(*x)).collect();
    let ad: Vec<Dual64> = a.iter().map(|x| Dual64::from(*x)).collect();
    c.bench_function("spatial3d/rnea_11dof_dual", |b| {
        b.iter(|| rnea(m, &mut dd, black_box(&qd), &vd, &ad).to_vec())
    });
    c.bench_function("spatial3d/crba_11dof_dual", |b| {
        b.iter(|| crba(m, &mut dd, black_box(&qd))[0])
    });
}

fn solve(c: &mut Criterion) {
    let load = |name: &str| {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../examples/{name}.toml"));
        sitstand_core::io::scenario::Scenario::load(&p).unwrap()
    };
    let (intact, amputee) = (load("standing3d_intact"), load("standing3d_amputee"));
    let mut g = c.benchmark_group("standing3d");
    g.sample_size(10);
    g.bench_function("intact_solve", |b| {
        b.iter(|| sitstand_core::pipelines::run(black_box(&intact)).unwrap())
    });
    g.bench_function("amputee_solve", |b| {
        b.iter(|| sitstand_core::pipelines::run(black_box(&amputee)).unwrap())
    });
    g.finish();
}

criterion_group!(spatial_benches, benches, solve);
criterion_main!(spatial_benches);
