//! The cases of an ensemble built and run: a case's configuration (the model file with its
//! values applied), the observer that reduces the chosen outputs while the case runs, and
//! the row a case gives.

use super::cases::{CaseValue, Cases, Target};
use super::stats::{Reducer, Statistic};
use crate::config::{
    self, InputError, ObserverConfig, ObserverKind, Overrides, PortRef, SimConfig, Span, StateSelection,
};
use crate::model::InitialStateCache;
use crate::objects::Registry;
use crate::observe::{ObserveError, Observer, StateView};
use crate::simulation::{InputErrors, RunError, Simulation};
use serde_json::{Map, Value};

/// A case: its index and its value of each varied key.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Its index among all the cases.
    pub index: usize,
    /// `(key, value)` in the cases file's order.
    pub values: Vec<(String, CaseValue)>,
}

/// What one case gave: one JSON line of `fhsim ensemble`'s output.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseRow {
    /// The case.
    pub case: Case,
    /// `ok`, `failed` (the integrator stopped: `reason`), or `panicked`.
    pub status: &'static str,
    /// Why it did not reach its end.
    pub reason: Option<String>,
    /// The time reached.
    pub t_reached: f64,
    /// Per output column (and per 3-vector output's norm, `|Obj.Port|`): each statistic.
    pub statistics: Vec<(String, Vec<(String, f64)>)>,
    /// The integrator's steps.
    pub steps: u64,
    /// The wall time of the case in seconds (the one field that differs between runs).
    pub wall_s: f64,
}

impl CaseRow {
    /// A case that did not run to its end for `reason`, before it had a state to report.
    pub fn failed(case: Case, reason: String) -> CaseRow {
        CaseRow { status: "failed", reason: Some(reason), ..CaseRow::panicked(case, String::new()) }
    }

    /// A case that panicked (its message as the reason).
    pub fn panicked(case: Case, message: String) -> CaseRow {
        let reason = Some(format!("panicked: {message}"));
        CaseRow { case, status: "panicked", reason, t_reached: f64::NAN, statistics: Vec::new(), steps: 0, wall_s: 0.0 }
    }

    /// The row as one JSON line (no newline).
    pub fn json_line(&self) -> String {
        let overrides: Map<String, Value> = self.case.values.iter().map(|(k, v)| (k.clone(), v.json())).collect();
        let statistics: Map<String, Value> = self
            .statistics
            .iter()
            .map(|(col, s)| (col.clone(), Value::Object(s.iter().map(|(k, v)| (k.clone(), Value::from(*v))).collect())))
            .collect();
        let mut row = Map::new();
        row.insert("index".into(), Value::from(self.case.index));
        row.insert("overrides".into(), Value::Object(overrides));
        row.insert("status".into(), Value::from(self.status));
        row.insert("reason".into(), self.reason.clone().map_or(Value::Null, Value::from));
        row.insert("t_reached".into(), Value::from(self.t_reached));
        row.insert("statistics".into(), Value::Object(statistics));
        row.insert("steps".into(), Value::from(self.steps));
        row.insert("wall_s".into(), Value::from(self.wall_s));
        serde_json::to_string(&Value::Object(row)).expect("JSON of plain values")
    }
}

/// Why an ensemble cannot run.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The model file itself is bad.
    #[error(transparent)]
    Model(#[from] InputErrors),
    /// A case's configuration is bad (every error a run of it would give).
    #[error("case {index} ({values}): {errors}")]
    Case {
        /// The case.
        index: usize,
        /// Its values, `key = value, …`.
        values: String,
        /// The errors (line 0: in a value the case sets).
        errors: InputErrors,
    },
}

/// An ensemble ready to run: the model's text, its data files' folder and the cases, every
/// case checked by building it.
#[derive(Clone, Debug)]
pub struct Plan {
    text: String,
    dir: Option<std::path::PathBuf>,
    cases: Cases,
    times: Vec<f64>,
    /// The lines' relaxed shapes and the other costly default states, computed once for
    /// the cases that share them (the check's build and the run's, and every case that
    /// leaves a line and its ends alone).
    initial_states: std::sync::Arc<InitialStateCache>,
}

