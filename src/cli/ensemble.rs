//! `fhsim ensemble MODEL --cases CASES.json [--jobs N] [--shard K/N] [--out FILE] [--resume]`
//! and `fhsim ensemble merge PART… --out ALL`: the cases checked, run on threads (the
//! library's `ensemble::pool`), one JSON line per case written and flushed as it finishes,
//! the summary printed at the end.

use super::Failure;
use anyhow::Context;
use fhsim::ensemble::{merge_rows, pool, CaseRow, Cases, Plan, PlanError};
use std::collections::BTreeSet;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

/// The subcommand's arguments.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EnsembleArgs {
    #[command(subcommand)]
    merge: Option<MergeCommand>,
    /// The model (FhSim XML); every case starts from it.
    model: Option<PathBuf>,
    /// The cases file (JSON; its schema is in docs/ensembles.md).
    #[arg(long)]
    cases: Option<PathBuf>,
    /// Cases run at once (default: the machine's cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only the K-th of N shards (1-based), as one task of a job array: the cases whose
    /// index is K − 1 modulo N.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// The rows, one JSON line per case (default: stdout).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write each case's whole series of the outputs, as DIR/case-INDEX.csv (the CSV of
    /// `fhsim run`, the output columns alone).
    #[arg(long, value_name = "DIR")]
    series: Option<PathBuf>,
    /// Skip the cases whose rows --out holds already, and append the others.
    #[arg(long)]
    resume: bool,
    /// No progress bar and no summary.
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Subcommand)]
enum MergeCommand {
    /// Join the rows of several runs (the shards of a job array) in case order.
    Merge {
        /// The parts (JSON lines).
        parts: Vec<PathBuf>,
        /// The joined rows.
        #[arg(long)]
        out: PathBuf,
    },
}

/// `K/N` with 1 ≤ K ≤ N.
fn parse_shard(s: &str) -> Option<(usize, usize)> {
    let (k, n) = s.split_once('/')?;
    let (k, n) = (k.trim().parse().ok()?, n.trim().parse().ok()?);
    (1..=n).contains(&k).then_some((k, n))
}

fn input_error(file: &Path, e: &fhsim::config::InputError) {
    eprintln!("error: {}:{}:{}: {}", file.display(), e.span.line, e.span.col, e.message);
}

pub fn ensemble(args: &EnsembleArgs) -> Result<(), Failure> {
    if let Some(MergeCommand::Merge { parts, out }) = &args.merge {
        return merge(parts, out);
    }
    let (Some(model), Some(cases_path)) = (&args.model, &args.cases) else {
        eprintln!("error: fhsim ensemble MODEL.xml --cases CASES.json (or fhsim ensemble merge PART… --out ALL)");
        return Err(Failure::Input);
    };
    let shard = match &args.shard {
        Some(s) => Some(parse_shard(s).ok_or_else(|| {
            eprintln!("error: --shard {s}: write K/N with 1 ≤ K ≤ N (the K-th of N shards)");
            Failure::Input
        })?),
        None => None,
    };
    if args.resume && args.out.is_none() {
        eprintln!("error: --resume needs --out FILE (the rows to go on from)");
        return Err(Failure::Input);
    }
    let jobs = pool::jobs_or_cores(args.jobs);
    let plan = load_plan(model, cases_path, jobs)?;
    let done = match (&args.out, args.resume) {
        (Some(out), true) => done_cases(out)?,
        _ => BTreeSet::new(),
    };
    let mut indices = plan.shard_indices(shard.map(|(k, n)| (k - 1, n)));
    indices.retain(|i| !done.contains(i));
    let mut out: Box<dyn Write> = match &args.out {
        Some(p) => {
            let f =
                std::fs::OpenOptions::new().create(true).append(args.resume).write(true).truncate(!args.resume).open(p);
            Box::new(f.with_context(|| format!("cannot write {}", p.display()))?)
        }
        None => Box::new(std::io::stdout()),
    };
    let stop = fhsim::integrate::StopFlag::default();
    #[cfg(unix)]
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone()).context("cannot install the signal handler")?;
    }
    let bar = progress(indices.len(), args.quiet);
    let mut summary = Summary::default();
    let mut write_error = None;
    if let Some(dir) = &args.series {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let open_series = |index: usize| -> Result<Box<dyn fhsim::observe::Observer>, String> {
        let dir = args.series.as_ref().expect("only with --series");
        let path = dir.join(format!("case-{index}.csv"));
        let f = std::fs::File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        let name = path.display().to_string();
        Ok(Box::new(fhsim::observe::CsvObserver::new(name, std::io::BufWriter::new(f), None)))
    };
    let series: Option<pool::SeriesFor<'_>> = args.series.as_ref().map(|_| &open_series as pool::SeriesFor<'_>);
    pool::run_cases(&plan, &indices, jobs, Some(&stop), series, |row| {
        // Each row reaches the file whole, at once.
        let line = format!("{}\n", row.json_line());
        if let Err(e) = out.write_all(line.as_bytes()).and_then(|()| out.flush()) {
            write_error.get_or_insert(e);
        }
        summary.add(&row);
        if row.status != "ok" {
            bar.set_message(format!("{} failed", summary.ran - summary.ok));
        }
        bar.inc(1);
    });
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(Failure::Other(anyhow::Error::new(e).context("cannot write the rows")));
    }
    if !args.quiet {
        eprint!("{}", summary.text(indices.len()));
    }
    if stop.load(std::sync::atomic::Ordering::Relaxed) {
        return Err(Failure::Interrupted);
    }
    Ok(())
}

