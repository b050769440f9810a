//! `fhsim._fhsim`, the extension module inside the `fhsim` Python package (`python/fhsim/`
//! wraps it): one run of a model with numpy arrays out, a model checked, the cases of an
//! ensemble run on threads, and the rows of shards merged. Every function releases the GIL
//! while it integrates; errors are `fhsim.InputError` (with the line and column of each
//! error) and `fhsim.SolverError` (with the time reached, the statistics and the partial
//! results).

use fhsim::config::InputError as ConfigError;
use fhsim::ensemble::{self, pool, Cases, Plan, PlanError};
use fhsim::integrate::{FailReason, IntegratorStats};
use fhsim::observe::Recorder;
use fhsim::simulation::{RunError, Simulation};
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

pyo3::create_exception!(
    fhsim,
    InputError,
    PyValueError,
    "The model, its overrides or the cases are bad: `.errors` lists (line, column, message), \
     `.file` names the file (None for XML text)."
);
pyo3::create_exception!(
    fhsim,
    SolverError,
    PyException,
    "The integrator stopped before the end: `.t` is the time reached, `.reason` why, `.stats` \
     the statistics so far and `.partial` the RunResult up to then."
);

/// A model read: its text, its data files' folder and the name its errors are reported under.
struct Model {
    text: String,
    dir: Option<PathBuf>,
    file: Option<String>,
}

impl Model {
    fn load(model: &str, is_path: bool) -> PyResult<Model> {
        if !is_path {
            return Ok(Model { text: model.to_string(), dir: None, file: None });
        }
        let path = Path::new(model);
        let text =
            std::fs::read_to_string(path).map_err(|e| PyOSError::new_err(format!("cannot read {model}: {e}")))?;
        Ok(Model { text, dir: path.parent().map(Path::to_path_buf), file: Some(model.to_string()) })
    }
}

/// An `InputError` with `errors` as (line, column, message) and `file`.
fn input_error(py: Python<'_>, message: &str, file: Option<&str>, errors: &[ConfigError]) -> PyErr {
    let err = InputError::new_err(message.to_string());
    let list: Vec<(u32, u32, String)> = errors.iter().map(|e| (e.span.line, e.span.col, e.message.clone())).collect();
    let value = err.value(py);
    // Attributes on a fresh exception instance cannot fail to be set.
    let _ = value.setattr("errors", list);
    let _ = value.setattr("file", file);
    err
}

fn located(file: Option<&str>, errors: &[ConfigError]) -> String {
    let at = file.unwrap_or("<xml>");
    let lines: Vec<String> =
        errors.iter().map(|e| format!("{at}:{}:{}: {}", e.span.line, e.span.col, e.message)).collect();
    lines.join("\n")
}

fn model_error(py: Python<'_>, model: &Model, errors: &[ConfigError]) -> PyErr {
    input_error(py, &located(model.file.as_deref(), errors), model.file.as_deref(), errors)
}

/// A serde value as Python objects (through JSON: dicts, lists, numbers, strings).
fn to_py<'py, T: serde::Serialize + ?Sized>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

fn stats_py<'py>(py: Python<'py>, stats: &IntegratorStats, status: &str) -> PyResult<Bound<'py, PyAny>> {
    let dict = to_py(py, stats)?;
    dict.set_item("status", status)?;
    Ok(dict)
}

/// The result of a run: the recorded times and values, the names of their columns, the final
/// state, the statistics, the configuration's summary and the events.
#[pyclass(frozen, get_all, module = "fhsim")]
struct RunResult {
    /// The output times (1-D).
    times: Py<PyArray1<f64>>,
    /// The column names of `values`: the states, then the observers' outputs.
    names: Vec<String>,
    /// The states' names (the first columns of `values`).
    state_names: Vec<String>,
    /// The observed outputs' names (the columns after the states).
    output_names: Vec<String>,
    /// The values at each output time (2-D, times × names).
    values: Py<PyArray2<f64>>,
    /// The state at the time reached.
    final_state: Py<PyArray1<f64>>,
    /// The time reached.
    t_final: f64,
    /// The integrator's counters and `status` ("ok", "failed" or "interrupted").
    stats: Py<PyAny>,
    /// The method, the linear solver and the sizes, as `fhsim check --json` gives them.
    info: Py<PyAny>,
    /// The events that occurred: dicts of name, t, sign, actions, values.
    events: Py<PyAny>,
    /// The event whose `stop` ended the run, if one did.
    stopped_by: Option<String>,
}

#[pymethods]
impl RunResult {
    /// The recorded values of the column `name` (1-D).
    fn column<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let Some(k) = self.names.iter().position(|n| n == name) else {
            return Err(PyValueError::new_err(format!(
                "no column '{name}'; the columns are {}",
                self.names.join(", ")
            )));
        };
        let values = self.values.bind(py);
        values.get_item((pyo3::types::PySlice::full(py), k))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let rows = self.times.bind(py).len();
        let status = self.stats.bind(py).get_item("status").map(|s| s.to_string()).unwrap_or_default();
        format!("RunResult({rows} times × {} columns, t_final={}, status={status})", self.names.len(), self.t_final)
    }
}

