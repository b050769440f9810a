//! Time integration: the systems integrators see, their statistics and failures, and the
//! methods (Engine `BackwardEuler_i`, CVODE-equivalent BDF, ARKODE-equivalent DIRK/ARK/ERK).
//!
//! Integrators see an [`OdeSystem`] and a `Box<dyn LinearSolver>`; they never name a
//! concrete solver, model or file.

pub mod backward_euler;
pub mod bdf;
pub mod dq;
pub mod initial_step;
pub mod linsys;
pub mod nonlinear;
pub mod options;
#[cfg(any(test, feature = "testing"))]
pub mod problems;
pub mod rk;
pub mod roots;

use crate::checkpoint::{PersistError, Value};
use crate::linalg::{DenseMat, Jacobian, SystemStructure};
use serde::Serialize;
use thiserror::Error;

/// Times closer than `FUZZ_FACTOR · uround · (|t| + |h|)` are the same time
/// (cvode_impl.h / arkode_impl.h, SUNDIALS 6.4.1).
pub(crate) const FUZZ_FACTOR: f64 = 100.0;
/// `1 + 1e-6`: a step within this factor of the minimum step is at the minimum
/// (cvode_impl.h / arkode_impl.h, SUNDIALS 6.4.1).
pub(crate) const ONEPSM: f64 = 1.000001;

/// Storage for J = ∂f/∂x: values in the fixed CSR pattern, plus a dense copy only when a
/// solver asked for one.
#[derive(Clone, Debug)]
pub struct JacobianStorage {
    /// J's values, one per entry of `structure.pattern`, in CSR order.
    pub values: Vec<f64>,
    /// A dense n×n copy, kept only for solvers that need one
    /// ([`JacobianStorage::scatter_to_dense`] fills it).
    pub dense: Option<DenseMat>,
}

impl JacobianStorage {
    /// Zeroed storage for `structure`'s pattern, with a dense matrix when `dense`.
    pub fn new(structure: &SystemStructure, dense: bool) -> Self {
        let n = structure.n();
        JacobianStorage { values: vec![0.0; structure.pattern.nnz()], dense: dense.then(|| DenseMat::zeros(n, n)) }
    }

    /// The values as a [`Jacobian`] over `structure`'s pattern.
    pub fn view<'a>(&'a self, structure: &'a SystemStructure) -> Jacobian<'a> {
        Jacobian { pattern: &structure.pattern, values: &self.values, dense: self.dense.as_ref() }
    }

    /// Copy the CSR values into the dense matrix, if there is one.
    pub fn scatter_to_dense(&mut self, structure: &SystemStructure) {
        if let Some(d) = self.dense.as_mut() {
            d.fill(0.0);
            for (k, (i, j)) in structure.pattern.entries().enumerate() {
                d.set(i, j, self.values[k]);
            }
        }
    }
}

/// Absolute tolerance: one value or one per state.
#[derive(Clone, Debug, PartialEq)]
pub enum AbsTol {
    /// The same absolute tolerance for every state (CVodeSStolerances).
    Scalar(f64),
    /// One absolute tolerance per state (CVodeSVtolerances).
    Vector(Vec<f64>),
}

impl AbsTol {
    /// One value per state; `None` when a vector has the wrong length.
    pub fn per_state(&self, n: usize) -> Option<Vec<f64>> {
        match self {
            AbsTol::Scalar(a) => Some(vec![*a; n]),
            AbsTol::Vector(v) => (v.len() == n).then(|| v.clone()),
        }
    }
}

/// The checks every adaptive method makes of its start: `y0` has `n` values, `rtol ≥ 0`, and
/// one finite non-negative absolute tolerance per state (returned). The error names the
/// option and says why.
pub fn checked_tolerances(n: usize, y0: &[f64], rtol: f64, atol: &AbsTol) -> Result<Vec<f64>, (&'static str, String)> {
    if y0.len() != n {
        return Err(("y0", format!("length {} but the system has {n} states", y0.len())));
    }
    if !(rtol >= 0.0 && rtol.is_finite()) {
        return Err(("RelTol", format!("{rtol} is not a non-negative number")));
    }
    let atol = match atol {
        AbsTol::Scalar(a) => vec![*a; n],
        AbsTol::Vector(v) if v.len() == n => v.clone(),
        AbsTol::Vector(v) => return Err(("AbsTol", format!("{} values for {n} states", v.len()))),
    };
    if atol.iter().any(|a| !(*a >= 0.0 && a.is_finite())) {
        return Err(("AbsTol", "values must be non-negative numbers".into()));
    }
    Ok(atol)
}

