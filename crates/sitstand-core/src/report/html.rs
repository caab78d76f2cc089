//! The self-contained HTML report: no network access, every asset inline.

use super::{FigureGeometry, Frame, RunView, frames, plots};
use crate::error::Result;
use serde_json::{Value, json};

/// Segment colours by body name (legs blue and orange, trunk green, arms red and
/// purple, devices grey), as the seeds' figures colour them by segment.
fn colour(body: &str) -> &'static str {
    match body {
        "shank" => "#1f77b4",
        "thigh" => "#ff7f0e",
        "hat" | "trunk" | "head_trunk" => "#2ca02c",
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
        ("status".into(), format!("<b>{}</b>", esc(v.status()))),
        (
            "objective".into(),
            fmt_value(&s["objective"]).unwrap_or_else(|| "–".into()),
        ),
        (
            "iterations".into(),
            fmt_value(&s["iterations"]).unwrap_or_default(),
        ),
    ];
    if let Some(t) = v.timing.as_ref().and_then(|t| t["solve_seconds"].as_f64()) {
        rows.push(("solve time".into(), format!("{:.1} ms", t * 1e3)));
    }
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
.summary .k { color: #555; } .summary .v { font-family: monospace; }
.runs { display: flex; flex-wrap: wrap; gap: 2em; }
canvas { border: 1px solid #ccc; background: #fcfcfc; }
.controls { margin: 0.4em 0; } .controls input[type=range] { width: 420px; vertical-align: middle; }
.plots { display: flex; flex-wrap: wrap; } .plots figure { margin: 0.3em; } .plots svg { border: 1px solid #eee; }
.legend span { display: inline-block; margin-right: 1em; }
"#;

const SCRIPT: &str = r#"
(function () {
  window.onerror = function (msg) { document.body.dataset.jsError = String(msg); };
  var data = JSON.parse(document.getElementById('report-data').textContent);
  var canvas = document.getElementById('stage');
  var ctx = canvas.getContext('2d');
  var slider = document.getElementById('slider');
  var play = document.getElementById('play');
  var label = document.getElementById('time');
  var runs = data.runs;
  var tEnd = 0;
  runs.forEach(function (r) { if (r.frames.length) tEnd = Math.max(tEnd, r.frames[r.frames.length - 1].t); });
  // a common view box over every run
  var xs = [], ys = [];
  runs.forEach(function (r) {
    r.frames.forEach(function (f) { f.segments.forEach(function (s) { xs.push(s[0], s[2]); ys.push(s[1], s[3]); }); });
    ys.push(r.geometry.floor_y);
    if (r.geometry.foot) xs.push(r.geometry.foot[0], r.geometry.foot[1]);
  });
  if (!xs.length) { xs = [-1, 1]; ys = [0, 2]; }
  var xmin = Math.min.apply(null, xs) - 0.35, xmax = Math.max.apply(null, xs) + 0.35;
  var ymin = Math.min.apply(null, ys) - 0.05, ymax = Math.max.apply(null, ys) + 0.15;
  var scale = Math.min(canvas.width / (xmax - xmin), canvas.height / (ymax - ymin));
  function X(x) { return (x - xmin) * scale; }
  function Y(y) { return canvas.height - (y - ymin) * scale; }
  function frameAt(r, t) {
    var f = r.frames, lo = 0, hi = f.length - 1;
    if (!f.length) return null;
    if (t >= f[hi].t) return f[hi];
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (f[mid].t <= t) lo = mid; else hi = mid; }
    return f[lo];
  }
  var drawn = 0;
  function draw(t) {
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    runs.forEach(function (r, i) {
      var g = r.geometry;
      ctx.globalAlpha = i === 0 ? 1.0 : 0.55;
      ctx.strokeStyle = '#777'; ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(0, Y(g.floor_y)); ctx.lineTo(canvas.width, Y(g.floor_y)); ctx.stroke();
      if (g.chair && i === 0) {
        ctx.fillStyle = '#d9cbb3';
        ctx.fillRect(X(g.chair[0]), Y(g.chair[2]), X(g.chair[1]) - X(g.chair[0]), 6);
        ctx.fillRect(X(g.chair[1]) - 4, Y(g.chair[2] + 0.45), 4, Y(g.floor_y) - Y(g.chair[2] + 0.45));
        ctx.fillRect(X(g.chair[0]), Y(g.chair[2]), 4, Y(g.floor_y) - Y(g.chair[2]));
      }
      if (g.foot) {
        ctx.strokeStyle = '#8c564b'; ctx.lineWidth = 6;
        ctx.beginPath(); ctx.moveTo(X(g.foot[0]), Y(g.floor_y)); ctx.lineTo(X(g.foot[1]), Y(g.floor_y)); ctx.stroke();
      }
      var f = frameAt(r, t);
      if (!f) return;
      f.segments.forEach(function (s, k) {
        ctx.strokeStyle = r.colours[k]; ctx.lineWidth = 7; ctx.lineCap = 'round';
        ctx.beginPath(); ctx.moveTo(X(s[0]), Y(s[1])); ctx.lineTo(X(s[2]), Y(s[3])); ctx.stroke();
        ctx.fillStyle = '#333'; ctx.beginPath(); ctx.arc(X(s[0]), Y(s[1]), 3.5, 0, 7); ctx.fill();
      });
      ctx.fillStyle = 'black'; ctx.beginPath(); ctx.arc(X(f.com[0]), Y(f.com[1]), 6, 0, 7); ctx.fill();
      if (f.zmp !== null) {
        ctx.fillStyle = '#d62728';
        ctx.beginPath(); ctx.moveTo(X(f.zmp), Y(g.floor_y)); ctx.lineTo(X(f.zmp) - 7, Y(g.floor_y) + 12); ctx.lineTo(X(f.zmp) + 7, Y(g.floor_y) + 12); ctx.fill();
      }
      if (f.force) {
        var k = 0.4 / Math.max(r.max_force, 1e-9);
        var x0 = X(f.force[0]), y0 = Y(f.force[1]);
        var x1 = X(f.force[0] + k * f.force[2]), y1 = Y(f.force[1] + k * f.force[3]);
        ctx.strokeStyle = '#e377c2'; ctx.lineWidth = 3;
        ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
        var a = Math.atan2(y1 - y0, x1 - x0);
        ctx.beginPath(); ctx.moveTo(x1, y1);
        ctx.lineTo(x1 - 10 * Math.cos(a - 0.4), y1 - 10 * Math.sin(a - 0.4));
        ctx.lineTo(x1 - 10 * Math.cos(a + 0.4), y1 - 10 * Math.sin(a + 0.4));
        ctx.closePath(); ctx.fillStyle = '#e377c2'; ctx.fill();
      }
    });
    ctx.globalAlpha = 1.0;
    label.textContent = 't = ' + t.toFixed(2) + ' s';
    drawn += 1;
    document.body.dataset.framesDrawn = String(drawn);
  }
  var playing = true, t = 0, last = null;
  slider.max = String(tEnd); slider.step = String(tEnd / 500 || 0.01);
  slider.oninput = function () { t = parseFloat(slider.value); draw(t); };
  play.onclick = function () { playing = !playing; play.textContent = playing ? 'Pause' : 'Play'; last = null; };
  function tick(now) {
    if (playing) {
      if (last !== null) { t += (now - last) / 1000; if (t > tEnd + 0.8) t = 0; }
      last = now;
      var shown = Math.min(t, tEnd);
      slider.value = String(shown); draw(shown);
    }
    window.requestAnimationFrame(tick);
  }
  draw(0);
  window.requestAnimationFrame(tick);
})();
"#;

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

/// The report of one or several runs.
pub fn html(views: &[RunView]) -> Result<String> {
    let mut runs = vec![];
    for v in views {
        let (geo, fr) = frames(v)?;
        let colours: Vec<&str> = geo.bodies.iter().map(|b| colour(b)).collect();
        let max_force = fr
            .iter()
            .filter_map(|f| f.force.map(|p| (p[2] * p[2] + p[3] * p[3]).sqrt()))
            .fold(0.0f64, f64::max);
        runs.push((v, geo, fr, colours, max_force));
    }
    let title = views
        .iter()
        .map(|v| v.label.as_str())
        .collect::<Vec<_>>()
        .join(" vs ");
    let mut banners = String::new();
    for v in views {
        if !v.succeeded() {
            banners += &format!(
                "<div class=\"banner fail\">{}: the run did not succeed (status {}): the curves below are not an answer{}</div>",
                esc(&v.label),
                esc(v.status()),
                v.summary["message"]
                    .as_str()
                    .map(|m| format!(". {}", esc(m)))
                    .unwrap_or_default()
            );
        }
    }
    let data = json!({
        "runs": runs.iter().map(|(v, geo, fr, colours, mf)| json!({
            "label": v.label, "status": v.status(), "geometry": geo, "frames": fr,
            "colours": colours, "max_force": mf,
        })).collect::<Vec<_>>()
    });
    // keep `</script>` out of the embedded JSON
    let data = data.to_string().replace("</", "<\\/");
    let legend: String = runs[0]
        .1
        .bodies
        .iter()
        .map(|b| format!("<span style=\"color:{}\">■ {}</span>", colour(b), esc(b)))
        .collect::<String>()
        + "<span>● CoM</span><span style=\"color:#d62728\">▲ ZMP</span><span style=\"color:#e377c2\">→ interaction force</span>";
    let summaries: String = views
        .iter()
        .map(|v| format!("<div><h2>{}</h2>{}</div>", esc(&v.label), summary_table(v)))
        .collect();
    let snaps: String = runs
        .iter()
        .map(|(v, geo, fr, _, _)| format!("<h3>{}</h3>{}", esc(&v.label), snapshots(geo, fr)))
        .collect();
    let views3: String = views.iter().map(views3d).collect();
    let figs: String = plots(views)
        .iter()
        .map(|p| format!("<figure id=\"plot-{}\">{}</figure>", p.id, p.svg))
        .collect();
    let status_attr = if views.iter().all(|v| v.succeeded()) {
        "ok"
    } else {
        "failed"
    };
    // no planar stick figure (a 3D run): no animation section
    let animated = runs.iter().any(|r| !r.2.is_empty());
    let hide = if animated {
        ""
    } else {
        " style=\"display:none\""
    };
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>sitstand report: {t}</title><style>{STYLE}</style></head>\n\
<body data-status=\"{status_attr}\" data-runs=\"{n}\" data-frames=\"{frames}\">\n<h1>sitstand report: {t}</h1>\n{banners}\
<div class=\"runs\">{summaries}</div>\n<section{hide}><h2>Animation</h2><div class=\"legend\">{legend}</div>\
<canvas id=\"stage\" width=\"720\" height=\"520\"></canvas>\n<div class=\"controls\"><button id=\"play\">Pause</button> \
<input type=\"range\" id=\"slider\" min=\"0\" value=\"0\"> <span id=\"time\"></span></div>\n\
<h2>Snapshots</h2>{snaps}</section>\n{views3}\n<h2>Plots</h2><div class=\"plots\">{figs}</div>\n\
<p>Units: SI (m, kg, s, N, N·m), angles in radians. Written by sitstand {ver}.</p>\n\
<script id=\"report-data\" type=\"application/json\">{data}</script>\n<script>{SCRIPT}</script>\n</body></html>\n",
        t = esc(&title),
        n = views.len(),
        frames = runs[0].2.len(),
        ver = env!("CARGO_PKG_VERSION"),
    ))
}
