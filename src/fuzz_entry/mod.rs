//! The entry points the fuzz targets (`fuzz/`) and the regression replay
//! (`tests/fuzz_regressions.rs`) share. Each takes arbitrary bytes, runs one input path,
//! checks that path's invariants — panicking when one breaks, which is what the fuzzer
//! reports — and returns what the input did ([`Outcome`]), which the replay compares with
//! the outcome recorded for each stored input.
//!
//! Invariants common to every target: no panic, abort or stack overflow; every rejection
//! comes with at least one error, and every error points inside the input (a line that
//! exists, a 1-based column within that line's length + 1). Each target adds its own:
//!
//! - [`xml`]: an accepted file's output-time lists are sorted, finite and within the cap,
//!   and its warnings point inside the input.
//! - [`time_list`]: an accepted list is sorted (strictly, after de-duplication), holds at
//!   most [`TIME_LIST_CAP`] times, every time lies in a number or range the list writes, and
//!   every number and range start it writes is in the list.
//! - [`expression`]: the rate and the Jacobian of an `Equations` object evaluated from native
//!   code and from the interpreter agree bit for bit, and the Jacobian agrees with central
//!   differences of the rate wherever those are trustworthy (see [`expression`]).
//! - [`run`]: the simulation integrates to `TEnd` (or fails cleanly) in bounded work, with a
//!   finite state, the time within [TStart, TEnd] and consistent counters.
//! - [`sweep`]: errors point inside the sweep file (or at it as a whole) or inside the model.

use std::fmt;

use crate::config::{self, ExtraValue, InputError, Method, SimConfig, Span};
use crate::integrate::IntegratorStats;
use crate::objects::equations::Equations;
use crate::objects::{Eval, Inputs, SimObject};
use crate::observe::{ObserveError, Observer, StateView};
use crate::simulation::{RunError, Simulation};

/// Inputs longer than this are not tried (the fuzzer's `-max_len`, stated).
pub const MAX_INPUT: usize = 1 << 16;

/// The most times the `time_list` target lets one list give (input files allow
/// [`config::MAX_TIMES`]): the same code, every run fast.
pub const TIME_LIST_CAP: usize = 10_000;

/// What an input did, as the replay of stored inputs records it.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Not tried: longer than [`MAX_INPUT`], or beyond a size the target leaves out to keep
    /// every run fast (the reason).
    Skipped(&'static str),
    /// Rejected, with the first error (every error was checked to point inside the input).
    Rejected {
        /// Where the first error points.
        span: Span,
        /// Its message.
        message: String,
    },
    /// `xml`: parsed and validated.
    Accepted,
    /// `time_list`: a list of this many times.
    Times(usize),
    /// `expression`: built and evaluated; `checked` Jacobian entries were compared with
    /// differences, `skipped` were left out (where differences cannot be trusted: see
    /// [`expression`]).
    Evaluated {
        /// Entries compared with central differences.
        checked: usize,
        /// Entries left out.
        skipped: usize,
    },
    /// `run`: reached `TEnd`, this time.
    Reached(f64),
    /// `run`: the integrator stopped at `t`, for this reason.
    Failed {
        /// The time reached.
        t: f64,
        /// The reason, as the error prints it.
        message: String,
    },
    /// `sweep`: planned, with this many points.
    Planned(usize),
    /// `components`: read, this many wave components.
    Components(usize),
    /// `checkpoint`: what became of the bytes (`read`, `restored`, or why not).
    Checkpoint(String),
    /// `cases`: an ensemble's cases file read, with this many cases.
    Cases(usize),
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Skipped(why) => write!(f, "skipped: {why}"),
            Outcome::Rejected { span, message } => write!(f, "rejected at {span}: {message}"),
            Outcome::Accepted => write!(f, "accepted"),
            Outcome::Times(n) => write!(f, "{n} times"),
            Outcome::Evaluated { checked, skipped } => {
                write!(f, "evaluated: {checked} Jacobian entries checked, {skipped} skipped")
            }
            Outcome::Reached(t) => write!(f, "reached t = {t}"),
            Outcome::Failed { t, message } => write!(f, "failed at t = {t}: {message}"),
            Outcome::Planned(n) => write!(f, "planned, {n} points"),
            Outcome::Components(n) => write!(f, "{n} wave components"),
            Outcome::Checkpoint(what) => write!(f, "checkpoint {what}"),
            Outcome::Cases(n) => write!(f, "{n} cases"),
        }
    }
}