/// What a run gave, collected off the GIL.
struct Ran {
    recorder: Recorder,
    n_states: usize,
    final_state: Vec<f64>,
    t_final: f64,
    stats: IntegratorStats,
    info: fhsim::simulation::RunInfo,
    events: Vec<fhsim::simulation::EventRecord>,
    stopped_by: Option<String>,
}

impl Ran {
    fn into_py(self, py: Python<'_>, status: &str) -> PyResult<RunResult> {
        let names = self.recorder.names().to_vec();
        let (rows, cols) = (self.recorder.times().len(), names.len());
        let (times, _, values) = self.recorder.into_parts();
        let values = PyArray1::from_vec(py, values).reshape([rows, cols])?;
        Ok(RunResult {
            times: PyArray1::from_vec(py, times).unbind(),
            state_names: names[..self.n_states.min(cols)].to_vec(),
            output_names: names[self.n_states.min(cols)..].to_vec(),
            names,
            values: values.unbind(),
            final_state: PyArray1::from_vec(py, self.final_state).unbind(),
            t_final: self.t_final,
            stats: stats_py(py, &self.stats, status)?.unbind(),
            info: to_py(py, &self.info)?.unbind(),
            events: to_py(py, &self.events)?.unbind(),
            stopped_by: self.stopped_by,
        })
    }
}

/// How the model could not be built.
enum BuildError {
    Input(Vec<ConfigError>),
    Overrides(ensemble::CasesError),
}

fn build(model: &Model, overrides: Option<&str>) -> Result<Simulation, BuildError> {
    let values = match overrides {
        None => Vec::new(),
        Some(json) => {
            let objects = Plan::object_names(&model.text).map_err(|e| BuildError::Input(e.errors))?;
            ensemble::parse_overrides(json, &objects).map_err(BuildError::Overrides)?
        }
    };
    let cfg = ensemble::model_config(&model.text, model.dir.as_deref(), &values).map_err(BuildError::Input)?;
    Simulation::new(&cfg).map_err(|e| BuildError::Input(e.errors))
}

fn build_error(py: Python<'_>, model: &Model, e: BuildError) -> PyErr {
    match e {
        BuildError::Input(errors) => model_error(py, model, &errors),
        BuildError::Overrides(e) => {
            let errors = [ConfigError { span: e.span, message: e.message.clone() }];
            input_error(py, &format!("overrides: {}", e.message), Some("overrides"), &errors)
        }
    }
}

/// Run `model` (a path when `is_path`, else XML text) to its end with `overrides` (JSON of
/// key → value, the keys of a cases file's "vary").
#[pyfunction]
#[pyo3(signature = (model, is_path, overrides=None))]
fn run(py: Python<'_>, model: &str, is_path: bool, overrides: Option<&str>) -> PyResult<RunResult> {
    let model = Model::load(model, is_path)?;
    let outcome = py.detach(|| -> Result<(Ran, Result<(), RunError>), BuildError> {
        let mut sim = build(&model, overrides)?;
        let mut recorder = Recorder::new();
        let result = sim.run(&mut recorder);
        let ran = Ran {
            recorder,
            n_states: sim.model().n_states(),
            final_state: sim.state().values()[..sim.model().n_states()].to_vec(),
            t_final: sim.t(),
            stats: sim.stats(),
            info: sim.info().clone(),
            events: sim.events().to_vec(),
            stopped_by: sim.stopped_by().map(String::from),
        };
        Ok((ran, result.map(|_| ())))
    });
    let (ran, result) = outcome.map_err(|e| build_error(py, &model, e))?;
    match result {
        Ok(()) => ran.into_py(py, "ok"),
        Err(RunError::Integration(e)) => {
            let status = if e.reason == FailReason::Interrupted { "interrupted" } else { "failed" };
            let message = format!("{e}\nhint: {}", e.reason.hint());
            let err = SolverError::new_err(message);
            let value = err.value(py);
            value.setattr("t", e.t)?;
            value.setattr("reason", e.reason.to_string())?;
            value.setattr("stats", stats_py(py, &e.stats, status)?)?;
            value.setattr("partial", Py::new(py, ran.into_py(py, status)?)?)?;
            Err(err)
        }
        Err(other) => Err(SolverError::new_err(other.to_string())),
    }
}

/// Check `model`: build it as a run would and return its summary (`fhsim check --json`).
#[pyfunction]
fn check<'py>(py: Python<'py>, model: &str, is_path: bool) -> PyResult<Bound<'py, PyAny>> {
    let model = Model::load(model, is_path)?;
    let info = py.detach(|| build(&model, None).map(|sim| sim.info().clone()));
    let info = info.map_err(|e| build_error(py, &model, e))?;
    to_py(py, &info)
}