/// SUNDIALS' error weights `w_i = 1/(rtol·|y_i| + atol_i)`; the first non-positive
/// denominator is returned as `(index, value)`.
pub fn error_weights(rtol: f64, atol: &[f64], y: &[f64], ewt: &mut [f64]) -> Result<(), (usize, f64)> {
    for i in 0..y.len() {
        let t = rtol * y[i].abs() + atol[i];
        if t.is_nan() || t <= 0.0 {
            return Err((i, t));
        }
        ewt[i] = 1.0 / t;
    }
    Ok(())
}

/// A right-hand side that could not be evaluated.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum RhsError {
    /// A non-finite derivative: recoverable (the integrator cuts the step), as CVODE treats
    /// a recoverable RHS error.
    #[error(
        "right-hand side of '{object}' is not finite at t = {t}{}",
        .state.as_ref().map_or(String::new(), |s| format!(" (state {s})"))
    )]
    NonFinite {
        /// The object whose derivative is not finite (`system` when an integrator's own
        /// check of f found it).
        object: String,
        /// The state's name, when known.
        state: Option<String>,
        /// The time of the evaluation.
        t: f64,
    },
    /// A non-finite entry of ∂f/∂x: recoverable as a non-finite derivative is.
    #[error(
        "the Jacobian of '{object}' is not finite at t = {t}{}",
        .state.as_ref().map_or(String::new(), |s| format!(" (in the row of state {s})"))
    )]
    JacobianNonFinite {
        /// The object whose block holds the entry.
        object: String,
        /// The state of the entry's row, when known.
        state: Option<String>,
        /// The time of the evaluation.
        t: f64,
    },
}

/// What an integrator integrates: `dx/dt = f(t, x)` with a Jacobian in a fixed pattern.
pub trait OdeSystem {
    /// The number of states n.
    fn n_states(&self) -> usize;

    /// The fixed pattern of J and the SimObject topology.
    fn structure(&self) -> &SystemStructure;

    /// `dxdt ← f(t, x)`.
    fn rhs(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), RhsError>;

    /// True when [`OdeSystem::jacobian`] is exact (every block analytical). An integrator
    /// that has its own difference quotients (CVODE's) uses those otherwise.
    fn jacobian_is_analytical(&self) -> bool;

    /// J at (t, x) into `jac.values` (and `jac.dense` if present). Blocks that are not
    /// analytical are filled by finite differences over their own object.
    fn jacobian(&mut self, t: f64, x: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError>;

    /// Evaluations of object functions that [`OdeSystem::jacobian`] spent on finite
    /// differences so far, in units of full right-hand-side evaluations.
    fn jacobian_fd_rhs_evals(&self) -> u64 {
        0
    }

    /// True when part of f is marked explicit (`ExplicitRate`, `Treatment="explicit"`):
    /// an IMEX method then splits `f = f_E + f_I`. Every other method uses [`OdeSystem::rhs`],
    /// the sum.
    fn has_explicit_part(&self) -> bool {
        false
    }

    /// The explicit part `f_E` (zero when there is none).
    fn rhs_explicit(&mut self, _t: f64, _x: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        f.fill(0.0);
        Ok(())
    }

    /// The implicit part `f_I = f − f_E` (all of f when there is no explicit part).
    fn rhs_implicit(&mut self, t: f64, x: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        self.rhs(t, x, f)
    }

    /// ∂f_I/∂x in the same pattern as [`OdeSystem::jacobian`].
    fn jacobian_implicit(&mut self, t: f64, x: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        self.jacobian(t, x, jac)
    }
}

/// The implicit part of a split system seen as a system of its own, so that the linear
/// layer (Jacobians, difference quotients, J·v) works on `f_I` under an IMEX method.
pub struct ImplicitPart<'a>(pub &'a mut dyn OdeSystem);

impl OdeSystem for ImplicitPart<'_> {
    fn n_states(&self) -> usize {
        self.0.n_states()
    }

    fn structure(&self) -> &SystemStructure {
        self.0.structure()
    }

    fn rhs(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), RhsError> {
        self.0.rhs_implicit(t, x, dxdt)
    }

    fn jacobian_is_analytical(&self) -> bool {
        self.0.jacobian_is_analytical()
    }

    fn jacobian(&mut self, t: f64, x: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        self.0.jacobian_implicit(t, x, jac)
    }

    fn jacobian_fd_rhs_evals(&self) -> u64 {
        self.0.jacobian_fd_rhs_evals()
    }
}

