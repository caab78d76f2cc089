//! The cohort report of a sweep (`report.html` beside `cohort.csv`): the cases'
//! statuses, the distributions of the objective and of each joint's peak torque
//! by variant, and each subject's objective across the variants (a line per
//! subject, and a table with the ratio to the first variant).
//!
//! Hand-written SVG (strip plots, text left to the browser): a few hundred dots
//! per figure need no plotting library, and the bytes depend on the rows alone.

use super::{CaseRow, answered};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A group of the strip plot: its label and `(subject, value)` points.
struct Group {
    label: String,
    points: Vec<(String, f64)>,
}

/// Ticks of a linear or log axis over `[lo, hi]`, as (value, label).
fn ticks(lo: f64, hi: f64, log: bool) -> Vec<(f64, String)> {
    if log {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        return (a..=b).map(|e| (10f64.powi(e), format!("1e{e}"))).collect();
    }
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            (v, format!("{}", (v * 1e6).round() / 1e6))
        })
        .collect()
}

/// Size of a strip plot and its margins (px): the plotting area is
/// `[LEFT, W − RIGHT] × [TOP, H − BOTTOM]`.
const W: f64 = 720.0;
const H: f64 = 300.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 30.0;
const BOTTOM: f64 = 60.0;

/// Where a strip plot puts a value and a group: the value axis `[lo, hi]`
/// (logarithmic or linear) and the width `gw` of a group's column (px).
struct Layout {
    lo: f64,
    hi: f64,
    log: bool,
    gw: f64,
}

impl Layout {
    /// The axis over the finite values `all` (not empty) and `n_groups` columns:
    /// a log axis of whole decades when the values are positive and spread over
    /// more than 20×, else their range padded by 5 %.
    fn new(all: &[f64], n_groups: usize) -> Layout {
        let (mut lo, mut hi) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        let log = lo > 0.0 && hi / lo > 20.0;
        if log {
            (lo, hi) = (
                10f64.powf(lo.log10().floor()),
                10f64.powf(hi.log10().ceil()),
            );
        } else {
            let pad = ((hi - lo) * 0.05).max(hi.abs() * 1e-3).max(1e-9);
            (lo, hi) = (lo - pad, hi + pad);
        }
        let gw = (W - LEFT - RIGHT) / n_groups as f64;
        Layout { lo, hi, log, gw }
    }

    /// The pixel row of value `v` (down from the top).
    fn y(&self, v: f64) -> f64 {
        let (lo, hi) = (self.lo, self.hi);
        let s = if self.log {
            (v.log10() - lo.log10()) / (hi.log10() - lo.log10())
        } else {
            (v - lo) / (hi - lo)
        };
        TOP + (1.0 - s) * (H - TOP - BOTTOM)
    }

    /// The pixel column of the centre of group `g`.
    fn centre(&self, g: usize) -> f64 {
        LEFT + self.gw * (g as f64 + 0.5)
    }

    /// The pixel column of the `k`-th of `n` subjects in group `g`: spread over
    /// the middle 40 % of the group's column, so a subject keeps its place.
    fn x(&self, g: usize, k: usize, n: usize) -> f64 {
        let off = if n > 1 {
            k as f64 / (n - 1) as f64 - 0.5
        } else {
            0.0
        };
        self.centre(g) + off * self.gw * 0.4
    }
}

/// Every subject of the groups, in order of first appearance: its place in a group.
fn subjects_in_order(groups: &[Group]) -> Vec<&str> {
    let mut subjects: Vec<&str> = vec![];
    for g in groups {
        for (s, _) in &g.points {
            if !subjects.contains(&s.as_str()) {
                subjects.push(s);
            }
        }
    }
    subjects
}

/// The median of finite values (sorted in place); `None` for none.
fn median(vals: &mut [f64]) -> Option<f64> {
    if vals.is_empty() {
        return None;
    }
    vals.sort_by(f64::total_cmp);
    let m = vals.len();
    Some(if m % 2 == 1 {
        vals[m / 2]
    } else {
        0.5 * (vals[m / 2 - 1] + vals[m / 2])
    })
}

/// The horizontal grid lines and their labels, and the unit along the value axis.
fn push_axis(svg: &mut String, layout: &Layout, unit: &str) {
    for (v, label) in ticks(layout.lo, layout.hi, layout.log) {
        let yy = layout.y(v);
        svg.push_str(&format!(
            "<line x1=\"{LEFT}\" x2=\"{}\" y1=\"{yy:.1}\" y2=\"{yy:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{label}</text>",
            W - RIGHT,
            LEFT - 6.0,
            yy + 4.0
        ));
    }
    svg.push_str(&format!(
        "<text x=\"16\" y=\"{:.1}\" transform=\"rotate(-90 16 {:.1})\" text-anchor=\"middle\">{}</text>",
        (TOP + H - BOTTOM) / 2.0,
        (TOP + H - BOTTOM) / 2.0,
        esc(unit)
    ));
}

