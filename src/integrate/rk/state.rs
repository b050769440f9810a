//! The integrator's state: the step history, the stage vectors, the right-hand side by part
//! (step_fullrhs), the error weights, the initial step (arkHin) and the stop-time clamp.
//!
//! Stages are stored flat: stage j of the explicit (implicit) right-hand side at
//! `fe[j·n..(j+1)·n]` (`fi[…]`).

// Numerical loops index several arrays in step; explicit indices read best here.
#![allow(clippy::needless_range_loop)]

use super::adapt::Adapt;
use super::interp::Hermite;
use super::options::{RkMethod, RkOptions};
use super::table::ButcherTable;
use super::UROUND;
use crate::integrate::dq::wrms_norm;
use crate::integrate::linsys::{ConvFail, LinearSystem};
use crate::integrate::options::StepBounds;
use crate::integrate::{error_weights, FailReason, OdeSystem, RhsError, FUZZ_FACTOR};

/// Counters in ARKODE's names.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Counters {
    pub(super) nst: u64,
    /// Steps taken before the last re-initialisation (reported with `nst`).
    pub(super) steps_before: u64,
    pub(super) nst_attempts: u64,
    pub(super) nfe: u64,
    pub(super) nfi: u64,
    pub(super) netf: u64,
    pub(super) ncfn: u64,
    pub(super) nni: u64,
    pub(super) nnf: u64,
}

/// Everything but the nonlinear solver (so that the solver can borrow the rest).
pub(super) struct Core {
    pub(super) n: usize,
    pub(super) s: usize,
    /// Explicit and implicit tables (ARK has both; DIRK only `bi`; ERK only `be`).
    pub(super) be: Option<&'static ButcherTable>,
    pub(super) bi: Option<&'static ButcherTable>,
    /// ERKStep: stage 0 is always f(t_n, y_n) from the end of the last step.
    pub(super) erkstep: bool,
    pub(super) o: RkOptions,
    pub(super) atol: Vec<f64>,
    pub(super) hmax_inv: f64,

    pub(super) yn: Vec<f64>,
    pub(super) ycur: Vec<f64>,
    /// f(t_n, y_n) (the interpolant's end and the bootstrap predictor's slope).
    pub(super) fnv: Vec<f64>,
    pub(super) fe: Vec<f64>,
    pub(super) fi: Vec<f64>,
    pub(super) sdata: Vec<f64>,
    pub(super) zpred: Vec<f64>,
    pub(super) zcor: Vec<f64>,
    pub(super) yerr: Vec<f64>,
    pub(super) ewt: Vec<f64>,
    pub(super) ftmp: Vec<f64>,
    pub(super) interp: Hermite,
    pub(super) adapt: Adapt,
    pub(super) ls: Option<LinearSystem>,

    pub(super) tn: f64,
    pub(super) tcur: f64,
    pub(super) h: f64,
    pub(super) hprime: f64,
    pub(super) hold: f64,
    pub(super) eta: f64,
    pub(super) etamax: f64,
    pub(super) tstop: f64,
    pub(super) gamma: f64,
    pub(super) crate_: f64,
    pub(super) delp: f64,
    pub(super) istage: usize,
    pub(super) firststage: bool,
    pub(super) initsetup: bool,
    pub(super) convfail: ConvFail,
    pub(super) initialized: bool,
    pub(super) c: Counters,
    pub(super) rhs_fail: Option<RhsError>,
}

crate::persist_fields!(Counters { nst, steps_before, nst_attempts, nfe, nfi, netf, ncfn, nni, nnf });

// Everything that changes from step to step; the tables and options come from the
// configuration, and `rhs_fail` lives within one attempt.
crate::persist_fields!(Core {
    yn,
    ycur,
    fnv,
    fe,
    fi,
    sdata,
    zpred,
    zcor,
    yerr,
    ewt,
    ftmp,
    interp,
    adapt,
    ls,
    tn,
    tcur,
    h,
    hprime,
    hold,
    eta,
    etamax,
    tstop,
    gamma,
    crate_,
    delp,
    istage,
    firststage,
    initsetup,
    convfail,
    initialized,
    c,
});

