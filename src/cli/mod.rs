//! The command line: argument parsing, file I/O, timing, progress and exit codes
//! (0 success, 1 solver failure, 2 bad input or configuration). No numerics here.

mod checkpoint;
mod compare;
mod ensemble;
mod plot;
mod stats;

use anyhow::Context;
use clap::{Parser, Subcommand};
use fhsim::config::{self, InputError, ObserverKind};
use fhsim::observe::{CsvObserver, FnObserver, ObserverSet, Threaded};
use fhsim::simulation::{default_output_times, RunError, Simulation};
use std::io::{BufWriter, IsTerminal};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(name = "fhsim", version, about = "Time-domain simulation of marine systems from FhSim XML input")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a simulation and write its observers' output.
    Run {
        /// The input file (FhSim XML).
        file: PathBuf,
        /// Directory for the output files (default: the current directory).
        #[arg(short = 'o', long = "output-dir")]
        output_dir: Option<PathBuf>,
        /// Write run statistics as JSON to this file.
        #[arg(long)]
        stats: Option<PathBuf>,
        /// No progress bar, no warnings.
        #[arg(long)]
        quiet: bool,
        /// Let observer `File` names leave the output directory (absolute paths, `..`).
        #[arg(long)]
        allow_outside_output: bool,
        /// Write a checkpoint to this file as the run goes (and on SIGINT/SIGTERM), so that
        /// `--resume` can continue it.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// How often: wall-clock seconds (`60s`, the default), steps (`5000steps`) or
        /// simulated time (`10.0t`).
        #[arg(long, value_name = "INTERVAL")]
        checkpoint_every: Option<checkpoint::Every>,
        /// Continue the run saved in this checkpoint (written for this model by this fhsim);
        /// the output files are cut back to what it counts and extended, and checkpoints
        /// go on into it (or into --checkpoint's file).
        #[arg(long, value_name = "FILE")]
        resume: Option<PathBuf>,
    },
    /// Parse, assemble and validate an input file and print the resolved configuration.
    Check {
        file: PathBuf,
        /// Print the configuration as JSON (the configuration keys of `run --stats`).
        #[arg(long)]
        json: bool,
        /// Print the model's geometry as JSON instead (`{"names", "geometry"}`: the shapes'
        /// positions index `names`, the recorded columns), as the browser page draws it.
        #[arg(long, conflicts_with = "json")]
        geometry: bool,
    },
    /// Evaluate the Jacobian ∂f/∂x at the initial state (or at --time along the run) and
    /// write it in Matrix Market form, for looking at its sparsity in SciPy or MATLAB.
    Jacobian {
        file: PathBuf,
        /// The Matrix Market file to write.
        #[arg(long)]
        mtx: PathBuf,
        /// Integrate to this time first (default: TStart, the initial state).
        #[arg(long)]
        time: Option<f64>,
    },
    /// Compare methods, linear solvers and tolerances on one model: work-precision tables
    /// and plots.
    Compare(compare::CompareArgs),
    /// Run a model over a grid or a sample of parameters on every core, each case reduced to
    /// the statistics of chosen outputs (one JSON line per case); `merge` joins shards.
    Ensemble(ensemble::EnsembleArgs),
}

