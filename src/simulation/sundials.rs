//! The SUNDIALS-side methods (BDF, DIRK, ARK, ERK): their options from `<Tolerances>`,
//! `<StepControl>` and `<SundialsExtra>`, and the Jacobian and linear solver they share.

use super::build::not_supported;
use super::DEFAULT_MAX_STEPS;

/// BDF's maximum order under fhsim's defaults for a model with lightly damped oscillatory
/// modes: orders 1 and 2 are A-stable.
pub(crate) const LIGHTLY_DAMPED_MAX_ORDER: usize = 2;
use crate::config::diag::did_you_mean;
use crate::config::{
    ExtraValue, InputError, JacobianPolicy, JacobianType, LinearSolverType, Method, NonlinearSolverKind,
    Preconditioner, RkDefaults, SimConfig, Span, Warning,
};
use crate::integrate::bdf::{Bdf, BdfOptions, NonlinearKind};
use crate::integrate::linsys::{JacobianSource, KrylovPreconditioner, LinearMethod};
use crate::integrate::rk::table::{
    ark_pair, ark_pairs, default_ark, default_dirk, default_erk, dirk_table, dirk_tables, erk_table, erk_tables,
    ButcherTable, DefaultsOf,
};
use crate::integrate::rk::{AdaptParams, Controller, Rk, RkMethod, RkOptions};
use crate::integrate::{AbsTol, OdeSystem};
use crate::linalg::band::{BandParams, BandSolver};
use crate::linalg::factory::{build_engine_solver, BuildError, SolverChoice};
use crate::linalg::krylov::PrecSide;
use crate::linalg::select::{page_rules, select, EngineSolverKind};
use crate::linalg::sundials_dense::SundialsDenseSolver;
use crate::model::Model;

/// What the SUNDIALS-side setup resolved, for the statistics.
pub(super) struct SundialsLinearInfo {
    pub(super) jacobian_type: String,
    pub(super) linear_solver: String,
    pub(super) preconditioner: Option<String>,
    pub(super) auto_rule: Option<u8>,
    pub(super) auto_reason: Option<String>,
    pub(super) band: Option<(usize, usize)>,
}

impl SundialsLinearInfo {
    /// Into the run statistics' configuration keys.
    pub(super) fn record(self, info: &mut super::RunInfo) {
        info.jacobian_type = self.jacobian_type;
        info.linear_solver = self.linear_solver;
        info.preconditioner = self.preconditioner;
        info.auto_rule = self.auto_rule;
        info.auto_reason = self.auto_reason;
        if let Some((l, u)) = self.band {
            info.bandwidth_lower = l;
            info.bandwidth_upper = u;
        }
    }
}

fn extra_int(cfg: &SimConfig, key: &str) -> Option<i64> {
    match cfg.integrator.extra(key)?.value {
        ExtraValue::Int(v) => Some(v),
        ExtraValue::Real(v) => Some(v as i64),
        ExtraValue::Tables(_) | ExtraValue::Keyword(_) => None,
    }
}

fn extra_real(cfg: &SimConfig, key: &str) -> Option<f64> {
    match cfg.integrator.extra(key)?.value {
        ExtraValue::Int(v) => Some(v as f64),
        ExtraValue::Real(v) => Some(v),
        ExtraValue::Tables(_) | ExtraValue::Keyword(_) => None,
    }
}

