//! Events: functions of time and state whose zeros the run loop locates by root finding
//! (CVODE's `CVodeRootInit`), each with the actions taken there: stop the run, log it, set
//! states or changeable parameters, part a line's end (a line's `BreakingLoad` is such an
//! event). An action that changes a state or a parameter re-initialises the integrator at the event
//! (`CVodeReInit`), so the step sequence up to the first event that acts is the one of a
//! run without events.
//!
//! An event is either a closure (embedders) or compiled from an input file's `<EVENTS>`
//! ([`super::event_config`]): comparisons of expressions over states and outputs, several
//! joined by `and`, each comparison one root function.

use super::event_config::ModelExprs;
use crate::integrate::roots::{Direction, RootError, RootFunctions};
use crate::model::Model;
use crate::objects::BreakingLoad;
use crate::observe::StateView;

/// An event function: g(t, states), whose zero crossing is the event.
pub type EventFunction = Box<dyn FnMut(f64, &StateView<'_>) -> f64 + Send>;

/// A state reset: called with the event's time and the states just before it, changes
/// them in place.
pub type StateReset = Box<dyn FnMut(f64, &mut [f64]) + Send>;

/// When an event occurs.
pub enum Condition {
    /// A zero of `function` crossed in `direction`.
    Function {
        /// The crossings that count (`CVodeSetRootDirection`).
        direction: Direction,
        /// g(t, states).
        function: EventFunction,
    },
    /// The magnitude of an object's output port rising through `limit` (a line's
    /// `BreakingLoad`: `|ForceA| − load`).
    PortNorm {
        /// The object and its output port.
        port: (usize, usize),
        /// The limit the magnitude crosses.
        limit: f64,
        /// Scratch for the port's values.
        values: Vec<f64>,
    },
    /// `When="a > b and c < d"`: each comparison a root function (a − b rising, c − d
    /// falling); the event occurs when one of them crosses and the others hold.
    Compiled {
        /// Both sides of every comparison, in order.
        exprs: Box<ModelExprs>,
        /// Rising for `>`, falling for `<`.
        directions: Vec<Direction>,
        /// Scratch for both sides' values.
        values: Vec<f64>,
    },
}

impl Condition {
    /// The root functions, with their directions.
    fn directions(&self) -> Vec<Direction> {
        match self {
            Condition::Function { direction, .. } => vec![*direction],
            Condition::PortNorm { .. } => vec![Direction::Rising],
            Condition::Compiled { directions, .. } => directions.clone(),
        }
    }

    /// The root functions' values at (t, y) into the start of `g`; how many were written.
    fn eval(&mut self, model: &mut Model, t: f64, y: &[f64], g: &mut [f64]) -> usize {
        match self {
            Condition::Function { function, .. } => {
                g[0] = function(t, &StateView::new(model.state_names(), y));
                1
            }
            Condition::PortNorm { port, limit, values } => {
                model.output_values(t, y, std::slice::from_ref(port), values);
                g[0] = values.iter().map(|v| v * v).sum::<f64>().sqrt() - *limit;
                1
            }
            Condition::Compiled { exprs, values, directions } => {
                exprs.eval(model, t, y, values);
                for (gk, pair) in g[..directions.len()].iter_mut().zip(values.chunks_exact(2)) {
                    *gk = pair[0] - pair[1];
                }
                directions.len()
            }
        }
    }
}

/// What happens at an event.
pub enum EventAction {
    /// The run ends there, successfully.
    Stop,
    /// The event is recorded (every event is; this action does nothing else).
    Log,
    /// The states are changed by a closure; the integrator re-initialises.
    Reset(StateReset),
    /// `set Obj.State[i] = expr`: one state set to an expression of the values just before
    /// the event.
    Set {
        /// The state's global index.
        state: usize,
        /// The expression.
        exprs: Box<ModelExprs>,
        /// The target as written.
        target: String,
    },
    /// `set Obj.Param = expr`: a parameter the object declares changeable
    /// ([`crate::objects::SimObject::changeable_params`]) set to a value computed from the
    /// values just before the event.
    SetParam {
        /// The object's name.
        object: String,
        /// The parameter's name in the input file.
        param: String,
        /// The new value.
        value: ParamValue,
    },
    /// `release Obj.End`: the end parts ([`crate::objects::SimObject::release`]).
    Release {
        /// The object's name.
        object: String,
        /// The end's name (`A`, `B`, an `<End>`'s).
        end: String,
    },
}

/// How a changed parameter's new value is computed.
pub enum ParamValue {
    /// An expression of an input file's `Action`.
    Compiled(Box<ModelExprs>),
    /// A closure of the time and the states just before the event.
    Function(EventFunction),
}

impl EventAction {
    /// The action's keyword in the statistics.
    pub fn keyword(&self) -> String {
        match self {
            EventAction::Stop => "stop".into(),
            EventAction::Log => "log".into(),
            EventAction::Reset(_) => "reset".into(),
            EventAction::Set { target, .. } => format!("set {target}"),
            EventAction::SetParam { object, param, .. } => format!("set {object}.{param}"),
            EventAction::Release { object, end } => format!("release {object}.{end}"),
        }
    }
}

impl EventAction {
    /// Whether the object, end or parameter the action names exists and can part or
    /// change: the reason when not.
    pub(crate) fn check_target(&self, model: &Model) -> Result<(), String> {
        let (object, what) = match self {
            EventAction::SetParam { object, param, .. } => (object, param),
            EventAction::Release { object, end } => (object, end),
            _ => return Ok(()),
        };
        let Some(k) = model.object_index(object) else {
            let names: Vec<&str> = model.objects().iter().map(|o| o.name()).collect();
            return Err(format!("there is no object '{object}'{}", crate::config::diag::did_you_mean(object, &names)));
        };
        let obj = &model.objects()[k];
        match self {
            EventAction::Release { .. } if !obj.releasable_ends().contains(what) => {
                let ends = obj.releasable_ends();
                Err(format!(
                    "end '{what}' of '{object}' ({}) cannot part{}",
                    obj.type_name(),
                    if ends.is_empty() { String::new() } else { format!(" (ends that can: {})", ends.join(", ")) }
                ))
            }
            EventAction::SetParam { .. } if !obj.changeable_params().contains(&what.as_str()) => {
                let names = obj.changeable_params();
                Err(format!(
                    "parameter '{what}' of '{object}' ({}) cannot change during a run{}",
                    obj.type_name(),
                    if names.is_empty() {
                        String::new()
                    } else {
                        format!(" (parameters that can: {})", names.join(", "))
                    }
                ))
            }
            _ => Ok(()),
        }
    }
}

impl std::fmt::Debug for EventAction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.keyword())
    }
}

