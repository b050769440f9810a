//! From a validated configuration to a runnable simulation: build the objects, assemble the
//! model, choose the linear solver, construct the integrator. The one place that maps
//! configuration terms onto the layers below (which never see XML).

use crate::config::{
    Backend, InputError, JacobianPolicy, LinearSolverType, Method, NonlinearSolverKind, Ordering, SimConfig, Span,
    Warning,
};
use crate::config::{ExtraValue, JacobianType, Preconditioner};
use crate::integrate::backward_euler::{BackwardEuler, BackwardEulerOptions};
use crate::integrate::bdf::{AbsTol, Bdf, BdfLinear, BdfOptions, BdfPrecond, JacobianSource, NonlinearKind};
use crate::integrate::Integrator;
use crate::linalg::band::{BandParams, BandSolver};
use crate::linalg::factory::{build_engine_solver, BuildError, SolverChoice, SparseOrderingChoice};
use crate::linalg::krylov::PrecSide;
use crate::linalg::select::{select, EngineSolverKind};
use crate::linalg::sundials_dense::SundialsDenseSolver;
use crate::model::{Model, ModelSpec};
use crate::objects;
use serde::Serialize;

/// What was resolved at setup: the configuration keys of the run statistics.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RunInfo {
    pub method: String,
    pub backend: String,
    pub jacobian_type: String,
    pub linear_solver: String,
    pub auto_rule: Option<u8>,
    pub auto_reason: Option<String>,
    pub preconditioner: Option<String>,
    pub n_states: usize,
    pub jacobian_nnz: usize,
    pub bandwidth_upper: usize,
    pub bandwidth_lower: usize,
    pub n_components: usize,
    pub state_names: Vec<String>,
    pub warnings: Vec<String>,
}

pub struct Simulation {
    pub model: Model,
    pub integrator: Box<dyn Integrator>,
    pub info: RunInfo,
    pub t0: f64,
    pub t_end: f64,
    pub warnings: Vec<Warning>,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation").field("info", &self.info).finish()
    }
}

/// Build the model alone (objects + wiring + Jacobian plans).
pub fn build_model(cfg: &SimConfig, policy: JacobianPolicy) -> Result<Model, Vec<InputError>> {
    let mut errors = Vec::new();
    let mut objs = Vec::new();
    for o in &cfg.objects {
        match objects::build(o) {
            Ok(obj) => objs.push(obj),
            Err(mut e) => errors.append(&mut e),
        }
    }
    if !errors.is_empty() {
        errors.sort_by_key(|e| e.span);
        return Err(errors);
    }
    let spec = ModelSpec { config: cfg, object_spans: cfg.objects.iter().map(|o| o.span).collect(), policy };
    Model::assemble(objs, &spec).map_err(|mut e| {
        e.sort_by_key(|e| e.span);
        e
    })
}

fn not_supported(span: Span, what: impl AsRef<str>) -> Vec<InputError> {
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

impl Simulation {
    pub fn new(cfg: &SimConfig) -> Result<Simulation, Vec<InputError>> {
        let ic = &cfg.integrator;
        let backend = ic.method.backend();
        // The Engine ignores <Jacobian Policy> (the config has already warned): analytical
        // where objects supply it, differences elsewhere.
        let policy = match backend {
            Backend::Engine => JacobianPolicy::Auto,
            Backend::Sundials => ic.jacobian.policy,
        };
        let mut model = build_model(cfg, policy)?;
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
                if let Some(m) = sc.max_steps {
                    opts.max_steps = m;
                }
                opts.newton_max_iters = ic.newton.max_iters;
                opts.newton_tol = ic.newton.tol;
                integrator = Box::new(BackwardEuler::new(
                    &model,
                    cfg.timing.t_start,
                    model.initial_state(),
                    cfg.timing.t_end,
                    opts,
                    built.solver,
                ));
            }
            Method::Bdf => {
                let (bdf, lin_info) = build_bdf(cfg, &mut model, &mut warnings)?;
                info.jacobian_type = lin_info.jacobian_type;
                info.linear_solver = lin_info.linear_solver;
                info.preconditioner = lin_info.preconditioner;
                info.auto_rule = lin_info.auto_rule;
                info.auto_reason = lin_info.auto_reason;
                if let Some((l, u)) = lin_info.band {
                    info.bandwidth_lower = l;
                    info.bandwidth_upper = u;
                }
                integrator = Box::new(bdf);
            }
            m => return Err(not_supported(ic.method_span, format!("Method=\"{}\"", m.keyword()))),
        }
        warnings.sort_by_key(|w| w.span);
        info.warnings = warnings.iter().map(|w| format!("{}: {}", w.span, w.message)).collect();
        Ok(Simulation { model, integrator, info, t0: cfg.timing.t_start, t_end: cfg.timing.t_end, warnings })
    }
}

