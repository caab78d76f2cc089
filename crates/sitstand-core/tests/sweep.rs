//! Cohort sweeps (docs/sweep.md): a case is the scenario one would write by hand,
//! torque limits land where the cohort and the impairments say, the bytes do not
//! depend on the thread count, a resumed sweep does not redo finished cases, and
//! the shipped elderly cohort of seed 003 runs.

use sitstand_core::io::cohort;
use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::Silent;
use sitstand_core::pipelines;
use sitstand_core::studies::sweep::{self, Plan, Variants};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A cheap template: seed 003's unassisted rise, three joints, 150 knots.
const TEMPLATE: &str = "method = \"ddp\"\n\n[subject]\nmass = 74.0\nheight = 1.72\nsex = \"male\"\nsegments = \"three_link_foot\"\n\n[task]\nhorizon = 1.5\nweights = \"unassisted_elderly\"\n\n[ddp]\ndt = 0.01\nq0 = [2.0071286397934789, -2.0071286397934789, 2.0943951023931953]\n";

const COHORT: &str = "# test cohort\nid,mass,height,sex,knee_torque_limit\nA,60,1.60,female,\nB,75,1.75,male,\nD,55,1.55,female,100\n";

const VARIANTS: &str = "[[variant]]\nid = \"elderly\"\n\n[[variant]]\nid = \"healthy\"\n[variant.set.task]\nweights = \"healthy\"\n";

/// The three files in `dir`, and the plan of a sweep into `dir/out`.
fn setup(dir: &Path, template: &str, cohort_text: &str, variants: &str) -> (Plan, PathBuf) {
    std::fs::write(dir.join("t.toml"), template).unwrap();
    std::fs::write(dir.join("c.csv"), cohort_text).unwrap();
    std::fs::write(dir.join("v.toml"), variants).unwrap();
    let out = dir.join("out");
    let c = cohort::read(&dir.join("c.csv")).unwrap();
    let v = Variants::load(&dir.join("v.toml")).unwrap();
    (sweep::plan(&dir.join("t.toml"), &c, &v, &out).unwrap(), out)
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_case_is_the_scenario_written_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, out) = setup(dir.path(), TEMPLATE, COHORT, VARIANTS);
    let ids: Vec<&str> = plan.cases.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "A.none.elderly",
            "A.none.healthy",
            "B.none.elderly",
            "B.none.healthy",
            "D.none.elderly",
            "D.none.healthy"
        ]
    );
    // B with the healthy weights, written by hand from the template
    let by_hand = TEMPLATE
        .replace("mass = 74.0", "mass = 75.0")
        .replace("height = 1.72", "height = 1.75")
        .replace("\"unassisted_elderly\"", "\"healthy\"");
    let case = &plan.cases[3];
    let direct = pipelines::run(&Scenario::parse(&by_hand, Path::new("b.toml")).unwrap()).unwrap();
    let o = sweep::run_case(case, &out).unwrap();
    assert!(o.ran);
    let from_sweep = read(&out.join("cases/B.none.healthy/summary.json"));
    let mut direct_json = serde_json::to_value(&direct.summary).unwrap();
    direct_json["scenario"] = "B.none.healthy".into();
    assert_eq!(
        serde_json::from_str::<serde_json::Value>(&from_sweep).unwrap(),
        direct_json
    );
    assert_eq!(o.row.objective, direct.summary.objective);
    assert_eq!(o.row.status, "converged");
    // the row's peaks are the trajectory's, and agree with the DDP's own metrics
    let m = &direct.summary.metrics["human_torques"];
    for (j, name) in o.row.joints.iter().enumerate() {
        let want = m[name]["peak_abs_Nm"].as_f64().unwrap();
        let got = o.row.peak_abs_tau_nm[j].unwrap();
        assert!(
            (got - want).abs() <= 1e-9 * want.max(1.0),
            "{name}: {got} vs {want}"
        );
    }
    assert_eq!(o.row.design, "task.weights=\"healthy\"");
    // the case folder holds what `sitstand report` needs, and no report of its own
    for f in [
        "scenario.toml",
        "summary.json",
        "trajectory.csv",
        "model.json",
        "gains.csv",
        "case.json",
    ] {
        assert!(out.join("cases/B.none.healthy").join(f).exists(), "{f}");
    }
    assert!(!out.join("cases/B.none.healthy/report.html").exists());
}

