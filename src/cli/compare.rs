//! `fhsim compare`: reads the model and the sweep, runs the comparison (the library's
//! `compare`), prints the Markdown table and writes the JSON, JSONL, CSV, Markdown and SVG
//! files.

use super::plot::{work_precision_svg, Axis};
use super::Failure;
use anyhow::Context;
use fhsim::compare::{
    report, Clock, CompareError, CompareOptions, Comparison, Metric, Model, Plan, Reference, ReferenceValues, Sweep,
};
use fhsim::config::Span;
use serde_json::{Map, Value};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The subcommand's arguments.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// The model (FhSim XML); every setup starts from it.
    model: PathBuf,
    /// The sweep file (JSON; its schema is in docs/compare.md).
    #[arg(long)]
    sweep: PathBuf,
    /// Timed runs per point after the warm-up run.
    #[arg(long, default_value_t = 10)]
    repeats: usize,
    /// A point whose warm-up run takes longer than this is not repeated.
    #[arg(long, default_value_t = 2.0)]
    max_seconds: f64,
    /// The accuracy measure of the `error` column.
    #[arg(long, value_enum, default_value_t = MetricArg::Final)]
    metric: MetricArg,
    /// The setup the times are relative to (default: the first).
    #[arg(long)]
    baseline: Option<String>,
    /// Write the whole comparison as one JSON document.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write one JSON line per point as it finishes.
    #[arg(long)]
    jsonl: Option<PathBuf>,
    /// Write one CSV row per point.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write the Markdown table (also printed on stdout).
    #[arg(long)]
    md: Option<PathBuf>,
    /// Write the work-precision plot as SVG.
    #[arg(long)]
    svg: Option<PathBuf>,
    /// The plot's horizontal axis.
    #[arg(long, value_enum, default_value_t = Axis::Error)]
    x: Axis,
    /// The plot's vertical axis.
    #[arg(long, value_enum, default_value_t = Axis::Time)]
    y: Axis,
    /// No progress bar, no warnings.
    #[arg(long)]
    quiet: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum MetricArg {
    Final,
    L2,
    Linf,
    Mescd,
}

impl MetricArg {
    fn metric(self) -> Metric {
        match self {
            MetricArg::Final => Metric::Final,
            MetricArg::L2 => Metric::L2,
            MetricArg::Linf => Metric::Linf,
            MetricArg::Mescd => Metric::Mescd,
        }
    }
}

struct Monotonic(Instant);

impl Clock for Monotonic {
    fn seconds(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}

fn at(file: &Path, span: Span) -> String {
    if span.line == 0 {
        file.display().to_string()
    } else {
        format!("{}:{}:{}", file.display(), span.line, span.col)
    }
}

/// Prints why the comparison cannot start; the exit code follows.
fn report_error(args: &CompareArgs, e: &CompareError) -> Failure {
    match e {
        CompareError::Sweep(e) => eprintln!("error: {}: {}", at(&args.sweep, e.span), e.message),
        CompareError::Setup { setup, span, errors } => {
            for e in errors.iter() {
                // A setting the setup applies has no place in the model file: point at the setup.
                let place = if e.span.line == 0 { at(&args.sweep, *span) } else { at(&args.model, e.span) };
                eprintln!("error: {place}: setup \"{setup}\": {}", e.message);
            }
        }
        CompareError::Reference(m) => eprintln!("error: {}: reference: {m}", args.sweep.display()),
        CompareError::ReferenceRun(e) => {
            eprintln!("error: {}: the reference run failed: {e}", args.model.display());
            eprintln!("hint: {}", e.reason.hint());
            return Failure::Solver;
        }
    }
    Failure::Input
}

/// The machine's CPU, from /proc/cpuinfo where there is one.
fn cpu_model() -> Option<String> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("model name"))?;
    Some(line.split_once(':')?.1.trim().to_string())
}

/// UTC now as `YYYY-MM-DDTHH:MM:SSZ` (civil-from-days, H. Hinnant's algorithm).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn write(path: &Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// The reference values: the reference run's, or the file's (relative to the sweep file).
fn load_reference(args: &CompareArgs, sweep: &Sweep, plan: &Plan<'_>) -> Result<ReferenceValues, Failure> {
    Ok(match (&sweep.reference, plan.run_reference()) {
        (_, Some(r)) => r.map_err(|e| report_error(args, &e))?,
        (Reference::File(f), None) => {
            let path = args.sweep.parent().unwrap_or(Path::new(".")).join(f);
            let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
            ReferenceValues::from_csv(&text).map_err(|m| {
                eprintln!("error: {}: {m}", path.display());
                Failure::Input
            })?
        }
        (Reference::Run { .. }, None) => unreachable!("a run reference is always planned"),
    })
}

