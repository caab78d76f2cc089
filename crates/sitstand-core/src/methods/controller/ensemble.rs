//! The Monte Carlo ensemble: plant parameters drawn from a Latin hypercube
//! about the nominal, every run closed-loop in parallel, and the statistics.

use super::{Failures, LoopConfig, Outcome, Plan, RunMetrics, RunRecord, SIGNALS, closed_loop};
use crate::control::feedback_linearization::TrackingController;
use crate::dynamics::three_link::ThreeLink;
use crate::io::csv::Table;
use crate::io::scenario::{LcCenter, MonteCarloSpec};
use crate::model::presets::{NARVAEZ_2017, NARVAEZ_2017_UNCERTAINTY, ThreeLinkParams};
use crate::outcome::Progress;
use crate::sampling::latin_hypercube;
use rayon::prelude::*;
use serde_json::{Map, Value, json};

/// Whether the subject is one of seed 002's presets exactly
/// ([`crate::model::presets::is_seed002`]).
pub use crate::model::presets::is_seed002 as is_seed002_preset;

/// The half-widths and the l_c centring a Monte Carlo study uses: the given
/// ones; else, for seed 002's presets, Table 1's absolute ± values about l_i/2;
/// for any other subject Table 1's values as fractions of seed 002's nominal
/// (±0.1 kg of 9.68 kg is ±1.0 % of the shank's mass), applied to the subject's
/// own parameters, about the subject's own centres of mass. Table 1's ±0.1 kg m²
/// on a small subject's shank (0.06 kg m² for 60 kg, 1.60 m) would sample
/// negative inertias, and l_i/2 puts a de Leva trunk's CoM 8 cm off its own.
pub fn sampling_rule(
    nominal: &ThreeLinkParams,
    mc: &MonteCarloSpec,
    preset: bool,
) -> (ThreeLinkParams, LcCenter) {
    let centre = mc.lc_center.unwrap_or(if preset {
        LcCenter::SampledHalfLength
    } else {
        LcCenter::Nominal
    });
    let w = match &mc.half_widths {
        Some(h) => ThreeLinkParams {
            m: [h.m[0], h.m[1], h.m[2]],
            i: [h.i[0], h.i[1], h.i[2]],
            l: [h.l[0], h.l[1], h.l[2]],
            lc: [h.lc[0], h.lc[1], h.lc[2]],
        },
        None if preset => NARVAEZ_2017_UNCERTAINTY,
        None => {
            let (u, s) = (NARVAEZ_2017_UNCERTAINTY, NARVAEZ_2017);
            let rel = |w: [f64; 3], base: [f64; 3], own: [f64; 3]| {
                std::array::from_fn(|k| w[k] / base[k] * own[k])
            };
            ThreeLinkParams {
                m: rel(u.m, s.m, nominal.m),
                i: rel(u.i, s.i, nominal.i),
                l: rel(u.l, s.l, nominal.l),
                lc: rel(u.lc, s.lc, nominal.lc),
            }
        }
    };
    (w, centre)
}

/// The parameters of Monte Carlo run `k`: the 12 parameters from row `k` of the
/// Latin hypercube, `p = p̄ + (2u − 1) w`, with the half-widths `w` and the l_ci
/// centring of [`sampling_rule`].
pub fn sample_parameters(
    nominal: &ThreeLinkParams,
    mc: &MonteCarloSpec,
    preset: bool,
) -> Vec<ThreeLinkParams> {
    let (w, lc_center) = sampling_rule(nominal, mc, preset);
    latin_hypercube(mc.runs, 12, mc.seed)
        .into_iter()
        .map(|u| {
            let s = |j: usize| 2.0 * u[j] - 1.0;
            let mut p = *nominal;
            for i in 0..3 {
                p.m[i] = nominal.m[i] + s(i) * w.m[i];
                p.i[i] = nominal.i[i] + s(3 + i) * w.i[i];
                p.l[i] = nominal.l[i] + s(6 + i) * w.l[i];
                let centre = match lc_center {
                    LcCenter::SampledHalfLength => p.l[i] / 2.0,
                    LcCenter::Nominal => nominal.lc[i],
                };
                p.lc[i] = centre + s(9 + i) * w.lc[i];
            }
            p
        })
        .collect()
}

