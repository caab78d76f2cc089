//! `[subject.limits]` (issue 27): limits stated once in clinical words, read by
//! each model in its own coordinates. The maps are checked against what a
//! goniometer would read off the posed model (joint centres from the forward
//! kinematics), not against the map's own formulas; every bad entry is an error
//! naming its field and line.

use proptest::prelude::*;
use sitstand_core::dynamics::spatial3d::{self, Data3};
use sitstand_core::dynamics::{Data, forward_kinematics, point_position};
use sitstand_core::io::scenario::Scenario;
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human::{self, SegmentSet};
use sitstand_core::model::human3d::{self, COORDINATES};
use sitstand_core::model::limits::{
    JOINTS, JointLimit, Limits, Side, anatomical_range_deg, clinical_angle_3d,
};
use sitstand_core::model::ranges::{ClinicalAngle, anatomical_range};
use sitstand_core::model::{Model, presets};
use std::f64::consts::PI;
use std::path::Path;

const DEG: f64 = PI / 180.0;

/// A small ddp scenario on `subject` (a `[subject]` body), with `limits` as the
/// `[subject.limits]` table's lines.
fn ddp_scenario(subject: &str, limits: &str) -> String {
    format!(
        "method = \"ddp\"\n[subject]\n{subject}\n[subject.limits]\n{limits}\n[ddp]\nq0 = [1.6, -1.6, 1.5]\n"
    )
}

const S1: &str = "preset = \"geravand2016_s1\"";
const FOOT: &str = "mass = 70.0\nheight = 1.75\nsex = \"male\"\nsegments = \"three_link_foot\"";

fn parse(src: &str) -> Result<Scenario, String> {
    Scenario::parse(src, Path::new("e.toml")).map_err(|e| e.to_string())
}

fn limits_of(limits: &str) -> Limits {
    parse(&ddp_scenario(FOOT, limits)).unwrap().limits
}

/// The limits of a `3d` scenario (each leg its own: one side's torque alone is
/// fine there).
fn limits_of_3d(limits: &str) -> Limits {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/standing3d_intact.toml");
    let src = std::fs::read_to_string(root).unwrap();
    parse(&format!("{src}\n[subject.limits]\n{limits}\n"))
        .unwrap()
        .limits
}

