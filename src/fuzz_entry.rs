//! The entry points the fuzz targets (`fuzz/`) and the regression replay
//! (`tests/fuzz_regressions.rs`) share: each takes arbitrary bytes, runs one input path,
//! and panics only when an invariant breaks — a rejection without a location, or a
//! location outside the input. Anything else (an error for bad input) is the expected
//! outcome.

use crate::config::{self, InputError, Span};
use crate::integrate::StopFlag;
use crate::simulation::Simulation;
use std::sync::atomic::Ordering;

/// Inputs longer than this are not tried (the fuzzer's length limit, stated).
pub const MAX_INPUT: usize = 1 << 16;

fn text(data: &[u8]) -> Option<String> {
    (data.len() <= MAX_INPUT).then(|| String::from_utf8_lossy(data).into_owned())
}

fn lines(text: &str) -> u32 {
    text.split('\n').count() as u32
}

/// Every error has a position inside the text (line ≥ 1, not past the last line).
fn check_located(text: &str, errors: &[InputError]) {
    assert!(!errors.is_empty(), "a rejection without an error");
    let n = lines(text);
    for e in errors {
        assert!(e.span.line >= 1 && e.span.line <= n + 1, "error outside the input ({}): {}", e.span, e.message);
    }
}

/// Parse and validate a whole input file.
pub fn xml(data: &[u8]) {
    let Some(text) = text(data) else { return };
    if let Err(errors) = config::parse_str(&text) {
        check_located(&text, &errors);
    }
}

/// A `TOutput`-style time list.
pub fn time_list(data: &[u8]) {
    let Some(text) = text(data) else { return };
    // 10⁴ times at most (not the input files' 10⁷): the same code, every run fast.
    if let Err(e) = config::parse_time_list_with_limit(&text, Span { line: 1, col: 1 }, 10_000) {
        assert!(e.span.line >= 1, "an unlocated time-list error: {}", e.message);
    }
}

/// An `Equations` expression with two states and a parameter, built and evaluated (rate
/// and Jacobian) at one point.
pub fn expression(data: &[u8]) {
    let Some(expr) = text(data) else { return };
    let attr = expr.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;");
    let input = format!(
        r#"<Contents><OBJECTS><Lib LibName="base" SimObject="Equations" Name="e"><Parameter Name="k" Value="2"/><State Name="x" Initial="0.5" Rate="{attr}"/><State Name="y" Initial="-1" Rate="x"/></Lib></OBJECTS><SIMULATION><Timing TStart="0" TEnd="1"/><Integrator Method="BDF"/></SIMULATION></Contents>"#
    );
    build_and_step(&input, 0);
}

/// A whole input: parse, build, and take a few steps (each call to `advance` stops after
/// one step through the stop flag, so no input can make it run long).
pub fn run(data: &[u8]) {
    let Some(text) = text(data) else { return };
    build_and_step(&text, 3);
}

fn build_and_step(text: &str, steps: usize) {
    let cfg = match config::parse_str(text) {
        Ok(c) => c,
        Err(errors) => return check_located(text, &errors),
    };
    // Sizes a fuzzer can write cheaply but a run cannot afford are left out.
    if cfg.objects.len() > 64 {
        return;
    }
    let mut sim = match Simulation::new(&cfg) {
        Ok(s) => s,
        Err(errors) => return check_located(text, &errors.errors),
    };
    if sim.model().n_states() > 4096 {
        return;
    }
    let stop = StopFlag::default();
    stop.store(true, Ordering::Relaxed);
    sim.set_stop_flag(stop);
    let (t0, t1) = (sim.t_start(), sim.t_end());
    for k in 0..steps {
        let t = t0 + (t1 - t0) * (k + 1) as f64 / steps as f64;
        if sim.advance_to(t).is_err() {
            break;
        }
    }
}

/// A `fhsim compare` sweep file: parsed, then (when it is small) planned against a
/// two-state model, which builds every point's configuration. Errors point inside the sweep
/// file (or at it as a whole, line 0), or inside the model for a setting the model holds.
pub fn sweep(data: &[u8]) {
    use crate::compare::{CompareError, Model, Plan, Sweep};
    let Some(text) = text(data) else { return };
    let n = lines(&text);
    let sweep = match Sweep::parse(&text) {
        Ok(s) => s,
        Err(e) => {
            assert!(e.span.line <= n + 1, "sweep error outside the input ({}): {}", e.span, e.message);
            assert!(e.span.line == 0 || e.span.col >= 1, "column 0 on line {}: {}", e.span.line, e.message);
            return;
        }
    };
    let points: usize = sweep.setups.iter().map(|s| sweep.points(s).len().max(1)).sum();
    if points > 64 {
        return;
    }
    const MODEL: &str = r#"<Contents><OBJECTS><Lib LibName="base" SimObject="Equations" Name="d"><State Name="y" Initial="1" Rate="-y"/></Lib></OBJECTS><SIMULATION><Timing TStart="0" TEnd="1"/><Integrator Method="BDF"><SundialsExtra CVodeSetMaxNumSteps="1000"/></Integrator></SIMULATION></Contents>"#;
    let model = Model::parse(MODEL).expect("the fuzz model is valid");
    match Plan::new(&model, &sweep) {
        Ok(_) | Err(CompareError::Sweep(_)) => {}
        Err(CompareError::Setup { errors, .. }) => {
            assert!(!errors.is_empty(), "a rejected setup without an error");
            for e in errors.iter() {
                assert!(e.span.line <= lines(MODEL), "setup error outside the model ({}): {}", e.span, e.message);
            }
        }
        Err(e) => panic!("planning cannot fail this way: {e}"),
    }
}