/// A failure with its exit code.
enum Failure {
    /// Bad input or configuration (exit 2), already printed.
    Input,
    /// The solver failed (exit 1), already printed.
    Solver,
    /// SIGINT or SIGTERM ended the run after a step (exit 130, as a shell reports SIGINT).
    Interrupted,
    /// Anything else (exit 2): printed by `main`.
    Other(anyhow::Error),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run { file, output_dir, stats, quiet, allow_outside_output, checkpoint, checkpoint_every, resume } => {
            let paths = OutputPaths { dir: output_dir, stats, allow_outside: allow_outside_output };
            let restart = Restart { checkpoint, every: checkpoint_every, resume };
            run(&file, &paths, &restart, quiet)
        }
        Command::Check { file, json, geometry } => check(&file, json, geometry),
        Command::Jacobian { file, mtx, time } => jacobian(&file, &mtx, time),
        Command::Compare(args) => compare::compare(&args),
        Command::Ensemble(args) => ensemble::ensemble(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Solver) => ExitCode::from(1),
        Err(Failure::Interrupted) => ExitCode::from(130),
        Err(Failure::Input) => ExitCode::from(2),
        Err(Failure::Other(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn print_input_errors(file: &Path, errors: &[InputError]) {
    for e in errors {
        eprintln!("error: {}:{}:{}: {}", file.display(), e.span.line, e.span.col, e.message);
    }
}

/// Read, parse and validate; build the simulation. Errors are printed here.
fn load(file: &Path, quiet: bool) -> Result<(Simulation, Duration), Failure> {
    let start = Instant::now();
    let text = std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let mut cfg = config::parse_str(&text).map_err(|errors| {
        print_input_errors(file, &errors);
        Failure::Input
    })?;
    config::load_data_files(&mut cfg, file.parent().unwrap_or(Path::new(""))).map_err(|errors| {
        print_input_errors(file, &errors);
        Failure::Input
    })?;
    let sim = Simulation::new(&cfg).map_err(|e| {
        print_input_errors(file, &e.errors);
        Failure::Input
    })?;
    if !quiet {
        for w in sim.warnings() {
            eprintln!("warning: {}:{}:{}: {}", file.display(), w.span.line, w.span.col, w.message);
        }
    }
    Ok((sim, start.elapsed()))
}

/// `<Diagnostics>` output: the sparsity summary and the Jacobian verification reports.
fn print_diagnostics(sim: &Simulation, file: &Path) {
    let d = &sim.config().integrator.diagnostics;
    if d.sparsity_log {
        let i = sim.info();
        let density = i.jacobian_nnz as f64 / (i.n_states.max(1) as f64).powi(2);
        eprintln!(
            "sparsity: {} states, {} non-zeros (density {density:.3e}), bandwidth {}/{} (lower/upper), {} component(s)",
            i.n_states, i.jacobian_nnz, i.bandwidth_lower, i.bandwidth_upper, i.n_components
        );
    }
    let Some(v) = &d.jacobian_verify else { return };
    for (t, report) in sim.model().verify_reports() {
        eprintln!(
            "jacobian verify at t = {t}: {} analytical blocks, worst relative error {:.3e}",
            report.blocks_checked, report.max_rel_error
        );
        if report.max_left_out > 0.0 {
            eprintln!(
                "jacobian verify at t = {t}: the entries the Jacobian leaves out on purpose (the waves' gradient in \
                 the positions) differ by up to {:.3e} relative, as expected",
                report.max_left_out
            );
        }
        for e in report.worst.iter().filter(|e| e.rel_error > v.tol) {
            eprintln!(
                "warning: {}:{}:{}: {} {}[{}, {}]: analytical {:e}, central difference {:e}, relative error {:.3e}{}",
                file.display(),
                v.span.line,
                v.span.col,
                e.object,
                e.block,
                e.row,
                e.col,
                e.analytical,
                e.finite_difference,
                e.rel_error,
                if e.outside_pattern { " (outside the declared sparsity)" } else { "" }
            );
        }
    }
}

fn check(file: &Path, json: bool, geometry: bool) -> Result<(), Failure> {
    let (mut sim, _) = load(file, json || geometry)?;
    if geometry {
        let g = sim.geometry();
        let out = serde_json::json!({ "names": sim.column_names(), "geometry": g });
        println!("{}", serde_json::to_string_pretty(&out).context("serializing the geometry")?);
        return Ok(());
    }
    if sim.config().integrator.diagnostics.jacobian_verify.is_some() {
        let (t0, x0) = (sim.t_start(), sim.model().initial_state().to_vec());
        sim.model_mut().run_jacobian_diagnostics(t0, &x0);
    }
    if !json {
        print_diagnostics(&sim, file);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(sim.info()).context("serializing the configuration")?);
    } else {
        let i = sim.info();
        println!("{}: ok", file.display());
        println!("  method          {} ({})", i.method, i.backend);
        println!("  states          {}", i.n_states);
        println!(
            "  jacobian        {} entries, bandwidth {}/{} (lower/upper), storage {}",
            i.jacobian_nnz, i.bandwidth_lower, i.bandwidth_upper, i.jacobian_type
        );
        println!("  components      {}", i.n_components);
        match (&i.auto_rule, &i.auto_reason) {
            (Some(_), Some(reason)) => println!("  linear solver   {} (auto, {reason})", i.linear_solver),
            _ => println!("  linear solver   {}", i.linear_solver),
        }
        if let Some(p) = &i.preconditioner {
            println!("  preconditioner  {p}");
        }
    }
    Ok(())
}

/// `fhsim jacobian`: ∂f/∂x at the initial state, or at `time` after integrating there.
fn jacobian(file: &Path, mtx: &Path, time: Option<f64>) -> Result<(), Failure> {
    let (mut sim, _) = load(file, true)?;
    if let Some(t) = time {
        if let Err(e) = sim.advance_to(t) {
            eprintln!("error: {}: {e}", file.display());
            return Err(Failure::Solver);
        }
    }
    let (t, x) = (sim.t(), sim.state().values().to_vec());
    let j = match sim.jacobian_at(t, &x) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: {}: {e}", file.display());
            return Err(Failure::Solver);
        }
    };
    sprs::io::write_matrix_market(mtx, &j).with_context(|| format!("cannot write {}", mtx.display()))?;
    eprintln!(
        "{}: {}×{} Jacobian at t = {t}, {} non-zeros → {}",
        file.display(),
        j.rows(),
        j.cols(),
        j.nnz(),
        mtx.display()
    );
    Ok(())
}

