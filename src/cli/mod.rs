//! The command line: argument parsing, file I/O, timing, progress and exit codes
//! (0 success, 1 solver failure, 2 bad input or configuration). No numerics here.

mod stats;

use anyhow::Context;
use clap::{Parser, Subcommand};
use fhsim::config::{self, InputError, ObserverKind, SimConfig};
use fhsim::integrate::engine::{self, RunError};
use fhsim::observe::{CsvObserver, ObserverSet};
use fhsim::simulation::Simulation;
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
    },
    /// Parse, assemble and validate an input file and print the resolved configuration.
    Check {
        file: PathBuf,
        /// Print the configuration as JSON (the configuration keys of `run --stats`).
        #[arg(long)]
        json: bool,
    },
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
        Command::Run { file, output_dir, stats, quiet, allow_outside_output } => {
            let paths = OutputPaths { dir: output_dir, stats, allow_outside: allow_outside_output };
            run(&file, &paths, quiet)
        }
        Command::Check { file, json } => check(&file, json),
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
fn load(file: &Path, quiet: bool) -> Result<(SimConfig, Simulation, Duration), Failure> {
    let start = Instant::now();
    let text = std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let cfg = config::parse_str(&text).map_err(|errors| {
        print_input_errors(file, &errors);
        Failure::Input
    })?;
    let sim = Simulation::new(&cfg).map_err(|errors| {
        print_input_errors(file, &errors);
        Failure::Input
    })?;
    if !quiet {
        for w in &sim.warnings {
            eprintln!("warning: {}:{}:{}: {}", file.display(), w.span.line, w.span.col, w.message);
        }
    }
    Ok((cfg, sim, start.elapsed()))
}

/// `<Diagnostics>` output: the sparsity summary and the Jacobian verification reports.
fn print_diagnostics(cfg: &SimConfig, sim: &Simulation, file: &Path) {
    let d = &cfg.integrator.diagnostics;
    if d.sparsity_log {
        let i = &sim.info;
        let density = i.jacobian_nnz as f64 / (i.n_states.max(1) as f64).powi(2);
        eprintln!(
            "sparsity: {} states, {} non-zeros (density {density:.3e}), bandwidth {}/{} (lower/upper), {} component(s)",
            i.n_states, i.jacobian_nnz, i.bandwidth_lower, i.bandwidth_upper, i.n_components
        );
    }
    let Some(v) = &d.jacobian_verify else { return };
    for (t, report) in sim.model.verify_reports() {
        eprintln!(
            "jacobian verify at t = {t}: {} analytical blocks, worst relative error {:.3e}",
            report.blocks_checked, report.max_rel_error
        );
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

fn check(file: &Path, json: bool) -> Result<(), Failure> {
    let (cfg, mut sim, _) = load(file, json)?;
    if cfg.integrator.diagnostics.jacobian_verify.is_some() {
        let x0 = sim.model.initial_state().to_vec();
        sim.model.run_jacobian_diagnostics(sim.t0, &x0);
    }
    if !json {
        print_diagnostics(&cfg, &sim, file);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&sim.info).context("serializing the configuration")?);
    } else {
        let i = &sim.info;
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

/// 101 evenly spaced times (the default output schedule).
fn default_times(t0: f64, t1: f64) -> Vec<f64> {
    (0..=100).map(|k| if k == 100 { t1 } else { t0 + (t1 - t0) * k as f64 / 100.0 }).collect()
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
fn check_observer_paths(cfg: &SimConfig, input: &Path, dir: &Path, allow_outside: bool) -> Vec<InputError> {
    use std::path::Component;
    let input_abs = std::fs::canonicalize(input).ok();
    let mut errors = Vec::new();
    for o in &cfg.observers {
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

fn run(file: &Path, paths: &OutputPaths, quiet: bool) -> Result<(), Failure> {
    let (cfg, mut sim, setup) = load(file, quiet)?;
    let stats_path = paths.stats.as_deref();
    let dir = paths.dir.clone().unwrap_or_else(|| PathBuf::from("."));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let path_errors = check_observer_paths(&cfg, file, &dir, paths.allow_outside);
    if !path_errors.is_empty() {
        print_input_errors(file, &path_errors);
        return Err(Failure::Input);
    }

    let mut observers = ObserverSet::new();
    let names = sim.model.state_names().to_vec();
    if cfg.observers.is_empty() {
        let stem = file.file_stem().map_or("out".into(), |s| s.to_string_lossy().into_owned());
        let path = dir.join(format!("{stem}.csv"));
        let f = std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
        let cols = (0..names.len()).collect();
        observers.add(
            Box::new(CsvObserver::new(path.display().to_string(), BufWriter::new(f), cols, &names)),
            default_times(sim.t0, sim.t_end),
        );
    }
    for o in &cfg.observers {
        let ObserverKind::Csv { file: name } = &o.kind;
        let cols = sim.model.select_states(&o.states).map_err(|errors| {
            print_input_errors(file, &errors);
            Failure::Input
        })?;
        let path = dir.join(name);
        let f = std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
        let times = o.times.clone().unwrap_or_else(|| default_times(sim.t0, sim.t_end));
        observers.add(Box::new(CsvObserver::new(path.display().to_string(), BufWriter::new(f), cols, &names)), times);
    }

    let show_bar = !quiet && std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::hidden();
    bar.set_length(1000);
    let (t0, t_end) = (sim.t0, sim.t_end);
    let started = Instant::now();
    let mut progress = |t: f64| {
        if show_bar && bar.is_hidden() && started.elapsed() > Duration::from_secs(1) {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        bar.set_position((1000.0 * (t - t0) / (t_end - t0).max(f64::MIN_POSITIVE)) as u64);
    };
    let stop = fhsim::integrate::StopFlag::default();
    #[cfg(unix)]
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone()).context("cannot install the signal handler")?;
    }
    sim.integrator.set_stop_flag(stop);
    let x0 = sim.model.initial_state().to_vec();
    let Simulation { model, integrator, info, .. } = &mut sim;
    let result = engine::run(model, integrator.as_mut(), t0, &x0, t_end, &mut observers, &mut progress);
    let wall = started.elapsed();
    bar.finish_and_clear();

    let (outcome, failure) = match result {
        Ok(out) => (stats::Outcome::from_run(&out), None),
        Err(RunError::Integration(e)) => {
            eprintln!("error: {}: {e}", file.display());
            eprintln!("hint: {}", e.reason.hint());
            eprintln!("{}", stats::summary_line(&e.stats));
            let f = if e.reason == fhsim::integrate::FailReason::Interrupted {
                Failure::Interrupted
            } else {
                Failure::Solver
            };
            (stats::Outcome::from_failure(&e), Some(f))
        }
        Err(RunError::Observer(e)) => return Err(Failure::Other(anyhow::Error::new(e))),
    };
    if let Some(p) = stats_path {
        let json = stats::to_json(info, &outcome, setup, wall);
        std::fs::write(p, json).with_context(|| format!("cannot write {}", p.display()))?;
    }
    if !quiet {
        print_diagnostics(&cfg, &sim, file);
        if failure.is_none() {
            eprintln!("{}", stats::summary_line(&outcome.stats));
        }
    }
    match failure {
        Some(f) => Err(f),
        None => Ok(()),
    }
}
