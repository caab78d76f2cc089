//! `sitstand`: the command line. It parses arguments and hands over to
//! `sitstand-core`; it holds no physics.
//!
//! Exit codes: 0 success; 1 the run ended without an answer (failed simulation,
//! solver not converged), or with `--strict` an answer that failed a physics
//! check; 2 bad input or an I/O error; 3 an answer that failed a physics check
//! (`converged_with_warnings`, `completed_with_warnings`; docs/checks.md).

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use sitstand_core::io::csv::{read_motion, read_motion_lines, read_run_motion};
use sitstand_core::io::scenario::{Method, Scenario};
use sitstand_core::io::write_atomic;
use sitstand_core::model::anthropometry::Sex;
use sitstand_core::model::human::Human;
use sitstand_core::model::presets;
use sitstand_core::pipelines;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Standard output that a closed pipe does not crash: `sitstand model X | head`
/// ends quietly when `head` has read enough (Rust ignores SIGPIPE, so a plain
/// `println!` would panic on the broken pipe).
fn emit(text: &str) {
    use std::io::Write;
    if let Err(e) = std::io::stdout().lock().write_all(text.as_bytes())
        && e.kind() != std::io::ErrorKind::BrokenPipe
    {
        eprintln!("error: standard output: {e}");
    }
}

macro_rules! outln {
    ($($t:tt)*) => { emit(&format!("{}\n", format_args!($($t)*))) };
}

macro_rules! out {
    ($($t:tt)*) => { emit(&format!($($t)*)) };
}

