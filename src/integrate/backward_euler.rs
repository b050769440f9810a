//! The Engine method `BackwardEuler_i`: fixed-step implicit Euler,
//! `x_{n+1} = x_n + h f(t_{n+1}, x_{n+1})`, solved by Newton on `(I − hJ) δ = −F`.
//!
//! The Newton matrix `I − hJ` comes from the linear-system layer every implicit method
//! shares ([`LinearSystem`]), with its one Jacobian-reuse policy: the matrix is rebuilt when
//! h changed by more than `dgmax` or after `msbp` steps, J is refreshed after `msbj` steps
//! or when Newton failed with a stale J, and a step that still fails is halved, never below
//! `StepMin`; after a halving the next step returns to `FixedStep`.
//!
//! Output times do not shape the steps (the FhSim 3.1 manual: the integrator no longer
//! controls output timing): the method takes `FixedStep` steps, the last one shortened to
//! end on the stop time, and the state at an output time inside a step is the step's linear
//! interpolant, the dense output implicit Euler has.

use super::linsys::{ConvFail, JacobianSource, LinearMethod, LinearSystem, Point, ReusePolicy};
use super::nonlinear::Newton;
use super::nonlinear::{ConvTest, NewtonParams, NlsError, NonlinearSystem, SysFail};
use super::{FailReason, IntegrationError, Integrator, IntegratorStats, OdeSystem, RhsError};
use crate::linalg::LinearSolver;

/// The options of `BackwardEuler_i`, from `<StepControl>` and `<Newton>`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BackwardEulerOptions {
    /// `FixedStep`.
    pub h: f64,
    /// `StepMin`: the smallest step a halving may reach.
    pub h_min: f64,
    /// `MaxSteps`: steps per [`Integrator::advance`] call (between output times, as CVODE's
    /// `mxstep`), halved steps included.
    pub max_steps: u64,
    /// `<Newton MaxIters>`.
    pub newton_max_iters: usize,
    /// `<Newton Tol>`: converged when ‖δ‖∞ ≤ Tol·(1 + ‖x‖∞).
    pub newton_tol: f64,
}

impl BackwardEulerOptions {
    /// Step `h` with the defaults: `StepMin` = 1e-6·h, no step limit, 10 Newton iterations,
    /// Newton tolerance 1e-10.
    pub fn new(h: f64) -> Self {
        BackwardEulerOptions { h, h_min: h * 1e-6, max_steps: u64::MAX, newton_max_iters: 10, newton_tol: 1e-10 }
    }
}

/// The Newton system of one implicit Euler step.
struct Stage<'a> {
    sys: &'a mut dyn OdeSystem,
    ls: &'a mut LinearSystem,
    /// x_n.
    x_n: &'a [f64],
    t1: f64,
    h: f64,
    /// Scratch: the iterate x_n + ycor, and f at it.
    x1: &'a mut [f64],
    f: &'a mut [f64],
    /// Unit weights: the Engine's Newton test is in the max norm, not SUNDIALS' WRMS.
    ewt: &'a [f64],
    nst: u64,
    convfail: ConvFail,
    rhs_evals: &'a mut u64,
    tol: f64,
    prev_norm: f64,
    /// Set when the right-hand side was not finite (the step is then cut).
    rhs_failure: &'a mut Option<RhsError>,
}

impl Stage<'_> {
    fn note_rhs_failure(&mut self) {
        if let Some(e) = self.ls.take_rhs_fail() {
            *self.rhs_failure = Some(e);
        }
    }
}

/// The Engine's reuse policy: SUNDIALS' rules with its default frequencies (a Newton matrix
/// rebuilt every 20 steps or when h changes by 20 %, J refreshed every 51 steps or after a
/// failure with a stale J).
const ENGINE_POLICY: ReusePolicy = ReusePolicy::ARKODE;

impl NonlinearSystem for Stage<'_> {
    fn residual(&mut self, ycor: &[f64], r: &mut [f64]) -> Result<(), SysFail> {
        for ((x1, xn), y) in self.x1.iter_mut().zip(self.x_n).zip(ycor) {
            *x1 = xn + y;
        }
        *self.rhs_evals += 1;
        if let Err(e) = self.sys.rhs(self.t1, self.x1, self.f) {
            *self.rhs_failure = Some(e.clone());
            return Err(SysFail::Recoverable(e.into()));
        }
        for ((r, y), f) in r.iter_mut().zip(ycor).zip(self.f.iter()) {
            *r = y - self.h * f;
        }
        Ok(())
    }

    fn lsetup(&mut self, jbad: bool) -> Result<bool, SysFail> {
        let p = Point { t: self.t1, y: self.x1, fy: self.f, ewt: self.ewt, h: self.h, gamma: self.h };
        let r = self.ls.setup(self.sys, &p, self.nst, self.convfail, jbad);
        self.note_rhs_failure();
        r
    }

    fn lsolve(&mut self, b: &mut [f64]) -> Result<(), SysFail> {
        let p = Point { t: self.t1, y: self.x1, fy: self.f, ewt: self.ewt, h: self.h, gamma: self.h };
        let r = self.ls.solve(self.sys, &p, b, self.tol, 0);
        self.note_rhs_failure();
        r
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
        // Growing corrections: the (possibly stale) matrix does not contract; the Newton
        // solver retries once with a fresh J before the step is cut.
        if m > 0 && dnorm > 2.0 * prev {
            return ConvTest::Diverged;
        }
        ConvTest::Continue
    }

    fn has_lsetup(&self) -> bool {
        self.ls.has_setup()
    }
}

