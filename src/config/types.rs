//! The validated configuration: what the XML says, typed, with the source position of every
//! piece a later stage (object construction, model assembly) may still have to complain about.

use std::fmt;

/// A 1-based line and column in the input file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Span {
    /// 1-based line number (0 when the configuration was built in code, not read from a file).
    pub line: u32,
    /// 1-based column, counted in characters rather than bytes.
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
    /// Where the problem is in the input file.
    pub span: Span,
    /// What is wrong, without the position (printing adds `FILE:LINE:COL`).
    pub message: String,
}

impl InputError {
    /// An error at `span` with `message`.
    pub fn new(span: Span, message: impl Into<String>) -> Self {
        InputError { span, message: message.into() }
    }
}

/// A non-fatal remark about the input (printed as `warning: FILE:LINE:COL: message`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Warning {
    /// Where the remark points in the input file.
    pub span: Span,
    /// The remark, without position or `warning:` prefix.
    pub message: String,
}

/// An XML attribute as written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Attr {
    /// The attribute's name, as written.
    pub name: String,
    /// The attribute's value with XML entity references resolved (quotes removed, not trimmed).
    pub value: String,
    /// Position of the attribute's name.
    pub span: Span,
    /// Position of the first character of its value (inside the quotes).
    pub value_span: Span,
    /// The value as written between the quotes, when it differs from `value`: entity
    /// references (`&#10;`) and line breaks, which XML reads as one character (a space for a
    /// line break). [`Attr::position`] counts positions inside the value in it.
    pub written: Option<String>,
}

impl Attr {
    /// An attribute whose value is exactly as written, at `span` (name) and `value_span`.
    pub fn new(name: impl Into<String>, value: impl Into<String>, span: Span, value_span: Span) -> Self {
        Attr { name: name.into(), value: value.into(), span, value_span, written: None }
    }

    /// Where the value's character `offset` (counted in `value`, from 0) stands in the
    /// file. An entity reference is one character of the value and several of the file; a
    /// `\n` in the file starts a new line there (a lone `\r` does not, as in every position
    /// of the input). Line 0 (no position) stays line 0.
    pub fn position(&self, offset: usize) -> Span {
        let start = self.value_span;
        if start.line == 0 {
            return start;
        }
        let (text, entities) = match &self.written {
            Some(w) => (w.as_str(), true),
            None => (self.value.as_str(), false),
        };
        let (mut line, mut col) = (start.line, start.col);
        let mut chars = text.chars().peekable();
        for _ in 0..offset {
            let Some(c) = chars.next() else { break };
            match c {
                '&' if entities => {
                    col = col.saturating_add(1);
                    for e in chars.by_ref() {
                        col = col.saturating_add(1);
                        if e == ';' {
                            break;
                        }
                    }
                }
                // XML reads "\r\n" as one character of the value (a space).
                '\r' if entities && chars.peek() == Some(&'\n') => {
                    chars.next();
                    (line, col) = (line.saturating_add(1), 1);
                }
                // Lines end at '\n' in the file's positions; a lone '\r' is a character.
                '\n' => (line, col) = (line.saturating_add(1), 1),
                _ => col = col.saturating_add(1),
            }
        }
        Span { line, col }
    }
}

/// A raw XML element: used for the children of `<Lib>` that an object interprets itself
/// (`<Parameter>`, `<State>`, `<Input>`, `<Output>` of `Equations`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Element {
    /// The element's tag name, e.g. `Parameter`.
    pub name: String,
    /// Position of the element's opening `<`.
    pub span: Span,
    /// The element's attributes, in the order written.
    pub attrs: Vec<Attr>,
    /// Nested elements, in the order written.
    pub children: Vec<Element>,
}

impl Element {
    /// The first attribute called `name` (case-sensitive), if any.
    pub fn attr(&self, name: &str) -> Option<&Attr> {
        self.attrs.iter().find(|a| a.name == name)
    }
}

