//! The validated configuration: what the XML says, typed, with the source position of every
//! piece a later stage (object construction, model assembly) may still have to complain about.

use std::fmt;

/// A 1-based line and column in the input file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Span {
    pub line: u32,
    pub col: u32,
}

impl fmt::Display for Span {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

/// One problem in the input, at a position. The file name is added when it is printed
/// (`error: FILE:LINE:COL: message`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{span}: {message}")]
pub struct InputError {
    pub span: Span,
    pub message: String,
}

impl InputError {
    pub fn new(span: Span, message: impl Into<String>) -> Self {
        InputError { span, message: message.into() }
    }
}

/// A non-fatal remark about the input (printed as `warning: FILE:LINE:COL: message`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Warning {
    pub span: Span,
    pub message: String,
}

/// An XML attribute as written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Attr {
    pub name: String,
    pub value: String,
    /// Position of the attribute's name.
    pub span: Span,
    /// Position of the first character of its value (inside the quotes).
    pub value_span: Span,
}

/// A raw XML element: used for the children of `<Lib>` that an object interprets itself
/// (`<Parameter>`, `<State>`, `<Input>`, `<Output>` of `Equations`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Element {
    pub name: String,
    pub span: Span,
    pub attrs: Vec<Attr>,
    pub children: Vec<Element>,
}

impl Element {
    pub fn attr(&self, name: &str) -> Option<&Attr> {
        self.attrs.iter().find(|a| a.name == name)
    }
}

/// `<Lib LibName=… SimObject=… Name=… …/>`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjectConfig {
    pub lib_name: String,
    pub lib_name_span: Span,
    pub sim_object: String,
    pub sim_object_span: Span,
    pub name: String,
    pub name_span: Span,
    /// Position of the `<Lib` tag.
    pub span: Span,
    /// `Treatment="explicit"`: under an IMEX method (ARK) the object's whole right-hand side
    /// is the explicit part (default: implicit).
    pub explicit: bool,
    /// All other attributes: the object's parameters, checked by the object.
    pub params: Vec<Attr>,
    /// Child elements, interpreted by the object (an error if the object takes none).
    pub children: Vec<Element>,
}

/// `Obj.Port` as written in a connection or initial condition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortRef {
    pub object: String,
    pub port: String,
    pub span: Span,
}

/// The right-hand side of a connection.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// `"S1.ForceB + S2.ForceA"` (one or more outputs of equal width, summed).
    Sum(Vec<PortRef>),
    /// `"10,0,0"`.
    Constant(Vec<f64>),
}

/// One `Dst.Input="…"` attribute of a `<Connection>` element.
#[derive(Clone, Debug, PartialEq)]
pub struct ConnectionConfig {
    pub input: PortRef,
    pub source: Source,
    pub source_span: Span,
}

/// One `Obj.State="v0,v1,…"` attribute of an `<InitialCondition>` element.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialConditionConfig {
    pub state: PortRef,
    pub values: Vec<f64>,
    pub value_span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    pub t_start: f64,
    pub t_end: f64,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    Engine,
    Sundials,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// CVODE's BDF.
    Bdf,
    /// ARKODE ARKStep, fully implicit.
    Dirk,
    /// ARKODE ARKStep, implicit–explicit.
    Ark,
    /// ARKODE ERKStep.
    Erk,
    /// Engine: fixed-step implicit Euler.
    BackwardEulerI,
}

impl Method {
    pub fn backend(self) -> Backend {
        match self {
            Method::BackwardEulerI => Backend::Engine,
            _ => Backend::Sundials,
        }
    }
    /// The keyword as written in `Method="…"`.
    pub fn keyword(self) -> &'static str {
        match self {
            Method::Bdf => "BDF",
            Method::Dirk => "DIRK",
            Method::Ark => "ARK",
            Method::Erk => "ERK",
            Method::BackwardEulerI => "BackwardEuler_i",
        }
    }
}

/// `<Jacobian Type>` (SUNDIALS backend only). `auto` is parsed as `Dense`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianType {
    Dense,
    Band,
    Sparse,
    None,
}

/// `<Jacobian Policy>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum JacobianPolicy {
    /// Analytical where the objects supply it, differences elsewhere.
    #[default]
    Auto,
    /// Analytical everywhere; an error at startup names every object that lacks it.
    Analytical,
    /// Differences everywhere.
    Fd,
}

/// `<LinearSolver Type>`; keywords match case-insensitively. `Dense` and `Band` are both
/// the Engine's `dense`/`band` and SUNDIALS' `DENSE`/`BAND`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinearSolverType {
    Auto,
    Dense,
    Band,
    Sparse,
    Iterative,
    IterativeGmres,
    BlockTridiagonal,
    NearTridiagonal,
    Component,
    Spgmr,
}

impl LinearSolverType {
    pub fn keyword(self) -> &'static str {
        match self {
            LinearSolverType::Auto => "auto",
            LinearSolverType::Dense => "dense",
            LinearSolverType::Band => "band",
            LinearSolverType::Sparse => "sparse",
            LinearSolverType::Iterative => "iterative",
            LinearSolverType::IterativeGmres => "iterative_gmres",
            LinearSolverType::BlockTridiagonal => "block_tridiagonal",
            LinearSolverType::NearTridiagonal => "near_tridiagonal",
            LinearSolverType::Component => "component",
            LinearSolverType::Spgmr => "SPGMR",
        }
    }
}

/// `<LinearSolver Preconditioner>` (SPGMR only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preconditioner {
    Auto,
    None,
    Jacobi,
    BlockTridiagonal,
    NearTridiagonal,
    Component,
    Iterative,
    IterativeGmres,
}

