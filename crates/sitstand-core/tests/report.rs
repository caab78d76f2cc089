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
    sitstand_core::output::write_outputs(dir, &sc, &r).unwrap();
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
    // the maximal assist's ZMP leaves the foot: a converged run with warnings
    assert_eq!(run["status"], "converged_with_warnings");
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
    sitstand_core::output::write_outputs(dir.path(), &sc, &r).unwrap();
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
    sitstand_core::output::write_report(out.path(), &views).unwrap();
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
    // no planar stick figure: the planar animation is hidden, the 3D view and the plots are there
    assert!(html.contains("<section style=\"display:none\">"));
    assert!(html.contains("<canvas id=\"stage3d\""));
    assert!(html.contains("id=\"plot-angles\"") && html.contains("id=\"plot-torques\""));
    assert!(!html.contains("http://") && !html.contains("https://"));
}

/// Self-contained and small: no external address, under 1 MB.
fn assert_self_contained(name: &str, html: &str) {
    assert!(
        html.len() < 1_000_000,
        "{name}: report is {} bytes",
        html.len()
    );
    for bad in ["http://", "https://", "src=\"", "@import", "url("] {
        assert!(!html.contains(bad), "{name}: report contains `{bad}`");
    }
}

#[test]
fn the_3d_frames_are_the_forward_kinematics_of_the_trajectory() {
    use sitstand_core::model::anthropometry::Sex;
    use sitstand_core::model::human3d::five_segment;
    use sitstand_core::spatial3d::{Data3, forward_kinematics, point_position};
    let dir = tempfile::tempdir().unwrap();
    run_into("standing3d_amputee.toml", dir.path());
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert_self_contained("standing3d_amputee", &html);
    let traj = Table::parse(
        &std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap(),
        "t",
    )
    .unwrap();
    let data = embedded(&html);
    let fr = data["runs"][0]["frames3d"].as_array().unwrap();
    assert_eq!(fr.len(), traj.rows.len());
    assert!(html.contains(&format!("data-frames3d=\"{}\"", fr.len())));
    // the scenario's subject: 77 kg, 1.77 m
    let chain = five_segment(77.0, 1.77, Sex::Male).unwrap();
    let mut d = Data3::<f64>::new(&chain.model);
    let col = |n: &str| traj.column_index(n).unwrap();
    let close = |a: &serde_json::Value, b: [f64; 3], what: &str| {
        for k in 0..3 {
            let x = a[k].as_f64().unwrap();
            assert!((x - b[k]).abs() < 1e-9, "{what}: {x} vs {}", b[k]);
        }
    };
    for (f, row) in fr.iter().zip(&traj.rows) {
        assert!((f["t"].as_f64().unwrap() - row[0]).abs() < 1e-12);
        let q: Vec<f64> = chain
            .coordinates
            .iter()
            .map(|c| row[col(&format!("q_{c}"))])
            .collect();
        forward_kinematics(&chain.model, &mut d, &q);
        let joints = f["joints"].as_array().unwrap();
        assert_eq!(joints.len(), 11);
        for (b, j) in joints.iter().enumerate() {
            close(j, point_position(&d, b, [0.0; 3]), "joint");
        }
        let la = point_position(&d, chain.left_shank, chain.left_ankle);
        close(&f["left_ankle"], la, "left ankle");
        // and they agree with the segment endpoints the pipeline wrote: right ankle,
        // knee and hip (seg0, seg1), left knee and ankle (seg4)
        let seg = |k: usize, e: &str| {
            [
                row[col(&format!("seg{k}_x{e}"))],
                row[col(&format!("seg{k}_y{e}"))],
                row[col(&format!("seg{k}_z{e}"))],
            ]
        };
        close(&joints[0], seg(0, "0"), "right ankle");
        close(&joints[3], seg(0, "1"), "right knee");
        close(&joints[4], seg(1, "1"), "right hip");
        close(&joints[10], seg(4, "0"), "left knee");
        close(&f["left_ankle"], seg(4, "1"), "left ankle, seg4");
        // the forces at the ankles are the table's
        close(
            &f["left_force"],
            [
                row[col("left_fx")],
                row[col("left_fy")],
                row[col("left_fz")],
            ],
            "left force",
        );
        close(
            &f["right_force"],
            [
                row[col("right_fx")],
                row[col("right_fy")],
                row[col("right_fz")],
            ],
            "right force",
        );
    }
    // eleven angle curves, eleven distinct colours
    let plots = data["plots"].as_array().unwrap();
    let angles = plots.iter().find(|p| p["id"] == "angles").unwrap();
    let series = angles["series"].as_array().unwrap();
    assert_eq!(series.len(), 11);
    let mut colours: Vec<&str> = series
        .iter()
        .map(|s| s["colour"].as_str().unwrap())
        .collect();
    colours.sort();
    colours.dedup();
    assert_eq!(colours.len(), 11, "{colours:?}");
    assert_eq!(angles["angle"], true);
    assert_eq!(angles["y_desc_deg"], "angle (°)");
    assert!(plots.iter().any(|p| p["id"] == "ankle_forces"));
    // every plot is an interactive canvas
    for p in plots {
        let id = p["id"].as_str().unwrap();
        assert!(html.contains(&format!("data-id=\"{id}\"")), "{id}");
    }
}