impl Plan {
    /// The model `text` (its data files relative to `dir`) with `cases`; every case is built
    /// once here, on `jobs` threads, and the error of the first case (by index) that does not
    /// build is returned.
    pub fn new(text: &str, dir: Option<&std::path::Path>, cases: Cases, jobs: usize) -> Result<Plan, PlanError> {
        let plan = Plan::unchecked(text, dir, cases)?;
        let indices: Vec<usize> = (0..plan.len()).collect();
        plan.check(&indices, jobs)?;
        Ok(plan)
    }

    /// [`Plan::new`] with the model read but no case built yet (a shard whose cases were
    /// checked elsewhere checks its own with [`Plan::check`]); a case that does not build
    /// is then a failed row when it runs.
    pub fn unchecked(text: &str, dir: Option<&std::path::Path>, cases: Cases) -> Result<Plan, PlanError> {
        let mut plan = Plan {
            text: text.to_string(),
            dir: dir.map(|d| d.to_path_buf()),
            cases,
            times: Vec::new(),
            initial_states: Default::default(),
        };
        let base = plan.read(&Overrides::new()).map_err(InputErrors::new)?;
        plan.times = match base.observers.first().and_then(|o| o.times.clone()) {
            Some(t) => t,
            None => crate::simulation::default_output_times(base.timing.t_start, base.timing.t_end),
        };
        Ok(plan)
    }

    /// Build the cases `indices` on `jobs` threads; the error of the first (by index) that
    /// does not build.
    pub fn check(&self, indices: &[usize], jobs: usize) -> Result<(), PlanError> {
        let mut first: Option<(usize, PlanError)> = None;
        let build = |index: usize| self.build(index).err().map(|e| (index, e));
        super::pool::on_threads(indices, jobs, None, build, |failed| {
            if let Some((index, e)) = failed {
                if first.as_ref().is_none_or(|(i, _)| index < *i) {
                    first = Some((index, e));
                }
            }
        });
        first.map_or(Ok(()), |(_, e)| Err(e))
    }

    /// The names of the model's objects (what a cases file may vary).
    pub fn object_names(text: &str) -> Result<Vec<String>, InputErrors> {
        let cfg = config::parse_str(text).map_err(InputErrors::new)?;
        Ok(cfg.objects.iter().map(|o| o.name.clone()).collect())
    }

    /// The number of cases.
    pub fn len(&self) -> usize {
        self.cases.len()
    }

    /// Whether there is no case.
    pub fn is_empty(&self) -> bool {
        self.cases.is_empty()
    }

    /// The indices of the cases shard `shard` = (k, n) runs (0-based k), or of every case.
    pub fn shard_indices(&self, shard: Option<(usize, usize)>) -> Vec<usize> {
        (0..self.len()).filter(|&i| shard.is_none_or(|(k, n)| shard_of(i, n) == k)).collect()
    }

    /// The cases file.
    pub fn cases(&self) -> &Cases {
        &self.cases
    }

    /// Case `index`.
    pub fn case(&self, index: usize) -> Case {
        let values = self.cases.case(index).into_iter().map(|(v, x)| (v.key.clone(), x.clone())).collect();
        Case { index, values }
    }

    fn read(&self, overrides: &Overrides) -> Result<SimConfig, Vec<InputError>> {
        read_model(&self.text, self.dir.as_deref(), overrides)
    }

    /// Case `index`'s configuration: the model with its values, observed by one observer of
    /// the chosen outputs at the model's first observer's times.
    fn config(&self, index: usize) -> Result<SimConfig, Vec<InputError>> {
        let mut cfg = self.read(&overrides(self.cases.case(index).into_iter().map(|(v, x)| (&v.target, x))))?;
        let outputs = self.cases.outputs.iter().map(|s| {
            let (object, port) = s.split_once('.').unwrap_or((s, ""));
            PortRef { object: object.trim().into(), port: port.trim().into(), span: Span::default() }
        });
        cfg.observers = vec![ObserverConfig {
            kind: ObserverKind::Csv { file: "ensemble".into() },
            times: Some(self.times.clone()),
            states: StateSelection::List(Vec::new()),
            outputs: outputs.collect(),
            at_events: false,
            span: Span::default(),
        }];
        Ok(cfg)
    }

