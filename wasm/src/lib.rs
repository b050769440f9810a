//! fhsim for JavaScript (built with wasm-bindgen): `simulate(xml, options)` runs an FhSim XML
//! input to its end and returns the recorded outputs; `simulateStreaming(xml, options,
//! onOutput)` calls back at each output time instead. Errors are thrown as JavaScript
//! `Error`s carrying what the CLI prints, with the line and column of each input error.
//!
//! ```text
//! simulate(xml, { states?: string[], resume?: Uint8Array, until?: number })
//!   → { times: Float64Array, names: string[], states: Float64Array (row-major,
//!       times.length × names.length), stats: {...}, info: {...},
//!       events: [{ name, t, sign, actions, values }], stoppedBy: string | null,
//!       checkpoint?: Uint8Array, geometry?: {...}, surface?: Float64Array }
//! thrown: Error { message, kind: "input" | "options" | "checkpoint" | "solver" | "observer",
//!                 errors?: [{ line, col, message }], t?, stats?, partial? }
//! ```
//!
//! A run in parts: `until` ends the run there and returns its checkpoint (the bytes of
//! `fhsim run --checkpoint`'s file); `resume` continues from such a checkpoint, with the
//! output times after it. The parts together give the rows, state and statistics of the
//! run in one go, to the bit.
//!
//! `geometry` (without `options.states`) is the library's `Simulation::geometry`: every
//! object's shape, each coordinate of a position either a number k (the column of `names`:
//! entry k of a row of `states`) or `{ value }` (fixed), with the seabed's depth, the sea
//! surface's grid and the bounds at the start; `surface` holds the sea's elevation η (m,
//! positive up) on that grid at every output time (times × y × x, x fastest). The columns
//! the shapes read (a line's ends on a body's points) are recorded too, after the states.
//!
//! The output times are the input's `<Observer TOutput>` times (their union), or 101 evenly
//! spaced times when it has no observer; they never change the step sequence, so the
//! numbers are the native `fhsim run`'s.

use fhsim::checkpoint::Checkpoint;
use fhsim::config::InputError;
use fhsim::geometry::Geometry;
use fhsim::integrate::{FailReason, IntegratorStats};
use fhsim::observe::{ObserveError, Observer, Recorder, StateView};
use fhsim::simulation::{Error, RunError, Simulation};
use js_sys::{Array, Float64Array, Function, Object, Reflect, JSON};
use wasm_bindgen::prelude::*;

/// The version of the fhsim library inside.
#[wasm_bindgen]
pub fn version() -> String {
    env!("CARGO_PKG_VERSION").to_string()
}

fn set(obj: &Object, key: &str, value: &JsValue) {
    // Setting a property on a fresh plain object cannot fail.
    let _ = Reflect::set(obj, &JsValue::from_str(key), value);
}

/// A serde value as a plain JavaScript object (through JSON: only numbers, strings, arrays).
fn to_js<T: serde::Serialize + ?Sized>(value: &T) -> JsValue {
    let text = serde_json::to_string(value).unwrap_or_else(|_| "null".into());
    JSON::parse(&text).unwrap_or(JsValue::NULL)
}

fn stats_js(stats: &IntegratorStats, status: &str) -> JsValue {
    let obj = to_js(stats);
    if let Some(o) = obj.dyn_ref::<Object>() {
        set(o, "status", &JsValue::from_str(status));
    }
    obj
}

fn js_error(kind: &str, message: &str) -> Object {
    let e: Object = js_sys::Error::new(message).into();
    set(&e, "kind", &JsValue::from_str(kind));
    e
}

fn input_error(errors: &[InputError], message: &str) -> JsValue {
    let e = js_error("input", message);
    let list = Array::new();
    for err in errors {
        let item = Object::new();
        set(&item, "line", &JsValue::from(err.span.line));
        set(&item, "col", &JsValue::from(err.span.col));
        set(&item, "message", &JsValue::from_str(&err.message));
        list.push(&item);
    }
    set(&e, "errors", &list);
    e.into()
}

fn build(xml: &str) -> Result<Simulation, JsValue> {
    Simulation::from_xml_str(xml).map_err(|e| match e {
        Error::Input(errors) => input_error(&errors, &errors.to_string()),
        other => js_error("input", &other.to_string()).into(),
    })
}

