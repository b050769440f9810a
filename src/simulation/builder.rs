//! Models and simulations in code: the typed counterpart of an input file. A
//! [`ModelBuilder`] holds objects (built with their typed constructors, or any
//! [`SimObject`] of one's own), connections and initial conditions; a [`SimulationBuilder`]
//! adds the method and its options as typed values and the timing. Both end in the same
//! assembly as the XML path, which is why a model written either way gives the same states,
//! the same Jacobian pattern and the same run, bit for bit.
//!
//! ```
//! use fhsim::prelude::*;
//!
//! let mut model = ModelBuilder::new();
//! model.add(Mass::new("M1").mass(10.0));
//! model.add(Spring::new("S1").stiffness(1000.0).damping(100.0).rest_length(1.0));
//! model.set_input("S1.PosA", &[0.0, 0.0, 0.0]).set_input("S1.VelA", &[0.0, 0.0, 0.0]);
//! model.connect("M1.Pos", "S1.PosB").connect("M1.Vel", "S1.VelB").connect("S1.ForceB", "M1.Force");
//! model.initial("M1.Pos", &[0.0, 0.0, 1.0]);
//! let mut sim = SimulationBuilder::new(model)
//!     .time(0.0, 5.0)
//!     .method(BdfSettings { rtol: 1e-8, atol: 1e-10, linear_solver: SundialsLinearSolver::Dense, ..BdfSettings::default() })
//!     .build()?;
//! sim.run(&mut Recorder::new())?;
//! // At rest the spring carries the weight: z = 1 + m g / k.
//! let z = sim.state_by_name("M1.Pos[2]").unwrap();
//! assert!((z - (1.0 + 10.0 * 9.80665 / 1000.0)).abs() < 1e-6);
//! # Ok::<(), fhsim::Error>(())
//! ```

use super::build::BuiltObjects;
use super::{InputErrors, Simulation};
use crate::config::{
    ConnectionConfig, Diagnostics, InitialConditionConfig, InputError, IntegratorConfig, JacobianConfig,
    JacobianPolicy, JacobianType, JacobianVerifyConfig, LinearSolverConfig, LinearSolverType, Method, NewtonConfig,
    NonlinearSolverKind, Ordering, PortRef, Preconditioner, RkDefaults, RkTables, SimConfig, Source, Span, StepControl,
    Timing, Tolerances,
};
use crate::objects::SimObject;

/// A connection's source: one output, a sum of outputs, or constant values.
#[derive(Clone, Debug, PartialEq)]
pub enum Connection {
    /// `"S1.ForceB + S2.ForceA"`: outputs of equal width, summed.
    Sum(Vec<String>),
    /// `"0,0,0"`.
    Constant(Vec<f64>),
}

/// Objects, connections and initial conditions (the `<OBJECTS>`, `<INTERCONNECTIONS>` and
/// `<INITIALIZATION>` of an input file).
#[derive(Default)]
pub struct ModelBuilder {
    objects: Vec<Box<dyn SimObject>>,
    explicit: Vec<bool>,
    connections: Vec<ConnectionConfig>,
    initial_conditions: Vec<InitialConditionConfig>,
    errors: Vec<InputError>,
}

impl std::fmt::Debug for ModelBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = self.objects.iter().map(|o| o.name()).collect();
        f.debug_struct("ModelBuilder").field("objects", &names).finish()
    }
}

/// `Obj.Port` in code: no position (errors about it print without a line).
fn port_ref(text: &str, errors: &mut Vec<InputError>) -> PortRef {
    let (object, port) = match text.trim().split_once('.') {
        Some((o, p)) => (o.trim().to_string(), p.trim().to_string()),
        None => {
            errors.push(InputError::new(Span::default(), format!("'{text}' is not Object.Port")));
            (text.to_string(), String::new())
        }
    };
    PortRef { object, port, span: Span::default() }
}

