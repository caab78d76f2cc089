//! SVG plots of every signal family of one or several runs (plotters, SVG backend:
//! text is SVG text, no font library needed).

use super::RunView;
use plotters::prelude::*;

/// One figure.
#[derive(Clone, Debug)]
pub struct Plot {
    /// File stem and HTML id.
    pub id: String,
    /// The caption over the figure ("Joint angles").
    pub title: String,
    /// The figure as SVG text (720 × 380 px, text as SVG text), without the
    /// namespace attribute so that it can be inlined in HTML.
    pub svg: String,
    spec: Spec,
}

fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

fn rounded(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    v.into_iter().map(super::round5).collect()
}

impl Plot {
    /// The figure's data for the report's interactive canvas, in SI units (angles in
    /// radians; `angle` tells the page it may show degrees). A time plot's series
    /// carry `y` only: their times are their run's `time`.
    pub fn data(&self) -> serde_json::Value {
        let sp = &self.spec;
        let series: Vec<serde_json::Value> = sp
            .series
            .iter()
            .map(|s| {
                let mut o = serde_json::json!({
                    "label": s.label, "colour": hex(COLORS[s.color % COLORS.len()]),
                    "dashed": s.dashed || s.color >= COLORS.len(), "run": s.run,
                    "y": rounded(s.points.iter().map(|p| p.1)),
                });
                if sp.xy {
                    o["x"] = rounded(s.points.iter().map(|p| p.0)).into();
                }
                o
            })
            .collect();
        let bands: Vec<serde_json::Value> = sp
            .bands
            .iter()
            .map(|b| {
                serde_json::json!({
                    "colour": hex(COLORS[b.color % COLORS.len()]),
                    "x": rounded(b.lo.iter().map(|p| p.0)),
                    "lo": rounded(b.lo.iter().map(|p| p.1)),
                    "hi": rounded(b.hi.iter().map(|p| p.1)),
                })
            })
            .collect();
        serde_json::json!({
            "id": self.id, "title": self.title, "x_desc": sp.x_desc, "y_desc": sp.y_desc,
            "y_desc_deg": sp.y_desc_deg, "angle": sp.y_desc_deg.is_some(), "xy": sp.xy,
            "equal_aspect": sp.equal_aspect, "series": series, "bands": bands,
            "hlines": sp.hlines.iter().map(|(y, l)| serde_json::json!({"y": y, "label": l})).collect::<Vec<_>>(),
        })
    }

    /// The figure as PNG (drawn with the bundled DejaVu Sans, no system fonts).
    pub fn png(&self) -> Option<Vec<u8>> {
        register_font();
        let (w, h) = SIZE;
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            draw_on(root, &self.spec);
        }
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(&buf, w, h, image::ColorType::Rgb8)
            .ok()?;
        Some(out)
    }
}

use image::ImageEncoder;

const SIZE: (u32, u32) = (720, 380);

/// DejaVu Sans (Bitstream Vera licence, `assets/fonts/DejaVuSans.LICENSE` in this crate), for PNG text.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

#[derive(Clone, Debug)]
struct Spec {
    title: String,
    x_desc: String,
    y_desc: String,
    series: Vec<Series>,
    bands: Vec<Band>,
    hlines: Vec<(f64, String)>,
    equal_aspect: bool,
    /// The axis label in degrees, for an angle plot (its data stay in radians).
    y_desc_deg: Option<String>,
    /// x is not time (a path): the cursor is a point on each series.
    xy: bool,
}

impl Spec {
    /// The figure as drawn: an angle plot in degrees.
    fn shown(&self) -> Spec {
        let Some(deg) = &self.y_desc_deg else {
            return self.clone();
        };
        let k = 180.0 / std::f64::consts::PI;
        let sc = |v: &[(f64, f64)]| v.iter().map(|p| (p.0, p.1 * k)).collect::<Vec<_>>();
        let mut s = self.clone();
        s.y_desc = deg.clone();
        for x in &mut s.series {
            x.points = sc(&x.points);
        }
        for b in &mut s.bands {
            b.lo = sc(&b.lo);
            b.hi = sc(&b.hi);
        }
        for h in &mut s.hlines {
            h.0 *= k;
        }
        s
    }
}

#[derive(Clone, Debug)]
struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    color: usize,
    dashed: bool,
    /// Index of the run it belongs to.
    run: usize,
}

#[derive(Clone, Debug)]
struct Band {
    lo: Vec<(f64, f64)>,
    hi: Vec<(f64, f64)>,
    color: usize,
}

/// Twelve distinct colours (Tableau 10, then navy and black): a 3D run's eleven
/// coordinates each get their own; further curves are dashed.
const COLORS: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 128),
    RGBColor(0, 0, 0),
];