/// Counters every method fills (zero where a counter does not apply). The field names are
/// the `--stats` JSON keys.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct IntegratorStats {
    /// Steps taken (CVodeGetNumSteps, `nst`).
    pub steps: u64,
    /// Right-hand-side evaluations, including those spent on difference quotients.
    pub rhs_evals: u64,
    /// The part of `rhs_evals` spent on difference-quotient Jacobians and J·v products.
    pub rhs_evals_jac: u64,
    /// Jacobian evaluations (CVodeGetNumJacEvals, `nje`).
    pub jac_evals: u64,
    /// Linear-solver setups (CVodeGetNumLinSolvSetups, `nsetups`).
    pub lin_setups: u64,
    /// Nonlinear-solver iterations, Newton or fixed-point (CVodeGetNumNonlinSolvIters, `nni`).
    pub newton_iters: u64,
    /// Nonlinear-solver convergence failures, bad-Jacobian retries included for BDF and the
    /// Runge–Kutta methods (CVodeGetNumNonlinSolvConvFails, `nnf`, in SUNDIALS 6.4.1).
    pub newton_conv_fails: u64,
    /// Error-test failures (CVodeGetNumErrTestFails, `netf`).
    pub err_test_fails: u64,
    /// Linear (Krylov) iterations (CVodeGetNumLinIters, `nli`); for `BackwardEuler_i` those of
    /// an iterative Engine solver.
    pub lin_iters: u64,
    /// Linear-solver convergence failures (CVodeGetNumLinConvFails, `ncfl`).
    pub lin_conv_fails: u64,
    /// Preconditioner solves (CVodeGetNumPrecSolves, `nps`).
    pub prec_solves: u64,
    /// Jacobian-times-vector products (CVodeGetNumJtimesEvals, `njtimes`).
    pub jtimes_evals: u64,
    /// Order of the last step (CVodeGetLastOrder, `qu`; the main table's order for the
    /// Runge–Kutta methods).
    pub last_order: u32,
    /// Size of the last step taken (CVodeGetLastStep, `hu`).
    pub last_step: f64,
    /// Step attempts, failed ones included (ARKODE's nst_attempts; BDF: 0).
    pub step_attempts: u64,
    /// Evaluations of the explicit and the implicit part (ARKODE's nfe and nfi; the other
    /// methods count everything in `rhs_evals` and leave these 0).
    pub rhs_evals_explicit: u64,
    /// Evaluations of the implicit part (ARKODE's nfi).
    pub rhs_evals_implicit: u64,
    /// Evaluations of the event functions (CVodeGetNumGEvals, `nge`).
    pub root_evals: u64,
    /// BDF: order reductions by stability limit detection (CVodeGetNumStabLimOrderReds).
    pub stability_order_reductions: u64,
}

crate::persist_fields!(IntegratorStats {
    steps,
    rhs_evals,
    rhs_evals_jac,
    jac_evals,
    lin_setups,
    newton_iters,
    newton_conv_fails,
    err_test_fails,
    lin_iters,
    lin_conv_fails,
    prec_solves,
    jtimes_evals,
    last_order,
    last_step,
    step_attempts,
    rhs_evals_explicit,
    rhs_evals_implicit,
    root_evals,
    stability_order_reductions,
});

