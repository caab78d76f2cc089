//! The self-contained HTML report: no network access, every asset inline.

use super::{FigureGeometry, Frame, RunView, frames, frames3d, plots, round5};
use crate::error::Result;
use serde_json::{Value, json};

/// Segment colours by body name (legs blue and orange, trunk green, arms red and
/// purple, devices grey), as the seeds' figures colour them by segment.
fn colour(body: &str) -> &'static str {
    match body {
        "shank" => "#1f77b4",
        "thigh" => "#ff7f0e",
        "trunk" => "#2ca02c",
        "upper_arm" => "#d62728",
        "forearm" => "#9467bd",
        "foot" => "#8c564b",
        _ => "#7f7f7f",
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt_value(v: &Value) -> Option<String> {
    match v {
        // counts are integers, printed as integers
        Value::Number(n) if n.is_u64() || n.is_i64() => Some(n.to_string()),
        Value::Number(n) => n.as_f64().map(|x| {
            if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e5) {
                format!("{x:.4e}")
            } else {
                format!("{x:.4}")
            }
        }),
        Value::Bool(b) => Some(b.to_string()),
        Value::String(s) => Some(esc(s)),
        Value::Object(o) if o.contains_key("min") && o.contains_key("max") => Some(format!(
            "{} / {} / {} (min / median / max)",
            fmt_value(&o["min"])?,
            fmt_value(&o["median"]).unwrap_or_default(),
            fmt_value(&o["max"])?
        )),
        _ => None,
    }
}

/// Flatten metrics two levels deep into table rows (long lists left out).
fn walk(
    prefix: &str,
    obj: &serde_json::Map<String, Value>,
    depth: usize,
    rows: &mut Vec<(String, String)>,
) {
    for (k, val) in obj {
        if k == "cost_history" || k == "qp_infeasible_at" {
            continue;
        }
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (fmt_value(val), val) {
            (Some(f), _) => rows.push((key, f)),
            (None, Value::Object(o)) if depth < 2 => walk(&key, o, depth + 1, rows),
            _ => {}
        }
    }
}

fn summary_table(v: &RunView) -> String {
    let s = &v.summary;
    let mut rows = vec![
        (
            "scenario".to_string(),
            esc(s["scenario"].as_str().unwrap_or("")),
        ),
        ("method".into(), esc(s["method"].as_str().unwrap_or(""))),
        ("status".into(), status_cell(v)),
        (
            "objective".into(),
            fmt_value(&s["objective"]).unwrap_or_else(|| "–".into()),
        ),
        (
            "iterations".into(),
            fmt_value(&s["iterations"]).unwrap_or_default(),
        ),
    ];
    if let Some(m) = s["message"].as_str() {
        rows.push(("message".into(), esc(m)));
    }
    if let Some(m) = s["metrics"].as_object() {
        walk("", m, 0, &mut rows);
    }
    let body: String = rows
        .iter()
        .map(|(k, v)| {
            format!(
                "<div class=\"k\">{}</div><div class=\"v\">{v}</div>",
                esc(k)
            )
        })
        .collect();
    format!("<div class=\"summary\">{body}</div>")
}

/// The criteria an ensemble's runs are judged by: the count key in
/// `metrics.ensemble.failures`, what meeting it means, what failing it means.
const CRITERIA: [(&str, &str, &str); 6] = [
    ("not_near_final", "end near the final pose", ""),
    (
        "sit_back",
        "do not sit back",
        "sit back (the CoM ends behind the heel)",
    ),
    (
        "step",
        "need no step",
        "would need a step (the CoM ends ahead of the toes)",
    ),
    (
        "qp_infeasible",
        "keep the allocation QP feasible",
        "meet an infeasible allocation QP",
    ),
    (
        "hyperextension",
        "avoid hyperextension",
        "hyperextend a joint",
    ),
    (
        "numerical_failure",
        "integrate without numerical failure",
        "fail numerically",
    ),
];

/// One criterion of an ensemble verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Criterion {
    /// Its count key in `metrics.ensemble.failures` (`sit_back`, `step`, …).
    pub key: String,
    /// How many of the ensemble's runs meet it.
    pub met: u64,
    /// How many fail it (`met + failed = runs`).
    pub failed: u64,
    /// The ensemble's size.
    pub runs: u64,
    /// What meeting it means ("end near the final pose").
    pub meaning: String,
    /// What failing it means, with the numbers ("64 of 200 runs end farther than …").
    pub failure: Option<String>,
}