/// Width of the legend column right of the plotting area (the legend never covers data).
const LEGEND_W: u32 = 190;

fn bounds(series: &[Series], bands: &[Band], hlines: &[f64]) -> ((f64, f64), (f64, f64)) {
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    let mut add = |p: &(f64, f64)| {
        if p.0.is_finite() && p.1.is_finite() {
            xs = (xs.0.min(p.0), xs.1.max(p.0));
            ys = (ys.0.min(p.1), ys.1.max(p.1));
        }
    };
    for s in series {
        s.points.iter().for_each(&mut add);
    }
    for b in bands {
        b.lo.iter().chain(&b.hi).for_each(&mut add);
    }
    for h in hlines {
        if h.is_finite() {
            ys = (ys.0.min(*h), ys.1.max(*h));
        }
    }
    if !xs.0.is_finite() {
        xs = (0.0, 1.0);
        ys = (0.0, 1.0);
    }
    let pad = |(a, b): (f64, f64)| {
        let d = (b - a).abs().max(1e-9);
        (a - 0.05 * d, b + 0.05 * d)
    };
    (pad(xs), pad(ys))
}

fn draw(spec: Spec) -> (String, Spec) {
    // plotters measures text with the registered font, for SVG too
    register_font();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw_on(root, &spec);
    }
    // inline SVG needs no namespace URL
    (
        svg.replace(" xmlns=\"http://www.w3.org/2000/svg\"", ""),
        spec,
    )
}

fn draw_on<DB: DrawingBackend>(root: DrawingArea<DB, plotters::coord::Shift>, spec: &Spec) {
    let spec = &spec.shown();
    let (w, h) = SIZE;
    let w = w - LEGEND_W;
    let (series, bands) = (&spec.series, &spec.bands);
    let hl: Vec<f64> = spec.hlines.iter().map(|l| l.0).collect();
    let (mut xr, mut yr) = bounds(series, bands, &hl);
    if spec.equal_aspect {
        // the same metres per pixel on both axes (a CoM path)
        let (pw, ph) = (w as f64 - 90.0, h as f64 - 80.0);
        let (dx, dy) = (xr.1 - xr.0, yr.1 - yr.0);
        let s = (dx / pw).max(dy / ph);
        let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
        xr = (cx - 0.5 * s * pw, cx + 0.5 * s * pw);
        yr = (cy - 0.5 * s * ph, cy + 0.5 * s * ph);
    }
    let _ = root.fill(&WHITE);
    let (area, legend_area) = root.split_horizontally(w);
    let Ok(mut chart) = ChartBuilder::on(&area)
        .caption(&spec.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(62)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
    else {
        return;
    };
    let _ = chart
        .configure_mesh()
        .x_desc(spec.x_desc.as_str())
        .y_desc(spec.y_desc.as_str())
        .light_line_style(RGBColor(235, 235, 235))
        .draw();
    for b in bands {
        let c = COLORS[b.color % COLORS.len()];
        let mut poly = b.lo.clone();
        poly.extend(b.hi.iter().rev());
        let _ = chart.draw_series(std::iter::once(Polygon::new(poly, c.mix(0.18).filled())));
    }
    let mut legend: Vec<(String, RGBColor, bool)> = vec![];
    for (y, label) in &spec.hlines {
        let line = vec![(xr.0, *y), (xr.1, *y)];
        let _ = chart.draw_series(DashedLineSeries::new(
            line,
            6,
            4,
            BLACK.mix(0.6).stroke_width(1),
        ));
        if !label.is_empty() {
            legend.push((label.clone(), RGBColor(100, 100, 100), true));
        }
    }
    for s in series {
        let c = COLORS[s.color % COLORS.len()];
        let dashed = s.dashed || s.color >= COLORS.len();
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let style = c.stroke_width(2);
        let _ = if dashed {
            chart.draw_series(DashedLineSeries::new(pts, 8, 5, style))
        } else {
            chart.draw_series(LineSeries::new(pts, style))
        };
        legend.push((s.label.clone(), c, dashed));
    }
    draw_legend(&legend_area, &legend, h);
    let _ = root.present();
}

/// The legend, in its own column right of the plot: one line per curve, smaller
/// text when there are many.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    items: &[(String, RGBColor, bool)],
    h: u32,
) {
    let n = items.len().max(1) as i32;
    let step = ((h as i32 - 50) / n).clamp(9, 18);
    let size = (step - 3).clamp(8, 13);
    for (k, (label, c, dashed)) in items.iter().enumerate() {
        let y = 40 + k as i32 * step;
        let style = c.stroke_width(2);
        let _ = if *dashed {
            area.draw(&PathElement::new(vec![(4, y), (10, y)], style))
                .and_then(|_| area.draw(&PathElement::new(vec![(14, y), (20, y)], style)))
        } else {
            area.draw(&PathElement::new(vec![(4, y), (20, y)], style))
        };
        let _ = area.draw(&Text::new(
            label.clone(),
            (26, y - size / 2 - 1),
            ("sans-serif", size).into_font().color(&BLACK),
        ));
    }
}

