//! The cases file: parsed from JSON, checked key by key, every error located in the file.

use super::stats::Statistic;
use crate::config::Span;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use serde_json::{Map, Value};

/// Where a varied value goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// The parameter `param` of the object `object`, or of its child element along `path`
    /// (`Sea.Waves.Seed`: object `Sea`, path `["Waves"]`, parameter `Seed`).
    Object {
        /// The object's `Name`.
        object: String,
        /// Child elements down to the one that holds the parameter.
        path: Vec<String>,
        /// The attribute.
        param: String,
    },
    /// An attribute of `<Integrator>` or one of its children (`fhsim compare`'s keys:
    /// `method`, `linear_solver`, `preconditioner`, `jacobian`, `rtol`, `atol`, `dt`,
    /// `extra.KEY`, `step_control.KEY`).
    Integrator {
        /// `Integrator`, `LinearSolver`, `Jacobian`, `Tolerances`, `StepControl` or
        /// `SundialsExtra`.
        element: String,
        /// The attribute.
        attr: String,
    },
}

/// One value of a varied key, as written into the model's attribute.
#[derive(Clone, Debug, PartialEq)]
pub enum CaseValue {
    /// An integer.
    Int(i64),
    /// A number (written with the shortest text that reads back to it).
    Number(f64),
    /// A keyword.
    Text(String),
}

impl CaseValue {
    /// The attribute's text.
    pub fn attr_text(&self) -> String {
        match self {
            CaseValue::Int(k) => k.to_string(),
            CaseValue::Number(x) => crate::config::format_f64(*x),
            CaseValue::Text(s) => s.clone(),
        }
    }

    /// As JSON (for the rows).
    pub fn json(&self) -> Value {
        match self {
            CaseValue::Int(k) => Value::from(*k),
            CaseValue::Number(x) => Value::from(*x),
            CaseValue::Text(s) => Value::from(s.clone()),
        }
    }
}

/// One varied key with its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// The key as written (`Buoy.Mass`).
    pub key: String,
    /// Where it goes.
    pub target: Target,
    /// Its values, in order.
    pub values: Vec<CaseValue>,
    /// Where the key is in the cases file.
    pub span: Span,
}

/// How the varied keys' values combine into cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Combine {
    /// Every combination; the last key varies fastest.
    Grid,
    /// The k-th values of every key together (all keys have as many values).
    Zip,
}

/// A parsed, checked cases file.
#[derive(Clone, Debug, PartialEq)]
pub struct Cases {
    /// The varied keys, in the file's order.
    pub vary: Vec<Vary>,
    /// How they combine.
    pub combine: Combine,
    /// The outputs reduced (`Line.ForceB`), as `Obj.Port`.
    pub outputs: Vec<String>,
    /// The statistics of each output component (and of each 3-vector output's norm).
    pub statistics: Vec<Statistic>,
    /// Samples before this time are left out.
    pub after: f64,
}

/// An error in the cases file, at a line and column of it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{span}: {message}")]
pub struct CasesError {
    /// Where (line 0 when the position is not known).
    pub span: Span,
    /// What is wrong.
    pub message: String,
}

/// At most this many cases (a grid beyond it is refused before it is expanded).
pub const MAX_CASES: usize = 1_000_000;

/// The position of the first `"key"` at or after `from` in `text`.
fn locate(text: &str, key: &str, from: usize) -> (Span, usize) {
    let needle = format!("\"{key}\"");
    match text[from.min(text.len())..].find(&needle) {
        Some(k) => {
            let at = from + k;
            let before = &text[..at];
            let line = before.matches('\n').count() + 1;
            let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            (Span { line: line as u32, col: col as u32 }, at)
        }
        None => (Span::default(), from),
    }
}

const INTEGRATOR_KEYS: [(&str, &str, &str); 7] = [
    ("method", "Integrator", "Method"),
    ("linear_solver", "LinearSolver", "Type"),
    ("preconditioner", "LinearSolver", "Preconditioner"),
    ("jacobian", "Jacobian", "Type"),
    ("rtol", "Tolerances", "RelTol"),
    ("atol", "Tolerances", "AbsTol"),
    ("dt", "StepControl", "FixedStep"),
];