/// The files asked for, after the run.
fn write_outputs(args: &CompareArgs, comparison: &Comparison, table: &str) -> Result<(), Failure> {
    if let Some(p) = &args.md {
        write(p, table)?;
    }
    if let Some(p) = &args.json {
        let mut meta = Map::new();
        meta.insert("git_revision".into(), option_env!("FHSIM_GIT_REVISION").map_or(Value::Null, Value::from));
        meta.insert("cpu".into(), cpu_model().map_or(Value::Null, Value::from));
        meta.insert("date".into(), Value::from(utc_now()));
        meta.insert("model".into(), Value::from(args.model.display().to_string()));
        meta.insert("sweep".into(), Value::from(args.sweep.display().to_string()));
        write(p, &report::json(comparison, meta))?;
    }
    if let Some(p) = &args.csv {
        write(p, &report::csv(comparison))?;
    }
    if let Some(p) = &args.svg {
        let svg = work_precision_svg(comparison, args.x, args.y).map_err(anyhow::Error::msg)?;
        write(p, &svg)?;
    }
    Ok(())
}

pub fn compare(args: &CompareArgs) -> Result<(), Failure> {
    let read = |p: &Path| std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()));
    let model_text = read(&args.model)?;
    // The data files the model names, beside it (a model that does not parse reports its
    // errors below).
    let files = match fhsim::config::parse_str(&model_text) {
        Ok(mut cfg) => fhsim::config::load_data_files(&mut cfg, args.model.parent().unwrap_or(Path::new("")))
            .map(|()| cfg.data_files),
        Err(_) => Ok(Default::default()),
    };
    let files = files.map_err(|errors| {
        super::print_input_errors(&args.model, &errors);
        Failure::Input
    })?;
    let model = Model::parse_with(&model_text, &files).map_err(|e| {
        super::print_input_errors(&args.model, &e.errors);
        Failure::Input
    })?;
    let sweep = Sweep::parse(&read(&args.sweep)?).map_err(|e| report_error(args, &e.into()))?;
    if let Some(b) = &args.baseline {
        if !sweep.setups.iter().any(|s| &s.name == b) {
            let names: Vec<&str> = sweep.setups.iter().map(|s| s.name.as_str()).collect();
            eprintln!(
                "error: --baseline \"{b}\" is not a setup of {} (it has: {})",
                args.sweep.display(),
                names.join(", ")
            );
            return Err(Failure::Input);
        }
    }
    if args.max_seconds.is_nan() || args.max_seconds < 0.0 {
        eprintln!("error: --max-seconds must be a number ≥ 0, not {}", args.max_seconds);
        return Err(Failure::Input);
    }
    let plan = Plan::new(&model, &sweep).map_err(|e| report_error(args, &e))?;
    if !args.quiet {
        for w in plan.warnings() {
            eprintln!("warning: {}: {w}", args.sweep.display());
        }
    }
    let reference = load_reference(args, &sweep, &plan)?;
    let options = CompareOptions { repeats: args.repeats, max_seconds: args.max_seconds, metric: args.metric.metric() };
    let mut jsonl = match &args.jsonl {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => None,
    };
    let bar = indicatif::ProgressBar::hidden();
    bar.set_length(plan.points().len() as u64);
    if !args.quiet && std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
    }
    let mut write_error = None;
    let clock = Monotonic(Instant::now());
    let result = plan.run(&reference, &options, &clock, &mut |p| {
        bar.inc(1);
        if let Some(w) = jsonl.as_mut() {
            // Flushed per line: an interrupted comparison keeps the points it finished.
            let line = report::jsonl_line(options.metric, p);
            if let Err(e) = writeln!(w, "{line}").and_then(|_| w.flush()) {
                write_error.get_or_insert(e);
            }
        }
    });
    bar.finish_and_clear();
    let comparison = result.map_err(|e| report_error(args, &e))?;
    if let Some(e) = write_error {
        return Err(anyhow::Error::new(e).context("cannot write the JSONL file").into());
    }
    let table = report::markdown(&comparison, args.baseline.as_deref());
    print!("{table}");
    write_outputs(args, &comparison, &table)
}