/// `options.states`: the names of the states to keep (all when absent).
fn columns(sim: &Simulation, options: &JsValue) -> Result<Option<Vec<usize>>, JsValue> {
    if options.is_undefined() || options.is_null() {
        return Ok(None);
    }
    let states = Reflect::get(options, &JsValue::from_str("states")).unwrap_or(JsValue::UNDEFINED);
    if states.is_undefined() || states.is_null() {
        return Ok(None);
    }
    let Some(list) = states.dyn_ref::<Array>() else {
        return Err(js_error("options", "options.states must be an array of state names").into());
    };
    let view = sim.state();
    let mut cols = Vec::new();
    for name in list.iter() {
        let name = name.as_string().unwrap_or_default();
        match view.index(&name) {
            Some(i) => cols.push(i),
            None => {
                let msg = format!("options.states: no state '{name}'; the states are {}", view.names().join(", "));
                return Err(js_error("options", &msg).into());
            }
        }
    }
    Ok(Some(cols))
}

/// The geometry and, with waves, the sea surface's elevation at each recorded time
/// (`surface`: times × y × x, x fastest), onto `out`.
fn geometry_js(out: &Object, geometry: &Geometry, times: &[f64], sim: &Simulation) {
    set(out, "geometry", &to_js(geometry));
    if let Some(grid) = &geometry.surface {
        let eta: Vec<f64> = times.iter().flat_map(|&t| sim.sea_surface(t, grid)).collect();
        set(out, "surface", &Float64Array::from(eta.as_slice()).into());
    }
}

fn result_js(rec: &Recorder, stats: &IntegratorStats, status: &str, sim: &Simulation) -> Object {
    let out = Object::new();
    set(&out, "times", &Float64Array::from(rec.times()).into());
    let names: Array = rec.names().iter().map(|n| JsValue::from_str(n)).collect();
    set(&out, "names", &names);
    set(&out, "states", &Float64Array::from(rec.states()).into());
    set(&out, "stats", &stats_js(stats, status));
    set(&out, "info", &to_js(sim.info()));
    set(&out, "events", &to_js(sim.events()));
    set(&out, "stoppedBy", &sim.stopped_by().map_or(JsValue::NULL, JsValue::from_str));
    out
}

/// A failed run as a thrown error: the time reached, the reason, the statistics so far and
/// (for `simulate`) the outputs recorded up to then as `partial`.
fn run_error(e: RunError, partial: Option<Object>) -> JsValue {
    match e {
        RunError::Integration(e) => {
            let interrupted = e.reason == FailReason::Interrupted;
            let msg = format!("{e}\nhint: {}", e.reason.hint());
            let err = js_error("solver", &msg);
            set(&err, "t", &JsValue::from(e.t));
            set(&err, "stats", &stats_js(&e.stats, if interrupted { "interrupted" } else { "failed" }));
            if let Some(p) = partial {
                set(&err, "partial", &p);
            }
            err.into()
        }
        RunError::Observer(e) => js_error("observer", &e.to_string()).into(),
        other => js_error("solver", &other.to_string()).into(),
    }
}

/// An option of `options`, when given.
fn option(options: &JsValue, key: &str) -> Option<JsValue> {
    if options.is_undefined() || options.is_null() {
        return None;
    }
    Reflect::get(options, &JsValue::from_str(key)).ok().filter(|v| !v.is_undefined() && !v.is_null())
}

/// `options.resume`: the simulation restored from the checkpoint's bytes.
fn resume(sim: &mut Simulation, options: &JsValue) -> Result<(), JsValue> {
    let Some(bytes) = option(options, "resume") else { return Ok(()) };
    let Some(bytes) = bytes.dyn_ref::<js_sys::Uint8Array>() else {
        return Err(js_error("options", "options.resume must be a Uint8Array (a checkpoint)").into());
    };
    let checkpoint = Checkpoint::from_bytes(&bytes.to_vec())
        .map_err(|e| JsValue::from(js_error("checkpoint", &format!("cannot resume from this checkpoint: {e}"))))?;
    sim.restore(&checkpoint)
        .map_err(|e| js_error("checkpoint", &format!("cannot resume from this checkpoint: {e}")).into())
}