/// What `key` names: an integrator setting, or `Obj[.Child…].Param` of an object in
/// `objects`.
fn target(key: &str, objects: &[String]) -> Result<Target, String> {
    if let Some((_, element, attr)) = INTEGRATOR_KEYS.iter().find(|(k, _, _)| *k == key) {
        return Ok(Target::Integrator { element: element.to_string(), attr: attr.to_string() });
    }
    for (prefix, element) in [("extra.", "SundialsExtra"), ("step_control.", "StepControl")] {
        if let Some(attr) = key.strip_prefix(prefix).filter(|a| !a.is_empty()) {
            return Ok(Target::Integrator { element: element.into(), attr: attr.into() });
        }
    }
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() < 2 || parts.iter().any(|p| p.trim().is_empty()) {
        let settings: Vec<&str> = INTEGRATOR_KEYS.iter().map(|(k, _, _)| *k).collect();
        return Err(format!(
            "\"{key}\" is neither Obj.Param (an object's parameter) nor an integrator setting ({}, extra.KEY, step_control.KEY)",
            settings.join(", ")
        ));
    }
    if !objects.iter().any(|o| o == parts[0]) {
        return Err(format!(
            "\"{key}\": the model has no object '{}'; its objects are {}",
            parts[0],
            objects.join(", ")
        ));
    }
    let path = parts[1..parts.len() - 1].iter().map(|s| s.to_string()).collect();
    Ok(Target::Object { object: parts[0].into(), path, param: parts[parts.len() - 1].into() })
}

fn value_of(v: &Value) -> Option<CaseValue> {
    match v {
        Value::Number(n) => {
            Some(n.as_i64().map_or_else(|| CaseValue::Number(n.as_f64().unwrap_or(f64::NAN)), CaseValue::Int))
        }
        Value::String(s) => Some(CaseValue::Text(s.clone())),
        _ => None,
    }
}

fn number(map: &Map<String, Value>, key: &str) -> Result<Option<f64>, String> {
    match map.get(key) {
        None => Ok(None),
        Some(v) => v.as_f64().filter(|x| x.is_finite()).map(Some).ok_or_else(|| format!("\"{key}\" must be a number")),
    }
}

/// `{"from": a, "to": b, "step": s}` (integers when all three are), both ends included.
fn range(map: &Map<String, Value>) -> Result<Vec<CaseValue>, String> {
    let from = number(map, "from")?.ok_or("a range needs \"from\" and \"to\"")?;
    let to = number(map, "to")?.ok_or("a range needs \"from\" and \"to\"")?;
    let step = number(map, "step")?.unwrap_or(1.0);
    if step <= 0.0 || to < from {
        return Err(format!("a range needs from ≤ to and step > 0 (from {from}, to {to}, step {step})"));
    }
    let steps = ((to - from) / step + 1e-9).floor();
    if steps >= MAX_CASES as f64 {
        return Err(format!("{steps:e} values, more than {MAX_CASES}"));
    }
    let count = steps as usize + 1;
    let ints = [from, to, step].iter().all(|x| x.fract() == 0.0 && x.abs() < 9e15);
    Ok((0..count)
        .map(|k| {
            let x = from + k as f64 * step;
            if ints {
                CaseValue::Int(x as i64)
            } else {
                CaseValue::Number(x)
            }
        })
        .collect())
}