    /// Case `index` built.
    pub fn build(&self, index: usize) -> Result<Simulation, PlanError> {
        let fail = |errors: InputErrors| {
            let values =
                self.case(index).values.iter().map(|(k, v)| format!("{k} = {}", v.attr_text())).collect::<Vec<_>>();
            PlanError::Case { index, values: values.join(", "), errors }
        };
        let cfg = self.config(index).map_err(|e| fail(InputErrors::new(e)))?;
        Simulation::with_initial_states(&cfg, &Registry::builtin(), &self.initial_states).map_err(fail)
    }

    /// Run case `index` to its end, reducing its outputs; a failure is a row with its reason.
    /// `wall_s` is left 0 (the caller times it).
    pub fn run_case(&self, index: usize) -> CaseRow {
        self.run_case_observed(index, None)
    }

    /// [`Plan::run_case`], handing `series` the whole series of the outputs too (their
    /// columns alone, at every output time, `--series`).
    pub fn run_case_observed(&self, index: usize, series: Option<&mut dyn Observer>) -> CaseRow {
        let case = self.case(index);
        let mut sim = match self.build(index) {
            Ok(sim) => sim,
            Err(e) => return CaseRow::failed(case, e.to_string()),
        };
        let n = sim.model().n_states();
        let mut reduce = Reduce::new(&self.cases.statistics, self.cases.after, n);
        let result = match series {
            Some(series) => sim.run(&mut (&mut reduce, OutputsOnly { n_states: n, inner: series })),
            None => sim.run(&mut reduce),
        };
        let (status, reason, t, steps) = match result {
            Ok(out) => ("ok", None, out.t_final, out.stats.steps),
            Err(RunError::Integration(e)) => ("failed", Some(e.reason.to_string()), e.t, e.stats.steps),
            Err(e) => ("failed", Some(e.to_string()), sim.t(), sim.stats().steps),
        };
        let statistics = reduce.values(&self.cases.statistics);
        CaseRow { case, status, reason, t_reached: t, statistics, steps, wall_s: 0.0 }
    }
}

/// The model `text` (its data files relative to `dir`) read with `overrides`, by the path
/// `fhsim run` reads a file.
fn read_model(text: &str, dir: Option<&std::path::Path>, overrides: &Overrides) -> Result<SimConfig, Vec<InputError>> {
    let mut cfg = config::parse_str_with(text, overrides)?;
    if let Some(dir) = dir {
        config::load_data_files(&mut cfg, dir)?;
    }
    Ok(cfg)
}

/// The overrides that set each target to its value.
fn overrides<'a>(values: impl IntoIterator<Item = (&'a Target, &'a CaseValue)>) -> Overrides {
    let mut o = Overrides::new();
    for (target, value) in values {
        match target {
            Target::Object { object, path, param } => {
                let path: Vec<&str> = path.iter().map(String::as_str).collect();
                o.set_object(object, &path, param, value.attr_text())
            }
            Target::Integrator { element, attr } => o.set(element, attr, value.attr_text()),
        };
    }
    o
}

/// The model `text` (its data files relative to `dir`) with `values` set (from
/// [`super::parse_overrides`]), read as a case of an ensemble is: one run of the model with
/// its own observers, as `fhsim run` would run it with those values written into the file.
pub fn model_config(
    text: &str,
    dir: Option<&std::path::Path>,
    values: &[(String, Target, CaseValue)],
) -> Result<SimConfig, Vec<InputError>> {
    read_model(text, dir, &overrides(values.iter().map(|(_, t, v)| (t, v))))
}

/// An observer that sees the outputs' columns alone (the views hold the states first).
struct OutputsOnly<'a> {
    n_states: usize,
    inner: &'a mut dyn Observer,
}

