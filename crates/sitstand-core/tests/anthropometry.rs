//! de Leva (1996) tables and the human model builders.

mod common;
use common::*;
use sitstand_core::dynamics::{self, Data};
use sitstand_core::model::anthropometry::{Anthropometry, FEMALE, MALE, REF_FEMALE, REF_MALE, Sex};
use sitstand_core::model::human::{self, SegmentSet};
use sitstand_core::model::presets::{self, GERAVAND_S1};

#[test]
fn reference_subjects_reproduce_the_table_absolute_values() {
    // de Leva Table 4 in absolute units for the reference subjects (mm, kg).
    let male = Anthropometry::new(REF_MALE.0, REF_MALE.1, Sex::Male);
    let female = Anthropometry::new(REF_FEMALE.0, REF_FEMALE.1, Sex::Female);
    let cases = [
        (&male, "thigh", 422.2, 0.1416 * 73.0, 0.4095 * 422.2),
        (&male, "shank", 434.0, 0.0433 * 73.0, 0.4459 * 434.0),
        (&male, "trunk", 531.9, 0.4346 * 73.0, 0.4486 * 531.9),
        (&female, "thigh", 368.5, 0.1478 * 61.9, 0.3612 * 368.5),
        (&female, "upper_arm", 275.1, 0.0255 * 61.9, 0.5754 * 275.1),
    ];
    for (a, seg, len_mm, mass, com_mm) in cases {
        let s = a.segment(seg);
        assert!((s.length * 1000.0 - len_mm).abs() < 1e-9, "{seg} length");
        assert!((s.mass - mass).abs() < 1e-9, "{seg} mass");
        assert!((s.com * 1000.0 - com_mm).abs() < 1e-9, "{seg} com");
    }
    // male thigh sagittal inertia: m (r L)^2 = 10.337 kg (0.329 * 0.4222 m)^2
    let i = male.segment("thigh").i_sagittal;
    assert!((i - 10.3368 * (0.329f64 * 0.4222).powi(2)).abs() < 1e-6);
}

#[test]
fn the_tables_are_whole_bodies() {
    for (t, name) in [(&MALE, "male"), (&FEMALE, "female")] {
        let get = |n: &str| t.iter().find(|r| r.name == n).unwrap().mass;
        let total = get("head")
            + get("trunk")
            + 2.0
                * ["upper_arm", "forearm", "hand", "thigh", "shank", "foot"]
                    .iter()
                    .map(|n| get(n))
                    .sum::<f64>();
        assert!((total - 1.0).abs() < 2e-4, "{name} masses sum to {total}");
        let trunk = get("upper_trunk") + get("mid_trunk") + get("lower_trunk");
        assert!((trunk - get("trunk")).abs() < 1e-9, "{name} trunk parts");
    }
}

#[test]
fn built_humans_keep_body_mass_and_stand_as_tall_as_the_subject() {
    for sex in [Sex::Male, Sex::Female] {
        for (_, set) in SegmentSet::ALL {
            let h = human::build(81.0, 1.83, sex, set).unwrap();
            // models hinged at the ankle leave the feet out: they rest on the floor
            let feet = 2.0 * Anthropometry::new(81.0, 1.83, sex).segment("foot").mass;
            let want = if h.model.body("foot").is_some() {
                81.0
            } else {
                81.0 - feet
            };
            assert!(
                (h.model.total_mass() - want).abs() < 0.03,
                "{set:?} {sex:?} mass {}",
                h.model.total_mass()
            );
            let n = h.model.nq;
            // upright: shank vertical, every other joint straight, arms hanging
            let mut q = vec![0.0; n];
            q[0] = std::f64::consts::FRAC_PI_2;
            if n == 5 {
                q[3] = std::f64::consts::PI;
            }
            let mut d = Data::new(&h.model);
            dynamics::forward_kinematics(&h.model, &mut d, &q);
            // the HAT ends at the shoulder; with the neck and head on top the model is the subject's height
            let hat = h
                .model
                .bodies
                .iter()
                .position(|b| b.joint_name == "hip")
                .unwrap();
            let shoulder = dynamics::point_position(&d, hat, [h.model.bodies[hat].length, 0.0]);
            let a = sitstand_core::model::anthropometry::Anthropometry::new(81.0, 1.83, sex);
            let top =
                shoulder[1] + a.neck_length() + a.segment("head").length + h.foot.ankle_height;
            assert!((top - 1.83).abs() < 1e-12);
            // standing CoM height at 50-60 % of stature (Winter: about 55 %)
            let c = dynamics::center_of_mass(&h.model, &d);
            let frac = (c[1] + h.foot.ankle_height) / 1.83;
            assert!(
                (0.50..0.60).contains(&frac),
                "{set:?} {sex:?}: CoM at {frac:.3} of stature"
            );
        }
    }
}

#[test]
fn subject_s1_of_seed_003_agrees_with_de_leva_within_ten_percent() {
    let h = human::build(74.0, 1.72, Sex::Male, SegmentSet::ThreeLinkFoot).unwrap();
    let m = &h.model;
    for (name, body) in [("shank", "shank"), ("thigh", "thigh"), ("trunk", "trunk")] {
        let paper = GERAVAND_S1.iter().find(|r| r.0 == name).unwrap();
        let ours = m.bodies[m.body(body).unwrap()].mass;
        let rel = (ours - 2.0 * paper.3).abs() / (2.0 * paper.3);
        assert!(
            rel < 0.10,
            "{name}: de Leva {ours:.2} kg vs seed 003 {:.2} kg ({:.1} %)",
            2.0 * paper.3,
            rel * 100.0
        );
    }
    let s1 = presets::by_name("geravand2016_s1").unwrap();
    assert!(
        (s1.model.total_mass() - 74.0).abs() < 1e-9,
        "Table 1 doubled adds up to the subject's 74 kg"
    );
}

#[test]
fn bad_subjects_are_refused() {
    for (m, h) in [
        (-70.0, 1.7),
        (f64::NAN, 1.7),
        (70.0, 0.0),
        (70.0, f64::INFINITY),
    ] {
        let e = human::build(m, h, Sex::Male, SegmentSet::ThreeLink)
            .unwrap_err()
            .to_string();
        assert!(e.contains("mass") || e.contains("height"), "{e}");
    }
    let e = presets::by_name("nobody").unwrap_err().to_string();
    assert!(
        e.contains("unknown preset `nobody`") && e.contains("narvaez2017"),
        "{e}"
    );
    let _ = rel_err(1.0, 1.0);
}