impl ModelBuilder {
    /// An empty model.
    pub fn new() -> Self {
        ModelBuilder::default()
    }

    /// Add an object (its whole right-hand side implicit under an IMEX method).
    pub fn add(&mut self, object: impl SimObject + 'static) -> &mut Self {
        self.add_boxed(Box::new(object), false)
    }

    /// Add an object whose whole right-hand side is the explicit part under an IMEX method
    /// (`Treatment="explicit"`).
    pub fn add_explicit(&mut self, object: impl SimObject + 'static) -> &mut Self {
        self.add_boxed(Box::new(object), true)
    }

    /// Add a boxed object (from a [`crate::objects::Registry`], say).
    pub fn add_boxed(&mut self, object: Box<dyn SimObject>, explicit: bool) -> &mut Self {
        self.objects.push(object);
        self.explicit.push(explicit);
        self
    }

    /// Feed output `from` (`"S1.ForceB"`) into input `to` (`"M1.Force"`).
    pub fn connect(&mut self, from: &str, to: &str) -> &mut Self {
        self.connect_source(to, Connection::Sum(vec![from.to_string()]))
    }

    /// Feed the sum of the outputs `from` into input `to`.
    pub fn connect_sum(&mut self, from: &[&str], to: &str) -> &mut Self {
        self.connect_source(to, Connection::Sum(from.iter().map(|s| s.to_string()).collect()))
    }

    /// Hold input `to` at constant values.
    pub fn set_input(&mut self, to: &str, values: &[f64]) -> &mut Self {
        self.connect_source(to, Connection::Constant(values.to_vec()))
    }

    /// Give input `to` its source.
    pub fn connect_source(&mut self, to: &str, source: Connection) -> &mut Self {
        let input = port_ref(to, &mut self.errors);
        let source = match source {
            Connection::Sum(from) => Source::Sum(from.iter().map(|f| port_ref(f, &mut self.errors)).collect()),
            Connection::Constant(v) => Source::Constant(v),
        };
        self.connections.push(ConnectionConfig { input, source, source_span: Span::default() });
        self
    }

    /// The initial value of state group `state` (`"M1.Pos"`).
    pub fn initial(&mut self, state: &str, values: &[f64]) -> &mut Self {
        let state = port_ref(state, &mut self.errors);
        self.initial_conditions.push(InitialConditionConfig {
            state,
            values: values.to_vec(),
            value_span: Span::default(),
        });
        self
    }
}

/// SUNDIALS' linear solvers for the Newton iteration of BDF, DIRK and ARK.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SundialsLinearSolver {
    /// Dense LU on a dense Jacobian (`<Jacobian Type="dense"/>`, `<LinearSolver Type="DENSE"/>`).
    Dense,
    /// Band LU on a band Jacobian; bandwidths from the model when `None`.
    Band {
        /// Upper bandwidth.
        upper: Option<usize>,
        /// Lower bandwidth (default: `upper`).
        lower: Option<usize>,
    },
    /// Preconditioned GMRES (`<LinearSolver Type="SPGMR">`, the input file's default).
    Spgmr {
        /// The preconditioner.
        preconditioner: Preconditioner,
    },
}

impl Default for SundialsLinearSolver {
    /// The input file's default: SPGMR with `Preconditioner="auto"`.
    fn default() -> Self {
        SundialsLinearSolver::Spgmr { preconditioner: Preconditioner::Auto }
    }
}

/// The Engine's linear solvers for `BackwardEuler_i`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum EngineSolver {
    /// Chosen from the Jacobian's structure (the FhSim 3.1 manual's rules).
    #[default]
    Auto,
    /// Dense LU.
    Dense,
    /// Band LU after reverse Cuthill–McKee; bandwidths from the model when `None`.
    Band {
        /// Upper bandwidth.
        upper: Option<usize>,
        /// Lower bandwidth (default: `upper`).
        lower: Option<usize>,
    },
    /// Sparse LU with nested-dissection ordering.
    Sparse,
    /// Block Thomas on a block-tridiagonal Jacobian.
    BlockTridiagonal,
    /// Block Thomas with a correction for the few entries outside the tridiagonal band.
    NearTridiagonal,
    /// One solver per connected component.
    Component,
    /// BiCGSTAB with ILUT.
    Iterative,
    /// GMRES with ILUT.
    IterativeGmres,
}