/// Where `run` writes: the output directory, the statistics file, and whether observer
/// files may leave the directory.
struct OutputPaths {
    dir: Option<PathBuf>,
    stats: Option<PathBuf>,
    allow_outside: bool,
}

/// Observer files stay inside the output directory (no absolute path, no `..`) unless
/// allowed, and never overwrite the input file. All violations are reported together.
fn check_observer_paths(sim: &Simulation, input: &Path, dir: &Path, allow_outside: bool) -> Vec<InputError> {
    use std::path::Component;
    let input_abs = std::fs::canonicalize(input).ok();
    let mut errors = Vec::new();
    for o in &sim.config().observers {
        let ObserverKind::Csv { file: name } = &o.kind;
        let p = Path::new(name);
        let escapes = p.is_absolute() || p.components().any(|c| !matches!(c, Component::Normal(_) | Component::CurDir));
        if escapes && !allow_outside {
            errors.push(InputError::new(
                o.span,
                format!(
                    "<Observer File=\"{name}\"> leaves the output directory; name a file inside it, or run with --allow-outside-output"
                ),
            ));
            continue;
        }
        let target = dir.join(p);
        let target_abs =
            target.parent().and_then(|d| std::fs::canonicalize(d).ok()).zip(target.file_name()).map(|(d, f)| d.join(f));
        if input_abs.is_some() && target_abs == input_abs {
            errors.push(InputError::new(
                o.span,
                format!("<Observer File=\"{name}\"> is the input file itself; name another file"),
            ));
        }
    }
    errors
}

/// `--checkpoint`, `--checkpoint-every`, `--resume`.
struct Restart {
    checkpoint: Option<PathBuf>,
    every: Option<checkpoint::Every>,
    resume: Option<PathBuf>,
}

/// One observer's file: where, which columns, when, and whether it has event rows.
struct OutputFile {
    path: PathBuf,
    columns: Option<Vec<usize>>,
    times: Vec<f64>,
    at_events: bool,
}

/// The CSV files a run writes, in observer order; a file without observers writes every
/// state to FILE.csv.
fn output_files(sim: &Simulation, file: &Path, dir: &Path) -> Vec<OutputFile> {
    let mut files = Vec::new();
    if sim.outputs().is_empty() {
        let stem = file.file_stem().map_or("out".into(), |s| s.to_string_lossy().into_owned());
        let path = dir.join(format!("{stem}.csv"));
        files.push(OutputFile {
            path,
            columns: None,
            times: default_output_times(sim.t_start(), sim.t_end()),
            at_events: false,
        });
    }
    for out in sim.outputs() {
        let ObserverKind::Csv { file: name } = &sim.config().observers[out.observer].kind;
        files.push(OutputFile {
            path: dir.join(name),
            columns: Some(out.columns.clone()),
            times: out.times.clone(),
            at_events: out.at_events,
        });
    }
    files
}

/// The observers over the files: created, or (resuming) cut back to the checkpoint's
/// positions and appended to. Formatting and writing run beside the integration (see
/// `observe::Threaded`).
fn open_observers(
    files: &[OutputFile],
    resume: Option<&[fhsim::observe::OutputPosition]>,
) -> Result<ObserverSet<'static>, Failure> {
    let mut observers = ObserverSet::new();
    for (k, f) in files.iter().enumerate() {
        let name = f.path.display().to_string();
        let csv = match resume {
            Some(at) => {
                let out = checkpoint::reopen(&f.path, &at[k]).with_context(|| format!("cannot reopen {name}"))?;
                CsvObserver::resuming(name.clone(), BufWriter::new(out), f.columns.clone(), &at[k])
            }
            None => {
                let out = std::fs::File::create(&f.path).with_context(|| format!("cannot create {name}"))?;
                CsvObserver::new(name.clone(), BufWriter::new(out), f.columns.clone())
            }
        };
        let observer = Threaded::new(name, csv);
        if f.at_events {
            observers.add_at_events(observer, f.times.clone());
        } else {
            observers.add(observer, f.times.clone());
        }
    }
    Ok(observers)
}