/// Method="BDF": CVODE's options from <Tolerances>, <StepControl> and <SundialsExtra>,
/// and the SUNDIALS-side Jacobian and linear solver.
pub(super) fn build_bdf(
    cfg: &SimConfig,
    model: &mut Model,
    warnings: &mut Vec<Warning>,
) -> Result<(Bdf, SundialsLinearInfo), Vec<InputError>> {
    let ic = &cfg.integrator;
    let ls = &ic.linear_solver;
    let sc = &ic.step_control;
    let mut o = BdfOptions { rtol: ic.tolerances.rel_tol, pow: ic.pow, ..BdfOptions::default() };
    o.atol = if ic.tolerances.per_state.is_empty() {
        AbsTol::Scalar(ic.tolerances.abs_tol)
    } else {
        AbsTol::Vector(model.abs_tol_vector(&ic.tolerances)?)
    };
    // <StepControl> and the CVODE keys set the same options; the config has already
    // rejected the two disagreeing.
    if let Some(q) = ic.max_order {
        o.max_order = q;
    } else if ic.rk_defaults == RkDefaults::Fhsim && model.has_lightly_damped_modes() {
        // fhsim's default: lightly damped modes near the imaginary axis (a line's axial
        // modes) make BDF 3–5 unstable at the steps accuracy allows, and stability limit
        // detection does not recover the cost (measured on the WD0050 surge case: 56,257
        // steps at order 5, 48,370 with detection, 18,527 at order 2; the marine fixtures'
        // total wall time 144 s at order 5 and 54 s at 2).
        o.max_order = LIGHTLY_DAMPED_MAX_ORDER;
    }
    o.max_steps = sc.max_steps.or(extra_int(cfg, "CVodeSetMaxNumSteps").map(|v| v as u64)).unwrap_or(DEFAULT_MAX_STEPS);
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
    if let Some(v) = extra_int(cfg, "CVodeSetStabLimDet") {
        o.stability_limit_detection = v == 1;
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
    let (jacobian, linear, out) = sundials_linear(cfg, model, warnings)?;
    o.jacobian = jacobian;
    let x0 = model.initial_state().to_vec();
    let bdf = Bdf::new(model, cfg.timing.t_start, &x0, cfg.timing.t_end, o, linear)
        .map_err(|e| vec![InputError::new(ic.span, e.to_string())])?;
    Ok((bdf, out))
}

/// ILUT of I − γJ in J's sparse pattern, tuned by `<LinearSolver FillFactor DropTol>`.
fn ilut_preconditioner(
    ls: &crate::config::LinearSolverConfig,
    structure: &crate::linalg::SystemStructure,
) -> Result<KrylovPreconditioner, BuildError> {
    let defaults = crate::linalg::ilut::IlutParams::default();
    let params = crate::linalg::ilut::IlutParams {
        fill_factor: ls.fill_factor.unwrap_or(defaults.fill_factor),
        drop_tol: ls.drop_tol.unwrap_or(defaults.drop_tol),
    };
    let ilut = crate::linalg::iterative::IlutPreconditioner::analyse(structure, params)?;
    Ok(KrylovPreconditioner::Solver(Box::new(ilut)))
}

/// `Preconditioner="auto"` under SPGMR.
///
/// With a stored Jacobian (`dense`, `band` or `sparse`): I − γJ factorized exactly by the
/// direct solver `auto` resolves for the model (dense LU, band LU, sparse LU or a structural
/// solver; ILUT where `auto` resolves the iterative solver), so that SPGMR converges in about
/// one iteration. This departs from the FhSim 3.1 manual ("Automatic Selection": the
/// structural preconditioner of the resolved type, else the Jacobi diagonal): under the
/// Jacobi diagonal, CVODE 6.4.1's SPGMR and fhsim's alike stall on Robertson's problem
/// (10⁸ steps to t ≈ 6·10⁸), which made the manual's default configuration fail on stiff
/// chemistry. Without a stored Jacobian (`<Jacobian Type="none">`) the manual's rule stands:
/// its structural preconditioner where the page's rules find one, else the Jacobi diagonal.
fn auto_preconditioner(
    ls: &crate::config::LinearSolverConfig,
    structure: &crate::linalg::SystemStructure,
    jty: JacobianType,
) -> Result<(KrylovPreconditioner, u8, String), BuildError> {
    if jty == JacobianType::None {
        let sel = page_rules(structure);
        let structural = match sel.solver {
            EngineSolverKind::BlockTridiagonal => Some(SolverChoice::BlockTridiagonal),
            EngineSolverKind::NearTridiagonal => Some(SolverChoice::NearTridiagonal),
            EngineSolverKind::Component => Some(SolverChoice::Component),
            _ => None,
        };
        let precond = match structural {
            Some(choice) => KrylovPreconditioner::Solver(build_engine_solver(&choice, structure)?.solver),
            None => KrylovPreconditioner::Jacobi,
        };
        return Ok((precond, sel.rule, sel.reason));
    }
    let sel = select(structure);
    let precond = match sel.solver {
        EngineSolverKind::Iterative | EngineSolverKind::IterativeGmres => ilut_preconditioner(ls, structure)?,
        kind => KrylovPreconditioner::Solver(build_engine_solver(&SolverChoice::of_kind(kind), structure)?.solver),
    };
    Ok((precond, sel.rule, sel.reason))
}

/// SPGMR's Krylov dimension and restarts from `<LinearSolver Restart>` (the dimension,
/// default 5 as SUNLinSol_SPGMR's `maxl`) and `<LinearSolver MaxIter>` (the iteration limit
/// of one solve): `maxl` = min(Restart, MaxIter) and as many restarts
/// (SUNLinSol_SPGMRSetMaxRestarts) as reach MaxIter, i.e. ⌈MaxIter / maxl⌉ − 1; without
/// MaxIter, SUNDIALS' default of no restarts.
fn spgmr_limits(restart: Option<usize>, max_iter: Option<usize>) -> (usize, usize) {
    let dim = restart.unwrap_or(5).max(1);
    match max_iter {
        None => (dim, 0),
        Some(m) => {
            let maxl = dim.min(m.max(1));
            (maxl, m.max(1).div_ceil(maxl) - 1)
        }
    }
}

/// The SUNDIALS-side Jacobian and linear solver of `<Jacobian>` and `<LinearSolver>`, the
/// same for BDF, DIRK and ARK: analytical when every block is, else SUNDIALS' difference
/// quotients in the storage `<Jacobian Type>` names (or none at all: matrix-free).
fn sundials_linear(
    cfg: &SimConfig,
    model: &Model,
    warnings: &mut Vec<Warning>,
) -> Result<(JacobianSource, LinearMethod, SundialsLinearInfo), Vec<InputError>> {
    let ic = &cfg.integrator;
    let ls = &ic.linear_solver;
    let structure = model.structure().clone();
    let exact_bw = model.exact_pattern().bandwidths();
    let (ml, mu) = match (ls.band_lower, ls.band_upper) {
        (Some(l), Some(u)) => (l, u),
        (None, Some(u)) => (u, u),
        _ => exact_bw,
    };
    let analytical = model.jacobian_is_fully_analytical() && ic.jacobian.policy != JacobianPolicy::Fd;
    let jty = ic.jacobian.ty;
    let jacobian = match (jty, analytical) {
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
        LinearMethod::FixedPoint
    } else {
        match ls.ty.expect("validated: the SUNDIALS linear solver is resolved") {
            LinearSolverType::Dense => {
                out.linear_solver = "DENSE".into();
                LinearMethod::Direct(Box::new(SundialsDenseSolver::new(structure.n())))
            }
            LinearSolverType::Band => {
                out.linear_solver = "BAND".into();
                out.band = Some((ml, mu));
                // SUNDIALS' BAND: the given bandwidths, no reordering, entries outside dropped.
                let params = BandParams { reorder: false, lower: Some(ml), upper: Some(mu), allow_outside_band: true };
                LinearMethod::Direct(Box::new(BandSolver::analyse(&structure, params).map_err(|e| ty_err(e.into()))?))
            }
            LinearSolverType::Spgmr => {
                out.linear_solver = "SPGMR".into();
                let (maxl, max_restarts) = spgmr_limits(ls.restart, ls.max_iter);
                let requested = ls.preconditioner.unwrap_or(Preconditioner::Auto);
                let precond = match requested {
                    Preconditioner::None => KrylovPreconditioner::None,
                    Preconditioner::Jacobi => KrylovPreconditioner::Jacobi,
                    // The FhSim 3.1 manual: with <Jacobian Type="sparse"> the sparse Jacobian
                    // builds an ILUT preconditioner; with another storage these fall back to
                    // the Jacobi diagonal.
                    Preconditioner::Iterative | Preconditioner::IterativeGmres if jty == JacobianType::Sparse => {
                        ilut_preconditioner(ls, &structure).map_err(ty_err)?
                    }
                    Preconditioner::Iterative | Preconditioner::IterativeGmres => KrylovPreconditioner::Jacobi,
                    Preconditioner::BlockTridiagonal => KrylovPreconditioner::Solver(
                        build_engine_solver(&SolverChoice::BlockTridiagonal, &structure).map_err(ty_err)?.solver,
                    ),
                    Preconditioner::NearTridiagonal => KrylovPreconditioner::Solver(
                        build_engine_solver(&SolverChoice::NearTridiagonal, &structure).map_err(ty_err)?.solver,
                    ),
                    Preconditioner::Component => KrylovPreconditioner::Solver(
                        build_engine_solver(&SolverChoice::Component, &structure).map_err(ty_err)?.solver,
                    ),
                    Preconditioner::Auto => {
                        let (precond, rule, reason) = auto_preconditioner(ls, &structure, jty).map_err(ty_err)?;
                        out.auto_rule = Some(rule);
                        out.auto_reason = Some(reason);
                        precond
                    }
                };
                out.preconditioner = Some(match &precond {
                    KrylovPreconditioner::None => "none".to_string(),
                    KrylovPreconditioner::Jacobi => "jacobi".to_string(),
                    KrylovPreconditioner::Solver(s) => s.describe().name,
                });
                if matches!(precond, KrylovPreconditioner::Jacobi) && !model.jacobian_is_fully_analytical() {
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
                LinearMethod::Spgmr { maxl, max_restarts, side: PrecSide::Left, precond }
            }
            other => unreachable!("validated: {other:?} is not a SUNDIALS linear solver"),
        }
    };
    Ok((jacobian, linear, out))
}

fn extra_keyword<'c>(cfg: &'c SimConfig, key: &str) -> Option<&'c str> {
    match &cfg.integrator.extra(key)?.value {
        ExtraValue::Keyword(k) => Some(k),
        _ => None,
    }
}

