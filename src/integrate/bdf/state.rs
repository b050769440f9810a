//! The integrator's state: the Nordsieck history and its operations (prediction, restore,
//! rescaling, interpolation), the error weights, the right-hand side into the work vectors
//! and the initial step (cvHin).

use super::options::BdfOptions;
use super::stability::StabilityData;
use super::step::StepFail;
use super::{ETA_MAX_FS, L_MAX};
use crate::integrate::dq::wrms_norm;
use crate::integrate::linsys::{ConvFail, LinearSystem};
use crate::integrate::options::StepBounds;
use crate::integrate::{OdeSystem, RhsError};

/// Everything but the nonlinear solver (so that the solver can borrow the rest).
pub(super) struct Core {
    pub(super) n: usize,
    pub(super) rtol: f64,
    pub(super) atol: Vec<f64>,
    pub(super) qmax: usize,
    pub(super) mxstep: u64,
    pub(super) pow: crate::math::Pow,
    pub(super) hin: f64,
    pub(super) hmin: f64,
    pub(super) hmax_inv: f64,
    pub(super) nlscoef: f64,
    pub(super) maxnef: u32,
    pub(super) maxncf: u32,
    pub(super) uround: f64,

    pub(super) zn: Vec<f64>,
    pub(super) ewt: Vec<f64>,
    pub(super) acor: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) ftemp: Vec<f64>,
    pub(super) tempv: Vec<f64>,

    pub(super) tn: f64,
    pub(super) h: f64,
    pub(super) hprime: f64,
    pub(super) hscale: f64,
    pub(super) eta: f64,
    pub(super) etamax: f64,
    pub(super) etaq: f64,
    pub(super) etaqm1: f64,
    pub(super) etaqp1: f64,
    pub(super) q: usize,
    pub(super) qprime: usize,
    pub(super) qwait: usize,
    pub(super) big_l: usize,
    pub(super) tau: [f64; L_MAX + 1],
    pub(super) tq: [f64; 6],
    pub(super) l: [f64; L_MAX],
    pub(super) rl1: f64,
    pub(super) gamma: f64,
    pub(super) crate_: f64,
    pub(super) delp: f64,
    pub(super) acnrm: f64,
    pub(super) nst: u64,
    /// Steps taken before the last re-initialisation (reported with `nst`).
    pub(super) steps_before: u64,
    pub(super) nscon: u64,
    pub(super) hu: f64,
    pub(super) qu: usize,
    pub(super) saved_tq5: f64,
    pub(super) convfail: ConvFail,
    pub(super) tstop: f64,
    pub(super) tstopset: bool,
    pub(super) initialized: bool,
    pub(super) tau_first: f64,

    pub(super) nfe: u64,
    pub(super) nni: u64,
    pub(super) ncfn: u64,
    pub(super) netf: u64,

    pub(super) ls: LinearSystem,
    /// NLS iteration index of the next linear solve (SUNNonlinSolGetCurIter).
    pub(super) nls_iter: usize,
    /// Why the last nonlinear solve failed, when it was the RHS.
    pub(super) rhs_fail: Option<RhsError>,
    /// Stability limit detection's data, when it is on (`CVodeSetStabLimDet`).
    pub(super) stability: Option<StabilityData>,
}

// Everything that changes from step to step; the options (tolerances, limits, the power
// function) come from the configuration, and `rhs_fail` lives within one attempt.
crate::persist_fields!(Core {
    zn,
    ewt,
    acor,
    y,
    ftemp,
    tempv,
    tn,
    h,
    hprime,
    hscale,
    eta,
    etamax,
    etaq,
    etaqm1,
    etaqp1,
    q,
    qprime,
    qwait,
    big_l,
    tau,
    tq,
    l,
    rl1,
    gamma,
    crate_,
    delp,
    acnrm,
    nst,
    steps_before,
    nscon,
    hu,
    qu,
    saved_tq5,
    convfail,
    tstop,
    tstopset,
    initialized,
    tau_first,
    nfe,
    nni,
    ncfn,
    netf,
    ls,
    nls_iter,
    stability,
});

