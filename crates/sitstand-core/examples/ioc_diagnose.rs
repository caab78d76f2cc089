//! Diagnosis of the fit (docs/ioc.md, docs/validation.md): the synthetic fit's
//! lower level and implicit gradient, and the measured natural fit's stall.
//! Prints what it finds; run by hand:
//!
//!     cargo run --profile fast -p sitstand-core --example ioc_diagnose [measured]

use sitstand_core::io::scenario::Scenario;
use sitstand_core::solvers::bounded_lm::Residuals;
use sitstand_core::solvers::ddp::Ddp;
use sitstand_core::solvers::sensitivity::{newton_polish, weight_sensitivity};
use sitstand_core::strategies::continuation::{lower_settings, weight_direction};
use sitstand_core::studies::ioc::{DataWeights, FitProblem};
use sitstand_core::studies::ioc_data::synthetic_trial;
use std::path::Path;

fn half(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

fn diagnose() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/ioc_synthetic.toml");
    let sc = Scenario::load(&path).unwrap();
    let spec = sc.fit.clone().unwrap();
    let set: usize = std::env::var("SET")
        .map(|s| s.parse().unwrap())
        .unwrap_or(0);
    let syn = spec.synthetic.clone().unwrap();
    let truth: Vec<(String, f64)> = syn.truth[set]
        .iter()
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    let t = synthetic_trial(&sc, &spec, &truth, [0.0, 0.0], 7).unwrap();
    let names: Vec<String> = spec.identify.clone();
    let mut settings = lower_settings(&sitstand_core::methods::ddp::settings(sc.ddp().unwrap()));
    let env = |k: &str| std::env::var(k).ok().map(|v| v.parse::<f64>().unwrap());
    if let Some(v) = env("COST_TOL") {
        settings.cost_tolerance = v;
    }
    if let Some(v) = env("GRAD_TOL") {
        settings.gradient_tolerance = v;
    }
    if let Some(v) = env("MAX_IT") {
        settings.max_iterations = v as usize;
    }
    let data = DataWeights {
        com: spec.com_weight,
        angles: spec.angle_weight,
    };
    let tick = || {};
    let start: Vec<f64> = names
        .iter()
        .map(|n| {
            sitstand_core::strategies::continuation::get_weight(&t.setup.problem, n, t.w_body)
                .unwrap()
                .ln()
        })
        .collect();
    let tru: Vec<f64> = names
        .iter()
        .map(|n| truth.iter().find(|(k, _)| k == n).unwrap().1.ln())
        .collect();
    let mut trials = vec![t];
    // lower-level stats at a point: status, stationarity, regularised knots
    let stats = |trials: &mut Vec<sitstand_core::studies::ioc::Trial>, lw: &[f64]| {
        let tr = &mut trials[0];
        for (n, v) in names.iter().zip(lw) {
            sitstand_core::strategies::continuation::set_weight(
                &mut tr.setup.problem,
                n,
                v.exp(),
                tr.w_body,
            );
        }
        tr.setup.problem.build_cost().unwrap();
        let p = &tr.setup.problem;
        let mut sol = Ddp::new(p, settings.clone()).solve(&tr.setup.x0, &tr.setup.u0);
        let st = format!(
            "{:?} its {} viol {:.1e}",
            sol.status, sol.iterations, sol.constraint_violation
        );
        let pre = weight_sensitivity(p, &sol, &[]).unwrap().stationarity;
        let st = format!("{st} pre-polish stat {pre:.1e}");
        let stat = newton_polish(
            p,
            &tr.setup.x0,
            &mut sol,
            6,
            sitstand_core::strategies::continuation::POLISH_TOLERANCE,
        )
        .unwrap();
        let dirs: Vec<_> = names
            .iter()
            .map(|n| weight_direction(p, n, tr.w_body).unwrap())
            .collect();
        let s = weight_sensitivity(p, &sol, &dirs).unwrap();
        // the seat force at every knot, to place the kinks
        let (nx, nq) = (
            {
                use sitstand_core::solvers::ddp::OptimalControlProblem;
                p.state_dim()
            },
            p.nq(),
        );
        let mut d = sitstand_core::dynamics::Data::<f64>::new(&p.model);
        let fy: Vec<String> = (0..=p.knots)
            .map(|k| {
                let x = &sol.x[k * nx..(k + 1) * nx];
                let f = p
                    .seat_force(&mut d, &x[..nq], &x[nq..2 * nq])
                    .map_or(0.0, |e| e.force[1]);
                format!("{k}:{f:.0}")
            })
            .collect();
        format!(
            "{st}; polish stat {stat:.1e}; sens stat {:.1e} at knot {} active {} regularised {:?} (max {:.1e})\n   seat {}",
            s.stationarity,
            s.worst_knot,
            s.active_bounds,
            s.regularised_at,
            s.max_regularisation,
            fy.join(" ")
        )
    };
    let np = names.len();
    let eval = |trials: &mut Vec<sitstand_core::studies::ioc::Trial>, lw: &[f64]| {
        let mut fp = FitProblem::new(trials, names.clone(), data, settings.clone(), &tick);
        fp.evaluate(lw).unwrap()
    };
    let (rt, jt) = eval(&mut trials, &tru);
    let gt: Vec<f64> = (0..np)
        .map(|i| (0..rt.len()).map(|r| jt[r * np + i] * rt[r]).sum())
        .collect();
    println!("at truth: cost {:.3e} gradient {:?}", half(&rt), gt);
    let fd_on = std::env::var("FD").is_ok();
    for (label, p0) in [("start", start.clone()), ("truth", tru.clone())] {
        if !fd_on {
            break;
        }
        let (r0, j0) = eval(&mut trials, &p0);
        println!("{label}: cost {:.4e}", half(&r0));
        for h in [1e-2, 1e-3] {
            for i in 0..np {
                let mut a = p0.clone();
                a[i] += h;
                let mut b = p0.clone();
                b[i] -= h;
                let (ra, _) = eval(&mut trials, &a);
                let (rb, _) = eval(&mut trials, &b);
                let fd: Vec<f64> = ra
                    .iter()
                    .zip(&rb)
                    .map(|(x, y)| (x - y) / (2.0 * h))
                    .collect();
                let col: Vec<f64> = (0..r0.len()).map(|r| j0[r * np + i]).collect();
                let nfd = fd.iter().map(|v| v * v).sum::<f64>().sqrt();
                let diff = fd
                    .iter()
                    .zip(&col)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let gfd: f64 = fd.iter().zip(&r0).map(|(x, y)| x * y).sum();
                let gim: f64 = col.iter().zip(&r0).map(|(x, y)| x * y).sum();
                println!(
                    "  h {h:.0e} param {i}: |fd| {nfd:.3e} |fd-imp|/|fd| {:.3e}; grad fd {gfd:.4e} implicit {gim:.4e}",
                    diff / nfd
                );
            }
        }
    }
    // the cost along the segment start -> truth
    for k in [0, 5, 10] {
        let s = k as f64 / 10.0;
        let p: Vec<f64> = start
            .iter()
            .zip(&tru)
            .map(|(a, b)| a + s * (b - a))
            .collect();
        let (r, _) = eval(&mut trials, &p);
        println!(
            "s {s:.1}: cost {:.5e}  [{}]",
            half(&r),
            stats(&mut trials, &p)
        );
    }
}