/// Where the option named by its setter `key` is written: its `<SundialsExtra>` key, or the
/// `<Integrator` tag.
fn key_span(cfg: &SimConfig, key: &str) -> Span {
    let ic = &cfg.integrator;
    match key {
        "CVodeSetMaxOrd" => ic.max_order_span,
        "ARKodeSetTableNum" => ic.rk_tables.as_ref().map_or(ic.span, |t| t.span),
        _ => ic.extra(key).map_or(ic.span, |e| e.span),
    }
}

/// The error for a key's value, at the key.
fn key_err(cfg: &SimConfig, key: &str, message: String) -> Vec<InputError> {
    vec![InputError::new(key_span(cfg, key), message)]
}

/// Method="DIRK", "ARK", "ERK": ARKODE's options from `<Integrator Defaults>`,
/// `<Tolerances>`, `<StepControl>` and `<SundialsExtra>`, the table(s), and (implicit
/// methods) the SUNDIALS-side Jacobian and linear solver.
pub(super) fn build_rk(
    cfg: &SimConfig,
    model: &mut Model,
    warnings: &mut Vec<Warning>,
) -> Result<(Rk, SundialsLinearInfo), Vec<InputError>> {
    let ic = &cfg.integrator;
    let sc = &ic.step_control;
    let ls = &ic.linear_solver;
    let erk = ic.method == Method::Erk;
    let (mut o, of) = match ic.rk_defaults {
        RkDefaults::Fhsim => (RkOptions::fhsim(erk), DefaultsOf::Sundials73),
        RkDefaults::Sundials73 => (RkOptions::sundials_73(erk), DefaultsOf::Sundials73),
        RkDefaults::Sundials641 => (RkOptions::arkode_641(erk), DefaultsOf::Sundials641),
    };
    o.rtol = ic.tolerances.rel_tol;
    o.adapt.pow = ic.pow;
    o.atol = if ic.tolerances.per_state.is_empty() {
        AbsTol::Scalar(ic.tolerances.abs_tol)
    } else {
        AbsTol::Vector(model.abs_tol_vector(&ic.tolerances)?)
    };
    let method = rk_method(cfg, of)?;
    if ic.method == Method::Ark && !model.has_explicit_part() {
        warnings.push(Warning {
            span: ic.method_span,
            message: "no state has an explicit part (ExplicitRate or Treatment=\"explicit\"): ARK integrates everything with its implicit table".into(),
        });
    }
    // <StepControl> and the ARKODE keys set the same options; the config has already
    // rejected the two disagreeing.
    o.fixed_step = sc.fixed_step.or(extra_real(cfg, "ARKodeSetFixedStep"));
    o.h0 = sc.step0.or(extra_real(cfg, "ARKodeSetInitStep"));
    if let Some(v) = sc.step_min.or(extra_real(cfg, "ARKodeSetMinStep")) {
        o.h_min = v;
    }
    o.h_max = sc.step_max.or(extra_real(cfg, "ARKodeSetMaxStep"));
    o.max_steps =
        sc.max_steps.or(extra_int(cfg, "ARKodeSetMaxNumSteps").map(|v| v as u64)).unwrap_or(DEFAULT_MAX_STEPS);
    apply_adaptivity_keys(cfg, &mut o.adapt);
    let int = |key: &str| extra_int(cfg, key);
    let real = |key: &str| extra_real(cfg, key);
    if let Some(v) = int("ARKodeSetMaxErrTestFails") {
        o.max_err_test_fails = v as u32;
    }
    if let Some(v) = int("ARKodeSetMaxConvFails") {
        o.max_conv_fails = v as u32;
    }
    if let Some(v) = int("ARKodeSetPredictorMethod") {
        o.predictor = v as u8;
    }
    if let Some(v) = real("ARKodeSetNonlinConvCoef") {
        o.nonlin_conv_coef = v;
    }
    if let Some(v) = int("ARKodeSetMaxNonlinIters") {
        o.max_nonlin_iters = v as usize;
    }
    if let Some(v) = real("ARKodeSetNonlinCRDown") {
        o.crdown = v;
    }
    if let Some(v) = real("ARKodeSetNonlinRDiv") {
        o.rdiv = v;
    }
    if let Some(v) = real("ARKodeSetDeltaGammaMax") {
        o.reuse.dgmax_lsetup = v;
    }
    if let Some(v) = int("ARKodeSetLSetupFrequency") {
        o.reuse.msbp = v as u64;
    }
    if let Some(v) = int("ARKodeSetJacEvalFrequency") {
        o.reuse.msbj = v as u64;
    }
    if let Some(v) = real("ARKodeSetEpsLin") {
        o.eps_lin = v;
    }
    if let Some(v) = ls.tol {
        if real("ARKodeSetEpsLin").is_some_and(|e| e != v) {
            return Err(vec![InputError::new(
                ls.span,
                "<LinearSolver Tol> contradicts ARKodeSetEpsLin; give one of them",
            )]);
        }
        o.eps_lin = v;
    }
    if let Some(v) = int("ARKodeSetInterpolantDegree") {
        o.interp_degree = Some(v as usize);
    }
    if let Some(v) = int("ARKodeSetDeduceImplicitRhs") {
        o.deduce_implicit_rhs = v == 1;
    }
    if extra_keyword(cfg, "ARKodeSetInterpolantType") == Some("Lagrange") {
        return Err(key_err(
            cfg,
            "ARKodeSetInterpolantType",
            "ARKodeSetInterpolantType=\"Lagrange\" is not supported yet (the Hermite interpolant is)".into(),
        ));
    }
    let (linear, out) = if erk {
        // An explicit method solves no linear systems: say so rather than ignore them.
        for (span, what) in [(ls.span, "<LinearSolver>"), (ic.jacobian.span, "<Jacobian>")] {
            if span != ic.span {
                warnings.push(Warning { span, message: format!("{what} has no effect on Method=\"ERK\" (explicit)") });
            }
        }
        let out = SundialsLinearInfo {
            jacobian_type: "none".into(),
            linear_solver: "none (explicit)".into(),
            preconditioner: None,
            auto_rule: None,
            auto_reason: None,
            band: None,
        };
        (None, out)
    } else {
        let (jacobian, linear, out) = sundials_linear(cfg, model, warnings)?;
        o.jacobian = jacobian;
        if matches!(linear, LinearMethod::FixedPoint) {
            o.fixed_point = Some(extra_int(cfg, "SUNNonlinSol_FixedPoint").unwrap_or(0) as usize);
        }
        (Some(linear), out)
    };
    let x0 = model.initial_state().to_vec();
    let rk = Rk::new(model, cfg.timing.t_start, &x0, cfg.timing.t_end, method, o, linear).map_err(|e| {
        // At the key the option came from, when it came from one.
        let span = match &e {
            crate::integrate::options::OptionError::InvalidOption { option, .. } => key_span(cfg, option),
            _ => ic.span,
        };
        vec![InputError::new(span, e.to_string())]
    })?;
    Ok((rk, out))
}

