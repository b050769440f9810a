//! SimObjects: the building blocks of a model.
//!
//! A SimObject has named states (each with a width), input ports and output ports. A
//! stateful object has an ODE `dx/dt = f(t, x, u)`; a stateless one only maps inputs to
//! outputs. Each may supply analytical derivatives — ∂f/∂x, ∂f/∂u per input port, ∂y/∂x and
//! ∂y/∂u per output port — together with their sparsity; where one is missing the model
//! fills it by finite differences over that object's block alone.
//!
//! Objects know nothing about solvers, files or other objects: the model wires them.

pub mod ad;
pub mod cable;
pub mod cable_network;
pub mod catenary;
pub mod environment;
pub mod equations;
mod line_network;
mod link;
pub mod mass;
pub mod net_cage;
pub mod net_panel;
pub mod params;
pub mod registry;
pub mod rigid_body;
pub mod sea;
pub mod spring;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod wave_probe;

use crate::linalg::CsrPattern;
pub use registry::Registry;

/// A named state group or port and its width.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortSpec {
    /// The name (`Pos`, `Force`, …).
    pub name: String,
    /// The number of scalar values.
    pub width: usize,
}

impl PortSpec {
    /// A group or port `name` of `width` values.
    pub fn new(name: impl Into<String>, width: usize) -> Self {
        PortSpec { name: name.into(), width }
    }
}

/// An object's name and its state groups and ports, fixed when it is built. Objects hold one
/// and hand it out through [`SimObject::signature`]; the accessors read it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Signature {
    /// The instance name (`Name="M1"`).
    pub name: String,
    /// The state groups, laid out consecutively in this order.
    pub states: Vec<PortSpec>,
    /// The input ports, in port order.
    pub inputs: Vec<PortSpec>,
    /// The output ports, in port order.
    pub outputs: Vec<PortSpec>,
}

/// An object's input values, concatenated in input-port order.
#[derive(Clone, Copy, Debug)]
pub struct Inputs<'a> {
    values: &'a [f64],
    offsets: &'a [usize],
}

impl<'a> Inputs<'a> {
    /// `offsets` has one entry per port plus the end: port i is `values[offsets[i]..offsets[i+1]]`.
    pub fn new(values: &'a [f64], offsets: &'a [usize]) -> Self {
        debug_assert_eq!(*offsets.last().unwrap_or(&0), values.len());
        Inputs { values, offsets }
    }
    /// The inputs of an object without input ports.
    pub fn none() -> Inputs<'static> {
        Inputs { values: &[], offsets: &[0] }
    }
    /// The values of input port `i`.
    #[inline]
    pub fn port(&self, i: usize) -> &'a [f64] {
        &self.values[self.offsets[i]..self.offsets[i + 1]]
    }
    /// All input values, concatenated.
    pub fn all(&self) -> &'a [f64] {
        self.values
    }
}

/// Everything an object's functions are evaluated at.
#[derive(Clone, Copy, Debug)]
pub struct Eval<'a> {
    /// The time t.
    pub t: f64,
    /// The object's own states (empty for a stateless object).
    pub x: &'a [f64],
    /// The object's input values u.
    pub u: Inputs<'a>,
}

/// Which analytical derivatives an object supplies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Analytical {
    /// ∂f/∂x ([`SimObject::jac_x`]).
    pub jac_x: bool,
    /// ∂f/∂u for every input port ([`SimObject::jac_u`]).
    pub jac_u: bool,
    /// ∂y/∂x for every output port ([`SimObject::out_jac_x`]).
    pub out_jac_x: bool,
    /// ∂y/∂u for every (output, input) pair ([`SimObject::out_jac_u`]).
    pub out_jac_u: bool,
}

impl Analytical {
    /// Every derivative analytical.
    pub const ALL: Analytical = Analytical { jac_x: true, jac_u: true, out_jac_x: true, out_jac_u: true };
    /// No analytical derivative: all are filled by finite differences.
    pub const NONE: Analytical = Analytical { jac_x: false, jac_u: false, out_jac_x: false, out_jac_u: false };
}

