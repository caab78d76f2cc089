//! A subject given segment by segment (`[[subject.segment]]`, issue 15): the
//! Crocoddyl peer problem written with seed 002's Table 1 as numbers is the same
//! problem as with the preset, to the last bit; bad values are located errors.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::model::presets::NARVAEZ_2017;
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};

fn example() -> (String, PathBuf) {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ddp_crocoddyl_three_link.toml");
    (std::fs::read_to_string(&p).unwrap(), p)
}

/// The preset replaced by its Table 1 values, and the de Leva foot it carries.
fn given(src: &str) -> String {
    let p = NARVAEZ_2017;
    let mut t = String::new();
    for (k, (name, joint)) in [("shank", "ankle"), ("thigh", "knee"), ("trunk", "hip")]
        .iter()
        .enumerate()
    {
        t += &format!(
            "[[subject.segment]]\nname = \"{name}\"\njoint = \"{joint}\"\nlength = {}\nmass = {}\ncom = {}\ninertia = {}\n\n",
            p.l[k], p.m[k], p.lc[k], p.i[k]
        );
    }
    let h = sitstand_core::model::presets::by_name("narvaez2017")
        .unwrap()
        .foot;
    t += &format!(
        "[subject.foot]\nankle_height = {}\nheel_x = {}\ntoe_x = {}\n",
        h.ankle_height, h.heel_x, h.toe_x
    );
    src.replace("[subject]\npreset = \"narvaez2017\"\n", &t)
}

#[test]
fn a_given_body_is_the_preset_it_copies() {
    let (src, path) = example();
    let text = given(&src);
    assert!(!text.contains("preset"), "{text}");
    let a = Scenario::parse(&src, &path).unwrap();
    let b = Scenario::parse(&text, &path).unwrap();
    let (ma, mb) = (&a.human.model, &b.human.model);
    assert_eq!(ma.bodies.len(), mb.bodies.len());
    for (x, y) in ma.bodies.iter().zip(&mb.bodies) {
        assert_eq!(
            (x.mass, x.length, x.com, x.inertia, x.placement),
            (y.mass, y.length, y.com, y.inertia, y.placement)
        );
    }
    assert_eq!(a.human.foot, b.human.foot);
    let ra = pipelines::run(&a).unwrap();
    let rb = pipelines::run(&b).unwrap();
    // its physics checks warn (no foot on this model: docs/checks.md); the solve converged
    assert!(rb.summary.status.is_success());
    assert_eq!(ra.summary.status, rb.summary.status);
    assert_eq!(ra.summary.objective, rb.summary.objective);
    // Crocoddyl 3.2.1 on the same problem: 68.914 (../shared/peers/croc_three_link.py)
    assert!((rb.summary.objective.unwrap() - 68.914).abs() < 1e-3);
}

#[test]
fn a_given_body_with_its_own_joint_names_needs_its_ranges_only() {
    let (src, path) = example();
    let text = given(&src)
        .replace("joint = \"ankle\"", "joint = \"j1\"")
        .replace("joint = \"knee\"", "joint = \"j2\"")
        .replace("joint = \"hip\"", "joint = \"j3\"");
    let Err(e) = Scenario::parse(&text, &path).and_then(|s| pipelines::run(&s)) else {
        panic!("no range for j1: must be an error")
    };
    assert!(
        e.to_string().contains("give ddp.q_min and ddp.q_max"),
        "{e}"
    );
    let ranged = text
        .replace(
            "hard_limits = false",
            "hard_limits = false\nq_min = [0.5, -2.5, -0.5]\nq_max = [2.5, 0.0, 2.5]",
        )
        .replace(
            "[task]\n",
            "[task]\nstand = [1.5707963267948966, 0.0, 0.0]\n",
        );
    let r = pipelines::run(&Scenario::parse(&ranged, &path).unwrap()).unwrap();
    let (a, _) = example();
    let base = pipelines::run(&Scenario::parse(&a, &path).unwrap()).unwrap();
    assert_eq!(r.summary.objective, base.summary.objective);
}

#[test]
fn bad_given_bodies_are_located_errors() {
    let (src, path) = example();
    let text = given(&src);
    let cases = [
        (
            text.replacen("mass = 9.68", "mass = -9.68", 1),
            "subject.segment[0].mass",
        ),
        (
            text.replacen("com = 0.205", "com = 0.5", 1),
            "subject.segment[1].com",
        ),
        (
            text.replacen("name = \"trunk\"", "name = \"thigh\"", 1),
            "subject.segment[2].name",
        ),
        (
            text.replacen("toe_x = -", "toe_x = ", 1),
            "subject.foot.toe_x",
        ),
        (
            text.replacen(
                "[subject.foot]",
                "preset = \"narvaez2017\"\n[subject.foot]",
                1,
            ),
            "subject",
        ),
        (
            text.split("[subject.foot]").next().unwrap().to_string()
                + &text[text.find("[ddp]").unwrap()..],
            "subject.foot",
        ),
    ];
    for (bad, field) in cases {
        let e = Scenario::parse(&bad, &path)
            .err()
            .unwrap_or_else(|| panic!("accepted: {field}"));
        let msg = e.to_string();
        assert!(
            msg.contains("ddp_crocoddyl_three_link.toml:") && msg.contains(field),
            "{field}: {msg}"
        );
        assert_eq!(msg.lines().count(), 1, "{msg}");
    }
}
