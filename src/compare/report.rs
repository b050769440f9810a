//! A comparison as text: one record per point (the JSON `runs` entry, the JSONL line and the
//! CSV row are the same record), the JSON document, and the Markdown table. Strings only:
//! the caller writes them where it wants.

use super::{Comparison, Metric, PointResult};
use serde_json::{json, Map, Value};

/// The record of one point: the keys of the JSON `runs` entries and the CSV columns, in
/// order.
pub fn run_record(metric: Metric, p: &PointResult) -> Map<String, Value> {
    let s = &p.stats;
    let a = p.accuracy.as_ref();
    let v = json!({
        "setup": p.setup,
        "rtol": p.rtol,
        "atol": p.atol,
        "dt": p.dt,
        "status": p.status.keyword(),
        "failure": p.failure,
        "t_reached": p.t_reached,
        "steps": s.steps,
        "step_attempts": s.step_attempts,
        "rhs_evals": s.rhs_evals,
        "jac_evals": s.jac_evals,
        "lin_setups": s.lin_setups,
        "newton_iters": s.newton_iters,
        "newton_conv_fails": s.newton_conv_fails,
        "err_test_fails": s.err_test_fails,
        "lin_iters": s.lin_iters,
        "error": p.error.filter(|e| e.is_finite()),
        "metric": metric.keyword(),
        "final_error": a.map(|a| a.final_error),
        "l2": a.map(|a| a.l2),
        "linf": a.map(|a| a.linf),
        "scd": a.and_then(|a| a.scd),
        "scd_note": a.and_then(|a| a.scd_note.clone()),
        "mescd": a.and_then(|a| a.mescd),
        "time_min_s": p.time_min_s,
        "time_median_s": p.time_median_s,
        "time_max_s": p.time_max_s,
        "repeats": p.repeats,
    });
    let Value::Object(m) = v else { unreachable!("json! of an object") };
    m
}

/// One JSONL line (no newline) for a finished point.
pub fn jsonl_line(metric: Metric, p: &PointResult) -> String {
    Value::Object(run_record(metric, p)).to_string()
}

/// The JSON document: `meta` (the library's part, extended by `extra_meta`) and `runs`.
pub fn json(c: &Comparison, extra_meta: Map<String, Value>) -> String {
    let mut meta = Map::new();
    meta.insert("fhsim_version".into(), Value::from(env!("CARGO_PKG_VERSION")));
    meta.extend(extra_meta);
    meta.insert("model_hash_fnv1a64".into(), Value::from(c.model_hash.clone()));
    meta.insert("reference".into(), c.reference.to_json());
    meta.insert("metric".into(), Value::from(c.metric.keyword()));
    meta.insert("repeats".into(), Value::from(c.repeats));
    meta.insert("max_seconds".into(), Value::from(c.max_seconds));
    meta.insert("columns".into(), Value::from(c.columns.clone()));
    meta.insert("output_times".into(), Value::from(c.n_times));
    meta.insert("warnings".into(), Value::from(c.warnings.clone()));
    let runs: Vec<Value> = c.points.iter().map(|p| Value::Object(run_record(c.metric, p))).collect();
    serde_json::to_string_pretty(&json!({ "meta": meta, "runs": runs })).expect("JSON of plain values")
}

/// The CSV: one row per point, the record's keys as the header.
pub fn csv(c: &Comparison) -> String {
    let mut out = String::new();
    for (i, p) in c.points.iter().enumerate() {
        let r = run_record(c.metric, p);
        if i == 0 {
            out.push_str(&r.keys().cloned().collect::<Vec<_>>().join(","));
            out.push('\n');
        }
        let cells: Vec<String> = r.values().map(csv_cell).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

fn csv_cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) if s.contains([',', '"', '\n']) => format!("\"{}\"", s.replace('"', "\"\"")),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The baseline's time at the same tolerances (or step) as `p`.
fn baseline_time(c: &Comparison, baseline: &str, p: &PointResult) -> Option<f64> {
    c.points
        .iter()
        .find(|b| b.setup == baseline && b.rtol == p.rtol && b.atol == p.atol && b.dt == p.dt)
        .filter(|b| b.status != super::Status::Failed)
        .map(|b| b.time_min_s)
}

/// The Markdown table; `baseline` (default: the first setup) is the setup the times are
/// relative to.
pub fn markdown(c: &Comparison, baseline: Option<&str>) -> String {
    let baseline = baseline.or(c.setups.first().map(String::as_str)).unwrap_or("");
    let fixed = c.points.iter().any(|p| p.dt.is_some());
    let mut out = String::new();
    let dt_head = if fixed { " dt |" } else { "" };
    out.push_str(&format!(
        "| setup | rtol | atol |{dt_head} status | steps | rhs | jac | error ({}) | mescd | min [ms] | median [ms] | relative to {} |\n",
        c.metric.keyword(),
        escape(baseline)
    ));
    let cols = 12 + usize::from(fixed);
    out.push_str(&format!("|{}\n", "---|".repeat(cols)));
    let num = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("–".to_string(), f);
    for p in &c.points {
        let status = match p.status {
            super::Status::Failed => format!("failed at t = {:.4e}", p.t_reached),
            s => s.keyword().to_string(),
        };
        // A failed point's time is the time to its failure: no ratio.
        let relative = match baseline_time(c, baseline, p) {
            Some(b) if b > 0.0 && p.status != super::Status::Failed => format!("{:.2}", p.time_min_s / b),
            _ => "–".into(),
        };
        let dt = if fixed { format!(" {} |", num(p.dt, &|v| format!("{v:e}"))) } else { String::new() };
        out.push_str(&format!(
            "| {} | {} | {} |{dt} {status} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {relative} |\n",
            escape(&p.setup),
            num(p.rtol, &|v| format!("{v:e}")),
            num(p.atol, &|v| format!("{v:e}")),
            p.stats.steps,
            p.stats.rhs_evals,
            p.stats.jac_evals,
            num(p.error.filter(|e| e.is_finite()), &|v| format!("{v:.3e}")),
            num(p.accuracy.as_ref().and_then(|a| a.mescd), &|v| format!("{v:.2}")),
            p.time_min_s * 1e3,
            p.time_median_s * 1e3,
        ));
    }
    out
}

fn escape(s: &str) -> String {
    s.replace('|', "\\|")
}