/// A parameter value an object rejects: [`SimObject::check`] returns these. The XML path
/// reports each at the attribute `param` (the parameter's XML name); a model built in code
/// reports it with the object's name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamError {
    /// The parameter's name in the input file (`Mass`, `Stiffness`).
    pub param: &'static str,
    /// The whole message, e.g. `parameter 'Mass' must be > 0, got -1`.
    pub message: String,
}

impl ParamError {
    /// A message about `param`.
    pub fn new(param: &'static str, message: impl Into<String>) -> Self {
        ParamError { param, message: message.into() }
    }
    /// Adds an error unless `v > 0`.
    pub fn positive(errors: &mut Vec<ParamError>, param: &'static str, v: f64) {
        if !(v > 0.0 && v.is_finite()) {
            errors.push(ParamError::new(param, format!("parameter '{param}' must be > 0, got {v}")));
        }
    }
    /// Adds an error unless `v ≥ 0`.
    pub fn non_negative(errors: &mut Vec<ParamError>, param: &'static str, v: f64) {
        if !(v >= 0.0 && v.is_finite()) {
            errors.push(ParamError::new(param, format!("parameter '{param}' must be ≥ 0, got {v}")));
        }
    }
    /// Adds an error unless every value is finite.
    pub fn finite(errors: &mut Vec<ParamError>, param: &'static str, values: impl IntoIterator<Item = f64>) {
        if let Some(v) = values.into_iter().find(|v| !v.is_finite()) {
            errors.push(ParamError::new(param, format!("parameter '{param}': {v} is not a finite number")));
        }
    }
}

/// An end of an object that parts when the force on it first exceeds a load (a line's
/// `BreakingLoad`): the simulation watches `|output port| − load` by root finding and
/// releases the end at its zero.
#[derive(Clone, Debug, PartialEq)]
pub struct BreakingLoad {
    /// The end's name, as `release Obj.End` writes it.
    pub end: String,
    /// The output port of the force on the end (its magnitude is the tension there).
    pub port: usize,
    /// The load, N.
    pub load: f64,
}

/// A block of the model: states, ports, ODE, outputs and (optionally) their derivatives.
///
/// The contract, which the model and every integrator rely on:
/// - The [`Signature`] (state groups, input and output ports, their widths) is fixed when
///   the object is built; the model lays the states out in that order and wires the ports
///   by name. [`SimObject::check`] reports invalid parameters before anything is evaluated.
/// - [`SimObject::ode`] and [`SimObject::output`] are pure functions of `(t, x, u)`: the
///   same inputs give the same bits, with no state kept between calls (integrators evaluate
///   at trial points they then reject), and they do not allocate (they run inside every
///   Newton iteration). A non-finite rate is caught by the model, which names the object
///   and the state, and fails the step recoverably.
/// - An output that does not depend on the inputs (the default for a stateful object,
///   [`SimObject::output_feedthrough`]) is what breaks a loop such as body → spring → body;
///   a loop through feed-through outputs only is an algebraic loop, reported at assembly.
/// - Pattern methods return the structurally non-zero entries of each derivative (`None`:
///   unknown, treated as dense); the pattern must not change between calls. Value methods
///   write one value per pattern entry, in CSR order, and are called only when
///   [`SimObject::analytical`] says they exist; where one is missing the model fills that
///   block by finite differences over this object alone. `<JacobianVerify/>` compares every
///   analytical block with central differences.
/// - `Send`: a simulation moves to another thread whole.
///
/// `examples/custom_object.rs` implements one (a damped pendulum), registers it for input
/// files with a [`Registry`] and uses it from a [`crate::simulation::ModelBuilder`].
pub trait SimObject: Send {
    /// The name, state groups and ports.
    fn signature(&self) -> &Signature;

    /// The instance name (`Name="M1"`).
    fn name(&self) -> &str {
        &self.signature().name
    }
    /// The type (`SimObject="Body/Mass"`).
    fn type_name(&self) -> &'static str;

    /// The parameter values this object rejects (none by default). Called once when the
    /// model is built, by the XML path and the typed builder alike: the one place a
    /// parameter's valid range is written.
    fn check(&self) -> Vec<ParamError> {
        Vec::new()
    }

    /// Named state groups, laid out consecutively in this order.
    fn states(&self) -> &[PortSpec] {
        &self.signature().states
    }
    /// Input ports, in port order.
    fn inputs(&self) -> &[PortSpec] {
        &self.signature().inputs
    }
    /// Output ports, in port order.
    fn outputs(&self) -> &[PortSpec] {
        &self.signature().outputs
    }

