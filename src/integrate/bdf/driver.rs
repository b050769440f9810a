//! The driver: construction from validated options, the first call (cvInitialSetup's
//! f(t0, y0) and h0), `CVode`'s loop with its stop tests, and the statistics.

use super::options::{BdfOptions, NonlinearKind};
use super::state::{Core, RhsBuf};
use super::step::StepFail;
use crate::checkpoint::persist::Fields;
use crate::checkpoint::{Persist, PersistError, Value};
use crate::integrate::linsys::{LinearMethod, LinearSystem, ReusePolicy};
use crate::integrate::nonlinear::{FixedPoint, FixedPointParams, Newton, NewtonParams, Nls};
use crate::integrate::options::{opt_err, OptionError};
use crate::integrate::{FailReason, IntegrationError, Integrator, IntegratorStats, OdeSystem, FUZZ_FACTOR, ONEPSM};

/// CVODE's BDF integrator.
pub struct Bdf {
    pub(super) core: Core,
    pub(super) nls: Nls,
}

impl Bdf {
    /// Create the integrator at `(t0, y0)` with stop time `t_stop` (CVodeInit + options +
    /// CVodeSetStopTime + CVodeSetLinearSolver).
    pub fn new(
        sys: &mut dyn OdeSystem,
        t0: f64,
        y0: &[f64],
        t_stop: f64,
        options: BdfOptions,
        linear: LinearMethod,
    ) -> Result<Bdf, OptionError> {
        let n = sys.n_states();
        let o = &options;
        let (atol, bounds) = o.validate(n, y0, t0, t_stop)?;
        let nls = nonlinear_solver(o, n, &linear)?;
        let policy = ReusePolicy {
            msbp: o.lsetup_frequency,
            dgmax_lsetup: o.delta_gamma_max_lsetup,
            msbj: o.max_steps_between_jac,
            ..ReusePolicy::CVODE
        };
        let ls =
            LinearSystem::new(sys, linear, o.jacobian, policy, o.eps_lin).map_err(|e| opt_err(e.option, e.reason))?;
        let mut core = Core::new(n, o, atol, bounds, ls, t0, t_stop);
        core.zn[..n].copy_from_slice(y0);
        if let Err((index, value)) = core.set_ewt_from_zn0() {
            return Err(OptionError::BadErrorWeight { index, value });
        }
        Ok(Bdf { core, nls })
    }

    /// Warnings raised so far (e.g. the Jacobi preconditioner's non-positive diagonal).
    pub fn warnings(&self) -> &[String] {
        self.core.ls.warnings()
    }

    /// Current order and step proposal for the next step (CVodeGetCurrentOrder/Step).
    pub fn current_order(&self) -> usize {
        self.core.qprime
    }

    /// The step size to be tried next (CVodeGetCurrentStep, `hprime`).
    pub fn current_step(&self) -> f64 {
        self.core.hprime
    }

    /// The step size actually used on the first step (CVodeGetActualInitStep).
    pub fn first_step(&self) -> f64 {
        self.core.tau_first
    }

    /// Non-linear solver convergence failures including the bad-Jacobian retries
    /// (SUNDIALS ≥ 6.2's `cv_nnf`, what CVodeGetNumNonlinSolvConvFails reports there).
    pub fn nls_conv_fails(&self) -> u64 {
        self.core.ls.stats().bad_j_retries + self.nls.conv_fails()
    }

    /// Steps whose nonlinear solve failed (CVodeGetNumStepSolveFails, `cv_ncfn`).
    pub fn step_solve_fails(&self) -> u64 {
        self.core.ncfn
    }

    /// Preconditioner setups (CVodeGetNumPrecEvals).
    pub fn prec_evals(&self) -> u64 {
        self.core.ls.stats().prec_evals
    }

    /// `CVodeGetDky(t, 0)`: the interpolating polynomial of the Nordsieck array at `t`
    /// (within the last step).
    pub fn dky(&self, t: f64, out: &mut [f64]) {
        self.core.get_dky(t, out);
    }
}

impl Bdf {
    fn fail(&self, reason: FailReason) -> IntegrationError {
        IntegrationError { t: self.core.tn, reason, stats: Box::new(self.stats()) }
    }