const TOO_LONG: &str = "longer than MAX_INPUT";

fn text(data: &[u8]) -> Option<String> {
    (data.len() <= MAX_INPUT).then(|| String::from_utf8_lossy(data).into_owned())
}

/// The length in characters of each line of `text` (lines end at `\n`; a `\r` before it
/// counts as a character, as the error positions count it).
fn line_lengths(text: &str) -> Vec<usize> {
    text.split('\n').map(|l| l.chars().count()).collect()
}

/// `span` points inside the text whose line lengths are `lines`: a line that exists and a
/// column from 1 to the line's length + 1 (just past its last character).
fn check_span(lines: &[usize], span: Span, what: &str, message: &str) {
    let n = lines.len();
    assert!(span.line >= 1 && span.line as usize <= n, "{what} on line {} of {n} ({span}): {message}", span.line);
    let len = lines[span.line as usize - 1];
    assert!(
        span.col >= 1 && span.col as usize <= len + 1,
        "{what} at column {} of a {len}-character line ({span}): {message}",
        span.col
    );
}

/// Every error points inside `text`; the outcome is the first.
fn rejected(text: &str, errors: &[InputError]) -> Outcome {
    assert!(!errors.is_empty(), "a rejection without an error");
    let lines = line_lengths(text);
    for e in errors {
        check_span(&lines, e.span, "error", &e.message);
    }
    Outcome::Rejected { span: errors[0].span, message: errors[0].message.clone() }
}

/// An accepted output-time list: finite, strictly increasing (sorted and de-duplicated),
/// and within `cap`.
fn check_sorted_times(times: &[f64], cap: usize, what: &str) {
    assert!(times.len() <= cap, "{what}: {} times, over the cap of {cap}", times.len());
    assert!(times.iter().all(|t| t.is_finite()), "{what}: a time that is not finite: {times:?}");
    if let Some(w) = times.windows(2).find(|w| w[0] >= w[1]) {
        panic!("{what}: not strictly increasing: {} then {}", w[0], w[1]);
    }
}

/// Parse and validate a whole input file.
pub fn xml(data: &[u8]) -> Outcome {
    let Some(text) = text(data) else { return Outcome::Skipped(TOO_LONG) };
    let cfg = match config::parse_str(&text) {
        Ok(cfg) => cfg,
        Err(errors) => return rejected(&text, &errors),
    };
    let lines = line_lengths(&text);
    for w in &cfg.warnings {
        check_span(&lines, w.span, "warning", &w.message);
    }
    for (k, o) in cfg.observers.iter().enumerate() {
        if let Some(times) = &o.times {
            check_sorted_times(times, config::MAX_TIMES, &format!("TOutput of observer {k}"));
        }
    }
    Outcome::Accepted
}

/// An ensemble's cases file, read against a model with the objects `Sea`, `Buoy` and
/// `Line`: accepted, it has at least one case and its first and last cases give every
/// varied key a value; rejected, the error's position lies inside the text (or is 0:0 when
/// the key it is about is absent).
pub fn cases(data: &[u8]) -> Outcome {
    let Some(text) = text(data) else { return Outcome::Skipped(TOO_LONG) };
    let objects = ["Sea".to_string(), "Buoy".to_string(), "Line".to_string()];
    match crate::ensemble::Cases::parse(&text, &objects) {
        Ok(c) => {
            let n = c.len();
            assert!(n >= 1 && n <= crate::ensemble::cases_limit(), "{n} cases");
            for k in [0, n - 1] {
                assert_eq!(c.case(k).len(), c.vary.len(), "case {k} misses a key");
            }
            Outcome::Cases(n)
        }
        Err(e) => {
            if e.span != Span::default() {
                check_span(&line_lengths(&text), e.span, "cases error", &e.message);
            }
            Outcome::Rejected { span: e.span, message: e.message }
        }
    }
}

