//! `sitstand id` as a library call: a motion whose torques are known.

use sitstand_core::dynamics::{self, Data};
use sitstand_core::io::csv::Table;
use sitstand_core::model::presets;
use sitstand_core::studies::inverse_dynamics::{differentiate, inverse_dynamics};

fn motion(t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
    // q = a + b sin(w t + p): exact derivatives
    let (a, b, w, p) = (
        [1.6, -1.0, 0.8],
        [0.2, 0.5, 0.4],
        [2.0, 3.0, 2.5],
        [0.1, 0.7, -0.3],
    );
    let mut q = [0.0; 3];
    let mut v = [0.0; 3];
    let mut acc = [0.0; 3];
    for k in 0..3 {
        q[k] = a[k] + b[k] * (w[k] * t + p[k]).sin();
        v[k] = b[k] * w[k] * (w[k] * t + p[k]).cos();
        acc[k] = -b[k] * w[k] * w[k] * (w[k] * t + p[k]).sin();
    }
    (q, v, acc)
}

fn table(with_derivatives: bool, hz: f64) -> Table {
    let names = ["ankle", "knee", "hip"];
    let mut cols = vec!["time".to_string()];
    cols.extend(names.iter().map(|j| format!("q_{j}")));
    if with_derivatives {
        cols.extend(names.iter().map(|j| format!("qd_{j}")));
        cols.extend(names.iter().map(|j| format!("qdd_{j}")));
    }
    let mut t = Table::new(cols);
    let n = (2.0 * hz) as usize;
    for i in 0..=n {
        let time = i as f64 / hz;
        let (q, v, a) = motion(time);
        let mut row = vec![time];
        row.extend(q);
        if with_derivatives {
            row.extend(v);
            row.extend(a);
        }
        t.rows.push(row);
    }
    t
}

#[test]
fn torques_of_a_known_motion() {
    let h = presets::by_name("narvaez2017").unwrap();
    let mut data = Data::new(&h.model);
    for (with, hz, tol) in [
        (true, 100.0, 1e-9),
        (false, 200.0, 2e-3),
        (false, 1000.0, 1e-6),
    ] {
        let out = inverse_dynamics(&h, &table(with, hz), "test.csv").unwrap();
        // round trip through the CSV text as the command line does
        let out = Table::parse(&out.to_csv(), "out.csv").unwrap();
        let mut worst: f64 = 0.0;
        for r in &out.rows {
            let (q, v, a) = motion(r[0]);
            let tau = dynamics::rnea(&h.model, &mut data, &q, &v, &a);
            for k in 0..3 {
                worst = worst.max((r[1 + k] - tau[k]).abs() / tau[k].abs().max(10.0));
            }
        }
        assert!(
            worst < tol,
            "with derivatives {with}, {hz} Hz: worst relative error {worst:.2e}"
        );
    }
}

#[test]
fn finite_differences_are_exact_for_quartics() {
    let h = 0.013;
    let f: Vec<f64> = (0..12)
        .map(|i| {
            let t = i as f64 * h;
            1.0 - 2.0 * t + 0.5 * t * t + 3.0 * t.powi(3) - 4.0 * t.powi(4)
        })
        .collect();
    let (d1, d2) = differentiate(&f, h);
    for i in 0..12 {
        let t = i as f64 * h;
        assert!(
            (d1[i] - (-2.0 + t + 9.0 * t * t - 16.0 * t.powi(3))).abs() < 1e-9,
            "d1[{i}]"
        );
        assert!(
            (d2[i] - (1.0 + 18.0 * t - 48.0 * t * t)).abs() < 1e-7,
            "d2[{i}]"
        );
    }
}

#[test]
fn bad_motion_files_are_refused_with_their_place() {
    let h = presets::by_name("narvaez2017").unwrap();
    let e = Table::parse("time,q_ankle,q_knee,q_hip\n0,1,2,3\n0.1,1,nan,3\n", "m.csv")
        .unwrap_err()
        .to_string();
    assert_eq!(e, "m.csv:3: column `q_knee`: `nan` is not a finite number");
    let t = Table::parse("time,q_ankle,q_hip\n0,1,3\n", "m.csv").unwrap();
    let e = inverse_dynamics(&h, &t, "m.csv").unwrap_err().to_string();
    assert_eq!(
        e,
        "m.csv: missing column `q_knee` (the model's joints are ankle, knee, hip)"
    );
    let e = Table::parse("time,q_ankle\n0,1,2\n", "m.csv")
        .unwrap_err()
        .to_string();
    assert_eq!(e, "m.csv:2: 3 values, the header has 2 columns");
}
