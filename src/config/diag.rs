//! Error collection and the shared pieces of every message: element/attribute labels, the
//! list of valid values and the "did you mean" hint.

use super::types::{InputError, Span, Warning};
use super::xml::{LineIndex, XAttr, XElement};

/// Collects errors and warnings while the input is read, so that one run reports them all.
pub(crate) struct Ctx<'a> {
    pub lines: &'a LineIndex<'a>,
    pub errors: Vec<InputError>,
    pub warnings: Vec<Warning>,
}

impl<'a> Ctx<'a> {
    pub(crate) fn new(lines: &'a LineIndex<'a>) -> Self {
        Ctx { lines, errors: Vec::new(), warnings: Vec::new() }
    }

    pub(crate) fn err(&mut self, span: Span, message: impl Into<String>) {
        self.errors.push(InputError::new(span, message));
    }

    pub(crate) fn warn(&mut self, span: Span, message: impl Into<String>) {
        self.warnings.push(Warning { span, message: message.into() });
    }

    /// Reports every attribute of `el` not in `allowed`.
    pub(crate) fn check_attrs(&mut self, el: &XElement, allowed: &[&str]) {
        for a in &el.attrs {
            let name = a.attr.name.as_str();
            if allowed.contains(&name) {
                continue;
            }
            let message = if allowed.is_empty() {
                format!("unknown attribute '{name}': <{}> takes no attributes", el.name)
            } else {
                format!(
                    "unknown attribute '{name}' on <{}>; valid attributes: {}{}",
                    el.name,
                    allowed.join(", "),
                    did_you_mean(name, allowed)
                )
            };
            self.err(a.attr.span, message);
        }
    }

    /// Reports every child of `el` not in `allowed` (name, may repeat) and every repeat of a
    /// child that may appear at most once.
    pub(crate) fn check_children(&mut self, el: &XElement, allowed: &[(&str, bool)]) {
        let names: Vec<&str> = allowed.iter().map(|(n, _)| *n).collect();
        for (i, c) in el.children.iter().enumerate() {
            match allowed.iter().find(|(n, _)| *n == c.name) {
                None if allowed.is_empty() => {
                    self.err(c.span, format!("unknown element <{}>: <{}> takes no child elements", c.name, el.name))
                }
                None => {
                    let valid: Vec<String> = names.iter().map(|n| format!("<{n}>")).collect();
                    self.err(
                        c.span,
                        format!(
                            "unknown element <{}> in <{}>; valid elements: {}{}",
                            c.name,
                            el.name,
                            valid.join(", "),
                            did_you_mean(&c.name, &names)
                        ),
                    );
                }
                Some((_, many)) => {
                    if !many {
                        if let Some(first) = el.children[..i].iter().find(|p| p.name == c.name) {
                            self.err(
                                c.span,
                                format!("<{}> may appear only once in <{}> (first at {})", c.name, el.name, first.span),
                            );
                        }
                    }
                }
            }
        }
    }