/// CVODE's BDF (`Method="BDF"`).
#[derive(Clone, Debug, PartialEq)]
pub struct BdfSettings {
    /// `RelTol`.
    pub rtol: f64,
    /// `AbsTol`.
    pub atol: f64,
    /// `CVodeSetMaxOrd` (1–5; `None`: CVODE's 5, [`crate::integrate::bdf::BdfOptions`]'s default).
    pub max_order: Option<u32>,
    /// The Newton iteration's linear solver.
    pub linear_solver: SundialsLinearSolver,
    /// `MaxSteps` between output times (`None`: [`super::DEFAULT_MAX_STEPS`]).
    pub max_steps: Option<u64>,
    /// `<Integrator Pow>`: the step-size controller's `pow`.
    pub pow: crate::math::Pow,
}

impl Default for BdfSettings {
    /// The input file's defaults (`RelTol` 1e-6, `AbsTol` 1e-8, SPGMR).
    fn default() -> Self {
        BdfSettings {
            rtol: Tolerances::DEFAULT_REL_TOL,
            atol: Tolerances::DEFAULT_ABS_TOL,
            max_order: None,
            linear_solver: SundialsLinearSolver::default(),
            max_steps: None,
            pow: crate::math::Pow::Portable,
        }
    }
}

/// ARKODE's Runge–Kutta methods (`Method="DIRK"`, `"ARK"`, `"ERK"`).
#[derive(Clone, Debug, PartialEq)]
pub struct RungeKuttaSettings {
    /// `RelTol`.
    pub rtol: f64,
    /// `AbsTol`.
    pub atol: f64,
    /// `ARKodeSetTableNum`: the Butcher table's ARKODE name (ARK: the implicit and the
    /// explicit table); `None`: the default of `defaults`.
    pub table: Option<Vec<String>>,
    /// `<Integrator Defaults>`.
    pub defaults: RkDefaults,
    /// The Newton iteration's linear solver (DIRK, ARK; ERK has none).
    pub linear_solver: SundialsLinearSolver,
    /// `MaxSteps` between output times (`None`: [`super::DEFAULT_MAX_STEPS`]).
    pub max_steps: Option<u64>,
    /// `<Integrator Pow>`: the step-size controller's `pow`.
    pub pow: crate::math::Pow,
}

impl Default for RungeKuttaSettings {
    /// The input file's defaults (`RelTol` 1e-6, `AbsTol` 1e-8, fhsim's defaults, SPGMR).
    fn default() -> Self {
        RungeKuttaSettings {
            rtol: Tolerances::DEFAULT_REL_TOL,
            atol: Tolerances::DEFAULT_ABS_TOL,
            table: None,
            defaults: RkDefaults::Fhsim,
            linear_solver: SundialsLinearSolver::default(),
            max_steps: None,
            pow: crate::math::Pow::Portable,
        }
    }
}

/// The Engine's fixed-step implicit Euler (`Method="BackwardEuler_i"`).
#[derive(Clone, Debug, PartialEq)]
pub struct BackwardEulerSettings {
    /// `FixedStep`.
    pub step: f64,
    /// The Newton matrix's solver.
    pub linear_solver: EngineSolver,
    /// `<Newton MaxIters>`.
    pub newton_max_iters: usize,
    /// `<Newton Tol>`.
    pub newton_tol: f64,
    /// `MaxSteps` between output times (`None`: [`super::DEFAULT_MAX_STEPS`]).
    pub max_steps: Option<u64>,
}