fn model(set: SegmentSet) -> Model {
    human::build(70.0, 1.75, Sex::Male, set).unwrap().model
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

/// Signed angle (rad) from `u` to `v` in the sagittal plane (x, y),
/// counter-clockwise about z.
fn turn(u: [f64; 2], v: [f64; 2]) -> f64 {
    (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
}

fn dir(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [b[0] - a[0], b[1] - a[1]]
}

/// What a goniometer reads (degrees) from joint centres in the sagittal plane,
/// the person facing −x: ankle dorsiflexion is the shank's tilt forward from
/// the vertical (the foot flat); hip and shoulder flexion the thigh's or arm's
/// swing forward from the trunk's line downward; knee flexion the shank's swing
/// back from the thigh's line, elbow flexion the forearm's swing forward and up
/// from the upper arm's line.
fn goniometer(joint: &str, p: &Points) -> f64 {
    let down = |u: [f64; 2]| [-u[0], -u[1]];
    let thigh = dir(p.hip, p.knee);
    let r = match joint {
        "ankle" => turn([0.0, 1.0], dir(p.ankle, p.knee)),
        "knee" => turn(thigh, dir(p.knee, p.ankle)),
        "hip" => -turn(down(p.trunk), thigh),
        "shoulder" => -turn(down(p.trunk), dir(p.shoulder, p.elbow)),
        "elbow" => -turn(dir(p.shoulder, p.elbow), dir(p.elbow, p.hand)),
        _ => unreachable!(),
    };
    r / DEG
}

/// Joint centres and the trunk's direction (hip to shoulders) of a posed model.
#[derive(Default)]
struct Points {
    ankle: [f64; 2],
    knee: [f64; 2],
    hip: [f64; 2],
    trunk: [f64; 2],
    shoulder: [f64; 2],
    elbow: [f64; 2],
    hand: [f64; 2],
}

fn planar_points(m: &Model, q: &[f64]) -> Points {
    let mut d = Data::<f64>::new(m);
    forward_kinematics(m, &mut d, q);
    let at = |body: &str, x: f64| -> [f64; 2] {
        m.body(body).map_or([0.0; 2], |b| {
            point_position(&d, b, [x * m.bodies[b].length, 0.0])
        })
    };
    let hip = at("trunk", 0.0);
    let along = at("trunk", 1.0);
    Points {
        ankle: at("shank", 0.0),
        knee: at("thigh", 0.0),
        hip,
        trunk: dir(hip, along),
        shoulder: at("upper_arm", 0.0),
        elbow: at("forearm", 0.0),
        hand: at("forearm", 1.0),
    }
}

/// The posture halfway through the model's bounds (a sitting-like pose), with
/// coordinate `j` moved to `value`.
fn pose(b: &sitstand_core::model::limits::Bounds, j: usize, value: f64) -> Vec<f64> {
    let mut q: Vec<f64> = (0..b.coordinates.len())
        .map(|k| b.range(k).map_or(0.0, |(lo, hi)| 0.5 * (lo + hi)))
        .collect();
    q[j] = value;
    q
}

#[test]
fn hip_flexion_to_90_degrees_is_a_hip_coordinate_of_pi_over_2() {
    let l = limits_of("hip = { flexion = [-20.0, 90.0] }");
    let m = model(SegmentSet::ThreeLinkFoot);
    let b = l.bounds(&m, Side::Both).unwrap();
    let hip = m.joint("hip").unwrap();
    assert!((b.q_max[hip].unwrap() - PI / 2.0).abs() < 1e-15);
    assert!(close(b.q_min[hip].unwrap(), -20.0 * DEG));
    assert!(b.range_stated[hip]);
    // the other joints keep their anatomical ranges
    let knee = m.joint("knee").unwrap();
    assert!(!b.range_stated[knee]);
    assert_eq!(b.range(knee), anatomical_range("knee", false));
}

#[test]
fn knee_and_ankle_ranges_in_the_planar_coordinates() {
    let l =
        limits_of("knee = { flexion = [0.0, 110.0] }\nankle = { dorsiflexion = [-20.0, 30.0] }");
    let m = model(SegmentSet::ThreeLinkFoot);
    let b = l.bounds(&m, Side::Both).unwrap();
    let (knee, ankle) = (m.joint("knee").unwrap(), m.joint("ankle").unwrap());
    let (lo, hi) = b.range(knee).unwrap();
    assert!(close(lo, -110.0 * DEG) && close(hi, 0.0), "{lo} {hi}");
    let (lo, hi) = b.range(ankle).unwrap();
    assert!(close(lo, 70.0 * DEG) && close(hi, 120.0 * DEG), "{lo} {hi}");
}

/// The bounds of every clinical joint, posed at each end, read by a goniometer
/// on the model's own kinematics, are the stated clinical range: the sign and
/// the offset of each map are those of the posed body, not of a formula.
#[test]
fn a_goniometer_on_the_posed_model_reads_the_stated_range() {
    let ranges = [
        ("ankle", "dorsiflexion", [-15.0, 25.0]),
        ("knee", "flexion", [5.0, 110.0]),
        ("hip", "flexion", [-10.0, 95.0]),
        ("shoulder", "flexion", [-30.0, 120.0]),
        ("elbow", "flexion", [10.0, 140.0]),
    ];
    let table: String = ranges
        .iter()
        .map(|(j, k, [lo, hi])| format!("{j} = {{ {k} = [{lo}, {hi}] }}\n"))
        .collect();
    let l = limits_of(&table);
    for set in [SegmentSet::SixBody, SegmentSet::FiveLink] {
        let m = model(set);
        let b = l.bounds(&m, Side::Both).unwrap();
        for (joint, _, [lo, hi]) in ranges {
            let j = m.joint(joint).unwrap();
            let (qa, qb) = b.range(j).unwrap();
            let (a, c) = (
                goniometer(joint, &planar_points(&m, &pose(&b, j, qa))),
                goniometer(joint, &planar_points(&m, &pose(&b, j, qb))),
            );
            let (a, c) = (a.min(c), a.max(c));
            assert!(
                (a - lo).abs() < 1e-9 && (c - hi).abs() < 1e-9,
                "{set:?} {joint}: {a}..{c}"
            );
        }
    }
}

/// With nothing stated, every joint of every planar preset and built model has
/// exactly its anatomical range and no torque bound.
#[test]
fn defaults_are_the_anatomical_ranges_of_every_planar_model() {
    let empty = Limits::new();
    let mut models: Vec<Model> = presets::NAMES
        .iter()
        .map(|n| presets::by_name(n).unwrap().model)
        .collect();
    models.extend(SegmentSet::ALL.iter().map(|&(_, s)| model(s)));
    for m in &models {
        for side in [Side::Both, Side::Left, Side::Right] {
            let b = empty.bounds(m, side).unwrap();
            for (j, name) in m.joint_names().iter().enumerate() {
                assert_eq!(
                    b.range(j),
                    anatomical_range(name, false),
                    "{} {name}",
                    m.name
                );
                assert!(b.range(j).is_some(), "{} {name}", m.name);
                assert!(!b.range_stated[j]);
                assert_eq!((b.tau_min[j], b.tau_max[j]), (None, None));
            }
            assert!(b.unused.is_empty());
        }
    }
}

#[test]
fn a_side_overrides_the_plain_entry_for_that_side_only() {
    let l = limits_of(
        "hip = { flexion = [-20.0, 90.0], torque = 200.0 }\nright_hip = { torque = 60.0 }",
    );
    let m = model(SegmentSet::ThreeLinkFoot);
    let hip = m.joint("hip").unwrap();
    let at = |side| {
        let b = l.bounds(&m, side).unwrap();
        (
            b.tau_min[hip].unwrap(),
            b.tau_max[hip].unwrap(),
            b.range(hip).unwrap(),
        )
    };
    let (rlo, rhi, rq) = at(Side::Right);
    let (llo, lhi, lq) = at(Side::Left);
    assert_eq!((rlo, rhi), (-60.0, 60.0));
    assert_eq!((llo, lhi), (-200.0, 200.0));
    // key by key: the right hip keeps the plain entry's range
    assert_eq!(rq, lq);
    assert!((rq.1 - PI / 2.0).abs() < 1e-15);
    // the lumped model's hip is both hips: 260 N·m together, the common range
    let (blo, bhi, bq) = at(Side::Both);
    assert_eq!((blo, bhi), (-260.0, 260.0));
    assert_eq!(bq, rq);
    assert_eq!(
        Limits::verdict_name("hip", Side::Right),
        "right hip flexion"
    );
    assert_eq!(
        Limits::verdict_name("ankle", Side::Both),
        "ankle dorsiflexion"
    );
    assert_eq!(Limits::torque_name("hip", Side::Left), "left hip torque");
}

/// The lumped joint of two sides moves with both: its range is their overlap
/// (a side with none stated keeps the anatomical one), and a torque bound only
/// where both sides are bounded (one side alone is an error).
#[test]
fn the_lumped_joint_takes_the_overlap_and_the_sum() {
    let one = "right_knee = { flexion = [0.0, 60.0], torque = [-150.0, 120.0] }\nleft_knee = { flexion = [10.0, 130.0] }";
    // one knee bounded, the other not: the lumped knee cannot hold the
    // precaution, and the load says so at its key instead of dropping it
    let e = parse(&ddp_scenario(FOOT, one)).unwrap_err();
    assert!(
        e.contains("subject.limits.right_knee.torque: this model's knee is both sides together")
            && e.contains("state the left knee's too"),
        "{e}"
    );
    let l = limits_of(
        "right_knee = { flexion = [0.0, 60.0], torque = [-150.0, 120.0] }\nleft_knee = { flexion = [10.0, 130.0], torque = 100.0 }",
    );
    let m = model(SegmentSet::ThreeLink);
    let knee = m.joint("knee").unwrap();
    let b = l.bounds(&m, Side::Both).unwrap();
    let (lo, hi) = b.range(knee).unwrap();
    assert!(close(lo, -60.0 * DEG) && close(hi, -10.0 * DEG));
    assert_eq!(
        (b.tau_min[knee], b.tau_max[knee]),
        (Some(-250.0), Some(220.0))
    );
    let r = l.bounds(&m, Side::Right).unwrap();
    assert_eq!(
        (r.tau_min[knee], r.tau_max[knee]),
        (Some(-150.0), Some(120.0))
    );
    // one side only: the other side's anatomical range bounds the lumped joint
    let l = limits_of("right_hip = { flexion = [-30.0, 130.0] }");
    let b = l.bounds(&m, Side::Both).unwrap();
    let hip = m.joint("hip").unwrap();
    let (lo, hi) = b.range(hip).unwrap();
    assert!(
        close(lo, -20.0 * DEG) && close(hi, 120.0 * DEG),
        "{lo} {hi}"
    );
    assert!(b.range_stated[hip]);
}

#[test]
fn clinical_degrees_and_coordinates_round_trip() {
    for joint in JOINTS {
        let c = ClinicalAngle::of(joint).unwrap();
        let (lo, hi) = anatomical_range(joint, false).unwrap();
        for k in 0..=20 {
            let q = lo + (hi - lo) * k as f64 / 20.0;
            assert!(
                (c.coordinate(c.degrees(q)) - q).abs() < 1e-12,
                "{joint} {q}"
            );
        }
        // stating the anatomical range in degrees gives it back in radians
        let mut l = Limits::new();
        let deg = anatomical_range_deg(joint).unwrap();
        l.set(
            joint,
            Side::Both,
            JointLimit {
                range_deg: Some(deg),
                torque: None,
            },
        )
        .unwrap();
        let m = model(SegmentSet::SixBody);
        let b = l.bounds(&m, Side::Both).unwrap();
        let (a, z) = b.range(m.joint(joint).unwrap()).unwrap();
        assert!((a - lo).abs() < 1e-12 && (z - hi).abs() < 1e-12, "{joint}");
    }
}

/// Seed 001's chain: the legs' sagittal limits land on their own coordinates,
/// side by side, and a goniometer on the posed 3D chain reads them; what has
/// no coordinate (the left ankle, the arms) is listed as unused.
#[test]
fn the_3d_chain_reads_each_legs_limits() {
    let l = limits_of_3d(
        "hip = { flexion = [-10.0, 100.0], torque = 200.0 }\nright_knee = { flexion = [0.0, 60.0] }\n\
         left_knee = { torque = [-40.0, 30.0] }\nankle = { dorsiflexion = [-15.0, 25.0] }\nshoulder = { torque = 30.0 }",
    );
    let b = l.bounds_3d();
    let j = |n: &str| COORDINATES.iter().position(|c| *c == n).unwrap();
    let (lo, hi) = b.range(j("r_knee")).unwrap();
    assert!(close(lo, -60.0 * DEG) && close(hi, 0.0));
    let (lo, hi) = b.range(j("l_knee")).unwrap();
    assert!(close(lo, -140.0 * DEG) && close(hi, 0.0) && !b.range_stated[j("l_knee")]);
    assert_eq!(
        (b.tau_min[j("l_knee")], b.tau_max[j("l_knee")]),
        (Some(-40.0), Some(30.0))
    );
    assert_eq!(b.tau_max[j("r_knee")], None);
    for hip in ["r_hip_flexion", "l_hip_flexion"] {
        assert_eq!(
            (b.tau_min[j(hip)], b.tau_max[j(hip)]),
            (Some(-200.0), Some(200.0))
        );
    }
    let (lo, hi) = b.range(j("r_ankle_flexion")).unwrap();
    assert!(close(lo, -15.0 * DEG) && close(hi, 25.0 * DEG));
    for free in ["r_ankle_adduction", "r_hip_rotation", "l_hip_adduction"] {
        assert_eq!((b.range(j(free)), b.tau_max[j(free)]), (None, None));
    }
    assert_eq!(
        b.unused,
        [
            "left ankle dorsiflexion",
            "left shoulder torque",
            "right shoulder torque"
        ]
    );
    // the goniometer on the posed chain, at both ends of every mapped range
    let chain = human3d::five_segment(70.0, 1.75, Sex::Male).unwrap();
    for (k, name) in COORDINATES.iter().enumerate() {
        let Some((joint, side, _)) = clinical_angle_3d(name) else {
            continue;
        };
        let want = l
            .side(joint, side)
            .range_deg
            .unwrap_or(anatomical_range_deg(joint).unwrap());
        let (qa, qb) = b.range(k).unwrap();
        let read = |v: f64| {
            let mut q = [0.0; 11];
            q[k] = v;
            goniometer(joint, &points_3d(&chain.model, &q, side))
        };
        let (a, c) = (read(qa).min(read(qb)), read(qa).max(read(qb)));
        assert!(
            (a - want[0]).abs() < 1e-9 && (c - want[1]).abs() < 1e-9,
            "{name}: {a}..{c} for {want:?}"
        );
    }
}

/// Joint centres of one leg of the 3D chain, projected on the sagittal plane.
fn points_3d(m: &sitstand_core::model::model3::Model3, q: &[f64; 11], side: Side) -> Points {
    let mut d = Data3::<f64>::new(m);
    spatial3d::forward_kinematics(m, &mut d, q);
    let body = |n: &str| m.bodies.iter().position(|b| b.name == n).unwrap();
    let at = |n: &str| {
        let p = spatial3d::point_position(&d, body(n), [0.0; 3]);
        [p[0], p[1]]
    };
    let trunk_up = spatial3d::point_position(&d, body("trunk"), [0.0, 1.0, 0.0]);
    let hip_r = at("trunk");
    let trunk = dir(hip_r, [trunk_up[0], trunk_up[1]]);
    match side {
        Side::Right => Points {
            ankle: at("r_shank"),
            knee: at("r_thigh"),
            hip: hip_r,
            trunk,
            ..Points::default()
        },
        _ => {
            // the left leg runs down the chain: thigh from the hip, shank from the knee
            let shank = body("l_shank");
            let a = spatial3d::point_position(&d, shank, [0.0, shank_length(m), 0.0]);
            Points {
                ankle: [a[0], a[1]],
                knee: at("l_shank"),
                hip: at("l_thigh"),
                trunk,
                ..Points::default()
            }
        }
    }
}

/// The shank's length: the right thigh hangs on the knee at the shank's length
/// up the right shank.
fn shank_length(m: &sitstand_core::model::model3::Model3) -> f64 {
    let thigh = m.bodies.iter().position(|b| b.name == "r_thigh").unwrap();
    m.bodies[thigh].placement[1]
}

/// The scenario's error for `limits` on a ddp scenario (its `[subject.limits]`
/// table starts on line 5).
fn error(limits: &str) -> String {
    parse(&ddp_scenario(S1, limits)).unwrap_err()
}

#[test]
fn every_bad_entry_names_its_field_and_line() {
    let cases = [
        (
            "trunk = { flexion = [0, 10] }",
            "e.toml:5: subject.limits.trunk: unknown joint `trunk` (known: ankle, knee, hip, shoulder, elbow",
        ),
        (
            "left_wrist = { flexion = [0, 10] }",
            "e.toml:5: subject.limits.left_wrist: unknown joint `wrist`",
        ),
        (
            "hip = { flexion = [0, 90] }\nhip_x = { torque = 1 }",
            "e.toml:6: subject.limits.hip_x: unknown joint `hip_x`",
        ),
        (
            "hip = { extension = [0, 20] }",
            "e.toml:5: subject.limits.hip.extension: unknown key: `hip` takes `flexion` (degrees, [low, high]) and `torque` (N·m)",
        ),
        (
            "ankle = { flexion = [0, 20] }",
            "e.toml:5: subject.limits.ankle.flexion: unknown key: `ankle` takes `dorsiflexion`",
        ),
        (
            "knee = { flexion = [0, 90], speed = 3 }",
            "e.toml:5: subject.limits.knee.speed: unknown key",
        ),
        (
            "\nright_hip = { flexion = [90.0, -20.0] }",
            "e.toml:6: subject.limits.right_hip.flexion: [90, -20]: the low end must be below the high end",
        ),
        (
            "knee = { flexion = [0.0, 200.0] }",
            "e.toml:5: subject.limits.knee.flexion: [0, 200]: the angles must be between −180 and 180 degrees",
        ),
        (
            "knee = { flexion = [nan, 20.0] }",
            "e.toml:5: subject.limits.knee.flexion: [NaN, 20]",
        ),
        (
            "knee = { flexion = [0, 20, 40] }",
            "e.toml:5: subject.limits.knee.flexion: must be `[low, high]` in degrees of knee flexion",
        ),
        (
            "knee = { flexion = \"90\" }",
            "e.toml:5: subject.limits.knee.flexion: must be `[low, high]`",
        ),
        (
            "hip = { torque = 0 }",
            "e.toml:5: subject.limits.hip.torque: must be a positive number of N·m (|τ| ≤ it), got 0",
        ),
        (
            "left_hip = { torque = -5.0 }",
            "e.toml:5: subject.limits.left_hip.torque: must be a positive number of N·m (|τ| ≤ it), got -5",
        ),
        (
            "hip = { torque = inf }",
            "e.toml:5: subject.limits.hip.torque: must be a positive number",
        ),
        (
            "knee = { torque = [120.0, -150.0] }",
            "e.toml:5: subject.limits.knee.torque: [120, -150]: the minimum must be below the maximum",
        ),
        (
            "knee = { torque = [10.0, 120.0] }",
            "e.toml:5: subject.limits.knee.torque: [10, 120]: zero torque must be allowed",
        ),
        (
            "knee = { torque = [-1e9, 120.0] }",
            "e.toml:5: subject.limits.knee.torque: [-1000000000, 120]: torques must be within ±10000 N·m",
        ),
        (
            "knee = { torque = true }",
            "e.toml:5: subject.limits.knee.torque: must be a number (N·m: |τ| ≤ it) or `[min, max]`",
        ),
        (
            "hip = 5",
            "e.toml:5: subject.limits.hip: must be a table of limits, e.g. `hip = { flexion = [low, high], torque = 100.0 }`",
        ),
        (
            "hip = {}",
            "e.toml:5: subject.limits.hip: states no limit: give `flexion` (degrees), `torque` (N·m) or both",
        ),
        // both legs move together in a planar model: their ranges must overlap
        (
            "left_knee = { flexion = [0.0, 60.0] }\nright_knee = { flexion = [70.0, 110.0] }",
            "e.toml:6: subject.limits.right_knee.flexion: the left knee flexion [0, 60]° and the right knee flexion [70, 110]° have no angle in common",
        ),
    ];
    for (limits, want) in cases {
        let e = error(limits);
        assert!(e.starts_with(want), "{limits}:\n got  {e}\n want {want}");
    }
}

/// An entry may be a table of its own, or the whole of `[subject.limits]`
/// inline in `[subject]`: the errors still find their lines.
#[test]
fn other_table_forms_find_their_lines() {
    let src = "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\n\n[subject.limits.right_hip]\ntorque = 60.0\nflexion = [90.0, 0.0]\n[subject.limits.left_hip]\ntorque = 100.0\n[ddp]\nq0 = [1.6, -1.6, 1.5]\n";
    let e = parse(src).unwrap_err();
    assert!(
        e.starts_with("e.toml:7: subject.limits.right_hip.flexion: [90, 0]"),
        "{e}"
    );
    let e = parse(&src.replace("right_hip", "neck")).unwrap_err();
    assert!(
        e.starts_with("e.toml:5: subject.limits.neck: unknown joint"),
        "{e}"
    );
    let ok = parse(&src.replace("[90.0, 0.0]", "[0.0, 90.0]")).unwrap();
    let right = ok.limits.entry("hip", Side::Right).unwrap();
    assert_eq!(right.torque, Some([-60.0, 60.0]));
    assert_eq!(right.range_deg, Some([0.0, 90.0]));
    let inline = "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\nlimits = { knee = { torque = -1 } }\n[ddp]\nq0 = [1.6, -1.6, 1.5]\n";
    let e = parse(inline).unwrap_err();
    assert!(
        e.starts_with("e.toml:4: subject.limits.knee.torque: must be a positive"),
        "{e}"
    );
}

#[test]
fn the_scenario_holds_its_limits() {
    let sc = parse(&ddp_scenario(
        S1,
        "knee = { flexion = [0, 110], torque = [-150, 120] }",
    ))
    .unwrap();
    let knee = sc.limits.entry("knee", Side::Both).unwrap();
    assert_eq!(knee.range_deg, Some([0.0, 110.0]));
    assert_eq!(knee.torque, Some([-150.0, 120.0]));
    let plain = parse(
        "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\n[ddp]\nq0 = [1.6, -1.6, 1.5]\n",
    )
    .unwrap();
    assert!(plain.limits.is_empty());
    // the 3D method moves each leg alone: disjoint left and right ranges are its own
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/standing3d_intact.toml");
    let src = std::fs::read_to_string(&path).unwrap().replace(
        "sex = \"male\"\n",
        "sex = \"male\"\n[subject.limits]\nleft_knee = { flexion = [0.0, 60.0] }\nright_knee = { flexion = [70.0, 110.0] }\n",
    );
    let sc = Scenario::parse(&src, &path).unwrap();
    let b = sc.limits.bounds_3d();
    assert!(close(b.q_max[3].unwrap(), -70.0 * DEG) && close(b.q_min[10].unwrap(), -60.0 * DEG));
}

/// One random valid entry: its key (joint and side) and its line.
fn entry() -> impl Strategy<Value = (String, String)> {
    (
        0..JOINTS.len(),
        0..3usize,
        prop::option::of((-180.0..179.0f64, 0.5..360.0f64)),
        prop::option::of((0.0..500.0f64, 0.5..500.0f64)),
        any::<bool>(),
    )
        .prop_map(|(j, s, r, t, sym)| text(j, s, r, t, sym))
}

/// The line of an entry of joint `joint` on side `side` (both, left, right):
/// a range `[lo, lo + width]` (clipped to 180°), a torque `hi` or `[−lo, hi]`.
fn text(
    joint: usize,
    side: usize,
    range: Option<(f64, f64)>,
    torque: Option<(f64, f64)>,
    sym: bool,
) -> (String, String) {
    let joint = JOINTS[joint];
    let key = format!("{}{joint}", ["", "left_", "right_"][side]);
    let mut parts = vec![];
    if let Some((lo, w)) = range {
        let k = sitstand_core::model::limits::range_key(joint).unwrap();
        parts.push(format!("{k} = [{lo:?}, {:?}]", (lo + w).min(180.0)));
    }
    match torque {
        Some((_, hi)) if sym => parts.push(format!("torque = {hi:?}")),
        Some((lo, hi)) => parts.push(format!("torque = [{:?}, {hi:?}]", -lo)),
        // an entry states something
        None if parts.is_empty() => parts.push("torque = 100.0".into()),
        None => {}
    }
    (key.clone(), format!("{key} = {{ {} }}", parts.join(", ")))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Random valid tables load (or, for disjoint left and right ranges of one
    /// joint, are refused at their line) and give ordered bounds on every model.
    #[test]
    fn random_valid_tables_give_ordered_bounds(entries in prop::collection::vec(entry(), 0..8)) {
        let mut seen = std::collections::BTreeMap::new();
        for (key, line) in entries {
            seen.insert(key, line);
        }
        let table: Vec<String> = seen.into_values().collect();
        let src = ddp_scenario(S1, &table.join("\n"));
        let l = match parse(&src) {
            Ok(sc) => sc.limits,
            Err(e) => {
                // disjoint sides, or one side's torque alone (the lumped joint
                // could not hold it), each at its line
                prop_assert!(
                    e.starts_with("e.toml:")
                        && (e.contains("have no angle in common")
                            || e.contains("is both sides together")),
                    "{e}"
                );
                return Ok(());
            }
        };
        for (_, set) in SegmentSet::ALL {
            let m = model(set);
            for side in [Side::Both, Side::Left, Side::Right] {
                // a model with a joint the scenario's own has not (the arms) may
                // find its two sides disjoint only there
                let b = match l.bounds(&m, side) {
                    Ok(b) => b,
                    Err(e) => {
                        prop_assert!(
                            side == Side::Both
                                && (e.contains("have no angle in common")
                                    || e.contains("is both sides together")),
                            "{e}"
                        );
                        continue;
                    }
                };
                for k in 0..m.nq {
                    let (lo, hi) = b.range(k).unwrap();
                    prop_assert!(lo <= hi);
                    if let (Some(a), Some(z)) = (b.tau_min[k], b.tau_max[k]) {
                        prop_assert!(a <= 0.0 && 0.0 <= z && a < z);
                    }
                }
            }
        }
        let b = l.bounds_3d();
        for k in 0..11 {
            if let Some((lo, hi)) = b.range(k) { prop_assert!(lo <= hi); }
        }
    }

    /// Any table of the right shape with any keys and values is loaded or
    /// refused with a located error: never a panic.
    #[test]
    fn any_table_is_a_located_error_or_limits(
        key in "(left_|right_|)(ankle|knee|hip|shoulder|elbow|trunk|)",
        inner in "(flexion|dorsiflexion|torque|x)",
        value in prop_oneof![
            Just("[]".to_string()),
            any::<f64>().prop_map(|v| format!("{v:?}")),
            (any::<f64>(), any::<f64>()).prop_map(|(a, b)| format!("[{a:?}, {b:?}]")),
            any::<i64>().prop_map(|v| v.to_string()),
            Just("\"x\"".to_string()),
            Just("{ a = 1 }".to_string()),
        ],
    ) {
        let line = format!("{key} = {{ {inner} = {value} }}");
        let src = ddp_scenario(S1, &line);
        if let Err(e) = Scenario::parse(&src, Path::new("e.toml")) {
            let e = e.to_string();
            prop_assert!(e.starts_with("e.toml:5: subject.limits"), "{line}: {e}");
        }
    }
}

/// Issue 28: a torque bound on one side only cannot bound the planar models'
/// lumped joint; it is refused at its key instead of being dropped.
#[test]
fn one_sides_torque_alone_is_refused_at_its_key_under_a_planar_model() {
    let src = "method = \"ddp\"\n[subject]\npreset = \"geravand2016_s1\"\n\n[subject.limits]\nright_hip = { torque = 60.0 }\n[ddp]\nq0 = [1.6, -1.6, 1.5]\n";
    let e = parse(src).unwrap_err();
    assert!(
        e.starts_with(
            "e.toml:6: subject.limits.right_hip.torque: this model's hip is both sides together"
        ) && e.contains("state the left hip's too"),
        "{e}"
    );
    let both = src.replace(
        "right_hip = { torque = 60.0 }",
        "hip = { torque = 150.0 }\nright_hip = { torque = 60.0 }",
    );
    let sc = parse(&both).unwrap();
    let b = sc.limits.bounds(&sc.human.model, Side::Both).unwrap();
    let hip = sc.human.model.joint("hip").unwrap();
    assert_eq!(
        (b.tau_min[hip], b.tau_max[hip]),
        (Some(-210.0), Some(210.0))
    );
}
