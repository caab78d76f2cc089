//! Weight presets identified by `sitstand fit` on measured people, shipped as
//! data (`data/ioc_presets.toml`, written from the fit's `fit.json`): each is a
//! Table 2 column with the fitted weights in place of the paper's.

use crate::papers::geravand2016::{Column, Table2, table2};

const PRESETS: &str = include_str!("../../data/ioc_presets.toml");

/// Table 2's column a fitted preset was fitted from (its `base`); none for a
/// name the data file does not hold.
pub(crate) fn base(name: &str) -> Option<Table2> {
    let doc: toml::Table = PRESETS.parse().ok()?;
    let t = doc.get(name)?.as_table()?;
    Some(table2(column_of(t)))
}

fn column_of(t: &toml::Table) -> Column {
    match t.get("base").and_then(|v| v.as_str()) {
        Some("unassisted_elderly") => Column::UnassistedElderly,
        Some("assisted_elderly") => Column::AssistedElderly,
        _ => Column::Healthy,
    }
}

/// The weight `name` (`studies::ioc::WEIGHT_NAMES`, Table 2 units) of a
/// Table 2 column; none for another name.
pub(crate) fn table2_weight(w: &Table2, name: &str) -> Option<f64> {
    weight_mut(&mut w.clone(), name).map(|v| *v)
}

/// The field of `w` that holds the weight `name`: one map from the names to
/// Table 2 for reading a column and for writing a preset.
fn weight_mut<'a>(w: &'a mut Table2, name: &str) -> Option<&'a mut f64> {
    Some(match name {
        "zmp" => &mut w.zmp,
        "smoothness" => &mut w.smoothness,
        "torque_change" => &mut w.torque_change,
        "effort_ankle" => &mut w.effort[0],
        "effort_knee" => &mut w.effort[1],
        "effort_hip" => &mut w.effort[2],
        "limits" => &mut w.limits,
        "final_com" => &mut w.final_com_per_newton,
        "final_velocity" => &mut w.final_velocity_per_newton,
        _ => return None,
    })
}

/// The preset `name` of the data file: its `base` column of Table 2 with the
/// fitted weights (Table 2 units); none for a name the file does not hold.
pub(crate) fn preset(name: &str) -> Option<Table2> {
    let doc: toml::Table = PRESETS.parse().ok()?;
    let t = doc.get(name)?.as_table()?;
    let mut w = table2(column_of(t));
    for k in crate::papers::geravand2016::WEIGHT_NAMES {
        if let (Some(v), Some(field)) = (t.get(k).and_then(|v| v.as_float()), weight_mut(&mut w, k))
        {
            *field = v;
        }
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