/// `--resume`: the checkpoint read and restored into `sim`, and the output files checked
/// against it; nothing on disk is changed here.
fn resume_from(
    sim: &mut Simulation,
    path: &Path,
    files: &[OutputFile],
) -> Result<fhsim::checkpoint::Checkpoint, Failure> {
    let fail = |e: checkpoint::ResumeError| {
        eprintln!("error: {}: {e}", path.display());
        Failure::Input
    };
    let cp = checkpoint::read(path).map_err(fail)?;
    sim.restore(&cp).map_err(|e| fail(checkpoint::ResumeError::Checkpoint(e)))?;
    let paths: Vec<PathBuf> = files.iter().map(|f| f.path.clone()).collect();
    checkpoint::check_outputs(&cp.state.outputs, &paths).map_err(fail)?;
    Ok(cp)
}

/// The statistics of a run that ended, and the failure to exit with (its message printed).
fn outcome_of(
    result: Result<fhsim::simulation::RunOutcome, RunError>,
    file: &Path,
) -> Result<(stats::Outcome, Option<Failure>), Failure> {
    match result {
        Ok(out) => Ok((stats::Outcome::from_run(&out), None)),
        Err(RunError::Integration(e)) => {
            eprintln!("error: {}: {e}", file.display());
            eprintln!("hint: {}", e.reason.hint());
            eprintln!("{}", stats::summary_line(&e.stats));
            let f = if e.reason == fhsim::integrate::FailReason::Interrupted {
                Failure::Interrupted
            } else {
                Failure::Solver
            };
            Ok((stats::Outcome::from_failure(&e), Some(f)))
        }
        Err(e) => Err(Failure::Other(anyhow::Error::new(e))),
    }
}

fn run(file: &Path, paths: &OutputPaths, restart: &Restart, quiet: bool) -> Result<(), Failure> {
    let (mut sim, setup) = load(file, quiet)?;
    if restart.every.is_some() && restart.checkpoint.is_none() && restart.resume.is_none() {
        eprintln!("error: --checkpoint-every needs --checkpoint FILE");
        return Err(Failure::Input);
    }
    let stats_path = paths.stats.as_deref();
    let dir = paths.dir.clone().unwrap_or_else(|| PathBuf::from("."));
    let path_errors = check_observer_paths(&sim, file, &dir, paths.allow_outside);
    if !path_errors.is_empty() {
        print_input_errors(file, &path_errors);
        return Err(Failure::Input);
    }
    let files = output_files(&sim, file, &dir);
    let resumed = match &restart.resume {
        Some(p) => Some(resume_from(&mut sim, p, &files)?),
        None => None,
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let observers = open_observers(&files, resumed.as_ref().map(|c| c.state.outputs.as_slice()))?;
    sim.set_output_times(observers.timeline());

    let show_bar = !quiet && std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::hidden();
    bar.set_length(1000);
    let (t0, t_end) = (sim.t_start(), sim.t_end());
    let started = Instant::now();
    let progress = FnObserver(|t: f64, _: &fhsim::observe::StateView<'_>| {
        if show_bar && bar.is_hidden() && started.elapsed() > Duration::from_secs(1) {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        bar.set_position((1000.0 * (t - t0) / (t_end - t0).max(f64::MIN_POSITIVE)) as u64);
    });
    let stop = fhsim::integrate::StopFlag::default();
    #[cfg(unix)]
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone()).context("cannot install the signal handler")?;
    }
    sim.set_stop_flag(stop.clone());
    let mut sink = restart.checkpoint.as_ref().or(restart.resume.as_ref()).map(|p| {
        let every = restart.every.unwrap_or(checkpoint::Every::Wall(Duration::from_secs(60)));
        let outputs = files.iter().map(|f| f.path.clone()).collect();
        checkpoint::FileSink::new(p.clone(), every, stop.clone(), outputs, sim.t())
    });
    let sink_ref = sink.as_mut().map(|s| s as &mut dyn fhsim::simulation::CheckpointSink);
    let result = sim.run_with_checkpoints(&mut (observers, progress), sink_ref);
    let wall = started.elapsed();
    bar.finish_and_clear();

    let (outcome, failure) = outcome_of(result, file)?;
    if let Some(p) = stats_path {
        let resumed_at = resumed.as_ref().map(|c| c.state.t);
        let checkpoints = sink.as_ref().map_or(serde_json::Value::Null, |s| s.written.to_json(resumed_at));
        let json = stats::to_json(sim.info(), &outcome, setup, wall, checkpoints);
        std::fs::write(p, json).with_context(|| format!("cannot write {}", p.display()))?;
    }
    if !quiet {
        print_diagnostics(&sim, file);
        if failure.is_none() {
            eprintln!("{}", stats::summary_line(&outcome.stats));
        }
    }
    match failure {
        Some(f) => Err(f),
        None => Ok(()),
    }
}
