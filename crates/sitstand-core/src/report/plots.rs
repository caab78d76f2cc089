//! SVG plots of every signal family of one or several runs (plotters, SVG backend:
//! text is SVG text, no font library needed).

use super::RunView;
use plotters::prelude::*;

/// One figure.
#[derive(Clone, Debug)]
pub struct Plot {
    /// File stem and HTML id.
    pub id: String,
    pub title: String,
    pub svg: String,
    spec: Spec,
}

impl Plot {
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
}

#[derive(Clone, Debug)]
struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    color: usize,
    dashed: bool,
}

#[derive(Clone, Debug)]
struct Band {
    lo: Vec<(f64, f64)>,
    hi: Vec<(f64, f64)>,
    color: usize,
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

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

fn draw(
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: Vec<Series>,
    bands: Vec<Band>,
    hlines: &[(f64, &str)],
    equal_aspect: bool,
) -> (String, Spec) {
    let spec = Spec {
        title: title.into(),
        x_desc: x_desc.into(),
        y_desc: y_desc.into(),
        series,
        bands,
        hlines: hlines.iter().map(|(y, l)| (*y, l.to_string())).collect(),
        equal_aspect,
    };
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
    let (w, h) = SIZE;
    let (series, bands) = (&spec.series, &spec.bands);
    let _ = root.fill(&WHITE);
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
    let Ok(mut chart) = ChartBuilder::on(&root)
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
    for (y, label) in &spec.hlines {
        let line = vec![(xr.0, *y), (xr.1, *y)];
        if let Ok(s) = chart.draw_series(DashedLineSeries::new(
            line,
            6,
            4,
            BLACK.mix(0.6).stroke_width(1),
        )) && !label.is_empty()
        {
            s.label(label.clone())
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.6)));
        }
    }
    for s in series {
        let c = COLORS[s.color % COLORS.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let style = c.stroke_width(2);
        let drawn = if s.dashed {
            chart.draw_series(DashedLineSeries::new(pts, 8, 5, style))
        } else {
            chart.draw_series(LineSeries::new(pts, style))
        };
        if let Ok(d) = drawn {
            d.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
        }
    }
    let _ = chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperRight)
        .draw();
    let _ = root.present();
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
    let multi = views.len() > 1;
    let label = |v: &RunView, c: &str| {
        if multi {
            format!("{}: {c}", v.label)
        } else {
            c.to_string()
        }
    };
    // the orthosis's shoulder torque is an input from the crutches, not a joint's
    let crutch_torque =
        first.column("tau_shoulder").is_some() && first.column("q_shoulder").is_none();
    let is_torque = move |c: &str| c.starts_with("tau_") && !(crutch_torque && c == "tau_shoulder");
    let is_device = move |c: &str| {
        matches!(c, "assist_fx" | "assist_fy" | "assist_mz" | "f_x" | "f_y")
            || (crutch_torque && c == "tau_shoulder")
    };
    type Family<'f> = (&'f str, &'f str, &'f str, &'f dyn Fn(&str) -> bool);
    let families: [Family; 6] = [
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
            "handle",
            "Robot handle (robot frame)",
            "position (m)",
            &|c| matches!(c, "handle_x" | "handle_y"),
        ),
    ];
    let mut out = vec![];
    for (id, title, unit, pick) in families {
        let cols = family(first, pick);
        if cols.is_empty() {
            continue;
        }
        let mut series = vec![];
        let mut bands = vec![];
        let mut hlines: Vec<(f64, String)> = vec![];
        for (vi, v) in views.iter().enumerate() {
            let t = v.column("time").unwrap_or_default();
            for (ci, c) in cols.iter().enumerate() {
                let Some(y) = v.column(c) else { continue };
                let color = if multi { vi * cols.len() + ci } else { ci };
                if let Some(e) = &v.ensemble {
                    let get = |suffix: &str| {
                        let j = e
                            .columns
                            .iter()
                            .position(|x| *x == format!("{c}_{suffix}"))?;
                        Some(e.rows.iter().map(|r| (r[0], r[j])).collect::<Vec<_>>())
                    };
                    if let (Some(lo), Some(hi)) = (get("min"), get("max")) {
                        bands.push(Band { lo, hi, color });
                    }
                }
                series.push(Series {
                    label: label(v, c),
                    points: t.iter().copied().zip(y).collect(),
                    color,
                    dashed: vi > 0,
                });
            }
            // torque limits, where the run has them
            if id == "torques"
                && let Some(ht) = v.summary["metrics"]["human_torques"].as_object()
            {
                for (j, h) in ht {
                    if let Some(l) = h["limit_Nm"].as_f64()
                        && l < 1e6
                    {
                        hlines.push((l, format!("±limit {j}")));
                        hlines.push((-l, String::new()));
                    }
                }
            }
            if id == "device" && v.column("f_y").is_some() {
                hlines.push((0.0, "F_y ≥ 0".into()));
            }
        }
        hlines.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1);
        let hl: Vec<(f64, &str)> = hlines.iter().map(|(y, s)| (*y, s.as_str())).collect();
        let (svg, spec) = draw(title, "time (s)", unit, series, bands, &hl, false);
        out.push(Plot {
            id: id.into(),
            title: title.into(),
            svg,
            spec,
        });
    }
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
                })
            })
            .collect();
        let (svg, spec) = draw(
            "Centre of mass path",
            "x (m)",
            "y (m)",
            series,
            vec![],
            &[],
            true,
        );
        out.push(Plot {
            id: "com_path".into(),
            title: "Centre of mass path".into(),
            svg,
            spec,
        });
    }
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
                })
            })
            .collect();
        let mut hl = vec![];
        if let Some(f) = first.foot {
            hl.push((f.heel_x, "heel"));
            hl.push((f.toe_x, "toe"));
        }
        let title = "Zero-moment point and the base of support";
        let (svg, spec) = draw(title, "time (s)", "x (m)", series, vec![], &hl, false);
        out.push(Plot {
            id: "zmp".into(),
            title: title.into(),
            svg,
            spec,
        });
    }
    out
}
