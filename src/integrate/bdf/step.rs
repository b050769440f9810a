//! One step (cvStep): predict, solve, the error test and its recovery, and the step-size
//! and order selection for the next step (cvAdjustParams, cvSetBDF, cvPrepareNextStep,
//! cvChooseEta).

use super::state::{Core, RhsBuf};
use super::{
    ADDON, BIAS1, BIAS2, BIAS3, ETA_CF, ETA_MAX_EF, ETA_MAX_ES, ETA_MAX_FX, ETA_MAX_GS, ETA_MIN, ETA_MIN_EF,
    ETA_MIN_FX, LONG_WAIT, MXNEF1, SMALL_NEF, SMALL_NST,
};
use crate::integrate::dq::wrms_norm;
use crate::integrate::nonlinear::{NFlag, Nls, NlsError};
use crate::integrate::{OdeSystem, RhsError, ONEPSM};

/// A failed step in CVODE's terms (cvStep return codes).
#[derive(Clone, Debug)]
pub(super) enum StepFail {
    ErrFailure { nef: u32 },
    ConvFailure { ncf: u32 },
    RepeatedRhs(RhsError),
    UnrecoverableRhs(RhsError),
    Linear(crate::integrate::StageError),
}

impl Core {
    pub(super) fn step(&mut self, sys: &mut dyn OdeSystem, nls: &mut Nls) -> Result<(), StepFail> {
        let mut ncf = 0u32;
        let mut nef = 0u32;
        if self.nst > 0 && self.hprime != self.h {
            self.adjust_params();
        }
        let saved_t = self.tn;
        let mut nflag = NFlag::FirstCall;
        let dsm;
        loop {
            self.predict();
            self.set_bdf();
            let r = self.nls(sys, nls, nflag);
            if !self.handle_nflag(r, saved_t, &mut ncf)? {
                nflag = NFlag::PrevConvFail;
                continue;
            }
            match self.do_error_test(sys, saved_t, &mut nef)? {
                Some(d) => {
                    dsm = d;
                    break;
                }
                None => {
                    nflag = NFlag::PrevErrFail;
                }
            }
        }
        self.complete_step();
        self.prepare_next_step(dsm);
        self.bdf_stability();
        self.etamax = if self.nst <= SMALL_NST { ETA_MAX_ES } else { ETA_MAX_GS };
        let tq2 = self.tq[2];
        for a in &mut self.acor {
            *a *= tq2;
        }
        Ok(())
    }

    pub(super) fn adjust_params(&mut self) {
        if self.qprime != self.q {
            self.adjust_order(self.qprime as isize - self.q as isize);
            self.q = self.qprime;
            self.big_l = self.q + 1;
            self.qwait = self.big_l;
        }
        self.rescale();
    }

    pub(super) fn adjust_order(&mut self, deltaq: isize) {
        if self.q == 2 && deltaq != 1 {
            return;
        }
        match deltaq {
            1 => self.increase_bdf(),
            -1 => self.decrease_bdf(),
            _ => {}
        }
    }

    pub(super) fn increase_bdf(&mut self) {
        let q = self.q;
        for v in self.l.iter_mut() {
            *v = 0.0;
        }
        self.l[2] = 1.0;
        let (mut alpha1, mut prod, mut xiold) = (1.0, 1.0, 1.0);
        let mut alpha0 = -1.0;
        let mut hsum = self.hscale;
        if q > 1 {
            for j in 1..q {
                hsum += self.tau[j + 1];
                let xi = hsum / self.hscale;
                prod *= xi;
                alpha0 -= 1.0 / (j + 1) as f64;
                alpha1 += 1.0 / xi;
                for i in (2..=j + 2).rev() {
                    self.l[i] = self.l[i] * xiold + self.l[i - 1];
                }
                xiold = xi;
            }
        }
        let a1 = (-alpha0 - alpha1) / prod;
        // zn[L] = A1 · zn[indx_acor]  (indx_acor = qmax)
        let n = self.n;
        let big_l = self.big_l;
        let qmax = self.qmax;
        if big_l == qmax {
            self.zn_scale(big_l, a1);
        } else {
            for i in 0..n {
                self.zn[big_l * n + i] = a1 * self.zn[qmax * n + i];
            }
        }
        for j in 2..=q {
            let lj = self.l[j];
            self.zn_axpy(j, lj, big_l);
        }
    }

    pub(super) fn decrease_bdf(&mut self) {
        let q = self.q;
        for v in self.l.iter_mut() {
            *v = 0.0;
        }
        self.l[2] = 1.0;
        let mut hsum = 0.0;
        for j in 1..=q.saturating_sub(2) {
            hsum += self.tau[j];
            let xi = hsum / self.hscale;
            for i in (2..=j + 2).rev() {
                self.l[i] = self.l[i] * xi + self.l[i - 1];
            }
        }
        for j in 2..q {
            let lj = self.l[j];
            self.zn_axpy(j, -lj, q);
        }
    }

