//! Input and output: scenario files, CSV motion and trajectory files, JSON summaries.
//! Every file is written to a temporary name and renamed into place, so a crash
//! never leaves a half-written file that looks complete.

pub mod cohort;
pub mod csv;
pub mod opensim;
pub mod scenario;

use crate::error::{Error, Result};
use std::path::Path;

/// Write `contents` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.partial-{}", std::process::id()));
    std::fs::write(&tmp, contents).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Makes `dir` and checks a file can be written in it (a probe, then removed), so
/// that an unwritable output folder is reported before a long solve, not after.
pub fn ensure_writable_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let probe = dir.join(format!(".write-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| Error::io(dir, e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Removes what an interrupted run left in `dir`: its `.*.partial-*` temporary
/// files (an atomic write that never got renamed).
pub fn remove_partial_files(dir: &Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".partial-") {
            std::fs::remove_file(e.path()).map_err(|err| Error::io(&e.path(), err))?;
        }
    }
    Ok(())
}

/// Line (1-based) of byte `offset` in `src`: where a TOML span starts, for
/// located errors.
pub fn line_at(src: &str, offset: usize) -> usize {
    src.as_bytes()[..offset.min(src.len())]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}

/// A number for a message: plain in [1e-4, 1e6), scientific outside (1e300 is
/// not written with 300 digits).
pub fn show(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Read a whole text file.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

/// The `foot` object `model.json` carries.
pub fn foot_to_json(f: &crate::model::human::FootGeometry) -> serde_json::Value {
    serde_json::json!({"ankle_height_m": f.ankle_height, "heel_x_m": f.heel_x, "toe_x_m": f.toe_x})
}

/// The foot geometry a `model.json` holds (as [`foot_to_json`] writes it);
/// `None` where a key is missing.
pub fn foot_from_json(v: &serde_json::Value) -> Option<crate::model::human::FootGeometry> {
    Some(crate::model::human::FootGeometry {
        ankle_height: v["ankle_height_m"].as_f64()?,
        heel_x: v["heel_x_m"].as_f64()?,
        toe_x: v["toe_x_m"].as_f64()?,
    })
}