#[test]
fn torque_limits_come_from_the_cohort_and_scale_with_mass() {
    let dir = tempfile::tempdir().unwrap();
    let variants = format!(
        "{VARIANTS}\n[[impairment]]\nid = \"weak\"\ntorque_limits_per_kg = {{ hip = 1.0, knee = 2.0 }}\n"
    );
    let (plan, out) = setup(dir.path(), TEMPLATE, COHORT, &variants);
    let limits = |id: &str| {
        let c = plan.cases.iter().find(|c| c.id == id).unwrap();
        Scenario::parse(&c.scenario, Path::new("x.toml"))
            .unwrap()
            .ddp()
            .unwrap()
            .torque_limits
            .clone()
            .unwrap()
    };
    // per kg × mass where the cohort says nothing, the cohort's own value where it does
    assert_eq!(limits("A.weak.elderly"), [1e9, 120.0, 60.0]);
    assert_eq!(limits("D.weak.healthy"), [1e9, 100.0, 55.0]);
    // the limit holds in the motion: D's knee at 100 N·m at most
    let c = plan
        .cases
        .iter()
        .find(|c| c.id == "D.weak.elderly")
        .unwrap();
    let o = sweep::run_case(c, &out).unwrap();
    assert!(o.row.status.starts_with("converged"), "{:?}", o.row);
    let knee = o.row.peak_abs_tau_nm[1].unwrap();
    let hip = o.row.peak_abs_tau_nm[2].unwrap();
    assert!(knee <= 100.0 + 1e-6 && hip <= 55.0 + 1e-6, "{knee} {hip}");
    // and binds: without the cohort's limit D's knee needs more
    assert!(knee > 99.0, "{knee}");
}

fn files_of(out: &Path) -> Vec<(String, String)> {
    let mut v = vec![];
    for f in ["cohort.csv", "cohort.json", "report.html"] {
        v.push((f.to_string(), read(&out.join(f))));
    }
    let mut cases: Vec<PathBuf> = std::fs::read_dir(out.join("cases"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    cases.sort();
    for c in cases {
        for f in [
            "scenario.toml",
            "summary.json",
            "trajectory.csv",
            "gains.csv",
            "case.json",
        ] {
            if c.join(f).exists() {
                v.push((format!("{}/{f}", c.display()), read(&c.join(f))));
            }
        }
    }
    v
}

#[test]
fn same_bytes_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, out) = setup(dir.path(), TEMPLATE, COHORT, VARIANTS);
    let run_in = |threads: usize, out: &Path| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| sweep::sweep(&plan, out, &Silent).unwrap())
    };
    let two = out.with_file_name("two");
    let a = run_in(1, &out);
    let b = run_in(2, &two);
    assert_eq!((a.ran, b.ran), (6, 6));
    let fa = files_of(&out);
    let fb = files_of(&two);
    assert_eq!(fa.len(), fb.len());
    for ((na, ta), (_, tb)) in fa.iter().zip(&fb) {
        assert!(ta == tb, "{na} differs between 1 and 2 threads");
    }
    let t: serde_json::Value = serde_json::from_str(&read(&two.join("timing.json"))).unwrap();
    assert_eq!(t["engine"], "rayon, 2 threads");
    assert_eq!(t["cases_run"], 6);
    // the cohort table: a header and a row per case, in the plan's order
    let csv = read(&out.join("cohort.csv"));
    assert!(csv.starts_with("id,subject,impairment,variant,mass,height,sex,status,objective,iterations,duration_s,peak_abs_tau_ankle_Nm,peak_abs_tau_knee_Nm,peak_abs_tau_hip_Nm,peak_assist_force_N,peak_ankle_dorsiflexion_deg,peak_knee_flexion_deg,peak_hip_flexion_deg,seat_off_s,balance_margin_m,failed_checks,design\n"), "{csv}");
    assert_eq!(csv.lines().count(), 7);
    assert!(
        csv.lines()
            .nth(1)
            .unwrap()
            .starts_with("A.none.elderly,A,none,elderly,60,1.6,female,")
    );
    let html = read(&out.join("report.html"));
    assert!(html.contains("<svg") && html.contains("peak |τ| knee") && html.contains("(×"));
}