    /// The number of states: the widths of the state groups summed.
    fn n_states(&self) -> usize {
        self.states().iter().map(|s| s.width).sum()
    }

    /// Write the default initial value of state group `group` into `x0` (that group's
    /// slice). Returns false when the object has no default for it, so that an
    /// `<InitialCondition>` is required (the model reports its absence).
    fn default_initial_state(&self, group: usize, x0: &mut [f64]) -> bool {
        let _ = group;
        x0.fill(0.0);
        true
    }

    /// What the object looks like, in its own terms (its states, its input ports, fixed
    /// values): [`crate::Simulation::geometry`] resolves it into recorded columns for every
    /// front end to draw. None (the default) for an object without a shape.
    fn shape(&self) -> Option<crate::geometry::ObjectShape> {
        None
    }

    /// A text that determines [`SimObject::default_initial_state`] of group `group`
    /// entirely, for an object whose defaults are costly to compute (a line's relaxed
    /// shape): builds that share a [`crate::model::InitialStateCache`] compute the state
    /// once for each key. Two objects of one type with the same key must give the same
    /// state, bit for bit. None (the default) computes the state at every build.
    fn initial_state_key(&self, group: usize) -> Option<String> {
        let _ = group;
        None
    }

    /// Read what the initial state depends on from the inputs at TStart (`e.u` holds the
    /// values the other objects' initial states give, `e.x` this object's defaults so far),
    /// before the model asks [`SimObject::default_initial_state`] again for every group no
    /// `<InitialCondition>` gives: a line's ends start where its connections put them.
    /// Returns the remarks for the user (e.g. a given point far from its connection), or
    /// None when the defaults do not depend on the inputs (the default).
    fn initial_inputs(&mut self, e: &Eval<'_>) -> Option<Vec<String>> {
        let _ = e;
        None
    }

    /// Whether the entry (`row`, `col`) of ∂f/∂x (state components by name, `Nodes[7]`)
    /// carries a term the object's analytical Jacobian leaves out on purpose (the waves'
    /// gradient in a node's position): `<JacobianVerify/>` reports such entries apart, as
    /// what the omission costs, not as errors. None by default.
    fn jacobian_leaves_out(&self, row: &str, col: &str) -> bool {
        let _ = (row, col);
        false
    }

    /// Whether the object has lightly damped oscillatory modes with eigenvalues near the
    /// imaginary axis (a lumped-mass line's axial modes), where BDF of order 3 to 5 is not
    /// stable: BDF's defaults then cap the order at 2 ([`crate::config::RkDefaults`]).
    fn lightly_damped_modes(&self) -> bool {
        false
    }