/// Columns of a family: `prefix<joint>` or an explicit list.
fn family(view: &RunView, pick: &dyn Fn(&str) -> bool) -> Vec<String> {
    view.table
        .columns
        .iter()
        .filter(|c| pick(c))
        .cloned()
        .collect()
}

/// Every plot of the runs (several runs: overlaid, dashed from the second on).
pub fn plots(views: &[RunView]) -> Vec<Plot> {
    let first = &views[0];
    // the orthosis's shoulder torque is an input from the crutches, not a joint's
    let crutch_torque =
        first.column("tau_shoulder").is_some() && first.column("q_shoulder").is_none();
    let is_torque = move |c: &str| c.starts_with("tau_") && !(crutch_torque && c == "tau_shoulder");
    let is_device = move |c: &str| {
        matches!(c, "assist_fx" | "assist_fy" | "assist_mz" | "f_x" | "f_y")
            || (crutch_torque && c == "tau_shoulder")
    };
    type Family<'f> = (&'f str, &'f str, &'f str, &'f dyn Fn(&str) -> bool);
    let families: [Family; 7] = [
        ("angles", "Joint angles", "angle (rad)", &|c| {
            c.starts_with("q_")
        }),
        (
            "velocities",
            "Joint velocities",
            "angular velocity (rad/s)",
            &|c| c.starts_with("qd_"),
        ),
        ("torques", "Joint torques", "torque (N·m)", &is_torque),
        (
            "device",
            "Device and assistive wrench",
            "force (N), moment (N·m)",
            &is_device,
        ),
        ("ground", "Ground reaction on the body", "force (N)", &|c| {
            c.starts_with("grf_")
        }),
        (
            "ankle_forces",
            "Forces at the ankles (3D)",
            "force (N)",
            &|c| {
                matches!(
                    c,
                    "left_fx" | "left_fy" | "left_fz" | "right_fx" | "right_fy" | "right_fz"
                )
            },
        ),
        (
            "handle",
            "Robot handle (robot frame)",
            "position (m)",
            &|c| matches!(c, "handle_x" | "handle_y"),
        ),
    ];
    let mut out = vec![];
    for (id, title, unit, pick) in families {
        let cols = family(first, pick);
        if !cols.is_empty() {
            out.push(time_plot(views, id, title, unit, &cols));
        }
    }
    out.extend(com_path(views));
    out.extend(zmp_plot(views));
    out
}

/// Plot `id`: the columns `cols` (those of the first run) of every run against
/// time, a curve per column and run (its own colour; dashed from the second run
/// on), the min–max band of a run's ensemble, and the run's reference lines.
fn time_plot(views: &[RunView], id: &str, title: &str, unit: &str, cols: &[String]) -> Plot {
    let multi = views.len() > 1;
    let mut series = vec![];
    let mut bands = vec![];
    let mut hlines: Vec<(f64, String)> = vec![];
    for (vi, v) in views.iter().enumerate() {
        let t = v.column("time").unwrap_or_default();
        for (ci, c) in cols.iter().enumerate() {
            let Some(y) = v.column(c) else { continue };
            let color = if multi { vi * cols.len() + ci } else { ci };
            bands.extend(ensemble_band(v, c, color));
            series.push(Series {
                label: if multi {
                    format!("{}: {c}", v.label)
                } else {
                    c.to_string()
                },
                points: t.iter().copied().zip(y).collect(),
                color,
                dashed: vi > 0,
                run: vi,
            });
        }
        hlines.extend(reference_lines(v, id));
    }
    hlines.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1);
    let deg = match id {
        "angles" => Some("angle (°)".to_string()),
        "velocities" => Some("angular velocity (°/s)".to_string()),
        _ => None,
    };
    let (svg, spec) = draw(Spec {
        title: title.into(),
        x_desc: "time (s)".into(),
        y_desc: unit.into(),
        series,
        bands,
        hlines,
        equal_aspect: false,
        y_desc_deg: deg,
        xy: false,
    });
    Plot {
        id: id.into(),
        title: title.into(),
        svg,
        spec,
    }
}