/// min / median / max of a set of numbers (median of an even count: the mean of the middle two).
pub(crate) fn min_median_max(v: &mut [f64]) -> [f64; 3] {
    if v.is_empty() {
        return [f64::NAN; 3];
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let med = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    [v[0], med, v[n - 1]]
}

/// Per-time min / median / max of every signal across the runs that reached that time.
pub(crate) fn ensemble_table(records: &[RunRecord], dt_sample: f64) -> Table {
    let mut cols = vec!["time".to_string(), "runs".to_string()];
    for s in SIGNALS {
        for stat in ["min", "median", "max"] {
            cols.push(format!("{s}_{stat}"));
        }
    }
    let mut t = Table::new(cols);
    let rows = records.iter().map(|r| r.samples.len()).max().unwrap_or(0);
    let mut buf = Vec::with_capacity(records.len());
    for i in 0..rows {
        let alive: Vec<&RunRecord> = records.iter().filter(|r| r.samples.len() > i).collect();
        let mut row = vec![i as f64 * dt_sample, alive.len() as f64];
        for s in 0..SIGNALS.len() {
            buf.clear();
            buf.extend(alive.iter().map(|r| r.samples[i][s]));
            row.extend(min_median_max(&mut buf));
        }
        t.rows.push(row);
    }
    t
}

/// The ensemble: runs in parallel (rayon), collected in run order, so the result does
/// not depend on the thread count.
pub fn monte_carlo(
    nominal: &ThreeLinkParams,
    mc: &MonteCarloSpec,
    preset: bool,
    ctrl: &TrackingController,
    plan: &Plan,
    cfg: &LoopConfig,
    progress: &dyn Progress,
) -> (Map<String, Value>, Table) {
    let params = sample_parameters(nominal, mc, preset);
    let (widths, lc_center) = sampling_rule(nominal, mc, preset);
    progress.start(params.len() as u64, "Monte Carlo runs");
    let records: Vec<RunRecord> = params
        .par_iter()
        .map(|p| {
            let r = match ThreeLink::new(*p) {
                Ok(plant) => closed_loop(&plant, ctrl, plan, cfg),
                Err(e) => RunRecord {
                    outcome: Outcome::NumericalFailure {
                        t: 0.0,
                        why: e.to_string(),
                    },
                    metrics: RunMetrics::default(),
                    failures: Failures {
                        numerical_failure: true,
                        not_near_final: true,
                        ..Default::default()
                    },
                    samples: vec![],
                },
            };
            progress.advance();
            r
        })
        .collect();
    progress.finish();
    let mut o = Map::new();
    o.insert("runs".into(), json!(records.len()));
    o.insert("seed".into(), json!(mc.seed));
    o.insert(
        "lc_center".into(),
        json!(match lc_center {
            LcCenter::SampledHalfLength => "sampled_half_length",
            LcCenter::Nominal => "nominal",
        }),
    );
    o.insert(
        "half_widths".into(),
        json!({"m": widths.m, "i": widths.i, "l": widths.l, "lc": widths.lc,
            "rule": if mc.half_widths.is_some() { "given" } else if preset { "seed002_absolute" } else { "relative_to_subject" }}),
    );
    let completed: Vec<&RunRecord> = records
        .iter()
        .filter(|r| r.outcome == Outcome::Completed)
        .collect();
    o.insert("completed".into(), json!(completed.len()));
    let count = |f: fn(&Failures) -> bool| records.iter().filter(|r| f(&r.failures)).count();
    o.insert(
        "failures".into(),
        json!({
            "any": count(|f| f.any()),
            "qp_infeasible": count(|f| f.qp_infeasible),
            "numerical_failure": count(|f| f.numerical_failure),
            "sit_back": count(|f| f.sit_back),
            "step": count(|f| f.step),
            "hyperextension": count(|f| f.hyperextension),
            "not_near_final": count(|f| f.not_near_final),
        }),
    );
    let infeasible_at: Vec<f64> = records
        .iter()
        .filter_map(|r| match r.outcome {
            Outcome::QpInfeasible { t } => Some(t),
            _ => None,
        })
        .collect();
    o.insert("qp_infeasible_at".into(), json!(infeasible_at));
    type Get = fn(&RunMetrics) -> f64;
    let stats: [(&str, Get); 9] = [
        ("final_angle_error", |m| m.final_angle_error),
        ("final_rate_error", |m| m.final_rate_error),
        ("peak_tracking_error", |m| m.peak_tracking_error),
        ("max_theta2", |m| m.max_theta2),
        ("min_fy", |m| m.min_fy),
        ("peak_fy", |m| m.peak_fy),
        ("peak_abs_tau_hip", |m| m.peak_abs_tau_hip),
        ("peak_abs_tau_shoulder", |m| m.peak_abs_tau_shoulder),
        ("peak_abs_fx", |m| m.peak_abs_fx),
    ];
    for (name, get) in stats {
        let mut v: Vec<f64> = completed.iter().map(|r| get(&r.metrics)).collect();
        let [lo, med, hi] = min_median_max(&mut v);
        o.insert(name.into(), json!({"min": lo, "median": med, "max": hi}));
    }
    let every = cfg.record_every.unwrap_or(1);
    (o, ensemble_table(&records, every as f64 * plan.dt))
}
