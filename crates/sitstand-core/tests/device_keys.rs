//! Devices built from their own scenario keys (`devices::from_table`, issue 27):
//! today's `[device]` keys give the device `devices::from_spec` gives, each
//! device's defaults come from the scene's placement, and bad keys are errors
//! that name them.

use sitstand_core::devices::{self, HandleRobot, Orthosis, Placement, VerticalLift, WallBar};
use sitstand_core::io::scenario::{DeviceSpec, LiftGuide};

/// Today's `[device]` keys in a table, parsed as the scenario parses them.
fn todays(keys: &str) -> (DeviceSpec, toml::Table) {
    let poses = "sit = [1.5707963267948966, 0.0, 1.5707963267948966, 3.7350045992678623]\n\
                 stand = [1.5707963267948966, 1.5707963267948966, 1.5707963267948966, 4.537856055185257]\n";
    let spec: DeviceSpec = toml::from_str(&format!("{keys}\n{poses}")).unwrap();
    let mut table: toml::Table = toml::from_str(keys).unwrap();
    table.remove("kind");
    (spec, table)
}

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
    for keys in [
        "kind = \"d\"",
        "kind = \"d\"\nbase = [-1.0, 0.2]\nl_i = 0.9\nm_i = 10.0\nl_ii = 0.7\nm_ii = 5",
        "kind = \"vertical_lift\"",
        "kind = \"vertical_lift\"\nlift_guide = \"knots\"",
    ] {
        let (spec, table) = todays(keys);
        let kind = spec.kind.name();
        let a = devices::from_spec(&spec, place.grip).unwrap();
        let b = devices::from_table(kind, table, &place).unwrap();
        assert_eq!(a, b, "{keys}");
    }
    let t = |s: &str| -> toml::Table { toml::from_str(s).unwrap() };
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
        (
            "vertical_lift",
            "guide = \"exact\"\nlift_guide = \"exact\"",
            "lift_guide: the same as guide",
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