    /// cvSetBDF + cvSetTqBDF + the tail of cvSet.
    pub(super) fn set_bdf(&mut self) {
        let q = self.q;
        self.l[0] = 1.0;
        self.l[1] = 1.0;
        let mut xi_inv = 1.0;
        let mut xistar_inv = 1.0;
        for i in 2..=q {
            self.l[i] = 0.0;
        }
        let mut alpha0 = -1.0;
        let mut alpha0_hat = -1.0;
        let mut hsum = self.h;
        if q > 1 {
            for j in 2..q {
                hsum += self.tau[j - 1];
                xi_inv = self.h / hsum;
                alpha0 -= 1.0 / j as f64;
                for i in (1..=j).rev() {
                    self.l[i] += self.l[i - 1] * xi_inv;
                }
            }
            alpha0 -= 1.0 / q as f64;
            xistar_inv = -self.l[1] - alpha0;
            hsum += self.tau[q - 1];
            xi_inv = self.h / hsum;
            alpha0_hat = -self.l[1] - xi_inv;
            for i in (1..=q).rev() {
                self.l[i] += self.l[i - 1] * xistar_inv;
            }
        }
        // cvSetTqBDF
        let a1 = 1.0 - alpha0_hat + alpha0;
        let a2 = 1.0 + q as f64 * a1;
        self.tq[2] = (a1 / (alpha0 * a2)).abs();
        self.tq[5] = (a2 * xistar_inv / (self.l[q] * xi_inv)).abs();
        if self.qwait == 1 {
            if q > 1 {
                let c = xistar_inv / self.l[q];
                let a3 = alpha0 + 1.0 / q as f64;
                let a4 = alpha0_hat + xi_inv;
                let cpinv = (1.0 - a4 + a3) / a3;
                self.tq[1] = (c * cpinv).abs();
            } else {
                self.tq[1] = 1.0;
            }
            hsum += self.tau[q];
            let xi_inv = self.h / hsum;
            let a5 = alpha0 - 1.0 / (q + 1) as f64;
            let a6 = alpha0_hat - xi_inv;
            let cppinv = (1.0 - a6 + a5) / a2;
            self.tq[3] = (cppinv / (xi_inv * (q + 2) as f64 * a5)).abs();
        }
        self.tq[4] = self.nlscoef / self.tq[2];
        // cvSet
        self.rl1 = 1.0 / self.l[1];
        self.gamma = self.h * self.rl1;
        if self.nst == 0 {
            self.ls.set_gammap(self.gamma);
        }
    }

    /// cvHandleNFlag: Ok(true) = do the error test, Ok(false) = predict again.
    pub(super) fn handle_nflag(
        &mut self,
        r: Result<(), NlsError>,
        saved_t: f64,
        ncf: &mut u32,
    ) -> Result<bool, StepFail> {
        let err = match r {
            Ok(()) => return Ok(true),
            Err(e) => e,
        };
        self.ncfn += 1;
        self.restore(saved_t);
        if let NlsError::Fatal(m) = err {
            return Err(StepFail::Linear(m));
        }
        *ncf += 1;
        self.etamax = 1.0;
        if self.h.abs() <= self.hmin * ONEPSM || *ncf == self.maxncf {
            return Err(match self.rhs_fail.take() {
                Some(e) => StepFail::RepeatedRhs(e),
                None => StepFail::ConvFailure { ncf: *ncf },
            });
        }
        self.eta = ETA_CF.max(self.hmin / self.h.abs());
        self.rescale();
        Ok(false)
    }

    /// cvDoErrorTest: Ok(Some(dsm)) = passed, Ok(None) = try again.
    pub(super) fn do_error_test(
        &mut self,
        sys: &mut dyn OdeSystem,
        saved_t: f64,
        nef: &mut u32,
    ) -> Result<Option<f64>, StepFail> {
        let dsm = self.acnrm * self.tq[2];
        if dsm <= 1.0 {
            return Ok(Some(dsm));
        }
        *nef += 1;
        self.netf += 1;
        self.restore(saved_t);
        if self.h.abs() <= self.hmin * ONEPSM || *nef == self.maxnef {
            return Err(StepFail::ErrFailure { nef: *nef });
        }
        self.etamax = 1.0;
        if *nef <= MXNEF1 {
            self.eta = 1.0 / (self.pow.apply(BIAS2 * dsm, 1.0 / self.big_l as f64) + ADDON);
            self.eta = ETA_MIN_EF.max(self.eta.max(self.hmin / self.h.abs()));
            if *nef >= SMALL_NEF {
                self.eta = self.eta.min(ETA_MAX_EF);
            }
            self.rescale();
            return Ok(None);
        }
        if self.q > 1 {
            self.eta = ETA_MIN_EF.max(self.hmin / self.h.abs());
            self.adjust_order(-1);
            self.big_l = self.q;
            self.q -= 1;
            self.qwait = self.big_l;
            self.rescale();
            return Ok(None);
        }
        // Already at order 1: restart from the derivative at tn.
        self.eta = ETA_MIN_EF.max(self.hmin / self.h.abs());
        self.h *= self.eta;
        self.hscale = self.h;
        self.qwait = LONG_WAIT;
        self.nscon = 0;
        let t = self.tn;
        self.rhs(sys, t, RhsBuf::Zn0ToTempv).map_err(StepFail::UnrecoverableRhs)?;
        let n = self.n;
        for i in 0..n {
            self.zn[n + i] = self.h * self.tempv[i];
        }
        Ok(None)
    }

