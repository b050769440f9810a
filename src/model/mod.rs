//! A model: SimObjects wired by connections, laid out into one state vector, with its
//! right-hand side and Jacobian.
//!
//! The model owns the objects and every buffer an evaluation needs, sized at assembly:
//! evaluating f or J allocates nothing.
//!
//! `assemble` builds a model (cold: wiring, state layout, gather plans, the Jacobian
//! plan); `eval` runs it (hot: ports, f, J); `select` resolves names for observers and
//! tolerances; `graph` and `export` look at its Jacobian from outside.

mod assemble;
pub mod blocks;
mod eval;
mod export;
pub mod fd;
mod graph;
mod initial_states;
pub mod jacobian;
mod select;
pub mod verify;
pub mod wiring;

use crate::config::{ConnectionConfig, InitialConditionConfig, JacobianPolicy, Span, Warning};
use crate::linalg::{CsrPattern, SystemStructure};
use crate::objects::SimObject;
use jacobian::JacobianPlan;

pub use initial_states::InitialStateCache;

/// Everything assembly needs besides the objects: the wiring and the initial conditions,
/// from the input file or from a [`crate::simulation::ModelBuilder`].
pub struct ModelSpec<'a> {
    /// `<Connection>` attributes, in input order.
    pub connections: &'a [ConnectionConfig],
    /// `<InitialCondition>` attributes, in input order.
    pub initial_conditions: &'a [InitialConditionConfig],
    /// Spans of the objects' `<Lib>` elements, in object order (0:0 for objects built in
    /// code).
    pub object_spans: Vec<Span>,
    /// Per object: `Treatment="explicit"` (its whole right-hand side is an IMEX method's
    /// explicit part).
    pub explicit: Vec<bool>,
    /// Where the Jacobian comes from.
    pub policy: JacobianPolicy,
    /// `TStart`: where objects read their inputs for their initial state
    /// ([`crate::objects::SimObject::initial_inputs`]).
    pub t_start: f64,
    /// Default initial states computed by earlier builds (the cases of an ensemble), reused
    /// where an object's key says they are the same; None computes every one.
    pub initial_states: Option<&'a InitialStateCache>,
}

/// An assembled model: the SimObjects, their wiring and state layout, the initial state, and the
/// Jacobian's pattern and evaluation plan; it is the [`OdeSystem`] the integrators advance.
pub struct Model {
    objects: Vec<Box<dyn SimObject>>,
    n: usize,
    state_offset: Vec<Option<usize>>,
    /// Per object: its states' range in the state vector (empty for a stateless object), so
    /// the evaluation loops need no call to ask an object its size.
    state_range: Vec<std::ops::Range<usize>>,
    /// Object indices of the stateful objects, in state order.
    stateful: Vec<usize>,
    /// Per object: input port offsets relative to the object's input slice.
    input_offsets: Vec<Vec<usize>>,
    input_base: Vec<usize>,
    input_buf: Vec<f64>,
    /// Every object's inputs as copies from the output buffer, object by object; constant
    /// inputs are written into `input_buf` once, at assembly.
    gather_ops: Vec<GatherOp>,
    /// Per object: its range of `gather_ops`.
    gather_range: Vec<std::ops::Range<usize>>,
    /// The gathers still due after the output ports are evaluated: those of every object
    /// not already gathered (before one of its feedthrough outputs) after all its sources.
    final_gather_ops: Vec<GatherOp>,
    /// Output ports to evaluate, in dependency order.
    port_steps: Vec<PortStep>,
    output_buf: Vec<f64>,
    /// Per object and input port: where its value comes from (the geometry's end points).
    input_sources: Vec<Vec<wiring::InputSource>>,
    plan: JacobianPlan,
    arena: Vec<f64>,
    fd: FdScratch,
    structure: SystemStructure,
    state_names: Vec<String>,
    x0: Vec<f64>,
    fd_rhs_evals: u64,
    fd_rhs_per_jac: u64,
    verify: Option<verify::VerifySettings>,
    blocks: Vec<blocks::JacobianBlock>,
    /// Per object: `Treatment="explicit"` (its whole right-hand side is the explicit part).
    explicit: Vec<bool>,
    /// Remarks made at assembly (an initial point far from its connection).
    warnings: Vec<Warning>,
}

/// Output ports as (object, port), with the column names of their components.
pub type OutputSelection = (Vec<(usize, usize)>, Vec<String>);

/// Which part of the right-hand side an evaluation computes (an IMEX split; the other
/// methods use the sum).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Full,
    Implicit,
    Explicit,
}

