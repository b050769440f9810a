//! `<EVENTS>` resolved against the model: each `When` split into its comparisons and
//! compiled as `Equations` expressions over the states and outputs it names, each `Action`
//! into the actions of [`super::events`]. Every error is located in the attribute it is in.

use super::events::{Condition, Event, EventAction, ParamValue};
use crate::config::{Attr, EventConfig, InputError, PortRef, StateSelection};
use crate::integrate::roots::Direction;
use crate::model::Model;
use crate::objects::equations::formula::{ExprError, FormulaInput, Formulas};

/// Where an input of the compiled expressions comes from.
#[derive(Clone, Debug, PartialEq)]
enum Source {
    /// States, by global index (a state group, or one state).
    States(Vec<usize>),
    /// Components `at..at + width` of the evaluated output ports.
    Port { at: usize, width: usize },
    /// The Euclidean norm of a state group or an output port.
    Norm(Box<Source>),
}

/// Expressions over the model's states and outputs, compiled once and evaluated together.
#[derive(Debug)]
pub struct ModelExprs {
    sources: Vec<Source>,
    ports: Vec<(usize, usize)>,
    port_values: Vec<f64>,
    u: Vec<f64>,
    formulas: Formulas,
}

impl ModelExprs {
    /// Every expression at `(t, x)` into `out`.
    pub fn eval(&mut self, model: &mut Model, t: f64, x: &[f64], out: &mut [f64]) {
        if !self.ports.is_empty() {
            model.output_values(t, x, &self.ports, &mut self.port_values);
        }
        let mut k = 0;
        for s in &self.sources {
            match s {
                Source::Norm(inner) => {
                    let squares = component_values(inner, x, &self.port_values).map(|v| v * v).sum::<f64>();
                    self.u[k] = squares.sqrt();
                    k += 1;
                }
                s => {
                    for v in component_values(s, x, &self.port_values) {
                        self.u[k] = v;
                        k += 1;
                    }
                }
            }
        }
        self.formulas.eval(t, &self.u, out);
    }
}

fn component_values<'a>(s: &'a Source, x: &'a [f64], ports: &'a [f64]) -> Box<dyn Iterator<Item = f64> + 'a> {
    match s {
        Source::States(idx) => Box::new(idx.iter().map(|&i| x[i])),
        Source::Port { at, width } => Box::new(ports[*at..at + width].iter().copied()),
        Source::Norm(_) => Box::new(std::iter::empty()),
    }
}

/// A reference `Obj.Name` (or `norm(Obj.Name)`) found in an expression's text.
struct Found {
    start: usize,
    len: usize,
    object: String,
    name: String,
    norm: bool,
}

/// The compiled `<EVENTS>`, or every error in them.
pub fn build_events(configs: &[EventConfig], model: &Model) -> Result<Vec<Event>, Vec<InputError>> {
    let mut events = Vec::new();
    let mut errors = Vec::new();
    for c in configs {
        let condition = condition(c, model).map_err(|mut e| errors.append(&mut e));
        let actions = actions(c, model).map_err(|mut e| errors.append(&mut e));
        if let (Ok(condition), Ok(actions)) = (condition, actions) {
            events.push(Event { name: c.name.clone(), condition, actions });
        }
    }
    if errors.is_empty() {
        Ok(events)
    } else {
        Err(errors)
    }
}