/// An event for [`crate::simulation::Simulation::add_event`]: a name, when it occurs and the
/// actions.
pub struct Event {
    /// The name the statistics give.
    pub name: String,
    /// When it occurs.
    pub condition: Condition,
    /// Taken in order at each occurrence.
    pub actions: Vec<EventAction>,
}

impl std::fmt::Debug for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Event").field("name", &self.name).field("actions", &self.actions).finish()
    }
}

impl Event {
    /// An event at the zeros of `function` crossed in `direction`, with no action yet (it
    /// is logged).
    pub fn new(
        name: impl Into<String>,
        direction: Direction,
        function: impl FnMut(f64, &StateView<'_>) -> f64 + Send + 'static,
    ) -> Self {
        let condition = Condition::Function { direction, function: Box::new(function) };
        Event { name: name.into(), condition, actions: Vec::new() }
    }

    /// The run stops at the event.
    pub fn stop(mut self) -> Self {
        self.actions.push(EventAction::Stop);
        self
    }

    /// The event is logged (what every event does; for a readable action list).
    pub fn log(mut self) -> Self {
        self.actions.push(EventAction::Log);
        self
    }

    /// The states are reset by `reset` at the event.
    pub fn reset(mut self, reset: impl FnMut(f64, &mut [f64]) + Send + 'static) -> Self {
        self.actions.push(EventAction::Reset(Box::new(reset)));
        self
    }

    /// The end `end` of object `object` parts at the event (`release Obj.End`).
    pub fn release(mut self, object: impl Into<String>, end: impl Into<String>) -> Self {
        self.actions.push(EventAction::Release { object: object.into(), end: end.into() });
        self
    }

    /// The changeable parameter `param` of `object` is set at the event to `value`, a
    /// function of the time and the states just before.
    pub fn set_param(
        mut self,
        object: impl Into<String>,
        param: impl Into<String>,
        value: impl FnMut(f64, &StateView<'_>) -> f64 + Send + 'static,
    ) -> Self {
        let value = ParamValue::Function(Box::new(value));
        self.actions.push(EventAction::SetParam { object: object.into(), param: param.into(), value });
        self
    }

    /// The event when the force on end `b.end` of object `object` first exceeds its breaking
    /// load: the end parts there.
    pub(crate) fn breaking(model: &Model, object: usize, b: &BreakingLoad) -> Self {
        let obj = &model.objects()[object];
        let name = format!("{}.{} breaks", obj.name(), b.end);
        let width = obj.outputs()[b.port].width;
        let condition = Condition::PortNorm { port: (object, b.port), limit: b.load, values: vec![0.0; width] };
        let release = EventAction::Release { object: obj.name().to_string(), end: b.end.clone() };
        Event { name, condition, actions: vec![release] }
    }

    /// Whether the objects, ends and parameters the actions name exist and can part or
    /// change: the reason when one does not, with the event's name (the typed API's check;
    /// an input file's actions are checked where they are written).
    pub(crate) fn check_targets(&self, model: &Model) -> Result<(), String> {
        for action in &self.actions {
            action.check_target(model).map_err(|m| format!("event '{}': {m}", self.name))?;
        }
        Ok(())
    }

    /// How many root functions the event has.
    pub(crate) fn n_roots(&self) -> usize {
        match &self.condition {
            Condition::Function { .. } | Condition::PortNorm { .. } => 1,
            Condition::Compiled { directions, .. } => directions.len(),
        }
    }

    /// Whether the event occurs at a root of its function `k` with all the functions'
    /// values `g` there: the others of an `and` must hold.
    pub(crate) fn occurs(&self, k: usize, g: &[f64]) -> bool {
        match &self.condition {
            Condition::Function { .. } | Condition::PortNorm { .. } => true,
            Condition::Compiled { directions, .. } => directions.iter().zip(g).enumerate().all(|(j, (d, v))| {
                j == k
                    || match d {
                        Direction::Rising => *v > 0.0,
                        Direction::Falling => *v < 0.0,
                        Direction::Either => true,
                    }
            }),
        }
    }

    /// Apply the actions at `t` to the states `x` (the values just before the event):
    /// whether the run stops and whether a state or a parameter changed, or the reason an
    /// action was refused.
    pub(crate) fn act(&mut self, model: &mut Model, t: f64, x: &mut [f64]) -> Result<(bool, bool), String> {
        let (mut stop, mut changed) = (false, false);
        // Every `set` reads the values just before the event.
        let before = x.to_vec();
        for action in &mut self.actions {
            match action {
                EventAction::SetParam { object, param, value } => {
                    let v = match value {
                        ParamValue::Compiled(exprs) => {
                            let mut v = [0.0];
                            exprs.eval(model, t, &before, &mut v);
                            v[0]
                        }
                        ParamValue::Function(f) => f(t, &StateView::new(model.state_names(), &before)),
                    };
                    let k = model.object_index(object).ok_or_else(|| format!("there is no object '{object}'"))?;
                    model.set_param(k, param, v).map_err(|e| format!("set {object}.{param} = {v}: {e}"))?;
                    changed = true;
                }
                EventAction::Release { object, end } => {
                    let k = model.object_index(object).ok_or_else(|| format!("there is no object '{object}'"))?;
                    // An end that has parted already stays so (nothing changes).
                    changed |= model.release_end(k, end, t, x);
                }
                EventAction::Stop => stop = true,
                EventAction::Log => {}
                EventAction::Reset(f) => {
                    f(t, x);
                    changed = true;
                }
                EventAction::Set { state, exprs, .. } => {
                    let mut v = [0.0];
                    exprs.eval(model, t, &before, &mut v);
                    x[*state] = v[0];
                    changed = true;
                }
            }
        }
        Ok((stop, changed))
    }
}

/// The directions of every root function of `events`, flattened in event order.
pub(crate) fn directions(events: &[Event]) -> Vec<Direction> {
    events.iter().flat_map(|e| e.condition.directions()).collect()
}

/// An event that occurred, for the statistics.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EventRecord {
    /// The event's name.
    pub name: String,
    /// The located time.
    pub t: f64,
    /// +1 its function rose through zero, −1 it fell.
    pub sign: i32,
    /// The actions taken, by keyword.
    pub actions: Vec<String>,
    /// Every root function's value at the located time (all events', in order).
    pub values: Vec<f64>,
}

/// At most this many events within [`PILE_UP_SPAN`] (relative to max(1, |t|)): more is a
/// run in which events pile up without time advancing, ended with a failure naming the
/// event rather than a hang.
pub const MAX_EVENTS_IN_SPAN: usize = 100;
/// The span of [`MAX_EVENTS_IN_SPAN`], relative to max(1, |t|).
pub const PILE_UP_SPAN: f64 = 1e-9;

/// The events of a simulation, as the root search sees them.
pub(crate) struct Events<'a> {
    pub events: &'a mut [Event],
}

impl RootFunctions<Model> for Events<'_> {
    fn name(&self, i: usize) -> String {
        let mut k = i;
        for e in self.events.iter() {
            if k < e.n_roots() {
                return e.name.clone();
            }
            k -= e.n_roots();
        }
        format!("event function {i}")
    }

    fn eval(&mut self, sys: &mut Model, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), RootError> {
        let mut at = 0;
        for e in self.events.iter_mut() {
            at += e.condition.eval(sys, t, y, &mut g[at..]);
        }
        Ok(())
    }
}