/// The model and the cases read, and every case checked by building it (on `jobs` threads);
/// every error printed with its file, line and column.
fn load_plan(model: &Path, cases_path: &Path, jobs: usize) -> Result<Plan, Failure> {
    let text = std::fs::read_to_string(model).with_context(|| format!("cannot read {}", model.display()))?;
    let cases_text =
        std::fs::read_to_string(cases_path).with_context(|| format!("cannot read {}", cases_path.display()))?;
    let objects = Plan::object_names(&text).map_err(|e| {
        e.errors.iter().for_each(|e| input_error(model, e));
        Failure::Input
    })?;
    let cases = Cases::parse(&cases_text, &objects).map_err(|e| {
        eprintln!("error: {}:{}:{}: {}", cases_path.display(), e.span.line, e.span.col, e.message);
        Failure::Input
    })?;
    Plan::new(&text, model.parent(), cases, jobs).map_err(|e| {
        match e {
            PlanError::Model(errors) => errors.errors.iter().for_each(|e| input_error(model, e)),
            PlanError::Case { index, values, errors } => {
                for e in &errors.errors {
                    eprintln!(
                        "error: case {index} ({values}): {}:{}:{}: {}",
                        model.display(),
                        e.span.line,
                        e.span.col,
                        e.message
                    );
                }
            }
        }
        Failure::Input
    })
}

/// The cases whose rows `out` holds (for `--resume`); a file that does not exist holds none.
fn done_cases(out: &Path) -> Result<BTreeSet<usize>, Failure> {
    let Ok(text) = std::fs::read_to_string(out) else { return Ok(BTreeSet::new()) };
    let mut done = BTreeSet::new();
    for (k, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let v: serde_json::Value = serde_json::from_str(line).map_err(|e| {
            eprintln!(
                "error: {}:{}: not a row ({e}); an interrupted write? remove the line to resume",
                out.display(),
                k + 1
            );
            Failure::Input
        })?;
        if let Some(i) = v.get("index").and_then(serde_json::Value::as_u64) {
            done.insert(i as usize);
        }
    }
    Ok(done)
}

fn progress(len: usize, quiet: bool) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    let style = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} cases {msg}, {eta} left")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// For each statistic of each column, its least, mean and largest value over the cases that
/// ran to their end, kept as running values (the rows themselves are not kept).
#[derive(Default)]
struct Summary {
    ran: usize,
    ok: usize,
    /// (column, statistic) → (least, sum, largest, count).
    by: std::collections::BTreeMap<(String, String), (f64, f64, f64, usize)>,
    /// The cases' values but their seeds → column → the maxima over the seeds (when a seed
    /// varies).
    maxima: std::collections::BTreeMap<String, std::collections::BTreeMap<String, Vec<f64>>>,
}