/// `When`: comparisons `a > b` (fires as a − b rises through zero) or `a < b` (falls),
/// joined by `and` (fires when the last of them becomes true).
fn condition(c: &EventConfig, model: &Model) -> Result<Condition, Vec<InputError>> {
    let attr = &c.when;
    let text: Vec<char> = attr.value.chars().collect();
    let mut errors = Vec::new();
    let mut ranges = Vec::new();
    let mut directions = Vec::new();
    for part in split_top_level(&text, 0..text.len(), Split::And) {
        let ops: Vec<usize> = depth_zero(&text, part.clone()).filter(|&i| matches!(text[i], '<' | '>')).collect();
        match ops.as_slice() {
            [op] => {
                let strict_end = if text.get(op + 1) == Some(&'=') { op + 2 } else { op + 1 };
                ranges.push(part.start..*op);
                ranges.push(strict_end..part.end);
                directions.push(if text[*op] == '>' { Direction::Rising } else { Direction::Falling });
            }
            [] => errors.push(InputError::new(
                attr.position(first_non_space(&text, part.clone())),
                format!(
                    "in When of event '{}' (\"{}\"): expected a comparison `a > b` or `a < b`, \
                     or comparisons joined by `and`",
                    c.name, attr.value
                ),
            )),
            [_, second, ..] => errors.push(InputError::new(
                attr.position(*second),
                format!(
                    "in When of event '{}' (\"{}\"): one comparison per part; join comparisons with `and`",
                    c.name, attr.value
                ),
            )),
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let exprs = compile(attr, &text, &ranges, model, &format!("When of event '{}'", c.name))?;
    Ok(Condition::Compiled { exprs: Box::new(exprs), directions, values: vec![0.0; ranges.len()] })
}

/// `Action`: `stop`, `log`, `set Obj.State[i] = expr`, separated by `;`.
fn actions(c: &EventConfig, model: &Model) -> Result<Vec<EventAction>, Vec<InputError>> {
    let attr = &c.action;
    let text: Vec<char> = attr.value.chars().collect();
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for (start, word, rest) in action_parts(&text) {
        let part_end = rest.end;
        let blank = |r: &std::ops::Range<usize>| text[r.clone()].iter().all(|c| c.is_whitespace());
        let at = attr.position(start);
        match word.as_str() {
            "stop" if blank(&rest) => out.push(EventAction::Stop),
            "log" if blank(&rest) => out.push(EventAction::Log),
            "set" => match set_action(c, attr, &text, rest, model) {
                Ok(a) => out.push(a),
                Err(mut e) => errors.append(&mut e),
            },
            "release" => match release_target(&text, rest.clone()) {
                Some((object, end, _)) => match release_action(model, &object, &end) {
                    Ok(a) => out.push(a),
                    Err(message) => errors.push(InputError::new(
                        attr.position(first_non_space(&text, rest)),
                        format!("in Action of event '{}': {message}", c.name),
                    )),
                },
                None => errors.push(InputError::new(
                    attr.position(first_non_space(&text, rest)),
                    format!("in Action of event '{}': expected `release Obj.End` (e.g. release Line.A)", c.name),
                )),
            },
            "stop" | "log" => errors.push(InputError::new(
                attr.position(first_non_space(&text, rest)),
                format!("in Action of event '{}': `{word}` takes nothing after it", c.name),
            )),
            _ => {
                let shown = if word.is_empty() { text[start..part_end].iter().collect::<String>() } else { word };
                errors.push(InputError::new(
                    at,
                    format!(
                        "in Action of event '{}': unknown action '{}'; expected stop, log, set or \
                         release (several separated by ';')",
                        c.name,
                        shown.trim()
                    ),
                ))
            }
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

/// The actions of an `Action` value, separated by `;`: where each starts, its keyword, and
/// the characters after the keyword.
fn action_parts(text: &[char]) -> impl Iterator<Item = (usize, String, std::ops::Range<usize>)> + '_ {
    split_top_level(text, 0..text.len(), Split::Semicolon).into_iter().map(move |part| {
        let start = first_non_space(text, part.clone());
        let word_end = (start..part.end).find(|&i| !text[i].is_ascii_alphabetic()).unwrap_or(part.end);
        (start, text[start..word_end].iter().collect(), word_end..part.end)
    })
}

/// `set Obj.State[i] = expr` (the characters after `set`).
fn set_action(
    c: &EventConfig,
    attr: &Attr,
    text: &[char],
    rest: std::ops::Range<usize>,
    model: &Model,
) -> Result<EventAction, Vec<InputError>> {
    let Some(eq) = rest.clone().find(|&i| text[i] == '=') else {
        let message = format!("in Action of event '{}': expected `set Obj.State[i] = expression`", c.name);
        return Err(vec![InputError::new(attr.position(rest.start), message)]);
    };
    let target_at = first_non_space(text, rest.start..eq);
    let target: String = text[target_at..eq].iter().collect::<String>().trim().to_string();
    let param = target.split_once('.').and_then(|(object, name)| {
        let k = model.object_index(object.trim())?;
        let name = name.trim();
        model.objects()[k].changeable_params().contains(&name).then(|| (object.trim().to_string(), name.to_string()))
    });
    let state = match param {
        Some(_) => None,
        None => Some(target_state(&target, attr.position(target_at), model).map_err(|e| vec![e])?),
    };
    let value = eq + 1..rest.end;
    let exprs = compile(attr, text, std::slice::from_ref(&value), model, &format!("Action of event '{}'", c.name))?;
    Ok(match (state, param) {
        (Some(state), _) => EventAction::Set { state, exprs: Box::new(exprs), target },
        (None, Some((object, param))) => {
            EventAction::SetParam { object, param, value: ParamValue::Compiled(Box::new(exprs)) }
        }
        (None, None) => unreachable!("a target is a state or a changeable parameter"),
    })
}

/// `Obj.End` after `release` in `text[rest]`: the object, the end and where the target
/// starts; None when it is not of that form.
fn release_target(text: &[char], rest: std::ops::Range<usize>) -> Option<(String, String, usize)> {
    let start = first_non_space(text, rest.clone());
    let target: String = text[start..rest.end].iter().collect();
    let (object, end) = target.trim().split_once('.')?;
    let ok = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_alphanumeric() || c == '_');
    (ok(object) && ok(end)).then(|| (object.to_string(), end.to_string(), start))
}

/// The action that parts end `end` of `object`, or why it cannot.
fn release_action(model: &Model, object: &str, end: &str) -> Result<EventAction, String> {
    let action = EventAction::Release { object: object.into(), end: end.into() };
    action.check_target(model)?;
    Ok(action)
}

/// The `release Obj.End` targets of every event's `Action`, with where each is written, so
/// that the ends get their state groups before the model is assembled.
pub(crate) fn release_targets(events: &[EventConfig]) -> Vec<(String, String, crate::config::Span)> {
    let mut out = Vec::new();
    for c in events {
        let text: Vec<char> = c.action.value.chars().collect();
        for (_, word, rest) in action_parts(&text) {
            if word != "release" {
                continue;
            }
            if let Some((object, end, at)) = release_target(&text, rest) {
                out.push((object, end, c.action.position(at)));
            }
        }
    }
    out
}

/// The one state `Obj.State` or `Obj.State[i]` names.
fn target_state(target: &str, at: crate::config::Span, model: &Model) -> Result<usize, InputError> {
    let (reference, index) = match target.split_once('[') {
        Some((r, i)) => (r.trim(), Some(i.trim_end_matches(']').trim())),
        None => (target, None),
    };
    let Some((object, name)) = reference.split_once('.') else {
        return Err(InputError::new(at, format!("'{target}' is not Obj.State or Obj.State[i]")));
    };
    let r = PortRef { object: object.to_string(), port: name.to_string(), span: at };
    let states = match model.select_states(&StateSelection::List(vec![r])) {
        Ok(s) => s,
        Err(mut e) => {
            let mut first = e.remove(0);
            first.message = format!("{}; `set` changes a state{}", first.message, changeable_hint(object, model));
            return Err(first);
        }
    };
    match (index, states.len()) {
        (None, 1) => Ok(states[0]),
        (None, w) => Err(InputError::new(at, format!("'{target}' has {w} components; set one: {target}[0] …"))),
        (Some(i), w) => match i.parse::<usize>() {
            Ok(i) if i < w => Ok(states[i]),
            _ => Err(InputError::new(at, format!("index '{i}' of '{reference}' must be a whole number below {w}"))),
        },
    }
}

/// The parameters of `object` that `set` may change, for an error message.
fn changeable_hint(object: &str, model: &Model) -> String {
    let Some(k) = model.object_index(object) else { return String::new() };
    let obj = &model.objects()[k];
    match obj.changeable_params() {
        [] => format!(" ('{object}' ({}) has no parameter that can change during a run)", obj.type_name()),
        names => format!(" or one of the parameters of '{object}' that can change: {}", names.join(", ")),
    }
}

/// Compile the character `ranges` of `text` (the value of `attr`) over the states and
/// outputs they name.
fn compile(
    attr: &Attr,
    text: &[char],
    ranges: &[std::ops::Range<usize>],
    model: &Model,
    context: &str,
) -> Result<ModelExprs, Vec<InputError>> {
    // Only the names inside the expressions (a `set`'s target is outside them).
    let found: Vec<_> = references(text).into_iter().filter(|f| ranges.iter().any(|r| r.contains(&f.start))).collect();
    let mut rewritten = text.to_vec();
    let mut inputs: Vec<FormulaInput> = Vec::new();
    let mut sources: Vec<Source> = Vec::new();
    let mut shown: Vec<(String, String)> = Vec::new();
    let mut ports: Vec<(usize, usize)> = Vec::new();
    let mut port_at: Vec<usize> = Vec::new();
    let mut port_values = 0usize;
    let mut errors = Vec::new();
    for f in &found {
        let span = attr.position(f.start);
        let written: String = text[f.start..f.start + f.len].iter().collect();
        let name = match shown.iter().position(|(w, _)| *w == written) {
            Some(k) => shown[k].1.clone(),
            None => {
                let r = PortRef { object: f.object.clone(), port: f.name.clone(), span };
                let source = match resolve(&r, model, &mut ports, &mut port_at, &mut port_values) {
                    Ok(s) => s,
                    Err(e) => {
                        errors.push(e);
                        continue;
                    }
                };
                let width = match (&source, f.norm) {
                    (_, true) => 1,
                    (Source::States(idx), false) => idx.len() as u32,
                    (Source::Port { width, .. }, false) => *width as u32,
                    (Source::Norm(_), false) => 1,
                };
                let source = if f.norm { Source::Norm(Box::new(source)) } else { source };
                let name = synthetic_name(inputs.len(), f.len);
                if name.len() > f.len {
                    let message = format!("in {context}: more than {} different names of this length", inputs.len());
                    errors.push(InputError::new(span, message));
                    continue;
                }
                inputs.push(FormulaInput { name: name.clone(), width });
                sources.push(source);
                shown.push((written.clone(), name.clone()));
                name
            }
        };
        for (k, c) in name.chars().enumerate() {
            rewritten[f.start + k] = c;
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let formulas = Formulas::compile(&rewritten, ranges, &inputs)
        .map_err(|errs| errs.into_iter().map(|e| expr_error(attr, context, e, &shown)).collect::<Vec<_>>())?;
    let n_inputs = inputs.iter().map(|i| i.width as usize).sum();
    Ok(ModelExprs { sources, ports, port_values: vec![0.0; port_values], u: vec![0.0; n_inputs], formulas })
}

/// A state group (or one state) or an output port called `r`.
fn resolve(
    r: &PortRef,
    model: &Model,
    ports: &mut Vec<(usize, usize)>,
    port_at: &mut Vec<usize>,
    total: &mut usize,
) -> Result<Source, InputError> {
    if let Ok(states) = model.select_states(&StateSelection::List(vec![r.clone()])) {
        return Ok(Source::States(states));
    }
    match model.select_outputs(std::slice::from_ref(r)) {
        Ok((selected, _)) => {
            let port = selected[0];
            let width = model.objects()[port.0].outputs()[port.1].width;
            let at = match ports.iter().position(|q| *q == port) {
                Some(k) => port_at[k],
                None => {
                    let at = *total;
                    ports.push(port);
                    port_at.push(at);
                    *total += width;
                    at
                }
            };
            Ok(Source::Port { at, width })
        }
        Err(mut e) => {
            let Some(obj) = model.objects().iter().find(|o| o.name() == r.object) else {
                // An unknown object: the lookup's message, with its suggestion.
                return Err(e.remove(0));
            };
            let states: Vec<&str> = obj.states().iter().map(|s| s.name.as_str()).collect();
            let outputs: Vec<&str> = obj.outputs().iter().map(|s| s.name.as_str()).collect();
            let names: Vec<&str> = states.iter().chain(&outputs).copied().collect();
            let hint = crate::config::diag::did_you_mean(&r.port, &names);
            let list = |names: &[&str]| if names.is_empty() { "none".to_string() } else { names.join(", ") };
            let message = format!(
                "'{}' has no state or output '{}'{hint} (states: {}; outputs: {})",
                r.object,
                r.port,
                list(&states),
                list(&outputs)
            );
            Err(InputError::new(r.span, message))
        }
    }
}

/// An identifier of exactly `len` characters for input `k` (the reference it replaces keeps
/// its place, so error positions stay those of the file).
fn synthetic_name(k: usize, len: usize) -> String {
    let mut name = String::from("_");
    let mut k = k;
    loop {
        name.push((b'a' + (k % 26) as u8) as char);
        k /= 26;
        if k == 0 {
            break;
        }
    }
    while name.len() < len {
        name.push('_');
    }
    name
}

fn expr_error(attr: &Attr, context: &str, e: ExprError, shown: &[(String, String)]) -> InputError {
    let mut message =
        format!("in {context} (\"{}\"): {} at character {}{}", attr.value, e.message, e.offset + 1, e.hint);
    for (written, name) in shown {
        message = message.replace(name.as_str(), written.split('[').next().unwrap_or(written));
    }
    InputError::new(attr.position(e.offset), message)
}

/// `Obj.Name` and `norm(Obj.Name)` in `text`, left to right.
fn references(text: &[char]) -> Vec<Found> {
    let ident_start = |c: char| c.is_ascii_alphabetic() || c == '_';
    let ident_char = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let ident_end = |mut i: usize| {
        while i < text.len() && ident_char(text[i]) {
            i += 1;
        }
        i
    };
    let mut out: Vec<Found> = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if !ident_start(text[i]) || (i > 0 && (ident_char(text[i - 1]) || text[i - 1] == '.')) {
            i += 1;
            continue;
        }
        let a_end = ident_end(i);
        if a_end < text.len() && text[a_end] == '.' && a_end + 1 < text.len() && ident_start(text[a_end + 1]) {
            let b_end = ident_end(a_end + 1);
            let object: String = text[i..a_end].iter().collect();
            let name: String = text[a_end + 1..b_end].iter().collect();
            // norm(Obj.Name): the call and its argument become one input.
            let open = (0..i).rev().find(|&j| !text[j].is_whitespace());
            let close = (b_end..text.len()).find(|&j| !text[j].is_whitespace());
            if let (Some(o), Some(c)) = (open, close) {
                if text[o] == '(' && text[c] == ')' && o >= 4 && text[o - 4..o].iter().collect::<String>() == "norm" {
                    out.push(Found { start: o - 4, len: c + 1 - (o - 4), object, name, norm: true });
                    i = c + 1;
                    continue;
                }
            }
            out.push(Found { start: i, len: b_end - i, object, name, norm: false });
            i = b_end;
        } else {
            i = a_end;
        }
    }
    out
}

#[derive(Clone, Copy, PartialEq)]
enum Split {
    And,
    Semicolon,
}

/// The parts of `range` between separators at parenthesis depth 0.
fn split_top_level(text: &[char], range: std::ops::Range<usize>, sep: Split) -> Vec<std::ops::Range<usize>> {
    let mut parts = Vec::new();
    let mut start = range.start;
    let mut i = range.start;
    let mut depth = 0i32;
    while i < range.end {
        match text[i] {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            ';' if depth == 0 && sep == Split::Semicolon => {
                parts.push(start..i);
                start = i + 1;
            }
            'a' if depth == 0 && sep == Split::And && is_word(text, i, "and") => {
                parts.push(start..i);
                start = i + 3;
                i += 3;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    parts.push(start..range.end);
    if sep == Split::Semicolon {
        // A trailing `;` leaves nothing after it.
        parts.retain(|r| text[r.clone()].iter().any(|c| !c.is_whitespace()));
    }
    parts
}

/// Whether `word` stands alone at `i` (not part of a longer identifier or a reference).
fn is_word(text: &[char], i: usize, word: &str) -> bool {
    let n = word.len();
    let boundary = |c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '.');
    i + n <= text.len()
        && text[i..i + n].iter().copied().eq(word.chars())
        && (i == 0 || boundary(text[i - 1]))
        && (i + n == text.len() || boundary(text[i + n]))
}

/// The positions in `range` at parenthesis depth 0.
fn depth_zero(text: &[char], range: std::ops::Range<usize>) -> impl Iterator<Item = usize> + '_ {
    let mut depth = 0i32;
    range.filter(move |&i| {
        match text[i] {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            _ => {}
        }
        depth == 0
    })
}

fn first_non_space(text: &[char], range: std::ops::Range<usize>) -> usize {
    let end = range.end;
    range.into_iter().find(|&i| !text[i].is_whitespace()).unwrap_or(end)
}
