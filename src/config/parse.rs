//! The FhSim input surface: `<Contents>` and everything below it, element by element.
//! Reads what each element says; the cross-element rules (backend resolution, the
//! Jacobian/linear-solver table) are in `validate`.

use std::collections::HashMap;

use super::diag::{did_you_mean, is_identifier, split_port_ref, Ctx};
use super::overrides::Overrides;
use super::times::{split_items, trim_with_offset};
use super::types::*;
use super::validate::{self, IntegratorRaw, JacobianRaw, LinearSolverRaw, NewtonRaw, StepControlRaw};
use super::xml::{self, LineIndex, XAttr, XElement};

/// Parses and validates a whole input file, collecting every error it can find; the errors
/// come back sorted by position.
pub fn parse_str(text: &str) -> Result<SimConfig, Vec<InputError>> {
    parse_str_with(text, &Overrides::default())
}

/// [`parse_str`] with `overrides` applied to the document's `<Integrator>` before it is
/// read. Errors about an overridden attribute have no position (line 0).
pub fn parse_str_with(text: &str, overrides: &Overrides) -> Result<SimConfig, Vec<InputError>> {
    let lines = LineIndex::new(text);
    let mut cx = Ctx::new(&lines);
    let mut root = xml::parse_tree(&lines, &mut cx.errors);
    if let Some(root) = &mut root {
        overrides.apply(root);
    }
    let config = match &root {
        Some(root) => contents(&mut cx, root),
        None => None,
    };
    match config {
        Some(mut config) if cx.errors.is_empty() => {
            cx.warnings.sort_by_key(|w| w.span);
            config.warnings = cx.warnings;
            Ok(config)
        }
        _ => {
            if cx.errors.is_empty() {
                // Unreachable by construction (every `None` above pushes an error); kept so
                // that a future slip cannot turn into an `Err` with nothing to print.
                cx.err(Span { line: 1, col: 1 }, "the input could not be read");
            }
            cx.errors.sort_by_key(|e| e.span);
            Err(cx.errors)
        }
    }
}

const ONCE: bool = false;
pub(super) const MANY: bool = true;

fn child<'e>(el: &'e XElement, name: &str) -> Option<&'e XElement> {
    el.children.iter().find(|c| c.name == name)
}

pub(super) fn children<'e>(el: &'e XElement, name: &'e str) -> impl Iterator<Item = &'e XElement> + 'e {
    el.children.iter().filter(move |c| c.name == name)
}

fn contents(cx: &mut Ctx<'_>, root: &XElement) -> Option<SimConfig> {
    if root.name != "Contents" {
        cx.err(
            root.span,
            format!(
                "the root element must be <Contents>, found <{}>{}",
                root.name,
                did_you_mean(&root.name, &["Contents"])
            ),
        );
        return None;
    }
    cx.check_attrs(root, &[]);
    cx.check_children(
        root,
        &[
            ("OBJECTS", ONCE),
            ("INTERCONNECTIONS", ONCE),
            ("INITIALIZATION", ONCE),
            ("SIMULATION", ONCE),
            ("OBSERVERS", ONCE),
            ("EVENTS", ONCE),
        ],
    );
    let objects = match child(root, "OBJECTS") {
        Some(el) => objects(cx, el),
        None => {
            cx.err(root.span, "missing <OBJECTS> in <Contents>");
            Vec::new()
        }
    };
    let connections = child(root, "INTERCONNECTIONS").map_or_else(Vec::new, |el| connections(cx, el));
    let initial_conditions = child(root, "INITIALIZATION").map_or_else(Vec::new, |el| initialization(cx, el));
    let simulation = match child(root, "SIMULATION") {
        Some(el) => simulation(cx, el),
        None => {
            cx.err(root.span, "missing <SIMULATION> in <Contents>");
            (None, None)
        }
    };
    let observers =
        child(root, "OBSERVERS").map_or_else(Vec::new, |el| super::observers::observers(cx, el, simulation.0.as_ref()));
    let events = child(root, "EVENTS").map_or_else(Vec::new, |el| super::events::events(cx, el));
    let (Some(timing), Some(integrator)) = simulation else {
        return None;
    };
    Some(SimConfig {
        objects,
        connections,
        initial_conditions,
        timing,
        integrator,
        observers,
        events,
        warnings: Vec::new(),
        data_files: Default::default(),
    })
}

