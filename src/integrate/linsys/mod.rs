//! The linear-system layer every implicit method shares: the Jacobian (analytical, by
//! difference quotients, or none), the one Jacobian-reuse policy, the Newton matrix
//! `M = I − γJ` and its setup and solve over a direct solver (DENSE, BAND and every Engine
//! solver) or SUNDIALS' SPGMR with its preconditioners.
//!
//! It is CVODE's `cvode_ls.c` and ARKODE's `arkode_ls.c` (SUNDIALS 6.4.1), which are the
//! same module written twice: `cvLsSetup`/`arkLsSetup` decide from the same three facts
//! whether J is refreshed (steps since the last J, a failed convergence with a stale J,
//! the relative change of γ), and `cvNls`/`arkStep_Nls` decide from steps since the last
//! setup and the relative change of γ whether a setup is due at all. [`ReusePolicy`] holds
//! both rules; an integrator states where it is ([`Point`], the step count, why the last
//! attempt failed) and never names a solver.

mod krylov;
mod persist;

use crate::integrate::dq::{wrms_norm, DqJacobian};
use crate::integrate::nonlinear::SysFail;
use crate::integrate::{JacobianStorage, OdeSystem, RhsError, StageError};
use crate::linalg::krylov::spgmr::{Spgmr, SpgmrParams};
use crate::linalg::krylov::PrecSide;
use crate::linalg::{LinearSolver, LinearSolverStats, SolverKind};
use krylov::{run_krylov, KrylovStatus, NewtonOperator};

/// Where J comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum JacobianSource {
    /// `OdeSystem::jacobian` (CVodeSetJacFn / ARKodeSetJacFn).
    #[default]
    Analytical,
    /// cvLsDenseDQJac / arkLsDenseDQJac.
    DqDense,
    /// cvLsBandDQJac / arkLsBandDQJac with the given half-bandwidths.
    DqBand {
        /// Lower half-bandwidth.
        ml: usize,
        /// Upper half-bandwidth.
        mu: usize,
    },
    /// Column-coloured DQ over the CSR pattern.
    DqSparse,
    /// No matrix (matrix-free SPGMR with DQ J·v).
    None,
}

/// The preconditioner of SPGMR.
pub enum KrylovPreconditioner {
    /// No preconditioning (the side is then `PrecSide::None`).
    None,
    /// `P = diag(I − γJ)` from the system's Jacobian diagonal.
    Jacobi,
    /// A structured solver used as P (factorize at γ, solve).
    Solver(Box<dyn LinearSolver>),
}

/// The linear side of the nonlinear iteration.
pub enum LinearMethod {
    /// A direct solver (DENSE, BAND or an Engine solver) that factorizes `M` at each setup.
    Direct(Box<dyn LinearSolver>),
    /// SUNDIALS' SPGMR (modified Gram–Schmidt) with Krylov dimension `maxl` (CVODE's and
    /// ARKODE's default 5), `max_restarts` restarts (SUNDIALS' default 0) and the
    /// preconditioner on `side` (the CVODE 6.4.1 reference runs use `Left`).
    Spgmr {
        /// The Krylov dimension (SUNLinSol_SPGMR's `maxl`).
        maxl: usize,
        /// SUNLinSol_SPGMRSetMaxRestarts: at most `(max_restarts + 1)·maxl` iterations.
        max_restarts: usize,
        /// The side the preconditioner is applied on (ignored without one).
        side: PrecSide,
        /// The preconditioner.
        precond: KrylovPreconditioner,
    },
    /// No linear solver: the fixed-point iteration.
    FixedPoint,
}

/// When the Newton matrix is rebuilt and when J is refreshed: the one place that decides.
///
/// SUNDIALS 6.4.1: `cvNls` (cvode_nls.c) and `arkStep_Nls` (arkode_arkstep_nls.c) call the
/// setup on the first attempt of a step only when `nst == 0`, `nst ≥ nstlp + msbp` or
/// `|γ/γ_p − 1| > dgmax`, and on every retry after a failure; `cvLsSetup` and
/// `arkLsSetup` refresh J when `nst == 0`, `nst ≥ nstlj + msbj`, the last attempt failed
/// with a stale J and `|γ/γ_p − 1| < DGMAX_JBAD (0.2)`, or it failed for another reason.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReusePolicy {
    /// Steps between setups (CVodeSetLSetupFrequency / ARKodeSetLSetupFrequency, 20).
    pub msbp: u64,
    /// Relative change of γ that forces a setup (CVodeSetDeltaGammaMaxLSetup 0.3,
    /// ARKodeSetDeltaGammaMax 0.2).
    pub dgmax_lsetup: f64,
    /// Steps between Jacobian evaluations (CVodeSetMaxStepsBetweenJac /
    /// ARKodeSetJacEvalFrequency, 51).
    pub msbj: u64,
    /// CVLS_DGMAX / ARKLS_DGMAX: after a bad-J failure, J is refreshed only while γ changed
    /// by less than this (a larger change of γ is tried first with the old J).
    pub dgmax_jbad: f64,
}