/// The controller keys: `ARKodeSetAdaptController` by name or the 6.x
/// `ARKodeSetAdaptivityMethod` number (each with its default gains), then the bounds.
fn apply_adaptivity_keys(cfg: &SimConfig, a: &mut AdaptParams) {
    let controller = extra_keyword(cfg, "ARKodeSetAdaptController")
        .and_then(Controller::from_name)
        .or_else(|| extra_int(cfg, "ARKodeSetAdaptivityMethod").and_then(Controller::from_adaptivity_method));
    if let Some(c) = controller {
        a.controller = c;
        a.gains = c.default_gains();
    }
    let real = |key: &str| extra_real(cfg, key);
    for (key, field) in [
        ("ARKodeSetSafetyFactor", &mut a.safety),
        ("ARKodeSetErrorBias", &mut a.bias),
        ("ARKodeSetMaxGrowth", &mut a.growth),
        ("ARKodeSetMinReduction", &mut a.min_reduction),
        ("ARKodeSetMaxFirstGrowth", &mut a.max_first_growth),
        ("ARKodeSetMaxEFailGrowth", &mut a.max_efail_growth),
        ("ARKodeSetMaxCFailGrowth", &mut a.max_cfail_growth),
    ] {
        if let Some(v) = real(key) {
            *field = v;
        }
    }
    if let Some(v) = extra_int(cfg, "ARKodeSetSmallNumEFails") {
        a.small_nef = v as u32;
    }
}