/// What the SUNDIALS-side setup resolved, for the statistics.
struct SundialsLinearInfo {
    jacobian_type: String,
    linear_solver: String,
    preconditioner: Option<String>,
    auto_rule: Option<u8>,
    auto_reason: Option<String>,
    band: Option<(usize, usize)>,
}

fn extra_int(cfg: &SimConfig, key: &str) -> Option<i64> {
    match cfg.integrator.extra(key)?.value {
        ExtraValue::Int(v) => Some(v),
        ExtraValue::Real(v) => Some(v as i64),
        ExtraValue::Names(_) => None,
    }
}

fn extra_real(cfg: &SimConfig, key: &str) -> Option<f64> {
    match cfg.integrator.extra(key)?.value {
        ExtraValue::Int(v) => Some(v as f64),
        ExtraValue::Real(v) => Some(v),
        ExtraValue::Names(_) => None,
    }
}

/// Method="BDF": CVODE's options from <Tolerances>, <StepControl> and <SundialsExtra>,
/// and the SUNDIALS-side Jacobian and linear solver.
fn build_bdf(
    cfg: &SimConfig,
    model: &mut Model,
    warnings: &mut Vec<Warning>,
) -> Result<(Bdf, SundialsLinearInfo), Vec<InputError>> {
    let ic = &cfg.integrator;
    let ls = &ic.linear_solver;
    let sc = &ic.step_control;
    let mut o = BdfOptions { rtol: ic.tolerances.rel_tol, ..BdfOptions::default() };
    o.atol = if ic.tolerances.per_state.is_empty() {
        AbsTol::Scalar(ic.tolerances.abs_tol)
    } else {
        AbsTol::Vector(model.abs_tol_vector(&ic.tolerances)?)
    };
    // <StepControl> and the CVODE keys set the same options; the config has already
    // rejected the two disagreeing.
    if let Some(v) = extra_int(cfg, "CVodeSetMaxOrd") {
        o.max_order = v as usize;
    }
    if let Some(v) = sc.max_steps.or(extra_int(cfg, "CVodeSetMaxNumSteps").map(|v| v as u64)) {
        o.max_steps = v;
    }
    o.h0 = sc.step0.or(extra_real(cfg, "CVodeSetInitStep"));
    if let Some(v) = sc.step_min.or(extra_real(cfg, "CVodeSetMinStep")) {
        o.h_min = v;
    }
    o.h_max = sc.step_max.or(extra_real(cfg, "CVodeSetMaxStep"));
    if let Some(v) = extra_int(cfg, "CVodeSetMaxNonlinIters") {
        o.max_nonlin_iters = v as usize;
    }
    if let Some(v) = extra_real(cfg, "CVodeSetNonlinConvCoef") {
        o.nonlin_conv_coef = v;
    }
    if let Some(v) = extra_int(cfg, "CVodeSetMaxErrTestFails") {
        o.max_err_test_fails = v as u32;
    }
    if let Some(v) = extra_int(cfg, "CVodeSetMaxConvFails") {
        o.max_conv_fails = v as u32;
    }
    if let Some(v) = extra_int(cfg, "CVodeSetMaxStepsBetweenJac") {
        o.max_steps_between_jac = v as u64;
    }
    if let Some(v) = extra_int(cfg, "CVodeSetLSetupFrequency") {
        o.lsetup_frequency = v as u64;
    }
    if let Some(v) = extra_real(cfg, "CVodeSetDeltaGammaMaxLSetup") {
        o.delta_gamma_max_lsetup = v;
    }
    if let Some(v) = extra_real(cfg, "CVodeSetEpsLin") {
        o.eps_lin = v;
    }
    if let Some(v) = ls.tol {
        // <LinearSolver Tol> on SPGMR is CVODE's linear tolerance factor.
        if extra_real(cfg, "CVodeSetEpsLin").is_some_and(|e| e != v) {
            return Err(vec![InputError::new(
                ls.span,
                "<LinearSolver Tol> contradicts CVodeSetEpsLin; give one of them",
            )]);
        }
        o.eps_lin = v;
    }
    if let Some(v) = extra_int(cfg, "SUNNonlinSol_FixedPoint") {
        o.fixed_point_depth = v as usize;
    }
    o.nonlinear = match ls.nonlinear {
        NonlinearSolverKind::Newton => NonlinearKind::Newton,
        NonlinearSolverKind::FixedPoint => NonlinearKind::FixedPoint,
    };
    if ls.max_iter.is_some() {
        return Err(not_supported(
            ls.span,
            "<LinearSolver MaxIter> on SPGMR (SPGMR restarts are not configurable yet)",
        ));
    }

    // The Jacobian: analytical when every block is, else CVODE's difference quotients in
    // the storage <Jacobian Type> names (or none at all: matrix-free).
    let structure = model.structure().clone();
    let exact_bw = model.exact_pattern().bandwidths();
    let (ml, mu) = match (ls.band_lower, ls.band_upper) {
        (Some(l), Some(u)) => (l, u),
        (None, Some(u)) => (u, u),
        _ => exact_bw,
    };
    let analytical = model.jacobian_is_fully_analytical() && ic.jacobian.policy != JacobianPolicy::Fd;
    let jty = ic.jacobian.ty;
    o.jacobian = match (jty, analytical) {
        (JacobianType::None, _) => JacobianSource::None,
        (_, true) => JacobianSource::Analytical,
        (JacobianType::Dense, false) => JacobianSource::DqDense,
        (JacobianType::Band, false) => JacobianSource::DqBand { ml, mu },
        (JacobianType::Sparse, false) => JacobianSource::DqSparse,
    };
    let mut out = SundialsLinearInfo {
        jacobian_type: match jty {
            JacobianType::Dense => "dense",
            JacobianType::Band => "band",
            JacobianType::Sparse => "sparse",
            JacobianType::None => "none",
        }
        .into(),
        linear_solver: String::new(),
        preconditioner: None,
        auto_rule: None,
        auto_reason: None,
        band: None,
    };
    let ty_err = |e: BuildError| match e {
        BuildError::NotSupported(what) => not_supported(ls.ty_span, what),
        BuildError::Structure(s) => vec![InputError::new(ls.preconditioner_span, s.to_string())],
    };
    let linear = if ls.nonlinear == NonlinearSolverKind::FixedPoint {
        out.linear_solver = "none (fixed point)".into();
        BdfLinear::FixedPoint
    } else {
        match ls.ty.expect("validated: the SUNDIALS linear solver is resolved") {
            LinearSolverType::Dense => {
                out.linear_solver = "DENSE".into();
                BdfLinear::Direct(Box::new(SundialsDenseSolver::new(structure.n())))
            }
            LinearSolverType::Band => {
                out.linear_solver = "BAND".into();
                out.band = Some((ml, mu));
                // SUNDIALS' BAND: the given bandwidths, no reordering, entries outside dropped.
                let params = BandParams { reorder: false, lower: Some(ml), upper: Some(mu), allow_outside_band: true };
                BdfLinear::Direct(Box::new(BandSolver::analyse(&structure, params).map_err(|e| ty_err(e.into()))?))
            }
            LinearSolverType::Spgmr => {
                out.linear_solver = "SPGMR".into();
                let maxl = ls.restart.unwrap_or(5);
                let requested = ls.preconditioner.unwrap_or(Preconditioner::Auto);
                let precond = match requested {
                    Preconditioner::None => BdfPrecond::None,
                    Preconditioner::Jacobi | Preconditioner::Iterative | Preconditioner::IterativeGmres => {
                        BdfPrecond::Jacobi
                    }
                    Preconditioner::BlockTridiagonal => BdfPrecond::Solver(
                        build_engine_solver(&SolverChoice::BlockTridiagonal, &structure).map_err(ty_err)?.solver,
                    ),
                    Preconditioner::NearTridiagonal => BdfPrecond::Solver(
                        build_engine_solver(&SolverChoice::NearTridiagonal, &structure).map_err(ty_err)?.solver,
                    ),
                    Preconditioner::Component => BdfPrecond::Solver(
                        build_engine_solver(&SolverChoice::Component, &structure).map_err(ty_err)?.solver,
                    ),
                    Preconditioner::Auto => {
                        // As the FhSim 3.1 manual says: the structural preconditioner of the resolved solver type
                        // when it has one, otherwise the Jacobi diagonal.
                        let sel = select(&structure);
                        let structural = match sel.solver {
                            EngineSolverKind::BlockTridiagonal => Some(SolverChoice::BlockTridiagonal),
                            EngineSolverKind::NearTridiagonal => Some(SolverChoice::NearTridiagonal),
                            EngineSolverKind::Component => Some(SolverChoice::Component),
                            _ => None,
                        };
                        out.auto_rule = Some(sel.rule);
                        out.auto_reason = Some(sel.reason);
                        match structural {
                            Some(choice) => {
                                BdfPrecond::Solver(build_engine_solver(&choice, &structure).map_err(ty_err)?.solver)
                            }
                            None => BdfPrecond::Jacobi,
                        }
                    }
                };
                out.preconditioner = Some(match &precond {
                    BdfPrecond::None => "none".to_string(),
                    BdfPrecond::Jacobi => "jacobi".to_string(),
                    BdfPrecond::Solver(s) => s.describe().name,
                });
                if matches!(precond, BdfPrecond::Jacobi) && !model.jacobian_is_fully_analytical() {
                    // The diagonal comes from the model's Jacobian (object blocks, differences
                    // where an object has no analytical block).
                    if requested == Preconditioner::Jacobi
                        && model.objects().iter().all(|o| o.analytical() == crate::objects::Analytical::NONE)
                    {
                        return Err(vec![InputError::new(
                            ls.preconditioner_span,
                            "Preconditioner=\"jacobi\" needs a Jacobian diagonal, and no SimObject supplies a Jacobian",
                        )]);
                    }
                    if requested == Preconditioner::Auto
                        && model.objects().iter().all(|o| o.analytical() == crate::objects::Analytical::NONE)
                    {
                        warnings.push(Warning {
                            span: ls.span,
                            message: "no SimObject supplies a Jacobian: SPGMR runs unpreconditioned".into(),
                        });
                    }
                }
                BdfLinear::Spgmr { maxl, side: PrecSide::Left, precond }
            }
            other => unreachable!("validated: {other:?} is not a SUNDIALS linear solver"),
        }
    };
    let x0 = model.initial_state().to_vec();
    let bdf = Bdf::new(model, cfg.timing.t_start, &x0, cfg.timing.t_end, o, linear)
        .map_err(|e| vec![InputError::new(ic.span, e.to_string())])?;
    Ok((bdf, out))
}