/// A Monte Carlo run's verdict: the share of its runs meeting each criterion, from
/// `metrics.ensemble` (`None` for a run without an ensemble).
pub fn ensemble_verdict(v: &RunView) -> Option<Vec<Criterion>> {
    let e = &v.summary["metrics"]["ensemble"];
    let runs = e["runs"].as_u64()?;
    let f = e["failures"].as_object()?;
    let tol = e["final_tolerance"]
        .as_f64()
        .or_else(|| v.summary["metrics"]["final_tolerance"].as_f64())
        .map_or("the final tolerance".to_string(), |t| format!("{t} rad"));
    let out = CRITERIA
        .iter()
        .filter_map(|(key, meaning, fails)| {
            let failed = f.get(*key)?.as_u64()?.min(runs);
            let what = if *key == "not_near_final" {
                format!("end farther than {tol} from the final pose")
            } else {
                fails.to_string()
            };
            Some(Criterion {
                key: key.to_string(),
                met: runs - failed,
                failed,
                runs,
                meaning: meaning.to_string(),
                failure: (failed > 0).then(|| format!("{failed} of {runs} runs {what}")),
            })
        })
        .collect();
    Some(out)
}

/// The status, and beside it the ensemble's verdict: amber when some runs fail a criterion.
fn status_cell(v: &RunView) -> String {
    let s = format!("<b>{}</b>", esc(v.status()));
    match ensemble_verdict(v) {
        Some(c) => {
            let bad = c.iter().filter(|c| c.failed > 0).count();
            let runs = c.first().map_or(0, |c| c.runs);
            if bad > 0 {
                {
                    let what = if bad == 1 {
                        "criterion fails"
                    } else {
                        "criteria fail"
                    };
                    format!(
                        "{s} <span class=\"badge amber\">{bad} {what} in some of {runs} runs</span>"
                    )
                }
            } else {
                format!("{s} <span class=\"badge ok\">all {runs} runs meet every criterion</span>")
            }
        }
        None => s,
    }
}

/// The ensemble verdict as a block: one line per criterion, amber where some runs fail it.
fn verdict_block(v: &RunView, i: usize) -> String {
    let Some(c) = ensemble_verdict(v) else {
        return String::new();
    };
    let amber = c.iter().any(|c| c.failed > 0);
    let lines: String = c
        .iter()
        .map(|c| {
            let pct = 100.0 * c.met as f64 / c.runs.max(1) as f64;
            let (class, mark) = if c.failed > 0 { ("amber", "✗") } else { ("ok", "✓") };
            format!(
                "<li class=\"{class}\" data-criterion=\"{}\" data-met=\"{}\" data-failed=\"{}\">{mark} {} of {} runs ({pct:.0} %) {}{}</li>",
                c.key,
                c.met,
                c.failed,
                c.met,
                c.runs,
                esc(&c.meaning),
                c.failure.as_ref().map(|f| format!(": <b>{}</b>", esc(f))).unwrap_or_default()
            )
        })
        .collect();
    format!(
        "<div class=\"verdict {}\" id=\"verdict-{i}\"><b>{}: ensemble verdict</b> (status {}){}<ul>{lines}</ul></div>",
        if amber { "amber" } else { "ok" },
        esc(&v.label),
        esc(v.status()),
        if amber {
            ": some runs fail a criterion"
        } else {
            ""
        }
    )
}