/// The dots of a plot, each subject at its own place in every group.
struct Dots<'a> {
    layout: Layout,
    groups: &'a [Group],
    subjects: Vec<&'a str>,
}

impl Dots<'_> {
    /// Where subject `s`'s dot in group `gi` is drawn (px), if it has a finite value there.
    fn at(&self, gi: usize, s: &str) -> Option<(f64, f64)> {
        let n = self.subjects.len();
        self.groups[gi]
            .points
            .iter()
            .find(|p| p.0 == s && p.1.is_finite())
            .map(|p| {
                let k = self.subjects.iter().position(|t| *t == s).unwrap_or(0);
                (self.layout.x(gi, k, n), self.layout.y(p.1))
            })
    }

    /// A line from each subject's dot to its dot in the next group.
    fn push_connections(&self, svg: &mut String) {
        for s in &self.subjects {
            for gi in 1..self.groups.len() {
                if let (Some(a), Some(b)) = (self.at(gi - 1, s), self.at(gi, s)) {
                    svg.push_str(&format!(
                        "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#9ab\" stroke-width=\"1\"/>",
                        a.0, a.1, b.0, b.1
                    ));
                }
            }
        }
    }

    /// Group `gi`: its label under the axis, its dots (the subject and value on
    /// hover) and a red bar at its median.
    fn push_group(&self, svg: &mut String, gi: usize) {
        let (g, layout) = (&self.groups[gi], &self.layout);
        svg.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            layout.centre(gi),
            H - BOTTOM + 18.0,
            esc(&g.label)
        ));
        for (s, v) in &g.points {
            if let Some((px, py)) = self.at(gi, s) {
                svg.push_str(&format!(
                    "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"3.5\" fill=\"#1f77b4\"><title>{}: {}</title></circle>",
                    esc(s),
                    v
                ));
            }
        }
        let mut vals: Vec<f64> = g
            .points
            .iter()
            .map(|p| p.1)
            .filter(|v| v.is_finite())
            .collect();
        if let Some(med) = median(&mut vals) {
            let (cx, gw) = (layout.centre(gi), layout.gw);
            svg.push_str(&format!(
                "<line x1=\"{:.1}\" x2=\"{:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#d62728\" stroke-width=\"2\"><title>median {med}</title></line>",
                cx - gw * 0.3,
                cx + gw * 0.3,
                layout.y(med),
                layout.y(med)
            ));
        }
    }
}

/// A strip plot: one column of dots per group; with `connect`, a line joins each
/// subject's dots in adjacent groups (the effect of a variant per subject).
fn strip(title: &str, unit: &str, groups: &[Group], connect: bool) -> String {
    let all: Vec<f64> = groups
        .iter()
        .flat_map(|g| g.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .collect();
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"sans-serif\" font-size=\"11\">\
         <text x=\"{}\" y=\"18\" text-anchor=\"middle\" font-size=\"13\">{}</text>",
        W / 2.0,
        esc(title)
    );
    if all.is_empty() || groups.is_empty() {
        svg.push_str(
            "<text x=\"360\" y=\"150\" text-anchor=\"middle\">no answered case</text></svg>",
        );
        return svg;
    }
    let layout = Layout::new(&all, groups.len());
    push_axis(&mut svg, &layout, unit);
    let dots = Dots {
        layout,
        groups,
        subjects: subjects_in_order(groups),
    };
    if connect {
        dots.push_connections(&mut svg);
    }
    for gi in 0..groups.len() {
        dots.push_group(&mut svg, gi);
    }
    svg.push_str("</svg>");
    svg
}

/// The groups of a plot: one per (impairment, variant) in the rows' order, the
/// answered cases' values of `f`.
fn groups(rows: &[CaseRow], f: impl Fn(&CaseRow) -> Option<f64>) -> Vec<Group> {
    let mut out: Vec<(String, String, Group)> = vec![];
    let mut counts: Vec<(usize, usize)> = vec![];
    let several = rows.iter().any(|r| r.impairment != rows[0].impairment);
    for r in rows {
        let i = match out
            .iter()
            .position(|(imp, var, _)| *imp == r.impairment && *var == r.variant)
        {
            Some(i) => i,
            None => {
                let label = if several {
                    format!("{} / {}", r.impairment, r.variant)
                } else {
                    r.variant.clone()
                };
                out.push((
                    r.impairment.clone(),
                    r.variant.clone(),
                    Group {
                        label,
                        points: vec![],
                    },
                ));
                counts.push((0, 0));
                out.len() - 1
            }
        };
        counts[i].1 += 1;
        if answered(r) {
            counts[i].0 += 1;
            if let Some(v) = f(r) {
                out[i].2.points.push((r.subject.clone(), v));
            }
        }
    }
    // the label says how many of the group's cases have an answer
    out.into_iter()
        .zip(counts)
        .map(|((_, _, mut g), (a, n))| {
            g.label = format!("{} ({a} of {n} answered)", g.label);
            g
        })
        .collect()
}

