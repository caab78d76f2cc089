//! Seed 000: the B-spline basis, the problem's sparse derivatives at the first
//! guess, one SQP solve (plain first guess) of each shipped device problem, and
//! the whole shipped run (every start, the global search included).

use criterion::{Criterion, criterion_group, criterion_main};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::pipelines;
use sitstand_core::splines::BSpline;
use std::hint::black_box;
use std::path::Path;

/// The example, with `Some(k)`: `k` local starts and no global ones.
fn scenario(name: &str, starts: Option<usize>) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(format!("{name}.toml"));
    let mut src = std::fs::read_to_string(&p).unwrap();
    if let Some(k) = starts {
        src = src.replace("starts = 4", &format!("starts = {k}\nglobal_starts = 0"));
    }
    Scenario::parse(&src, &p).unwrap()
}

fn benches(c: &mut Criterion) {
    let b = BSpline::new(3, 8, 0.0, 4.0).unwrap();
    c.bench_function("splines/cubic_basis_with_2_derivatives", |bn| {
        bn.iter(|| b.basis(black_box(1.37), 2))
    });
    let mut g = c.benchmark_group("device");
    g.sample_size(10);
    for name in ["vertical_lift", "device_d", "device_d_injured_knee"] {
        let sc = scenario(name, Some(1));
        g.bench_function(format!("{name}/pipeline_one_start"), |bn| {
            bn.iter(|| pipelines::run(black_box(&sc)).unwrap())
        });
        let all = scenario(name, None);
        g.bench_function(format!("{name}/pipeline_shipped"), |bn| {
            bn.iter(|| pipelines::run(black_box(&all)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(device_benches, benches);
criterion_main!(device_benches);