/// Stick figures at fixed intervals, side by side, as one SVG.
fn snapshots(geo: &FigureGeometry, fr: &[Frame]) -> String {
    if fr.is_empty() {
        return String::new();
    }
    let t_end = fr.last().map_or(0.0, |f| f.t);
    let step = if t_end >= 4.0 {
        0.8
    } else {
        (t_end / 5.0 * 10.0).round().max(1.0) / 10.0
    };
    let mut picks = vec![];
    let mut next = 0.0;
    for f in fr {
        if f.t + 1e-9 >= next {
            picks.push(f);
            next += step;
        }
    }
    // a common scale: 1.9 m of height in 190 px
    let (px, w) = (100.0, 150.0);
    let h = 200.0;
    let mut g = String::new();
    for (i, f) in picks.iter().enumerate() {
        let ox = i as f64 * w + 0.5 * w;
        let tx = |x: f64| ox + x * px;
        let ty = |y: f64| h - 10.0 - (y - geo.floor_y) * px;
        g += &format!(
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#999\"/>",
            ox - 0.6 * w,
            ty(geo.floor_y),
            ox + 0.4 * w,
            ty(geo.floor_y)
        );
        for (k, s) in f.segments.iter().enumerate() {
            g += &format!(
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{}\" stroke-width=\"4\" stroke-linecap=\"round\"/>",
                tx(s[0]),
                ty(s[1]),
                tx(s[2]),
                ty(s[3]),
                colour(&geo.bodies[k])
            );
        }
        g += &format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3.5\" fill=\"black\"/>",
            tx(f.com[0]),
            ty(f.com[1])
        );
        g += &format!(
            "<text x=\"{ox:.1}\" y=\"14\" font-size=\"12\" text-anchor=\"middle\">t = {:.2} s</text>",
            f.t
        );
    }
    format!(
        "<svg class=\"snapshots\" width=\"{:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {:.0} {h:.0}\">{g}</svg>",
        picks.len() as f64 * w,
        picks.len() as f64 * w
    )
}

