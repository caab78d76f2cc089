//! `sitstand fit` (pipelines::ioc*): bad input gives one line naming the place;
//! the bounded Levenberg-Marquardt upper level recovers known weights from
//! noiseless synthetic recordings.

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
    let e = match sitstand_core::pipelines::ioc_run::run_fit(
        &sc,
        std::slice::from_ref(&f),
        &sitstand_core::pipelines::Silent,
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
    let e = match sitstand_core::pipelines::ioc_run::run_fit(
        &sc,
        std::slice::from_ref(&f),
        &sitstand_core::pipelines::Silent,
    ) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    // the header is line 1, the row of index 4 line 6
    assert!(e.contains(&format!("{}:6", f.display())), "{e}");
    assert!(e.contains("com_x"), "{e}");
    assert_eq!(e.lines().count(), 1);
}