/// The band between an ensemble's `<c>_min` and `<c>_max` over time, where the
/// run has an ensemble with both.
fn ensemble_band(v: &RunView, c: &str, color: usize) -> Option<Band> {
    let e = v.ensemble.as_ref()?;
    let get = |suffix: &str| {
        let j = e
            .columns
            .iter()
            .position(|x| *x == format!("{c}_{suffix}"))?;
        Some(e.rows.iter().map(|r| (r[0], r[j])).collect::<Vec<_>>())
    };
    match (get("min"), get("max")) {
        (Some(lo), Some(hi)) => Some(Band { lo, hi, color }),
        _ => None,
    }
}

/// The horizontal lines of plot `id` for run `v`, as (value, legend; empty for
/// none): the torque limits ±|τ|max (N·m) where the run has them (below 10⁶),
/// and the orthosis's `F_y ≥ 0` on the device plot.
fn reference_lines(v: &RunView, id: &str) -> Vec<(f64, String)> {
    let mut hlines = vec![];
    if id == "torques"
        && let Some(ht) = v.summary["metrics"]["human_torques"].as_object()
    {
        for (j, h) in ht {
            if let Some(l) = h["limit_Nm"].as_f64()
                && l < 1e6
            {
                hlines.push((l, format!("±limit {j}")));
                hlines.push((-l, String::new()));
            } else if let Some([lo, hi]) = h["limit_Nm"].as_array().map(|a| {
                let f = |i: usize| a.get(i).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
                [f(0), f(1)]
            }) {
                // a bound of each sign of its own (`[subject.limits]` torque = [min, max])
                if lo.abs() < 1e6 {
                    hlines.push((lo, format!("limit {j}")));
                }
                if hi.abs() < 1e6 {
                    hlines.push((
                        hi,
                        if lo.abs() < 1e6 {
                            String::new()
                        } else {
                            format!("limit {j}")
                        },
                    ));
                }
            }
        }
    }
    if id == "device" && v.column("f_y").is_some() {
        hlines.push((0.0, "F_y ≥ 0".into()));
    }
    hlines
}

/// The CoM path in the sagittal plane, where the runs have one.
fn com_path(views: &[RunView]) -> Option<Plot> {
    let first = &views[0];
    let multi = views.len() > 1;
    // CoM path in the sagittal plane
    if first.column("com_x").is_some() {
        let series: Vec<Series> = views
            .iter()
            .enumerate()
            .filter_map(|(vi, v)| {
                let (x, y) = (v.column("com_x")?, v.column("com_y")?);
                Some(Series {
                    label: if multi { v.label.clone() } else { "CoM".into() },
                    points: x.into_iter().zip(y).collect(),
                    color: vi,
                    dashed: vi > 0,
                    run: vi,
                })
            })
            .collect();
        let (svg, spec) = draw(Spec {
            title: "Centre of mass path".into(),
            x_desc: "x (m)".into(),
            y_desc: "y (m)".into(),
            series,
            bands: vec![],
            hlines: vec![],
            equal_aspect: true,
            y_desc_deg: None,
            xy: true,
        });
        return Some(Plot {
            id: "com_path".into(),
            title: "Centre of mass path".into(),
            svg,
            spec,
        });
    }
    None
}

/// The ZMP against the base of support, where the runs have one.
fn zmp_plot(views: &[RunView]) -> Option<Plot> {
    let first = &views[0];
    let multi = views.len() > 1;
    // ZMP against the base of support
    if first.column("zmp_x").is_some() {
        let series: Vec<Series> = views
            .iter()
            .enumerate()
            .filter_map(|(vi, v)| {
                Some(Series {
                    label: if multi {
                        format!("{}: ZMP", v.label)
                    } else {
                        "ZMP".into()
                    },
                    points: v
                        .column("time")?
                        .into_iter()
                        .zip(v.column("zmp_x")?)
                        .collect(),
                    color: vi,
                    dashed: vi > 0,
                    run: vi,
                })
            })
            .collect();
        let mut hl = vec![];
        if let Some(f) = first.foot {
            hl.push((f.heel_x, "heel".to_string()));
            hl.push((f.toe_x, "toe".to_string()));
        }
        let title = "Zero-moment point and the base of support";
        let (svg, spec) = draw(Spec {
            title: title.into(),
            x_desc: "time (s)".into(),
            y_desc: "x (m)".into(),
            series,
            bands: vec![],
            hlines: hl,
            equal_aspect: false,
            y_desc_deg: None,
            xy: false,
        });
        return Some(Plot {
            id: "zmp".into(),
            title: title.into(),
            svg,
            spec,
        });
    }
    None
}