impl BackwardEulerSettings {
    /// Steps of `step` with the input file's defaults (`auto` solver, Newton 10 iterations
    /// to 1e-10).
    pub fn new(step: f64) -> Self {
        BackwardEulerSettings {
            step,
            linear_solver: EngineSolver::Auto,
            newton_max_iters: 10,
            newton_tol: 1e-10,
            max_steps: None,
        }
    }
}

/// A method with its options: the `<Integrator>` element in code.
#[derive(Clone, Debug, PartialEq)]
pub enum MethodOptions {
    /// `Method="BDF"`.
    Bdf(BdfSettings),
    /// `Method="DIRK"`.
    Dirk(RungeKuttaSettings),
    /// `Method="ARK"`.
    Ark(RungeKuttaSettings),
    /// `Method="ERK"`.
    Erk(RungeKuttaSettings),
    /// `Method="BackwardEuler_i"`.
    BackwardEuler(BackwardEulerSettings),
}

impl From<BdfSettings> for MethodOptions {
    fn from(b: BdfSettings) -> Self {
        MethodOptions::Bdf(b)
    }
}

impl From<BackwardEulerSettings> for MethodOptions {
    fn from(b: BackwardEulerSettings) -> Self {
        MethodOptions::BackwardEuler(b)
    }
}

/// `<LinearSolver>` with nothing given: what the parser produces for an absent element.
fn absent_linear_solver(ty: LinearSolverType) -> LinearSolverConfig {
    LinearSolverConfig {
        ty: Some(ty),
        ty_span: Span::default(),
        band_upper: None,
        band_lower: None,
        max_iter: None,
        tol: None,
        restart: None,
        preconditioner: None,
        preconditioner_span: Span::default(),
        nonlinear: NonlinearSolverKind::Newton,
        ordering: None,
        fill_factor: None,
        drop_tol: None,
        span: Span::default(),
    }
}

impl SundialsLinearSolver {
    fn config(self) -> (JacobianType, LinearSolverConfig) {
        match self {
            SundialsLinearSolver::Dense => (JacobianType::Dense, absent_linear_solver(LinearSolverType::Dense)),
            SundialsLinearSolver::Band { upper, lower } => {
                let mut c = absent_linear_solver(LinearSolverType::Band);
                c.band_upper = upper;
                c.band_lower = lower.or(upper);
                (JacobianType::Band, c)
            }
            SundialsLinearSolver::Spgmr { preconditioner } => {
                let mut c = absent_linear_solver(LinearSolverType::Spgmr);
                c.preconditioner = Some(preconditioner);
                (JacobianType::Dense, c)
            }
        }
    }
}

impl EngineSolver {
    fn config(self) -> LinearSolverConfig {
        use LinearSolverType as T;
        let ty = match self {
            EngineSolver::Auto => T::Auto,
            EngineSolver::Dense => T::Dense,
            EngineSolver::Band { .. } => T::Band,
            EngineSolver::Sparse => T::Sparse,
            EngineSolver::BlockTridiagonal => T::BlockTridiagonal,
            EngineSolver::NearTridiagonal => T::NearTridiagonal,
            EngineSolver::Component => T::Component,
            EngineSolver::Iterative => T::Iterative,
            EngineSolver::IterativeGmres => T::IterativeGmres,
        };
        let mut c = absent_linear_solver(ty);
        if let EngineSolver::Band { upper, lower } = self {
            c.band_upper = upper;
            c.band_lower = lower.or(upper);
        }
        if self == EngineSolver::Sparse {
            c.ordering = Some(Ordering::NestedDissection);
        }
        c
    }
}