/// The model a fuzzed checkpoint is restored into: two masses on springs under BDF.
pub const CHECKPOINT_MODEL: &str = r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Body/Mass" Name="M1" Mass="1.0"/>
    <Lib LibName="base" SimObject="Body/Mass" Name="M2" Mass="2.0"/>
    <Lib LibName="base" SimObject="Spring" Name="S0" Stiffness="100.0" Damping="2.0" RestLength="1.0"/>
    <Lib LibName="base" SimObject="Spring" Name="S1" Stiffness="50.0" Damping="1.0" RestLength="1.0"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection S0.PosA="0,0,0" S0.VelA="0,0,0" S0.PosB="M1.Pos" S0.VelB="M1.Vel"/>
    <Connection S1.PosA="M1.Pos" S1.VelA="M1.Vel" S1.PosB="M2.Pos" S1.VelB="M2.Vel"/>
    <Connection M1.Force="S1.ForceA + S0.ForceB" M2.Force="S1.ForceB"/>
  </INTERCONNECTIONS>
  <INITIALIZATION>
    <InitialCondition M1.Pos="0,0,1.5" M2.Pos="0,0,2.2"/>
  </INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="2"/>
    <Integrator Method="BDF"><Tolerances RelTol="1e-6" AbsTol="1e-8"/></Integrator>
  </SIMULATION>
</Contents>"#;

/// A checkpoint file: read, its bytes are exactly what writing it back gives. Whether or not
/// it reads, its bytes taken as a bare body (as if its checksum had been forged) restore into
/// [`CHECKPOINT_MODEL`] or are refused with a reason, never a panic.
pub fn checkpoint(data: &[u8]) -> Outcome {
    use crate::checkpoint::{Checkpoint, RunState, FHSIM_VERSION};
    if data.len() > MAX_INPUT {
        return Outcome::Skipped(TOO_LONG);
    }
    let file = Checkpoint::from_bytes(data);
    if let Ok(c) = &file {
        assert!(c.to_bytes() == data, "a checkpoint read does not write back to its bytes");
    }
    let body = postcard::from_bytes::<RunState>(data);
    let (state, read) = match (file, body) {
        (Ok(c), _) => (c.state, true),
        (Err(_), Ok(state)) => (state, false),
        (Err(e), Err(_)) => return Outcome::Checkpoint(format!("refused: {e}")),
    };
    let mut sim = crate::Simulation::from_xml_str(CHECKPOINT_MODEL).expect("the checkpoint model builds");
    let c = Checkpoint { fhsim_version: FHSIM_VERSION.into(), model_hash: sim.model_hash(), state };
    match (sim.restore(&c), read) {
        (Ok(()), true) => Outcome::Checkpoint("read and restored".into()),
        (Ok(()), false) => Outcome::Checkpoint("restored".into()),
        (Err(e), _) => Outcome::Checkpoint(format!("not restored: {e}")),
    }
}

/// A wave-components file (`<Waves Type="components" File>`): accepted, every component is
/// finite with ω > 0 and a ≥ 0, one per line of numbers; rejected, the error's line and
/// column lie inside the text.
pub fn components(data: &[u8]) -> Outcome {
    let Some(text) = text(data) else { return Outcome::Skipped(TOO_LONG) };
    match crate::objects::sea::parse::components_csv(&text) {
        Ok(c) => {
            assert!(!c.is_empty(), "accepted a file without components");
            for w in &c {
                let ok = w.omega > 0.0 && w.omega.is_finite() && w.amplitude >= 0.0 && w.amplitude.is_finite();
                assert!(ok && w.phase.is_finite() && w.direction.is_finite(), "accepted {w:?}");
            }
            assert!(c.len() <= text.lines().count(), "{} components from {} lines", c.len(), text.lines().count());
            Outcome::Components(c.len())
        }
        Err(e) => {
            let (at, message) = e.split_once(": ").unwrap_or_else(|| panic!("an error without a position: {e}"));
            let (line, col) = at.split_once(':').unwrap_or_else(|| panic!("not LINE:COL: {e}"));
            let (line, col): (usize, usize) = (line.parse().unwrap(), col.parse().unwrap());
            let lines: Vec<&str> = text.lines().collect();
            assert!(line >= 1 && line <= lines.len().max(1), "line {line} of {}: {e}", lines.len());
            let len = lines.get(line - 1).map_or(0, |l| l.chars().count());
            assert!(col >= 1 && col <= len + 1, "column {col} of {len}: {e}");
            Outcome::Rejected { span: Span { line: line as u32, col: col as u32 }, message: message.to_string() }
        }
    }
}