/// `<Lib LibName=… SimObject=… Name=… …/>`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjectConfig {
    /// `LibName`: the FhSim library the SimObject comes from (trimmed).
    pub lib_name: String,
    /// Where the `LibName` value starts.
    pub lib_name_span: Span,
    /// `SimObject`: the object type within the library, e.g. `Mass` (trimmed).
    pub sim_object: String,
    /// Where the `SimObject` value starts.
    pub sim_object_span: Span,
    /// `Name`: the instance name that connections and initial conditions use (an identifier, unique
    /// in the file).
    pub name: String,
    /// Where the `Name` value starts.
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
    /// The object's `Name`.
    pub object: String,
    /// The port, state or output name after the `.` (empty in a `States` list entry that names a
    /// whole object).
    pub port: String,
    /// Where `Obj.Port` starts in the file.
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
    /// The attribute name: the input being driven (`Dst.Input`).
    pub input: PortRef,
    /// The attribute value: what drives it.
    pub source: Source,
    /// Where the attribute's value starts.
    pub source_span: Span,
}

/// One `Obj.State="v0,v1,…"` attribute of an `<InitialCondition>` element.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialConditionConfig {
    /// The attribute name: the state being initialised (`Obj.State`).
    pub state: PortRef,
    /// The initial values, one per component of the state.
    pub values: Vec<f64>,
    /// Where the attribute's value starts.
    pub value_span: Span,
}

/// `<Timing TStart=… TEnd=…/>`: the simulated time interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// `TStart` (default 0): the initial time, in seconds.
    pub t_start: f64,
    /// `TEnd`: the final time, in seconds; always greater than `t_start`.
    pub t_end: f64,
    /// Position of the `<Timing` tag.
    pub span: Span,
}

/// Which implementation runs a method, and so what `<Jacobian>`, `<LinearSolver>` and `<Newton>`
/// mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// FhSim's Engine: fixed-step `BackwardEuler_i` with the Engine's linear solvers and
    /// `<Newton>`.
    Engine,
    /// The CVODE/ARKODE re-implementation (BDF, DIRK, ARK, ERK), configured through
    /// `<SundialsExtra>`.
    Sundials,
}

/// `<Integrator Method>`: the time-integration method (its keyword is [`Method::keyword`]).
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
    /// The backend that runs this method: the Engine for `BackwardEuler_i`, SUNDIALS for the rest.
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
    /// `dense` or `auto`: a dense N×N Jacobian.
    Dense,
    /// `band`: a banded Jacobian (bandwidths from `<LinearSolver BandUpper/BandLower>` or the
    /// pattern).
    Band,
    /// `sparse`: a Jacobian in the model's sparse (CSR) pattern; pairs with `SPGMR` only.
    Sparse,
    /// `none`: no Jacobian matrix; `SPGMR` runs matrix-free with difference-quotient J·v products.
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
    /// `auto`: on the Engine, the FhSim 3.1 manual's automatic selection from the sparsity
    /// pattern; on SUNDIALS, `SPGMR`.
    Auto,
    /// `dense` / `DENSE`: dense LU.
    Dense,
    /// `band` / `BAND`: banded LU (reordered by reverse Cuthill–McKee on the Engine).
    Band,
    /// `sparse`: the Engine's sparse LU with a fill-reducing `Ordering`.
    Sparse,
    /// `iterative`: the Engine's ILUT-preconditioned BiCGSTAB.
    Iterative,
    /// `iterative_gmres`: the Engine's ILUT-preconditioned restarted GMRES.
    IterativeGmres,
    /// `block_tridiagonal`: block Thomas on a detected block-tridiagonal structure.
    BlockTridiagonal,
    /// `near_tridiagonal`: block Thomas plus a low-rank Woodbury correction for the off-band
    /// blocks.
    NearTridiagonal,
    /// `component`: one direct solve per connected component of the SimObject coupling graph.
    Component,
    /// `SPGMR`: SUNDIALS' scaled, preconditioned GMRES (the SUNDIALS default; `iterative_gmres` on
    /// the Engine).
    Spgmr,
}

