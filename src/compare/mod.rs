//! Benchmark comparisons of one model across methods, linear solvers and tolerances: the
//! work-precision sets of DiffEqDevTools.jl / SciMLBenchmarks (tolerance pairs swept
//! together, a tight reference from another run, the minimum of repeated timings) with the
//! accuracy measures of the Bari test set for IVP solvers (scd, mescd).
//!
//! Three phases, each its own type: a [`Sweep`] (the sweep file, checked), a [`Plan`] (every
//! point of every setup turned into a validated configuration through the path `fhsim run`
//! takes, so a setup that a run would reject is rejected here, by name, before anything
//! runs), and [`Plan::run`], which measures the points and returns a [`Comparison`].
//!
//! The library reads no clock (it builds for wasm32): the caller passes a [`Clock`].
//! Writing the results is [`report`]'s; the `fhsim compare` subcommand writes the files and
//! draws the plot.

mod metrics;
pub mod report;
pub mod sweep;

pub use metrics::{mescd, scd, Accuracy, Metric, ReferenceValues};
pub use sweep::{AttrValue, Point, Reference, Setup, Sweep, SweepError};

use crate::config::{self, Method, Overrides, SimConfig};
use crate::integrate::IntegratorStats;
use crate::observe::Recorder;
use crate::simulation::{default_output_times, InputErrors, RunError, Simulation};
use serde::Serialize;

/// A monotonic clock, in seconds from any origin (the CLI's is `std::time::Instant`).
pub trait Clock {
    /// The time now.
    fn seconds(&self) -> f64;
}

/// How the points are measured.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareOptions {
    /// Timed runs after the warm-up run (default 10).
    pub repeats: usize,
    /// A point whose warm-up run's integration takes longer than this many seconds is not
    /// repeated: its warm-up time is its time (default 2).
    pub max_seconds: f64,
    /// The headline accuracy measure, the `error` column (default `final`).
    pub metric: Metric,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions { repeats: 10, max_seconds: 2.0, metric: Metric::Final }
    }
}

/// Why a comparison cannot start.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The sweep file is malformed or inconsistent.
    #[error("{0}")]
    Sweep(#[from] SweepError),
    /// A setup's configuration is rejected, as `fhsim run` would reject it.
    #[error("setup \"{setup}\": {errors}")]
    Setup {
        /// The setup's name (`reference` for the reference run).
        setup: String,
        /// Where it was found in the sweep file.
        span: config::Span,
        /// The configuration errors (line 0: a setting the setup applies).
        errors: InputErrors,
    },
    /// The reference values cannot be used (a reference file without the needed columns or
    /// times).
    #[error("reference: {0}")]
    Reference(String),
    /// The reference run failed.
    #[error("the reference run failed: {0}")]
    ReferenceRun(crate::integrate::IntegrationError),
}

/// The model file every setup starts from, with what is observed: the states of its first
/// `<Observer>` at that observer's times (all states at 101 times without one), plus `TEnd`.
#[derive(Clone, Debug)]
pub struct Model {
    text: String,
    config: SimConfig,
    columns: Vec<usize>,
    names: Vec<String>,
    times: Vec<f64>,
}

impl Model {
    /// Parses, validates and builds the model once, to resolve what is observed.
    pub fn parse(text: &str) -> Result<Model, InputErrors> {
        Model::parse_with(text, &config::DataFiles::default())
    }
    /// [`Model::parse`] with the text of the data files the model refers to
    /// ([`config::load_data_files`]).
    pub fn parse_with(text: &str, files: &config::DataFiles) -> Result<Model, InputErrors> {
        let mut config = config::parse_str(text).map_err(InputErrors::new)?;
        config.data_files = files.clone();
        let sim = Simulation::new(&config)?;
        let all = sim.model().state_names();
        let (columns, mut times) = match sim.outputs().first() {
            Some(o) => (o.columns.clone(), o.times.clone()),
            None => ((0..all.len()).collect(), default_output_times(sim.t_start(), sim.t_end())),
        };
        if times.last() != Some(&sim.t_end()) {
            times.push(sim.t_end());
        }
        let names = columns.iter().map(|&i| all[i].clone()).collect();
        Ok(Model { text: text.to_string(), config, columns, names, times })
    }
    /// The validated configuration of the file as written.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }
    /// The observed state names.
    pub fn names(&self) -> &[String] {
        &self.names
    }
    /// The times the errors are measured at (the last is `TEnd`).
    pub fn times(&self) -> &[f64] {
        &self.times
    }
    /// FNV-1a (64-bit) of the file's bytes, in hexadecimal: identifies the model a
    /// comparison was made on.
    pub fn hash(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in self.text.bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        format!("{h:016x}")
    }
}