impl MethodOptions {
    /// The `<Integrator>` configuration these options stand for (what the parser produces
    /// for the equivalent element), or what is wrong with them.
    fn integrator_config(&self) -> Result<IntegratorConfig, InputError> {
        let none = Span::default();
        let tol = |rtol: f64, atol: f64| Tolerances { rel_tol: rtol, abs_tol: atol, per_state: Vec::new(), span: none };
        let mut step_control = StepControl { span: none, ..StepControl::default() };
        let (mut max_order, mut rk_tables) = (None, None);
        let mut newton = NewtonConfig { max_iters: 10, tol: 1e-10, span: none };
        let mut rk_defaults = RkDefaults::Fhsim;
        let (method, tolerances, jacobian_type, linear_solver) = match self {
            MethodOptions::Bdf(b) => {
                if let Some(q) = b.max_order {
                    let q_max = crate::integrate::bdf::BdfOptions::default().max_order as u32;
                    if !(1..=q_max).contains(&q) {
                        return Err(InputError::new(
                            none,
                            format!("BdfSettings max_order must be 1 to {q_max}, got {q}"),
                        ));
                    }
                    max_order = Some(q as usize);
                }
                step_control.max_steps = b.max_steps;
                let (jt, ls) = b.linear_solver.config();
                (Method::Bdf, tol(b.rtol, b.atol), jt, ls)
            }
            MethodOptions::Dirk(r) | MethodOptions::Ark(r) | MethodOptions::Erk(r) => {
                let method = match self {
                    MethodOptions::Dirk(_) => Method::Dirk,
                    MethodOptions::Ark(_) => Method::Ark,
                    _ => Method::Erk,
                };
                if let Some(names) = &r.table {
                    rk_tables = Some(RkTables { written: names.join(","), span: none, value_span: none });
                }
                rk_defaults = r.defaults;
                step_control.max_steps = r.max_steps;
                let (jt, ls) = r.linear_solver.config();
                (method, tol(r.rtol, r.atol), jt, ls)
            }
            MethodOptions::BackwardEuler(b) => {
                if !(b.step > 0.0 && b.step.is_finite()) {
                    return Err(InputError::new(
                        none,
                        format!("BackwardEulerSettings step must be > 0, got {}", b.step),
                    ));
                }
                step_control.fixed_step = Some(b.step);
                step_control.max_steps = b.max_steps;
                newton = NewtonConfig { max_iters: b.newton_max_iters, tol: b.newton_tol, span: none };
                (
                    Method::BackwardEulerI,
                    tol(Tolerances::DEFAULT_REL_TOL, Tolerances::DEFAULT_ABS_TOL),
                    JacobianType::Dense,
                    b.linear_solver.config(),
                )
            }
        };
        for (what, v) in [("rtol", tolerances.rel_tol), ("atol", tolerances.abs_tol)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(InputError::new(none, format!("{what} must be ≥ 0, got {v}")));
            }
        }
        let pow = match self {
            MethodOptions::Bdf(b) => b.pow,
            MethodOptions::Dirk(r) | MethodOptions::Ark(r) | MethodOptions::Erk(r) => r.pow,
            MethodOptions::BackwardEuler(_) => crate::math::Pow::Portable,
        };
        Ok(IntegratorConfig {
            method,
            method_span: none,
            rk_defaults,
            pow,
            jacobian: JacobianConfig { ty: jacobian_type, policy: JacobianPolicy::Auto, span: none },
            linear_solver,
            step_control,
            tolerances,
            newton,
            max_order,
            max_order_span: none,
            rk_tables,
            sundials_extra: Vec::new(),
            diagnostics: Diagnostics { span: none, ..Diagnostics::default() },
            span: none,
        })
    }
}

/// A model with its method and timing: the `<SIMULATION>` of an input file.
#[derive(Debug)]
pub struct SimulationBuilder {
    model: ModelBuilder,
    method: MethodOptions,
    t_start: f64,
    t_end: f64,
    output_times: Option<Vec<f64>>,
    jacobian_verify: Option<f64>,
    events: Vec<super::Event>,
}

impl SimulationBuilder {
    /// `model` from 0 to 1 s with BDF's defaults.
    pub fn new(model: ModelBuilder) -> Self {
        SimulationBuilder {
            model,
            method: BdfSettings::default().into(),
            t_start: 0.0,
            t_end: 1.0,
            output_times: None,
            jacobian_verify: None,
            events: Vec::new(),
        }
    }

