//! Edits of a case's TOML document: tables merged, paths removed, and the
//! torque limits written into the method's table.

use crate::error::{Error, Result};
use crate::io::scenario::MethodName;

/// The table at dotted `path` in `doc`, made when absent.
pub(super) fn table_at<'a>(doc: &'a mut toml::Table, path: &[&str]) -> Option<&'a mut toml::Table> {
    let mut t = doc;
    for k in path {
        t = t
            .entry(k.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()?;
    }
    Some(t)
}

/// `set` merged into `doc`: tables key by key, any other value replaced.
pub(super) fn merge(doc: &mut toml::Table, set: &toml::Table) {
    for (k, v) in set {
        match (doc.get_mut(k), v) {
            (Some(toml::Value::Table(d)), toml::Value::Table(s)) => merge(d, s),
            _ => {
                doc.insert(k.clone(), v.clone());
            }
        }
    }
}

/// `path` removed from `doc`; whether it was there.
pub(super) fn unset(doc: &mut toml::Table, path: &str) -> bool {
    let keys: Vec<&str> = path.split('.').collect();
    let (last, parents) = keys.split_last().expect("split gives one key");
    let mut t = doc;
    for k in parents {
        match t.get_mut(*k).and_then(|v| v.as_table_mut()) {
            Some(sub) => t = sub,
            None => return false,
        }
    }
    t.remove(*last).is_some()
}

/// Sets the torque limit of each `(joint, N·m)` in the method's table of `doc`.
/// `ddp`, `simulate` and `device` take one value per joint (the others keep the
/// template's value, or none); `standing3d` a table by coordinate name.
pub(super) fn set_torque_limits(
    doc: &mut toml::Table,
    method: MethodName,
    joints: &[String],
    limits: &[(String, f64, String)],
) -> Result<()> {
    if limits.is_empty() {
        return Ok(());
    }
    let m = method.name();
    let none = match method {
        // the ddp ranges stop at 1e10: 1e9 stands for no limit, as in the examples
        MethodName::Ddp => 1e9,
        MethodName::Simulate | MethodName::Direct => f64::INFINITY,
        MethodName::Standing3d => 0.0,
        MethodName::Controller => {
            return Err(Error::input(
                limits[0].2.clone(),
                "the controller method has no torque limits",
            ));
        }
    };
    let t = table_at(doc, &[m])
        .ok_or_else(|| Error::input(limits[0].2.clone(), format!("[{m}] is not a table")))?;
    for (joint, value, place) in limits {
        let Some(j) = joints.iter().position(|n| n == joint) else {
            return Err(Error::input(
                place.clone(),
                format!(
                    "the model has no joint `{joint}` (joints: {})",
                    joints.join(", ")
                ),
            ));
        };
        if method == MethodName::Standing3d {
            let tl = t
                .entry("torque_limits")
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(tl) = tl.as_table_mut() {
                tl.insert(joint.clone(), toml::Value::Float(*value));
            }
            continue;
        }
        let arr = t
            .entry("torque_limits")
            .or_insert_with(|| toml::Value::Array(vec![toml::Value::Float(none); joints.len()]));
        match arr.as_array_mut() {
            Some(a) if a.len() == joints.len() => a[j] = toml::Value::Float(*value),
            _ => {
                return Err(Error::input(
                    place.clone(),
                    format!(
                        "the template's {m}.torque_limits is not an array of {} values",
                        joints.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}