#[test]
fn a_resumed_sweep_skips_finished_cases_and_reruns_changed_ones() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, out) = setup(dir.path(), TEMPLATE, COHORT, VARIANTS);
    let first = sweep::sweep(&plan, &out, &Silent).unwrap();
    assert_eq!((first.ran, first.skipped), (6, 0));
    let csv = read(&out.join("cohort.csv"));
    let mtime = |id: &str| {
        std::fs::metadata(out.join("cases").join(id).join("case.json"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before: Vec<_> = plan.cases.iter().map(|c| mtime(&c.id)).collect();
    // what a kill leaves: a case's temporary folder, and a folder without its marker
    let partial = out.join("cases/.A.none.elderly.partial-99999");
    std::fs::create_dir_all(&partial).unwrap();
    std::fs::write(partial.join("summary.json"), "{").unwrap();
    std::fs::remove_file(out.join("cases/B.none.elderly/case.json")).unwrap();
    let again = sweep::sweep(&plan, &out, &Silent).unwrap();
    assert_eq!((again.ran, again.skipped), (1, 5));
    assert!(!partial.exists());
    for (c, t) in plan.cases.iter().zip(&before) {
        if c.id != "B.none.elderly" {
            assert_eq!(mtime(&c.id), *t, "{} was run again", c.id);
        }
    }
    assert_eq!(read(&out.join("cohort.csv")), csv);
    let t: serde_json::Value = serde_json::from_str(&read(&out.join("timing.json"))).unwrap();
    assert_eq!(
        (t["cases_run"].as_u64(), t["cases_skipped"].as_u64()),
        (Some(1), Some(5))
    );
    // an edited template is a new case: only the cases it changes run again
    let edited = VARIANTS.replace(
        "weights = \"healthy\"",
        "weights = \"healthy\"\n[variant.set.ddp]\nspeed_limit = 5.0",
    );
    let (plan2, _) = setup(dir.path(), TEMPLATE, COHORT, &edited);
    let third = sweep::sweep(&plan2, &out, &Silent).unwrap();
    assert_eq!((third.ran, third.skipped), (3, 3));
    assert!(read(&out.join("cases/A.none.healthy/scenario.toml")).contains("speed_limit = 5.0"));
}

#[test]
fn bad_sweeps_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let try_plan = |template: &str, cohort_text: &str, variants: &str| {
        std::fs::write(d.join("t.toml"), template).unwrap();
        std::fs::write(d.join("c.csv"), cohort_text).unwrap();
        std::fs::write(d.join("v.toml"), variants).unwrap();
        let c = cohort::read(&d.join("c.csv"))?;
        let v = Variants::load(&d.join("v.toml"))?;
        sweep::plan(&d.join("t.toml"), &c, &v, &d.join("out")).map(|_| ())
    };
    let err = |t: &str, c: &str, v: &str| {
        let e = try_plan(t, c, v).unwrap_err().to_string();
        e.replace(&format!("{}/", d.display()), "")
    };
    // a bad override: the case's scenario is written, its error on its line
    let e = err(
        TEMPLATE,
        COHORT,
        &VARIANTS.replace("weights = \"healthy\"", "weights = \"athlete\""),
    );
    assert!(
        e.starts_with("out/cases/A.none.healthy/scenario.toml:"),
        "{e}"
    );
    assert!(
        e.contains(": task.weights: unknown preset `athlete`"),
        "{e}"
    );
    let line: usize = e.split(':').nth(1).unwrap().parse().unwrap();
    let text = read(&d.join("out/cases/A.none.healthy/scenario.toml"));
    assert!(
        text.lines()
            .nth(line - 1)
            .unwrap()
            .starts_with("weights = \"athlete\""),
        "{e}"
    );
    let e = err(
        TEMPLATE,
        COHORT,
        "[[variant]]\nid = \"x\"\nunset = [\"ddp.assist\"]\n",
    );
    assert_eq!(e, "v.toml:1: unset: `ddp.assist` is not in the template");
    let e = err(
        TEMPLATE,
        &COHORT.replace("knee_torque", "elbow_torque"),
        VARIANTS,
    );
    assert_eq!(
        e,
        "c.csv:5: elbow_torque_limit: the model has no joint `elbow` (joints: ankle, knee, hip)"
    );
    let e = err(TEMPLATE, COHORT, "[[variant]]\nid = \"x\"\ncolour = 1\n");
    assert!(
        e.starts_with("v.toml:3: colour: unknown field `colour`"),
        "{e}"
    );
    let e = err(TEMPLATE, COHORT, "[[variant]]\nid = \"a.b\"\n");
    assert!(
        e.starts_with("v.toml:1: variant.id: `a.b` is not an id"),
        "{e}"
    );
    let preset =
        "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\n[ddp]\nq0 = [2.0, -2.0, 2.1]\n";
    let e = err(preset, COHORT, VARIANTS);
    assert!(
        e.starts_with("t.toml:3: subject.preset: a sweep's template builds"),
        "{e}"
    );
    let e = err(
        TEMPLATE,
        COHORT,
        "[[impairment]]\nid = \"w\"\ntorque_limits_per_kg = { knee = -1 }\n",
    );
    assert!(
        e.starts_with("v.toml:1: impairment.torque_limits_per_kg.knee: -1 is not"),
        "{e}"
    );
    // a subject the template's body cannot be built for is the cohort's error... at
    // its case's line: mass out of range is refused by the cohort reader first
    let e = err(TEMPLATE, &COHORT.replace("A,60,", "A,6,"), VARIANTS);
    assert_eq!(e, "c.csv:3: mass: 6 is not between 15 and 300 kg");
}

/// The shipped sweep: Table 4's nine elderly subjects with a moderate general
/// weakness, with the robot's moderate assist and without.
#[test]
fn the_elderly_cohort_of_seed_003_sweeps() {
    let r = root();
    let c = cohort::read(&r.join("examples/cohorts/geravand2016_elderly.csv")).unwrap();
    assert_eq!(c.subjects.len(), 9);
    // Table 4: 5 male and 4 female (Section 3.1.2), masses and statures as printed
    let women = c
        .subjects
        .iter()
        .filter(|s| s.sex == sitstand_core::model::anthropometry::Sex::Female)
        .count();
    assert_eq!(women, 4);
    let masses: Vec<f64> = c.subjects.iter().map(|s| s.mass).collect();
    assert_eq!(
        masses,
        [64.0, 60.0, 69.0, 89.0, 56.0, 70.0, 74.0, 85.0, 61.0]
    );
    let v = Variants::load(&r.join("examples/cohorts/geravand2016_elderly_variants.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("elderly");
    let plan = sweep::plan(&r.join("examples/sweep_elderly.toml"), &c, &v, &out).unwrap();
    assert_eq!(plan.cases.len(), 18);
    let done = sweep::sweep(&plan, &out, &Silent).unwrap();
    let robot: Vec<_> = done.rows.iter().filter(|r| r.variant == "robot").collect();
    assert_eq!(robot.len(), 9);
    // the weakness holds in every answered motion: |τ| ≤ 55/74 N·m/kg × mass
    for row in done.rows.iter().filter(|r| sweep::answered(r)) {
        let limit = 55.0 / 74.0 * row.mass;
        for j in 0..3 {
            let p = row.peak_abs_tau_nm[j].unwrap();
            assert!(
                p <= limit * (1.0 + 1e-6),
                "{}: {} {p} > {limit}",
                row.id,
                row.joints[j]
            );
        }
    }
    // the robot lets most of them rise; unassisted, the weakness leaves no answer
    let answered = robot.iter().filter(|r| sweep::answered(r)).count();
    assert!(answered >= 5, "{answered} of 9 assisted subjects answered");
    assert!(
        done.rows
            .iter()
            .filter(|r| r.variant == "unassisted")
            .all(|r| !sweep::answered(r))
    );
    // the case of the template's own subject (S7, 74 kg: the seed's 55 N·m) is the
    // template run alone
    let direct =
        pipelines::run(&Scenario::load(&r.join("examples/sweep_elderly.toml")).unwrap()).unwrap();
    let s7 = done
        .rows
        .iter()
        .find(|r| r.id == "S7.moderate.robot")
        .unwrap();
    assert_eq!(s7.objective, direct.summary.objective);
    // the assistance peak read from the trajectory is the DDP's own metric
    let m = direct.summary.metrics["peak_assist_force_N"]
        .as_f64()
        .unwrap();
    assert!(
        (s7.peak_assist_force_n.unwrap() - m).abs() <= 1e-9 * m,
        "{:?} vs {m}",
        s7.peak_assist_force_n
    );
    assert_eq!(read(&out.join("cohort.csv")).lines().count(), 19);
}