const STYLE: &str = r#"
body { font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1500px; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
.banner { padding: 0.8em 1em; font-weight: bold; font-size: 1.1em; border-radius: 4px; margin: 0.6em 0; }
.banner.fail { background: #fde2e1; border: 2px solid #d62728; color: #8b0000; }
.banner.ok { background: #e3f5e1; border: 1px solid #2ca02c; }
.summary { display: grid; grid-template-columns: repeat(3, max-content minmax(8em, max-content)); gap: 2px 14px; font-size: 0.82em; margin: 0.4em 0 1em; }
.answer { font-size: 1.0em; margin: 0.4em 0 0.6em; } .answer p { margin: 0.2em 0; }
.summary .k { color: #555; } .summary .v { font-family: monospace; }
.runs { display: flex; flex-wrap: wrap; gap: 2em; }
canvas { border: 1px solid #ccc; background: #fcfcfc; }
.controls { margin: 0.4em 0; } .controls input[type=range] { width: 420px; vertical-align: middle; }
.plots { display: flex; flex-wrap: wrap; } .plots figure { margin: 0.3em; } .plots svg { border: 1px solid #eee; }
.legend span { display: inline-block; margin-right: 1em; }
.badge { font-size: 0.9em; padding: 1px 6px; border-radius: 3px; margin-left: 0.5em; }
.badge.amber, .verdict.amber { background: #fff1d6; border: 1px solid #e69500; color: #7a4a00; }
.badge.ok, .verdict.ok { background: #e3f5e1; border: 1px solid #2ca02c; }
.verdict { padding: 0.5em 1em; border-radius: 4px; margin: 0.6em 0; font-size: 0.92em; }
.verdict ul { margin: 0.3em 0; padding-left: 1.2em; list-style: none; } .verdict li.amber { color: #8a4b00; }
.card { padding: 0.6em 1em; border-radius: 4px; margin: 0.6em 0; }
.card.ok { background: #e3f5e1; border: 1px solid #2ca02c; }
.card.amber { background: #fff1d6; border: 2px solid #e69500; color: #5a3700; }
.card.red { background: #fde2e1; border: 2px solid #d62728; color: #8b0000; }
.card .headline { font-weight: bold; font-size: 1.05em; margin-bottom: 0.3em; }
table.checks { border-collapse: collapse; font-size: 0.9em; }
table.checks td, table.checks th { padding: 2px 10px; text-align: left; border-bottom: 1px solid rgba(0,0,0,0.08); }
table.checks td.num { font-family: monospace; text-align: right; white-space: nowrap; }
table.checks tr.warn td { font-weight: bold; }
.bar { position: sticky; top: 0; background: #fff; z-index: 2; padding: 0.3em 0; border-bottom: 1px solid #ddd; }
canvas.plot { border: 1px solid #eee; background: #fff; cursor: crosshair; }
#stage3d { cursor: grab; }
"#;

/// The page script (planar and 3D animation, interactive plots, the shared time cursor).
const SCRIPT: &str = include_str!("report.js");

/// Front, side and top views of a 3D run's segments (columns `seg<k>_x0 … z1`), as
/// snapshot strips at fixed intervals.
fn views3d(v: &RunView) -> String {
    let col = |n: &str| v.table.columns.iter().position(|c| c == n);
    let mut segs = vec![];
    while let Some(c) = col(&format!("seg{}_x0", segs.len())) {
        segs.push(c);
    }
    if segs.is_empty() || v.table.rows.is_empty() {
        return String::new();
    }
    let rows = &v.table.rows;
    let t_end = rows.last().map_or(0.0, |r| r[0]);
    let step = (t_end / 5.0).max(1e-9);
    let picks: Vec<&Vec<f64>> = (0..6)
        .filter_map(|i| rows.iter().find(|r| r[0] + 1e-9 >= i as f64 * step))
        .collect();
    let colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#ff7f0e", "#1f77b4"];
    // (horizontal, vertical) world axes of each view: front looks along −x, side along z, top along −y
    let views: [(&str, usize, usize, f64); 3] = [
        ("front (z–y)", 2, 1, 1.0),
        ("side (x–y)", 0, 1, 1.0),
        ("top (x–z)", 0, 2, -1.0),
    ];
    let (w, h, px) = (150.0, 210.0, 100.0);
    let mut out = String::new();
    for (name, ha, va, vsign) in views {
        let mut g = String::new();
        for (i, r) in picks.iter().enumerate() {
            let ox = i as f64 * w + 0.5 * w;
            let (oy, vs) = if va == 1 {
                (h - 15.0, 1.0)
            } else {
                (0.5 * h, vsign)
            };
            for (k, c) in segs.iter().enumerate() {
                let (x0, y0, x1, y1) = (r[c + ha], r[c + va], r[c + 3 + ha], r[c + 3 + va]);
                g += &format!(
                    "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{}\" stroke-width=\"4\" stroke-linecap=\"round\"/>",
                    ox + x0 * px,
                    oy - vs * y0 * px,
                    ox + x1 * px,
                    oy - vs * y1 * px,
                    colours[k % colours.len()]
                );
            }
            g += &format!(
                "<text x=\"{ox:.1}\" y=\"12\" font-size=\"11\" text-anchor=\"middle\">t = {:.2} s</text>",
                r[0]
            );
        }
        out += &format!(
            "<h3>{name}</h3><svg class=\"views3d\" width=\"{:.0}\" height=\"{h:.0}\">{g}</svg>",
            picks.len() as f64 * w
        );
    }
    format!("<h2>3D views</h2>{out}")
}

/// A number of a check as the card prints it.
fn fmt_check_number(v: &Value) -> String {
    match v.as_f64() {
        Some(x) => crate::outcome::checks::fmt_number(x),
        // a non-finite value is written to JSON as null
        None => "not finite".into(),
    }
}

/// The verdict card of a run's physics checks (`summary.checks`): one row per
/// check with its value and limit, failed ones first; green when all pass,
/// amber when an answer fails some, red when the run gave no answer.
fn checks_card(v: &RunView, i: usize) -> String {
    let checks = v.checks();
    if checks.is_empty() {
        return String::new();
    }
    let passed = |c: &Value| c["passed"].as_bool().unwrap_or(false);
    let failed = checks.iter().filter(|c| !passed(c)).count();
    let class = match (failed, v.succeeded()) {
        (0, _) => "ok",
        (_, true) => "amber",
        _ => "red",
    };
    let headline = if failed == 0 {
        format!("all {} physics checks pass", checks.len())
    } else {
        format!(
            "{failed} of {} physics checks fail: {}",
            checks.len(),
            if v.succeeded() {
                "the solver's answer is not a motion to trust as it stands"
            } else {
                "and the run gave no answer"
            }
        )
    };
    let mut ordered: Vec<&Value> = checks.iter().filter(|c| !passed(c)).collect();
    ordered.extend(checks.iter().filter(|c| passed(c)));
    let rows: String = ordered
        .iter()
        .map(|c| {
            let ok = passed(c);
            let unit = esc(c["unit"].as_str().unwrap_or(""));
            let rel = if c["bound"] == "at_least" { "≥" } else { "≤" };
            format!(
                "<tr class=\"{}\" data-check=\"{}\"><td>{}</td><td>{}</td><td class=\"num\">{} {unit}</td><td class=\"num\">{rel} {} {unit}</td></tr>",
                if ok { "pass" } else { "warn" },
                esc(c["name"].as_str().unwrap_or("")),
                if ok { "✓ pass" } else { "✗ warn" },
                esc(c["what"].as_str().unwrap_or("")),
                fmt_check_number(&c["value"]),
                fmt_check_number(&c["limit"]),
            )
        })
        .collect();
    format!(
        "<div class=\"card {class}\" id=\"checks-{i}\" data-failed=\"{failed}\"><div class=\"headline\">{}: {headline} (status {})</div>\
<table class=\"checks\"><tr><th></th><th>check</th><th>value</th><th>limit</th></tr>{rows}</table></div>",
        esc(&v.label),
        esc(v.status()),
    )
}

/// The verdict cards of the physics checks, the failure banners of the runs that
/// did not succeed, and the ensemble verdicts.
fn banners(views: &[RunView]) -> String {
    let mut out = String::new();
    for (i, v) in views.iter().enumerate() {
        out += &checks_card(v, i);
        if !v.succeeded() {
            out += &format!(
                "<div class=\"banner fail\">{}: the run did not succeed (status {}): the curves below are not an answer{}</div>",
                esc(&v.label),
                esc(v.status()),
                v.summary["message"]
                    .as_str()
                    .map(|m| format!(". {}", esc(m)))
                    .unwrap_or_default()
            );
        }
        out += &verdict_block(v, i);
    }
    out
}

/// The embedded data: every run's frames (planar and 3D), its times, and every plot's curves.
fn embedded_data(views: &[RunView], runs: &[PlanarRun], plots: &[super::Plot]) -> String {
    let data = json!({
        "runs": runs.iter().zip(views).map(|((geo, fr, colours, mf), v)| json!({
            "label": v.label, "status": v.status(), "geometry": geo, "frames": fr,
            "frames3d": frames3d(v), "colours": colours, "max_force": mf,
            "time": v.column("time").unwrap_or_default().into_iter().map(round5).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "plots": plots.iter().map(|p| p.data()).collect::<Vec<_>>(),
    });
    // keep `</script>` out of the embedded JSON
    data.to_string().replace("</", "<\\/")
}

/// A run's planar stick figure: geometry, frames, segment colours, largest interaction force.
type PlanarRun = (FigureGeometry, Vec<Frame>, Vec<&'static str>, f64);

/// Each run's answer in words (`answer`), then its every metric, collapsed.
fn run_summaries(views: &[RunView]) -> String {
    views
        .iter()
        .map(|v| {
            let answer: String = super::answer::answer(&v.summary)
                .iter()
                .map(|l| format!("<p>{}</p>", esc(l)))
                .collect();
            format!(
                "<div><h2>{}</h2><div class=\"answer\">{answer}</div><details><summary>every metric</summary>{}</details></div>",
                esc(&v.label),
                summary_table(v)
            )
        })
        .collect()
}

/// The report of one or several runs.
pub fn html(views: &[RunView]) -> Result<String> {
    let mut runs: Vec<PlanarRun> = vec![];
    for v in views {
        let (geo, fr) = frames(v)?;
        let colours: Vec<&str> = geo.bodies.iter().map(|b| colour(b)).collect();
        let max_force = fr
            .iter()
            .filter_map(|f| f.force.map(|p| (p[2] * p[2] + p[3] * p[3]).sqrt()))
            .fold(0.0f64, f64::max);
        runs.push((geo, fr, colours, max_force));
    }
    let title = views
        .iter()
        .map(|v| v.label.as_str())
        .collect::<Vec<_>>()
        .join(" vs ");
    let plots = plots(views);
    let data = embedded_data(views, &runs, &plots);
    let legend: String = runs[0]
        .0
        .bodies
        .iter()
        .map(|b| format!("<span style=\"color:{}\">■ {}</span>", colour(b), esc(b)))
        .collect::<String>()
        + "<span>● CoM</span><span style=\"color:#d62728\">▲ ZMP</span><span style=\"color:#e377c2\">→ interaction force</span><span style=\"color:#17becf\">→ ground reaction</span>";
    let summaries = run_summaries(views);
    let snaps: String = runs
        .iter()
        .zip(views)
        .map(|((geo, fr, _, _), v)| format!("<h3>{}</h3>{}", esc(&v.label), snapshots(geo, fr)))
        .collect();
    let views3: String = views.iter().map(views3d).collect();
    let figs: String = plots
        .iter()
        .enumerate()
        .map(|(i, p)| {
            format!(
                "<figure id=\"plot-{}\"><canvas class=\"plot\" data-plot=\"{i}\" data-id=\"{}\" width=\"760\" height=\"340\"></canvas><noscript>{}</noscript></figure>",
                p.id, p.id, p.svg
            )
        })
        .collect();
    let status_attr = if views.iter().all(|v| v.succeeded()) {
        "ok"
    } else {
        "failed"
    };
    let verdict_attr = if views
        .iter()
        .filter_map(ensemble_verdict)
        .any(|c| c.iter().any(|c| c.failed > 0))
    {
        " data-verdict=\"amber\""
    } else {
        ""
    };
    let checks_attr = if views
        .iter()
        .flat_map(|v| v.checks())
        .any(|c| c["passed"] != true)
    {
        " data-checks=\"warn\""
    } else {
        ""
    };
    // no planar stick figure (a 3D run): no planar animation section
    let hide = |shown: bool| if shown { "" } else { " style=\"display:none\"" };
    let frames3 = views.first().map_or(0, |v| frames3d(v).len());
    let section3d = if views.iter().any(|v| !frames3d(v).is_empty()) {
        "<section id=\"view3d\"><h2>3D view</h2><div class=\"legend\"><span style=\"color:#1f77b4\">■ right shank</span><span style=\"color:#ff7f0e\">■ right thigh</span><span style=\"color:#7f7f7f\">■ pelvis</span><span style=\"color:#2ca02c\">■ head-arms-trunk</span><span style=\"color:#bcbd22\">■ left thigh</span><span style=\"color:#17becf\">■ left shank</span><span style=\"color:#9467bd\">→ force on the body at an ankle</span><span style=\"color:#8c564b\">▬ ankles</span></div>\
<canvas id=\"stage3d\" width=\"720\" height=\"560\"></canvas></section>\n"
    } else {
        ""
    };
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>sitstand report: {t}</title><style>{STYLE}</style></head>\n\
<body data-status=\"{status_attr}\"{verdict_attr}{checks_attr} data-runs=\"{n}\" data-frames=\"{frames}\" data-frames3d=\"{frames3}\">\n<h1>sitstand report: {t}</h1>\n{banners}\
<div class=\"runs\">{summaries}</div>\n<div class=\"bar controls\"><button id=\"play\">Pause</button> \
<input type=\"range\" id=\"slider\" min=\"0\" value=\"0\"> <span id=\"time\"></span> \
<label><input type=\"checkbox\" id=\"degrees\" checked> angles in degrees</label> \
<small>(hover a plot to move the time cursor)</small></div>\n\
<section{hide_planar}><h2>Animation</h2><div class=\"legend\">{legend}</div>\
<canvas id=\"stage\" width=\"720\" height=\"520\"></canvas>\n\
<h2>Snapshots</h2>{snaps}</section>\n{section3d}{views3}\n<h2>Plots</h2><div class=\"plots\">{figs}</div>\n\
<p>Units: SI (m, kg, s, N, N·m); angles in the files in radians, in the plots in degrees unless unticked. Written by sitstand {ver}.</p>\n\
<script id=\"report-data\" type=\"application/json\">{data}</script>\n<script>{SCRIPT}</script>\n</body></html>\n",
        t = esc(&title),
        n = views.len(),
        frames = runs[0].1.len(),
        banners = banners(views),
        hide_planar = hide(runs.iter().any(|r| !r.1.is_empty())),
        ver = env!("CARGO_PKG_VERSION"),
    ))
}