/// `model`'s geometry as `fhsim check --geometry` prints it: `{"names", "geometry"}`, the
/// shapes' positions indexing `names` (the columns `run` records).
#[pyfunction]
fn geometry<'py>(py: Python<'py>, model: &str, is_path: bool) -> PyResult<Bound<'py, PyAny>> {
    let model = Model::load(model, is_path)?;
    let built = py.detach(|| {
        build(&model, None).map(|mut sim| {
            let g = sim.geometry();
            serde_json::json!({ "names": sim.column_names(), "geometry": g })
        })
    });
    to_py(py, &built.map_err(|e| build_error(py, &model, e))?)
}

fn plan_error(py: Python<'_>, model: &Model, e: PlanError) -> PyErr {
    match e {
        PlanError::Model(errors) => model_error(py, model, &errors.errors),
        PlanError::Case { index, values, errors } => {
            let message = format!("case {index} ({values}):\n{}", located(model.file.as_deref(), &errors.errors));
            input_error(py, &message, model.file.as_deref(), &errors.errors)
        }
    }
}

fn parse_cases(py: Python<'_>, model: &Model, cases: &str, cases_file: Option<&str>) -> PyResult<Cases> {
    let objects = Plan::object_names(&model.text).map_err(|e| model_error(py, model, &e.errors))?;
    Cases::parse(cases, &objects).map_err(|e| {
        let errors = [ConfigError { span: e.span, message: e.message.clone() }];
        let at = cases_file.unwrap_or("<cases>");
        input_error(py, &format!("{at}:{}:{}: {}", e.span.line, e.span.col, e.message), cases_file, &errors)
    })
}

/// Check every case of `cases` (the cases file's JSON text, its errors reported under
/// `cases_file`) by building it, on `jobs` threads; the number of cases.
#[pyfunction]
#[pyo3(signature = (model, is_path, cases, cases_file=None, jobs=None))]
fn check_cases(
    py: Python<'_>,
    model: &str,
    is_path: bool,
    cases: &str,
    cases_file: Option<&str>,
    jobs: Option<usize>,
) -> PyResult<usize> {
    let model = Model::load(model, is_path)?;
    let cases = parse_cases(py, &model, cases, cases_file)?;
    let plan = py.detach(|| Plan::new(&model.text, model.dir.as_deref(), cases, pool::jobs_or_cores(jobs)));
    Ok(plan.map_err(|e| plan_error(py, &model, e))?.len())
}

/// Run the cases of `model` on `jobs` threads, only those of shard `k` of `n` (0-based) when
/// given; the rows as the JSON lines of `fhsim ensemble`, in case order. `check`: "all"
/// builds every case of the file before any runs (as `fhsim ensemble` does), "none" none
/// (the caller checked them: a Dask task after `check_cases` on the client).
#[pyfunction]
#[pyo3(name = "ensemble", signature = (model, is_path, cases, cases_file=None, jobs=None, shard=None, check="all"))]
#[allow(clippy::too_many_arguments)]
fn run_ensemble(
    py: Python<'_>,
    model: &str,
    is_path: bool,
    cases: &str,
    cases_file: Option<&str>,
    jobs: Option<usize>,
    shard: Option<(usize, usize)>,
    check: &str,
) -> PyResult<Vec<String>> {
    let model = Model::load(model, is_path)?;
    if let Some((k, n)) = shard {
        if k >= n {
            return Err(PyValueError::new_err(format!("shard ({k}, {n}): write (k, n) with 0 ≤ k < n")));
        }
    }
    if !["all", "none"].contains(&check) {
        return Err(PyValueError::new_err(format!("check={check:?}: \"all\" or \"none\"")));
    }
    let jobs = pool::jobs_or_cores(jobs);
    let cases = parse_cases(py, &model, cases, cases_file)?;
    let rows = py.detach(|| -> Result<Vec<(usize, String)>, PlanError> {
        let plan = Plan::unchecked(&model.text, model.dir.as_deref(), cases)?;
        let indices = plan.shard_indices(shard);
        if check == "all" {
            plan.check(&plan.shard_indices(None), jobs)?;
        }
        let mut rows = Vec::with_capacity(indices.len());
        pool::run_cases(&plan, &indices, jobs, None, None, |row| rows.push((row.case.index, row.json_line())));
        rows.sort_by_key(|(i, _)| *i);
        Ok(rows)
    });
    let rows = rows.map_err(|e| plan_error(py, &model, e))?;
    Ok(rows.into_iter().map(|(_, line)| line).collect())
}

/// The rows of several shards (JSON lines) joined in case order, each case once.
#[pyfunction]
fn merge_rows(lines: Vec<String>) -> PyResult<Vec<String>> {
    ensemble::merge_rows(&lines).map_err(PyValueError::new_err)
}

/// The version of the fhsim library inside.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _fhsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    m.add_class::<RunResult>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(geometry, m)?)?;
    m.add_function(wrap_pyfunction!(run_ensemble, m)?)?;
    m.add_function(wrap_pyfunction!(check_cases, m)?)?;
    m.add_function(wrap_pyfunction!(merge_rows, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    Ok(())
}