impl LinearSolverType {
    /// The keyword as written in `<LinearSolver Type="…">` (the Engine spelling for `Dense` and
    /// `Band`).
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
    /// `auto` (the default): with a stored Jacobian, I − γJ factorized exactly by the solver
    /// the automatic selection resolves (ILUT where it resolves the iterative solver); with
    /// `<Jacobian Type="none">`, the structural preconditioner the selection's rules pick, else
    /// Jacobi.
    Auto,
    /// `none`: unpreconditioned GMRES.
    None,
    /// `jacobi`: the diagonal of `I − γJ`.
    Jacobi,
    /// `block_tridiagonal`: the Engine's `block_tridiagonal` solver as preconditioner.
    BlockTridiagonal,
    /// `near_tridiagonal`: the Engine's `near_tridiagonal` solver as preconditioner.
    NearTridiagonal,
    /// `component`: the Engine's `component` solver as preconditioner.
    Component,
    /// `iterative`: with `<Jacobian Type="sparse">`, ILUT of `I − γJ` built from the sparse
    /// Jacobian (tuned by `FillFactor`/`DropTol`); with another storage the Jacobi diagonal, as
    /// the FhSim 3.1 manual says.
    Iterative,
    /// `iterative_gmres`: as `iterative`.
    IterativeGmres,
}

/// `<LinearSolver NonlinearSolver>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NonlinearSolverKind {
    /// `newton` (the default): Newton iteration with the configured linear solver.
    #[default]
    Newton,
    /// `fixed_point`: SUNDIALS' fixed-point (Anderson-accelerated) iteration; no linear solver.
    FixedPoint,
}

/// `<LinearSolver Ordering>` (sparse solver).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Ordering {
    /// In-house multilevel nested dissection (the default).
    #[default]
    NestedDissection,
    /// `colamd`: column approximate minimum degree.
    Colamd,
    /// `natural`: the state order as is (no reordering).
    Natural,
}

/// `<Jacobian Type=… Policy=…/>`, with defaults filled in when the element is absent.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianConfig {
    /// `Type` (default `dense`): the Jacobian's storage on the SUNDIALS backend.
    pub ty: JacobianType,
    /// `Policy` (default `auto`): analytical blocks or difference quotients (reset to `Auto` on the
    /// Engine).
    pub policy: JacobianPolicy,
    /// Position of `<Jacobian>` (or of `<Integrator>` when absent).
    pub span: Span,
}

/// `<LinearSolver …/>` after the backend rules: the resolved solver type and its tuning attributes.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearSolverConfig {
    /// `None`: the attribute is absent (Engine default `auto`, SUNDIALS default `SPGMR`).
    pub ty: Option<LinearSolverType>,
    /// Where the `Type` value starts (or the `<LinearSolver>`/`<Integrator>` tag when absent).
    pub ty_span: Span,
    /// `<LinearSolver BandUpper>`: the upper bandwidth given to the band solver.
    pub band_upper: Option<usize>,
    /// Defaults to `band_upper` when only that is given (done by the parser).
    pub band_lower: Option<usize>,
    /// `<LinearSolver MaxIter>`: the iteration limit of the Engine's iterative solvers.
    pub max_iter: Option<usize>,
    /// `<LinearSolver Tol>`: relative residual tolerance of the Engine's iterative solvers; on
    /// SPGMR CVODE's/ARKODE's `EpsLin`.
    pub tol: Option<f64>,
    /// `<LinearSolver Restart>`: the GMRES restart length (Engine `iterative_gmres`, default 30;
    /// SPGMR's Krylov dimension `maxl`, default 5).
    pub restart: Option<usize>,
    /// `<LinearSolver Preconditioner>`, resolved: `Some` exactly when the solver is `SPGMR`.
    pub preconditioner: Option<Preconditioner>,
    /// Where the `Preconditioner` value starts (or the element's tag when absent).
    pub preconditioner_span: Span,
    /// `<LinearSolver NonlinearSolver>` (default `newton`).
    pub nonlinear: NonlinearSolverKind,
    /// `<LinearSolver Ordering>`: the column ordering of the Engine's `sparse` solver.
    pub ordering: Option<Ordering>,
    /// ILUT fill factor (entries per row relative to A's) and drop tolerance.
    pub fill_factor: Option<f64>,
    /// `<LinearSolver DropTol>`: ILUT's drop tolerance τ, relative to each row's 2-norm.
    pub drop_tol: Option<f64>,
    /// Position of `<LinearSolver>` (or of `<Integrator>` when absent).
    pub span: Span,
}