// ---------------------------------------------------------------------------------------
// <OBJECTS>

fn objects(cx: &mut Ctx<'_>, el: &XElement) -> Vec<ObjectConfig> {
    cx.check_attrs(el, &[]);
    cx.check_children(el, &[("Lib", MANY)]);
    let mut out: Vec<ObjectConfig> = Vec::new();
    let mut seen: HashMap<String, Span> = HashMap::new();
    for lib in children(el, "Lib") {
        let lib_name = cx.required(lib, "LibName");
        let sim_object = cx.required(lib, "SimObject");
        let name = cx.required(lib, "Name");
        let (Some(lib_name), Some(sim_object), Some(name)) = (lib_name, sim_object, name) else {
            continue;
        };
        let n = name.attr.value.trim();
        if !is_identifier(n) {
            cx.bad_value("Lib", name, "an object name must be an identifier (letters, digits, '_', '-'; no '.')");
            continue;
        }
        if let Some(first) = seen.get(n) {
            let message = format!("duplicate object name '{n}' (first defined at {first})");
            cx.err(name.attr.value_span, message);
            continue;
        }
        seen.insert(n.to_string(), name.attr.value_span);
        let explicit = lib
            .attr("Treatment")
            .and_then(|a| cx.keyword("Lib", a, &[("implicit", false), ("explicit", true)]))
            .unwrap_or(false);
        out.push(ObjectConfig {
            lib_name: lib_name.attr.value.trim().to_string(),
            lib_name_span: lib_name.attr.value_span,
            sim_object: sim_object.attr.value.trim().to_string(),
            sim_object_span: sim_object.attr.value_span,
            name: n.to_string(),
            name_span: name.attr.value_span,
            span: lib.span,
            explicit,
            params: lib
                .attrs
                .iter()
                .filter(|a| !matches!(a.attr.name.as_str(), "LibName" | "SimObject" | "Name" | "Treatment"))
                .map(|a| a.attr.clone())
                .collect(),
            children: lib.children.iter().map(XElement::to_element).collect(),
        });
    }
    out
}

// ---------------------------------------------------------------------------------------
// <INTERCONNECTIONS>, <INITIALIZATION>

/// An attribute name `Obj.Port`, or an error naming what it should be.
fn name_port_ref(cx: &mut Ctx<'_>, a: &XAttr, what: &str, example: &str) -> Option<PortRef> {
    match split_port_ref(a.attr.name.trim()) {
        Some((object, port)) => Some(PortRef { object: object.to_string(), port: port.to_string(), span: a.attr.span }),
        None => {
            let message = format!(
                "'{}' is not a valid {what}: expected Object.{example} (identifiers joined by one '.')",
                a.attr.name
            );
            cx.err(a.attr.span, message);
            None
        }
    }
}

fn connections(cx: &mut Ctx<'_>, el: &XElement) -> Vec<ConnectionConfig> {
    cx.check_attrs(el, &[]);
    cx.check_children(el, &[("Connection", MANY)]);
    let mut out = Vec::new();
    let mut seen: HashMap<(String, String), Span> = HashMap::new();
    for conn in children(el, "Connection") {
        cx.check_children(conn, &[]);
        for a in &conn.attrs {
            let input = name_port_ref(cx, a, "connection target", "Input");
            let source = source(cx, a);
            let (Some(input), Some(source)) = (input, source) else {
                continue;
            };
            let key = (input.object.clone(), input.port.clone());
            if let Some(first) = seen.get(&key) {
                let message = format!("input '{}.{}' is connected twice (first at {first})", input.object, input.port);
                cx.err(a.attr.span, message);
                continue;
            }
            seen.insert(key, a.attr.span);
            out.push(ConnectionConfig { input, source, source_span: a.attr.value_span });
        }
    }
    out
}