/// `<LinearSolver NonlinearSolver>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NonlinearSolverKind {
    #[default]
    Newton,
    FixedPoint,
}

/// `<LinearSolver Ordering>` (sparse solver).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Ordering {
    /// In-house multilevel nested dissection (the default).
    #[default]
    NestedDissection,
    Colamd,
    Natural,
}

#[derive(Clone, Debug, PartialEq)]
pub struct JacobianConfig {
    pub ty: JacobianType,
    pub policy: JacobianPolicy,
    /// Position of `<Jacobian>` (or of `<Integrator>` when absent).
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LinearSolverConfig {
    /// `None`: the attribute is absent (Engine default `auto`, SUNDIALS default `SPGMR`).
    pub ty: Option<LinearSolverType>,
    pub ty_span: Span,
    pub band_upper: Option<usize>,
    /// Defaults to `band_upper` when only that is given (done by the parser).
    pub band_lower: Option<usize>,
    pub max_iter: Option<usize>,
    pub tol: Option<f64>,
    pub restart: Option<usize>,
    pub preconditioner: Option<Preconditioner>,
    pub preconditioner_span: Span,
    pub nonlinear: NonlinearSolverKind,
    pub ordering: Option<Ordering>,
    /// ILUT fill factor (entries per row relative to A's) and drop tolerance.
    pub fill_factor: Option<f64>,
    pub drop_tol: Option<f64>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Default)]
pub struct StepControl {
    pub fixed_step: Option<f64>,
    pub step_min: Option<f64>,
    pub step_max: Option<f64>,
    pub step0: Option<f64>,
    pub max_steps: Option<u64>,
    pub span: Span,
}

/// A per-state absolute tolerance `Obj.State="1e-14"`.
#[derive(Clone, Debug, PartialEq)]
pub struct AbsTolEntry {
    pub state: PortRef,
    pub value: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Tolerances {
    pub rel_tol: f64,
    pub abs_tol: f64,
    pub per_state: Vec<AbsTolEntry>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct NewtonConfig {
    pub max_iters: usize,
    pub tol: f64,
    pub span: Span,
}

/// The value of a `<SundialsExtra>` key.
#[derive(Clone, Debug, PartialEq)]
pub enum ExtraValue {
    Int(i64),
    Real(f64),
    /// Butcher table names (`ARKodeSetTableNum`: one, or "implicit,explicit" for ARK).
    Names(Vec<String>),
    /// A keyword (`ARKodeSetAdaptController="PID"`), as written.
    Keyword(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct SundialsExtraEntry {
    /// The Set-function name, e.g. `CVodeSetMaxOrd`.
    pub key: String,
    pub value: ExtraValue,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Default)]
pub struct Diagnostics {
    /// `<Triggers Once="true"/>`: run the diagnostics at the first Jacobian evaluation only.
    pub once: bool,
    /// `<Settings><JacobianVerify Tol=…/></Settings>`.
    pub jacobian_verify: Option<JacobianVerifyConfig>,
    /// `<Settings><SparsityLog/></Settings>`: print the assembled sparsity summary.
    pub sparsity_log: bool,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct JacobianVerifyConfig {
    pub tol: f64,
    pub span: Span,
}

/// `<Integrator Defaults>`: whose defaults a Runge–Kutta method starts from (keys in
/// `<SundialsExtra>` then override single values).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RkDefaults {
    /// fhsim's own (SUNDIALS 7.3's, with deduced implicit stage derivatives and the
    /// maximum-order stage predictor).
    #[default]
    Fhsim,
    /// SUNDIALS 7.3 and later.
    Sundials73,
    /// SUNDIALS 6.4.1 (the reference runs).
    Sundials641,
}

#[derive(Clone, Debug, PartialEq)]
pub struct IntegratorConfig {
    pub method: Method,
    pub method_span: Span,
    /// `Defaults` (DIRK, ARK, ERK only).
    pub rk_defaults: RkDefaults,
    pub jacobian: JacobianConfig,
    pub linear_solver: LinearSolverConfig,
    pub step_control: StepControl,
    pub tolerances: Tolerances,
    pub newton: NewtonConfig,
    pub sundials_extra: Vec<SundialsExtraEntry>,
    pub diagnostics: Diagnostics,
    pub span: Span,
}

impl IntegratorConfig {
    pub fn extra(&self, key: &str) -> Option<&SundialsExtraEntry> {
        self.sundials_extra.iter().find(|e| e.key == key)
    }
}

/// Output times: FhSim's `TOutput="0, 0:0.1:10"`.
#[derive(Clone, Debug, PartialEq)]
pub enum OutputTimes {
    /// Sorted, de-duplicated times.
    Times(Vec<f64>),
}

/// Which states an observer writes.
#[derive(Clone, Debug, PartialEq)]
pub enum StateSelection {
    All,
    /// `States="M1.Pos, M2"`: a state group, or every state of an object.
    List(Vec<PortRef>),
}

#[derive(Clone, Debug, PartialEq)]
pub enum ObserverKind {
    Csv { file: String },
}

#[derive(Clone, Debug, PartialEq)]
pub struct ObserverConfig {
    pub kind: ObserverKind,
    pub times: Option<Vec<f64>>,
    pub states: StateSelection,
    pub span: Span,
}

/// The whole input file.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    pub objects: Vec<ObjectConfig>,
    pub connections: Vec<ConnectionConfig>,
    pub initial_conditions: Vec<InitialConditionConfig>,
    pub timing: Timing,
    pub integrator: IntegratorConfig,
    pub observers: Vec<ObserverConfig>,
    pub warnings: Vec<Warning>,
}
