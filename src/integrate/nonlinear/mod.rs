//! Nonlinear iterations for implicit stages, written as SUNDIALS' `SUNNonlinearSolver`:
//! the solver knows nothing about ODEs. The integrator (Backward Euler, BDF, DIRK) implements
//! [`NonlinearSystem`] — residual, linear setup, linear solve and convergence test — and the
//! solver drives it.

pub mod fixed_point;
pub mod newton;

pub use fixed_point::{FixedPoint, FixedPointParams};
pub use newton::{Newton, NewtonParams};

use super::StageError;
use std::fmt;

/// A failure inside a callback of the nonlinear system.
#[derive(Clone, Debug, PartialEq)]
pub enum SysFail {
    /// Retry is possible (with a fresh Jacobian or a smaller step).
    Recoverable(StageError),
    /// Give up the integration.
    Fatal(StageError),
}

impl fmt::Display for SysFail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SysFail::Recoverable(e) | SysFail::Fatal(e) => write!(f, "{e}"),
        }
    }
}

/// Outcome of one convergence test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConvTest {
    /// The iteration has converged: stop with success.
    Converged,
    /// Not converged yet: iterate again (if iterations are left).
    Continue,
    /// The iteration is diverging or too slow: stop now (recoverable).
    Diverged,
}

/// The nonlinear system `F(ycor) = 0` posed by an implicit method, in terms of the
/// correction `ycor` to the predicted solution.
pub trait NonlinearSystem {
    /// `r ← F(ycor)`.
    fn residual(&mut self, ycor: &[f64], r: &mut [f64]) -> Result<(), SysFail>;

    /// Prepare the linear solver (re-form and factorize `I − γJ`), refreshing J when
    /// `jbad` or the method's own rules say so. Returns whether J is now current (`jcur`).
    fn lsetup(&mut self, jbad: bool) -> Result<bool, SysFail>;

    /// Solve `M δ = b` in place with the prepared linear solver.
    fn lsolve(&mut self, b: &mut [f64]) -> Result<(), SysFail>;

    /// Test convergence after iteration `m` (0-based) with update `delta`.
    fn conv_test(&mut self, m: usize, ycor: &[f64], delta: &[f64]) -> ConvTest;

    /// False when the system has no linear setup at all (SUNDIALS: `LSetup == NULL`, e.g.
    /// matrix-free GMRES without a preconditioner); the solver then never retries with a
    /// refreshed Jacobian.
    fn has_lsetup(&self) -> bool {
        true
    }
}

/// The nonlinear solver failed.
#[derive(Clone, Debug, PartialEq)]
pub enum NlsError {
    /// Did not converge; the integrator may retry with a smaller step.
    ConvergenceFailure,
    /// A callback failed recoverably (e.g. a non-finite residual or a singular matrix).
    Recoverable(StageError),
    /// A callback failed unrecoverably: the integration stops.
    Fatal(StageError),
}

/// What the step's last attempt left for the next nonlinear solve, and how a stage loop
/// ended (cvode.c `cvStep`'s and arkode_arkstep.c `arkStep_TakeStep_Z`'s `nflag`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum NFlag {
    /// The first attempt of a step.
    FirstCall,
    /// The stages were solved (Runge–Kutta).
    Success,
    /// The last attempt's nonlinear solve failed.
    PrevConvFail,
    /// The last attempt failed the error test.
    PrevErrFail,
    /// A stage's nonlinear solve failed to converge (recoverable; Runge–Kutta).
    ConvFail,
    /// The right-hand side failed recoverably (Runge–Kutta).
    RhsRecoverable,
}

/// The nonlinear iteration of an implicit method (SUNNonlinSol_Newton or
/// SUNNonlinSol_FixedPoint).
// Built once per integrator; boxing the larger variant would buy nothing.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Nls {
    /// Newton over the method's linear solver.
    Newton(Newton),
    /// Anderson-accelerated fixed point, no linear solver.
    FixedPoint(FixedPoint),
}

impl crate::checkpoint::Persist for Nls {
    fn save(&self) -> crate::checkpoint::Value {
        let (name, v) = match self {
            Nls::Newton(n) => ("newton", n.save()),
            Nls::FixedPoint(f) => ("fixed_point", f.save()),
        };
        crate::checkpoint::Value::Record(vec![(name.into(), v)])
    }

    fn load(&mut self, v: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        use crate::checkpoint::persist::Fields;
        match self {
            Nls::Newton(n) => Fields::of(v, &["newton"])?.load_into(n),
            Nls::FixedPoint(f) => Fields::of(v, &["fixed_point"])?.load_into(f),
        }
    }
}

/// What one solve added to the nonlinear solver's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct NlsCounts {
    /// Iterations.
    pub(crate) iters: u64,
    /// Convergence failures.
    pub(crate) conv_fails: u64,
}

impl Nls {
    /// Solve `sys` from `ycor` (Newton with a linear setup first when `call_setup`).
    pub(crate) fn solve(
        &mut self,
        sys: &mut dyn NonlinearSystem,
        ycor: &mut [f64],
        call_setup: bool,
    ) -> (Result<(), NlsError>, NlsCounts) {
        match self {
            Nls::Newton(newton) => {
                let (i0, f0) = (newton.iters, newton.conv_fails);
                let r = newton.solve(sys, ycor, call_setup);
                (r, NlsCounts { iters: newton.iters - i0, conv_fails: newton.conv_fails - f0 })
            }
            Nls::FixedPoint(fp) => {
                let (i0, f0) = (fp.iters, fp.conv_fails);
                let r = fp.solve(sys, ycor);
                (r, NlsCounts { iters: fp.iters - i0, conv_fails: fp.conv_fails - f0 })
            }
        }
    }

    /// Convergence failures so far.
    pub(crate) fn conv_fails(&self) -> u64 {
        match self {
            Nls::Newton(n) => n.conv_fails,
            Nls::FixedPoint(f) => f.conv_fails,
        }
    }
}
