//! Reading an object's parameters from its `<Lib>` attributes, with errors that name the
//! object, the attribute and its position, and that list the valid names.

use crate::config::{Attr, InputError, ObjectConfig, Span};

/// Hands out an object's attributes by name and, at [`ParamReader::finish`], rejects any it
/// did not ask for.
pub struct ParamReader<'a> {
    cfg: &'a ObjectConfig,
    asked: Vec<&'static str>,
    errors: Vec<InputError>,
}

impl<'a> ParamReader<'a> {
    pub fn new(cfg: &'a ObjectConfig) -> Self {
        ParamReader { cfg, asked: Vec::new(), errors: Vec::new() }
    }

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

    pub fn f64_or(&mut self, name: &'static str, default: f64) -> f64 {
        self.f64_opt(name).unwrap_or(default)
    }

    pub fn f64_required(&mut self, name: &'static str) -> f64 {
        match self.f64_opt(name) {
            Some(v) => v,
            None => {
                let span = self.cfg.span;
                if !self.cfg.params.iter().any(|a| a.name == name) {
                    self.error(span, format!("missing required parameter '{name}'"));
                }
                0.0
            }
        }
    }

    pub fn f64_opt(&mut self, name: &'static str) -> Option<f64> {
        let a = self.attr(name)?;
        match a.value.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Some(v),
            _ => {
                self.error(a.value_span, format!("parameter '{name}': '{}' is not a finite number", a.value));
                None
            }
        }
    }

    /// Where parameter `name`'s value is written (the `<Lib` tag when it is absent).
    fn value_span(&self, name: &str) -> Span {
        self.cfg.params.iter().find(|a| a.name == name).map_or(self.cfg.span, |a| a.value_span)
    }

    /// A positive number.
    pub fn positive(&mut self, name: &'static str, v: f64) -> f64 {
        if v <= 0.0 {
            let span = self.value_span(name);
            self.error(span, format!("parameter '{name}' must be > 0, got {v}"));
        }
        v
    }

    /// A number ≥ 0.
    pub fn non_negative(&mut self, name: &'static str, v: f64) -> f64 {
        if v < 0.0 {
            let span = self.value_span(name);
            self.error(span, format!("parameter '{name}' must be ≥ 0, got {v}"));
        }
        v
    }

    /// A whole number ≥ `min` that must be given (`min` is returned after an error).
    pub fn usize_required(&mut self, name: &'static str, min: usize) -> usize {
        if !self.cfg.params.iter().any(|a| a.name == name) {
            self.asked.push(name);
            let span = self.cfg.span;
            self.error(span, format!("missing required parameter '{name}'"));
            return min;
        }
        self.usize_or(name, min, min)
    }

    pub fn usize_or(&mut self, name: &'static str, default: usize, min: usize) -> usize {
        let Some(a) = self.attr(name) else { return default };
        match a.value.trim().parse::<usize>() {
            Ok(v) if v >= min => v,
            _ => {
                self.error(a.value_span, format!("parameter '{name}': '{}' is not a whole number ≥ {min}", a.value));
                default
            }
        }
    }

    pub fn bool_or(&mut self, name: &'static str, default: bool) -> bool {
        let Some(a) = self.attr(name) else { return default };
        match a.value.trim().to_ascii_lowercase().as_str() {
            "true" | "1" | "yes" => true,
            "false" | "0" | "no" => false,
            _ => {
                self.error(a.value_span, format!("parameter '{name}': '{}' is not true or false", a.value));
                default
            }
        }
    }

    /// A comma list of exactly `n` finite numbers.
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
                let msg = format!("unknown parameter '{}'; valid parameters: {list}", a.name);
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