/// One point to run: a setup at one tolerance pair or step, as a validated configuration.
#[derive(Clone, Debug)]
pub struct PlannedPoint {
    /// Index into the sweep's setups.
    pub setup: usize,
    /// Its tolerances or step.
    pub point: Point,
    config: SimConfig,
}

/// Every point of a sweep, validated, with the reference run's configuration.
#[derive(Clone, Debug)]
pub struct Plan<'m> {
    model: &'m Model,
    setups: Vec<String>,
    points: Vec<PlannedPoint>,
    reference: Option<SimConfig>,
    reference_spec: Reference,
    warnings: Vec<String>,
}

/// The settings a setup at a point applies to the model's `<Integrator>`.
fn overrides(base: Method, setup: &Setup, point: Point) -> Overrides {
    let mut o = Overrides::new();
    let family = |m: Method| match m {
        Method::Bdf => 0,
        Method::Dirk | Method::Ark | Method::Erk => 1,
        Method::BackwardEulerI => 2,
    };
    if let Some(m) = &setup.method {
        // `<SundialsExtra>` keys, `Defaults` and `<Newton>` belong to a method family: a
        // setup that moves to another family leaves the model's behind.
        if let Some(new) = method_of(m) {
            if family(new) != family(base) {
                o.remove_element("SundialsExtra").remove_attr("Integrator", "Defaults");
                if new != Method::BackwardEulerI {
                    o.remove_element("Newton").remove_attr("StepControl", "FixedStep");
                }
            }
        }
        o.set("Integrator", "Method", m.as_str());
    }
    if let Some(v) = &setup.linear_solver {
        o.set("LinearSolver", "Type", v.as_str());
    }
    if let Some(v) = &setup.preconditioner {
        o.set("LinearSolver", "Preconditioner", v.as_str());
    }
    if let Some(v) = &setup.jacobian {
        o.set("Jacobian", "Type", v.as_str());
    }
    for (k, v) in &setup.extra {
        o.set("SundialsExtra", k, v.0.as_str());
    }
    for (k, v) in &setup.step_control {
        o.set("StepControl", k, v.0.as_str());
    }
    match point {
        Point::Tolerances(r, a) => {
            o.set("Tolerances", "RelTol", format!("{r:e}")).set("Tolerances", "AbsTol", format!("{a:e}"));
        }
        Point::Step(dt) => {
            o.set("StepControl", "FixedStep", format!("{dt:e}"));
        }
    }
    o
}

fn method_of(keyword: &str) -> Option<Method> {
    [Method::Bdf, Method::Dirk, Method::Ark, Method::Erk, Method::BackwardEulerI]
        .into_iter()
        .find(|m| m.keyword().eq_ignore_ascii_case(keyword.trim()))
}

