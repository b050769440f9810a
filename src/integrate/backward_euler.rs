//! The Engine method `BackwardEuler_i`: fixed-step implicit Euler,
//! `x_{n+1} = x_n + h f(t_{n+1}, x_{n+1})`, solved by Newton on `(I − hJ) δ = −F`.
//!
//! The Jacobian and its factorization are reused across steps: J is refreshed when Newton
//! converges slowly (contraction rate above 0.2) or fails, and the step is halved, never
//! below `StepMin`, when it still fails. Steps are shortened to land exactly on every
//! output time; after a halving the next step returns to `FixedStep`.

use super::nonlinear::Newton;
use super::nonlinear::{ConvTest, NewtonParams, NlsError, NonlinearSystem, SysFail};
use super::{FailReason, IntegrationError, Integrator, IntegratorStats, JacobianStorage, OdeSystem, RhsError};
use crate::linalg::LinearSolver;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BackwardEulerOptions {
    /// `FixedStep`.
    pub h: f64,
    /// `StepMin`: the smallest step a halving may reach.
    pub h_min: f64,
    /// `MaxSteps` (counting halved steps).
    pub max_steps: u64,
    /// `<Newton MaxIters>`.
    pub newton_max_iters: usize,
    /// `<Newton Tol>`: converged when ‖δ‖∞ ≤ Tol·(1 + ‖x‖∞).
    pub newton_tol: f64,
}

impl BackwardEulerOptions {
    pub fn new(h: f64) -> Self {
        BackwardEulerOptions { h, h_min: h * 1e-6, max_steps: u64::MAX, newton_max_iters: 10, newton_tol: 1e-10 }
    }
}

/// The Newton system of one implicit Euler step.
struct Stage<'a> {
    sys: &'a mut dyn OdeSystem,
    lin: &'a mut dyn LinearSolver,
    jac: &'a mut JacobianStorage,
    /// x_n.
    x_n: &'a [f64],
    t1: f64,
    h: f64,
    /// Scratch: the iterate x_n + ycor, and f at it.
    x1: &'a mut [f64],
    f: &'a mut [f64],
    jac_state: &'a mut JacState,
    stats: &'a mut IntegratorStats,
    tol: f64,
    prev_norm: f64,
    /// Set when the right-hand side was not finite (the step is then cut).
    rhs_failure: &'a mut Option<RhsError>,
}

/// A factorization at γ serves a step of h when they agree to this relative tolerance: the
/// last step before an output time differs from `FixedStep` by rounding only.
const SAME_GAMMA: f64 = 1e-8;

/// Contraction rate ‖δ_m‖/‖δ_{m−1}‖ above which the Jacobian is refreshed for the next step.
const SLOW_RATE: f64 = 0.2;

#[derive(Clone, Copy, Debug, Default)]
struct JacState {
    /// J has been evaluated at least once.
    have_jac: bool,
    /// The factorization is of I − γJ at this γ (None: no valid factorization).
    factored_gamma: Option<f64>,
    /// Convergence was slow: refresh J before the next step.
    refresh: bool,
}

impl JacState {
    fn factored_at(&self, h: f64) -> bool {
        self.factored_gamma.is_some_and(|g| (g - h).abs() <= SAME_GAMMA * h)
    }
}

impl NonlinearSystem for Stage<'_> {
    fn residual(&mut self, ycor: &[f64], r: &mut [f64]) -> Result<(), SysFail> {
        for ((x1, xn), y) in self.x1.iter_mut().zip(self.x_n).zip(ycor) {
            *x1 = xn + y;
        }
        self.stats.rhs_evals += 1;
        if let Err(e) = self.sys.rhs(self.t1, self.x1, self.f) {
            let msg = e.to_string();
            *self.rhs_failure = Some(e);
            return Err(SysFail::Recoverable(msg));
        }
        for ((r, y), f) in r.iter_mut().zip(ycor).zip(self.f.iter()) {
            *r = y - self.h * f;
        }
        Ok(())
    }

    fn lsetup(&mut self, jbad: bool) -> Result<bool, SysFail> {
        let fresh = jbad || !self.jac_state.have_jac || self.jac_state.refresh;
        if fresh {
            self.sys.jacobian(self.t1, self.x1, self.jac).map_err(|e| SysFail::Recoverable(e.to_string()))?;
            self.stats.jac_evals += 1;
            self.jac_state.have_jac = true;
            self.jac_state.refresh = false;
        }
        if fresh || !self.jac_state.factored_at(self.h) {
            self.jac_state.factored_gamma = None;
            self.stats.lin_setups += 1;
            let view = self.jac.view(self.sys.structure());
            self.lin.factorize(self.h, &view).map_err(|e| SysFail::Recoverable(e.to_string()))?;
            self.jac_state.factored_gamma = Some(self.h);
        }
        Ok(fresh)
    }

    fn lsolve(&mut self, b: &mut [f64]) -> Result<(), SysFail> {
        self.lin.solve_in_place(b).map_err(|e| SysFail::Recoverable(e.to_string()))
    }

    fn conv_test(&mut self, m: usize, ycor: &[f64], delta: &[f64]) -> ConvTest {
        let dnorm = delta.iter().fold(0.0f64, |a, d| a.max(d.abs()));
        let xnorm = self.x_n.iter().zip(ycor).fold(0.0f64, |a, (x, y)| a.max((x + y).abs()));
        let prev = self.prev_norm;
        self.prev_norm = dnorm;
        if !dnorm.is_finite() {
            return ConvTest::Diverged;
        }
        if dnorm <= self.tol * (1.0 + xnorm) {
            return ConvTest::Converged;
        }
        if m > 0 && dnorm > SLOW_RATE * prev {
            // Slow contraction: a stale Jacobian is the likely cause.
            self.jac_state.refresh = true;
            if dnorm > 2.0 * prev {
                return ConvTest::Diverged;
            }
        }
        ConvTest::Continue
    }
}

