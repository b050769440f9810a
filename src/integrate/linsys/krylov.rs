//! One SPGMR solve of the Newton system: the operator `M v = v − γ J v` (from the assembled
//! Jacobian or by difference quotients) and the preconditioner applications.

use super::Precon;
use crate::integrate::OdeSystem;
use crate::integrate::RhsError;
use crate::linalg::krylov::spgmr::{Spgmr, SpgmrParams};
use crate::linalg::krylov::{LinOp, PrecSide, Precond};
use crate::linalg::{newton_matrix_mul, LinearSolver, LinearSolverError};

/// SUNLinSolSolve's return as cvLsSolve interprets it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct KrylovOutcome {
    pub(super) iterations: usize,
    pub(super) status: KrylovStatus,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum KrylovStatus {
    Success,
    /// SUNLS_RES_REDUCED: the residual went down but not below the tolerance.
    ResidualReduced,
    /// SUNLS_CONV_FAIL, SUNLS_QRFACT_FAIL or a recoverable operator failure.
    Failed,
}

/// One SPGMR solve (s1 = s2 = the error weights, x₀ = 0) with the configured
/// preconditioner; returns the outcome in cvLsSolve's terms and the preconditioner
/// applications.
#[allow(clippy::too_many_arguments)]
pub(super) fn run_krylov(
    solver: &mut Spgmr,
    op: &mut dyn LinOp,
    precond: &mut Precon,
    side: PrecSide,
    ewt: &[f64],
    b: &[f64],
    x: &mut [f64],
    delta: f64,
) -> (KrylovOutcome, u64) {
    let params = solver.params();
    if params.side != side {
        solver.set_params(SpgmrParams { side, ..params });
    }
    solver.set_zero_guess(true);
    let (result, count) = match precond {
        Precon::None => (solver.solve(op, None, x, b, Some(ewt), Some(ewt), delta), 0),
        Precon::Jacobi(j) => {
            let mut p = JacobiApply { pinv: &j.pinv, count: 0 };
            let r = solver.solve(op, Some(&mut p), x, b, Some(ewt), Some(ewt), delta);
            (r, p.count)
        }
        Precon::Solver(s) => {
            let mut p = SolverApply { solver: s.as_mut(), count: 0 };
            let r = solver.solve(op, Some(&mut p), x, b, Some(ewt), Some(ewt), delta);
            (r, p.count)
        }
    };
    let outcome = match result {
        Ok(info) => KrylovOutcome {
            iterations: info.iterations,
            status: if info.converged {
                KrylovStatus::Success
            } else if info.residual_reduced {
                KrylovStatus::ResidualReduced
            } else {
                KrylovStatus::Failed
            },
        },
        // Operator/preconditioner failures and QR breakdowns are recoverable in cvLsSolve.
        Err(_) => KrylovOutcome { iterations: 0, status: KrylovStatus::Failed },
    };
    (outcome, count)
}

/// `M v = v − γ J v`, J·v from the CSR values when there is a matrix, else cvLsDQJtimes.
pub(super) struct NewtonOperator<'a> {
    gamma: f64,
    t: f64,
    jac: Option<crate::linalg::Jacobian<'a>>,
    y: &'a [f64],
    fy: &'a [f64],
    ewt: &'a [f64],
    work: Option<&'a mut [f64]>,
    sys: Option<&'a mut dyn OdeSystem>,
    pub(super) jtimes: u64,
    pub(super) dq_evals: u64,
    pub(super) failed: Option<RhsError>,
}

impl<'a> NewtonOperator<'a> {
    pub(super) fn matrix(gamma: f64, jac: crate::linalg::Jacobian<'a>) -> Self {
        NewtonOperator {
            gamma,
            t: 0.0,
            jac: Some(jac),
            y: &[],
            fy: &[],
            ewt: &[],
            work: None,
            sys: None,
            jtimes: 0,
            dq_evals: 0,
            failed: None,
        }
    }

    pub(super) fn matrix_free(
        gamma: f64,
        t: f64,
        y: &'a [f64],
        fy: &'a [f64],
        ewt: &'a [f64],
        work: &'a mut [f64],
        sys: &'a mut dyn OdeSystem,
    ) -> Self {
        NewtonOperator {
            gamma,
            t,
            jac: None,
            y,
            fy,
            ewt,
            work: Some(work),
            sys: Some(sys),
            jtimes: 0,
            dq_evals: 0,
            failed: None,
        }
    }
}

impl LinOp for NewtonOperator<'_> {
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), LinearSolverError> {
        self.jtimes += 1;
        if let Some(j) = &self.jac {
            newton_matrix_mul(self.gamma, j, x, y);
            return Ok(());
        }
        let (Some(sys), Some(work)) = (self.sys.as_mut(), self.work.as_mut()) else {
            return Err(LinearSolverError::NotFinite { solver: "spgmr" });
        };
        let (e, r) = crate::integrate::dq::dq_jtimes(&mut **sys, self.t, self.y, self.fy, x, self.ewt, y, work);
        self.dq_evals += e;
        if let Err(err) = r {
            self.failed = Some(err);
            return Err(LinearSolverError::NotFinite { solver: "spgmr" });
        }
        for i in 0..x.len() {
            y[i] = x[i] - self.gamma * y[i];
        }
        Ok(())
    }
}

struct JacobiApply<'a> {
    pinv: &'a [f64],
    count: u64,
}

impl Precond for JacobiApply<'_> {
    fn apply(&mut self, r: &[f64], z: &mut [f64]) -> Result<(), LinearSolverError> {
        self.count += 1;
        for i in 0..r.len() {
            z[i] = self.pinv[i] * r[i];
        }
        Ok(())
    }
}

struct SolverApply<'a> {
    solver: &'a mut dyn LinearSolver,
    count: u64,
}

impl Precond for SolverApply<'_> {
    fn apply(&mut self, r: &[f64], z: &mut [f64]) -> Result<(), LinearSolverError> {
        self.count += 1;
        z.copy_from_slice(r);
        self.solver.solve_in_place(z)
    }
}