    fn step_fail(&self, f: StepFail) -> IntegrationError {
        let c = &self.core;
        let reason = match f {
            StepFail::ErrFailure { nef } => {
                if c.h.abs() <= c.hmin * ONEPSM {
                    FailReason::StepBelowMinimum { h: c.h, h_min: c.hmin }
                } else {
                    FailReason::ErrorTestFailures { fails: nef, h: c.h }
                }
            }
            StepFail::ConvFailure { ncf } => {
                if c.h.abs() <= c.hmin * ONEPSM {
                    FailReason::StepBelowMinimum { h: c.h, h_min: c.hmin }
                } else {
                    FailReason::ConvergenceFailures { fails: ncf, h: c.h }
                }
            }
            StepFail::RepeatedRhs(e) | StepFail::UnrecoverableRhs(e) => FailReason::RhsNonFinite(e),
            StepFail::Linear(m) => FailReason::LinearSolver(m),
        };
        self.fail(reason)
    }

    /// The first-call block of CVode: f(t0, y0), h0, tstop clamp, scale zn[1].
    // The error type is the Integrator trait's.
    #[allow(clippy::result_large_err)]
    fn initialize(&mut self, sys: &mut dyn OdeSystem, tout: f64) -> Result<(), IntegrationError> {
        let c = &mut self.core;
        let t0 = c.tn;
        if let Err(e) = c.rhs(sys, t0, RhsBuf::Zn0ToTempv) {
            return Err(self.fail(FailReason::RhsNonFinite(e)));
        }
        let c = &mut self.core;
        let n = c.n;
        let (zn, tempv) = (&mut c.zn, &c.tempv);
        zn[n..2 * n].copy_from_slice(tempv);
        c.h = c.hin;
        if c.h == 0.0 {
            // Toward the stop time, not the first output time: the step sequence must not
            // depend on what the observers ask for. This is what one CVode call to TEnd with
            // the stop time set does (the CVODE 6.4.1 reference runs' protocol).
            let tout_hin = if c.tstopset { c.tstop } else { tout };
            if let Err(f) = c.hin(sys, tout_hin) {
                return Err(self.step_fail(f));
            }
        }
        let c = &mut self.core;
        let rh = c.h.abs() * c.hmax_inv;
        if rh > 1.0 {
            c.h /= rh;
        }
        if c.h.abs() < c.hmin {
            c.h *= c.hmin / c.h.abs();
        }
        if c.tstopset && (c.tn + c.h - c.tstop) * c.h > 0.0 {
            c.h = (c.tstop - c.tn) * (1.0 - 4.0 * c.uround);
        }
        c.hscale = c.h;
        c.hprime = c.h;
        let h = c.h;
        c.zn_scale(1, h);
        c.initialized = true;
        Ok(())
    }
}