/// `{"sample": N, "seed": s, "range": [a, b], "method": "uniform" | "lhs"}`: N values
/// uniform in [a, b), or a Latin hypercube's (one in each of N equal strata, in an order the
/// seed shuffles); ChaCha8 keyed by the seed, so one seed gives one sample everywhere.
fn sample(map: &Map<String, Value>) -> Result<Vec<CaseValue>, String> {
    let n = map.get("sample").and_then(Value::as_u64).filter(|&n| n > 0 && n as usize <= MAX_CASES);
    let n = n.ok_or(format!("\"sample\" must be a count from 1 to {MAX_CASES}"))? as usize;
    let seed = map.get("seed").and_then(Value::as_u64).ok_or("a sample needs an integer \"seed\" ≥ 0")?;
    let bounds = map.get("range").and_then(Value::as_array).filter(|r| r.len() == 2);
    let bounds: Vec<f64> = bounds.ok_or("a sample needs \"range\": [a, b]")?.iter().filter_map(Value::as_f64).collect();
    if bounds.len() != 2 || bounds[0] >= bounds[1] || !bounds.iter().all(|b| b.is_finite()) {
        return Err("\"range\" must be two finite numbers a < b".into());
    }
    let method = map.get("method").map_or(Some("uniform"), Value::as_str);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // 53 random bits: a uniform double in [0, 1).
    let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let (a, b) = (bounds[0], bounds[1]);
    let u: Vec<f64> = match method {
        Some("uniform") => (0..n).map(|_| unit()).collect(),
        Some("lhs") => {
            let mut strata: Vec<usize> = (0..n).collect();
            // Fisher–Yates.
            for i in (1..n).rev() {
                let j = (unit() * (i + 1) as f64) as usize;
                strata.swap(i, j.min(i));
            }
            strata.iter().map(|&s| (s as f64 + unit()) / n as f64).collect()
        }
        _ => return Err("\"method\" must be \"uniform\" or \"lhs\"".into()),
    };
    Ok(u.into_iter().map(|u| CaseValue::Number(a + (b - a) * u)).collect())
}

fn values(v: &Value) -> Result<Vec<CaseValue>, String> {
    match v {
        Value::Array(list) if !list.is_empty() => {
            list.iter().map(|x| value_of(x).ok_or_else(|| format!("{x} is not a number or a string"))).collect()
        }
        Value::Object(map) if map.contains_key("sample") => {
            only(map, &["sample", "seed", "range", "method"])?;
            sample(map)
        }
        Value::Object(map) if map.contains_key("from") || map.contains_key("to") => {
            only(map, &["from", "to", "step"])?;
            range(map)
        }
        _ => Err("values are a non-empty list, {\"from\", \"to\"[, \"step\"]} or {\"sample\", \"seed\", \"range\"[, \"method\"]}".into()),
    }
}

fn only(map: &Map<String, Value>, keys: &[&str]) -> Result<(), String> {
    match map.keys().find(|k| !keys.contains(&k.as_str())) {
        Some(k) => Err(format!("unknown key \"{k}\" (the keys here are {})", keys.join(", "))),
        None => Ok(()),
    }
}

/// `outputs`, `statistics` and `after`.
fn reductions(
    root: &Map<String, Value>,
    err: &dyn Fn(&str, String) -> CasesError,
) -> Result<(Vec<String>, Vec<Statistic>, f64), CasesError> {
    let outputs = match root.get("outputs") {
        Some(Value::Array(list))
            if !list.is_empty() && list.iter().all(|o| o.as_str().is_some_and(|s| s.contains('.'))) =>
        {
            list.iter().map(|o| o.as_str().unwrap_or_default().trim().to_string()).collect()
        }
        _ => return Err(err("outputs", "\"outputs\" must be a non-empty list of Obj.Output names".into())),
    };
    let statistics = match root.get("statistics") {
        None => vec![Statistic::Max, Statistic::Min, Statistic::Mean, Statistic::Std],
        Some(Value::Array(list)) if !list.is_empty() => list
            .iter()
            .map(|s| {
                s.as_str().and_then(Statistic::parse).ok_or_else(|| {
                    err("statistics", format!("{s} is not a statistic (max, min, mean, std, p1…p99, t_max)"))
                })
            })
            .collect::<Result<_, _>>()?,
        _ => return Err(err("statistics", "\"statistics\" must be a non-empty list".into())),
    };
    let after = match root.get("after") {
        None => f64::NEG_INFINITY,
        Some(v) => {
            v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| err("after", "\"after\" must be a time".into()))?
        }
    };
    Ok((outputs, statistics, after))
}

/// Values set on one run (`fhsim.run`'s overrides, in the Python package): a JSON object of
/// keys, as a cases file's `"vary"` names them, each with one number or string; checked as a
/// cases file's keys are, every error located in `text`.
pub fn parse_overrides(text: &str, objects: &[String]) -> Result<Vec<(String, Target, CaseValue)>, CasesError> {
    let root: Value = serde_json::from_str(text).map_err(|e| {
        let (span, message) = crate::compare::sweep::json_error(text, &e);
        CasesError { span, message }
    })?;
    let Value::Object(map) = root else {
        return Err(CasesError { span: Span { line: 1, col: 1 }, message: "the overrides are a JSON object".into() });
    };
    let mut out = Vec::new();
    for (key, v) in &map {
        let (span, _) = locate(text, key, 0);
        let target = target(key, objects).map_err(|message| CasesError { span, message })?;
        let value = value_of(v)
            .ok_or_else(|| CasesError { span, message: format!("\"{key}\": {v} is not a number or a string") })?;
        out.push((key.clone(), target, value));
    }
    Ok(out)
}