impl ReusePolicy {
    /// CVODE 6.4.1's defaults (cvode_impl.h, cvode_ls_impl.h).
    pub const CVODE: ReusePolicy = ReusePolicy { msbp: 20, dgmax_lsetup: 0.3, msbj: 51, dgmax_jbad: 0.2 };
    /// ARKODE 6.4.1's defaults (arkode_arkstep_impl.h MSBP 20, DGMAX 0.2; arkode_ls_impl.h
    /// ARKLS_MSBJ 51, ARKLS_DGMAX 0.2).
    pub const ARKODE: ReusePolicy = ReusePolicy { msbp: 20, dgmax_lsetup: 0.2, msbj: 51, dgmax_jbad: 0.2 };
}

/// Why the setup is called, as the nonlinear solver and the integrator report it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConvFail {
    /// First attempt of the step, or the retry after an error-test failure.
    NoFailures,
    /// The nonlinear solve failed with a stale Jacobian.
    BadJ,
    /// The previous attempt of this step failed to converge.
    Other,
}

/// The point the Newton matrix is formed at.
#[derive(Clone, Copy, Debug)]
pub struct Point<'a> {
    /// The time t.
    pub t: f64,
    /// The iterate y the matrix is formed at.
    pub y: &'a [f64],
    /// f(t, y), for difference quotients.
    pub fy: &'a [f64],
    /// The error weights, for the difference-quotient increments and SPGMR's WRMS norm.
    pub ewt: &'a [f64],
    /// The current step size h (in the difference-quotient minimum increment).
    pub h: f64,
    /// γ of `M = I − γJ` (BDF: `h·rl1`; DIRK: `h·a_ii`; implicit Euler: h).
    pub gamma: f64,
}

/// The layer's counters (CVodeGetNumJacEvals, …; the same in ARKODE).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearStats {
    /// Jacobian evaluations (`nje`, CVodeGetNumJacEvals).
    pub jac_evals: u64,
    /// Setups of the Newton matrix or preconditioner (`nsetups`, CVodeGetNumLinSolvSetups).
    pub setups: u64,
    /// Right-hand-side evaluations spent on difference quotients (J and J·v).
    pub rhs_evals_dq: u64,
    /// SPGMR iterations (`nli`, CVodeGetNumLinIters).
    pub lin_iters: u64,
    /// SPGMR solves that did not converge (`ncfl`, CVodeGetNumLinConvFails).
    pub lin_conv_fails: u64,
    /// Preconditioner solves (`nps`, CVodeGetNumPrecSolves).
    pub prec_solves: u64,
    /// Preconditioner setups that refreshed J (`npe`, CVodeGetNumPrecEvals).
    pub prec_evals: u64,
    /// J·v products (`njtimes`, CVodeGetNumJtimesEvals).
    pub jtimes_evals: u64,
    /// Bad-Jacobian retries inside the nonlinear solver (SUNDIALS ≥ 6.2 counts them in nnf).
    pub bad_j_retries: u64,
}

/// Invalid combination of linear method, nonlinear iteration and Jacobian source.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearConfigError {
    /// The option at fault (`Jacobian`).
    pub option: &'static str,
    /// Why the combination is invalid.
    pub reason: &'static str,
}

struct Jacobi {
    pinv: Vec<f64>,
    warned: bool,
}

enum Precon {
    None,
    Jacobi(Jacobi),
    Solver(Box<dyn LinearSolver>),
}

// One per integrator: the size difference between variants does not matter.
#[allow(clippy::large_enum_variant)]
enum Linear {
    Direct(Box<dyn LinearSolver>),
    Spgmr { solver: Spgmr, side: PrecSide, precond: Precon, x: Vec<f64>, work: Vec<f64> },
    None,
}