/// A varied key that is a sea's seed (`…Seed`).
fn is_seed(key: &str) -> bool {
    key.rsplit('.').next() == Some("Seed")
}

impl Summary {
    fn add(&mut self, row: &CaseRow) {
        let values: Vec<(String, String)> = row.case.values.iter().map(|(k, v)| (k.clone(), v.attr_text())).collect();
        self.add_parts(row.status == "ok", &values, &row.statistics);
    }

    /// A row of a JSON-lines file (`merge`).
    fn add_json(&mut self, row: &serde_json::Value) {
        let text = |v: &serde_json::Value| v.as_str().map_or_else(|| v.to_string(), String::from);
        let values: Vec<(String, String)> = row["overrides"]
            .as_object()
            .map(|o| o.iter().map(|(k, v)| (k.clone(), text(v))).collect())
            .unwrap_or_default();
        let statistics: Vec<(String, Vec<(String, f64)>)> = row["statistics"]
            .as_object()
            .map(|o| {
                o.iter()
                    .map(|(col, s)| {
                        let s = s
                            .as_object()
                            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.as_f64().unwrap_or(f64::NAN))).collect());
                        (col.clone(), s.unwrap_or_default())
                    })
                    .collect()
            })
            .unwrap_or_default();
        self.add_parts(row["status"] == "ok", &values, &statistics);
    }

    fn add_parts(&mut self, ok: bool, values: &[(String, String)], statistics: &[(String, Vec<(String, f64)>)]) {
        self.ran += 1;
        if !ok {
            return;
        }
        self.ok += 1;
        if values.iter().any(|(k, _)| is_seed(k)) {
            let others: Vec<String> =
                values.iter().filter(|(k, _)| !is_seed(k)).map(|(k, v)| format!("{k} = {v}")).collect();
            let group = self.maxima.entry(others.join(", ")).or_default();
            for (col, stats) in statistics {
                if let Some((_, v)) = stats.iter().find(|(k, _)| k == "max") {
                    group.entry(col.clone()).or_default().push(*v);
                }
            }
        }
        for (col, stats) in statistics {
            for (k, v) in stats {
                let e = self.by.entry((col.clone(), k.clone())).or_insert((f64::INFINITY, 0.0, f64::NEG_INFINITY, 0));
                *e = (e.0.min(*v), e.1 + v, e.2.max(*v), e.3 + 1);
            }
        }
    }

    fn text(&self, planned: usize) -> String {
        use std::fmt::Write as _;
        let mut s = format!("{} of {planned} cases ran, {} to their end\n", self.ran, self.ok);
        for ((col, k), (lo, sum, hi, n)) in &self.by {
            let mean = sum / *n as f64;
            let _ = writeln!(s, "  {col} {k}: min {lo:.6e}  mean {mean:.6e}  max {hi:.6e}");
        }
        for (group, columns) in &self.maxima {
            let label = if group.is_empty() { "all cases".to_string() } else { group.clone() };
            for (col, maxima) in columns {
                if let Some(g) = fhsim::ensemble::Gumbel::fit(maxima) {
                    let (mpm, beta, n) = (g.most_probable_maximum(), g.scale, maxima.len());
                    let _ = writeln!(s, "  Gumbel of {col} max over {n} seeds ({label}): most probable maximum {mpm:.6e}, scale {beta:.6e}");
                }
            }
        }
        s
    }
}

fn merge(parts: &[PathBuf], out: &Path) -> Result<(), Failure> {
    let mut lines = Vec::new();
    for p in parts {
        let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        lines.extend(text.lines().map(String::from));
    }
    let rows = merge_rows(&lines).map_err(|e| {
        eprintln!("error: {e}");
        Failure::Input
    })?;
    let mut text = rows.join("\n");
    text.push('\n');
    std::fs::write(out, text).with_context(|| format!("cannot write {}", out.display()))?;
    let mut summary = Summary::default();
    for row in &rows {
        summary.add_json(&serde_json::from_str(row).expect("merge_rows parsed it"));
    }
    eprint!("{}", summary.text(rows.len()));
    Ok(())
}
