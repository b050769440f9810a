//! Reading an object's parameters from its `<Lib>` attributes, with errors that name the
//! object, the attribute and its position, and that list the valid names.

use super::{ParamError, SimObject};
use crate::config::{Attr, InputError, ObjectConfig, Span};

/// Hands out an object's attributes by name and, at [`ParamReader::finish`], rejects any it
/// did not ask for.
pub struct ParamReader<'a> {
    cfg: &'a ObjectConfig,
    asked: Vec<&'static str>,
    /// Parameters whose text could not be read (their range is then not checked again).
    unreadable: Vec<&'static str>,
    errors: Vec<InputError>,
}

impl<'a> ParamReader<'a> {
    /// A reader over `cfg`'s attributes, none asked for yet.
    pub fn new(cfg: &'a ObjectConfig) -> Self {
        ParamReader { cfg, asked: Vec::new(), unreadable: Vec::new(), errors: Vec::new() }
    }

    /// The `<Lib>` element being read.
    pub fn object(&self) -> &'a ObjectConfig {
        self.cfg
    }

    fn attr(&mut self, name: &'static str) -> Option<&'a Attr> {
        self.asked.push(name);
        self.cfg.params.iter().find(|a| a.name == name)
    }

    /// An error at `span`, prefixed with the object it belongs to.
    pub fn error(&mut self, span: Span, message: impl AsRef<str>) {
        self.errors.push(InputError::new(
            span,
            format!("object '{}' ({}): {}", self.cfg.name, self.cfg.sim_object, message.as_ref()),
        ));
    }

    /// The attribute `name` as written (its text is the caller's to read), or `None`.
    pub fn text(&mut self, name: &'static str) -> Option<&'a Attr> {
        self.attr(name)
    }

    /// Marks `name` as unreadable: its range is not checked again (its text was reported).
    pub fn mark_unreadable(&mut self, name: &'static str) {
        self.unreadable.push(name);
    }

    /// Reports one [`ParamError`] at its parameter's value (the `<Lib` tag when absent).
    pub fn param_error(&mut self, e: ParamError) {
        if !self.unreadable.contains(&e.param) {
            let span = self.value_span(e.param);
            self.error(span, e.message);
        }
    }

    /// A finite number, or `default` when the attribute is absent.
    pub fn f64_or(&mut self, name: &'static str, default: f64) -> f64 {
        self.f64_opt(name).unwrap_or(default)
    }

    /// A finite number that must be given (an error and 0 otherwise).
    pub fn f64_required(&mut self, name: &'static str) -> f64 {
        match self.f64_opt(name) {
            Some(v) => v,
            None => {
                let span = self.cfg.span;
                if !self.cfg.params.iter().any(|a| a.name == name) {
                    self.error(span, format!("missing required parameter '{name}'"));
                }
                self.unreadable.push(name);
                0.0
            }
        }
    }

    /// A finite number, or `None` when the attribute is absent or unreadable (an error then).
    pub fn f64_opt(&mut self, name: &'static str) -> Option<f64> {
        let a = self.attr(name)?;
        match a.value.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Some(v),
            _ => {
                self.error(a.value_span, format!("parameter '{name}': '{}' is not a finite number", a.value));
                self.unreadable.push(name);
                None
            }
        }
    }

    /// Where parameter `name`'s value is written (the `<Lib` tag when it is absent).
    fn value_span(&self, name: &str) -> Span {
        self.cfg.params.iter().find(|a| a.name == name).map_or(self.cfg.span, |a| a.value_span)
    }

    /// Report the object's [`SimObject::check`] errors, each at its parameter's value (at the
    /// `<Lib` tag when the parameter is absent); a parameter whose text could not be read
    /// has been reported already.
    pub fn check(&mut self, object: &dyn SimObject) {
        for e in object.check() {
            self.param_error(e);
        }
    }

    /// A whole number ≥ `min` that must be given (`min` is returned after an error).
    pub fn usize_required(&mut self, name: &'static str, min: usize) -> usize {
        if !self.cfg.params.iter().any(|a| a.name == name) {
            self.asked.push(name);
            let span = self.cfg.span;
            self.error(span, format!("missing required parameter '{name}'"));
            self.unreadable.push(name);
            return min;
        }
        self.usize_or(name, min, min)
    }

    /// A whole number ≥ `min`, or `default` when absent or after an error.
    pub fn usize_or(&mut self, name: &'static str, default: usize, min: usize) -> usize {
        let Some(a) = self.attr(name) else { return default };
        match a.value.trim().parse::<usize>() {
            Ok(v) if v >= min => v,
            _ => {
                self.error(a.value_span, format!("parameter '{name}': '{}' is not a whole number ≥ {min}", a.value));
                self.unreadable.push(name);
                default
            }
        }
    }

    /// `true`/`1`/`yes` or `false`/`0`/`no` (any case), or `default` when absent or after an
    /// error.
    pub fn bool_or(&mut self, name: &'static str, default: bool) -> bool {
        let Some(a) = self.attr(name) else { return default };
        match a.value.trim().to_ascii_lowercase().as_str() {
            "true" | "1" | "yes" => true,
            "false" | "0" | "no" => false,
            _ => {
                self.error(a.value_span, format!("parameter '{name}': '{}' is not true or false", a.value));
                self.unreadable.push(name);
                default
            }
        }
    }

    /// A comma list of exactly `default.len()` finite numbers.
    pub fn vec_or(&mut self, name: &'static str, default: &[f64]) -> Vec<f64> {
        let Some(a) = self.attr(name) else { return default.to_vec() };
        let parsed: Result<Vec<f64>, _> = a.value.split(',').map(|s| s.trim().parse::<f64>()).collect();
        match parsed {
            Ok(v) if v.len() == default.len() && v.iter().all(|x| x.is_finite()) => v,
            _ => {
                self.error(
                    a.value_span,
                    format!("parameter '{name}': '{}' is not a list of {} numbers", a.value, default.len()),
                );
                self.unreadable.push(name);
                default.to_vec()
            }
        }
    }

    /// Reject attributes nobody asked for (listing the valid ones) and children, unless the
    /// object takes children itself. Returns all errors collected.
    pub fn finish(mut self, takes_children: bool) -> Result<(), Vec<InputError>> {
        let mut valid: Vec<&str> = self.asked.clone();
        valid.sort_unstable();
        valid.dedup();
        for a in &self.cfg.params {
            if !self.asked.contains(&a.name.as_str()) {
                let list = if valid.is_empty() { "none".to_string() } else { valid.join(", ") };
                let hint = if ENVIRONMENT_PARAMS.contains(&a.name.as_str()) {
                    format!("; '{}' is set on the model's Environment object", a.name)
                } else {
                    crate::config::diag::did_you_mean(&a.name, &valid)
                };
                let msg = format!("unknown parameter '{}'{hint}; valid parameters: {list}", a.name);
                self.errors.push(InputError::new(
                    a.span,
                    format!("object '{}' ({}): {msg}", self.cfg.name, self.cfg.sim_object),
                ));
            }
        }
        if !takes_children {
            if let Some(c) = self.cfg.children.first() {
                let msg = format!("unexpected child element <{}>; this object takes none", c.name);
                self.errors.push(InputError::new(
                    c.span,
                    format!("object '{}' ({}): {msg}", self.cfg.name, self.cfg.sim_object),
                ));
            }
        }
        if self.errors.is_empty() {
            Ok(())
        } else {
            Err(self.errors)
        }
    }
}

/// The parameters of the `Environment`, which other objects read from it rather than
/// repeating them.
const ENVIRONMENT_PARAMS: [&str; 8] =
    ["Gravity", "WaterDensity", "Depth", "SeabedStiffness", "SeabedDamping", "Current", "Ramp", "Stretching"];
