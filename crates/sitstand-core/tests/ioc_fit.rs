//! `sitstand fit` (sitstand_core::studies::ioc*): bad input gives one line naming the place;
//! the synthetic check of examples/ioc_synthetic.toml meets the bar.

use sitstand_core::io::scenario::Scenario;
use std::path::{Path, PathBuf};

fn example_src() -> (String, PathBuf) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ioc_synthetic.toml");
    (std::fs::read_to_string(&path).unwrap(), path)
}

fn parse_err(src: &str) -> String {
    let path = Path::new("bad.toml");
    match Scenario::parse(src, path) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

fn line_of(src: &str, needle: &str) -> usize {
    src.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn an_unknown_weight_name_is_an_error_on_its_line() {
    let (src, _) = example_src();
    let bad = src.replace("identify = [\"smoothness\",", "identify = [\"smoothnes\",");
    let e = parse_err(&bad);
    let line = line_of(&bad, "identify = [");
    assert!(
        e.contains(&format!("bad.toml:{line}: fit.identify[0]")) && e.contains("smoothnes"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn a_box_with_lower_above_upper_is_an_error_on_its_line() {
    let (src, _) = example_src();
    let bad = src.replace(
        "[fit.synthetic]",
        "[fit.bounds]\nsmoothness = [50.0, 5.0]\n\n[fit.synthetic]",
    );
    let e = parse_err(&bad);
    let line = line_of(&bad, "smoothness = [50.0");
    assert!(
        e.contains(&format!("bad.toml:{line}: fit.bounds.smoothness")) && e.contains("lower"),
        "{e}"
    );
}

#[test]
fn the_reference_weight_cannot_be_identified() {
    let (src, _) = example_src();
    let bad = src.replace(
        "reference = \"torque_change\"",
        "reference = \"smoothness\"",
    );
    let e = parse_err(&bad);
    assert!(e.contains("fit.reference") && e.contains("scale"), "{e}");
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn recording(rows: usize, dt: f64, nan_at: Option<usize>) -> String {
    let mut s = String::from("time,com_x,com_y,q_ankle,q_knee,q_hip\n");
    for i in 0..rows {
        let x = if Some(i) == nan_at {
            "NaN".to_string()
        } else {
            format!("{}", 0.1 - 0.001 * i as f64)
        };
        s += &format!("{},{x},0.6,1.5,-1.5,1.4\n", i as f64 * dt);
    }
    s
}

#[test]
fn a_recording_shorter_than_the_horizon_is_an_error_naming_its_last_line() {
    let (src, path) = example_src();
    let sc = Scenario::parse(&src, &path).unwrap();
    let dir = std::env::temp_dir().join("sitstand_ioc_short");
    // 1.0 s of recording against the 1.4 s horizon
    let f = write(&dir, "short.csv", &recording(11, 0.1, None));
    let e = match sitstand_core::studies::ioc_run::run_fit(
        &sc,
        std::slice::from_ref(&f),
        &sitstand_core::outcome::Silent,
    ) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains(&format!("{}:12: time", f.display())) && e.contains("shorter than the horizon"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1);
}

#[test]
fn a_nan_in_a_recording_is_an_error_naming_its_line_and_column() {
    let (src, path) = example_src();
    let sc = Scenario::parse(&src, &path).unwrap();
    let dir = std::env::temp_dir().join("sitstand_ioc_nan");
    let f = write(&dir, "nan.csv", &recording(20, 0.1, Some(4)));
    let e = match sitstand_core::studies::ioc_run::run_fit(
        &sc,
        std::slice::from_ref(&f),
        &sitstand_core::outcome::Silent,
    ) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    // the header is line 1, the row of index 4 line 6
    assert!(e.contains(&format!("{}:6", f.display())), "{e}");
    assert!(e.contains("com_x"), "{e}");
    assert_eq!(e.lines().count(), 1);
}

/// The synthetic bar on `examples/ioc_synthetic.toml` as shipped:
/// three weight sets, each fitted from a noise-free recording and from one
/// with 5 mm CoM and 1° angle noise; every identifiable weight within 5 %
/// without noise and 15 % with. Identifiability is decided from the stated
/// noise at the truth (predicted standard error of ln w below 0.05), not from
/// the errors; at least one weight must count with noise, or the noisy bar
/// would hold vacuously.
#[test]
fn the_synthetic_check_recovers_the_identifiable_weights_of_every_set() {
    use sitstand_core::studies::ioc_run::{
        BAR_NOISE_FREE, BAR_NOISY, IDENTIFIABLE_SE, run_synthetic,
    };
    let (_, path) = example_src();
    let sc = Scenario::load(&path).unwrap();
    let t = std::time::Instant::now();
    let run = run_synthetic(&sc, &sitstand_core::outcome::Silent).unwrap();
    println!("synthetic check: {:.1} s", t.elapsed().as_secs_f64());
    let m = &run.summary.metrics;
    let sets = m["synthetic_sets"].as_array().unwrap();
    assert!(sets.len() >= 3, "several distinct weight sets");
    let mut counted_noisy = 0;
    for (i, s) in sets.iter().enumerate() {
        println!("set {i}: {s}");
        let truth = s["weights_true"].as_object().unwrap();
        for (name, v) in truth {
            let v = v.as_f64().unwrap();
            let se = s["predicted_std_error_log"][name].as_f64().unwrap();
            let free = s["relative_error_noise_free"][name].as_f64().unwrap();
            let noisy = s["relative_error_noisy"][name].as_f64().unwrap();
            let fitted = s["fitted_noise_free"][name].as_f64().unwrap();
            // the errors are recomputed here from the fitted values
            assert!(((fitted - v).abs() / v - free).abs() < 1e-12);
            if s["identifiable_noise_free"][name].as_bool().unwrap() {
                assert!(
                    free <= BAR_NOISE_FREE,
                    "set {i} {name}: {free:.3} without noise"
                );
            }
            if se < IDENTIFIABLE_SE {
                counted_noisy += 1;
                assert!(s["identifiable_noisy"][name].as_bool().unwrap());
                assert!(noisy <= BAR_NOISY, "set {i} {name}: {noisy:.3} with noise");
            }
        }
        // without noise every weight the data determine at all is identifiable
        assert!(
            truth
                .keys()
                .all(|n| s["identifiable_noise_free"][n].as_bool().unwrap()),
            "set {i}"
        );
    }
    assert!(
        counted_noisy >= 1,
        "no weight identifiable with the stated noise"
    );
    let worst = m["max_relative_error"].as_f64().unwrap();
    let worst_noisy = m["max_relative_error_noisy"].as_f64().unwrap();
    assert!(
        worst <= BAR_NOISE_FREE && worst_noisy <= BAR_NOISY,
        "{worst} {worst_noisy}"
    );
    assert!(
        run.summary.checks.iter().all(|c| c.passed),
        "{:?}",
        run.summary.checks
    );
    assert!(m.contains_key("weights_true") && m.contains_key("weights_fitted"));
}
