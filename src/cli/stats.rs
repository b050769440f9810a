//! The `--stats` JSON: the same keys for every method (zero or null where they do not apply).

use fhsim::integrate::{FailReason, IntegrationError, IntegratorStats};
use fhsim::simulation::{RunInfo, RunOutcome};
use serde_json::{json, Value};
use std::time::Duration;

pub struct Outcome {
    /// `ok`, `failed` or `interrupted`.
    pub status: &'static str,
    pub t_final: f64,
    pub final_state: Option<Vec<f64>>,
    pub final_outputs: Option<Vec<(String, f64)>>,
    pub stats: IntegratorStats,
    pub failure: Option<String>,
    pub events: Vec<fhsim::simulation::EventRecord>,
    pub stopped_by: Option<String>,
}

impl Outcome {
    pub fn from_run(r: &RunOutcome) -> Self {
        Outcome {
            status: "ok",
            t_final: r.t_final,
            final_state: Some(r.final_state.clone()),
            final_outputs: Some(r.final_outputs.clone()),
            stats: r.stats,
            failure: None,
            events: r.events.clone(),
            stopped_by: r.stopped_by.clone(),
        }
    }
    pub fn from_failure(e: &IntegrationError) -> Self {
        let status = if e.reason == FailReason::Interrupted { "interrupted" } else { "failed" };
        Outcome {
            status,
            t_final: e.t,
            final_state: None,
            final_outputs: None,
            stats: *e.stats,
            failure: Some(e.reason.to_string()),
            events: Vec::new(),
            stopped_by: None,
        }
    }
}

pub fn summary_line(s: &IntegratorStats) -> String {
    format!(
        "steps {}  rhs {}  jac {}  lin setups {}  newton iters {}  conv fails {}  err test fails {}",
        s.steps, s.rhs_evals, s.jac_evals, s.lin_setups, s.newton_iters, s.newton_conv_fails, s.err_test_fails
    )
}

pub fn to_json(info: &RunInfo, out: &Outcome, setup: Duration, wall: Duration, checkpoints: Value) -> String {
    let s = &out.stats;
    let v: Value = json!({
        "method": info.method,
        "backend": info.backend,
        "jacobian_type": info.jacobian_type,
        "linear_solver": info.linear_solver,
        "auto_rule": info.auto_rule,
        "auto_reason": info.auto_reason,
        "preconditioner": info.preconditioner,
        "n_states": info.n_states,
        "jacobian_nnz": info.jacobian_nnz,
        "bandwidth_upper": info.bandwidth_upper,
        "bandwidth_lower": info.bandwidth_lower,
        "n_components": info.n_components,
        "steps": s.steps,
        "rhs_evals": s.rhs_evals,
        "rhs_evals_jac": s.rhs_evals_jac,
        "jac_evals": s.jac_evals,
        "lin_setups": s.lin_setups,
        "newton_iters": s.newton_iters,
        "newton_conv_fails": s.newton_conv_fails,
        "err_test_fails": s.err_test_fails,
        "lin_iters": s.lin_iters,
        "lin_conv_fails": s.lin_conv_fails,
        "prec_solves": s.prec_solves,
        "jtimes_evals": s.jtimes_evals,
        "last_order": s.last_order,
        "last_step": s.last_step,
        "step_attempts": s.step_attempts,
        "rhs_evals_explicit": s.rhs_evals_explicit,
        "rhs_evals_implicit": s.rhs_evals_implicit,
        "root_evals": s.root_evals,
        "stability_order_reductions": s.stability_order_reductions,
        "butcher_table": info.butcher_table,
        "status": out.status,
        "t_final": out.t_final,
        "failure": out.failure,
        "state_names": info.state_names,
        "final_state": out.final_state,
        "final_outputs": out.final_outputs.as_ref().map(|o| {
            o.iter().map(|(k, v)| (k.clone(), Value::from(*v))).collect::<serde_json::Map<String, Value>>()
        }),
        "setup_s": setup.as_secs_f64(),
        "wall_s": wall.as_secs_f64(),
        "warnings": info.warnings,
    });
    // Added after the macro, which recurses once per key.
    let mut v = v;
    v["events"] = serde_json::to_value(&out.events).expect("JSON of plain values");
    v["stopped_by"] = Value::from(out.stopped_by.clone());
    v["checkpoints"] = checkpoints;
    serde_json::to_string_pretty(&v).expect("JSON of plain values")
}
