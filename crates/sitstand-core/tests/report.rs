//! The report and the OpenSim files hold the run's data, and nothing external.

use sitstand_core::io::csv::Table;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::pipelines;
use sitstand_core::report::RunView;
use std::path::Path;

fn run_into(name: &str, dir: &Path) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    let sc = Scenario::load(&p).unwrap();
    let r = pipelines::run(&sc).unwrap();
    pipelines::write_outputs(dir, &sc, &r).unwrap();
    sc
}

/// The JSON embedded in the report.
fn embedded(html: &str) -> serde_json::Value {
    let start = html
        .find("<script id=\"report-data\" type=\"application/json\">")
        .unwrap();
    let rest = &html[start..];
    let open = rest.find('>').unwrap() + 1;
    let end = rest.find("</script>").unwrap();
    serde_json::from_str(&rest[open..end].replace("<\\/", "</")).unwrap()
}

#[test]
fn report_holds_the_run_and_nothing_external() {
    let dir = tempfile::tempdir().unwrap();
    run_into("ddp_maximal_assist_a.toml", dir.path());
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    let traj = Table::parse(
        &std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap(),
        "t",
    )
    .unwrap();
    let data = embedded(&html);
    let run = &data["runs"][0];
    assert_eq!(run["status"], "converged");
    assert_eq!(run["frames"].as_array().unwrap().len(), traj.rows.len());
    assert!(html.contains("data-status=\"ok\""));
    // the frames are the trajectory: the first frame's CoM is the table's
    let f0 = &run["frames"][0];
    let cx = traj.columns.iter().position(|c| c == "com_x").unwrap();
    assert!((f0["com"][0].as_f64().unwrap() - traj.rows[0][cx]).abs() < 1e-9);
    assert!(f0["force"].is_array(), "the assistive force is drawn");
    // every signal family has its plot, inline and as a file
    for id in [
        "angles",
        "velocities",
        "torques",
        "device",
        "ground",
        "com_path",
        "zmp",
    ] {
        assert!(html.contains(&format!("id=\"plot-{id}\"")), "{id}");
        let svg =
            std::fs::read_to_string(dir.path().join("plots").join(format!("{id}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("</svg>"));
    }
    for name in ["tau_ankle", "assist_fy", "time (s)", "torque (N·m)"] {
        assert!(html.contains(name), "{name}");
    }
    // self-contained: no external address of any kind
    for bad in ["http://", "https://", "src=\"", "@import", "url("] {
        assert!(!html.contains(bad), "report contains `{bad}`");
    }
}

#[test]
fn a_failed_run_gets_a_banner() {
    let dir = tempfile::tempdir().unwrap();
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ddp_healthy.toml");
    // three DDP iterations cannot converge
    let src = std::fs::read_to_string(&p).unwrap().replace(
        "joint_limits = \"anatomical\"",
        "joint_limits = \"anatomical\"\nmax_iterations = 3",
    );
    let sc = Scenario::parse(&src, &p).unwrap();
    let r = pipelines::run(&sc).unwrap();
    assert!(!r.summary.status.is_success());
    pipelines::write_outputs(dir.path(), &sc, &r).unwrap();
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(html.contains("class=\"banner fail\"") && html.contains("did not succeed"));
    assert!(html.contains("data-status=\"failed\""));
    assert!(
        !dir.path().join("motion.mot").exists(),
        "no motion file for a failed run"
    );
    // and the folder reads back with its failed trajectory
    let v = RunView::load(dir.path()).unwrap();
    assert!(v.failed && !v.succeeded());
}

/// An OpenSim storage file, read by the rules of the format: header lines up to
/// `endheader`, then the column labels, then rows of exactly as many numbers.
type Storage = (Vec<(String, String)>, Vec<String>, Vec<Vec<f64>>);

fn read_storage(text: &str) -> Storage {
    let mut lines = text.lines();
    let mut header = vec![];
    for line in lines.by_ref() {
        if line.trim() == "endheader" {
            break;
        }
        if let Some((k, v)) = line.split_once('=') {
            header.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    let labels: Vec<String> = lines
        .next()
        .unwrap()
        .split('\t')
        .map(String::from)
        .collect();
    let rows: Vec<Vec<f64>> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let r: Vec<f64> = l.split('\t').map(|x| x.trim().parse().unwrap()).collect();
            assert_eq!(r.len(), labels.len(), "row length");
            r
        })
        .collect();
    (header, labels, rows)
}

#[test]
fn opensim_files_read_back() {
    let dir = tempfile::tempdir().unwrap();
    run_into("orthosis_sts1.toml", dir.path());
    let traj = Table::parse(
        &std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap(),
        "t",
    )
    .unwrap();
    let (header, labels, rows) =
        read_storage(&std::fs::read_to_string(dir.path().join("motion.mot")).unwrap());
    let get = |k: &str| {
        header
            .iter()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.clone())
            .unwrap()
    };
    assert_eq!(get("inDegrees"), "yes");
    assert_eq!(get("nRows").parse::<usize>().unwrap(), rows.len());
    assert_eq!(get("nColumns").parse::<usize>().unwrap(), labels.len());
    // OpenSim's coordinates: the ankle 0 with the shank upright, the others as sitstand's
    assert_eq!(
        labels,
        ["time", "ankle_angle_r", "knee_angle_r", "hip_flexion_r"]
    );
    assert_eq!(rows.len(), traj.rows.len());
    for (j, (joint, offset)) in [
        ("ankle", -std::f64::consts::FRAC_PI_2),
        ("knee", 0.0),
        ("hip", 0.0),
    ]
    .iter()
    .enumerate()
    {
        let c = traj
            .columns
            .iter()
            .position(|x| *x == format!("q_{joint}"))
            .unwrap();
        for (r, t) in rows.iter().zip(&traj.rows) {
            assert!((r[0] - t[0]).abs() < 1e-9);
            assert!((r[j + 1].to_radians() - (t[c] + offset)).abs() < 1e-9 * (1.0 + t[c].abs()));
        }
    }
    // read back through the storage reader: sitstand's names and radians again
    let back = sitstand_core::io::csv::read_motion(&dir.path().join("motion.mot")).unwrap();
    assert_eq!(back.columns, ["time", "q_ankle", "q_knee", "q_hip"]);
    for (b, t) in back.rows.iter().zip(&traj.rows) {
        for (k, joint) in ["ankle", "knee", "hip"].iter().enumerate() {
            let c = traj.column_index(&format!("q_{joint}")).unwrap();
            assert!((b[k + 1] - t[c]).abs() < 1e-9, "{joint}");
        }
    }
    let osim = std::fs::read_to_string(dir.path().join("model.osim")).unwrap();
    for name in [
        "ankle_angle_r",
        "knee_angle_r",
        "hip_flexion_r",
        "<Body name=\"tibia\">",
    ] {
        assert!(osim.contains(name), "model.osim lacks {name}");
    }
    let (header, labels, rows) =
        read_storage(&std::fs::read_to_string(dir.path().join("forces.sto")).unwrap());
    assert!(header.iter().any(|(k, v)| k == "inDegrees" && v == "no"));
    assert!(
        labels.contains(&"hip_flexion_r_moment".to_string()) && labels.contains(&"f_y".to_string())
    );
    assert_eq!(rows.len(), traj.rows.len());
}

#[test]
fn several_runs_overlay_in_one_report() {
    let (a, b, out) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    run_into("ddp_healthy.toml", a.path());
    run_into("ddp_elderly.toml", b.path());
    let views = vec![
        RunView::load(a.path()).unwrap(),
        RunView::load(b.path()).unwrap(),
    ];
    pipelines::write_report(out.path(), &views).unwrap();
    let html = std::fs::read_to_string(out.path().join("report.html")).unwrap();
    let data = embedded(&html);
    assert_eq!(data["runs"].as_array().unwrap().len(), 2);
    assert!(html.contains("ddp_healthy vs ddp_elderly"));
    assert!(
        html.contains("ddp_elderly: q_knee"),
        "overlaid series carry the run's name"
    );
}

#[test]
fn a_3d_run_gets_front_side_and_top_views() {
    let dir = tempfile::tempdir().unwrap();
    run_into("standing3d_intact.toml", dir.path());
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(html.contains("<h2>3D views</h2>"));
    for view in ["front (z–y)", "side (x–y)", "top (x–z)"] {
        assert!(html.contains(view), "{view}");
    }
    assert_eq!(html.matches("class=\"views3d\"").count(), 3);
    // six snapshots of five segments in each view
    assert!(html.matches("stroke-linecap=\"round\"/>").count() >= 3 * 6 * 5);
    // no planar stick figure: the animation section is hidden, the plots are there
    assert!(html.contains("<section style=\"display:none\">"));
    assert!(html.contains("id=\"plot-angles\"") && html.contains("id=\"plot-torques\""));
    assert!(!html.contains("http://") && !html.contains("https://"));
}