/// `options.until`: where this part of the run ends (`TEnd` when absent).
fn until(sim: &Simulation, options: &JsValue) -> Result<Option<f64>, JsValue> {
    let Some(t) = option(options, "until") else { return Ok(None) };
    match t.as_f64() {
        Some(t) if t.is_finite() && t >= sim.t() && t <= sim.t_end() => Ok(Some(t)),
        _ => {
            Err(js_error("options", &format!("options.until must be a time in [{}, {}]", sim.t(), sim.t_end())).into())
        }
    }
}

/// Run `xml` to its end and return the outputs (see the crate documentation).
#[wasm_bindgen]
pub fn simulate(xml: &str, options: JsValue) -> Result<JsValue, JsValue> {
    let mut sim = build(xml)?;
    let columns = columns(&sim, &options)?;
    // The geometry indexes the whole view: given only when every column is recorded.
    let geometry = columns.is_none().then(|| sim.geometry());
    let mut rec = match columns {
        Some(c) => Recorder::with_columns(c),
        None => Recorder::new(),
    };
    resume(&mut sim, &options)?;
    let until = until(&sim, &options)?;
    let result = match until {
        Some(t) => sim.run_to(&mut rec, t),
        None => sim.run(&mut rec),
    };
    match result {
        Ok(out) => {
            let obj = result_js(&rec, &out.stats, "ok", &sim);
            if let Some(g) = &geometry {
                geometry_js(&obj, g, rec.times(), &sim);
            }
            if until.is_some() {
                let bytes = sim.checkpoint().to_bytes();
                set(&obj, "checkpoint", &js_sys::Uint8Array::from(bytes.as_slice()).into());
            }
            Ok(obj.into())
        }
        Err(e) => {
            let partial = result_js(&rec, &sim.stats(), "failed", &sim);
            Err(run_error(e, Some(partial)))
        }
    }
}

/// Calls a JavaScript function `(t, values)` at each output time.
struct Callback<'a> {
    f: &'a Function,
    columns: Option<Vec<usize>>,
    buf: Vec<f64>,
    /// The view's column names (the states, then the observed outputs).
    names: Vec<String>,
    times: Vec<f64>,
}

impl Observer for Callback<'_> {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        self.names = names.to_vec();
        Ok(())
    }
    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        let x = view.values();
        self.buf.clear();
        match &self.columns {
            Some(c) => self.buf.extend(c.iter().map(|&i| x[i])),
            None => self.buf.extend_from_slice(x),
        }
        self.times.push(t);
        let values = Float64Array::from(self.buf.as_slice());
        self.f.call2(&JsValue::NULL, &JsValue::from(t), &values).map(|_| ()).map_err(|e| ObserveError {
            name: "onOutput".into(),
            source: std::io::Error::other(e.as_string().unwrap_or_else(|| format!("{e:?}"))),
        })
    }
}

/// Run `xml` to its end, calling `onOutput(t, values)` at each output time; returns
/// `{ names, stats, info }`.
#[wasm_bindgen(js_name = simulateStreaming)]
pub fn simulate_streaming(xml: &str, options: JsValue, on_output: &Function) -> Result<JsValue, JsValue> {
    let mut sim = build(xml)?;
    let columns = columns(&sim, &options)?;
    let geometry = columns.is_none().then(|| sim.geometry());
    let mut cb = Callback { f: on_output, columns, buf: Vec::new(), names: Vec::new(), times: Vec::new() };
    let out = sim.run(&mut cb).map_err(|e| run_error(e, None))?;
    let names: Array = match &cb.columns {
        Some(c) => c.iter().map(|&i| JsValue::from_str(&cb.names[i])).collect(),
        None => cb.names.iter().map(|n| JsValue::from_str(n)).collect(),
    };
    let result = Object::new();
    if let Some(g) = &geometry {
        geometry_js(&result, g, &cb.times, &sim);
    }
    set(&result, "names", &names);
    set(&result, "stats", &stats_js(&out.stats, "ok"));
    set(&result, "info", &to_js(sim.info()));
    Ok(result.into())
}