/// The points of `setup`: its steps or tolerance pairs, checked against its method.
fn setup_points(model: &Model, sweep: &Sweep, setup: &Setup) -> Result<Vec<Point>, SweepError> {
    let base = model.config.integrator.method;
    let method = setup.method.as_deref().map_or(Some(base), method_of);
    let setup_error =
        |message: &str| SweepError { span: setup.span, message: format!("setup \"{}\": {message}", setup.name) };
    let list = match method {
        Some(Method::BackwardEulerI) if setup.dts.is_none() => {
            if setup.rtol.is_some() {
                return Err(setup_error(
                    "Method \"BackwardEuler_i\" takes fixed steps: give \"dts\", not \"rtol\"/\"atol\"",
                ));
            }
            // The model's own step, when the model is written for BackwardEuler_i.
            match model.config.integrator.step_control.fixed_step.filter(|_| base == Method::BackwardEulerI) {
                Some(dt) => vec![Point::Step(dt)],
                None => return Err(setup_error("Method \"BackwardEuler_i\" takes fixed steps: give \"dts\"")),
            }
        }
        Some(m) if m != Method::BackwardEulerI && setup.dts.is_some() => {
            return Err(setup_error(&format!(
                "\"dts\" applies to the fixed-step method BackwardEuler_i; Method \"{}\" adapts its step: give \"rtol\"/\"atol\"",
                m.keyword()
            )));
        }
        _ => sweep.points(setup),
    };
    if list.is_empty() {
        return Err(setup_error("no points: give \"rtol\"/\"atol\" in the sweep or the setup"));
    }
    Ok(list)
}