enum Jac {
    Analytical,
    Dq(DqJacobian),
    None,
}

/// `M = I − γJ` with its Jacobian, solver and reuse state.
pub struct LinearSystem {
    n: usize,
    policy: ReusePolicy,
    eplifac: f64,
    nrmfac: f64,
    linear: Linear,
    jac_src: Jac,
    /// SPGMR: J·v from the CSR values (a Jacobian source is configured) or by DQ.
    jv_from_matrix: bool,
    jac: JacobianStorage,
    /// γ of the last setup (`gammap`), and the step counts of the last setup and J.
    gammap: f64,
    nstlp: u64,
    nstlj: u64,
    jcur: bool,
    /// Whether `M = I − γ_p J` is factorized (or the preconditioner set up) from the kept J:
    /// a restored checkpoint factorizes it again.
    factored: bool,
    stats: LinearStats,
    /// Added to the solver's own counters: what a restored checkpoint's run had counted
    /// before this solver was built.
    solver_stats_base: LinearSolverStats,
    /// The solver's counters of a state being loaded, until [`LinearSystem::restore`]
    /// factorizes again.
    pending_solver_stats: Option<LinearSolverStats>,
    /// Why the last setup or solve failed, when it was the right-hand side.
    rhs_fail: Option<RhsError>,
    warnings: Vec<String>,
}

impl LinearSystem {
    /// `eps_lin`: the Krylov tolerance factor (CVodeSetEpsLin / ARKodeSetEpsLin, 0.05).
    pub fn new(
        sys: &dyn OdeSystem,
        method: LinearMethod,
        jacobian: JacobianSource,
        policy: ReusePolicy,
        eps_lin: f64,
    ) -> Result<LinearSystem, LinearConfigError> {
        let n = sys.n_states();
        let structure = sys.structure();
        let (linear, needs_matrix) = match method {
            LinearMethod::Direct(s) => {
                if jacobian == JacobianSource::None {
                    return Err(LinearConfigError {
                        option: "Jacobian",
                        reason: "a direct linear solver needs a Jacobian matrix",
                    });
                }
                let dense = s.needs_dense_jacobian();
                (Linear::Direct(s), Some(dense))
            }
            LinearMethod::Spgmr { maxl, max_restarts, side, precond } => {
                // A matrix is kept when J·v comes from it or a preconditioner reads it.
                let (precond, needs) = match precond {
                    KrylovPreconditioner::None => (Precon::None, None),
                    KrylovPreconditioner::Jacobi => {
                        (Precon::Jacobi(Jacobi { pinv: vec![1.0; n], warned: false }), Some(false))
                    }
                    KrylovPreconditioner::Solver(s) => {
                        let d = s.needs_dense_jacobian();
                        (Precon::Solver(s), Some(d))
                    }
                };
                // A direct (structural) solver preconditions from the right with the
                // preconditioned basis kept: with P = I − γ_p J exact but for γ and J's age, SPGMR
                // converges in about one iteration, and the kept basis makes that one
                // preconditioner solve per Newton iteration instead of two (the 2,000-body chain:
                // 2.03 s → 1.58 s). Approximate ones (ILUT, Jacobi) keep the configured side.
                let side = match &precond {
                    Precon::None => PrecSide::None,
                    Precon::Solver(s) if s.kind() == SolverKind::Direct => PrecSide::Right,
                    Precon::Solver(_) | Precon::Jacobi(_) => side,
                };
                let mut solver = Spgmr::new(n, SpgmrParams { maxl, max_restarts, side, classical_gs: false });
                if side == PrecSide::Right {
                    solver.keep_preconditioned_basis();
                }
                let needs = if jacobian == JacobianSource::None { needs } else { needs.or(Some(false)) };
                (Linear::Spgmr { solver, side, precond, x: vec![0.0; n], work: vec![0.0; n] }, needs)
            }
            LinearMethod::FixedPoint => (Linear::None, None),
        };
        let jv_from_matrix = matches!(linear, Linear::Spgmr { .. }) && jacobian != JacobianSource::None;
        let jac_src = match (needs_matrix, jacobian) {
            (None, _) => Jac::None,
            // Jacobian "none" with a preconditioner: its matrix is read from the model.
            (Some(_), JacobianSource::Analytical | JacobianSource::None) => Jac::Analytical,
            (Some(_), JacobianSource::DqDense) => Jac::Dq(DqJacobian::dense(structure)),
            (Some(_), JacobianSource::DqBand { ml, mu }) => Jac::Dq(DqJacobian::band(structure, ml, mu)),
            (Some(_), JacobianSource::DqSparse) => Jac::Dq(DqJacobian::sparse(structure)),
        };
        let jac = JacobianStorage::new(structure, needs_matrix.unwrap_or(false));
        Ok(LinearSystem {
            n,
            policy,
            eplifac: eps_lin,
            nrmfac: (n as f64).sqrt(),
            linear,
            jac_src,
            jv_from_matrix,
            jac,
            gammap: 0.0,
            nstlp: 0,
            nstlj: 0,
            jcur: false,
            factored: false,
            stats: LinearStats::default(),
            solver_stats_base: LinearSolverStats::default(),
            pending_solver_stats: None,
            rhs_fail: None,
            warnings: Vec::new(),
        })
    }