/// The table(s): `ARKodeSetTableNum`, else the default of `ARKodeSetOrder` (4 when absent)
/// in the release whose defaults the run follows. A name that is not a table of the method,
/// or an order above its tables', is an error at the value.
fn rk_method(cfg: &SimConfig, of: DefaultsOf) -> Result<RkMethod, Vec<InputError>> {
    let ic = &cfg.integrator;
    let order = match ic.extra("ARKodeSetOrder") {
        None => 4,
        Some(e) => {
            let max = max_table_order(ic.method);
            match e.value {
                ExtraValue::Int(q) if (1..=max).contains(&q) => q as u32,
                _ => {
                    let message = format!(
                        "invalid value \"{}\" for <SundialsExtra ARKodeSetOrder>: must be an integer from 1 to {max}",
                        e.written
                    );
                    return Err(vec![InputError::new(e.value_span, message)]);
                }
            }
        }
    };
    if let Some(t) = &ic.rk_tables {
        return tables_named(ic.method, &t.written).map_err(|whys| {
            let message = |why| format!("invalid value \"{}\" for <SundialsExtra ARKodeSetTableNum>: {why}", t.written);
            whys.into_iter().map(|why| InputError::new(t.value_span, message(why))).collect()
        });
    }
    let release = match of {
        DefaultsOf::Sundials641 => "SUNDIALS 6.4.1",
        DefaultsOf::Sundials73 => "SUNDIALS 7.3",
    };
    let none = |kind: &str| {
        key_err(
            cfg,
            "ARKodeSetOrder",
            format!("{release} has no default {kind} table of order {order}; name one with ARKodeSetTableNum"),
        )
    };
    Ok(match ic.method {
        Method::Dirk => RkMethod::Dirk(default_dirk(order, of).ok_or_else(|| none("DIRK"))?),
        Method::Erk => RkMethod::Erk(default_erk(order, of).ok_or_else(|| none("ERK"))?),
        _ => {
            let p = default_ark(order, of).ok_or_else(|| none("ARK"))?;
            let implicit = dirk_table(p.implicit).expect("a pair's tables exist");
            let explicit = erk_table(p.explicit).expect("a pair's tables exist");
            RkMethod::Ark { implicit, explicit }
        }
    })
}