impl<'m> Plan<'m> {
    /// Checks every point of every setup, and the reference run, by building it.
    pub fn new(model: &'m Model, sweep: &Sweep) -> Result<Plan<'m>, CompareError> {
        let base = model.config.integrator.method;
        let mut points = Vec::new();
        for (k, setup) in sweep.setups.iter().enumerate() {
            let list = setup_points(model, sweep, setup)?;
            for point in list {
                let config = build(model, base, setup, point)?;
                points.push(PlannedPoint { setup: k, point, config });
            }
        }
        let mut warnings = Vec::new();
        let reference = match &sweep.reference {
            Reference::File(_) => None,
            Reference::Run { setup, rtol, atol } => {
                let config = build(model, base, setup, Point::Tolerances(*rtol, *atol))?;
                let tightest = |f: fn(&Point) -> Option<f64>| {
                    points.iter().filter_map(|p| f(&p.point)).fold(f64::INFINITY, f64::min)
                };
                let r_min = tightest(|p| match p {
                    Point::Tolerances(r, _) => Some(*r),
                    Point::Step(_) => None,
                });
                let a_min = tightest(|p| match p {
                    Point::Tolerances(_, a) => Some(*a),
                    Point::Step(_) => None,
                });
                // Two decades, with room for the rounding of the decimal inputs.
                if *rtol > r_min / 99.0 || *atol > a_min / 99.0 {
                    warnings.push(format!(
                        "the reference (rtol {rtol:e}, atol {atol:e}) is not two decades tighter than the tightest point (rtol {r_min:e}, atol {a_min:e}): the errors of the tightest points measure the reference as much as the setup"
                    ));
                }
                Some(config)
            }
        };
        let setups = sweep.setups.iter().map(|s| s.name.clone()).collect();
        Ok(Plan { model, setups, points, reference, reference_spec: sweep.reference.clone(), warnings })
    }

    /// The points, in the order they run (setup by setup, loosest tolerance first as given).
    pub fn points(&self) -> &[PlannedPoint] {
        &self.points
    }

    /// Remarks about the sweep (a reference that is not tight enough).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Runs the reference (a sweep whose reference is a run), recording the observed states.
    pub fn run_reference(&self) -> Option<Result<ReferenceValues, CompareError>> {
        let cfg = self.reference.as_ref()?;
        let run = run_once(cfg, self.model, &NoClock);
        Some(match run.failure {
            Some(Failure::Integration(e)) => Err(CompareError::ReferenceRun(e)),
            Some(Failure::Other(m)) => Err(CompareError::Reference(m)),
            None => Ok(ReferenceValues::from_recorder(&run.recorder)),
        })
    }

    /// Measures every point against `reference`, calling `on_point` as each finishes.
    pub fn run(
        &self,
        reference: &ReferenceValues,
        options: &CompareOptions,
        clock: &dyn Clock,
        on_point: &mut dyn FnMut(&PointResult),
    ) -> Result<Comparison, CompareError> {
        let aligned = reference.aligned(self.model.names(), self.model.times()).map_err(CompareError::Reference)?;
        let mut results = Vec::with_capacity(self.points.len());
        for p in &self.points {
            let r = self.measure(p, &aligned, options, clock);
            on_point(&r);
            results.push(r);
        }
        Ok(Comparison {
            setups: self.setups.clone(),
            points: results,
            reference: self.reference_spec.clone(),
            metric: options.metric,
            repeats: options.repeats,
            max_seconds: options.max_seconds,
            columns: self.model.names.clone(),
            n_times: self.model.times.len(),
            model_hash: self.model.hash(),
            warnings: self.warnings.clone(),
        })
    }

    fn measure(
        &self,
        p: &PlannedPoint,
        reference: &ReferenceValues,
        options: &CompareOptions,
        clock: &dyn Clock,
    ) -> PointResult {
        let warm = run_once(&p.config, self.model, clock);
        let warm_time = warm.seconds;
        let mut times = Vec::new();
        let mut deterministic = true;
        if warm_time <= options.max_seconds {
            for _ in 0..options.repeats {
                let again = run_once(&p.config, self.model, clock);
                times.push(again.seconds);
                deterministic &= again.same_counters(&warm);
            }
        }
        if times.is_empty() {
            times.push(warm_time);
        }
        times.sort_by(f64::total_cmp);
        let tol = &p.config.integrator.tolerances;
        let accuracy = match &warm.failure {
            None => Some(Accuracy::measure(&warm.recorder, reference, tol.abs_tol / tol.rel_tol)),
            Some(_) => None,
        };
        let (status, failure) = match (&warm.failure, deterministic) {
            (Some(f), _) => (Status::Failed, Some(f.to_string())),
            (None, false) => (
                Status::Nondeterministic,
                Some("the counters differ between repeated runs of the same configuration".to_string()),
            ),
            (None, true) => (Status::Ok, None),
        };
        let (rtol, atol, dt) = match p.point {
            Point::Tolerances(r, a) => (Some(r), Some(a), None),
            Point::Step(dt) => (None, None, Some(dt)),
        };
        PointResult {
            setup: self.setups[p.setup].clone(),
            rtol,
            atol,
            dt,
            status,
            failure,
            t_reached: warm.t_reached,
            stats: warm.stats,
            error: accuracy.as_ref().map(|a| a.value(options.metric)),
            accuracy,
            time_min_s: times[0],
            time_median_s: median(&times),
            time_max_s: times[times.len() - 1],
            repeats: times.len(),
        }
    }
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

fn build(model: &Model, base: Method, setup: &Setup, point: Point) -> Result<SimConfig, CompareError> {
    let wrap = |errors: InputErrors| CompareError::Setup { setup: setup.name.clone(), span: setup.span, errors };
    let o = overrides(base, setup, point);
    let mut cfg = config::parse_str_with(&model.text, &o).map_err(|e| wrap(InputErrors::new(e)))?;
    cfg.data_files = model.config.data_files.clone();
    // Building checks what only the assembled model can (solver against structure, …).
    Simulation::new(&cfg).map_err(wrap)?;
    Ok(cfg)
}

enum Failure {
    Integration(crate::integrate::IntegrationError),
    Other(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Integration(e) => write!(f, "{}", e.reason),
            Failure::Other(m) => f.write_str(m),
        }
    }
}

struct OneRun {
    recorder: Recorder,
    /// The integration's time by the clock (the simulation is built before it starts).
    seconds: f64,
    t_reached: f64,
    stats: IntegratorStats,
    failure: Option<Failure>,
}

impl OneRun {
    fn same_counters(&self, other: &OneRun) -> bool {
        self.stats == other.stats
            && self.t_reached.to_bits() == other.t_reached.to_bits()
            && self.failure.is_some() == other.failure.is_some()
    }
}

/// The reference run is not timed.
struct NoClock;

impl Clock for NoClock {
    fn seconds(&self) -> f64 {
        0.0
    }
}

/// Builds and runs one configuration, recording the observed states and timing the run
/// alone: building (parsing is done already; assembly, symbolic analysis, code generation)
/// stays outside the clock, as `fhsim run --stats` keeps it out of `wall_s`.
fn run_once(cfg: &SimConfig, model: &Model, clock: &dyn Clock) -> OneRun {
    let mut recorder = Recorder::with_columns(model.columns.clone());
    let mut sim = match Simulation::new(cfg) {
        Ok(sim) => sim,
        // Planning built this very configuration; kept as a failed row rather than a panic.
        Err(e) => {
            let failure = Some(Failure::Other(e.to_string()));
            let stats = IntegratorStats::default();
            return OneRun { recorder, seconds: 0.0, t_reached: cfg.timing.t_start, stats, failure };
        }
    };
    sim.set_output_times(model.times.clone());
    let t0 = clock.seconds();
    let result = sim.run(&mut recorder);
    let seconds = clock.seconds() - t0;
    let (t_reached, stats, failure) = match result {
        Ok(out) => (out.t_final, out.stats, None),
        Err(RunError::Integration(e)) => (e.t, *e.stats, Some(Failure::Integration(e))),
        Err(e) => (sim.t(), sim.stats(), Some(Failure::Other(e.to_string()))),
    };
    OneRun { recorder, seconds, t_reached, stats, failure }
}

/// How a point ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Reached `TEnd`; every repeat counted the same.
    Ok,
    /// Stopped before `TEnd` (too much work, error-test failures, …).
    Failed,
    /// Reached `TEnd`, but a repeat counted differently: a determinism failure.
    Nondeterministic,
}