impl Core {
    /// The state at `t0` before the first step, from validated options (the caller writes
    /// y0 into zn[0]).
    pub(super) fn new(
        n: usize,
        o: &BdfOptions,
        atol: Vec<f64>,
        bounds: StepBounds,
        ls: LinearSystem,
        t0: f64,
        t_stop: f64,
    ) -> Core {
        let qmax = o.max_order;
        Core {
            n,
            rtol: o.rtol,
            atol,
            qmax,
            mxstep: o.max_steps,
            pow: o.pow,
            hin: o.h0.unwrap_or(0.0),
            hmin: bounds.h_min,
            hmax_inv: bounds.hmax_inv,
            nlscoef: o.nonlin_conv_coef,
            maxnef: o.max_err_test_fails,
            maxncf: o.max_conv_fails,
            uround: f64::EPSILON,
            zn: vec![0.0; (qmax + 1) * n],
            ewt: vec![0.0; n],
            acor: vec![0.0; n],
            y: vec![0.0; n],
            ftemp: vec![0.0; n],
            tempv: vec![0.0; n],
            tn: t0,
            h: 0.0,
            hprime: 0.0,
            hscale: 0.0,
            eta: 1.0,
            etamax: ETA_MAX_FS,
            etaq: 0.0,
            etaqm1: 0.0,
            etaqp1: 0.0,
            q: 1,
            qprime: 1,
            qwait: 2,
            big_l: 2,
            tau: [0.0; L_MAX + 1],
            tq: [0.0; 6],
            l: [0.0; L_MAX],
            rl1: 0.0,
            gamma: 0.0,
            crate_: 1.0,
            delp: 0.0,
            acnrm: 0.0,
            nst: 0,
            steps_before: 0,
            nscon: 0,
            hu: 0.0,
            qu: 0,
            saved_tq5: 0.0,
            convfail: ConvFail::NoFailures,
            tstop: t_stop,
            tstopset: true,
            initialized: false,
            tau_first: 0.0,
            nfe: 0,
            nni: 0,
            ncfn: 0,
            netf: 0,
            ls,
            nls_iter: 0,
            rhs_fail: None,
            stability: o.stability_limit_detection.then(StabilityData::default),
        }
    }

    /// `CVodeReInit` (cvode.c) at `(t, y)`: the Nordsieck history, order, step and
    /// controller state as [`Core::new`] leaves them, the linear system's reuse state
    /// dropped (the next step sets up I − γJ with a fresh J); the counters are kept, the
    /// step count CVODE's heuristics read (`nst`) restarts at 0.
    pub(super) fn reinit(&mut self, t: f64, y: &[f64]) -> Result<(), (usize, f64)> {
        self.steps_before += self.nst;
        self.nst = 0;
        self.tn = t;
        self.zn.fill(0.0);
        self.zn[..self.n].copy_from_slice(y);
        (self.h, self.hprime, self.hscale, self.eta, self.etamax) = (0.0, 0.0, 0.0, 1.0, ETA_MAX_FS);
        (self.etaq, self.etaqm1, self.etaqp1) = (0.0, 0.0, 0.0);
        (self.q, self.qprime, self.qwait, self.big_l) = (1, 1, 2, 2);
        self.tau = [0.0; L_MAX + 1];
        self.tq = [0.0; 6];
        self.l = [0.0; L_MAX];
        (self.rl1, self.gamma, self.crate_, self.delp, self.acnrm) = (0.0, 0.0, 1.0, 0.0, 0.0);
        (self.nscon, self.hu, self.qu, self.saved_tq5) = (0, 0.0, 0, 0.0);
        self.convfail = ConvFail::NoFailures;
        self.tstopset = true;
        self.initialized = false;
        self.rhs_fail = None;
        if let Some(s) = self.stability.as_mut() {
            s.reset();
        }
        self.ls.restart();
        self.set_ewt_from_zn0()
    }

    pub(super) fn col(&self, j: usize) -> &[f64] {
        &self.zn[j * self.n..(j + 1) * self.n]
    }