/// A connection's right-hand side: `A.P + B.Q` or `10,0,0`.
fn source(cx: &mut Ctx<'_>, a: &XAttr) -> Option<Source> {
    let v = a.attr.value.as_str();
    let first = v.trim_start().chars().next();
    match first {
        None => {
            let message = format!(
                "empty source for connection '{}': expected an output \"Obj.Output\", a sum \"A.Out + B.Out\" or numbers \"10,0,0\"",
                a.attr.name
            );
            cx.err(a.attr.value_span, message);
            None
        }
        Some(c) if c.is_alphabetic() || c == '_' => {
            let mut refs = Vec::new();
            let mut ok = true;
            for (off, term) in split_items(v, '+') {
                let (lead, t) = trim_with_offset(term);
                let at = xml::value_pos(cx.lines, a, off + lead);
                match split_port_ref(t) {
                    Some((object, port)) => {
                        refs.push(PortRef { object: object.to_string(), port: port.to_string(), span: at })
                    }
                    None => {
                        ok = false;
                        let message = if t.is_empty() {
                            format!("empty term in the sum \"{v}\" of connection '{}'", a.attr.name)
                        } else {
                            format!(
                                "'{t}' in connection '{}' is not an output: expected Object.Output (a sum is \"A.Out + B.Out\", a constant \"10,0,0\")",
                                a.attr.name
                            )
                        };
                        cx.err(at, message);
                    }
                }
            }
            ok.then_some(Source::Sum(refs))
        }
        Some(_) => cx.number_list("Connection", a).map(Source::Constant),
    }
}

fn initialization(cx: &mut Ctx<'_>, el: &XElement) -> Vec<InitialConditionConfig> {
    cx.check_attrs(el, &[]);
    cx.check_children(el, &[("InitialCondition", MANY)]);
    let mut out = Vec::new();
    let mut seen: HashMap<(String, String), Span> = HashMap::new();
    for ic in children(el, "InitialCondition") {
        cx.check_children(ic, &[]);
        for a in &ic.attrs {
            let state = name_port_ref(cx, a, "initial condition", "State");
            let values = cx.number_list("InitialCondition", a);
            let (Some(state), Some(values)) = (state, values) else {
                continue;
            };
            let key = (state.object.clone(), state.port.clone());
            if let Some(first) = seen.get(&key) {
                let message =
                    format!("initial condition for '{}.{}' given twice (first at {first})", state.object, state.port);
                cx.err(a.attr.span, message);
                continue;
            }
            seen.insert(key, a.attr.span);
            out.push(InitialConditionConfig { state, values, value_span: a.attr.value_span });
        }
    }
    out
}

// ---------------------------------------------------------------------------------------
// <SIMULATION>

fn simulation(cx: &mut Ctx<'_>, el: &XElement) -> (Option<Timing>, Option<IntegratorConfig>) {
    cx.check_attrs(el, &[]);
    cx.check_children(el, &[("Timing", ONCE), ("Integrator", ONCE)]);
    let timing = match child(el, "Timing") {
        Some(t) => timing(cx, t),
        None => {
            cx.err(el.span, "missing <Timing TEnd=\"…\"/> in <SIMULATION>");
            None
        }
    };
    let integrator = match child(el, "Integrator") {
        Some(i) => integrator(cx, i),
        None => {
            cx.err(el.span, "missing <Integrator Method=\"…\"> in <SIMULATION>");
            None
        }
    };
    (timing, integrator)
}

fn timing(cx: &mut Ctx<'_>, el: &XElement) -> Option<Timing> {
    cx.check_attrs(el, &["TStart", "TEnd"]);
    cx.check_children(el, &[]);
    let t_start = match el.attr("TStart") {
        Some(a) => cx.real("Timing", a),
        None => Some(0.0),
    };
    let end_attr = cx.required(el, "TEnd")?;
    let t_end = cx.real("Timing", end_attr)?;
    let t_start = t_start?;
    if t_end <= t_start {
        cx.bad_value("Timing", end_attr, format!("TEnd must be greater than TStart ({t_start})"));
        return None;
    }
    Some(Timing { t_start, t_end, span: el.span })
}

