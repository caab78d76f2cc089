//! A co-design's subjects: the scenario's own, or one scenario per
//! `[[codesign.subject]]` row or cohort-table row.

use crate::error::{Error, Result};
use crate::io::scenario::{CodesignSpec, Scenario};

/// The scenario's subjects: the scenario's own, or one scenario per
/// `[[codesign.subject]]` row (or CSV row), its `[subject]` replaced.
pub fn subjects(scenario: &Scenario, cs: &CodesignSpec) -> Result<Vec<(String, Scenario)>> {
    if !cs.several_subjects() {
        return Ok(vec![(scenario.name.clone(), scenario.clone())]);
    }
    let mut rows = cs.subject.clone();
    if let Some(csv) = &cs.subjects_csv {
        let dir = scenario.path.parent().unwrap_or(std::path::Path::new("."));
        rows.extend(read_subjects(&dir.join(csv), scenario)?);
    }
    let src = &cs.source;
    let file = scenario.path.display().to_string();
    let base: toml::Table =
        toml::from_str(src).map_err(|e| Error::input(file.clone(), e.message().to_string()))?;
    rows.iter()
        .map(|r| {
            let mut t = base.clone();
            t.remove("codesign");
            let mut sub = t
                .get("subject")
                .and_then(|s| s.as_table())
                .cloned()
                .unwrap_or_default();
            sub.remove("preset");
            sub.insert("mass".into(), r.mass.into());
            sub.insert("height".into(), r.height.into());
            sub.insert("sex".into(), r.sex.clone().into());
            t.insert("subject".into(), sub.into());
            if let (Some(lim), Some(d)) = (&r.torque_limits, t.get_mut("ddp")) {
                let v: Vec<toml::Value> = lim.iter().map(|x| (*x).into()).collect();
                d.as_table_mut()
                    .map(|d| d.insert("torque_limits".into(), v.into()));
            }
            t.insert("name".into(), format!("{}_{}", scenario.name, r.id).into());
            let text =
                toml::to_string(&t).map_err(|e| Error::input(file.clone(), e.to_string()))?;
            let sc = Scenario::parse(&text, &scenario.path).map_err(|e| {
                Error::input(
                    format!("{file}: codesign.subject `{}`", r.id),
                    e.to_string(),
                )
            })?;
            Ok((r.id.clone(), sc))
        })
        .collect()
}

/// The subjects of a cohort table (`io::cohort`'s format: `id,mass,height,sex`,
/// optional `<joint>_torque_limit` weakness columns, `age`, notes, `#` comments),
/// each weakness put into the template's `ddp.torque_limits` (the joints it does
/// not name keep the template's limit, or none). Errors name `file:line: column`.
fn read_subjects(
    path: &std::path::Path,
    scenario: &Scenario,
) -> Result<Vec<crate::io::scenario::CodesignSubject>> {
    let cohort = crate::io::cohort::read(path)?;
    let joints = scenario.human.model.joint_names();
    // the ddp ranges stop at 1e10: 1e9 stands for no limit, as in the examples
    let template = scenario
        .ddp()
        .and_then(|d| d.torque_limits.clone())
        .unwrap_or_else(|| vec![1e9; joints.len()]);
    cohort
        .subjects
        .iter()
        .map(|s| {
            let torque_limits = if s.torque_limits.is_empty() {
                None
            } else {
                let mut t = template.clone();
                for (joint, v) in &s.torque_limits {
                    let j = joints.iter().position(|n| n == joint).ok_or_else(|| {
                        Error::input(
                            format!("{}:{}: {joint}_torque_limit", cohort.file, s.line),
                            format!(
                                "the model has no joint `{joint}` (joints: {})",
                                joints.join(", ")
                            ),
                        )
                    })?;
                    t[j] = *v;
                }
                Some(t)
            };
            Ok(crate::io::scenario::CodesignSubject {
                id: s.id.clone(),
                mass: s.mass,
                height: s.height,
                sex: match s.sex {
                    crate::model::anthropometry::Sex::Male => "male",
                    crate::model::anthropometry::Sex::Female => "female",
                }
                .to_string(),
                torque_limits,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use crate::io::scenario::Scenario;
    use std::path::{Path, PathBuf};

    /// The cohort template with its subjects from a table instead (`csv`,
    /// written to a temporary file, returned for removal: the subjects are read
    /// from it again).
    fn with_table(csv: &str, tag: &str) -> (crate::Result<Scenario>, PathBuf) {
        let ex = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/codesign_knee_spring_cohort.toml");
        let text = std::fs::read_to_string(&ex).unwrap();
        let head = &text[..text.find("[[codesign.subject]]").unwrap()];
        let file = std::env::temp_dir().join(format!(
            "sitstand_codesign_{tag}_{}.csv",
            std::process::id()
        ));
        std::fs::write(&file, csv).unwrap();
        let src = format!(
            "{head}subjects_csv = {:?}\n\n[output]\nsample_dt = 0.01\n",
            file.display().to_string()
        );
        // a cohort table is read when the method builds its subjects (the check
        // before a run), not when the scenario is parsed
        let sc =
            Scenario::parse(&src, &ex).and_then(|sc| crate::studies::run::check(&sc).map(|_| sc));
        (sc, file)
    }

    /// A cohort table (comments, `M`/`F`, a `<joint>_torque_limit` column) gives
    /// each subject its weakness as `ddp.torque_limits`, the other joints keeping
    /// the template's (none: 1e9); an empty cell leaves the template's limits.
    #[test]
    fn a_cohort_tables_weakness_becomes_the_subjects_torque_limits() {
        let csv = "# two people\nid,mass,height,sex,age,knee_torque_limit\nA,60,1.6,F,80,40\nB,80,1.8,male,,\n";
        let (sc, file) = with_table(csv, "ok");
        let sc = sc.unwrap();
        let cs = sc.codesign.clone().unwrap();
        let subs = super::subjects(&sc, &cs);
        let _ = std::fs::remove_file(&file);
        let subs = subs.unwrap();
        assert_eq!(subs.len(), 2);
        let names = subs[0].1.human.model.joint_names();
        let knee = names.iter().position(|n| *n == "knee").unwrap();
        let mut want = vec![1e9; names.len()];
        want[knee] = 40.0;
        assert_eq!(subs[0].1.ddp().unwrap().torque_limits, Some(want));
        assert_eq!(subs[1].1.ddp().unwrap().torque_limits, None);
        let bad = "id,mass,height,sex,wrist_torque_limit\nA,60,1.6,F,40\n";
        let (sc, file) = with_table(bad, "bad");
        let _ = std::fs::remove_file(&file);
        let e = sc.unwrap_err().to_string();
        assert!(
            !e.contains('\n')
                && e.contains(":2: wrist_torque_limit")
                && e.contains("no joint `wrist`"),
            "{e}"
        );
    }
}