#[test]
fn plot_data_are_the_trajectory_in_si_units() {
    let dir = tempfile::tempdir().unwrap();
    run_into("ddp_maximal_assist_a.toml", dir.path());
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert_self_contained("ddp_maximal_assist_a", &html);
    let traj = Table::parse(
        &std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap(),
        "t",
    )
    .unwrap();
    let data = embedded(&html);
    let run = &data["runs"][0];
    let time = run["time"].as_array().unwrap();
    assert_eq!(time.len(), traj.rows.len());
    let angles = data["plots"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["id"] == "angles")
        .unwrap();
    let knee = angles["series"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["label"] == "q_knee")
        .unwrap();
    let c = traj.column_index("q_knee").unwrap();
    for (y, row) in knee["y"].as_array().unwrap().iter().zip(&traj.rows) {
        // radians, to five significant digits
        let (y, q) = (y.as_f64().unwrap(), row[c]);
        assert!((y - q).abs() <= 1e-4 * q.abs().max(1e-3), "{y} vs {q}");
    }
    // a ground-reaction arrow at the ZMP on the floor, with the table's force
    let f0 = &run["frames"][0];
    let (gx, gy) = (
        traj.column_index("grf_x").unwrap(),
        traj.column_index("grf_y").unwrap(),
    );
    assert!((f0["grf"][2].as_f64().unwrap() - traj.rows[0][gx]).abs() < 1e-9);
    assert!((f0["grf"][3].as_f64().unwrap() - traj.rows[0][gy]).abs() < 1e-9);
    // the static figure's legend sits right of the plotting area, off the curves, and
    // the angles are in degrees there
    let svg = std::fs::read_to_string(dir.path().join("plots/angles.svg")).unwrap();
    assert!(svg.contains("angle (°)"), "static angle plot in degrees");
}

#[test]
fn the_ensemble_verdict_counts_the_runs_that_fail_each_criterion() {
    let dir = tempfile::tempdir().unwrap();
    run_into("orthosis_sts1.toml", dir.path());
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert_self_contained("orthosis_sts1", &html);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let e = &summary["metrics"]["ensemble"];
    let runs = e["runs"].as_u64().unwrap();
    // every run is alive at t = 0 in ensemble.csv
    let ens = Table::parse(
        &std::fs::read_to_string(dir.path().join("ensemble.csv")).unwrap(),
        "e",
    )
    .unwrap();
    let rc = ens.column_index("runs").unwrap();
    assert_eq!(ens.rows[0][rc] as u64, runs);
    let v = RunView::load(dir.path()).unwrap();
    let verdict = sitstand_core::report::ensemble_verdict(&v).unwrap();
    assert!(verdict.len() >= 4);
    for key in ["not_near_final", "sit_back", "step", "qp_infeasible"] {
        let c = verdict.iter().find(|c| c.key == key).unwrap();
        let failed = e["failures"][key].as_u64().unwrap();
        assert_eq!(
            (c.failed, c.met, c.runs),
            (failed, runs - failed, runs),
            "{key}"
        );
        assert!(html.contains(&format!(
            "data-criterion=\"{key}\" data-met=\"{}\" data-failed=\"{failed}\"",
            runs - failed
        )));
    }
    let far = e["failures"]["not_near_final"].as_u64().unwrap();
    assert!(
        far > 0,
        "the shipped ensemble has runs that end far from the pose"
    );
    assert!(html.contains(&format!("{far} of {runs} runs end farther than")));
    assert!(html.contains("class=\"verdict amber\"") && html.contains("data-verdict=\"amber\""));
    // counts print as integers
    assert!(html.contains(&format!("<div class=\"v\">{runs}</div>")));
    assert!(!html.contains(&format!("{runs}.0000")));
}

#[test]
fn a_run_without_an_ensemble_has_no_verdict() {
    let dir = tempfile::tempdir().unwrap();
    run_into("pd_rise.toml", dir.path());
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert_self_contained("pd_rise", &html);
    let v = RunView::load(dir.path()).unwrap();
    assert!(sitstand_core::report::ensemble_verdict(&v).is_none());
    assert!(!html.contains("class=\"verdict"));
    // a summary without a subject or with garbage is no 3D run, and no panic
    let mut bad = v.clone();
    bad.summary["method"] = "3d".into();
    assert!(sitstand_core::report::frames3d(&bad).is_empty());
    bad.summary["metrics"]["ensemble"] = serde_json::json!({"runs": 3, "failures": {"step": "x"}});
    assert!(
        sitstand_core::report::ensemble_verdict(&bad)
            .unwrap()
            .is_empty()
    );
    assert!(sitstand_core::report::html(&[bad]).is_ok());
}