const METHODS: &[(&str, Method)] = &[
    ("BDF", Method::Bdf),
    ("DIRK", Method::Dirk),
    ("ARK", Method::Ark),
    ("ERK", Method::Erk),
    ("BackwardEuler_i", Method::BackwardEulerI),
];

fn integrator(cx: &mut Ctx<'_>, el: &XElement) -> Option<IntegratorConfig> {
    cx.check_attrs(el, &["Method", "Defaults", "Pow"]);
    cx.check_children(
        el,
        &[
            ("Jacobian", ONCE),
            ("LinearSolver", ONCE),
            ("StepControl", ONCE),
            ("Tolerances", ONCE),
            ("Newton", ONCE),
            ("SundialsExtra", ONCE),
            ("Diagnostics", ONCE),
        ],
    );
    let method_attr = cx.required(el, "Method");
    let method = method_attr.and_then(|a| cx.keyword("Integrator", a, METHODS));
    let rk_defaults = match el.attr("Defaults") {
        None => RkDefaults::Fhsim,
        Some(a) => {
            let value = cx.keyword(
                "Integrator",
                a,
                &[
                    ("fhsim", RkDefaults::Fhsim),
                    ("SUNDIALS-7.3", RkDefaults::Sundials73),
                    ("SUNDIALS-6.4.1", RkDefaults::Sundials641),
                ],
            );
            if let Some(m @ Method::BackwardEulerI) = method {
                cx.err(
                    a.attr.span,
                    format!(
                        "<Integrator Defaults> selects the defaults of the Runge–Kutta methods (DIRK, ARK, ERK) and of BDF; Method=\"{}\" has its own",
                        m.keyword()
                    ),
                );
            }
            value.unwrap_or_default()
        }
    };
    let pow = match el.attr("Pow") {
        None => crate::math::Pow::Portable,
        Some(a) => cx
            .keyword(
                "Integrator",
                a,
                &[("portable", crate::math::Pow::Portable), ("platform", crate::math::Pow::Platform)],
            )
            .unwrap_or_default(),
    };
    if let (Some(a), Some(Method::BackwardEulerI)) = (el.attr("Pow"), method) {
        cx.warn(
            a.attr.span,
            "<Integrator Pow> has no effect on Method=\"BackwardEuler_i\" (fixed step: no step-size controller calls pow)",
        );
    }
    let jacobian = jacobian(cx, child(el, "Jacobian"), el.span);
    let linear_solver = linear_solver(cx, child(el, "LinearSolver"), el.span);
    let step_control = step_control(cx, child(el, "StepControl"), el.span);
    let tolerances = tolerances(cx, child(el, "Tolerances"), el.span);
    let newton = newton(cx, child(el, "Newton"), el.span);
    let extra_el = child(el, "SundialsExtra");
    let sundials_extra = match (extra_el, method) {
        (Some(x), Some(Method::BackwardEulerI)) => {
            cx.err(
                x.span,
                "<SundialsExtra> applies to the SUNDIALS methods (BDF, DIRK, ARK, ERK) only; Method=\"BackwardEuler_i\" runs on the Engine backend",
            );
            Vec::new()
        }
        (Some(x), m) => super::extra::sundials_extra(cx, x, m),
        (None, _) => Vec::new(),
    };
    let diagnostics = diagnostics(cx, child(el, "Diagnostics"), el.span);
    let raw = IntegratorRaw {
        el,
        method,
        method_span: method_attr.map_or(el.span, |a| a.attr.value_span),
        rk_defaults,
        pow,
        jacobian,
        linear_solver,
        step_control,
        tolerances,
        newton,
        sundials_extra,
        diagnostics,
    };
    validate::integrator(cx, raw)
}