impl Status {
    /// `ok`, `failed` or `nondeterministic`.
    pub fn keyword(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Failed => "failed",
            Status::Nondeterministic => "nondeterministic",
        }
    }
}

/// One measured point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// The setup's name.
    pub setup: String,
    /// Relative tolerance (adaptive points).
    pub rtol: Option<f64>,
    /// Absolute tolerance (adaptive points).
    pub atol: Option<f64>,
    /// Step size (fixed-step points).
    pub dt: Option<f64>,
    /// How it ended.
    pub status: Status,
    /// Why it failed, when it did.
    pub failure: Option<String>,
    /// The time reached.
    pub t_reached: f64,
    /// The integrator's counters of the warm-up run.
    pub stats: IntegratorStats,
    /// The errors against the reference (`None` for a failed point).
    pub accuracy: Option<Accuracy>,
    /// The chosen metric's value.
    pub error: Option<f64>,
    /// Fastest timed run, seconds (the integration; the simulation is built beforehand).
    pub time_min_s: f64,
    /// Median of the timed runs.
    pub time_median_s: f64,
    /// Slowest timed run.
    pub time_max_s: f64,
    /// Number of timed runs.
    pub repeats: usize,
}

/// A finished comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// The setup names, in the sweep's order.
    pub setups: Vec<String>,
    /// Every point, setup by setup.
    pub points: Vec<PointResult>,
    /// The reference's settings.
    pub reference: Reference,
    /// The metric of the `error` column.
    pub metric: Metric,
    /// Timed runs per point requested.
    pub repeats: usize,
    /// The `max_seconds` option.
    pub max_seconds: f64,
    /// The observed state names.
    pub columns: Vec<String>,
    /// The number of output times compared.
    pub n_times: usize,
    /// [`Model::hash`].
    pub model_hash: String,
    /// Remarks (a loose reference).
    pub warnings: Vec<String>,
}

/// Plan, reference and run in one call. `reference_csv` is the text of the reference file
/// when the sweep names one.
pub fn compare(
    model: &Model,
    sweep: &Sweep,
    reference_csv: Option<&str>,
    options: &CompareOptions,
    clock: &dyn Clock,
    on_point: &mut dyn FnMut(&PointResult),
) -> Result<Comparison, CompareError> {
    let plan = Plan::new(model, sweep)?;
    let reference = match (plan.run_reference(), reference_csv) {
        (Some(r), _) => r?,
        (None, Some(text)) => ReferenceValues::from_csv(text).map_err(CompareError::Reference)?,
        (None, None) => {
            return Err(CompareError::Reference("the sweep names a reference file; pass its contents".into()))
        }
    };
    plan.run(&reference, options, clock, on_point)
}

#[cfg(test)]
mod tests;