pub struct BackwardEuler {
    opts: BackwardEulerOptions,
    t: f64,
    t_stop: f64,
    x: Vec<f64>,
    x1: Vec<f64>,
    f: Vec<f64>,
    ycor: Vec<f64>,
    lin: Box<dyn LinearSolver>,
    jac: JacobianStorage,
    jac_state: JacState,
    newton: Newton,
    stats: IntegratorStats,
    rhs_failure: Option<RhsError>,
}

impl BackwardEuler {
    pub fn new(
        sys: &dyn OdeSystem,
        t0: f64,
        x0: &[f64],
        t_stop: f64,
        opts: BackwardEulerOptions,
        lin: Box<dyn LinearSolver>,
    ) -> Self {
        let n = sys.n_states();
        let jac = JacobianStorage::new(sys.structure(), lin.needs_dense_jacobian());
        BackwardEuler {
            opts,
            t: t0,
            t_stop,
            x: x0.to_vec(),
            x1: vec![0.0; n],
            f: vec![0.0; n],
            ycor: vec![0.0; n],
            lin,
            jac,
            jac_state: JacState::default(),
            newton: Newton::new(n, NewtonParams { max_iters: opts.newton_max_iters }),
            stats: IntegratorStats::default(),
            rhs_failure: None,
        }
    }

    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// One implicit Euler step of size h from (t, x). On success x and t advance.
    fn try_step(&mut self, sys: &mut dyn OdeSystem, h: f64) -> Result<(), NlsError> {
        self.ycor.fill(0.0);
        self.rhs_failure = None;
        let call_lsetup = !self.jac_state.factored_at(h) || self.jac_state.refresh;
        let mut stage = Stage {
            sys,
            lin: self.lin.as_mut(),
            jac: &mut self.jac,
            x_n: &self.x,
            t1: self.t + h,
            h,
            x1: &mut self.x1,
            f: &mut self.f,
            jac_state: &mut self.jac_state,
            stats: &mut self.stats,
            tol: self.opts.newton_tol,
            prev_norm: f64::INFINITY,
            rhs_failure: &mut self.rhs_failure,
        };
        let result = self.newton.solve(&mut stage, &mut self.ycor, call_lsetup);
        self.stats.newton_iters = self.newton.iters;
        self.stats.newton_conv_fails = self.newton.conv_fails;
        result?;
        for (x, y) in self.x.iter_mut().zip(&self.ycor) {
            *x += y;
        }
        self.t += h;
        self.stats.steps += 1;
        self.stats.last_step = h;
        Ok(())
    }

    fn fail(&self, reason: FailReason) -> IntegrationError {
        IntegrationError { t: self.t, reason, stats: Box::new(self.stats()) }
    }
}

impl Integrator for BackwardEuler {
    fn method(&self) -> &'static str {
        "BackwardEuler_i"
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn advance(&mut self, sys: &mut dyn OdeSystem, tout: f64, y: &mut [f64]) -> Result<(), IntegrationError> {
        let tout = tout.min(self.t_stop);
        // Output times closer than this to the current time count as reached.
        let eps = 1e-12 * self.opts.h.max(tout.abs());
        while tout - self.t > eps {
            let mut h = self.opts.h.min(tout - self.t);
            // Avoid a sliver step just before tout: split the remainder in two instead.
            if tout - self.t - h > eps && tout - self.t - h < 1e-3 * self.opts.h {
                h = 0.5 * (tout - self.t);
            }
            loop {
                if self.stats.steps >= self.opts.max_steps {
                    return Err(self.fail(FailReason::TooMuchWork { max_steps: self.opts.max_steps }));
                }
                match self.try_step(sys, h) {
                    Ok(()) => break,
                    Err(NlsError::Fatal(m)) => return Err(self.fail(FailReason::LinearSolver(m))),
                    Err(e) => {
                        let half = 0.5 * h;
                        if half < self.opts.h_min {
                            let reason = match (self.rhs_failure.take(), e) {
                                (Some(rhs), _) => FailReason::RhsNonFinite(rhs),
                                (None, NlsError::Recoverable(m)) => FailReason::LinearSolver(m),
                                _ => FailReason::ConvergenceFailures { fails: self.newton.conv_fails as u32, h },
                            };
                            return Err(self.fail(reason));
                        }
                        h = half;
                        // A new γ: the next setup refactorizes, and refreshes J as well.
                        self.jac_state.refresh = true;
                    }
                }
            }
        }
        // Land exactly on tout (rounding in t += h).
        if (tout - self.t).abs() <= eps {
            self.t = tout;
        }
        y.copy_from_slice(&self.x);
        Ok(())
    }

    fn stats(&self) -> IntegratorStats {
        let ls = self.lin.stats();
        IntegratorStats {
            lin_iters: ls.iterations,
            lin_conv_fails: ls.conv_fails,
            prec_solves: ls.prec_solves,
            ..self.stats
        }
    }
}