    /// After a re-initialisation of the integrator (`cvLsInitialize` from `CVodeReInit`'s
    /// next first call): no setup or Jacobian is reused, whatever the step count.
    pub fn restart(&mut self) {
        (self.gammap, self.nstlp, self.nstlj, self.jcur, self.factored) = (0.0, 0, 0, false, false);
    }

    /// False for the fixed-point iteration (no linear solver at all).
    pub fn is_newton(&self) -> bool {
        !matches!(self.linear, Linear::None)
    }

    /// SUNDIALS' `lsetup != NULL`: direct solvers, a preconditioner, or (here) J·v from an
    /// assembled Jacobian that must be refreshed by the same rules.
    pub fn has_setup(&self) -> bool {
        match &self.linear {
            Linear::Direct(_) => true,
            Linear::Spgmr { precond, .. } => !matches!(precond, Precon::None) || self.jv_from_matrix,
            Linear::None => false,
        }
    }

    /// The Jacobian-reuse policy in force.
    pub fn policy(&self) -> ReusePolicy {
        self.policy
    }

    /// γ of the last setup.
    pub fn gammap(&self) -> f64 {
        self.gammap
    }

    /// Before the first setup the integrator states the γ its ratios start from.
    pub fn set_gammap(&mut self, gamma: f64) {
        self.gammap = gamma;
    }

    /// γ/γ_p: 1 right after a setup.
    pub fn gamrat(&self, gamma: f64) -> f64 {
        if self.gammap == 0.0 {
            1.0
        } else {
            gamma / self.gammap
        }
    }

    /// Whether J was evaluated at the current setup (`jcur`).
    pub fn jacobian_is_current(&self) -> bool {
        self.jcur
    }

    /// Forget that J is current (after a successful nonlinear solve the iterate moved).
    pub fn mark_jacobian_stale(&mut self) {
        self.jcur = false;
    }

    /// The setup decision (cvNls / arkStep_Nls): always after a failed attempt and at
    /// `startup` (CVODE: `nst == 0`; ARKODE: the first implicit stage ever), else when
    /// `nst ≥ nstlp + msbp` or `|γ/γ_p − 1| > dgmax`.
    pub fn setup_due(&self, after_failure: bool, startup: bool, nst: u64, gamma: f64) -> bool {
        if !self.has_setup() {
            return false;
        }
        after_failure
            || startup
            || nst >= self.nstlp + self.policy.msbp
            || (self.gamrat(gamma) - 1.0).abs() > self.policy.dgmax_lsetup
    }