/// Why a callback of an implicit stage (the Jacobian, the linear setup or solve, the
/// right-hand side) failed. Typed so that a failure reaches the caller as what it is.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum StageError {
    /// The right-hand side could not be evaluated (not finite).
    #[error(transparent)]
    Rhs(#[from] RhsError),
    /// The linear solver failed (singular matrix, no convergence, non-finite values).
    #[error(transparent)]
    LinearSolver(#[from] crate::linalg::LinearSolverError),
    /// The Jacobian has a NaN or an infinity.
    #[error("the Jacobian is not finite at t = {t}")]
    JacobianNotFinite {
        /// Where it was evaluated.
        t: f64,
    },
    /// SUNDIALS' SPGMR did not reach its tolerance (SUNLS_RES_REDUCED or a failure).
    #[error("SPGMR did not converge")]
    KrylovNoConvergence,
}

/// Why an integration stopped early, in CVODE's terms.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum FailReason {
    /// `max_steps` steps were taken in one `advance` call (CVODE's `CV_TOO_MUCH_WORK`).
    #[error("too much work: {max_steps} steps (<StepControl MaxSteps>) taken without reaching the next output time")]
    TooMuchWork {
        /// The limit (`<StepControl MaxSteps>`, CVodeSetMaxNumSteps).
        max_steps: u64,
    },
    /// The error test failed `fails` times on one step (`CV_ERR_FAILURE`).
    #[error("the error test failed repeatedly ({fails} times) with h = {h:e}")]
    ErrorTestFailures {
        /// Error-test failures on the step (the CVodeSetMaxErrTestFails limit).
        fails: u32,
        /// The step size of the last attempt.
        h: f64,
    },
    /// The nonlinear solver failed to converge `fails` times on one step (`CV_CONV_FAILURE`).
    #[error("the nonlinear solver failed to converge repeatedly ({fails} times) with h = {h:e}")]
    ConvergenceFailures {
        /// Convergence failures on the step (`BackwardEuler_i`: its halvings).
        fails: u32,
        /// The step size of the last attempt.
        h: f64,
    },
    /// A step kept failing with `|h|` at the minimum step size (CVODE returns
    /// `CV_ERR_FAILURE` or `CV_CONV_FAILURE` there).
    #[error("the step size h = {h:e} fell below the minimum {h_min:e}")]
    StepBelowMinimum {
        /// The step size reached.
        h: f64,
        /// The minimum (`<StepControl StepMin>`, CVodeSetMinStep).
        h_min: f64,
    },
    /// The right-hand side was not finite where no retry is left: at the first evaluation,
    /// or on every retry of a step (CVODE's `CV_FIRST_RHSFUNC_ERR` / `CV_REPTD_RHSFUNC_ERR`).
    #[error("the model produced a non-finite value and the failure is unrecoverable: {0}")]
    RhsNonFinite(RhsError),
    /// A failure of the linear-system layer that no retry resolves (CVODE's `CV_LSETUP_FAIL`
    /// / `CV_LSOLVE_FAIL`), with its message.
    #[error("linear solver failure: {0}")]
    LinearSolver(StageError),
    /// An error weight `1/(RelTol·|y| + AbsTol)` became non-positive or not finite
    /// (CVODE's and ARKODE's illegal-input failure).
    #[error("an error weight became non-positive at t = {t}")]
    BadErrorWeight {
        /// The time of the state whose weight failed.
        t: f64,
    },
    /// The stop flag was set (SIGINT/SIGTERM): the run ended after the last completed step.
    #[error("interrupted after the step to this time")]
    Interrupted,
    /// An event function could not be evaluated, or two of its zeros are closer than the
    /// root search's tolerance.
    #[error("event: {0}")]
    Event(String),
}

impl FailReason {
    /// What a user can try, in the input file's terms.
    pub fn hint(&self) -> &'static str {
        match self {
            FailReason::TooMuchWork { .. } => {
                "raise <StepControl MaxSteps> (CVodeSetMaxNumSteps / ARKodeSetMaxNumSteps), or loosen <Tolerances>"
            }
            FailReason::ErrorTestFailures { .. } => {
                "loosen <Tolerances RelTol/AbsTol>, or raise CVodeSetMaxErrTestFails / ARKodeSetMaxErrTestFails"
            }
            FailReason::ConvergenceFailures { .. } => {
                "check the Jacobian with <Diagnostics><Settings><JacobianVerify/></Settings></Diagnostics>, or raise CVodeSetMaxNonlinIters / ARKodeSetMaxNonlinIters"
            }
            FailReason::StepBelowMinimum { .. } => "lower <StepControl StepMin>, or loosen <Tolerances>",
            FailReason::RhsNonFinite(_) => "the model produced NaN or Inf: check its parameters and initial state",
            FailReason::LinearSolver(StageError::LinearSolver(crate::linalg::LinearSolverError::Singular { .. })) => {
                "the Newton matrix I − γJ is singular at this step: let the step shrink (a lower <StepControl StepMin>), or check the Jacobian with <JacobianVerify/>"
            }
            FailReason::LinearSolver(
                StageError::KrylovNoConvergence | StageError::LinearSolver(crate::linalg::LinearSolverError::NoConvergence { .. }),
            ) => {
                "the iterative solver did not converge: raise <LinearSolver MaxIter>, use a preconditioner, or choose a direct <LinearSolver Type>"
            }
            FailReason::LinearSolver(_) => "try another <LinearSolver Type>, or check the Jacobian with <JacobianVerify/>",
            FailReason::BadErrorWeight { .. } => {
                "a state reached a size where RelTol·|y| + AbsTol is 0: give <Tolerances AbsTol> > 0 for every state"
            }
            FailReason::Interrupted => "the output up to the last output time reached is kept",
            FailReason::Event(_) => "check the event's When expression: it must be finite along the run",
        }
    }
}