/// The six-subject natural fit's stall (docs/validation.md): at the stalled
/// point (`SMOOTH`, `ANKLE`; default the 2026-12-18 rerun's 13.42 and 1.5) one
/// subject's (`SUBJECT`, default subject5) implicit Jacobian in each weight
/// against central differences of whole solves (each cold, as the fit's
/// warm-started solves are not reproducible alone), and the sensitivity's
/// regularised knots. Needs ../shared/data/sts_sb.
fn diagnose_measured() {
    use sitstand_core::strategies::continuation::{get_weight, set_weight};
    use sitstand_core::studies::ioc::Trial;
    use sitstand_core::studies::ioc_data::subject_trial;
    use sitstand_core::studies::validate::{read_path, read_subjects};
    // EXAMPLE: ioc_sts_sb.toml (natural), ioc_sts_sb_mt.toml, ioc_sts_sb_qs.toml
    let example = std::env::var("EXAMPLE").unwrap_or("ioc_sts_sb.toml".into());
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(example);
    let sc = Scenario::load(&path).unwrap();
    let spec = sc.fit.clone().unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .map(|a| a.join("shared/data/sts_sb"))
        .find(|d| d.join("subjects.csv").exists())
        .expect("the STS_SB data");
    let id = std::env::var("SUBJECT").unwrap_or("subject5".into());
    let sub = read_subjects(&dir)
        .unwrap()
        .into_iter()
        .find(|s| s.id == id)
        .unwrap();
    let rec = read_path(&dir, &id, &spec.strategy).unwrap().unwrap();
    let mut t: Trial = subject_trial(&sc, &sub, &rec, &spec).unwrap();
    let env = |k: &str, d: f64| std::env::var(k).map_or(d, |v| v.parse().unwrap());
    let at = [env("SMOOTH", 13.4207).ln(), env("ANKLE", 1.5).ln()];
    let names = spec.identify.clone();
    let settings = lower_settings(&sitstand_core::methods::ddp::settings(sc.ddp().unwrap()));
    let data = DataWeights {
        com: spec.com_weight,
        angles: spec.angle_weight,
    };
    let tick = || {};
    let eval = |lw: &[f64]| {
        // a fresh FitProblem: cold from the template's controls every time
        let mut one = [sitstand_core::studies::ioc_data::copy_trial(&t)];
        let mut fp = FitProblem::new(&mut one, names.clone(), data, settings.clone(), &tick);
        fp.evaluate(lw).unwrap()
    };
    let (r0, j0) = eval(&at);
    let np = names.len();
    println!("{id} at {:?}: cost {:.6e}", at.map(f64::exp), half(&r0));
    for h in [3e-2, 1e-2] {
        for i in 0..np {
            let (mut a, mut b) = (at, at);
            a[i] += h;
            b[i] -= h;
            let (ra, _) = eval(&a);
            let (rb, _) = eval(&b);
            let gfd = (half(&ra) - half(&rb)) / (2.0 * h);
            let gim: f64 = (0..r0.len()).map(|r| j0[r * np + i] * r0[r]).sum();
            println!(
                "  h {h:.0e} {}: cost + {:.6e} − {:.6e}; gradient fd {gfd:.4e} implicit {gim:.4e}",
                names[i],
                half(&ra),
                half(&rb)
            );
        }
    }
    for (n, v) in names.iter().zip(&at) {
        set_weight(&mut t.setup.problem, n, v.exp(), t.w_body);
    }
    t.setup.problem.build_cost().unwrap();
    let p = &t.setup.problem;
    let mut sol = Ddp::new(p, settings.clone()).solve(&t.setup.x0, &t.setup.u0);
    let pre = weight_sensitivity(p, &sol, &[]).unwrap().stationarity;
    let stat = newton_polish(
        p,
        &t.setup.x0,
        &mut sol,
        8,
        sitstand_core::strategies::continuation::POLISH_TOLERANCE,
    )
    .unwrap();
    let dirs: Vec<_> = names
        .iter()
        .map(|n| weight_direction(p, n, t.w_body).unwrap())
        .collect();
    let s = weight_sensitivity(p, &sol, &dirs).unwrap();
    println!(
        "  {:?}, {} DDP its, stationarity {pre:.1e} → polish {stat:.1e}; active bounds {}, regularised {:?} (max {:.1e}); effort_ankle {}",
        sol.status,
        sol.iterations,
        s.active_bounds,
        s.regularised_at,
        s.max_regularisation,
        get_weight(p, "effort_ankle", t.w_body).unwrap()
    );
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("measured") {
        diagnose_measured();
    } else {
        diagnose();
    }
}
