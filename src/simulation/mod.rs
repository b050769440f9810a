//! A runnable simulation: the model, its integrator and the run loop that calls the
//! observers. One way in, whether the model comes from an FhSim XML file
//! ([`Simulation::from_xml_str`]) or is built in code ([`ModelBuilder`] and
//! [`SimulationBuilder`]); the XML path is a thin layer that maps the file's names onto the
//! same typed values.
//!
//! ```
//! use fhsim::prelude::*;
//!
//! let xml = r#"<Contents>
//!   <OBJECTS>
//!     <Lib LibName="base" SimObject="Equations" Name="decay">
//!       <State Name="y" Initial="1" Rate="-y"/>
//!     </Lib>
//!   </OBJECTS>
//!   <SIMULATION>
//!     <Timing TStart="0" TEnd="1"/>
//!     <Integrator Method="BDF"><Tolerances RelTol="1e-8" AbsTol="1e-10"/></Integrator>
//!   </SIMULATION>
//! </Contents>"#;
//! let mut sim = Simulation::from_xml_str(xml)?;
//! let mut rec = Recorder::new();
//! sim.run(&mut rec)?;
//! let y = sim.state_by_name("decay.y").unwrap();
//! assert!((y - (-1.0f64).exp()).abs() < 1e-6);
//! assert_eq!(rec.times().len(), 101); // no observer in the file: 101 output times
//! # Ok::<(), fhsim::Error>(())
//! ```

mod build;
mod builder;
mod checkpoints;
pub mod driver;
mod error;
mod event_config;
pub mod events;
mod geometry;
mod run_events;
mod sundials;

pub use build::build_model;
pub use builder::{
    BackwardEulerSettings, BdfSettings, Connection, EngineSolver, MethodOptions, ModelBuilder, RungeKuttaSettings,
    SimulationBuilder, SundialsLinearSolver,
};
pub use checkpoints::CheckpointSink;
pub use driver::{advance, Driver, Reached};
pub use error::{Error, InputErrors, RunError};
pub use events::{Event, EventAction, EventRecord};

use crate::config::{self, SimConfig, StateSelection, Warning};
use crate::integrate::{IntegrationError, Integrator, IntegratorStats, StopFlag};
use crate::model::Model;
use crate::objects::Registry;
use crate::observe::{merge_times, Observer, StateView};
use serde::Serialize;

/// `MaxSteps` when the input gives none: steps between two output times (CVODE's `mxstep`
/// counts the same way). SUNDIALS' own default, 500, stops a default Robertson or Van der Pol
/// run long before its end; a limit is still there so that a run that stalls ends.
pub const DEFAULT_MAX_STEPS: u64 = 100_000;

/// What was resolved at setup: the configuration keys of the run statistics.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RunInfo {
    /// `<Integrator Method>`, as written (`BDF`, `BackwardEuler_i`).
    pub method: String,
    /// `engine` or `sundials`.
    pub backend: String,
    /// How the Jacobian is stored (`dense`, `band`, `sparse`, `none`).
    pub jacobian_type: String,
    /// The linear solver used.
    pub linear_solver: String,
    /// The rule of the FhSim 3.1 manual's `auto` table that chose the solver.
    pub auto_rule: Option<u8>,
    /// Why `auto` chose it.
    pub auto_reason: Option<String>,
    /// The SPGMR preconditioner.
    pub preconditioner: Option<String>,
    /// The number of states.
    pub n_states: usize,
    /// Structural non-zeros of the Jacobian.
    pub jacobian_nnz: usize,
    /// The Jacobian's upper bandwidth (after reordering, where the solver reorders).
    pub bandwidth_upper: usize,
    /// The Jacobian's lower bandwidth.
    pub bandwidth_lower: usize,
    /// Connected components of the coupling graph.
    pub n_components: usize,
    /// The state names, in state order.
    pub state_names: Vec<String>,
    /// DIRK, ARK, ERK: the Butcher table(s) in ARKODE's names.
    pub butcher_table: Option<String>,
    /// The warnings, as `LINE:COL: message`.
    pub warnings: Vec<String>,
}

