//! The driver (arkode.c): construction from validated options, arkInitialSetup, the
//! attempts of a step with their convergence and error-test recovery
//! (arkCheckConvergence, arkCheckTemporalError), arkCompleteStep, `ARKodeEvolve`'s loop
//! and the statistics.

// Numerical loops index several arrays in step; explicit indices read best here.
#![allow(clippy::needless_range_loop)]

use super::adapt::AdaptInput;
use super::interp::Hermite;
use super::nls::CountingRhs;
use super::options::{EndOfStepRhs, RkMethod, RkOptions};
use super::state::Core;
use super::table::ButcherTable;
use super::UROUND;
use crate::integrate::linsys::{LinearMethod, LinearSystem, ReusePolicy};
use crate::integrate::nonlinear::{FixedPoint, FixedPointParams, NFlag, Newton, NewtonParams, Nls};
use crate::integrate::options::{opt_err, OptionError};
use crate::integrate::{
    FailReason, ImplicitPart, IntegrationError, Integrator, IntegratorStats, OdeSystem, FUZZ_FACTOR, ONEPSM,
};

/// ARKODE's DIRK, ARK and ERK integrators.
pub struct Rk {
    pub(super) method: RkMethod,
    pub(super) core: Core,
    pub(super) nls: Option<Nls>,
}

impl Rk {
    /// Create the integrator at `(t0, y0)` with stop time `t_stop` (ARKStepCreate /
    /// ERKStepCreate, the options, ARKodeSetStopTime). `linear` is ignored by ERK.
    pub fn new(
        sys: &mut dyn OdeSystem,
        t0: f64,
        y0: &[f64],
        t_stop: f64,
        method: RkMethod,
        options: RkOptions,
        linear: Option<LinearMethod>,
    ) -> Result<Rk, OptionError> {
        let n = sys.n_states();
        let (atol, bounds, embedding) = options.validate(n, y0, t0, t_stop, method)?;
        let (ls, nls) = match method {
            RkMethod::Erk(_) => (None, None),
            RkMethod::Dirk(_) => implicit_solvers(sys, &options, false, linear)?,
            RkMethod::Ark { .. } => implicit_solvers(sys, &options, true, linear)?,
        };
        let mut core = Core::new(method, options, atol, bounds, embedding, ls, y0, t0, t_stop);
        if let Err((index, value)) = core.set_ewt() {
            return Err(OptionError::BadErrorWeight { index, value });
        }
        Ok(Rk { method, core, nls })
    }

    /// The table(s) in ARKODE's names.
    pub fn table_name(&self) -> String {
        self.method.table_name()
    }

    /// Warnings of the linear layer (e.g. the Jacobi preconditioner's diagonal).
    pub fn warnings(&self) -> &[String] {
        self.core.ls.as_ref().map_or(&[], |ls| ls.warnings())
    }

    /// Steps whose stage solve failed (ARKodeGetNumStepSolveFails, `ncfn`).
    pub fn step_solve_fails(&self) -> u64 {
        self.core.c.ncfn
    }

    fn fail(&self, reason: FailReason) -> IntegrationError {
        IntegrationError { t: self.core.tn, reason, stats: Box::new(self.stats()) }
    }

    /// arkInitialSetup: f(t0, y0), the interpolant, and the first step size.
    #[allow(clippy::result_large_err)]
    fn initialize(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        let c = &mut self.core;
        let t0 = c.tn;
        let (y0, mut f0) = (c.yn.clone(), vec![0.0; c.n]);
        if let Err(e) = c.full_rhs(sys, t0, &y0, &mut f0, true) {
            return Err(self.fail(FailReason::RhsNonFinite(e)));
        }
        let c = &mut self.core;
        c.fnv.copy_from_slice(&f0);
        c.interp.init(t0, &y0, &f0);
        let mut h = match (c.o.fixed_step, c.o.h0) {
            (Some(h), _) => h,
            (None, Some(h0)) => h0,
            // The step sequence must not depend on the output times: estimate toward the
            // stop time, as one ARKodeEvolve call to it does.
            (None, None) => {
                let tstop = c.tstop;
                match c.hin(sys, tstop) {
                    Ok(h) => h,
                    Err(reason) => return Err(self.fail(reason)),
                }
            }
        };
        let c = &mut self.core;
        c.etamax = c.o.adapt.max_first_growth;
        if c.o.fixed_step.is_none() {
            let rh = h.abs() * c.hmax_inv;
            if rh > 1.0 {
                h /= rh;
            }
            if h.abs() < c.o.h_min {
                h *= c.o.h_min / h.abs();
            }
        }
        if (c.tn + h - c.tstop) * h > 0.0 {
            h = (c.tstop - c.tn) * (1.0 - 4.0 * UROUND);
        }
        c.h = h;
        c.hprime = h;
        c.eta = 1.0;
        c.initialized = true;
        Ok(())
    }