    pub(super) fn complete_step(&mut self) {
        self.nst += 1;
        self.nscon += 1;
        self.hu = self.h;
        self.qu = self.q;
        if self.nst == 1 {
            self.tau_first_set();
        }
        for i in (2..=self.q).rev() {
            self.tau[i] = self.tau[i - 1];
        }
        if self.q == 1 && self.nst > 1 {
            self.tau[2] = self.tau[1];
        }
        self.tau[1] = self.h;
        let n = self.n;
        for j in 0..=self.q {
            let lj = self.l[j];
            for i in 0..n {
                self.zn[j * n + i] += lj * self.acor[i];
            }
        }
        self.qwait -= 1;
        if self.qwait == 1 && self.q != self.qmax {
            let qmax = self.qmax;
            self.zn[qmax * n..(qmax + 1) * n].copy_from_slice(&self.acor);
            self.saved_tq5 = self.tq[5];
        }
    }

    pub(super) fn prepare_next_step(&mut self, dsm: f64) {
        if self.etamax == 1.0 {
            self.qwait = self.qwait.max(2);
            self.qprime = self.q;
            self.hprime = self.h;
            self.eta = 1.0;
            return;
        }
        self.etaq = 1.0 / (self.pow.apply(BIAS2 * dsm, 1.0 / self.big_l as f64) + ADDON);
        if self.qwait != 0 {
            self.eta = self.etaq;
            self.qprime = self.q;
            self.set_eta();
        } else {
            self.qwait = 2;
            self.etaqm1 = self.compute_etaqm1();
            self.etaqp1 = self.compute_etaqp1();
            self.choose_eta();
            self.set_eta();
        }
    }

    pub(super) fn set_eta(&mut self) {
        if self.eta > ETA_MIN_FX && self.eta < ETA_MAX_FX {
            self.eta = 1.0;
            self.hprime = self.h;
        } else {
            if self.eta >= ETA_MAX_FX {
                self.eta = self.eta.min(self.etamax);
                self.eta /= 1.0f64.max(self.h.abs() * self.hmax_inv * self.eta);
            } else {
                self.eta = self.eta.max(ETA_MIN);
                self.eta = self.eta.max(self.hmin / self.h.abs());
            }
            self.hprime = self.h * self.eta;
            if self.qprime < self.q {
                self.nscon = 0;
            }
        }
    }

    pub(super) fn compute_etaqm1(&self) -> f64 {
        if self.q > 1 {
            let ddn = wrms_norm(self.col(self.q), &self.ewt) * self.tq[1];
            1.0 / (self.pow.apply(BIAS1 * ddn, 1.0 / self.q as f64) + ADDON)
        } else {
            0.0
        }
    }

    pub(super) fn compute_etaqp1(&mut self) -> f64 {
        if self.q == self.qmax || self.saved_tq5 == 0.0 {
            return 0.0;
        }
        let cquot = (self.tq[5] / self.saved_tq5) * crate::math::powi(self.h / self.tau[2], self.big_l as i32);
        let n = self.n;
        let qmax = self.qmax;
        for i in 0..n {
            self.tempv[i] = self.acor[i] - cquot * self.zn[qmax * n + i];
        }
        let dup = wrms_norm(&self.tempv, &self.ewt) * self.tq[3];
        1.0 / (self.pow.apply(BIAS3 * dup, 1.0 / (self.big_l + 1) as f64) + ADDON)
    }

    pub(super) fn choose_eta(&mut self) {
        let etam = self.etaqm1.max(self.etaq.max(self.etaqp1));
        if etam > ETA_MIN_FX && etam < ETA_MAX_FX {
            self.eta = 1.0;
            self.qprime = self.q;
        } else if etam == self.etaq {
            self.eta = self.etaq;
            self.qprime = self.q;
        } else if etam == self.etaqm1 {
            self.eta = self.etaqm1;
            self.qprime = self.q - 1;
        } else {
            self.eta = self.etaqp1;
            self.qprime = self.q + 1;
            let n = self.n;
            let qmax = self.qmax;
            self.zn[qmax * n..(qmax + 1) * n].copy_from_slice(&self.acor);
        }
    }

    pub(super) fn tau_first_set(&mut self) {
        self.tau_first = self.h;
    }
}