/// The end of a successful run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// The time reached (`TEnd`).
    pub t_final: f64,
    /// The state there.
    pub final_state: Vec<f64>,
    /// The observed outputs there (the observers' `Outputs`), by column name.
    pub final_outputs: Vec<(String, f64)>,
    /// The integrator's counters.
    pub stats: IntegratorStats,
    /// The events that occurred, in order.
    pub events: Vec<EventRecord>,
    /// The event whose `stop` ended the run, if one did.
    pub stopped_by: Option<String>,
}

/// The object outputs the observers write: evaluated at each output time and appended to the
/// states in the view the observers see.
#[derive(Clone, Debug, Default)]
struct ObservedOutputs {
    /// (object, port), each once.
    ports: Vec<(usize, usize)>,
    /// The state names, then the outputs' column names.
    names: Vec<String>,
    /// The states, then the output values (reused at every output time).
    values: Vec<f64>,
}

/// One `<Observer>` of the input, resolved: the states it writes and its output times.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSpec {
    /// The index of the `<Observer>` in the input file.
    pub observer: usize,
    /// The columns it writes, in its order: state indices, then `n_states + k` for the k-th
    /// observed output value.
    pub columns: Vec<usize>,
    /// Its output times within [TStart, TEnd], sorted.
    pub times: Vec<f64>,
    /// `AtEvents`: also a row at each event.
    pub at_events: bool,
}

/// A model with its integrator, ready to run.
pub struct Simulation {
    model: Model,
    integrator: Box<dyn Integrator>,
    /// The run loop's state between calls (the stop flag, the events' root search).
    driver: Driver,
    /// The events watched, what they did, and the event whose `stop` ended the run.
    events: Vec<Event>,
    event_log: Vec<EventRecord>,
    stopped_by: Option<String>,
    info: RunInfo,
    config: SimConfig,
    warnings: Vec<Warning>,
    outputs: Vec<OutputSpec>,
    observed: ObservedOutputs,
    output_times: Vec<f64>,
    /// The time of `x`, and whether the simulation has moved from its start.
    t: f64,
    x: Vec<f64>,
    moved: bool,
    /// The hash of the resolved configuration (checkpoints name their model by it).
    model_hash: [u8; 32],
    /// The water the geometry's seabed and sea surface are drawn from (read by
    /// [`Simulation::geometry`]).
    environment: Option<crate::objects::environment::Environment>,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation").field("info", &self.info).field("t", &self.t).finish()
    }
}

/// 101 evenly spaced times from `t0` to `t1`: the output times of an observer without
/// `TOutput`, and of a file without observers.
pub fn default_output_times(t0: f64, t1: f64) -> Vec<f64> {
    (0..=100).map(|k| if k == 100 { t1 } else { t0 + (t1 - t0) * k as f64 / 100.0 }).collect()
}

impl Simulation {
    /// Build from a validated configuration with the built-in objects.
    pub fn new(cfg: &SimConfig) -> Result<Simulation, InputErrors> {
        Simulation::with_registry(cfg, &Registry::builtin())
    }

    /// Build from a validated configuration, with the objects of `registry`.
    pub fn with_registry(cfg: &SimConfig, registry: &Registry) -> Result<Simulation, InputErrors> {
        let objects = build::build_objects(cfg, registry)?;
        Simulation::assemble(objects, cfg.clone(), None)
    }

    /// [`Simulation::with_registry`], taking the objects' default initial states from
    /// `initial_states` where earlier builds computed them (and keeping the new ones there):
    /// the cases of an ensemble share one cache, so a line's relaxed shape is computed once
    /// for all the cases that leave the line and its ends as they are. The simulation is the
    /// one [`Simulation::with_registry`] builds, bit for bit.
    pub fn with_initial_states(
        cfg: &SimConfig,
        registry: &Registry,
        initial_states: &crate::model::InitialStateCache,
    ) -> Result<Simulation, InputErrors> {
        let objects = build::build_objects(cfg, registry)?;
        Simulation::assemble(objects, cfg.clone(), Some(initial_states))
    }