#[derive(Parser)]
#[command(
    name = "sitstand",
    version,
    about = "Predict how a person rises from a chair, and design the machines that help them."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario and write summary.json, trajectory.csv, model.json, model.osim and timing.json
    /// (and ensemble.csv for a Monte Carlo study, gains.csv for DDP).
    ///
    /// Exit codes: 0 an answer that passes its physics checks; 3 an answer that
    /// fails one (status converged_with_warnings / completed_with_warnings, the
    /// failed checks printed); 1 no answer (or, with --strict, a failed check);
    /// 2 bad input or an I/O error.
    Run {
        /// Scenario file (TOML, see docs/scenario.md).
        scenario: PathBuf,
        /// Results folder [default: results/<scenario name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
        /// Treat a failed physics check as a failed run: exit 1 instead of 3
        /// (the files are written as without it; docs/checks.md).
        #[arg(long)]
        strict: bool,
    },
    /// Show a model: a preset name or a scenario file.
    Model {
        /// Preset name (see `sitstand presets`) or scenario file.
        spec: String,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Inverse dynamics of a recorded motion: joint angles in, torques and reactions out.
    Id {
        /// Preset name or scenario file.
        #[arg(long)]
        model: String,
        /// CSV with `time` and `q_<joint>` columns (rad), optional `qd_<joint>`, `qdd_<joint>`;
        /// or an OpenSim `.mot`/`.sto` with `time` and the OpenSim coordinates
        /// (`knee_angle_r`, degrees or radians per `inDegrees`, docs/models.md).
        #[arg(long)]
        motion: PathBuf,
        /// Output CSV.
        #[arg(long)]
        out: PathBuf,
    },
    /// Write report.html and plots/*.svg from results folders; several folders are overlaid.
    Report {
        /// Results folders written by `sitstand run`.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder [default: the folder itself for one run, results/comparison for several].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Validation error e_v (seed 003) of simulated signals against recorded ones.
    Compare {
        /// Recorded CSV (or OpenSim .mot/.sto) with a `time` column.
        #[arg(long)]
        recorded: PathBuf,
        /// Simulated CSV (or .mot/.sto) with a `time` column covering the recording (e.g. a trajectory.csv).
        #[arg(long)]
        simulated: PathBuf,
        /// Columns to compare, comma-separated [default: every shared column].
        #[arg(long, value_delimiter = ',')]
        columns: Option<Vec<String>>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Compare on normalised time s = (t - t0) / (t_end - t0) of each file.
        #[arg(long)]
        normalise_time: bool,
        /// Negate the simulation's x columns first (sitstand's people face -x).
        #[arg(long)]
        mirror_x: bool,
        /// Add to the simulation's *_x position columns (m), after --mirror-x.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        shift_x: f64,
        /// Add to the simulation's *_y position columns (m).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        shift_y: f64,
        /// `start`: shift the simulation so that its com_x, com_y start where the recording's do.
        #[arg(long)]
        align: Option<String>,
    },
    /// Predict measured people: run a template scenario (with a [chair]) for every subject of a
    /// dataset in the STS_SB format (subjects.csv, subjectK_S.csv) and write validation.csv,
    /// validation.md and validation.svg (docs/validation.md).
    Validate {
        /// Template scenario (ddp with a [chair]).
        template: PathBuf,
        /// Folder with subjects.csv and subjectK_S.csv.
        #[arg(long)]
        data: PathBuf,
        /// Strategies, comma-separated (N natural, MT momentum transfer, QS quasi-static).
        #[arg(long, value_delimiter = ',', default_value = "N")]
        strategies: Vec<String>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// List the preset models.
    Presets,
    /// Identify cost weights from recorded motion (inverse optimal control, seed 003
    /// §2.5; docs/ioc.md): the scenario's [fit] weights fitted to the recordings, or
    /// to synthetic recordings of [fit.synthetic] when none are given.
    Fit {
        /// Template scenario (ddp, with a [fit] table).
        scenario: PathBuf,
        /// Recordings: CSV files (time, com_x, com_y and/or q_<joint>, model frame) or
        /// one folder in the STS_SB layout.
        #[arg(long, num_args = 1..)]
        recorded: Vec<PathBuf>,
        /// Leave one subject out (STS_SB folder): fit on the others, predict each.
        #[arg(long)]
        leave_one_out: bool,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run a template scenario for every subject of a cohort table × impairment ×
    /// device variant, in parallel, resuming an interrupted sweep; writes
    /// cases/<id>/, cohort.csv, cohort.json, report.html and timing.json (docs/sweep.md).
    ///
    /// Exit codes: 0 the sweep ran (whatever its cases' statuses: see cohort.csv);
    /// 2 bad input or an I/O error.
    Sweep {
        /// Template scenario (TOML; its [subject] gives mass, height and sex).
        template: PathBuf,
        /// Cohort CSV: id, mass, height, sex, optional <joint>_torque_limit, age, note.
        #[arg(long)]
        cohort: PathBuf,
        /// Variants file: [[variant]] and [[impairment]] tables of overrides [default: the template alone].
        #[arg(long)]
        variants: Option<PathBuf>,
        /// Output folder; a folder of an interrupted sweep is resumed.
        #[arg(long)]
        out: PathBuf,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
}

/// A terminal progress bar for long pipelines (the Monte Carlo ensemble); drawn
/// only on a terminal (indicatif hides it otherwise) and never with `--quiet`.
struct Bar {
    bar: ProgressBar,
    quiet: bool,
    spinning: std::sync::atomic::AtomicBool,
}

impl sitstand_core::outcome::Progress for Bar {
    fn start(&self, total: u64, what: &str) {
        self.bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({elapsed})")
                .expect("progress template")
                .progress_chars("=> "),
        );
        self.bar.set_length(total);
        self.bar.set_position(0);
        self.bar.set_message(what.to_string());
        if !self.quiet {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }
    fn advance(&self) {
        self.bar.inc(1);
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
    fn message(&self, line: &str) {
        if self.quiet {
            return;
        }
        if !self
            .spinning
            .swap(true, std::sync::atomic::Ordering::Relaxed)
        {
            self.bar.set_style(
                ProgressStyle::with_template("{spinner} {msg}").expect("spinner template"),
            );
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.bar.set_message(line.to_string());
        self.bar.tick();
    }
}

fn load_human(spec: &str) -> Result<Human, sitstand_core::Error> {
    let p = Path::new(spec);
    if spec.ends_with(".toml") || p.is_file() {
        // the whole scenario is checked, its problem built (not solved): a file
        // that would not run is reported here too, at its line
        let sc = Scenario::load(p)?;
        pipelines::check(&sc)?;
        Ok(sc.human)
    } else {
        presets::by_name(spec)
    }
}

/// The exit code of a run: 0 an answer, 3 an answer with failed physics checks
/// (1 with `--strict`), 1 no answer.
fn exit_code(status: sitstand_core::outcome::Status, strict: bool) -> ExitCode {
    if status.has_warnings() {
        ExitCode::from(if strict { 1 } else { 3 })
    } else if status.is_success() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// `sitstand run`: load, check the output folder, run, write, print the
/// outcome and the failed checks; the exit code of [`exit_code`].
fn run_command(
    scenario: PathBuf,
    out: Option<PathBuf>,
    quiet: bool,
    strict: bool,
) -> Result<ExitCode, sitstand_core::Error> {
    let sc = Scenario::load(&scenario)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("results").join(&sc.name));
    // an unwritable folder is an error now, not after the solve
    sitstand_core::io::ensure_writable_dir(&dir)?;
    if !quiet {
        match &sc.method {
            Method::Standing3d(s) => eprintln!(
                "sitstand: {} (standing3d), 3D five-segment chain, 11 coordinates, {} kg, {} m, {}, {} weights",
                sc.name,
                s.mass,
                s.height,
                format!("{:?}", s.sex.unwrap_or(Sex::Male)).to_lowercase(),
                s.weights
            ),
            m => eprintln!(
                "sitstand: {} ({}), model {} with {} joints",
                sc.name,
                m.name(),
                sc.human.model.name,
                sc.human.model.nq
            ),
        }
    }
    let bar = Bar {
        bar: ProgressBar::hidden(),
        quiet,
        spinning: false.into(),
    };
    let result = pipelines::run_with_progress(&sc, &bar)?;
    sitstand_core::output::write_outputs(&dir, &sc, &result)?;
    let s = &result.summary;
    if !quiet {
        let obj = s
            .objective
            .map(|o| format!("{o:.6e}"))
            .unwrap_or_else(|| "-".into());
        eprintln!(
            "status {:?}, objective {obj}, {} iterations, {:.3} ms",
            s.status,
            s.iterations,
            s.solve_seconds * 1e3
        );
        if let Some(m) = &s.message {
            eprintln!("note: {m}");
        }
        eprintln!("wrote {}", dir.display());
        // the answer in words and units, from what summary.json holds
        if let Ok(json) = serde_json::to_value(s) {
            for line in sitstand_core::report::answer(&json) {
                eprintln!("  {line}");
            }
        }
    }
    // the failed checks are printed even with --quiet: they are why the
    // exit code is not 0
    let failed = sitstand_core::outcome::checks::failed_lines(&s.checks);
    if !failed.is_empty() {
        eprintln!(
            "{} of {} physics checks failed:",
            failed.len(),
            s.checks.len()
        );
        for line in &failed {
            eprintln!("  {line}");
        }
    }
    Ok(exit_code(s.status, strict))
}

/// Hands each subcommand to its function.
fn dispatch(cmd: Command) -> Result<ExitCode, sitstand_core::Error> {
    match cmd {
        Command::Run {
            scenario,
            out,
            quiet,
            strict,
        } => run_command(scenario, out, quiet, strict),
        Command::Model { spec, json } => model_command(&spec, json),
        Command::Id { model, motion, out } => id(&model, &motion, &out),
        Command::Report { dirs, out } => report_command(&dirs, out),
        Command::Compare {
            recorded,
            simulated,
            columns,
            json,
            normalise_time,
            mirror_x,
            shift_x,
            shift_y,
            align,
        } => {
            let alignment = alignment(normalise_time, mirror_x, [shift_x, shift_y], align)?;
            compare(&recorded, &simulated, columns.as_deref(), json, &alignment)
        }
        Command::Validate {
            template,
            data,
            strategies,
            out,
            quiet,
        } => validate(&template, &data, &strategies, &out, quiet),
        Command::Fit {
            scenario,
            recorded,
            leave_one_out,
            out,
            quiet,
        } => fit_command(&scenario, &recorded, leave_one_out, &out, quiet),
        Command::Sweep {
            template,
            cohort,
            variants,
            out,
            quiet,
        } => sweep(&template, &cohort, variants.as_deref(), &out, quiet),
        Command::Presets => presets_command(),
    }
}

/// `sitstand model`: the model of a preset or scenario, as a table (with its
/// source and foot) or as the JSON of `model.json`.
fn model_command(spec: &str, json: bool) -> Result<ExitCode, sitstand_core::Error> {
    let h = load_human(spec)?;
    if json {
        let mut v = h.model.to_json();
        v["source"] = serde_json::json!(h.source);
        v["foot"] = serde_json::json!({
            "ankle_height_m": h.foot.ankle_height, "heel_x_m": h.foot.heel_x, "toe_x_m": h.foot.toe_x
        });
        outln!("{}", serde_json::to_string_pretty(&v).expect("JSON"));
    } else {
        out!("{}", h.model.table());
        outln!("source: {}", h.source);
        outln!(
            "foot: ankle {:.3} m above the floor, heel {:+.3} m, toe {:+.3} m",
            h.foot.ankle_height,
            h.foot.heel_x,
            h.foot.toe_x
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `sitstand report`: the report of one results folder (written into it unless
/// `--out`) or of several overlaid (into results/comparison unless `--out`).
fn report_command(
    dirs: &[PathBuf],
    out: Option<PathBuf>,
) -> Result<ExitCode, sitstand_core::Error> {
    let views = dirs
        .iter()
        .map(|d| sitstand_core::report::RunView::load(d))
        .collect::<Result<Vec<_>, _>>()?;
    let out = out.unwrap_or_else(|| {
        if dirs.len() == 1 {
            dirs[0].clone()
        } else {
            PathBuf::from("results/comparison")
        }
    });
    std::fs::create_dir_all(&out).map_err(|e| sitstand_core::Error::io(&out, e))?;
    sitstand_core::output::write_report(&out, &views)?;
    eprintln!("wrote {}", out.join("report.html").display());
    Ok(ExitCode::SUCCESS)
}

/// How `sitstand compare` lines the simulation up with the recording; `align`
/// is `--align` (`start` or absent).
fn alignment(
    normalise_time: bool,
    mirror_x: bool,
    shift: [f64; 2],
    align: Option<String>,
) -> Result<sitstand_core::analysis::Alignment, sitstand_core::Error> {
    let align_start = match align.as_deref() {
        None => false,
        Some("start") => true,
        Some(other) => {
            return Err(sitstand_core::Error::input(
                "--align",
                format!("`{other}` is not an alignment mode (known: start)"),
            ));
        }
    };
    Ok(sitstand_core::analysis::Alignment {
        normalise_time,
        mirror_x,
        shift,
        align_start,
    })
}

/// `sitstand presets`: each preset's name, joints, total mass and source.
fn presets_command() -> Result<ExitCode, sitstand_core::Error> {
    for name in presets::NAMES {
        let h = presets::by_name(name)?;
        outln!(
            "{name:<22} {} joints, {:.2} kg  {}",
            h.model.nq,
            h.model.total_mass(),
            h.source
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `sitstand id`: the motion checked and its inverse dynamics written.
fn id(model: &str, motion: &Path, out: &Path) -> Result<ExitCode, sitstand_core::Error> {
    let h = load_human(model)?;
    let origin = motion.display().to_string();
    let (table, lines) = read_motion_lines(motion)?;
    let result =
        sitstand_core::studies::inverse_dynamics::inverse_dynamics_at(&h, &table, &lines, &origin)?;
    write_atomic(out, result.to_csv().as_bytes())?;
    eprintln!("wrote {} ({} rows)", out.display(), result.rows.len());
    Ok(ExitCode::SUCCESS)
}

/// `sitstand validate`: a template over a dataset of measured people.
fn validate(
    template: &Path,
    data: &Path,
    strategies: &[String],
    out: &Path,
    quiet: bool,
) -> Result<ExitCode, sitstand_core::Error> {
    let sc = Scenario::load(template)?;
    sitstand_core::io::ensure_writable_dir(out)?;
    let bar = Bar {
        bar: ProgressBar::hidden(),
        quiet,
        spinning: false.into(),
    };
    let rows = sitstand_core::studies::validate::validate(&sc, data, strategies, &bar)?;
    use sitstand_core::studies::validate::{CITATION, rows_csv, rows_markdown, rows_svg};
    let md = format!("{}\n{CITATION}\n", rows_markdown(&rows));
    write_atomic(&out.join("validation.csv"), rows_csv(&rows).as_bytes())?;
    write_atomic(&out.join("validation.md"), md.as_bytes())?;
    write_atomic(&out.join("validation.svg"), rows_svg(&rows).as_bytes())?;
    if !quiet {
        out!("{md}");
        outln!("wrote {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `sitstand compare`: e_v of every compared column.
fn compare(
    recorded: &Path,
    simulated: &Path,
    columns: Option<&[String]>,
    json: bool,
    alignment: &sitstand_core::analysis::Alignment,
) -> Result<ExitCode, sitstand_core::Error> {
    // the simulated side may be a run's trajectory.csv, with `nan` where a value
    // is undefined: only a compared column must be defined
    let (rec, sim) = sitstand_core::analysis::align(
        &read_motion(recorded)?,
        &read_run_motion(simulated)?,
        alignment,
    )?;
    let sim_name = simulated.display().to_string();
    let ev = sitstand_core::analysis::compare_tables(
        &rec,
        &recorded.display().to_string(),
        &sim,
        &sim_name,
        columns,
    )?;
    if let Some((c, _)) = ev.iter().find(|(_, e)| !e.is_finite()) {
        return Err(sitstand_core::Error::input(
            sim_name,
            format!("column `{c}` has undefined (nan) values: no e_v"),
        ));
    }
    if json {
        let m: serde_json::Map<String, serde_json::Value> = ev
            .iter()
            .map(|(c, e)| (c.clone(), serde_json::json!(e)))
            .collect();
        outln!("{}", serde_json::to_string_pretty(&m).expect("JSON"));
    } else {
        outln!("{:<24} e_v", "column");
        for (c, e) in &ev {
            outln!("{c:<24} {e:.4}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `sitstand fit`: the weights of the scenario's [fit] identified from the
/// recordings (or synthetic ones), written with their standard errors.
fn fit_command(
    scenario: &Path,
    recorded: &[PathBuf],
    leave_one_out: bool,
    out: &Path,
    quiet: bool,
) -> Result<ExitCode, sitstand_core::Error> {
    use sitstand_core::studies::ioc_run;
    let sc = Scenario::load(scenario)?;
    sitstand_core::io::ensure_writable_dir(out)?;
    let bar = Bar {
        bar: ProgressBar::hidden(),
        quiet,
        spinning: false.into(),
    };
    if leave_one_out {
        let [dir] = recorded else {
            return Err(sitstand_core::Error::input(
                "--leave-one-out",
                "needs --recorded with one folder in the STS_SB layout",
            ));
        };
        let rows = sitstand_core::studies::ioc_loso::leave_one_out(&sc, dir, &bar)?;
        let md = sitstand_core::studies::ioc_loso::rows_markdown(&rows);
        write_atomic(&out.join("leave_one_out.md"), md.as_bytes())?;
        write_atomic(
            &out.join("leave_one_out.csv"),
            sitstand_core::studies::ioc_loso::rows_csv(&rows).as_bytes(),
        )?;
        if !quiet {
            out!("{md}");
            outln!("wrote {}", out.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let run = if recorded.is_empty() {
        ioc_run::run_synthetic(&sc, &bar)?
    } else {
        ioc_run::run_fit(&sc, recorded, &bar)?
    };
    ioc_run::write_fit(out, &run)?;
    let s = &run.summary;
    if !quiet {
        for w in &run.outcome.weights {
            eprintln!(
                "{:<16} {:>12.5e}  (se of ln w {:.3}{}{})",
                w.name,
                w.fitted,
                w.std_error_log,
                if w.at_bound { ", at a bound" } else { "" },
                if w.identified { "" } else { ", not identified" }
            );
        }
        eprintln!(
            "status {:?}, upper cost {:.6e}, {} iterations, condition {:.2e}, {:.1} s",
            s.status, run.outcome.cost, s.iterations, run.outcome.condition, s.solve_seconds
        );
        if let Some(m) = &s.message {
            eprintln!("note: {m}");
        }
        eprintln!("wrote {}", out.display());
    }
    Ok(exit_code(s.status, false))
}

/// `sitstand sweep`: a template over a cohort × impairments × variants.
fn sweep(
    template: &Path,
    cohort: &Path,
    variants: Option<&Path>,
    out: &Path,
    quiet: bool,
) -> Result<ExitCode, sitstand_core::Error> {
    use sitstand_core::studies::sweep;
    let cohort = sitstand_core::io::cohort::read(cohort)?;
    let variants = match variants {
        Some(v) => sweep::Variants::load(v)?,
        None => sweep::Variants::default(),
    };
    sitstand_core::io::ensure_writable_dir(out)?;
    let plan = sweep::plan(template, &cohort, &variants, out)?;
    let bar = Bar {
        bar: ProgressBar::hidden(),
        quiet,
        spinning: false.into(),
    };
    let done = sweep::sweep(&plan, out, &bar)?;
    if !quiet {
        let answered = done.rows.iter().filter(|r| sweep::answered(r)).count();
        eprintln!(
            "{} cases ({} run now, {} finished before), {answered} answered, {:.1} s",
            done.rows.len(),
            done.ran,
            done.skipped,
            done.seconds
        );
        eprintln!("wrote {}", out.join("cohort.csv").display());
    }
    Ok(ExitCode::SUCCESS)
}