impl Cases {
    /// Parse and check `text` against a model whose objects are named `objects`.
    pub fn parse(text: &str, objects: &[String]) -> Result<Cases, CasesError> {
        let root: Value = serde_json::from_str(text).map_err(|e| {
            let (span, message) = crate::compare::sweep::json_error(text, &e);
            CasesError { span, message }
        })?;
        let at = |key: &str| locate(text, key, 0).0;
        let err = |key: &str, message: String| CasesError { span: at(key), message };
        let Value::Object(root) = root else {
            return Err(CasesError {
                span: Span { line: 1, col: 1 },
                message: "the cases file is a JSON object".into(),
            });
        };
        if let Some(k) =
            root.keys().find(|k| !["vary", "combine", "outputs", "statistics", "after"].contains(&k.as_str()))
        {
            return Err(err(
                k,
                format!("unknown key \"{k}\" (the keys are vary, combine, outputs, statistics, after)"),
            ));
        }
        let Some(Value::Object(vary_map)) = root.get("vary") else {
            return Err(CasesError {
                span: at("vary"),
                message: "\"vary\" must be an object of keys and their values".into(),
            });
        };
        let (_, vary_at) = locate(text, "vary", 0);
        let mut vary = Vec::new();
        for (key, v) in vary_map {
            let (span, _) = locate(text, key, vary_at);
            let target = target(key, objects).map_err(|message| CasesError { span, message })?;
            let values = values(v).map_err(|m| CasesError { span, message: format!("\"{key}\": {m}") })?;
            vary.push(Vary { key: key.clone(), target, values, span });
        }
        if vary.is_empty() {
            return Err(err("vary", "\"vary\" names no key".into()));
        }
        let combine = match root.get("combine").map(|c| c.as_str()) {
            None | Some(Some("grid")) => Combine::Grid,
            Some(Some("zip")) => Combine::Zip,
            _ => return Err(err("combine", "\"combine\" must be \"grid\" or \"zip\"".into())),
        };
        if combine == Combine::Zip {
            if let Some(v) = vary.iter().find(|v| v.values.len() != vary[0].values.len()) {
                return Err(CasesError {
                    span: v.span,
                    message: format!(
                        "\"combine\": \"zip\" needs as many values for every key: \"{}\" has {}, \"{}\" {}",
                        vary[0].key,
                        vary[0].values.len(),
                        v.key,
                        v.values.len()
                    ),
                });
            }
        }
        let (outputs, statistics, after) = reductions(&root, &err)?;
        let cases = Cases { vary, combine, outputs, statistics, after };
        let n = cases.vary.iter().try_fold(1usize, |acc, v| acc.checked_mul(v.values.len()));
        if combine == Combine::Grid && n.is_none_or(|n| n > MAX_CASES) {
            return Err(err("vary", format!("the grid has more than {MAX_CASES} cases")));
        }
        Ok(cases)
    }

    /// The number of cases.
    pub fn len(&self) -> usize {
        match self.combine {
            Combine::Grid => self.vary.iter().map(|v| v.values.len()).product(),
            Combine::Zip => self.vary[0].values.len(),
        }
    }