/// A `TOutput`-style time list, at most [`TIME_LIST_CAP`] times.
pub fn time_list(data: &[u8]) -> Outcome {
    let Some(text) = text(data) else { return Outcome::Skipped(TOO_LONG) };
    match config::parse_time_list_with_limit(&text, Span { line: 1, col: 1 }, TIME_LIST_CAP) {
        Ok(times) => {
            check_sorted_times(&times, TIME_LIST_CAP, "time list");
            check_times_written(&text, &times);
            Outcome::Times(times.len())
        }
        Err(e) => {
            // The list is taken to be one line starting at 1:1 (a `TOutput` value), so a
            // column counts characters from its start, newlines included.
            let span = e.span;
            let len = text.chars().count();
            assert!(span.line == 1, "a time-list error off its line ({span}): {}", e.message);
            assert!(
                span.col >= 1 && span.col as usize <= len + 1,
                "column {} of {len} characters: {}",
                span.col,
                e.message
            );
            Outcome::Rejected { span, message: e.message }
        }
    }
}

/// The times of an accepted list against what the list writes, read again here as the
/// grammar states it (comma-separated numbers and `start:step:end` ranges): every time is
/// a number written or lies in a range written, and every number and range start written
/// is in the list (de-duplication keeps one of times within 1e-12 relative).
fn check_times_written(text: &str, times: &[f64]) {
    let number = |s: &str| -> f64 {
        s.trim().parse().unwrap_or_else(|_| panic!("accepted a time list with '{s}' in place of a number: {text:?}"))
    };
    // (lowest, highest) of each item; a single number is a range of one.
    let mut items = Vec::new();
    for item in text.split(',') {
        let parts: Vec<&str> = item.split(':').collect();
        match parts.as_slice() {
            [v] => {
                let v = number(v);
                items.push((v, v));
            }
            [a, _, b] => items.push((number(a), number(b))),
            _ => panic!("accepted a time list with the item '{item}': {text:?}"),
        }
    }
    for &t in times {
        assert!(items.iter().any(|&(a, b)| a <= t && t <= b), "the time {t} is outside every item of {text:?}");
    }
    let near = |v: f64| times.iter().any(|&t| (t - v).abs() <= 1e-12 * t.abs().max(v.abs()));
    for &(a, _) in &items {
        assert!(near(a), "{a}, written in {text:?}, is not among the times");
    }
}

/// `MaxSteps` of every interval between output times, at most (a file's larger value, or
/// the default of 10⁵, is lowered to this).
pub const RUN_MAX_STEPS: u64 = 500;

/// The output times a run stops at, at most: a longer list is thinned to this many (evenly
/// by index, the last kept), so that a run is at most this many intervals plus one.
pub const RUN_MAX_OUTPUT_TIMES: usize = 8;

/// Retries and iterations of one step, at most: `SundialsExtra`'s `…SetMaxNonlinIters`,
/// `…SetMaxErrTestFails`, `…SetMaxConvFails` and `<Newton MaxIters>` are lowered to this.
pub const RUN_MAX_RETRIES: u64 = 20;

/// Iterations of one linear solve, at most (`<LinearSolver MaxIter>`).
pub const RUN_MAX_LINEAR_ITERS: usize = 1000;

/// The most objects and states a run takes on, and the most states with a dense Newton
/// matrix (whose factorization costs n³).
const RUN_MAX_OBJECTS: usize = 64;
const RUN_MAX_STATES: usize = 4096;
const RUN_MAX_DENSE_STATES: usize = 256;