/// `<StepControl …/>`: step-size settings; `None` leaves the backend's default.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct StepControl {
    /// `FixedStep`: a constant step size (required by `BackwardEuler_i`; ARKODE's
    /// `ARKodeSetFixedStep`).
    pub fixed_step: Option<f64>,
    /// `StepMin`: the smallest step allowed (`CVodeSetMinStep`/`ARKodeSetMinStep`; the Engine's
    /// halving limit).
    pub step_min: Option<f64>,
    /// `StepMax`: the largest step allowed (`CVodeSetMaxStep`/`ARKodeSetMaxStep`).
    pub step_max: Option<f64>,
    /// `Step0`: the initial step (`CVodeSetInitStep`/`ARKodeSetInitStep`).
    pub step0: Option<f64>,
    /// `MaxSteps`: steps allowed between two output times
    /// (`CVodeSetMaxNumSteps`/`ARKodeSetMaxNumSteps`).
    pub max_steps: Option<u64>,
    /// Position of `<StepControl>` (or of `<Integrator>` when absent).
    pub span: Span,
}

/// A per-state absolute tolerance `Obj.State="1e-14"`.
#[derive(Clone, Debug, PartialEq)]
pub struct AbsTolEntry {
    /// The state the tolerance applies to (`Obj.State`, the attribute name).
    pub state: PortRef,
    /// The absolute tolerance for each component of that state (> 0).
    pub value: f64,
}

/// `<Tolerances RelTol=… AbsTol=…>` with its `<AbsTol Obj.State=…/>` children.
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerances {
    /// `RelTol` (default 1e-6): the relative tolerance.
    pub rel_tol: f64,
    /// `AbsTol` (default 1e-8): the absolute tolerance of every state without its own entry.
    pub abs_tol: f64,
    /// `<AbsTol>` children: per-state absolute tolerances that override `abs_tol`.
    pub per_state: Vec<AbsTolEntry>,
    /// Position of `<Tolerances>` (or of `<Integrator>` when absent).
    pub span: Span,
}

impl Tolerances {
    /// `RelTol` when the input gives none (the FhSim 3.1 manual's default).
    pub const DEFAULT_REL_TOL: f64 = 1e-6;
    /// `AbsTol` when the input gives none (the FhSim 3.1 manual's default).
    pub const DEFAULT_ABS_TOL: f64 = 1e-8;
}

/// `<Newton MaxIters=… Tol=…/>`: the Engine's Newton iteration (SUNDIALS methods reject the
/// element).
#[derive(Clone, Debug, PartialEq)]
pub struct NewtonConfig {
    /// `MaxIters` (default 10): Newton iterations allowed per step before it counts as not
    /// converged.
    pub max_iters: usize,
    /// `Tol` (default 1e-10): converged when ‖δ‖∞ ≤ Tol·(1 + ‖x‖∞).
    pub tol: f64,
    /// Position of `<Newton>` (or of `<Integrator>` when absent).
    pub span: Span,
}