    /// Whether there is no case (never, for a parsed file).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Case `index`'s value of each varied key, in the file's order.
    pub fn case(&self, index: usize) -> Vec<(&Vary, &CaseValue)> {
        match self.combine {
            Combine::Zip => self.vary.iter().map(|v| (v, &v.values[index])).collect(),
            Combine::Grid => {
                let mut rest = index;
                let mut out: Vec<(&Vary, &CaseValue)> = Vec::with_capacity(self.vary.len());
                for v in self.vary.iter().rev() {
                    out.push((v, &v.values[rest % v.values.len()]));
                    rest /= v.values.len();
                }
                out.reverse();
                out
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn objects() -> Vec<String> {
        vec!["Sea".into(), "Buoy".into(), "Line".into()]
    }

    #[test]
    fn a_grid_expands_with_the_last_key_fastest() {
        let text = r#"{"vary": {"Sea.Waves.Seed": {"from": 1, "to": 3}, "Buoy.Mass": [4000, 5000.5]},
            "outputs": ["Line.ForceB"], "statistics": ["max", "p99"], "after": 10}"#;
        let c = Cases::parse(text, &objects()).unwrap();
        assert_eq!(c.len(), 6);
        let case = c.case(3);
        assert_eq!((case[0].1, case[1].1), (&CaseValue::Int(2), &CaseValue::Number(5000.5)));
        let texts: Vec<Vec<String>> = (0..6).map(|k| c.case(k).iter().map(|(_, v)| v.attr_text()).collect()).collect();
        assert_eq!(texts[0], ["1", "4000"]);
        assert_eq!(texts[1], ["1", "5000.5"]);
        assert_eq!(texts[5], ["3", "5000.5"]);
        assert_eq!(
            c.vary[0].target,
            Target::Object { object: "Sea".into(), path: vec!["Waves".into()], param: "Seed".into() }
        );
        assert_eq!(c.statistics, vec![Statistic::Max, Statistic::Percentile(99)]);
    }

    #[test]
    fn samples_are_reproducible_and_a_latin_hypercube_fills_every_stratum() {
        let text = r#"{"vary": {"Buoy.Mass": {"sample": 10, "seed": 7, "range": [1000, 2000], "method": "lhs"}}, "outputs": ["Line.ForceB"]}"#;
        let a = Cases::parse(text, &objects()).unwrap();
        let b = Cases::parse(text, &objects()).unwrap();
        assert_eq!(a, b);
        let mut strata: Vec<usize> = a.vary[0]
            .values
            .iter()
            .map(|v| match v {
                CaseValue::Number(x) => ((x - 1000.0) / 100.0) as usize,
                other => panic!("{other:?}"),
            })
            .collect();
        strata.sort();
        assert_eq!(strata, (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn errors_are_located_and_say_what_is_wrong() {
        let cases = [
            ("{\"vary\": {\"Boy.Mass\": [1]}, \"outputs\": [\"Line.ForceB\"]}", 1, 11, "no object 'Boy'"),
            ("{\"vary\": {\"Buoy.Mass\": []},\n \"outputs\": [\"Line.ForceB\"]}", 1, 11, "non-empty list"),
            (
                "{\"vary\": {\"Buoy.Mass\": [1]},\n \"outputs\": [\"Line.ForceB\"], \"bogus\": 1}",
                2,
                30,
                "unknown key \"bogus\"",
            ),
            (
                "{\"vary\": {\"a\": [1], \"b\": [1, 2]}, \"combine\": \"zip\", \"outputs\": [\"L.F\"]}",
                1,
                11,
                "neither Obj.Param",
            ),
            (
                "{\"vary\": {\"Buoy.Mass\": [1], \"Line.EA\": [1, 2]}, \"combine\": \"zip\", \"outputs\": [\"L.F\"]}",
                1,
                29,
                "as many values",
            ),
            (
                "{\"vary\": {\"Buoy.Mass\": [1]}, \"outputs\": [\"L.F\"], \"statistics\": [\"median\"]}",
                1,
                50,
                "not a statistic",
            ),
            ("{\"vary\": {\"Buoy.Mass\": {\"from\": 3, \"to\": 1}}, \"outputs\": [\"L.F\"]}", 1, 11, "from ≤ to"),
            ("{\"vary\": ", 1, 9, "EOF"),
            ("", 1, 1, "EOF"),
            ("{\"vary\": {\"Buoy.Mass\": [1]}, \"outputs\": [\"Line.F\"], \"é\": ]}", 1, 58, "expected value"),
        ];
        for (text, line, col, message) in cases {
            let e = Cases::parse(text, &objects()).unwrap_err();
            assert_eq!((e.span.line, e.span.col), (line, col), "{text}: {e}");
            assert!(e.message.contains(message), "{text}: {e}");
        }
    }
}
