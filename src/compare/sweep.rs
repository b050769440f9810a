//! The sweep file: which setups to compare, at which tolerances, against which reference.
//! JSON, read with serde; an unknown key is an error that names it, with its line and
//! column in the file.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use crate::config::Span;

/// A setting's value in `extra` / `step_control`: the attribute's text.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct AttrValue(pub String);

impl<'de> Deserialize<'de> for AttrValue {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = AttrValue;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number or a string")
            }
            fn visit_i64<E>(self, v: i64) -> Result<AttrValue, E> {
                Ok(AttrValue(v.to_string()))
            }
            fn visit_u64<E>(self, v: u64) -> Result<AttrValue, E> {
                Ok(AttrValue(v.to_string()))
            }
            fn visit_f64<E>(self, v: f64) -> Result<AttrValue, E> {
                Ok(AttrValue(format!("{v:e}")))
            }
            fn visit_str<E>(self, v: &str) -> Result<AttrValue, E> {
                Ok(AttrValue(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

/// One configuration to compare: the model file with these settings applied. Every key but
/// `name` is optional; what a setup leaves out, the model file decides.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    /// The row label, unique within the sweep.
    pub name: String,
    /// `<Integrator Method>`: `BDF`, `DIRK`, `ARK`, `ERK` or `BackwardEuler_i`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<String>,
    /// `<LinearSolver Type>`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_solver: Option<String>,
    /// `<LinearSolver Preconditioner>`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preconditioner: Option<String>,
    /// `<Jacobian Type>`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jacobian: Option<String>,
    /// `<SundialsExtra>` keys and values.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub extra: BTreeMap<String, AttrValue>,
    /// `<StepControl>` attributes.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub step_control: BTreeMap<String, AttrValue>,
    /// This setup's own relative tolerances (instead of the sweep's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rtol: Option<Vec<f64>>,
    /// This setup's own absolute tolerances, zipped with `rtol`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub atol: Option<Vec<f64>>,
    /// Fixed-step methods: the step sizes to run (`<StepControl FixedStep>`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dts: Option<Vec<f64>>,
    /// Where the setup is in the sweep file (its `name`), for messages.
    #[serde(skip)]
    pub span: Span,
}

/// `reference`: a run at tight tolerances, or a file of reference values.
#[derive(Clone, Debug, PartialEq)]
pub enum Reference {
    /// A setup run once at `rtol`/`atol`.
    Run {
        /// The settings (named `reference` unless the sweep names it); boxed, a setup being
        /// far larger than a file name.
        setup: Box<Setup>,
        /// The reference run's relative tolerance.
        rtol: f64,
        /// Its absolute tolerance.
        atol: f64,
    },
    /// A CSV file with a time column and the observer's columns, relative to the sweep file.
    File(String),
}

impl Default for Reference {
    /// BDF at rtol 1e-12, atol 1e-14.
    fn default() -> Self {
        Reference::Run {
            setup: Box::new(Setup { name: "reference".into(), method: Some("BDF".into()), ..Setup::default() }),
            rtol: 1e-12,
            atol: 1e-14,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ReferenceRaw {
    file: Option<String>,
    name: Option<String>,
    method: Option<String>,
    linear_solver: Option<String>,
    preconditioner: Option<String>,
    jacobian: Option<String>,
    #[serde(default)]
    extra: BTreeMap<String, AttrValue>,
    #[serde(default)]
    step_control: BTreeMap<String, AttrValue>,
    rtol: Option<f64>,
    atol: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepRaw {
    #[serde(default)]
    rtol: Vec<f64>,
    #[serde(default)]
    atol: Vec<f64>,
    reference: Option<ReferenceRaw>,
    setups: Vec<Setup>,
}

/// A parsed, checked sweep file.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The relative tolerances, zipped with `atol`.
    pub rtol: Vec<f64>,
    /// The absolute tolerances.
    pub atol: Vec<f64>,
    /// What the errors are measured against.
    pub reference: Reference,
    /// The setups, in the file's order.
    pub setups: Vec<Setup>,
}

/// A problem in the sweep file, at a position (line 0: the file as a whole).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{span}: {message}")]
pub struct SweepError {
    /// Where in the sweep file.
    pub span: Span,
    /// What is wrong.
    pub message: String,
}

/// The settings of one point of a setup: its tolerance pair or its step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Point {
    /// An adaptive method at (rtol, atol).
    Tolerances(f64, f64),
    /// A fixed-step method at this step.
    Step(f64),
}

impl Sweep {
    /// Reads and checks a sweep file's text.
    pub fn parse(text: &str) -> Result<Sweep, SweepError> {
        let raw: SweepRaw = serde_json::from_str(text).map_err(|e| {
            let (span, message) = json_error(text, &e);
            SweepError { span, message }
        })?;
        let whole = |message: String| SweepError { span: Span::default(), message };
        if raw.rtol.len() != raw.atol.len() {
            return Err(whole(format!(
                "\"rtol\" has {} values and \"atol\" {}: they are zipped into pairs, so give as many of each",
                raw.rtol.len(),
                raw.atol.len()
            )));
        }
        check_positive(&raw.rtol, "rtol").and(check_positive(&raw.atol, "atol")).map_err(whole)?;
        if raw.setups.is_empty() {
            return Err(whole("\"setups\" is empty: name at least one setup to compare".into()));
        }
        let mut setups = raw.setups;
        for k in 0..setups.len() {
            let nth = setups[..k].iter().filter(|s| s.name == setups[k].name).count();
            let span = locate_name(text, &setups[k].name, nth);
            setups[k].span = span;
            let at = |message: String| SweepError { span, message: format!("setup \"{}\": {message}", setups[k].name) };
            if setups[k].name.trim().is_empty() {
                return Err(SweepError { span, message: "a setup's \"name\" must not be empty".into() });
            }
            if let Some(first) = setups[..k].iter().find(|s| s.name == setups[k].name) {
                return Err(at(format!("the name is used twice (first at {})", first.span)));
            }
            let s = &setups[k];
            if s.rtol.as_ref().map(Vec::len) != s.atol.as_ref().map(Vec::len) {
                return Err(at("give \"rtol\" and \"atol\" together, with as many values each".into()));
            }
            for (list, key) in [(&s.rtol, "rtol"), (&s.atol, "atol"), (&s.dts, "dts")] {
                if let Some(v) = list {
                    check_positive(v, key).map_err(at)?;
                }
            }
            if s.dts.is_some() && s.rtol.is_some() {
                return Err(at("\"dts\" (fixed steps) and \"rtol\"/\"atol\" (adaptive) exclude each other".into()));
            }
        }
        let reference = match raw.reference {
            None => Reference::default(),
            Some(r) => reference(r).map_err(whole)?,
        };
        Ok(Sweep { rtol: raw.rtol, atol: raw.atol, reference, setups })
    }

    /// The points of `setup`: its own `dts`, or its own tolerance pairs, or the sweep's.
    pub fn points(&self, setup: &Setup) -> Vec<Point> {
        if let Some(dts) = &setup.dts {
            return dts.iter().map(|&dt| Point::Step(dt)).collect();
        }
        let (r, a) = match (&setup.rtol, &setup.atol) {
            (Some(r), Some(a)) => (r, a),
            _ => (&self.rtol, &self.atol),
        };
        r.iter().zip(a).map(|(&r, &a)| Point::Tolerances(r, a)).collect()
    }
}

/// serde_json places an unknown key's error after the key: point at its opening quote.
/// A serde_json error as a position in `text` (in characters, at least column 1; at an
/// unknown key, the key's start) and its message without serde_json's own position.
pub(crate) fn json_error(text: &str, e: &serde_json::Error) -> (Span, String) {
    let message = e.to_string();
    // serde_json appends " at line L column C"; the position is printed in front.
    let message = match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message,
    };
    (key_start(text, &message, e.line(), e.column()), message)
}

fn key_start(text: &str, message: &str, line: usize, col: usize) -> Span {
    // serde_json counts the column in bytes, a Span in characters: the characters that start
    // before the error's byte, that one included.
    let col = match text.split('\n').nth(line.wrapping_sub(1)) {
        Some(row) => row.char_indices().take_while(|&(i, _)| i < col).count(),
        None => col,
    };
    // serde_json counts the column of an error at a line's start (an empty input) as 0.
    let at = |col: usize| Span { line: line as u32, col: col.max(1) as u32 };
    let Some(key) = message.strip_prefix("unknown field `").and_then(|m| m.split('`').next()) else {
        return at(col);
    };
    let Some(row) = text.lines().nth(line.wrapping_sub(1)) else { return at(col) };
    let quoted = format!("\"{key}\"");
    // The column counts characters; the key ends at or just before it.
    let upto: String = row.chars().take(col).collect();
    match upto.rfind(&quoted) {
        Some(i) => at(upto[..i].chars().count() + 1),
        None => at(col),
    }
}

fn check_positive(values: &[f64], key: &str) -> Result<(), String> {
    match values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        Some(v) => Err(format!("\"{key}\" holds {v}; every value must be a number > 0")),
        None => Ok(()),
    }
}

fn reference(r: ReferenceRaw) -> Result<Reference, String> {
    if let Some(file) = r.file {
        let others = [
            ("name", r.name.is_some()),
            ("method", r.method.is_some()),
            ("linear_solver", r.linear_solver.is_some()),
            ("preconditioner", r.preconditioner.is_some()),
            ("jacobian", r.jacobian.is_some()),
            ("extra", !r.extra.is_empty()),
            ("step_control", !r.step_control.is_empty()),
            ("rtol", r.rtol.is_some()),
            ("atol", r.atol.is_some()),
        ];
        if let Some((key, _)) = others.iter().find(|(_, set)| *set) {
            return Err(format!(
                "\"reference\": \"file\" gives the reference values; \"{key}\" describes a reference run: give one or the other"
            ));
        }
        return Ok(Reference::File(file));
    }
    let rtol = r.rtol.unwrap_or(1e-12);
    let atol = r.atol.unwrap_or(1e-14);
    check_positive(&[rtol], "reference.rtol")?;
    check_positive(&[atol], "reference.atol")?;
    let setup = Setup {
        name: r.name.unwrap_or_else(|| "reference".into()),
        method: Some(r.method.unwrap_or_else(|| "BDF".into())),
        linear_solver: r.linear_solver,
        preconditioner: r.preconditioner,
        jacobian: r.jacobian,
        extra: r.extra,
        step_control: r.step_control,
        ..Setup::default()
    };
    Ok(Reference::Run { setup: Box::new(setup), rtol, atol })
}

impl Reference {
    /// The settings as JSON, as a sweep file would give them.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Reference::File(f) => serde_json::json!({ "file": f }),
            Reference::Run { setup, rtol, atol } => {
                let mut v = serde_json::to_value(&**setup).expect("JSON of plain values");
                v["rtol"] = (*rtol).into();
                v["atol"] = (*atol).into();
                v
            }
        }
    }
}

/// The position of the `nth` (0-based) `"name": "…"` whose value is `name` (or line 0).
fn locate_name(text: &str, name: &str, nth: usize) -> Span {
    let quoted = serde_json::to_string(name).unwrap_or_default();
    let mut found = 0;
    let mut from = 0;
    while let Some(i) = text[from..].find("\"name\"") {
        from += i + "\"name\"".len();
        let Some(value) = text[from..].trim_start().strip_prefix(':').map(str::trim_start) else {
            continue;
        };
        if !value.starts_with(&quoted) {
            continue;
        }
        if found == nth {
            let at = text.len() - value.len();
            let line_start = text[..at].rfind('\n').map_or(0, |p| p + 1);
            let line = text[..at].matches('\n').count() + 1;
            let col = text[line_start..at].chars().count() + 1;
            return Span { line: line as u32, col: col as u32 };
        }
        found += 1;
    }
    Span::default()
}