    /// The attribute, or an error at the element saying it is required.
    pub(crate) fn required<'e>(&mut self, el: &'e XElement, name: &str) -> Option<&'e XAttr> {
        let a = el.attr(name);
        if a.is_none() {
            self.err(el.span, format!("<{}> requires the attribute '{name}'", el.name));
        }
        a
    }

    /// An error in the value of `a` (of element `el`): `invalid value "V" for <El Attr>: why`.
    pub(crate) fn bad_value(&mut self, el: &str, a: &XAttr, why: impl std::fmt::Display) {
        let message = format!("invalid value \"{}\" for <{el} {}>: {why}", a.attr.value, a.attr.name);
        self.err(a.attr.value_span, message);
    }

    pub(crate) fn real(&mut self, el: &str, a: &XAttr) -> Option<f64> {
        match parse_real(&a.attr.value) {
            Some(v) => Some(v),
            None => {
                self.bad_value(el, a, "not a number");
                None
            }
        }
    }

    pub(crate) fn positive_real(&mut self, el: &str, a: &XAttr) -> Option<f64> {
        let v = self.real(el, a)?;
        if v > 0.0 {
            Some(v)
        } else {
            self.bad_value(el, a, "must be > 0");
            None
        }
    }

    pub(crate) fn non_negative_real(&mut self, el: &str, a: &XAttr) -> Option<f64> {
        let v = self.real(el, a)?;
        if v >= 0.0 {
            Some(v)
        } else {
            self.bad_value(el, a, "must be >= 0");
            None
        }
    }

    /// An integer in `min..=max`.
    pub(crate) fn int_in(&mut self, el: &str, a: &XAttr, min: i64, max: i64) -> Option<i64> {
        let Ok(v) = a.attr.value.trim().parse::<i64>() else {
            self.bad_value(el, a, "not an integer");
            return None;
        };
        if (min..=max).contains(&v) {
            return Some(v);
        }
        let why = match (min, max) {
            (0, i64::MAX) => "must be an integer >= 0".to_string(),
            (1, i64::MAX) => "must be a positive integer".to_string(),
            _ => format!("must be an integer from {min} to {max}"),
        };
        self.bad_value(el, a, why);
        None
    }

    pub(crate) fn positive_int(&mut self, el: &str, a: &XAttr) -> Option<usize> {
        self.int_in(el, a, 1, i64::MAX).and_then(|v| usize::try_from(v).ok())
    }

    pub(crate) fn non_negative_int(&mut self, el: &str, a: &XAttr) -> Option<usize> {
        self.int_in(el, a, 0, i64::MAX).and_then(|v| usize::try_from(v).ok())
    }

    /// A keyword from `table`, matched case-insensitively.
    pub(crate) fn keyword<T: Copy>(&mut self, el: &str, a: &XAttr, table: &[(&str, T)]) -> Option<T> {
        let v = a.attr.value.trim();
        if let Some((_, t)) = table.iter().find(|(k, _)| k.eq_ignore_ascii_case(v)) {
            return Some(*t);
        }
        let names: Vec<&str> = table.iter().map(|(k, _)| *k).collect();
        self.bad_value(el, a, one_of(v, &names));
        None
    }

    /// `"a, b, c"` as numbers, each error pointing at its entry.
    pub(crate) fn number_list(&mut self, el: &str, a: &XAttr) -> Option<Vec<f64>> {
        let mut values = Vec::new();
        let mut ok = true;
        for (off, item) in super::times::split_items(&a.attr.value, ',') {
            let (lead, s) = super::times::trim_with_offset(item);
            let at = super::xml::value_pos(self.lines, a, off + lead);
            match parse_real(s) {
                Some(v) => values.push(v),
                None => {
                    ok = false;
                    let what = if s.is_empty() { "an empty entry".to_string() } else { format!("'{s}'") };
                    let message = format!(
                        "invalid value \"{}\" for <{el} {}>: {what} is not a number (expected a comma list of numbers)",
                        a.attr.value, a.attr.name
                    );
                    self.err(at, message);
                }
            }
        }
        ok.then_some(values)
    }
}

/// A finite decimal number (Rust's float syntax; `inf` and `nan` are refused).
pub(crate) fn parse_real(s: &str) -> Option<f64> {
    let s = s.trim();
    let v: f64 = s.parse().ok()?;
    let alpha = s.trim_start_matches(['+', '-']).starts_with(|c: char| c.is_ascii_alphabetic());
    (v.is_finite() && !alpha).then_some(v)
}

/// `valid values: a, b, c; did you mean 'x'?`
pub(crate) fn one_of(word: &str, valid: &[&str]) -> String {
    format!("valid values: {}{}", valid.join(", "), did_you_mean(word, valid))
}

/// `"; did you mean 'X'?"` when a candidate is within a small edit distance, else `""`.
pub(crate) fn did_you_mean(word: &str, candidates: &[&str]) -> String {
    suggest(word, candidates).map_or_else(String::new, |s| format!("; did you mean '{s}'?"))
}

/// The closest candidate, if its (case-insensitive) edit distance is at most a third of its
/// length, clamped to 1..=3.
pub(crate) fn suggest<'c>(word: &str, candidates: &[&'c str]) -> Option<&'c str> {
    let w = word.to_lowercase();
    candidates
        .iter()
        .map(|c| (edit_distance(&w, &c.to_lowercase()), *c))
        .filter(|(d, c)| *d <= (c.chars().count() / 3).clamp(1, 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// Levenshtein distance (characters).
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// Object, state and port names: letters, digits, `_` and `-`.
pub(crate) fn is_identifier(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-')
}

/// `Obj.Port` → its two parts, when both are identifiers.
pub(crate) fn split_port_ref(s: &str) -> Option<(&str, &str)> {
    let (obj, port) = s.split_once('.')?;
    (is_identifier(obj) && is_identifier(port)).then_some((obj, port))
}