    /// cvLsSetup / arkLsSetup: refresh J if the policy says so, then factorize `I − γJ` (or
    /// set up the preconditioner). `bad_j` is the nonlinear solver's request after a failure
    /// with a stale J. Returns whether J is current.
    pub fn setup(
        &mut self,
        sys: &mut dyn OdeSystem,
        p: &Point<'_>,
        nst: u64,
        mut convfail: ConvFail,
        bad_j: bool,
    ) -> Result<bool, SysFail> {
        if bad_j {
            convfail = ConvFail::BadJ;
            self.stats.bad_j_retries += 1;
        }
        let dgamma = (p.gamma / self.gammap - 1.0).abs();
        let jbad = nst == 0
            || nst >= self.nstlj + self.policy.msbj
            || (convfail == ConvFail::BadJ && dgamma < self.policy.dgmax_jbad)
            || convfail == ConvFail::Other;
        let (direct, jacobi) = match &self.linear {
            Linear::Direct(_) => (true, false),
            Linear::Spgmr { precond, .. } => (false, matches!(precond, Precon::Jacobi(_))),
            Linear::None => (false, false),
        };
        self.rhs_fail = None;
        let mut result = Ok(());
        let jcur;
        if direct {
            // cvLsLinSys: refresh J unless jok, then factorize I − γJ.
            if jbad {
                result = self.evaluate_jacobian(sys, p, nst);
            }
            jcur = jbad && result.is_ok();
            if result.is_ok() {
                let structure = sys.structure();
                if let Linear::Direct(solver) = &mut self.linear {
                    let view = self.jac.view(structure);
                    if let Err(e) = solver.factorize(p.gamma, &view) {
                        result = Err(SysFail::Recoverable(e.into()));
                    }
                }
            }
        } else {
            // Matrix-free: the preconditioner setup decides about J (cvLsPSetup with
            // jok = !jbad). Jacobi, like the reference runs' psetup, re-reads the diagonal
            // every time and reports jcur = true.
            let refresh = jbad || jacobi;
            if refresh {
                result = self.evaluate_jacobian(sys, p, nst);
            }
            jcur = (refresh && result.is_ok()) || jbad;
            if refresh && result.is_ok() && !matches!(self.linear, Linear::None) {
                self.stats.prec_evals += 1;
            }
            if result.is_ok() {
                result = self.setup_preconditioner(sys, p);
            }
        }
        self.stats.setups += 1;
        self.jcur = jcur;
        self.gammap = p.gamma;
        self.nstlp = nst;
        self.factored = result.is_ok();
        result.map(|()| jcur)
    }

    fn evaluate_jacobian(&mut self, sys: &mut dyn OdeSystem, p: &Point<'_>, nst: u64) -> Result<(), SysFail> {
        let t = p.t;
        match &mut self.jac_src {
            Jac::Analytical => {
                let before = sys.jacobian_fd_rhs_evals();
                let r = sys.jacobian(t, p.y, &mut self.jac);
                self.stats.rhs_evals_dq += sys.jacobian_fd_rhs_evals().saturating_sub(before);
                if let Err(e) = r {
                    self.rhs_fail = Some(e.clone());
                    return Err(SysFail::Recoverable(e.into()));
                }
                if self.jac.values.iter().any(|v| !v.is_finite()) {
                    return Err(SysFail::Recoverable(StageError::JacobianNotFinite { t }));
                }
            }
            Jac::Dq(dq) => match dq.evaluate(sys, t, p.y, p.fy, p.ewt, p.h, &mut self.jac) {
                Ok(e) => self.stats.rhs_evals_dq += e,
                Err(e) => {
                    self.stats.rhs_evals_dq += dq.evals_per_jacobian() as u64;
                    self.rhs_fail = Some(e.clone());
                    return Err(SysFail::Recoverable(e.into()));
                }
            },
            Jac::None => {}
        }
        self.stats.jac_evals += 1;
        self.nstlj = nst;
        Ok(())
    }

    fn setup_preconditioner(&mut self, sys: &mut dyn OdeSystem, p: &Point<'_>) -> Result<(), SysFail> {
        let structure = sys.structure();
        let gamma = p.gamma;
        let Linear::Spgmr { precond, .. } = &mut self.linear else {
            return Ok(());
        };
        match precond {
            Precon::None => Ok(()),
            Precon::Jacobi(jacobi) => {
                let pattern = &structure.pattern;
                let mut bad = 0usize;
                for i in 0..self.n {
                    let jii = pattern.find(i, i).map_or(0.0, |k| self.jac.values[k]);
                    let d = 1.0 - gamma * jii;
                    if d > 0.0 && d.is_finite() {
                        jacobi.pinv[i] = 1.0 / d;
                    } else {
                        jacobi.pinv[i] = 1.0;
                        bad += 1;
                    }
                }
                if bad > 0 && !jacobi.warned {
                    jacobi.warned = true;
                    self.warnings.push(format!(
                        "jacobi preconditioner: {bad} diagonal entries of I − γJ are not positive and finite at t = {}; left at 1",
                        p.t
                    ));
                }
                Ok(())
            }
            Precon::Solver(s) => {
                let view = self.jac.view(structure);
                s.factorize(gamma, &view).map_err(|e| SysFail::Recoverable(e.into()))
            }
        }
    }