/// The highest order among the built-in tables a method can use (`ARKodeSetOrder`'s upper
/// bound).
fn max_table_order(method: Method) -> i64 {
    let highest = |tables: &[ButcherTable]| tables.iter().map(|t| t.order).max().unwrap_or(1);
    i64::from(match method {
        Method::Dirk => highest(dirk_tables()),
        Method::Erk => highest(erk_tables()),
        Method::Ark => ark_pairs().iter().map(|p| p.order).max().unwrap_or(1),
        Method::Bdf | Method::BackwardEulerI => 5,
    })
}

const TABLE_PREFIX: &str = "ARKODE_";

fn without_prefix(name: &str) -> &str {
    name.strip_prefix(TABLE_PREFIX).unwrap_or(name)
}

/// `ARKodeSetTableNum`'s value: a DIRK table (DIRK), an ERK table (ERK), or for ARK a pair
/// name (`ARK437L2SA` or `ARK437L2SA_7_3_4`) or `"DIRKNAME,ERKNAME"`; each table by name
/// (with or without the `ARKODE_` prefix) or by ARKODE's numeric id. Otherwise why not, once
/// for each name that is wrong.
fn tables_named(method: Method, written: &str) -> Result<RkMethod, Vec<String>> {
    let value = written.trim();
    match method {
        Method::Dirk => table_named(value, true).map(RkMethod::Dirk).map_err(|why| vec![why]),
        Method::Erk => table_named(value, false).map(RkMethod::Erk).map_err(|why| vec![why]),
        _ => {
            if let Some((im, ex)) = value.split_once(',') {
                return match (table_named(im, true), table_named(ex, false)) {
                    (Ok(implicit), Ok(explicit)) => Ok(RkMethod::Ark { implicit, explicit }),
                    (im, ex) => Err(im.err().into_iter().chain(ex.err()).collect()),
                };
            }
            if let Some(p) = ark_pair(value) {
                let implicit = dirk_table(p.implicit).expect("a pair's tables exist");
                let explicit = erk_table(p.explicit).expect("a pair's tables exist");
                return Ok(RkMethod::Ark { implicit, explicit });
            }
            let pairs: Vec<&str> = ark_pairs().iter().map(|p| p.name).collect();
            Err(vec![format!(
                "unknown ARK pair '{value}'; valid pairs: {} (or the family name before the first '_'), or \"DIRKNAME,ERKNAME\"{}",
                pairs.join(", "),
                did_you_mean(without_prefix(value), &pairs)
            )])
        }
    }
}

