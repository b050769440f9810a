//! SimObjects: the building blocks of a model.
//!
//! A SimObject has named states (each with a width), input ports and output ports. A
//! stateful object has an ODE `dx/dt = f(t, x, u)`; a stateless one only maps inputs to
//! outputs. Each may supply analytical derivatives — ∂f/∂x, ∂f/∂u per input port, ∂y/∂x and
//! ∂y/∂u per output port — together with their sparsity; where one is missing the model
//! fills it by finite differences over that object's block alone.
//!
//! Objects know nothing about solvers, files or other objects: the model wires them.

pub mod cable;
pub mod equations;
mod link;
mod lumped;
pub mod mass;
pub mod net_panel;
pub mod params;
pub mod spring;
pub mod testing;

use crate::linalg::CsrPattern;

/// A named state group or port and its width.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortSpec {
    pub name: String,
    pub width: usize,
}

impl PortSpec {
    pub fn new(name: impl Into<String>, width: usize) -> Self {
        PortSpec { name: name.into(), width }
    }
}

/// An object's name and its state groups and ports, fixed when it is built. Objects hold one
/// and hand it out through [`SimObject::signature`]; the accessors read it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Signature {
    pub name: String,
    pub states: Vec<PortSpec>,
    pub inputs: Vec<PortSpec>,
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
    pub fn none() -> Inputs<'static> {
        Inputs { values: &[], offsets: &[0] }
    }
    #[inline]
    pub fn port(&self, i: usize) -> &'a [f64] {
        &self.values[self.offsets[i]..self.offsets[i + 1]]
    }
    pub fn all(&self) -> &'a [f64] {
        self.values
    }
}

/// Everything an object's functions are evaluated at.
#[derive(Clone, Copy, Debug)]
pub struct Eval<'a> {
    pub t: f64,
    /// The object's own states (empty for a stateless object).
    pub x: &'a [f64],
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
    pub const ALL: Analytical = Analytical { jac_x: true, jac_u: true, out_jac_x: true, out_jac_u: true };
    pub const NONE: Analytical = Analytical { jac_x: false, jac_u: false, out_jac_x: false, out_jac_u: false };
}

/// A block of the model: states, ports, ODE, outputs and (optionally) their derivatives.
///
/// Pattern methods return the structurally non-zero entries of each derivative (`None`:
/// unknown, treated as dense). Value methods write one value per pattern entry, in CSR
/// order, and are called only when [`SimObject::analytical`] says they exist.
pub trait SimObject: Send {
    /// The name, state groups and ports.
    fn signature(&self) -> &Signature;

    /// The instance name (`Name="M1"`).
    fn name(&self) -> &str {
        &self.signature().name
    }
    /// The type (`SimObject="Body/Mass"`).
    fn type_name(&self) -> &'static str;

    /// Named state groups, laid out consecutively in this order.
    fn states(&self) -> &[PortSpec] {
        &self.signature().states
    }
    fn inputs(&self) -> &[PortSpec] {
        &self.signature().inputs
    }
    fn outputs(&self) -> &[PortSpec] {
        &self.signature().outputs
    }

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

    /// `dxdt ← f(t, x, u)`.
    fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]);

    /// `y ← output port `port` at (t, x, u)`.
    fn output(&self, port: usize, e: &Eval<'_>, y: &mut [f64]);

    /// Whether output `port` depends on the inputs (direct feed-through). Outputs of
    /// stateful objects usually depend on the states only, which is what breaks the loops
    /// `body → spring → body`.
    fn output_feedthrough(&self, port: usize) -> bool {
        let _ = port;
        self.n_states() == 0
    }

    fn analytical(&self) -> Analytical {
        Analytical::NONE
    }

    /// Pattern of ∂f/∂x (n × n).
    fn jac_x_pattern(&self) -> Option<CsrPattern> {
        None
    }
    fn jac_x(&self, e: &Eval<'_>, values: &mut [f64]) {
        let _ = (e, values);
    }

    /// Pattern of ∂f/∂u_input (n × width(input)).
    fn jac_u_pattern(&self, input: usize) -> Option<CsrPattern> {
        let _ = input;
        None
    }
    fn jac_u(&self, input: usize, e: &Eval<'_>, values: &mut [f64]) {
        let _ = (input, e, values);
    }

    /// Pattern of ∂y_output/∂x (width(output) × n).
    fn out_jac_x_pattern(&self, output: usize) -> Option<CsrPattern> {
        let _ = output;
        None
    }
    fn out_jac_x(&self, output: usize, e: &Eval<'_>, values: &mut [f64]) {
        let _ = (output, e, values);
    }

    /// Pattern of ∂y_output/∂u_input (width(output) × width(input)).
    fn out_jac_u_pattern(&self, output: usize, input: usize) -> Option<CsrPattern> {
        let _ = (output, input);
        None
    }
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

/// The object libraries this build has (`LibName="…"`): all built-in objects are in `base`.
pub const LIBRARIES: &[&str] = &["base"];

/// The SimObject types this build knows, as written in `SimObject="…"`.
pub const TYPES: &[&str] = &[
    mass::Mass::TYPE_NAME,
    spring::Spring::TYPE_NAME,
    cable::Cable::TYPE_NAME,
    net_panel::NetPanel::TYPE_NAME,
    "Equations",
];

/// Build an object from its `<Lib>` element.
pub fn build(cfg: &crate::config::ObjectConfig) -> Result<Box<dyn SimObject>, Vec<crate::config::InputError>> {
    fn boxed<T: SimObject + 'static>(o: T) -> Box<dyn SimObject> {
        Box::new(o)
    }
    if !LIBRARIES.contains(&cfg.lib_name.as_str()) {
        return Err(vec![crate::config::InputError::new(
            cfg.lib_name_span,
            format!("unknown LibName '{}'; valid: {}", cfg.lib_name, LIBRARIES.join(", ")),
        )]);
    }
    match cfg.sim_object.as_str() {
        mass::Mass::TYPE_NAME => mass::Mass::build(cfg).map(boxed),
        spring::Spring::TYPE_NAME => spring::Spring::build(cfg).map(boxed),
        cable::Cable::TYPE_NAME => cable::Cable::build(cfg).map(boxed),
        net_panel::NetPanel::TYPE_NAME => net_panel::NetPanel::build(cfg).map(boxed),
        "Equations" => equations::Equations::build(cfg).map(boxed),
        _ => Err(vec![crate::config::InputError::new(
            cfg.sim_object_span,
            format!("unknown SimObject '{}'; valid: {}", cfg.sim_object, TYPES.join(", ")),
        )]),
    }
}
