//! From a validated configuration to a runnable simulation: build the objects, assemble the
//! model, choose the linear solver, construct the integrator. The one place that maps
//! configuration terms onto the layers below (which never see XML).

use super::{sundials, RunInfo, DEFAULT_MAX_STEPS};
use crate::config::ObjectConfig;
use crate::config::{
    Backend, InputError, JacobianPolicy, LinearSolverType, Method, NonlinearSolverKind, Ordering, SimConfig, Span,
    Warning,
};
use crate::integrate::backward_euler::{BackwardEuler, BackwardEulerOptions};
use crate::integrate::Integrator;
use crate::linalg::factory::{build_engine_solver, BuildError, SolverChoice, SparseOrderingChoice};
use crate::model::{InitialStateCache, Model, ModelSpec};
use crate::objects::environment::Environment;
use crate::objects::registry::BASE;
use crate::objects::{Registry, SimObject};

/// The objects of a model with where each was declared.
pub(crate) struct BuiltObjects {
    pub objects: Vec<Box<dyn SimObject>>,
    /// The `<Lib>` spans (0:0 for objects built in code).
    pub spans: Vec<Span>,
    /// `Treatment="explicit"` per object.
    pub explicit: Vec<bool>,
}

/// Whether `<Lib>` element `o` is the model's `Environment` (not a SimObject: it carries no
/// state and is read by the objects as they are built).
fn is_environment(o: &ObjectConfig) -> bool {
    o.lib_name == BASE && o.sim_object == Environment::TYPE_NAME
}

/// The model's environment: its `<Lib SimObject="Environment">` (at most one), or the defaults.
pub(crate) fn environment(cfg: &SimConfig) -> Result<Environment, Vec<InputError>> {
    let mut found = cfg.objects.iter().filter(|o| is_environment(o));
    let Some(first) = found.next() else { return Ok(Environment::default()) };
    if let Some(second) = found.next() {
        let msg = format!(
            "a model has one Environment; '{}' at {} is the first (merge their parameters into one)",
            first.name, first.span
        );
        return Err(vec![InputError::new(second.sim_object_span, msg)]);
    }
    Environment::from_config_with(first, &cfg.data_files)
}

/// Build the objects of `cfg` with the registry's constructors; every error is collected.
pub(crate) fn build_objects(cfg: &SimConfig, registry: &Registry) -> Result<BuiltObjects, Vec<InputError>> {
    let env = environment(cfg)?;
    let mut errors = Vec::new();
    let mut objects = Vec::new();
    let lib = || cfg.objects.iter().filter(|o| !is_environment(o));
    for o in lib() {
        match registry.build(o, &env) {
            Ok(obj) => objects.push(obj),
            Err(mut e) => errors.append(&mut e),
        }
    }
    // An end that an event releases gets its state group before assembly; an unknown object
    // is reported where the action is compiled.
    if errors.is_empty() {
        for (object, end, span) in super::event_config::release_targets(&cfg.events) {
            if let Some(o) = objects.iter_mut().find(|o| o.name() == object) {
                if let Err(e) = o.allow_release(&end) {
                    errors.push(InputError::new(span, e));
                }
            }
        }
    }
    if !errors.is_empty() {
        errors.sort_by_key(|e| e.span);
        return Err(errors);
    }
    Ok(BuiltObjects { objects, spans: lib().map(|o| o.span).collect(), explicit: lib().map(|o| o.explicit).collect() })
}