    /// The solution at `t` from the interpolant of the last step.
    #[allow(clippy::result_large_err)]
    fn hermite(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &mut [f64]) -> Result<(), IntegrationError> {
        let c = &mut self.core;
        if c.o.copy_at_step_end && t == c.tn {
            y.copy_from_slice(&c.yn);
            return Ok(());
        }
        let mut interp = std::mem::replace(&mut c.interp, Hermite::new(0, 0));
        let (yn, fnv) = (std::mem::take(&mut c.yn), std::mem::take(&mut c.fnv));
        let r = {
            let mut rhs = CountingRhs { core: c, sys };
            interp.evaluate(t, 5, &yn, &fnv, &mut rhs, y)
        };
        c.yn = yn;
        c.fnv = fnv;
        c.interp = interp;
        r.map(|_| ()).map_err(|e| self.fail(FailReason::RhsNonFinite(e)))
    }

    /// The attempts of one step (arkEvolve's inner loop): Ok(dsm) once a step passes.
    fn attempt_step(&mut self, sys: &mut dyn OdeSystem) -> Result<f64, FailReason> {
        let mut ncf = 0u32;
        let mut nef = 0u32;
        let mut nflag = NFlag::FirstCall;
        let fixed = self.core.o.fixed_step.is_some();
        loop {
            let c = &mut self.core;
            c.c.nst_attempts += 1;
            let dsm = c.take_step(sys, &mut self.nls, &mut nflag)?;
            let c = &mut self.core;
            let a = c.o.adapt;
            let mut success = false;
            if nflag != NFlag::Success {
                // arkCheckConvergence
                c.c.ncfn += 1;
                let rhs = nflag == NFlag::RhsRecoverable;
                if fixed {
                    return Err(match c.rhs_fail.take() {
                        Some(e) if rhs => FailReason::RhsNonFinite(e),
                        _ => FailReason::ConvergenceFailures { fails: 1, h: c.h },
                    });
                }
                ncf += 1;
                c.etamax = 1.0;
                if ncf == c.o.max_conv_fails || c.h.abs() <= c.o.h_min * ONEPSM {
                    return Err(match c.rhs_fail.take() {
                        Some(e) if rhs => FailReason::RhsNonFinite(e),
                        _ if c.h.abs() <= c.o.h_min * ONEPSM => {
                            FailReason::StepBelowMinimum { h: c.h, h_min: c.o.h_min }
                        }
                        _ => FailReason::ConvergenceFailures { fails: ncf, h: c.h },
                    });
                }
                c.eta = a.max_cfail_growth;
                nflag = NFlag::PrevConvFail;
            } else if fixed {
                c.eta = 1.0;
                return Ok(0.0);
            } else {
                // arkCheckTemporalError
                let nst = if dsm <= 1.0 { c.c.nst + 1 } else { c.c.nst };
                let input = AdaptInput { h: c.h, dsm, nst, etamax: c.etamax, h_min: c.o.h_min, hmax_inv: c.hmax_inv };
                c.eta = c.adapt.eta(input);
                if dsm <= 1.0 {
                    success = true;
                } else {
                    nef += 1;
                    c.c.netf += 1;
                    nflag = NFlag::PrevErrFail;
                    if nef == c.o.max_err_test_fails {
                        return Err(FailReason::ErrorTestFailures { fails: nef, h: c.h });
                    }
                    c.etamax = 1.0;
                    if nef >= a.small_nef {
                        c.eta = c.eta.min(a.max_efail_growth);
                    }
                }
            }
            c.eta = c.eta.min(c.etamax);
            c.eta = c.eta.max(c.o.h_min / c.h.abs());
            c.eta /= (c.h.abs() * c.hmax_inv * c.eta).max(1.0);
            if success {
                return Ok(dsm);
            }
            if c.h.abs() <= c.o.h_min * ONEPSM {
                return Err(FailReason::StepBelowMinimum { h: c.h, h_min: c.o.h_min });
            }
            c.h *= c.eta;
            c.hprime = c.h;
        }
    }