/// A failed integration: where it got to, why, and the statistics so far.
#[derive(Clone, Debug, Error, PartialEq)]
#[error("integration failed at t = {t}: {reason}")]
pub struct IntegrationError {
    /// The time the integration reached (the end of the last completed step).
    pub t: f64,
    /// Why it stopped.
    pub reason: FailReason,
    /// Boxed: the error travels up every `advance` call and should stay small.
    pub stats: Box<IntegratorStats>,
}

/// A time integrator at the level of single steps, driven by the one run loop every method
/// shares (`simulation::Driver`): take a step toward the stop time given at construction,
/// give the solution anywhere inside the last step, re-initialise after a discontinuity.
/// The loop, not the method, handles output times, events, `MaxSteps` and interrupts.
pub trait Integrator: Send {
    /// The method's keyword, for statistics.
    fn method(&self) -> &'static str;

    /// The time the last step reached (the start time before the first).
    fn t(&self) -> f64;

    /// CVODE's `cv_h`: the size of the last step taken, or of the first one before it is
    /// taken (the scale of the root search's time tolerance).
    fn h(&self) -> f64;

    /// The end of the run, given at construction: no step passes it.
    fn stop_time(&self) -> f64;

    /// Steps allowed between two output times (CVODE's `mxstep`; 0 for no limit).
    fn max_steps(&self) -> u64;

    /// Whether the first step has been prepared ([`Integrator::start`]) since construction or
    /// the last [`Integrator::reinit`].
    fn started(&self) -> bool;

    /// Prepare the first step (CVODE's first-call block: f(t0, y0) and the initial step
    /// size); nothing once started.
    fn start(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError>;

    /// Take one step toward the stop time, retrying failed attempts as the method does.
    fn step(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError>;

    /// Whether the last step reached `tout` (CVODE's `(t_n − tout)·h ≥ 0`; a fixed-step
    /// method allows for the rounding of `t += h`).
    fn reached(&self, tout: f64) -> bool;

    /// The state at [`Integrator::t`].
    fn state(&self, y: &mut [f64]);

    /// The state at `t` inside the last step (`CVodeGetDky(t, 0)`, ARKODE's Hermite
    /// interpolant, implicit Euler's linear interpolant); at the start, the initial state.
    fn interpolate(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &mut [f64]) -> Result<(), IntegrationError>;

    /// `y += dt·y'(t_n)` as the method knows the derivative (CVODE's `y + (dt/h)·zn[1]`), the
    /// nudge the root search takes just past a zero.
    fn nudge(&mut self, sys: &mut dyn OdeSystem, y: &mut [f64], dt: f64) -> Result<(), IntegrationError>;

    /// Start again at `(t, y)` after a discontinuity, as `CVodeReInit` does: the history
    /// dropped, order 1, a fresh initial step and Jacobian at the next step; the counters of
    /// the statistics are kept. Fails when an error weight of `y` is not positive.
    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<(), IntegrationError>;

    /// The counters so far.
    fn stats(&self) -> IntegratorStats;

    /// A failure at the current point, with the statistics so far.
    fn failure(&self, reason: FailReason) -> IntegrationError;

    /// The method's whole history between two steps, for a checkpoint: what the next step
    /// reads (BDF: the Nordsieck array, step size and order, the waiting counter, the error-test
    /// and convergence history; Runge–Kutta: the step, the controller's history, the last
    /// stage and the interpolant), the Jacobian-reuse state with the kept J and γ, and the
    /// counters.
    fn save_state(&self) -> Value;

    /// Take a history [`Integrator::save_state`] saved from this method built from the same
    /// configuration. The Newton matrix is factorized again from the saved J and γ, so the
    /// next step does what the saved run's did. After an error the integrator is unusable.
    fn restore_state(&mut self, sys: &mut dyn OdeSystem, saved: &Value) -> Result<(), PersistError>;
}

/// CVODE's and ARKODE's output test, `(t_n − tout)·h ≥ 0`: the last step reached `tout`
/// (before the first step, only `tout = t_0` is reached).
pub(crate) fn step_reached(started: bool, tn: f64, h: f64, tout: f64) -> bool {
    if started {
        (tn - tout) * h >= 0.0
    } else {
        tout == tn
    }
}

/// Set from outside to end an integration after the current step.
pub type StopFlag = std::sync::Arc<std::sync::atomic::AtomicBool>;

/// Whether the stop flag, if any, is set.
pub fn stop_requested(flag: &Option<StopFlag>) -> bool {
    flag.as_ref().is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
}