    /// `dxdt ← f(t, x, u)`.
    fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]);

    /// `y ←` output port `port` at (t, x, u).
    fn output(&self, port: usize, e: &Eval<'_>, y: &mut [f64]);

    /// Whether output `port` depends on the inputs (direct feed-through). Outputs of
    /// stateful objects usually depend on the states only, which is what breaks the loops
    /// `body → spring → body`.
    fn output_feedthrough(&self, port: usize) -> bool {
        let _ = port;
        self.n_states() == 0
    }

    /// Which derivative value methods (`jac_x`, `jac_u`, …) are implemented (none by default).
    fn analytical(&self) -> Analytical {
        Analytical::NONE
    }

    /// Pattern of ∂f/∂x (n × n).
    fn jac_x_pattern(&self) -> Option<CsrPattern> {
        None
    }
    /// ∂f/∂x at `e`, one value per entry of [`SimObject::jac_x_pattern`].
    fn jac_x(&self, e: &Eval<'_>, values: &mut [f64]) {
        let _ = (e, values);
    }

    /// Pattern of ∂f/∂u_input (n × width(input)).
    fn jac_u_pattern(&self, input: usize) -> Option<CsrPattern> {
        let _ = input;
        None
    }
    /// ∂f/∂u_input at `e`, one value per entry of [`SimObject::jac_u_pattern`].
    fn jac_u(&self, input: usize, e: &Eval<'_>, values: &mut [f64]) {
        let _ = (input, e, values);
    }

    /// Pattern of ∂y_output/∂x (width(output) × n).
    fn out_jac_x_pattern(&self, output: usize) -> Option<CsrPattern> {
        let _ = output;
        None
    }
    /// ∂y_output/∂x at `e`, one value per entry of [`SimObject::out_jac_x_pattern`].
    fn out_jac_x(&self, output: usize, e: &Eval<'_>, values: &mut [f64]) {
        let _ = (output, e, values);
    }

    /// Pattern of ∂y_output/∂u_input (width(output) × width(input)).
    fn out_jac_u_pattern(&self, output: usize, input: usize) -> Option<CsrPattern> {
        let _ = (output, input);
        None
    }
    /// ∂y_output/∂u_input at `e`, one value per entry of [`SimObject::out_jac_u_pattern`].
    fn out_jac_u(&self, output: usize, input: usize, e: &Eval<'_>, values: &mut [f64]) {
        let _ = (output, input, e, values);
    }

    /// True when the object marks part of its right-hand side explicit (`Equations`'
    /// `ExplicitRate`): an IMEX method then integrates `ode = ode_implicit + ode_explicit`
    /// in two parts; every other method uses `ode`, the sum.
    fn has_explicit_part(&self) -> bool {
        false
    }

    /// The explicit part of `ode` (zero unless [`SimObject::has_explicit_part`]).
    fn ode_explicit(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
        let _ = e;
        dxdt.fill(0.0);
    }

    /// The ends that can part (`release Obj.End` in an event, or a breaking load), by name.
    /// Each has a state group of its own, dormant (zero rates) until the end parts. None by
    /// default.
    fn releasable_ends(&self) -> Vec<String> {
        Vec::new()
    }

    /// Make end `end` releasable, before the model is assembled (an event's `release` names
    /// it): the signature may gain the end's state group. The reason when it cannot part.
    fn allow_release(&mut self, end: &str) -> Result<(), String> {
        Err(format!("'{}' ({}) has no end that can part (no '{end}')", self.name(), self.type_name()))
    }

    /// The ends that part at a load; the simulation adds an event for each.
    fn breaking_loads(&self) -> Vec<BreakingLoad> {
        Vec::new()
    }

    /// Part end `end` (one of [`SimObject::releasable_ends`]) between steps: from now on it
    /// exerts no force on what it was connected to, and its node moves freely. `e` holds the
    /// values just before; the freed node's initial states are written into this object's
    /// states `x`. False when the end had parted already. The integrator re-initialises.
    fn release(&mut self, end: &str, e: &Eval<'_>, x: &mut [f64]) -> bool {
        let _ = (end, e, x);
        false
    }

    /// What changed inside the object during the run and is not in its states (ends that
    /// parted, parameters an event set), for checkpoints. Nothing by default.
    fn save_run_state(&self) -> crate::checkpoint::Value {
        crate::checkpoint::Value::empty()
    }

    /// Take what [`SimObject::save_run_state`] saved from the same object.
    fn load_run_state(&mut self, saved: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        crate::checkpoint::persist::Fields::of(saved, &[]).map(|_| ())
    }

    /// The parameters that may change during a run (`set Obj.Param = expr` in an event),
    /// by their names in the input file. None by default.
    fn changeable_params(&self) -> &'static [&'static str] {
        &[]
    }

    /// Set changeable parameter `name` to `value` between steps (the integrator then
    /// re-initialises). A value [`SimObject::check`] would reject, or one that would change
    /// a derivative's pattern, is refused with the reason.
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), String> {
        let _ = value;
        Err(format!("parameter '{name}' of '{}' ({}) cannot change during a run", self.name(), self.type_name()))
    }

    /// The implicit part of `ode` (all of it unless [`SimObject::has_explicit_part`]).
    fn ode_implicit(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
        self.ode(e, dxdt)
    }

    /// ∂(implicit part)/∂x in the pattern of [`SimObject::jac_x_pattern`].
    fn jac_x_implicit(&self, e: &Eval<'_>, values: &mut [f64]) {
        self.jac_x(e, values)
    }

    /// ∂(implicit part)/∂u_input in the pattern of [`SimObject::jac_u_pattern`].
    fn jac_u_implicit(&self, input: usize, e: &Eval<'_>, values: &mut [f64]) {
        self.jac_u(input, e, values)
    }
}