    /// arkCompleteStep: the interpolant, f at the new point, the history and counters.
    fn complete_step(&mut self, sys: &mut dyn OdeSystem, dsm: f64) -> Result<(), FailReason> {
        let c = &mut self.core;
        let n = c.n;
        let s = c.s;
        let mut tcur = c.tn + c.h;
        if (tcur - c.tstop).abs() <= FUZZ_FACTOR * UROUND * (tcur.abs() + c.h.abs()) {
            tcur = c.tstop;
        }
        c.tcur = tcur;
        c.interp.update(&c.yn, &c.fnv, tcur);
        let recompute = |t: Option<&ButcherTable>| {
            t.is_some_and(|t| match c.o.end_of_step_rhs {
                EndOfStepRhs::CopyWhenLastAbscissaIsOne => !t.last_abscissa_is_one(),
                EndOfStepRhs::CopyWhenStifflyAccurate => !t.stiffly_accurate(),
            })
        };
        let y = std::mem::take(&mut c.ycur);
        if recompute(c.be) || recompute(c.bi) {
            let mut f = std::mem::take(&mut c.fnv);
            let r = c.full_rhs(sys, tcur, &y, &mut f, true);
            c.fnv = f;
            if let Err(e) = r {
                c.ycur = y;
                return Err(FailReason::RhsNonFinite(e));
            }
        } else {
            if c.be.is_some() {
                c.fe.copy_within((s - 1) * n..s * n, 0);
            }
            if c.bi.is_some() {
                c.fi.copy_within((s - 1) * n..s * n, 0);
            }
            for i in 0..n {
                let fe = if c.be.is_some() { c.fe[i] } else { 0.0 };
                let fi = if c.bi.is_some() { c.fi[i] } else { 0.0 };
                c.fnv[i] = fe + fi;
            }
        }
        c.yn.copy_from_slice(&y);
        c.ycur = y;
        c.adapt.accept(c.h, dsm);
        c.c.nst += 1;
        c.hold = c.h;
        c.tn = tcur;
        c.hprime = c.h * c.eta;
        c.etamax = c.o.adapt.growth;
        c.initsetup = false;
        c.firststage = false;
        Ok(())
    }
}