    /// cvLsSolve / arkLsSolve: `M x = b` in place. A direct solve is scaled by
    /// `2/(1 + γ/γ_p)` when γ moved since the setup; SPGMR solves to the WRMS tolerance
    /// `eps_lin · tol` (CVODE: tol = `tq[4]`; ARKODE: the Newton tolerance), accepting a
    /// reduced residual on the first iteration (`curiter == 0`) as SUNDIALS does.
    pub fn solve(
        &mut self,
        sys: &mut dyn OdeSystem,
        p: &Point<'_>,
        b: &mut [f64],
        tol: f64,
        curiter: usize,
    ) -> Result<(), SysFail> {
        self.rhs_fail = None;
        match &mut self.linear {
            Linear::Direct(solver) => {
                solver.solve_in_place(b).map_err(|e| SysFail::Recoverable(e.into()))?;
                let gamrat = p.gamma / self.gammap;
                if gamrat != 1.0 {
                    let s = 2.0 / (1.0 + gamrat);
                    b.iter_mut().for_each(|v| *v *= s);
                }
                Ok(())
            }
            Linear::Spgmr { .. } => self.spgmr_solve(sys, p, b, tol, curiter),
            Linear::None => Ok(()),
        }
    }

    fn spgmr_solve(
        &mut self,
        sys: &mut dyn OdeSystem,
        p: &Point<'_>,
        b: &mut [f64],
        tol: f64,
        curiter: usize,
    ) -> Result<(), SysFail> {
        let deltar = self.eplifac * tol;
        let bnorm = wrms_norm(b, p.ewt);
        if bnorm <= deltar {
            if curiter > 0 {
                b.iter_mut().for_each(|v| *v = 0.0);
            }
            return Ok(());
        }
        let delta = deltar * self.nrmfac;
        let Linear::Spgmr { solver, side, precond, x, work } = &mut self.linear else {
            unreachable!("spgmr_solve without SPGMR")
        };
        x.iter_mut().for_each(|v| *v = 0.0);
        let (outcome, prec_solves, jtimes, dq_evals, failed);
        if self.jv_from_matrix {
            let structure = sys.structure();
            let mut op = NewtonOperator::matrix(p.gamma, self.jac.view(structure));
            (outcome, prec_solves) = run_krylov(solver, &mut op, precond, *side, p.ewt, b, x, delta);
            (jtimes, dq_evals, failed) = (op.jtimes, op.dq_evals, op.failed);
        } else {
            let mut op = NewtonOperator::matrix_free(p.gamma, p.t, p.y, p.fy, p.ewt, work, sys);
            (outcome, prec_solves) = run_krylov(solver, &mut op, precond, *side, p.ewt, b, x, delta);
            (jtimes, dq_evals, failed) = (op.jtimes, op.dq_evals, op.failed);
        }
        b.copy_from_slice(x);
        self.stats.jtimes_evals += jtimes;
        self.stats.rhs_evals_dq += dq_evals;
        self.stats.prec_solves += prec_solves;
        self.stats.lin_iters += outcome.iterations as u64;
        if outcome.status != KrylovStatus::Success {
            self.stats.lin_conv_fails += 1;
        }
        if let Some(e) = failed {
            self.rhs_fail = Some(e.clone());
            return Err(SysFail::Recoverable(e.into()));
        }
        match outcome.status {
            KrylovStatus::Success => Ok(()),
            KrylovStatus::ResidualReduced if curiter == 0 => Ok(()),
            KrylovStatus::ResidualReduced | KrylovStatus::Failed => {
                Err(SysFail::Recoverable(StageError::KrylovNoConvergence))
            }
        }
    }

    /// The layer's counters so far.
    pub fn stats(&self) -> LinearStats {
        self.stats
    }

    /// The direct solver's own counters (an Engine iterative solver's Krylov iterations).
    pub fn solver_stats(&self) -> LinearSolverStats {
        let own = match &self.linear {
            Linear::Direct(s) => s.stats(),
            _ => LinearSolverStats::default(),
        };
        persist::add_solver_stats(own, self.solver_stats_base, 1)
    }

    /// The right-hand-side failure behind the last failed setup or solve, if it was one.
    pub fn take_rhs_fail(&mut self) -> Option<RhsError> {
        self.rhs_fail.take()
    }

    /// Warnings raised so far (e.g. the Jacobi preconditioner's non-positive diagonal).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
}