/// The Engine method `BackwardEuler_i` (see the module documentation).
pub struct BackwardEuler {
    opts: BackwardEulerOptions,
    t: f64,
    t_stop: f64,
    x: Vec<f64>,
    /// The step before the last: (t, x) at its start, for the interpolant.
    t_prev: f64,
    x_prev: Vec<f64>,
    x1: Vec<f64>,
    f: Vec<f64>,
    ycor: Vec<f64>,
    ewt: Vec<f64>,
    ls: LinearSystem,
    newton: Newton,
    stats: IntegratorStats,
    rhs_failure: Option<RhsError>,
    /// Steps taken before the last re-initialisation (reported with `stats.steps`).
    steps_before: u64,
}

// The step size and limits are options; `rhs_failure` lives within one attempt.
crate::persist_fields!(BackwardEuler { t, x, t_prev, x_prev, x1, f, ycor, ewt, ls, newton, stats, steps_before });

impl BackwardEuler {
    /// Start at `(t0, x0)` with stop time `t_stop`, solving the Newton systems with `lin`
    /// (J from [`OdeSystem::jacobian`], the Engine's reuse policy).
    pub fn new(
        sys: &dyn OdeSystem,
        t0: f64,
        x0: &[f64],
        t_stop: f64,
        opts: BackwardEulerOptions,
        lin: Box<dyn LinearSolver>,
    ) -> Self {
        let n = sys.n_states();
        let ls = LinearSystem::new(sys, LinearMethod::Direct(lin), JacobianSource::Analytical, ENGINE_POLICY, 0.05)
            .expect("a direct solver with an analytical Jacobian is always a valid linear system");
        BackwardEuler {
            opts,
            t: t0,
            t_stop,
            x: x0.to_vec(),
            t_prev: t0,
            x_prev: x0.to_vec(),
            x1: vec![0.0; n],
            f: vec![0.0; n],
            ycor: vec![0.0; n],
            ewt: vec![1.0; n],
            ls,
            newton: Newton::new(n, NewtonParams { max_iters: opts.newton_max_iters }),
            stats: IntegratorStats::default(),
            rhs_failure: None,
            steps_before: 0,
        }
    }