/// A DIRK (`dirk`) or ERK table by name or numeric id, or why there is none — with the
/// method to use when the name is a table of the other kind.
fn table_named(name: &str, dirk: bool) -> Result<&'static ButcherTable, String> {
    let (kind, found, other) =
        if dirk { ("DIRK", dirk_table(name), erk_table(name)) } else { ("ERK", erk_table(name), dirk_table(name)) };
    if let Some(t) = found {
        return Ok(t);
    }
    let names = |tables: &'static [ButcherTable]| tables.iter().map(|t| t.name).collect::<Vec<&str>>();
    let (valid, other_valid) =
        if dirk { (names(dirk_tables()), names(erk_tables())) } else { (names(erk_tables()), names(dirk_tables())) };
    let n = without_prefix(name.trim());
    Err(if other.is_some() || other_valid.contains(&n) {
        let (article, use_instead) = if dirk { ("a", "Method=\"ERK\"") } else { ("an", "Method=\"DIRK\"") };
        format!(
            "'{n}' is not {article} {kind} table (use it with {use_instead}); valid {kind} tables: {}",
            valid.join(", ")
        )
    } else {
        format!(
            "unknown {kind} table '{}'; valid {kind} tables (by name or ARKODE's numeric id): {}{}",
            name.trim(),
            valid.join(", "),
            did_you_mean(n, &valid)
        )
    })
}