impl Integrator for Rk {
    fn method(&self) -> &'static str {
        self.method.keyword()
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
        self.core.o.max_steps
    }

    fn started(&self) -> bool {
        self.core.initialized
    }

    fn start(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        if self.core.initialized {
            return Ok(());
        }
        self.initialize(sys)
    }

    /// One pass of `ARKodeEvolve`'s loop: the stop-time clamp (`arkStopTests`), the error
    /// weights, the step size the controller chose, the attempts of the step. Steps past
    /// output times as the error control chooses (never shortened for them).
    fn step(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        if !self.core.initialized {
            self.initialize(sys)?;
        } else {
            self.core.clamp_to_stop_time();
        }
        let c = &mut self.core;
        if c.c.nst > 0 && c.set_ewt().is_err() {
            let t = c.tn;
            return Err(self.fail(FailReason::BadErrorWeight { t }));
        }
        if c.hprime != c.h {
            c.h *= c.eta;
        }
        if let Some(hf) = c.o.fixed_step {
            c.h = hf;
            if (c.tn + c.h - c.tstop) * c.h > 0.0 {
                c.h = (c.tstop - c.tn) * (1.0 - 4.0 * UROUND);
            }
        }
        self.attempt_step(sys).and_then(|dsm| self.complete_step(sys, dsm)).map_err(|reason| self.fail(reason))
    }

    fn reached(&self, tout: f64) -> bool {
        let c = &self.core;
        crate::integrate::step_reached(c.initialized, c.tn, c.h, tout)
    }

    fn state(&self, y: &mut [f64]) {
        y.copy_from_slice(&self.core.yn);
    }

    fn interpolate(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &mut [f64]) -> Result<(), IntegrationError> {
        if !self.core.initialized {
            self.state(y);
            return Ok(());
        }
        self.hermite(sys, t, y)
    }

    /// `y + dt·f(t_n, y_n)`, the slope the interpolant has at t_n.
    fn nudge(&mut self, _sys: &mut dyn OdeSystem, y: &mut [f64], dt: f64) -> Result<(), IntegrationError> {
        for (yi, f) in y.iter_mut().zip(&self.core.fnv) {
            *yi += dt * f;
        }
        Ok(())
    }

    fn reinit(&mut self, t: f64, y: &[f64]) -> Result<(), IntegrationError> {
        self.core.reinit(t, y).map_err(|_| self.fail(FailReason::BadErrorWeight { t }))
    }

    fn failure(&self, reason: FailReason) -> IntegrationError {
        self.fail(reason)
    }

    fn save_state(&self) -> crate::checkpoint::Value {
        use crate::checkpoint::{Persist, Value};
        Value::Record(vec![("core".into(), self.core.save()), ("nls".into(), self.nls.save())])
    }

    fn restore_state(
        &mut self,
        sys: &mut dyn OdeSystem,
        saved: &crate::checkpoint::Value,
    ) -> Result<(), crate::checkpoint::PersistError> {
        use crate::checkpoint::PersistError;
        let mut f = crate::checkpoint::persist::Fields::of(saved, &["core", "nls"])?;
        f.load_into(&mut self.core)?;
        f.load_into(&mut self.nls)?;
        if self.core.istage > self.core.s || self.core.interp.degree > 5 {
            return Err(PersistError::new(format!(
                "stage {} of {} or interpolant degree {} out of range",
                self.core.istage, self.core.s, self.core.interp.degree
            ))
            .within("core"));
        }
        match self.core.ls.as_mut() {
            Some(ls) => ls.after_load(sys).map_err(|e| e.within("core.ls")),
            None => Ok(()),
        }
    }

    fn stats(&self) -> IntegratorStats {
        let c = &self.core;
        let ls = c.ls.as_ref().map(|l| l.stats()).unwrap_or_default();
        IntegratorStats {
            steps: c.c.steps_before + c.c.nst,
            rhs_evals: c.c.nfe + c.c.nfi + ls.rhs_evals_dq,
            rhs_evals_jac: ls.rhs_evals_dq,
            jac_evals: ls.jac_evals,
            lin_setups: ls.setups,
            newton_iters: c.c.nni,
            // ARKodeGetNumNonlinSolvConvFails: failed solves plus the bad-J retries in them.
            newton_conv_fails: c.c.nnf + ls.bad_j_retries,
            err_test_fails: c.c.netf,
            lin_iters: ls.lin_iters,
            lin_conv_fails: ls.lin_conv_fails,
            prec_solves: ls.prec_solves,
            jtimes_evals: ls.jtimes_evals,
            last_order: self.method.main_table().order,
            last_step: c.hold,
            step_attempts: c.c.nst_attempts,
            rhs_evals_explicit: c.c.nfe,
            rhs_evals_implicit: c.c.nfi,
            root_evals: 0,
            stability_order_reductions: 0,
        }
    }
}

/// The linear system and nonlinear iteration of an implicit method (`split`: an IMEX one,
/// whose linear system is over the implicit part).
#[allow(clippy::type_complexity)]
fn implicit_solvers(
    sys: &mut dyn OdeSystem,
    o: &RkOptions,
    split: bool,
    linear: Option<LinearMethod>,
) -> Result<(Option<LinearSystem>, Option<Nls>), OptionError> {
    let n = sys.n_states();
    let fixed_point = o.fixed_point;
    let linear = match (linear, fixed_point) {
        (_, Some(_)) => LinearMethod::FixedPoint,
        (Some(l), None) => l,
        (None, None) => return Err(opt_err("LinearSolver", "an implicit method needs a linear solver")),
    };
    let ls = if fixed_point.is_some() {
        None
    } else {
        let policy = ReusePolicy { dgmax_jbad: o.reuse.dgmax_lsetup, ..o.reuse };
        let r = if split {
            LinearSystem::new(&ImplicitPart(&mut *sys), linear, o.jacobian, policy, o.eps_lin)
        } else {
            LinearSystem::new(sys, linear, o.jacobian, policy, o.eps_lin)
        };
        Some(r.map_err(|e| opt_err(e.option, e.reason))?)
    };
    let nls = match fixed_point {
        Some(depth) => Nls::FixedPoint(FixedPoint::new(n, FixedPointParams { max_iters: o.max_nonlin_iters, depth })),
        None => Nls::Newton(Newton::new(n, NewtonParams { max_iters: o.max_nonlin_iters })),
    };
    Ok((ls, Some(nls)))
}