fn jacobian<'e>(cx: &mut Ctx<'_>, el: Option<&'e XElement>, parent: Span) -> Option<JacobianRaw<'e>> {
    let Some(el) = el else {
        let config = JacobianConfig { ty: JacobianType::Dense, policy: JacobianPolicy::Auto, span: parent };
        return Some(JacobianRaw { config, ty_attr: None, policy_attr: None });
    };
    cx.check_attrs(el, &["Type", "Policy"]);
    cx.check_children(el, &[]);
    let ty = match el.attr("Type") {
        Some(a) => cx.keyword(
            "Jacobian",
            a,
            &[
                ("auto", JacobianType::Dense),
                ("dense", JacobianType::Dense),
                ("band", JacobianType::Band),
                ("sparse", JacobianType::Sparse),
                ("none", JacobianType::None),
            ],
        ),
        None => Some(JacobianType::Dense),
    };
    let policy_attr = el.attr("Policy");
    let policy = match policy_attr {
        Some(a) => cx.keyword(
            "Jacobian",
            a,
            &[("auto", JacobianPolicy::Auto), ("analytical", JacobianPolicy::Analytical), ("fd", JacobianPolicy::Fd)],
        ),
        None => Some(JacobianPolicy::Auto),
    };
    let config = JacobianConfig { ty: ty?, policy: policy?, span: el.span };
    Some(JacobianRaw { config, ty_attr: el.attr("Type"), policy_attr })
}

const LINEAR_SOLVER_ATTRS: &[&str] = &[
    "Type",
    "NonlinearSolver",
    "BandUpper",
    "BandLower",
    "MaxIter",
    "Tol",
    "Restart",
    "Preconditioner",
    "Ordering",
    "FillFactor",
    "DropTol",
];

const LINEAR_SOLVER_TYPES: &[(&str, LinearSolverType)] = &[
    ("auto", LinearSolverType::Auto),
    ("dense", LinearSolverType::Dense),
    ("sparse", LinearSolverType::Sparse),
    ("band", LinearSolverType::Band),
    ("iterative", LinearSolverType::Iterative),
    ("iterative_gmres", LinearSolverType::IterativeGmres),
    ("block_tridiagonal", LinearSolverType::BlockTridiagonal),
    ("near_tridiagonal", LinearSolverType::NearTridiagonal),
    ("component", LinearSolverType::Component),
    ("SPGMR", LinearSolverType::Spgmr),
];

const PRECONDITIONERS: &[(&str, Preconditioner)] = &[
    ("auto", Preconditioner::Auto),
    ("none", Preconditioner::None),
    ("jacobi", Preconditioner::Jacobi),
    ("block_tridiagonal", Preconditioner::BlockTridiagonal),
    ("near_tridiagonal", Preconditioner::NearTridiagonal),
    ("component", Preconditioner::Component),
    ("iterative", Preconditioner::Iterative),
    ("iterative_gmres", Preconditioner::IterativeGmres),
];

const ORDERINGS: &[(&str, Ordering)] =
    &[("nd", Ordering::NestedDissection), ("colamd", Ordering::Colamd), ("natural", Ordering::Natural)];

const NONLINEAR: &[(&str, NonlinearSolverKind)] =
    &[("newton", NonlinearSolverKind::Newton), ("fixed_point", NonlinearSolverKind::FixedPoint)];

/// Reads an optional attribute with `read`, clearing `ok` when it is present but invalid.
fn optional<'e, T>(
    cx: &mut Ctx<'_>,
    a: Option<&'e XAttr>,
    ok: &mut bool,
    read: impl FnOnce(&mut Ctx<'_>, &XAttr) -> Option<T>,
) -> Option<(T, &'e XAttr)> {
    let a = a?;
    let v = read(cx, a);
    *ok &= v.is_some();
    v.map(|v| (v, a))
}