/// The value of a `<SundialsExtra>` key.
#[derive(Clone, Debug, PartialEq)]
pub enum ExtraValue {
    /// An integer, range-checked for the key.
    Int(i64),
    /// A real number (> 0 for every key that takes one).
    Real(f64),
    /// `ARKodeSetTableNum`'s Butcher table name(s), as written: the simulation layer resolves
    /// them against the built-in tables.
    Tables(String),
    /// A keyword (`ARKodeSetAdaptController="PID"`), as written.
    Keyword(String),
}

/// One `Key="value"` attribute of `<SundialsExtra>`: a CVODE/ARKODE Set-function and its argument.
#[derive(Clone, Debug, PartialEq)]
pub struct SundialsExtraEntry {
    /// The Set-function name, e.g. `CVodeSetMaxOrd`.
    pub key: String,
    /// The validated value.
    pub value: ExtraValue,
    /// The value as written.
    pub written: String,
    /// Position of the attribute (its name).
    pub span: Span,
    /// Position of the value.
    pub value_span: Span,
}

/// `ARKodeSetTableNum`: the Butcher table(s) of a Runge–Kutta method, as written — one table
/// by name (with or without the `ARKODE_` prefix) or by ARKODE's numeric id, and for ARK a
/// pair name or `"DIRKNAME,ERKNAME"`.
#[derive(Clone, Debug, PartialEq)]
pub struct RkTables {
    /// The value as written.
    pub written: String,
    /// Position of the key.
    pub span: Span,
    /// Position of the value.
    pub value_span: Span,
}

/// `<Diagnostics>`: optional run-time checks of the Jacobian and the sparsity pattern.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Diagnostics {
    /// `<Triggers Once="true"/>`: run the diagnostics at the first Jacobian evaluation only.
    pub once: bool,
    /// `<Settings><JacobianVerify Tol=…/></Settings>`.
    pub jacobian_verify: Option<JacobianVerifyConfig>,
    /// `<Settings><SparsityLog/></Settings>`: print the assembled sparsity summary.
    pub sparsity_log: bool,
    /// Position of `<Diagnostics>` (or of `<Integrator>` when absent).
    pub span: Span,
}

/// `<JacobianVerify Tol=…/>`: compare the analytical Jacobian with difference quotients.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianVerifyConfig {
    /// `Tol` (default 1e-6): entries whose relative error exceeds it are reported as warnings.
    pub tol: f64,
    /// Position of the `<JacobianVerify>` tag.
    pub span: Span,
}

/// `<Integrator Defaults>`: whose defaults a Runge–Kutta method or BDF starts from (keys in
/// `<SundialsExtra>` then override single values). BDF's differ in one place: with `fhsim`,
/// a model whose objects have lightly damped oscillatory modes (the line networks) caps the
/// order at 2 unless `CVodeSetMaxOrd` says otherwise; the SUNDIALS defaults are CVODE's.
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

/// `<Integrator Method=…>` and everything under it, validated against the method's backend.
#[derive(Clone, Debug, PartialEq)]
pub struct IntegratorConfig {
    /// `Method`: the time-integration method.
    pub method: Method,
    /// Where the `Method` value starts.
    pub method_span: Span,
    /// `Defaults` (DIRK, ARK, ERK only).
    pub rk_defaults: RkDefaults,
    /// `<Integrator Pow>`: the `pow` of the step-size controllers — `portable` (the default:
    /// the same bits on every platform and in the browser) or `platform` (the system's, which
    /// SUNDIALS calls: a CVODE or ARKODE run on the same platform is reproduced step for step).
    pub pow: crate::math::Pow,
    /// `<Jacobian>` (defaults when absent).
    pub jacobian: JacobianConfig,
    /// `<LinearSolver>`, resolved for the backend (defaults when absent).
    pub linear_solver: LinearSolverConfig,
    /// `<StepControl>` (all `None` when absent).
    pub step_control: StepControl,
    /// `<Tolerances>` (defaults when absent).
    pub tolerances: Tolerances,
    /// `<Newton>` (defaults when absent; used by the Engine only).
    pub newton: NewtonConfig,
    /// `CVodeSetMaxOrd`: BDF's maximum order (1–5), when given.
    pub max_order: Option<usize>,
    /// Where `CVodeSetMaxOrd` is written (the `<Integrator` tag when it is not).
    pub max_order_span: Span,
    /// `ARKodeSetTableNum`: the Butcher table(s), when given.
    pub rk_tables: Option<RkTables>,
    /// The other `<SundialsExtra>` keys, in the order written (empty on the Engine).
    pub sundials_extra: Vec<SundialsExtraEntry>,
    /// `<Diagnostics>` (all off when absent).
    pub diagnostics: Diagnostics,
    /// Position of the `<Integrator` tag.
    pub span: Span,
}

