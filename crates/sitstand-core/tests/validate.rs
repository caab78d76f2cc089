//! `sitstand validate` on measured people (../shared/data/sts_sb, when present)
//! and the frame alignment of `sitstand compare`.

use sitstand_core::analysis::{Alignment, align, validation_error};
use sitstand_core::io::csv::Table;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::{Silent, Status};
use sitstand_core::studies::validate::{
    CITATION, read_path, read_subjects, rows_csv, rows_svg, validate,
};
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sts_sb");
    d.join("subjects.csv").exists().then_some(d)
}

/// Two subjects of the dataset in a folder of their own (the run takes seconds
/// per subject); the prediction starts where each was measured to start.
#[test]
fn measured_subjects_are_predicted_from_their_start() {
    let Some(src) = data() else {
        eprintln!("skipped: ../shared/data/sts_sb is not here");
        return;
    };
    let dir = std::env::temp_dir().join(format!("sitstand-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let subjects = std::fs::read_to_string(src.join("subjects.csv")).unwrap();
    let two: Vec<&str> = subjects.lines().take(3).collect();
    std::fs::write(dir.join("subjects.csv"), two.join("\n") + "\n").unwrap();
    for k in 1..=2 {
        let f = format!("subject{k}_N.csv");
        std::fs::copy(src.join(&f), dir.join(&f)).unwrap();
    }
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/chair_rise.toml");
    let sc = Scenario::load(&path).unwrap();
    let rows = validate(&sc, &dir, &["N".to_string()], &Silent).unwrap();
    assert_eq!(rows.len(), 2);
    let subs = read_subjects(&dir).unwrap();
    for (r, s) in rows.iter().zip(&subs) {
        assert_eq!(r.status, Status::Converged, "{}", r.subject);
        let meas = read_path(&dir, &s.id, "N").unwrap().unwrap();
        let pred = r.predicted.as_ref().unwrap();
        // the start is the measured one (the chair was placed for it)
        assert!(
            (pred.x[0] - meas.x[0]).abs() < 2e-3,
            "x0 {} vs {}",
            pred.x[0],
            meas.x[0]
        );
        assert!(
            (pred.y[0] - meas.y[0]).abs() < 2e-3,
            "y0 {} vs {}",
            pred.y[0],
            meas.y[0]
        );
        // a prediction that rises forward, of the right order
        assert!(r.excursion[0] > 0.1 && r.rms_m < 0.2, "{r:?}");
        assert!(r.duration[0] > 0.8 && r.duration[0] < 2.5);
        // the baseline of one other subject is that subject's path
        assert!(r.baseline_rms_m > 0.0 && r.baseline_rms_m < 0.1);
    }
    assert!(rows_svg(&rows).contains("STS_SB"));
    assert!(rows_csv(&rows).lines().count() == 3);
    assert!(CITATION.contains("CC BY 4.0"));
    std::fs::remove_dir_all(&dir).ok();
}

fn table(cols: &[&str], rows: Vec<Vec<f64>>) -> Table {
    let mut t = Table::new(cols.iter().map(|c| c.to_string()).collect());
    t.rows = rows;
    t
}

/// A simulation that is the recording mirrored, shifted and twice as slow
/// compares as identical once aligned, and not before.
#[test]
fn alignment_undoes_mirror_shift_and_time_scale() {
    let n = 50;
    let rec = table(
        &["time", "com_x", "com_y", "grf_y"],
        (0..=n)
            .map(|i| {
                let t = i as f64 / n as f64;
                vec![t, -0.3 + 0.3 * t * t, 0.7 + 0.25 * t, 700.0]
            })
            .collect(),
    );
    let sim = table(
        &["time", "com_x", "com_y", "grf_y"],
        rec.rows
            .iter()
            .map(|r| vec![2.0 * r[0], -(r[1] - 0.1), r[2] + 0.05, r[3]])
            .collect(),
    );
    let ev = |a: &Table, b: &Table, c: &str| {
        validation_error(
            &a.column("time").unwrap(),
            &a.column(c).unwrap(),
            &b.column("time").unwrap(),
            &b.column(c).unwrap(),
        )
        .unwrap()
    };
    let al = Alignment {
        normalise_time: true,
        mirror_x: true,
        shift: [0.1, -0.05],
        align_start: false,
    };
    let (r, s) = align(&rec, &sim, &al).unwrap();
    for c in ["com_x", "com_y"] {
        assert!(ev(&r, &s, c) < 1e-12, "{c}: {}", ev(&r, &s, c));
    }
    // the force is not a position: it is not shifted
    assert_eq!(s.column("grf_y").unwrap()[0], 700.0);
    let (r, s) = align(
        &rec,
        &sim,
        &Alignment {
            align_start: true,
            ..al
        },
    )
    .unwrap();
    assert!(ev(&r, &s, "com_x") < 1e-12);
    // without the mirror the paths differ
    let (r, s) = align(
        &rec,
        &sim,
        &Alignment {
            mirror_x: false,
            ..al
        },
    )
    .unwrap();
    assert!(ev(&r, &s, "com_x") > 0.1);
}