fn linear_solver<'e>(cx: &mut Ctx<'_>, el: Option<&'e XElement>, parent: Span) -> Option<LinearSolverRaw<'e>> {
    let Some(el) = el else {
        return Some(LinearSolverRaw::absent(parent));
    };
    let mut allowed = LINEAR_SOLVER_ATTRS.to_vec();
    for removed in ["GsSweeps", "GsSymmetric"] {
        if let Some(a) = el.attr(removed) {
            allowed.push(removed);
            cx.err(
                a.attr.span,
                format!(
                    "<LinearSolver {removed}> was removed: components are by construction uncoupled, so the block Gauss-Seidel fallback it tuned no longer exists; delete the attribute"
                ),
            );
        }
    }
    cx.check_attrs(el, &allowed);
    cx.check_children(el, &[]);
    let mut ok = true;
    let ok = &mut ok;
    let el_name = "LinearSolver";
    let band_upper = optional(cx, el.attr("BandUpper"), ok, |cx, a| cx.non_negative_int(el_name, a));
    let band_lower = optional(cx, el.attr("BandLower"), ok, |cx, a| cx.non_negative_int(el_name, a));
    let max_iter = optional(cx, el.attr("MaxIter"), ok, |cx, a| cx.positive_int(el_name, a));
    let restart = optional(cx, el.attr("Restart"), ok, |cx, a| cx.positive_int(el_name, a));
    let tol = optional(cx, el.attr("Tol"), ok, |cx, a| cx.positive_real(el_name, a));
    let fill_factor = optional(cx, el.attr("FillFactor"), ok, |cx, a| cx.positive_real(el_name, a));
    let drop_tol = optional(cx, el.attr("DropTol"), ok, |cx, a| cx.non_negative_real(el_name, a));
    let ty_attr = el.attr("Type");
    let prec_attr = el.attr("Preconditioner");
    let ordering_attr = el.attr("Ordering");
    let ty = optional(cx, ty_attr, ok, |cx, a| cx.keyword(el_name, a, LINEAR_SOLVER_TYPES)).map(|(t, _)| t);
    let preconditioner = optional(cx, prec_attr, ok, |cx, a| cx.keyword(el_name, a, PRECONDITIONERS)).map(|(p, _)| p);
    let ordering = optional(cx, ordering_attr, ok, |cx, a| cx.keyword(el_name, a, ORDERINGS)).map(|(o, _)| o);
    let nonlinear = optional(cx, el.attr("NonlinearSolver"), ok, |cx, a| cx.keyword(el_name, a, NONLINEAR))
        .map_or(NonlinearSolverKind::Newton, |(n, _)| n);
    if !*ok {
        return None;
    }
    Some(LinearSolverRaw {
        span: el.span,
        ty,
        ty_attr,
        preconditioner,
        prec_attr,
        nonlinear,
        ordering,
        ordering_attr,
        band_upper,
        band_lower,
        max_iter,
        restart,
        tol,
        fill_factor,
        drop_tol,
    })
}

fn step_control<'e>(cx: &mut Ctx<'_>, el: Option<&'e XElement>, parent: Span) -> Option<StepControlRaw<'e>> {
    let Some(el) = el else {
        return Some(StepControlRaw { config: StepControl { span: parent, ..Default::default() }, el: None });
    };
    cx.check_attrs(el, &["FixedStep", "StepMin", "StepMax", "Step0", "MaxSteps"]);
    cx.check_children(el, &[]);
    let mut ok = true;
    let mut real = |cx: &mut Ctx<'_>, name: &str| {
        let a = el.attr(name)?;
        let v = cx.positive_real("StepControl", a);
        ok &= v.is_some();
        v
    };
    let fixed_step = real(cx, "FixedStep");
    let step_min = real(cx, "StepMin");
    let step_max = real(cx, "StepMax");
    let step0 = real(cx, "Step0");
    let max_steps = match el.attr("MaxSteps") {
        Some(a) => {
            let v = cx.int_in("StepControl", a, 1, i64::MAX).map(|v| v as u64);
            ok &= v.is_some();
            v
        }
        None => None,
    };
    if let (Some(lo), Some(hi), Some(a)) = (step_min, step_max, el.attr("StepMin")) {
        if lo > hi {
            cx.bad_value("StepControl", a, format!("StepMin must not exceed StepMax ({hi})"));
            ok = false;
        }
    }
    ok.then_some(StepControlRaw {
        config: StepControl { fixed_step, step_min, step_max, step0, max_steps, span: el.span },
        el: Some(el),
    })
}

