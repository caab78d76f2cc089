//! Devices built from their own scenario keys (`devices::from_table`, issue 27):
//! the keys give the device its constructor gives, each device's defaults come
//! from the scene's placement, and bad keys are errors that name them.

use sitstand_core::devices::{
    self, DeviceD, HandleRobot, Orthosis, Placement, VerticalLift, WallBar,
};
use sitstand_core::io::scenario::LiftGuide;

#[test]
fn devices_read_their_own_keys() {
    let model = sitstand_core::model::presets::by_name("rakshit2017")
        .unwrap()
        .model;
    let place = Placement {
        human: &model,
        grip: [-0.15, 0.81],
        seat: None,
    };
    let t = |s: &str| -> toml::Table { toml::from_str(s).unwrap() };
    // device D's keys and defaults (the seed's geometry and masses)
    let d = devices::from_table("d", t(""), &place).unwrap();
    assert_eq!(
        d,
        DeviceD::new([-1.2, 0.0], 12.0, 0.85, 6.0, 0.8)
            .unwrap()
            .into()
    );
    let keys = "base = [-1.0, 0.2]\nl_i = 0.9\nm_i = 10.0\nl_ii = 0.7\nm_ii = 5";
    let d = devices::from_table("d", t(keys), &place).unwrap();
    assert_eq!(
        d,
        DeviceD::new([-1.0, 0.2], 10.0, 0.9, 5.0, 0.7)
            .unwrap()
            .into()
    );
    // the lift at the sitting grip's x unless placed
    let lift = devices::from_table("vertical_lift", t(""), &place).unwrap();
    let at_grip = VerticalLift {
        x: place.grip[0],
        guide: LiftGuide::Exact,
    };
    assert_eq!(lift, at_grip.into());

    let lift =
        devices::from_table("vertical_lift", t("guide = \"knots\"\nx = -0.2"), &place).unwrap();
    assert_eq!(
        lift,
        VerticalLift {
            x: -0.2,
            guide: LiftGuide::Knots
        }
        .into()
    );
    let bar = devices::from_table("wall_bar", t(""), &place).unwrap();
    assert_eq!(
        bar,
        WallBar {
            y: 0.81,
            x_min: -0.15 - 0.3,
            x_max: -0.15 + 0.3
        }
        .into()
    );
    // today's [ddp.handles] keys
    let robot = devices::from_table(
        "handle_robot",
        t("origin = [-0.75, 1.05]\nlink_lengths = [0.3, 0.25]"),
        &place,
    )
    .unwrap();
    assert_eq!(
        robot,
        HandleRobot {
            origin: [-0.75, 1.05],
            links: [0.3, 0.25]
        }
        .into()
    );
    let orth = devices::from_table("orthosis", t(""), &place).unwrap();
    assert_eq!(orth, Orthosis::default().into());
    for (kind, keys, want) in [
        (
            "lamp",
            "",
            "unknown device `lamp`; the devices are d, vertical_lift, handle_robot, orthosis, wall_bar",
        ),
        (
            "wall_bar",
            "x_mni = 0.1",
            "x_mni: unknown key for device `wall_bar`",
        ),
        (
            "wall_bar",
            "x_min = 0.2\nx_max = 0.1",
            "x_max: must be above x_min",
        ),
        (
            "wall_bar",
            "y = \"high\"",
            "y: expected a number, found string",
        ),
        ("d", "l_ii = -0.8", "l_ii: must be a finite number > 0"),
        ("d", "base = [1.0]", "base: 1 values, expected 2"),
        (
            "vertical_lift",
            "guide = \"rails\"",
            "guide: unknown guide `rails` (known: exact, knots)",
        ),
        ("handle_robot", "", "origin: missing"),
        (
            "handle_robot",
            "origin = [0, 1]\nlink_lengths = [0.3, 0]",
            "link_lengths[1]: must be a finite length > 0",
        ),
        (
            "orthosis",
            "lower = [0, 0, 0, 5]\nupper = [1, 1, 1, 1]",
            "upper[3]: must be at or above lower[3]",
        ),
    ] {
        let e = devices::from_table(kind, t(keys), &place).unwrap_err();
        assert!(e.starts_with(want), "{kind} {keys:?}: {e}");
    }
}