impl IntegratorConfig {
    /// The `<SundialsExtra>` entry for Set-function `key` (e.g. `CVodeSetMaxOrd`), if given.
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
    /// `States="all"`, or no `States` attribute: every state.
    All,
    /// `States="M1.Pos, M2"`: a state group, or every state of an object.
    List(Vec<PortRef>),
}

/// `<Observer Type>`: the output format.
#[derive(Clone, Debug, PartialEq)]
pub enum ObserverKind {
    /// `Type="Csv"`: a CSV file named by `File`, relative to the output directory.
    Csv {
        /// `File`: the CSV file's name, joined to the output directory.
        file: String,
    },
}

/// One `<Observer Type=… File=… TOutput=… States=…/>` of `<OBSERVERS>`.
#[derive(Clone, Debug, PartialEq)]
pub struct ObserverConfig {
    /// `Type` and `File`: what is written, and where.
    pub kind: ObserverKind,
    /// `TOutput`: the output times, sorted and inside `[TStart, TEnd]`; `None` when absent (then
    /// 101 equally spaced times from `TStart` to `TEnd`).
    pub times: Option<Vec<f64>>,
    /// `States`: the states written (all when absent, none when absent and `Outputs` is given).
    pub states: StateSelection,
    /// `Outputs`: the object outputs written after the states (`Line1.ForceB`), each as its
    /// components `Line1.ForceB[0]`, ….
    pub outputs: Vec<PortRef>,
    /// `AtEvents="true"`: also a row at each event's time, before its actions, and one after
    /// them when they changed the state.
    pub at_events: bool,
    /// Position of the `<Observer` tag.
    pub span: Span,
}

/// One `<Event Name When Action>` of `<EVENTS>`, as written.
#[derive(Clone, Debug, PartialEq)]
pub struct EventConfig {
    /// `Name`, trimmed.
    pub name: String,
    /// Where the name's value starts.
    pub name_span: Span,
    /// `When`: comparisons of expressions, joined by `and`.
    pub when: Attr,
    /// `Action`: actions separated by `;`.
    pub action: Attr,
    /// Position of the `<Event` tag.
    pub span: Span,
}

/// The whole input file.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// `<OBJECTS>`: the `<Lib>` elements, in input order.
    pub objects: Vec<ObjectConfig>,
    /// `<INTERCONNECTIONS>`: one entry per `Dst.Input` attribute, in input order.
    pub connections: Vec<ConnectionConfig>,
    /// `<INITIALIZATION>`: one entry per `Obj.State` attribute, in input order.
    pub initial_conditions: Vec<InitialConditionConfig>,
    /// `<SIMULATION><Timing>`: the simulated interval.
    pub timing: Timing,
    /// `<SIMULATION><Integrator>`: the method and its solver settings.
    pub integrator: IntegratorConfig,
    /// `<OBSERVERS>`: the `<Observer>` elements, in input order.
    pub observers: Vec<ObserverConfig>,
    /// `<EVENTS>`: the `<Event>` elements, in input order.
    pub events: Vec<EventConfig>,
    /// Non-fatal remarks found while reading, sorted by position.
    pub warnings: Vec<Warning>,
    /// The text of the data files the objects refer to (empty after parsing text; see
    /// [`super::load_data_files`]).
    pub data_files: super::DataFiles,
}
