//! The direct method on a chair (issue 28): the scene's `[chair]` seats seed
//! 000's person on the compliant seat the ddp method uses; checked from the
//! written trajectory alone: seat + floor + device carry m (g + a_CoM) at
//! every sample, the seat lets go for good at seat-off, the ZMP stays over the
//! feet; and the seatless problem's keys are refused with a chair.

use sitstand_core::io::scenario::Scenario;
use sitstand_core::outcome::Status;
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.toml"))
}

#[test]
fn the_lift_from_a_chair_shares_the_load_and_lets_go_at_seat_off() {
    let sc = Scenario::load(&example("vertical_lift_chair")).unwrap();
    let r = pipelines::run(&sc).unwrap();
    assert!(
        matches!(r.summary.status, Status::Converged),
        "{:?} {:?}",
        r.summary.status,
        r.summary.message
    );
    assert!(
        r.summary.checks.iter().all(|c| c.passed),
        "{:?}",
        r.summary.checks
    );
    let t = r.trajectory.as_ref().unwrap();
    let col = |k: &str| t.column(k).unwrap_or_else(|| panic!("no column {k}"));
    let (time, cx, cy) = (col("time"), col("com_x"), col("com_y"));
    let (gx, gy, sx, sy) = (col("grf_x"), col("grf_y"), col("seat_fx"), col("seat_fy"));
    let (ax, ay) = (col("assist_fx"), col("assist_fy"));
    let mass = sc.human.model.total_mass();
    let g = sc.human.model.gravity;
    let h = time[1] - time[0];
    let mut worst: f64 = 0.0;
    for k in 1..time.len() - 1 {
        // the splines are C², so second differences are the CoM's acceleration
        let acc = |c: &[f64]| (c[k + 1] - 2.0 * c[k] + c[k - 1]) / (h * h);
        let ex = gx[k] + sx[k] + ax[k] - mass * acc(&cx);
        let ey = gy[k] + sy[k] + ay[k] - mass * (acc(&cy) + g);
        worst = worst.max(ex.abs()).max(ey.abs());
    }
    assert!(worst < 0.01 * mass * g, "Newton off by {worst} N");
    // seated at the start: the seat carries most of the weight
    assert!(sy[0] > 0.5 * mass * g, "seat {} N at t = 0", sy[0]);
    let off = r.summary.metrics["seat_off_s"].as_f64().unwrap();
    assert!(off > 0.1 && off < 3.0, "{off}");
    for (t, f) in time.iter().zip(&sy) {
        assert!(
            *t < off - 1e-9 || *f == 0.0,
            "seat {f} N at {t} s after seat-off {off} s"
        );
    }
    // the ZMP over the feet wherever they carry 5 % of the weight (1 cm)
    let w = r.summary.metrics["zmp_window_m"].as_array().unwrap();
    let (front, back) = (w[0].as_f64().unwrap(), w[1].as_f64().unwrap());
    for (z, f) in col("zmp_x").iter().zip(&gy) {
        if *f >= 0.05 * mass * g {
            assert!(
                *z >= front - 0.01 && *z <= back + 0.01,
                "zmp {z} outside [{front}, {back}]"
            );
        }
    }
    // the lift's actuator carries what the person does not
    assert!(r.summary.metrics["peak_device_force_N"].as_f64().unwrap() > 0.3 * mass * g);
}

#[test]
fn the_seatless_keys_are_refused_with_a_chair() {
    let src = std::fs::read_to_string(example("vertical_lift_chair")).unwrap();
    let with = |extra: &str| {
        Scenario::parse(
            &src.replace("[direct]\n", &format!("[direct]\n{extra}\n")),
            &example("vertical_lift_chair"),
        )
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    let e = with("sit = [1.5707963267948966, 0.0, 1.5707963267948966, 3.7350045992678623]");
    assert!(
        e.contains("direct.sit: the [chair] builds the sitting pose"),
        "{e}"
    );
    let e = with("seat_height = 0.4");
    assert!(
        e.contains("direct.seat_height: the [chair] is the seat"),
        "{e}"
    );
    let no_chair = src.replace("[chair]\nheight = 0.45", "[chair_x]\nheight = 0.45");
    let no_chair = no_chair
        .lines()
        .filter(|l| {
            !l.starts_with("[chair_x]") && !l.starts_with("height =") && !l.starts_with("front =")
        })
        .collect::<Vec<_>>()
        .join("\n");
    let e = Scenario::parse(&no_chair, &example("vertical_lift_chair"))
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("direct.sit: the sitting pose is needed without a [chair]"),
        "{e}"
    );
}