/// A whole input: parsed, built, and integrated to `TEnd` in bounded work.
///
/// The work is bounded by lowering the configuration's limits before the build: at most
/// [`RUN_MAX_STEPS`] steps between output times, [`RUN_MAX_RETRIES`] retries or
/// nonlinear iterations per step, [`RUN_MAX_LINEAR_ITERS`] iterations per linear solve; by
/// running through at most [`RUN_MAX_OUTPUT_TIMES`] output times; and by leaving out models
/// over 64 objects, 4096 states, or 256 states with a dense Newton matrix
/// ([`Outcome::Skipped`]). A run that needs more steps fails with "too much work", a clean
/// outcome like any other integrator failure.
///
/// Checked: every output time the observer sees is within [TStart, TEnd] and after the
/// previous one, with a finite state; a run that succeeds ends at `TEnd` exactly, one that
/// fails at a time within [TStart, TEnd] that the simulation reports too; the state is
/// finite either way; the counters are consistent ([`check_stats`]).
pub fn run(data: &[u8]) -> Outcome {
    let Some(text) = text(data) else { return Outcome::Skipped(TOO_LONG) };
    let mut cfg = match config::parse_str(&text) {
        Ok(c) => c,
        Err(errors) => return rejected(&text, &errors),
    };
    if cfg.objects.len() > RUN_MAX_OBJECTS {
        return Outcome::Skipped("over 64 objects");
    }
    bound_work(&mut cfg);
    let mut sim = match Simulation::new(&cfg) {
        Ok(s) => s,
        Err(errors) => return rejected(&text, &errors.errors),
    };
    let n = sim.model().n_states();
    if n > RUN_MAX_STATES {
        return Outcome::Skipped("over 4096 states");
    }
    if n > RUN_MAX_DENSE_STATES && sim.info().linear_solver.eq_ignore_ascii_case("dense") {
        return Outcome::Skipped("over 256 states with a dense Newton matrix");
    }
    let times = sim.output_times();
    if times.len() > RUN_MAX_OUTPUT_TIMES {
        let m = times.len();
        let thinned = (1..=RUN_MAX_OUTPUT_TIMES).map(|k| times[k * (m - 1) / RUN_MAX_OUTPUT_TIMES]).collect();
        sim.set_output_times(thinned);
    }
    let (t0, t1) = (sim.t_start(), sim.t_end());
    assert!(t0 < t1, "an accepted Timing with TEnd {t1} not after TStart {t0}");
    let mut watch = Watch { t0, t1, last: None };
    let method = cfg.integrator.method;
    match sim.run(&mut watch) {
        Ok(out) => {
            assert_eq!(out.t_final, t1, "a finished run ends at TEnd");
            assert_eq!(sim.t(), t1, "a finished run ends at TEnd");
            assert_finite(&out.final_state, t1, "final state");
            check_stats(&out.stats, method);
            assert!(out.stats.steps >= 1, "reached TEnd {t1} from {t0} without a step: {:?}", out.stats);
            assert_eq!(out.stats, sim.stats(), "the outcome's counters are the simulation's");
            Outcome::Reached(out.t_final)
        }
        Err(RunError::Integration(e)) => {
            assert!(t0 <= e.t && e.t <= t1, "failed at t = {} outside [{t0}, {t1}]: {}", e.t, e.reason);
            assert_eq!(sim.t(), e.t, "the simulation's time is where the integrator stopped");
            assert_finite(sim.state().values(), e.t, "state at the failure");
            check_stats(&e.stats, method);
            assert_eq!(*e.stats, sim.stats(), "the failure's counters are the simulation's");
            Outcome::Failed { t: e.t, message: e.reason.to_string() }
        }
        Err(e) => panic!("a run cannot fail this way: {e}"),
    }
}

/// Lowers the limits that bound a run's work to the `run` target's (see [`run`]).
fn bound_work(cfg: &mut SimConfig) {
    let ic = &mut cfg.integrator;
    let mut steps_from_extra = false;
    for e in &mut ic.sundials_extra {
        let Some((_, name)) = e.key.split_once("Set") else { continue };
        let cap = match name {
            "MaxNumSteps" => {
                steps_from_extra = true;
                RUN_MAX_STEPS
            }
            "MaxNonlinIters" | "MaxErrTestFails" | "MaxConvFails" => RUN_MAX_RETRIES,
            _ => continue,
        };
        e.value = match e.value {
            ExtraValue::Int(v) => ExtraValue::Int(v.min(cap as i64)),
            ExtraValue::Real(v) => ExtraValue::Real(v.min(cap as f64)),
            ref other => other.clone(),
        };
    }
    let sc = &mut ic.step_control;
    sc.max_steps = match sc.max_steps {
        Some(m) => Some(m.min(RUN_MAX_STEPS)),
        None if steps_from_extra => None,
        None => Some(RUN_MAX_STEPS),
    };
    ic.newton.max_iters = ic.newton.max_iters.min(RUN_MAX_RETRIES as usize);
    if let Some(m) = &mut ic.linear_solver.max_iter {
        *m = (*m).min(RUN_MAX_LINEAR_ITERS);
    }
}

fn assert_finite(x: &[f64], t: f64, what: &str) {
    if let Some(k) = x.iter().position(|v| !v.is_finite()) {
        panic!("{what} at t = {t}: state {k} is {}", x[k]);
    }
}