    /// `<Diagnostics><Settings><JacobianVerify Tol/></Settings></Diagnostics>`: compare every
    /// analytical Jacobian block with central differences at each Jacobian evaluation; the
    /// reports are in [`crate::model::Model::verify_reports`].
    pub fn jacobian_verify(mut self, tol: f64) -> Self {
        self.jacobian_verify = Some(tol);
        self
    }

    /// `<Timing TStart TEnd>`.
    pub fn time(mut self, t_start: f64, t_end: f64) -> Self {
        self.t_start = t_start;
        self.t_end = t_end;
        self
    }

    /// The method and its options.
    pub fn method(mut self, method: impl Into<MethodOptions>) -> Self {
        self.method = method.into();
        self
    }

    /// The times [`Simulation::run`] calls its observer at (default: 101 evenly spaced).
    pub fn output_times(mut self, times: Vec<f64>) -> Self {
        self.output_times = Some(times);
        self
    }

    /// Watch `event` during the run ([`Simulation::add_event`]).
    pub fn event(mut self, event: super::Event) -> Self {
        self.events.push(event);
        self
    }

    /// Check and assemble: every problem is reported, without line numbers (nothing here
    /// comes from a file).
    pub fn build(self) -> Result<Simulation, InputErrors> {
        let ModelBuilder { mut objects, explicit, connections, initial_conditions, mut errors } = self.model;
        // An end that an event releases gets its state group before assembly.
        for event in &self.events {
            for action in &event.actions {
                let super::EventAction::Release { object, end } = action else { continue };
                match objects.iter_mut().find(|o| o.name() == object) {
                    Some(o) => {
                        if let Err(e) = o.allow_release(end) {
                            errors.push(InputError::new(Span::default(), format!("event '{}': {e}", event.name)));
                        }
                    }
                    None => errors.push(InputError::new(
                        Span::default(),
                        format!("event '{}': there is no object '{object}'", event.name),
                    )),
                }
            }
        }
        if !(self.t_start.is_finite() && self.t_end.is_finite() && self.t_end > self.t_start) {
            errors.push(InputError::new(
                Span::default(),
                format!("the time interval [{}, {}] is empty or not finite", self.t_start, self.t_end),
            ));
        }
        let integrator = match self.method.integrator_config() {
            Ok(c) => Some(c),
            Err(e) => {
                errors.push(e);
                None
            }
        };
        let Some(mut integrator) = integrator.filter(|_| errors.is_empty()) else {
            return Err(InputErrors::new(errors));
        };
        if let Some(tol) = self.jacobian_verify {
            integrator.diagnostics.jacobian_verify = Some(JacobianVerifyConfig { tol, span: Span::default() });
        }
        let spans = vec![Span::default(); objects.len()];
        let config = SimConfig {
            objects: Vec::new(),
            connections,
            initial_conditions,
            timing: Timing { t_start: self.t_start, t_end: self.t_end, span: Span::default() },
            integrator,
            observers: Vec::new(),
            events: Vec::new(),
            warnings: Vec::new(),
            data_files: Default::default(),
        };
        let mut sim = Simulation::assemble(BuiltObjects { objects, spans, explicit }, config, None)?;
        if let Some(times) = self.output_times {
            sim.set_output_times(times);
        }
        for event in self.events {
            event
                .check_targets(&sim.model)
                .map_err(|message| InputErrors::new(vec![InputError::new(Span::default(), message)]))?;
            sim.watch(event);
        }
        Ok(sim)
    }
}

impl From<RungeKuttaSettings> for MethodOptions {
    /// A DIRK method (use [`MethodOptions::Ark`] or [`MethodOptions::Erk`] for the others).
    fn from(r: RungeKuttaSettings) -> Self {
        MethodOptions::Dirk(r)
    }
}
