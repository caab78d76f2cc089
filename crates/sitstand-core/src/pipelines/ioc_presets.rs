//! Weight presets identified by `sitstand fit` on measured people, shipped as
//! data (`data/ioc_presets.toml`, written from the fit's `fit.json`): each is a
//! Table 2 column with the fitted weights in place of the paper's.

use crate::papers::geravand2016::{Column, Table2, table2};

const PRESETS: &str = include_str!("../../data/ioc_presets.toml");

/// The preset `name` of the data file: its `base` column of Table 2 with the
/// fitted weights (Table 2 units); none for a name the file does not hold.
pub fn preset(name: &str) -> Option<Table2> {
    let doc: toml::Table = PRESETS.parse().ok()?;
    let t = doc.get(name)?.as_table()?;
    let base = match t.get("base").and_then(|v| v.as_str()) {
        Some("unassisted_elderly") => Column::UnassistedElderly,
        Some("assisted_elderly") => Column::AssistedElderly,
        _ => Column::Healthy,
    };
    let mut w = table2(base);
    let get = |k: &str| t.get(k).and_then(|v| v.as_float());
    if let Some(v) = get("zmp") {
        w.zmp = v;
    }
    if let Some(v) = get("smoothness") {
        w.smoothness = v;
    }
    if let Some(v) = get("torque_change") {
        w.torque_change = v;
    }
    for (i, k) in ["effort_ankle", "effort_knee", "effort_hip"]
        .iter()
        .enumerate()
    {
        if let Some(v) = get(k) {
            w.effort[i] = v;
        }
    }
    if let Some(v) = get("limits") {
        w.limits = v;
    }
    if let Some(v) = get("final_com") {
        w.final_com_per_newton = v;
    }
    if let Some(v) = get("final_velocity") {
        w.final_velocity_per_newton = v;
    }
    Some(w)
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_preset_of_the_data_file_is_read() {
        let doc: toml::Table = super::PRESETS.parse().unwrap();
        for name in doc.keys() {
            let w = super::preset(name).unwrap();
            assert!(
                w.smoothness > 0.0 && w.effort.iter().all(|v| *v > 0.0),
                "{name}"
            );
        }
    }
}