/// The counters' relations that hold for every method:
///
/// - the evaluations spent on difference quotients are part of all evaluations, as are the
///   explicit and implicit parts' evaluations (counted separately by ARKODE's methods);
/// - every step evaluates the right-hand side at least once;
/// - ARKODE's methods (DIRK, ARK, ERK) count attempts, and each attempt is a step, an
///   error-test failure or a convergence failure; BDF and `BackwardEuler_i` count none;
/// - the last step's size is finite.
fn check_stats(s: &IntegratorStats, method: Method) {
    assert!(s.rhs_evals_jac <= s.rhs_evals, "difference-quotient evaluations over all evaluations: {s:?}");
    assert!(
        s.rhs_evals_explicit + s.rhs_evals_implicit <= s.rhs_evals,
        "explicit and implicit evaluations over all evaluations: {s:?}"
    );
    assert!(s.rhs_evals >= s.steps, "fewer evaluations than steps: {s:?}");
    match method {
        Method::Dirk | Method::Ark | Method::Erk => {
            assert!(s.step_attempts >= s.steps + s.err_test_fails, "fewer attempts than steps and failures: {s:?}")
        }
        Method::Bdf | Method::BackwardEulerI => assert_eq!(s.step_attempts, 0, "attempts counted: {s:?}"),
    }
    assert!(s.last_step.is_finite(), "last step not finite: {s:?}");
}

/// The observer of the `run` target: output times in order within the interval, finite
/// states.
struct Watch {
    t0: f64,
    t1: f64,
    last: Option<f64>,
}

impl Observer for Watch {
    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        assert!(self.t0 <= t && t <= self.t1, "output time {t} outside [{}, {}]", self.t0, self.t1);
        if let Some(last) = self.last {
            assert!(t > last, "output time {t} after {last}");
        }
        self.last = Some(t);
        assert_finite(view.values(), t, "observed state");
        Ok(())
    }
}

/// A `fhsim compare` sweep file: parsed, then (when it is small) planned against a
/// two-state model, which builds every point's configuration. Errors point inside the sweep
/// file (or at it as a whole, line 0), or inside the model for a setting the model holds
/// (line 0: a setting the setup applies).
pub fn sweep(data: &[u8]) -> Outcome {
    use crate::compare::{CompareError, Model, Plan, Sweep};
    let Some(text) = text(data) else { return Outcome::Skipped(TOO_LONG) };
    let sweep = match Sweep::parse(&text) {
        Ok(s) => s,
        Err(e) => {
            if e.span.line != 0 {
                check_span(&line_lengths(&text), e.span, "sweep error", &e.message);
            }
            return Outcome::Rejected { span: e.span, message: e.message };
        }
    };
    let points: usize = sweep.setups.iter().map(|s| sweep.points(s).len().max(1)).sum();
    if points > 64 {
        return Outcome::Skipped("over 64 points");
    }
    const MODEL: &str = r#"<Contents><OBJECTS><Lib LibName="base" SimObject="Equations" Name="d"><State Name="y" Initial="1" Rate="-y"/></Lib></OBJECTS><SIMULATION><Timing TStart="0" TEnd="1"/><Integrator Method="BDF"><SundialsExtra CVodeSetMaxNumSteps="1000"/></Integrator></SIMULATION></Contents>"#;
    let model = Model::parse(MODEL).expect("the fuzz model is valid");
    match Plan::new(&model, &sweep) {
        Ok(plan) => Outcome::Planned(plan.points().len()),
        Err(CompareError::Sweep(e)) => {
            if e.span.line != 0 {
                check_span(&line_lengths(&text), e.span, "sweep error", &e.message);
            }
            Outcome::Rejected { span: e.span, message: e.message }
        }
        Err(CompareError::Setup { errors, .. }) => {
            assert!(!errors.errors.is_empty(), "a rejected setup without an error");
            let lines = line_lengths(MODEL);
            for e in &errors.errors {
                if e.span.line != 0 {
                    check_span(&lines, e.span, "setup error in the model", &e.message);
                }
            }
            let first = &errors.errors[0];
            Outcome::Rejected { span: first.span, message: first.message.clone() }
        }
        Err(e) => panic!("planning cannot fail this way: {e}"),
    }
}

mod expression;
mod rounding;

pub use expression::expression;