    /// zn[dst] += a · zn[src]
    pub(super) fn zn_axpy(&mut self, dst: usize, a: f64, src: usize) {
        let n = self.n;
        if dst == src {
            for v in &mut self.zn[dst * n..(dst + 1) * n] {
                *v *= 1.0 + a;
            }
            return;
        }
        let (lo, hi) = self.zn.split_at_mut(dst.max(src) * n);
        let (d, s) = if dst < src {
            (&mut lo[dst * n..(dst + 1) * n], &hi[..n])
        } else {
            (&mut hi[..n], &lo[src * n..(src + 1) * n])
        };
        for (x, y) in d.iter_mut().zip(s) {
            *x += a * y;
        }
    }

    pub(super) fn zn_scale(&mut self, j: usize, a: f64) {
        let n = self.n;
        for v in &mut self.zn[j * n..(j + 1) * n] {
            *v *= a;
        }
    }

    pub(super) fn rescale(&mut self) {
        let mut factor = self.eta;
        for j in 1..=self.q {
            self.zn_scale(j, factor);
            factor *= self.eta;
        }
        self.h = self.hscale * self.eta;
        self.hscale = self.h;
        self.nscon = 0;
    }

    pub(super) fn predict(&mut self) {
        self.tn += self.h;
        if self.tstopset && (self.tn - self.tstop) * self.h > 0.0 {
            self.tn = self.tstop;
        }
        let q = self.q;
        for k in 1..=q {
            for j in (k..=q).rev() {
                self.zn_axpy(j - 1, 1.0, j);
            }
        }
    }

    pub(super) fn restore(&mut self, saved_t: f64) {
        self.tn = saved_t;
        let q = self.q;
        for k in 1..=q {
            for j in (k..=q).rev() {
                self.zn_axpy(j - 1, -1.0, j);
            }
        }
    }

    #[allow(clippy::needless_range_loop)]
    pub(super) fn get_dky(&self, t: f64, out: &mut [f64]) {
        let s = (t - self.tn) / self.h;
        let n = self.n;
        out.copy_from_slice(&self.zn[self.q * n..(self.q + 1) * n]);
        // Horner: Σ_j s^j zn[j]
        for j in (0..self.q).rev() {
            for i in 0..n {
                out[i] = out[i] * s + self.zn[j * n + i];
            }
        }
    }

    pub(super) fn set_ewt_from_zn0(&mut self) -> Result<(), (usize, f64)> {
        crate::integrate::error_weights(self.rtol, &self.atol, &self.zn[..self.n], &mut self.ewt)
    }

    pub(super) fn rhs(&mut self, sys: &mut dyn OdeSystem, t: f64, which: RhsBuf) -> Result<(), RhsError> {
        self.nfe += 1;
        let (y, f) = match which {
            RhsBuf::Zn0ToTempv => (&self.zn[..self.n], &mut self.tempv),
            RhsBuf::YToFtemp => (&self.y[..], &mut self.ftemp),
            RhsBuf::YToTempv => (&self.y[..], &mut self.tempv),
        };
        sys.rhs(t, y, f)?;
        if f.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(RhsError::NonFinite { object: "system".into(), state: None, t })
        }
    }

    pub(super) fn hin(&mut self, sys: &mut dyn OdeSystem, tout: f64) -> Result<(), StepFail> {
        let n = self.n;
        let hub_inv = crate::integrate::initial_step::upper_bound_inverse(&self.zn[..n], &self.zn[n..2 * n], &self.ewt);
        let t0 = self.tn;
        self.h = crate::integrate::initial_step::estimate(t0, tout, hub_inv, |hg| self.ydd_norm(sys, hg))
            .map_err(StepFail::RepeatedRhs)?;
        Ok(())
    }

    pub(super) fn ydd_norm(&mut self, sys: &mut dyn OdeSystem, hg: f64) -> Result<f64, RhsError> {
        let n = self.n;
        for i in 0..n {
            self.y[i] = hg * self.zn[n + i] + self.zn[i];
        }
        self.rhs(sys, self.tn + hg, RhsBuf::YToTempv)?;
        for i in 0..n {
            self.tempv[i] = (self.tempv[i] - self.zn[n + i]) / hg;
        }
        Ok(wrms_norm(&self.tempv, &self.ewt))
    }
}

/// Which vectors [`Core::rhs`] reads and writes.
#[derive(Clone, Copy)]
pub(super) enum RhsBuf {
    Zn0ToTempv,
    YToFtemp,
    YToTempv,
}