/// Check the objects' parameters, then wire them with `cfg`'s connections and initial
/// conditions.
pub(crate) fn assemble_model(
    built: BuiltObjects,
    cfg: &SimConfig,
    policy: JacobianPolicy,
    initial_states: Option<&InitialStateCache>,
) -> Result<Model, Vec<InputError>> {
    // Objects from the input file have been checked at their attributes already (a
    // constructor that did not check is caught here, at the object's `<Lib>`).
    let mut errors = Vec::new();
    for (obj, span) in built.objects.iter().zip(&built.spans) {
        errors.extend(
            obj.check().into_iter().map(|e| {
                InputError::new(*span, format!("object '{}' ({}): {}", obj.name(), obj.type_name(), e.message))
            }),
        );
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let spec = ModelSpec {
        connections: &cfg.connections,
        initial_conditions: &cfg.initial_conditions,
        object_spans: built.spans,
        explicit: built.explicit,
        policy,
        t_start: cfg.timing.t_start,
        initial_states,
    };
    Model::assemble(built.objects, &spec).map_err(|mut e| {
        e.sort_by_key(|e| e.span);
        e
    })
}

/// Build the model alone (objects + wiring + Jacobian plans), with the built-in objects.
pub fn build_model(cfg: &SimConfig, policy: JacobianPolicy) -> Result<Model, Vec<InputError>> {
    let built = build_objects(cfg, &Registry::builtin())?;
    assemble_model(built, cfg, policy, None)
}

/// Where the Jacobian comes from under `cfg`'s method. The Engine ignores `<Jacobian
/// Policy>` (the configuration has already warned): analytical where objects supply it,
/// differences elsewhere.
pub(crate) fn jacobian_policy(cfg: &SimConfig) -> JacobianPolicy {
    match cfg.integrator.method.backend() {
        Backend::Engine => JacobianPolicy::Auto,
        Backend::Sundials => cfg.integrator.jacobian.policy,
    }
}

pub(crate) fn not_supported(span: Span, what: impl AsRef<str>) -> Vec<InputError> {
    vec![InputError::new(span, format!("{} is not supported yet", what.as_ref()))]
}

fn engine_choice(cfg: &SimConfig) -> SolverChoice {
    let ls = &cfg.integrator.linear_solver;
    match ls.ty.unwrap_or(LinearSolverType::Auto) {
        LinearSolverType::Auto => SolverChoice::Auto,
        LinearSolverType::Dense => SolverChoice::Dense,
        LinearSolverType::Band => SolverChoice::Band { lower: ls.band_lower, upper: ls.band_upper },
        LinearSolverType::Sparse => SolverChoice::Sparse {
            ordering: match ls.ordering.unwrap_or_default() {
                Ordering::NestedDissection => SparseOrderingChoice::NestedDissection,
                Ordering::Colamd => SparseOrderingChoice::Colamd,
                Ordering::Natural => SparseOrderingChoice::Natural,
            },
        },
        LinearSolverType::Iterative => SolverChoice::Iterative {
            max_iter: ls.max_iter,
            tol: ls.tol,
            fill_factor: ls.fill_factor,
            drop_tol: ls.drop_tol,
        },
        LinearSolverType::IterativeGmres | LinearSolverType::Spgmr => SolverChoice::IterativeGmres {
            max_iter: ls.max_iter,
            tol: ls.tol,
            restart: ls.restart,
            fill_factor: ls.fill_factor,
            drop_tol: ls.drop_tol,
        },
        LinearSolverType::BlockTridiagonal => SolverChoice::BlockTridiagonal,
        LinearSolverType::NearTridiagonal => SolverChoice::NearTridiagonal,
        LinearSolverType::Component => SolverChoice::Component,
    }
}

/// What [`build_integrator`] resolves.
pub(crate) struct BuiltIntegrator {
    pub integrator: Box<dyn Integrator>,
    pub info: RunInfo,
    pub warnings: Vec<Warning>,
}

/// The integrator `cfg` asks for, over an assembled model.
pub(crate) fn build_integrator(cfg: &SimConfig, model: &mut Model) -> Result<BuiltIntegrator, Vec<InputError>> {
    {
        let ic = &cfg.integrator;
        let backend = ic.method.backend();
        if let Some(v) = &ic.diagnostics.jacobian_verify {
            model.enable_jacobian_verify(v.tol, ic.diagnostics.once);
        }

        // Everything is valid: now what is not built yet.
        let integrator: Box<dyn Integrator>;
        let mut info = RunInfo {
            method: ic.method.keyword().to_string(),
            backend: match backend {
                Backend::Engine => "engine",
                Backend::Sundials => "sundials",
            }
            .into(),
            n_states: model.n_states(),
            jacobian_nnz: model.exact_pattern().nnz(),
            n_components: model.n_components(),
            state_names: model.state_names().to_vec(),
            warnings: Vec::new(),
            ..Default::default()
        };
        let (lo, up) = model.exact_pattern().bandwidths();
        info.bandwidth_lower = lo;
        info.bandwidth_upper = up;
        let mut warnings = cfg.warnings.clone();
        warnings.extend_from_slice(model.warnings());
        match ic.method {
            Method::BackwardEulerI => {
                if ic.linear_solver.nonlinear == NonlinearSolverKind::FixedPoint {
                    return Err(not_supported(
                        ic.linear_solver.span,
                        "NonlinearSolver=\"fixed_point\" on BackwardEuler_i",
                    ));
                }
                // A fixed-step method has no use for these: say so rather than ignore them.
                if ic.tolerances.span != ic.span {
                    warnings.push(Warning {
                        span: ic.tolerances.span,
                        message:
                            "<Tolerances> has no effect on BackwardEuler_i (fixed step; Newton stops at <Newton Tol>)"
                                .into(),
                    });
                }
                let sc = &ic.step_control;
                for (name, given) in [("StepMax", sc.step_max.is_some()), ("Step0", sc.step0.is_some())] {
                    if given {
                        warnings.push(Warning {
                            span: sc.span,
                            message: format!("<StepControl {name}> has no effect on BackwardEuler_i (fixed step)"),
                        });
                    }
                }
                let built = build_engine_solver(&engine_choice(cfg), model.structure()).map_err(|e| match e {
                    BuildError::NotSupported(what) => {
                        not_supported(ic.linear_solver.ty_span, format!("<LinearSolver Type> '{what}'"))
                    }
                    BuildError::Structure(s) => vec![InputError::new(ic.linear_solver.ty_span, s.to_string())],
                })?;
                let d = built.solver.describe();
                info.linear_solver = d.name.clone();
                info.auto_rule = built.auto_rule;
                info.auto_reason = built.auto_reason.clone();
                info.jacobian_type = if built.solver.needs_dense_jacobian() { "dense" } else { "sparse" }.into();
                if let (Some(l), Some(u)) = (d.bandwidth_lower, d.bandwidth_upper) {
                    info.bandwidth_lower = l;
                    info.bandwidth_upper = u;
                }
                let h = sc.fixed_step.expect("validated: FixedStep is present on the Engine backend");
                let mut opts = BackwardEulerOptions::new(h);
                if let Some(m) = sc.step_min {
                    opts.h_min = m;
                }
                opts.max_steps = sc.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
                opts.newton_max_iters = ic.newton.max_iters;
                opts.newton_tol = ic.newton.tol;
                integrator = Box::new(BackwardEuler::new(
                    model,
                    cfg.timing.t_start,
                    model.initial_state(),
                    cfg.timing.t_end,
                    opts,
                    built.solver,
                ));
            }
            Method::Bdf => {
                let (bdf, lin_info) = sundials::build_bdf(cfg, model, &mut warnings)?;
                lin_info.record(&mut info);
                integrator = Box::new(bdf);
            }
            Method::Dirk | Method::Ark | Method::Erk => {
                let (rk, lin_info) = sundials::build_rk(cfg, model, &mut warnings)?;
                lin_info.record(&mut info);
                info.butcher_table = Some(rk.table_name());
                integrator = Box::new(rk);
            }
        }
        warnings.sort_by_key(|w| w.span);
        info.warnings = warnings.iter().map(|w| format!("{}: {}", w.span, w.message)).collect();
        Ok(BuiltIntegrator { integrator, info, warnings })
    }
}