    /// One implicit Euler step of size h from (t, x). On success x and t advance.
    /// `first_attempt`: false on a retry after a failure (the setup is then due, and the
    /// policy refreshes J).
    fn try_step(&mut self, sys: &mut dyn OdeSystem, h: f64, first_attempt: bool) -> Result<(), NlsError> {
        self.ycor.fill(0.0);
        self.rhs_failure = None;
        let nst = self.stats.steps;
        if nst == 0 && first_attempt {
            self.ls.set_gammap(h);
        }
        let call_lsetup = self.ls.setup_due(!first_attempt, nst == 0, nst, h);
        let mut stage = Stage {
            sys,
            ls: &mut self.ls,
            x_n: &self.x,
            t1: self.t + h,
            h,
            x1: &mut self.x1,
            f: &mut self.f,
            ewt: &self.ewt,
            nst,
            convfail: if first_attempt { ConvFail::NoFailures } else { ConvFail::Other },
            rhs_evals: &mut self.stats.rhs_evals,
            tol: self.opts.newton_tol,
            prev_norm: f64::INFINITY,
            rhs_failure: &mut self.rhs_failure,
        };
        let result = self.newton.solve(&mut stage, &mut self.ycor, call_lsetup);
        self.stats.newton_iters = self.newton.iters;
        self.stats.newton_conv_fails = self.newton.conv_fails;
        result?;
        self.x_prev.copy_from_slice(&self.x);
        self.t_prev = self.t;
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

impl BackwardEuler {
    /// Times closer than this count as the same time (rounding in `t += h`).
    fn time_eps(&self, t: f64) -> f64 {
        1e-12 * self.opts.h.max(t.abs())
    }
}

impl Integrator for BackwardEuler {
    fn method(&self) -> &'static str {
        "BackwardEuler_i"
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn h(&self) -> f64 {
        if self.t == self.t_prev {
            self.opts.h
        } else {
            self.t - self.t_prev
        }
    }

    fn stop_time(&self) -> f64 {
        self.t_stop
    }

    fn max_steps(&self) -> u64 {
        self.opts.max_steps
    }

    fn started(&self) -> bool {
        true
    }

    fn start(&mut self, _sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        Ok(())
    }

    /// One step of `FixedStep` (the last one shortened to end on the stop time), halved after
    /// a failure, never below `StepMin`.
    fn step(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        let eps = self.time_eps(self.t_stop);
        let mut h = self.opts.h.min(self.t_stop - self.t);
        // Avoid a sliver step just before the stop time: split the remainder in two.
        let rest = self.t_stop - self.t - h;
        if rest > eps && rest < 1e-3 * self.opts.h {
            h = 0.5 * (self.t_stop - self.t);
        }
        let mut first_attempt = true;
        // Failed attempts at this step (the count a failure reports, as BDF and RK do).
        let mut fails = 0u32;
        loop {
            match self.try_step(sys, h, first_attempt) {
                Ok(()) => break,
                Err(NlsError::Fatal(m)) => return Err(self.fail(FailReason::LinearSolver(m))),
                Err(e) => {
                    fails += 1;
                    let half = 0.5 * h;
                    if half < self.opts.h_min {
                        let reason = match (self.rhs_failure.take(), e) {
                            (Some(rhs), _) => FailReason::RhsNonFinite(rhs),
                            (None, NlsError::Recoverable(m)) => FailReason::LinearSolver(m),
                            _ => FailReason::ConvergenceFailures { fails, h },
                        };
                        return Err(self.fail(reason));
                    }
                    h = half;
                    first_attempt = false;
                }
            }
        }
        if (self.t_stop - self.t).abs() <= eps {
            self.t = self.t_stop;
        }
        Ok(())
    }

    fn reached(&self, tout: f64) -> bool {
        tout - self.t <= self.time_eps(tout)
    }

    fn state(&self, y: &mut [f64]) {
        y.copy_from_slice(&self.x);
    }

    /// Inside the last step: implicit Euler's linear interpolant.
    fn interpolate(&mut self, _sys: &mut dyn OdeSystem, t: f64, y: &mut [f64]) -> Result<(), IntegrationError> {
        if (t - self.t).abs() <= self.time_eps(t) || self.t == self.t_prev {
            y.copy_from_slice(&self.x);
        } else {
            let s = (t - self.t_prev) / (self.t - self.t_prev);
            for ((yi, a), b) in y.iter_mut().zip(&self.x_prev).zip(&self.x) {
                *yi = a + s * (b - a);
            }
        }
        Ok(())
    }

    /// Along the last step's slope; before the first step, along f(t0, x0).
    fn nudge(&mut self, sys: &mut dyn OdeSystem, y: &mut [f64], dt: f64) -> Result<(), IntegrationError> {
        if self.t == self.t_prev {
            self.stats.rhs_evals += 1;
            if let Err(e) = sys.rhs(self.t, &self.x, &mut self.f) {
                return Err(self.fail(FailReason::RhsNonFinite(e)));
            }
            for (yi, f) in y.iter_mut().zip(&self.f) {
                *yi += dt * f;
            }
        } else {
            let r = dt / (self.t - self.t_prev);
            for ((yi, a), b) in y.iter_mut().zip(&self.x_prev).zip(&self.x) {
                *yi += r * (b - a);
            }
        }
        Ok(())
    }

    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<(), IntegrationError> {
        (self.t, self.t_prev) = (t, t);
        self.x.copy_from_slice(y);
        self.x_prev.copy_from_slice(y);
        self.steps_before += self.stats.steps;
        self.stats.steps = 0;
        self.ls.restart();
        Ok(())
    }

    fn failure(&self, reason: FailReason) -> IntegrationError {
        self.fail(reason)
    }

    fn save_state(&self) -> crate::checkpoint::Value {
        crate::checkpoint::Persist::save(self)
    }

    fn restore_state(
        &mut self,
        sys: &mut dyn OdeSystem,
        saved: &crate::checkpoint::Value,
    ) -> Result<(), crate::checkpoint::PersistError> {
        crate::checkpoint::Persist::load(self, saved)?;
        self.ls.after_load(sys).map_err(|e| e.within("ls"))
    }

    fn stats(&self) -> IntegratorStats {
        let ls = self.ls.stats();
        let solver = self.ls.solver_stats();
        IntegratorStats {
            rhs_evals: self.stats.rhs_evals + ls.rhs_evals_dq,
            rhs_evals_jac: ls.rhs_evals_dq,
            jac_evals: ls.jac_evals,
            lin_setups: ls.setups,
            lin_iters: solver.iterations,
            lin_conv_fails: solver.conv_fails,
            prec_solves: solver.prec_solves,
            steps: self.steps_before + self.stats.steps,
            ..self.stats
        }
    }
}