impl Integrator for Bdf {
    fn method(&self) -> &'static str {
        "BDF"
    }

    fn t(&self) -> f64 {
        self.core.tn
    }

    fn h(&self) -> f64 {
        self.core.h
    }

    fn stop_time(&self) -> f64 {
        self.core.tstop
    }

    fn max_steps(&self) -> u64 {
        self.core.mxstep
    }

    fn started(&self) -> bool {
        self.core.initialized
    }

    fn start(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        if self.core.initialized {
            return Ok(());
        }
        let tstop = self.core.tstop;
        self.initialize(sys, tstop)
    }

    /// One pass of `CVode`'s internal-step loop: the error weights, `cvStep`, then the stop
    /// tests (t_n snapped onto the stop time within roundoff, the next step shortened so it
    /// does not overtake it).
    fn step(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        self.start(sys)?;
        let c = &mut self.core;
        if c.nst > 0 && c.set_ewt_from_zn0().is_err() {
            let reason = FailReason::BadErrorWeight { t: c.tn };
            return Err(self.fail(reason));
        }
        if let Err(f) = self.core.step(sys, &mut self.nls) {
            return Err(self.step_fail(f));
        }
        let c = &mut self.core;
        if c.tstopset {
            let troundoff = FUZZ_FACTOR * c.uround * (c.tn.abs() + c.h.abs());
            if (c.tn - c.tstop).abs() <= troundoff {
                c.tn = c.tstop;
            } else if (c.tn + c.hprime - c.tstop) * c.h > 0.0 {
                c.hprime = (c.tstop - c.tn) * (1.0 - 4.0 * c.uround);
                c.eta = c.hprime / c.h;
            }
        }
        Ok(())
    }

    fn reached(&self, tout: f64) -> bool {
        let c = &self.core;
        crate::integrate::step_reached(c.initialized, c.tn, c.h, tout)
    }

    fn state(&self, y: &mut [f64]) {
        y.copy_from_slice(&self.core.zn[..self.core.n]);
    }

    /// `CVodeGetDky(t, 0)`; at t_n exactly, z_n[0] itself.
    fn interpolate(&mut self, _sys: &mut dyn OdeSystem, t: f64, y: &mut [f64]) -> Result<(), IntegrationError> {
        if t == self.core.tn || !self.core.initialized {
            self.state(y);
        } else {
            self.core.get_dky(t, y);
        }
        Ok(())
    }

    /// `y + (dt/h)·zn[1]` (`cvRcheck1`, `cvRcheck2`).
    fn nudge(&mut self, _sys: &mut dyn OdeSystem, y: &mut [f64], dt: f64) -> Result<(), IntegrationError> {
        let c = &self.core;
        let hratio = dt / c.h;
        for (yi, z) in y.iter_mut().zip(c.col(1)) {
            *yi += hratio * z;
        }
        Ok(())
    }

    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<(), IntegrationError> {
        self.core.reinit(t, y).map_err(|_| self.fail(FailReason::BadErrorWeight { t }))
    }

    fn failure(&self, reason: FailReason) -> IntegrationError {
        self.fail(reason)
    }

    fn save_state(&self) -> Value {
        Value::Record(vec![("core".into(), self.core.save()), ("nls".into(), self.nls.save())])
    }

    fn restore_state(&mut self, sys: &mut dyn OdeSystem, saved: &Value) -> Result<(), PersistError> {
        let mut f = Fields::of(saved, &["core", "nls"])?;
        f.load_into(&mut self.core)?;
        f.load_into(&mut self.nls)?;
        let c = &self.core;
        // The indices the next step reads must be in range (a well-formed file of this
        // model has them so).
        if c.q == 0 || c.q > c.qmax || c.qprime > c.qmax || c.big_l != c.q + 1 || c.qwait > c.qmax + 1 {
            return Err(PersistError::new(format!(
                "order {} (next {}, L {}, wait {}) outside 1..={}",
                c.q, c.qprime, c.big_l, c.qwait, c.qmax
            ))
            .within("core"));
        }
        self.core.ls.after_load(sys).map_err(|e| e.within("core.ls"))
    }

    fn stats(&self) -> IntegratorStats {
        let c = &self.core;
        let ls = c.ls.stats();
        IntegratorStats {
            steps: c.steps_before + c.nst,
            rhs_evals: c.nfe + ls.rhs_evals_dq,
            rhs_evals_jac: ls.rhs_evals_dq,
            jac_evals: ls.jac_evals,
            lin_setups: ls.setups,
            newton_iters: c.nni,
            // SUNDIALS 6.4.1's CVodeGetNumNonlinSolvConvFails (nnf): failed solves plus the
            // bad-Jacobian retries inside them; CVODE's ncfn in the reference runs.
            newton_conv_fails: self.nls_conv_fails(),
            err_test_fails: c.netf,
            lin_iters: ls.lin_iters,
            lin_conv_fails: ls.lin_conv_fails,
            prec_solves: ls.prec_solves,
            jtimes_evals: ls.jtimes_evals,
            last_order: c.qu as u32,
            last_step: c.hu,
            stability_order_reductions: c.stability.as_ref().map_or(0, |s| s.reductions),
            ..IntegratorStats::default()
        }
    }
}

/// The nonlinear iteration the options name, checked against the linear method (Newton
/// needs a linear solver, the fixed point uses none).
fn nonlinear_solver(o: &BdfOptions, n: usize, linear: &LinearMethod) -> Result<Nls, OptionError> {
    let newton = !matches!(linear, LinearMethod::FixedPoint);
    if newton != (o.nonlinear == NonlinearKind::Newton) {
        return Err(opt_err(
            "NonlinearSolver",
            if newton { "fixed_point does not use a linear solver" } else { "newton needs a linear solver" },
        ));
    }
    Ok(if newton {
        Nls::Newton(Newton::new(n, NewtonParams { max_iters: o.max_nonlin_iters }))
    } else {
        Nls::FixedPoint(FixedPoint::new(
            n,
            FixedPointParams { max_iters: o.max_nonlin_iters, depth: o.fixed_point_depth },
        ))
    })
}