    /// Parse, validate and build an FhSim XML input with the built-in objects.
    pub fn from_xml_str(xml: &str) -> Result<Simulation, Error> {
        Simulation::from_xml_str_with(xml, &Registry::builtin())
    }

    /// Parse, validate and build an FhSim XML input with the objects of `registry`.
    pub fn from_xml_str_with(xml: &str, registry: &Registry) -> Result<Simulation, Error> {
        let cfg = config::parse_str(xml).map_err(InputErrors::new)?;
        Ok(Simulation::with_registry(&cfg, registry)?)
    }

    /// Read and build an FhSim XML file; its errors name the file (native targets only: the
    /// library does no other file I/O).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn from_xml_file(path: impl AsRef<std::path::Path>) -> Result<Simulation, Error> {
        Simulation::from_xml_file_with(path, &Registry::builtin())
    }

    /// [`Simulation::from_xml_file`] with the objects of `registry`.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn from_xml_file_with(path: impl AsRef<std::path::Path>, registry: &Registry) -> Result<Simulation, Error> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: name.clone(), source })?;
        let mut cfg = config::parse_str(&text).map_err(|e| InputErrors::new(e).in_source(name.clone()))?;
        config::load_data_files(&mut cfg, path.parent().unwrap_or(std::path::Path::new("")))
            .map_err(|e| InputErrors::new(e).in_source(name.clone()))?;
        Simulation::with_registry(&cfg, registry).map_err(|e| Error::Input(e.in_source(name)))
    }

    /// The one assembly path: objects (from the registry or from code) + the configuration's
    /// wiring, method, timing and observers.
    pub(crate) fn assemble(
        objects: build::BuiltObjects,
        config: SimConfig,
        initial_states: Option<&crate::model::InitialStateCache>,
    ) -> Result<Simulation, InputErrors> {
        let policy = build::jacobian_policy(&config);
        let mut model = build::assemble_model(objects, &config, policy, initial_states)?;
        let built = build::build_integrator(&config, &mut model)?;
        let (outputs, observed) = resolve_outputs(&config, &model)?;
        let events = event_config::build_events(&config.events, &model).map_err(InputErrors::new)?;
        let output_times = if outputs.is_empty() {
            default_output_times(config.timing.t_start, config.timing.t_end)
        } else {
            merge_times(outputs.iter().map(|o| o.times.as_slice()))
        };
        let x = model.initial_state().to_vec();
        let model_hash = crate::checkpoint::hash_without_spans(&format!("{config:?}"));
        let mut sim = Simulation {
            model,
            integrator: built.integrator,
            driver: Driver::new(),
            events: Vec::new(),
            event_log: Vec::new(),
            stopped_by: None,
            info: built.info,
            t: config.timing.t_start,
            config,
            warnings: built.warnings,
            outputs,
            observed,
            output_times,
            x,
            moved: false,
            model_hash,
            environment: None,
        };
        for event in events {
            sim.watch(event);
        }
        // A line's breaking load is an event of its own, after the file's.
        let breaking: Vec<Event> = (0..sim.model.objects().len())
            .flat_map(|k| sim.model.objects()[k].breaking_loads().into_iter().map(move |b| (k, b)))
            .map(|(k, b)| Event::breaking(&sim.model, k, &b))
            .collect();
        for event in breaking {
            sim.watch(event);
        }
        Ok(sim)
    }

    /// What was resolved at setup (method, linear solver, sparsity, state names).
    pub fn info(&self) -> &RunInfo {
        &self.info
    }

    /// The integrator's counters so far.
    pub fn stats(&self) -> IntegratorStats {
        let mut stats = self.integrator.stats();
        stats.root_evals = self.driver.roots().map_or(0, |r| r.evals);
        stats
    }

    /// The input's warnings (also in [`RunInfo::warnings`]).
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// The configuration the simulation was built from.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The assembled model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The assembled model, mutable (diagnostics, Jacobian evaluation).
    pub fn model_mut(&mut self) -> &mut Model {
        &mut self.model
    }

    /// `<Timing TStart>`.
    pub fn t_start(&self) -> f64 {
        self.config.timing.t_start
    }

    /// `<Timing TEnd>`.
    pub fn t_end(&self) -> f64 {
        self.config.timing.t_end
    }

    /// The time of [`Simulation::state`].
    pub fn t(&self) -> f64 {
        self.t
    }

    /// The states at [`Simulation::t`], with their names.
    pub fn state(&self) -> StateView<'_> {
        StateView::new(self.model.state_names(), &self.x)
    }

    /// One state at [`Simulation::t`], by name (`M1.Pos[2]`, `rober.y1`).
    pub fn state_by_name(&self, name: &str) -> Option<f64> {
        self.state().get(name)
    }

    /// The input file's observers, resolved.
    pub fn outputs(&self) -> &[OutputSpec] {
        &self.outputs
    }

    /// The times [`Simulation::run`] calls its observer at: the union of the file's observer
    /// times, or 101 evenly spaced times when it has none.
    pub fn output_times(&self) -> &[f64] {
        &self.output_times
    }

    /// Replace the output times (sorted; times outside the simulated interval are skipped).
    /// The step sequence does not depend on them.
    pub fn set_output_times(&mut self, times: Vec<f64>) {
        self.output_times = times;
    }

    /// A flag another thread (a signal handler) may set to end the run after the current
    /// step, with the output so far kept.
    pub fn set_stop_flag(&mut self, flag: StopFlag) {
        self.driver.set_stop_flag(flag);
    }

    /// Integrate to `t` (≤ `TEnd`): afterwards [`Simulation::state`] is the state at `t`.
    pub fn advance_to(&mut self, t: f64) -> Result<(), RunError> {
        self.advance_observing(t, None, None)
    }

    /// [`Simulation::advance_to`], giving `observer` a row at each event
    /// ([`Observer::at_event`]) and `sink` the checkpoints it asks for.
    fn advance_observing<'o, 's>(
        &mut self,
        t: f64,
        mut observer: Option<&mut (dyn Observer + 'o)>,
        mut sink: Option<&mut (dyn CheckpointSink + 's)>,
    ) -> Result<(), RunError> {
        let t_end = self.t_end();
        let dir = if t_end >= self.t_start() { 1.0 } else { -1.0 };
        let past_end = dir * (t - t_end) > 1e-12 * t_end.abs().max(1.0);
        if past_end || dir * (t - self.t) < 0.0 || !t.is_finite() {
            return Err(RunError::OutsideInterval { t, t_now: self.t, t_end });
        }
        if t == self.t && !self.moved {
            return Ok(());
        }
        if self.stopped_by.is_some() {
            return Ok(());
        }
        let target = t.min(t_end);
        self.moved = true;
        loop {
            let mut watched = events::Events { events: &mut self.events };
            let g: Option<&mut dyn crate::integrate::roots::RootFunctions<Model>> =
                if self.driver.roots().is_some() { Some(&mut watched) } else { None };
            let checkpointing = sink.is_some();
            let mut pause = |t: f64| sink.as_mut().is_some_and(|s| s.due(t));
            let pause: Option<&mut dyn FnMut(f64) -> bool> = if checkpointing { Some(&mut pause) } else { None };
            let result =
                self.driver.advance::<Model>(&mut *self.integrator, &mut self.model, g, target, &mut self.x, pause);
            match result {
                Ok(Reached::Paused) => {
                    if let (Some(s), Some(o)) = (sink.as_deref_mut(), observer.as_deref_mut()) {
                        self.take_checkpoint(s, o)?;
                    }
                }
                Ok(Reached::Time) => {
                    self.t = t;
                    return Ok(());
                }
                Ok(Reached::Root(root)) => {
                    self.t = root.t;
                    self.act_on(&root, observer.as_deref_mut())?;
                    if self.stopped_by.is_some() {
                        return Ok(());
                    }
                }
                Err(mut e) => {
                    // The driver leaves the last state reached in x.
                    self.t = e.t;
                    e.stats.root_evals = self.driver.roots().map_or(0, |r| r.evals);
                    return Err(RunError::Integration(e));
                }
            }
        }
    }

    /// Run from where the simulation is to `TEnd`, calling `observer` at every output time
    /// still ahead (the start time included on a fresh simulation). After a failure the
    /// observer is still finished, so its output up to the failure is kept.
    pub fn run(&mut self, observer: &mut dyn Observer) -> Result<RunOutcome, RunError> {
        self.run_with_checkpoints(observer, None)
    }

    /// [`Simulation::run`] that ends at `t` (≤ `TEnd`) instead: the observer gets the output
    /// times up to `t`, and a later run goes on from there with the rest (a run in parts, or
    /// up to a checkpoint).
    pub fn run_to(&mut self, observer: &mut dyn Observer, t: f64) -> Result<RunOutcome, RunError> {
        let t_end = self.t_end();
        let dir = if t_end >= self.t_start() { 1.0 } else { -1.0 };
        if !t.is_finite() || dir * (t - t_end) > 0.0 || dir * (t - self.t) < 0.0 {
            return Err(RunError::OutsideInterval { t, t_now: self.t, t_end });
        }
        self.run_parts(observer, None, t)
    }

    /// [`Simulation::run`], handing `sink` a checkpoint after each step it asks for one at
    /// (with the observers' files synced first, so that the checkpoint counts only rows on
    /// disk). When the stop flag is set at a checkpoint the run ends there, interrupted.
    pub fn run_with_checkpoints(
        &mut self,
        observer: &mut dyn Observer,
        sink: Option<&mut dyn CheckpointSink>,
    ) -> Result<RunOutcome, RunError> {
        self.run_parts(observer, sink, self.t_end())
    }

    fn run_parts(
        &mut self,
        observer: &mut dyn Observer,
        sink: Option<&mut dyn CheckpointSink>,
        t_stop: f64,
    ) -> Result<RunOutcome, RunError> {
        if self.observed.ports.is_empty() {
            observer.start(self.model.state_names())?;
        } else {
            observer.start(&self.observed.names)?;
        }
        let result = self.run_loop(observer, sink, t_stop);
        let finished = observer.finish();
        result?;
        finished?;
        let n = self.model.n_states();
        self.evaluate_observed();
        let names = self.observed.names.iter().skip(n);
        let final_outputs = names.cloned().zip(self.observed.values.iter().skip(n).copied()).collect();
        Ok(RunOutcome {
            t_final: self.t,
            final_state: self.x.clone(),
            final_outputs,
            stats: self.stats(),
            events: self.event_log.clone(),
            stopped_by: self.stopped_by.clone(),
        })
    }

    /// The states and the observed outputs at the current time, into `observed.values`.
    fn evaluate_observed(&mut self) {
        let ObservedOutputs { ports, values, .. } = &mut self.observed;
        if ports.is_empty() {
            return;
        }
        let n = self.x.len();
        values[..n].copy_from_slice(&self.x);
        self.model.output_values(self.t, &self.x, ports, &mut values[n..]);
    }

    fn run_loop<'s>(
        &mut self,
        observer: &mut dyn Observer,
        mut sink: Option<&mut (dyn CheckpointSink + 's)>,
        t_end: f64,
    ) -> Result<(), RunError> {
        let t0 = self.t;
        let fresh = !self.moved;
        let times: Vec<f64> =
            self.output_times.iter().copied().filter(|&t| (t > t0 || (fresh && t == t0)) && t <= t_end).collect();
        for &t in &times {
            self.advance_observing(t, Some(&mut *observer), sink.as_deref_mut())?;
            if self.stopped_by.is_some() {
                // The run ends at the event: a last row there.
                self.observe_now(observer)?;
                return Ok(());
            }
            if self.observed.ports.is_empty() {
                observer.observe(t, &StateView::new(self.model.state_names(), &self.x))?;
            } else {
                self.evaluate_observed();
                observer.observe(t, &StateView::new(&self.observed.names, &self.observed.values))?;
            }
        }
        if self.t < t_end || !self.moved {
            self.advance_observing(t_end, Some(&mut *observer), sink)?;
            if self.stopped_by.is_some() {
                self.observe_now(observer)?;
            }
        }
        Ok(())
    }

    /// An observer row at the current time.
    fn observe_now(&mut self, observer: &mut dyn Observer) -> Result<(), RunError> {
        self.row_now(observer, false)
    }

    /// A row at the current time, as an output or (`event`) as an event row.
    pub(super) fn row_now(&mut self, observer: &mut dyn Observer, event: bool) -> Result<(), RunError> {
        let t = self.t;
        let view = if self.observed.ports.is_empty() {
            StateView::new(self.model.state_names(), &self.x)
        } else {
            self.evaluate_observed();
            StateView::new(&self.observed.names, &self.observed.values)
        };
        if event {
            observer.at_event(t, &view)?;
        } else {
            observer.observe(t, &view)?;
        }
        Ok(())
    }

    /// The Jacobian ∂f/∂x at (t, x) as a sparse matrix in the model's exact pattern.
    pub fn jacobian_at(&mut self, t: f64, x: &[f64]) -> Result<sprs::CsMat<f64>, IntegrationError> {
        self.model.jacobian_csmat(t, x).map_err(|e| IntegrationError {
            t,
            reason: crate::integrate::FailReason::RhsNonFinite(e),
            stats: Box::new(self.stats()),
        })
    }
}

/// Resolve the file's observers: their columns (states and outputs) and their times within
/// the interval.
fn resolve_outputs(cfg: &SimConfig, model: &Model) -> Result<(Vec<OutputSpec>, ObservedOutputs), InputErrors> {
    let (t0, t1) = (cfg.timing.t_start, cfg.timing.t_end);
    let mut errors = Vec::new();
    let mut outputs = Vec::new();
    let mut observed = ObservedOutputs { names: model.state_names().to_vec(), ..Default::default() };
    let mut port_at: Vec<usize> = Vec::new();
    for (k, o) in cfg.observers.iter().enumerate() {
        let mut output_columns = Vec::new();
        match model.select_outputs(&o.outputs) {
            Ok((ports, names)) => {
                let mut names = names.into_iter();
                for port in ports {
                    let width = model.objects()[port.0].outputs()[port.1].width;
                    let port_names = names.by_ref().take(width);
                    // Each port is evaluated once, however many observers write it.
                    let at = match observed.ports.iter().position(|q| *q == port) {
                        Some(i) => port_at[i],
                        None => {
                            observed.ports.push(port);
                            port_at.push(observed.names.len());
                            observed.names.extend(port_names);
                            observed.names.len() - width
                        }
                    };
                    output_columns.extend(at..at + width);
                }
            }
            Err(mut e) => errors.append(&mut e),
        }
        let columns = match &o.states {
            StateSelection::All => (0..model.n_states()).collect(),
            sel => match model.select_states(sel) {
                Ok(c) => c,
                Err(mut e) => {
                    errors.append(&mut e);
                    continue;
                }
            },
        };
        let times = match &o.times {
            Some(t) => t.iter().copied().filter(|&t| t >= t0.min(t1) && t <= t0.max(t1)).collect(),
            None => default_output_times(t0, t1),
        };
        let columns = columns.into_iter().chain(output_columns).collect();
        outputs.push(OutputSpec { observer: k, columns, times, at_events: o.at_events });
    }
    observed.values = vec![0.0; observed.names.len()];
    if errors.is_empty() {
        Ok((outputs, observed))
    } else {
        Err(InputErrors::new(errors))
    }
}

/// A simulation moves to another thread whole (parameter sweeps and ensembles run one per
/// thread): checked at compile time.
const _: fn() = || {
    fn send<T: Send>() {}
    send::<Simulation>();
};
