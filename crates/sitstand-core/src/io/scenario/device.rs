//! `[device]`: the assistive device of the scene, for every method. `io` reads
//! only its `kind` and keeps the rest of the table as written: each device reads
//! its own keys when the method builds it (`devices::from_table`), so that a new
//! device needs no edit here, and a key no device reads is an error naming it.

use super::Ctx;
use crate::error::Result;

choice! {
    /// How the vertical lift's guide holds the hand.
    pub enum LiftGuide ("guide") {
        /// θ₄ solved from the guide at every point.
        Exact = "exact",
        /// The guide imposed at the interior knots only; the hand drifts between them.
        Knots = "knots",
    }
}

/// The `[device]` table as written: its kind and its own keys, with the line of
/// its header so that the device's errors name `file:line: device.key`.
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceEntry {
    /// The device's scenario name (`d`, `vertical_lift`, `handle_robot`, …).
    pub kind: String,
    /// Every key but `kind`, as written.
    pub table: toml::Table,
    /// Line (1-based) of the `[device]` header.
    pub line: usize,
    /// Line (1-based) of its `kind` key.
    pub kind_line: usize,
    /// Line (1-based) of each other key as written, for an error on it.
    pub key_lines: std::collections::BTreeMap<String, usize>,
}

/// The `[device]` table's kind and keys; `kind` must be a string.
pub(super) fn entry(cx: &Ctx, table: &toml::Table) -> Result<DeviceEntry> {
    let mut table = table.clone();
    let kind = match table.remove("kind") {
        Some(toml::Value::String(s)) => s,
        Some(_) => return Err(cx.err("device", "kind", "must be a device's name (a string)")),
        None => return Err(cx.err("device", "", "missing field `kind` (the device's name)")),
    };
    let line = super::locate(cx.src, "device", "").unwrap_or(1);
    let kind_line = super::locate(cx.src, "device", "kind").unwrap_or(line);
    let key_lines = table
        .keys()
        .map(|k| {
            (
                k.clone(),
                super::locate(cx.src, "device", k).unwrap_or(line),
            )
        })
        .collect();
    Ok(DeviceEntry {
        kind,
        table,
        line,
        kind_line,
        key_lines,
    })
}