/// One step of gathering inputs, planned at assembly so that an evaluation is a loop over
/// a flat list: `input_buf[dst..dst + width]` = (or +=) `output_buf[src..src + width]`.
#[derive(Clone, Copy, Debug)]
struct GatherOp {
    dst: usize,
    src: usize,
    width: usize,
    kind: GatherKind,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum GatherKind {
    /// The first (usually only) source of an input.
    Copy,
    /// A further source of a summed input.
    Add,
    /// An input summed from no source.
    Zero,
}

/// An output port to evaluate: its object, port, place in the output buffer, width,
/// whether it reads the object's inputs, and whether they are gathered first (a
/// feedthrough port whose object's inputs were not gathered yet in this evaluation, or
/// some of whose sources changed since).
#[derive(Clone, Copy, Debug)]
struct PortStep {
    object: usize,
    port: usize,
    offset: usize,
    width: usize,
    feedthrough: bool,
    gather: bool,
}

/// Work vectors for differences over one object block, sized at assembly for the largest
/// block argument and function.
pub(crate) struct FdScratch {
    vp: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
    f2: Vec<f64>,
    u: Vec<f64>,
    x: Vec<f64>,
}

/// The Jacobian's difference-quotient count and what each object changed in itself.
impl crate::checkpoint::Persist for Model {
    fn save(&self) -> crate::checkpoint::Value {
        use crate::checkpoint::Value;
        let objects = self.objects.iter().map(|o| o.save_run_state()).collect();
        Value::Record(vec![("fd_rhs_evals".into(), self.fd_rhs_evals.save()), ("objects".into(), Value::List(objects))])
    }

    fn load(&mut self, v: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        use crate::checkpoint::{persist::Fields, PersistError, Value};
        let mut f = Fields::of(v, &["fd_rhs_evals", "objects"])?;
        f.load_into(&mut self.fd_rhs_evals)?;
        let (_, objects) = f.next_value();
        let Value::List(saved) = objects else {
            return Err(PersistError::new("expected the objects").within("objects"));
        };
        if saved.len() != self.objects.len() {
            return Err(PersistError::new(format!(
                "{} objects where this model has {}",
                saved.len(),
                self.objects.len()
            ))
            .within("objects"));
        }
        for (o, v) in self.objects.iter_mut().zip(saved) {
            let name = o.name().to_string();
            o.load_run_state(v).map_err(|e| e.within(&name).within("objects"))?;
        }
        Ok(())
    }
}

impl Model {
    /// The size N of the state vector.
    pub fn n_states(&self) -> usize {
        self.n
    }
    /// The SimObjects, in input order.
    pub fn objects(&self) -> &[Box<dyn SimObject>] {
        &self.objects
    }
    /// Where input port `port` of object `object` takes its value from: the sum of output
    /// ports (object, port), or a constant.
    pub fn input_source(&self, object: usize, port: usize) -> &wiring::InputSource {
        &self.input_sources[object][port]
    }

    /// The range of object `object`'s states in the state vector (empty when it has none).
    pub fn object_states(&self, object: usize) -> std::ops::Range<usize> {
        self.state_range[object].clone()
    }

    /// `Obj.State` or `Obj.State[i]` for every state, in state order.
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }
    /// The initial state: `<InitialCondition>` values, else each object's defaults.
    pub fn initial_state(&self) -> &[f64] {
        &self.x0
    }
    /// Whether an object has lightly damped oscillatory modes
    /// ([`SimObject::lightly_damped_modes`]).
    pub fn has_lightly_damped_modes(&self) -> bool {
        self.objects.iter().any(|o| o.lightly_damped_modes())
    }
    /// Remarks made at assembly, at the objects they concern.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }
    /// J's pattern and the stateful objects' ranges and couplings, as the linear solvers analyse
    /// them.
    pub fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    /// J as object blocks and link blocks (views into the CSR values).
    pub fn jacobian_blocks(&self) -> &[blocks::JacobianBlock] {
        &self.blocks
    }

    /// J's structurally non-zero entries (the solver pattern adds the diagonal).
    pub fn exact_pattern(&self) -> &CsrPattern {
        &self.plan.exact_pattern
    }
    /// True when every derivative block is analytical, so J needs no difference quotients (never
    /// under `<Jacobian Policy="fd">`).
    pub fn jacobian_is_fully_analytical(&self) -> bool {
        self.plan.blocks.iter().all(|b| b.analytical)
    }
}