/// Which part of f a call evaluates.
#[derive(Clone, Copy)]
pub(super) enum Part {
    Explicit,
    Implicit,
}

impl Core {
    /// The state at `(t0, y0)` before the first step, from validated options.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        method: RkMethod,
        options: RkOptions,
        atol: Vec<f64>,
        bounds: StepBounds,
        embedding: Option<u32>,
        ls: Option<LinearSystem>,
        y0: &[f64],
        t0: f64,
        t_stop: f64,
    ) -> Core {
        let n = y0.len();
        let (be, bi, erkstep) = match method {
            RkMethod::Dirk(t) => (None, Some(t), false),
            RkMethod::Ark { implicit, explicit } => (Some(explicit), Some(implicit), false),
            RkMethod::Erk(t) => (Some(t), None, true),
        };
        let main = method.main_table();
        let s = main.stages;
        let o = &options;
        let degree = o.interp_degree.unwrap_or((main.order as usize).saturating_sub(1).clamp(1, 5));
        let adapt = Adapt::new(o.adapt, embedding.unwrap_or(main.order));
        let etamax = o.adapt.max_first_growth;
        Core {
            n,
            s,
            be,
            bi,
            erkstep,
            o: options,
            atol,
            hmax_inv: bounds.hmax_inv,
            yn: y0.to_vec(),
            ycur: vec![0.0; n],
            fnv: vec![0.0; n],
            fe: vec![0.0; if be.is_some() { s * n } else { 0 }],
            fi: vec![0.0; if bi.is_some() { s * n } else { 0 }],
            sdata: vec![0.0; n],
            zpred: vec![0.0; n],
            zcor: vec![0.0; n],
            yerr: vec![0.0; n],
            ewt: vec![0.0; n],
            ftmp: vec![0.0; n],
            interp: Hermite::new(n, degree),
            adapt,
            ls,
            tn: t0,
            tcur: t0,
            h: 0.0,
            hprime: 0.0,
            hold: 0.0,
            eta: 1.0,
            etamax,
            tstop: t_stop,
            gamma: 0.0,
            crate_: 1.0,
            delp: 0.0,
            istage: 0,
            firststage: true,
            initsetup: true,
            convfail: ConvFail::NoFailures,
            initialized: false,
            c: Counters::default(),
            rhs_fail: None,
        }
    }

    pub(super) fn eval(
        &mut self,
        sys: &mut dyn OdeSystem,
        part: Part,
        t: f64,
        y: &[f64],
        f: &mut [f64],
    ) -> Result<(), RhsError> {
        let split = self.be.is_some() && self.bi.is_some();
        let r = match part {
            Part::Explicit => {
                self.c.nfe += 1;
                if split {
                    sys.rhs_explicit(t, y, f)
                } else {
                    sys.rhs(t, y, f)
                }
            }
            Part::Implicit => {
                self.c.nfi += 1;
                if split {
                    sys.rhs_implicit(t, y, f)
                } else {
                    sys.rhs(t, y, f)
                }
            }
        };
        r?;
        if f.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(RhsError::NonFinite { object: "system".into(), state: None, t })
        }
    }

    pub(super) fn stage(v: &[f64], n: usize, j: usize) -> &[f64] {
        &v[j * n..(j + 1) * n]
    }

    /// step_fullrhs: f(t, y) = f_E + f_I into `out`, counting each part. With `store0`, the
    /// parts also land in stage 0 (START and END modes).
    pub(super) fn full_rhs(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        out: &mut [f64],
        store0: bool,
    ) -> Result<(), RhsError> {
        let n = self.n;
        let mut tmp = std::mem::take(&mut self.ftmp);
        let mut first = true;
        let mut result = Ok(());
        if self.be.is_some() {
            result = self.eval(sys, Part::Explicit, t, y, &mut tmp);
            if result.is_ok() {
                out.copy_from_slice(&tmp);
                if store0 {
                    self.fe[..n].copy_from_slice(&tmp);
                }
                first = false;
            }
        }
        if result.is_ok() && self.bi.is_some() {
            result = self.eval(sys, Part::Implicit, t, y, &mut tmp);
            if result.is_ok() {
                if first {
                    out.copy_from_slice(&tmp);
                } else {
                    out.iter_mut().zip(&tmp).for_each(|(o, v)| *o += v);
                }
                if store0 {
                    self.fi[..n].copy_from_slice(&tmp);
                }
            }
        }
        self.ftmp = tmp;
        result
    }

    pub(super) fn set_ewt(&mut self) -> Result<(), (usize, f64)> {
        error_weights(self.o.rtol, &self.atol, &self.yn, &mut self.ewt)
    }

    pub(super) fn ydd_norm(&mut self, sys: &mut dyn OdeSystem, hg: f64) -> Result<f64, RhsError> {
        let mut y = std::mem::take(&mut self.ycur);
        for i in 0..self.n {
            y[i] = self.yn[i] + hg * self.fnv[i];
        }
        let mut f = std::mem::take(&mut self.yerr);
        let r = self.full_rhs(sys, self.tn + hg, &y, &mut f, false);
        if r.is_ok() {
            for i in 0..self.n {
                f[i] = (f[i] - self.fnv[i]) / hg;
            }
        }
        let norm = wrms_norm(&f, &self.ewt);
        self.ycur = y;
        self.yerr = f;
        r.map(|()| norm)
    }

    pub(super) fn hin(&mut self, sys: &mut dyn OdeSystem, tout: f64) -> Result<f64, FailReason> {
        let hub_inv = crate::integrate::initial_step::upper_bound_inverse(&self.yn, &self.fnv, &self.ewt);
        let t0 = self.tn;
        crate::integrate::initial_step::estimate(t0, tout, hub_inv, |hg| self.ydd_norm(sys, hg))
            .map_err(FailReason::RhsNonFinite)
    }

    pub(super) fn c_of(&self, is: usize) -> f64 {
        match (self.bi, self.be) {
            (Some(bi), _) => bi.c[is],
            (None, Some(be)) => be.c[is],
            (None, None) => unreachable!("a method has a table"),
        }
    }

    /// When the next step would pass the stop time, shorten it to land there (arkEvolve,
    /// after each step, and arkStopTests at the next call).
    /// `ARKodeReInit` at `(t, y)`: the step, controller history and implicit-solver state
    /// as [`Core::new`] leaves them, the linear system's reuse state dropped; the counters
    /// are kept, the step count the controllers read restarts at 0.
    pub(super) fn reinit(&mut self, t: f64, y: &[f64]) -> Result<(), (usize, f64)> {
        self.c.steps_before += self.c.nst;
        self.c.nst = 0;
        self.yn.copy_from_slice(y);
        (self.tn, self.tcur) = (t, t);
        (self.h, self.hprime, self.hold, self.eta) = (0.0, 0.0, 0.0, 1.0);
        self.etamax = self.o.adapt.max_first_growth;
        (self.gamma, self.crate_, self.delp, self.istage) = (0.0, 1.0, 0.0, 0);
        (self.firststage, self.initsetup, self.initialized) = (true, true, false);
        self.convfail = ConvFail::NoFailures;
        self.rhs_fail = None;
        self.adapt.reset();
        if let Some(ls) = &mut self.ls {
            ls.restart();
        }
        self.set_ewt()
    }

    pub(super) fn clamp_to_stop_time(&mut self) {
        let troundoff = FUZZ_FACTOR * UROUND * (self.tn.abs() + self.h.abs());
        if (self.tn - self.tstop).abs() > troundoff && (self.tn + self.hprime - self.tstop) * self.h > 0.0 {
            self.hprime = (self.tstop - self.tn) * (1.0 - 4.0 * UROUND);
            self.eta = self.hprime / self.h;
        }
    }

    pub(super) fn point(&self) -> (f64, f64, f64) {
        (self.tcur, self.h, self.gamma)
    }
}