fn tolerances(cx: &mut Ctx<'_>, el: Option<&XElement>, parent: Span) -> Option<Tolerances> {
    let Some(el) = el else {
        return Some(Tolerances {
            rel_tol: Tolerances::DEFAULT_REL_TOL,
            abs_tol: Tolerances::DEFAULT_ABS_TOL,
            per_state: Vec::new(),
            span: parent,
        });
    };
    cx.check_attrs(el, &["RelTol", "AbsTol"]);
    cx.check_children(el, &[("AbsTol", MANY)]);
    let rel_tol = el.attr("RelTol").map_or(Some(Tolerances::DEFAULT_REL_TOL), |a| cx.positive_real("Tolerances", a));
    let abs_tol = el.attr("AbsTol").map_or(Some(Tolerances::DEFAULT_ABS_TOL), |a| cx.positive_real("Tolerances", a));
    let mut per_state = Vec::new();
    let mut ok = true;
    let mut seen: HashMap<(String, String), Span> = HashMap::new();
    for entry in children(el, "AbsTol") {
        cx.check_children(entry, &[]);
        for a in &entry.attrs {
            let state = name_port_ref(cx, a, "per-state tolerance", "State");
            let value = cx.positive_real("AbsTol", a);
            let (Some(state), Some(value)) = (state, value) else {
                ok = false;
                continue;
            };
            let key = (state.object.clone(), state.port.clone());
            if let Some(first) = seen.insert(key, a.attr.span) {
                let message =
                    format!("absolute tolerance for '{}.{}' given twice (first at {first})", state.object, state.port);
                cx.err(a.attr.span, message);
                ok = false;
                continue;
            }
            per_state.push(AbsTolEntry { state, value });
        }
    }
    let (rel_tol, abs_tol) = (rel_tol?, abs_tol?);
    ok.then_some(Tolerances { rel_tol, abs_tol, per_state, span: el.span })
}

fn newton(cx: &mut Ctx<'_>, el: Option<&XElement>, parent: Span) -> Option<NewtonRaw> {
    let Some(el) = el else {
        let config = NewtonConfig { max_iters: 10, tol: 1e-10, span: parent };
        return Some(NewtonRaw { config, present: false });
    };
    cx.check_attrs(el, &["MaxIters", "Tol"]);
    cx.check_children(el, &[]);
    let max_iters = el.attr("MaxIters").map_or(Some(10), |a| cx.positive_int("Newton", a));
    let tol = el.attr("Tol").map_or(Some(1e-10), |a| cx.positive_real("Newton", a));
    let config = NewtonConfig { max_iters: max_iters?, tol: tol?, span: el.span };
    Some(NewtonRaw { config, present: true })
}

fn diagnostics(cx: &mut Ctx<'_>, el: Option<&XElement>, parent: Span) -> Option<Diagnostics> {
    let Some(el) = el else {
        return Some(Diagnostics { span: parent, ..Default::default() });
    };
    cx.check_attrs(el, &[]);
    cx.check_children(el, &[("Triggers", ONCE), ("Settings", ONCE)]);
    let mut ok = true;
    let mut once = false;
    if let Some(t) = child(el, "Triggers") {
        cx.check_attrs(t, &["Once"]);
        cx.check_children(t, &[]);
        if let Some(a) = t.attr("Once") {
            match cx.keyword("Triggers", a, &[("true", true), ("false", false)]) {
                Some(v) => once = v,
                None => ok = false,
            }
        }
    }
    let mut jacobian_verify = None;
    let mut sparsity_log = false;
    if let Some(s) = child(el, "Settings") {
        cx.check_attrs(s, &[]);
        cx.check_children(s, &[("JacobianVerify", ONCE), ("SparsityLog", ONCE)]);
        if let Some(j) = child(s, "JacobianVerify") {
            cx.check_attrs(j, &["Tol"]);
            cx.check_children(j, &[]);
            match j.attr("Tol").map_or(Some(1e-6), |a| cx.positive_real("JacobianVerify", a)) {
                Some(tol) => jacobian_verify = Some(JacobianVerifyConfig { tol, span: j.span }),
                None => ok = false,
            }
        }
        if let Some(l) = child(s, "SparsityLog") {
            cx.check_attrs(l, &[]);
            cx.check_children(l, &[]);
            sparsity_log = true;
        }
    }
    ok.then_some(Diagnostics { once, jacobian_verify, sparsity_log, span: el.span })
}