impl Observer for OutputsOnly<'_> {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        self.inner.start(&names[self.n_states.min(names.len())..])
    }
    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        let n = self.n_states;
        self.inner.observe(t, &StateView::new(&view.names()[n..], &view.values()[n..]))
    }
    fn finish(&mut self) -> Result<(), ObserveError> {
        self.inner.finish()
    }
}

/// The observer of a case: a reducer per output column and per 3-vector output's norm.
struct Reduce {
    after: f64,
    n_states: usize,
    wanted: Vec<Statistic>,
    columns: Vec<(String, Reducer)>,
    /// `(name, first column)` of each 3-vector output.
    norms: Vec<(String, usize, Reducer)>,
}

impl Reduce {
    fn new(wanted: &[Statistic], after: f64, n_states: usize) -> Self {
        Reduce { after, n_states, wanted: wanted.to_vec(), columns: Vec::new(), norms: Vec::new() }
    }

    fn values(&self, wanted: &[Statistic]) -> Vec<(String, Vec<(String, f64)>)> {
        let of = |r: &Reducer| wanted.iter().map(|s| (s.keyword(), r.value(*s))).collect();
        let cols = self.columns.iter().map(|(n, r)| (n.clone(), of(r)));
        cols.chain(self.norms.iter().map(|(n, _, r)| (n.clone(), of(r)))).collect()
    }
}

impl Observer for Reduce {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        let outputs = &names[self.n_states.min(names.len())..];
        self.columns = outputs.iter().map(|n| (n.clone(), Reducer::new(&self.wanted))).collect();
        // `Obj.Port[0]`, `[1]`, `[2]` and no `[3]`: a 3-vector, whose norm is reduced too.
        for (k, n) in outputs.iter().enumerate() {
            let Some(base) = n.strip_suffix("[0]") else { continue };
            let is = |j: usize, i: usize| outputs.get(k + j).is_some_and(|m| *m == format!("{base}[{i}]"));
            if is(1, 1) && is(2, 2) && !is(3, 3) {
                self.norms.push((format!("|{base}|"), k, Reducer::new(&self.wanted)));
            }
        }
        Ok(())
    }

    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        if t < self.after {
            return Ok(());
        }
        let x = &view.values()[self.n_states..];
        for ((_, r), &v) in self.columns.iter_mut().zip(x) {
            r.add(t, v);
        }
        for (_, k, r) in &mut self.norms {
            let (a, b, c) = (x[*k], x[*k + 1], x[*k + 2]);
            r.add(t, (a * a + b * b + c * c).sqrt());
        }
        Ok(())
    }
}

/// The shard (0-based) that runs case `index` of `shards`: cases are dealt round-robin, so
/// every case runs in exactly one shard and each shard gets the same share.
pub fn shard_of(index: usize, shards: usize) -> usize {
    index % shards
}

/// Rows of several outputs (JSON lines) joined: ordered by case index, each case once. A case
/// given twice must be given the same (but for its wall time); lines that are not rows are
/// an error naming them.
pub fn merge_rows(lines: &[String]) -> Result<Vec<String>, String> {
    let mut rows: Vec<(u64, &String)> = Vec::new();
    for (k, line) in lines.iter().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let v: Value = serde_json::from_str(line).map_err(|e| format!("line {}: not a row: {e}", k + 1))?;
        let index = v.get("index").and_then(Value::as_u64).ok_or(format!("line {}: a row without \"index\"", k + 1))?;
        rows.push((index, line));
    }
    rows.sort_by_key(|(i, _)| *i);
    let without_wall = |l: &str| {
        let mut v: Value = serde_json::from_str(l).expect("parsed above");
        v.as_object_mut().map(|o| o.remove("wall_s"));
        v
    };
    let mut out: Vec<String> = Vec::new();
    let mut last: Option<u64> = None;
    for (index, line) in rows {
        if last == Some(index) {
            let prev = out.last().expect("a row before");
            if without_wall(prev) != without_wall(line) {
                return Err(format!("case {index} is given twice with different results"));
            }
            continue;
        }
        out.push(line.clone());
        last = Some(index);
    }
    Ok(out)
}