/// The statuses by variant, as an HTML table.
fn status_table(rows: &[CaseRow]) -> String {
    let mut statuses: Vec<&str> = vec![];
    let mut keys: Vec<(&str, &str)> = vec![];
    for r in rows {
        if !statuses.contains(&r.status.as_str()) {
            statuses.push(&r.status);
        }
        if !keys.contains(&(r.impairment.as_str(), r.variant.as_str())) {
            keys.push((&r.impairment, &r.variant));
        }
    }
    let mut s = String::from("<table><tr><th>impairment</th><th>variant</th>");
    for st in &statuses {
        s.push_str(&format!("<th>{}</th>", esc(st)));
    }
    s.push_str("</tr>");
    for (imp, var) in &keys {
        s.push_str(&format!("<tr><td>{}</td><td>{}</td>", esc(imp), esc(var)));
        for st in &statuses {
            let n = rows
                .iter()
                .filter(|r| r.impairment == *imp && r.variant == *var && r.status == *st)
                .count();
            s.push_str(&format!("<td>{n}</td>"));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    s
}

/// Each subject's objective per (impairment, variant), and its ratio to the
/// first variant of the same impairment.
fn subject_table(rows: &[CaseRow]) -> String {
    let mut keys: Vec<(&str, &str)> = vec![];
    let mut subjects: Vec<&str> = vec![];
    for r in rows {
        if !keys.contains(&(r.impairment.as_str(), r.variant.as_str())) {
            keys.push((&r.impairment, &r.variant));
        }
        if !subjects.contains(&r.subject.as_str()) {
            subjects.push(&r.subject);
        }
    }
    let mut s = String::from("<table><tr><th>subject</th>");
    for (imp, var) in &keys {
        s.push_str(&format!("<th>{} / {}</th>", esc(imp), esc(var)));
    }
    s.push_str("</tr>");
    for sub in &subjects {
        s.push_str(&format!("<tr><td>{}</td>", esc(sub)));
        for (imp, var) in &keys {
            let find = |v: &str| {
                rows.iter()
                    .find(|r| r.subject == *sub && r.impairment == *imp && r.variant == v)
            };
            let first = keys
                .iter()
                .find(|k| k.0 == *imp)
                .map(|k| k.1)
                .unwrap_or(var);
            let cell = match find(var) {
                Some(r) if answered(r) => {
                    let o = r.objective.unwrap_or(f64::NAN);
                    let base = find(first)
                        .filter(|b| answered(b))
                        .and_then(|b| b.objective);
                    let ratio = match base {
                        Some(b) if *var != first && b != 0.0 => format!(" (×{:.3})", o / b),
                        _ => String::new(),
                    };
                    format!("{o:.6e}{ratio}")
                }
                Some(r) => format!("<span class=\"bad\">{}</span>", esc(&r.status)),
                None => "–".into(),
            };
            s.push_str(&format!("<td>{cell}</td>"));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    s
}

/// The cohort report: a self-contained HTML page.
pub fn html(rows: &[CaseRow]) -> String {
    let mut body = String::new();
    body.push_str(&format!(
        "<h1>Cohort sweep: {} cases</h1><p>{} answered. Dots: answered cases (converged or completed, with or without warnings); red bar: the median. Hover a dot for its subject and value.</p>",
        rows.len(),
        rows.iter().filter(|r| answered(r)).count()
    ));
    body.push_str("<h2>Statuses</h2>");
    body.push_str(&status_table(rows));
    body.push_str("<h2>Objective per subject and variant</h2>");
    body.push_str(&strip(
        "objective (lines: one subject across the variants)",
        "objective",
        &groups(rows, |r| r.objective),
        true,
    ));
    body.push_str(&subject_table(rows));
    body.push_str("<h2>Peak joint torques</h2>");
    let joints = rows.first().map_or(vec![], |r| r.joints.clone());
    for (j, name) in joints.iter().enumerate() {
        let g = groups(rows, |r| r.peak_abs_tau_nm.get(j).copied().flatten());
        if g.iter().any(|g| !g.points.is_empty()) {
            body.push_str(&strip(&format!("peak |τ| {name}"), "N·m", &g, true));
        }
    }
    let assist = groups(rows, |r| r.peak_assist_force_n);
    if assist.iter().any(|g| !g.points.is_empty()) {
        body.push_str("<h2>Assistance</h2>");
        body.push_str(&strip("peak assistance force |F|", "N", &assist, true));
    }
    body.push_str("<h2>Duration</h2>");
    body.push_str(&strip(
        "movement time",
        "s",
        &groups(rows, |r| r.duration_s),
        true,
    ));
    format!(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>sitstand cohort sweep</title>\
         <style>body{{font-family:sans-serif;margin:2em;max-width:60em}}table{{border-collapse:collapse;margin:1em 0}}\
         td,th{{border:1px solid #ccc;padding:2px 8px;text-align:right}}.bad{{color:#b00}}svg{{display:block;margin:1em 0}}</style>\
         </head><body>{body}</body></html>\n"
    )
}