#[cfg(test)]
mod spgmr_limit_tests {
    #[test]
    fn max_iter_becomes_restarts() {
        use super::spgmr_limits;
        assert_eq!(spgmr_limits(None, None), (5, 0));
        assert_eq!(spgmr_limits(Some(10), None), (10, 0));
        assert_eq!(spgmr_limits(None, Some(20)), (5, 3));
        assert_eq!(spgmr_limits(None, Some(3)), (3, 0));
        assert_eq!(spgmr_limits(Some(30), Some(100)), (30, 3));
    }
}

#[cfg(test)]
mod table_name_tests {
    use super::{max_table_order, tables_named};
    use crate::config::Method;
    use crate::integrate::rk::RkMethod;

    fn names(method: Method, written: &str) -> Vec<&'static str> {
        match tables_named(method, written).expect("valid") {
            RkMethod::Dirk(t) | RkMethod::Erk(t) => vec![t.name],
            RkMethod::Ark { implicit, explicit } => vec![implicit.name, explicit.name],
        }
    }

    fn why(method: Method, written: &str) -> String {
        tables_named(method, written).expect_err("an error").join(" | ")
    }

    #[test]
    fn names_resolve_with_or_without_the_prefix_and_as_pairs() {
        assert_eq!(names(Method::Dirk, "ARKODE_SDIRK_2_1_2"), ["SDIRK_2_1_2"]);
        assert_eq!(names(Method::Erk, "DORMAND_PRINCE_7_4_5"), ["DORMAND_PRINCE_7_4_5"]);
        assert_eq!(names(Method::Ark, "ARK437L2SA_7_3_4"), ["ARK437L2SA_DIRK_7_3_4", "ARK437L2SA_ERK_7_3_4"]);
        assert_eq!(
            names(Method::Ark, "ARKODE_KVAERNO_4_2_3, ARKODE_BOGACKI_SHAMPINE_4_2_3"),
            ["KVAERNO_4_2_3", "BOGACKI_SHAMPINE_4_2_3"]
        );
    }

    #[test]
    fn wrong_names_say_why_and_suggest() {
        let unknown = why(Method::Dirk, "SDIRK_2_1_3");
        assert!(
            unknown.contains("unknown DIRK table 'SDIRK_2_1_3'; valid DIRK tables (by name or ARKODE's numeric id): SDIRK_2_1_2, BILLINGTON_3_3_2"),
            "{unknown}"
        );
        assert!(unknown.ends_with("did you mean 'SDIRK_2_1_2'?"), "{unknown}");
        assert!(why(Method::Erk, "KVAERNO_4_2_3").contains("'KVAERNO_4_2_3' is not an ERK table"));
        assert!(why(Method::Ark, "ARK2_3_1_3").contains("unknown ARK pair"));
        let both = why(Method::Ark, "FEHLBERG_6_4_5,KVAERNO_4_2_3");
        assert!(both.contains("not a DIRK table") && both.contains("not an ERK table"), "{both}");
    }

    #[test]
    fn the_order_is_bounded_by_the_tables() {
        assert_eq!(max_table_order(Method::Dirk), 5);
        assert_eq!(max_table_order(Method::Bdf), 5);
    }
}
