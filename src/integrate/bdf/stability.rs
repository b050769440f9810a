//! BDF stability limit detection (STALD; Hindmarsh, "Detecting stability barriers in BDF
//! solvers", 1992), as CVODE 6.4.1 runs it with `CVodeSetStabLimDet` (cvBDFStab and cvSLdet
//! in cvode.c). At orders 3 to 5 BDF is not A-stable: a lightly damped mode near the
//! imaginary axis makes the step-size controller's steps too long for stability, the
//! error grows, the step shrinks, and the solver pays for the order it keeps. From the
//! scaled derivative norms of the last five steps at one order, STALD estimates the
//! dominant characteristic root of the error's growth; a root above 0.98 lowers the order.
//!
//! Off by default, as in CVODE, also under fhsim's own defaults: measured on the reference
//! problems it changes nothing but the 200-node chain (−14 % steps); on the marine fixtures
//! it saves up to 24 % of the steps on some and costs 25 % on others (the two buoys), and on
//! the lines whose axial modes it is for it recovers little (the WD0050 surge case: 56,257
//! steps at order 5, 48,370 with detection and 9 % more time, 18,527 capped at order 2).
//! What fhsim's defaults do for those is the order cap (`Defaults` in the configuration).

// cvode.c's loops over its 1-based arrays, kept index for index so that the port reads
// against the C line by line.
#![allow(clippy::needless_range_loop)]

use super::state::Core;
use crate::integrate::dq::wrms_norm;

/// cvode.c's TINY.
const TINY: f64 = 1.0e-10;

/// The scaled derivative norms STALD keeps: `ssdat[i][k]`, i = 1 the last step … 5, and
/// k = 1, 2, 3 the norms of the derivatives of order q − 1, q and q + 1 (squared), with
/// CVODE's 1-based indices.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct StabilityData {
    ssdat: [[f64; 4]; 6],
    /// Order reductions STALD made (CVodeGetNumStabLimOrderReds).
    pub(super) reductions: u64,
}

crate::persist_fields!(StabilityData { ssdat, reductions });

impl StabilityData {
    /// CVodeReInit: no data (the count of reductions goes on, as fhsim's counters do across
    /// re-initialisations).
    pub(super) fn reset(&mut self) {
        self.ssdat = [[0.0; 4]; 6];
    }
}

impl Core {
    /// cvBDFStab (cvode.c), after a successful step and `prepare_next_step`: store this
    /// step's norms at order ≥ 3, and when the order is to stay (or fall) and `nscon ≥ q + 5`
    /// steps were taken at it, lower the order if cvSLdet finds a stability violation.
    pub(super) fn bdf_stability(&mut self) {
        let Some(sd) = self.stability.as_mut() else { return };
        let q = self.q;
        if q >= 3 {
            for k in 1..=3 {
                for i in (2..=5).rev() {
                    sd.ssdat[i][k] = sd.ssdat[i - 1][k];
                }
            }
            let factorial: f64 = (1..q).map(|i| i as f64).product();
            let sq = factorial * q as f64 * (q + 1) as f64 * self.acnrm / self.tq[5].max(TINY);
            let n = self.n;
            let sqm1 = factorial * q as f64 * wrms_norm(&self.zn[q * n..(q + 1) * n], &self.ewt);
            let sqm2 = factorial * wrms_norm(&self.zn[(q - 1) * n..q * n], &self.ewt);
            sd.ssdat[1][1] = sqm2 * sqm2;
            sd.ssdat[1][2] = sqm1 * sqm1;
            sd.ssdat[1][3] = sq * sq;
        }
        if self.qprime >= q {
            if q >= 3 && self.nscon >= q as u64 + 5 && sldet(&sd.ssdat, q) > 3 {
                // A stability limit violation (cvSLdet's 4, 5 or 6): lower the order.
                sd.reductions += 1;
                self.qprime = q - 1;
                self.eta = self.etaqm1.min(self.etamax);
                self.eta /= 1.0f64.max(self.h.abs() * self.hmax_inv * self.eta);
                self.hprime = self.h * self.eta;
            }
        } else {
            // The order rises: let it, and count the steps at the new order afresh.
            self.nscon = 0;
        }
    }
}

/// cvSLdet (cvode.c): the dominant characteristic root rr of the scaled derivatives'
/// growth over five steps at order `q`, from the three quartics their ratios satisfy (or,
/// in the normal-matrix case, their common ratio), verified against the root the
/// variances give. Returns 1–3 for a stable root found (normal case, quartic, quartic with
/// Newton correction), 4–6 for the same with rr > 0.98 (a violation), and −1 to −9 when no
/// root could be found (the cases cvode.c lists).
fn sldet(ssdat: &[[f64; 4]; 6], q: usize) -> i32 {
    // Cutoffs and tolerances of cvSLdet.
    const RRCUT: f64 = 0.98;
    const VRRTOL: f64 = 1.0e-4;
    const VRRT2: f64 = 5.0e-4;
    const SQTOL: f64 = 1.0e-3;
    const RRTOL: f64 = 1.0e-2;

    let mut rat = [[0.0f64; 4]; 5];
    let (mut rav, mut smax, mut ssmax, mut vrat) = ([0.0f64; 4], [0.0f64; 4], [0.0f64; 4], [0.0f64; 5]);
    let mut qc = [[0.0f64; 4]; 6];
    for k in 1..=3 {
        let mut smink = ssdat[1][k];
        let mut smaxk = 0.0f64;
        for row in &ssdat[1..=5] {
            smink = smink.min(row[k]);
            smaxk = smaxk.max(row[k]);
        }
        if smink < TINY * smaxk {
            return -1;
        }
        smax[k] = smaxk;
        ssmax[k] = smaxk * smaxk;
        let (mut sumrat, mut sumrsq) = (0.0, 0.0);
        for i in 1..=4 {
            rat[i][k] = ssdat[i][k] / ssdat[i + 1][k];
            sumrat += rat[i][k];
            sumrsq += rat[i][k] * rat[i][k];
        }
        rav[k] = 0.25 * sumrat;
        vrat[k] = (0.25 * sumrsq - rav[k] * rav[k]).abs();
        qc[5][k] = ssdat[1][k] * ssdat[3][k] - ssdat[2][k] * ssdat[2][k];
        qc[4][k] = ssdat[2][k] * ssdat[3][k] - ssdat[1][k] * ssdat[4][k];
        qc[3][k] = 0.0;
        qc[2][k] = ssdat[2][k] * ssdat[5][k] - ssdat[3][k] * ssdat[4][k];
        qc[1][k] = ssdat[4][k] * ssdat[4][k] - ssdat[3][k] * ssdat[5][k];
    }
    let vmin = vrat[1].min(vrat[2].min(vrat[3]));
    let vmax = vrat[1].max(vrat[2].max(vrat[3]));
    let (rr, kflag) = if vmin < VRRTOL * VRRTOL {
        // The normal or nearly normal matrix case: a common ratio.
        if vmax > VRRT2 * VRRT2 {
            return -2;
        }
        let rr = (rav[1] + rav[2] + rav[3]) / 3.0;
        let drrmax = (1..=3).map(|k| (rav[k] - rr).abs()).fold(0.0, f64::max);
        if drrmax > VRRT2 {
            return -3;
        }
        (rr, 1)
    } else {
        match quartic_root(&qc, &ssmax, SQTOL) {
            Ok(found) => found,
            Err(flag) => return flag,
        }
    };
    // Given rr, the variances sigsq[k], and rr again from them.
    let mut sigsq = [0.0f64; 4];
    for k in 1..=3 {
        let rsa = ssdat[1][k];
        let rsb = ssdat[2][k] * rr;
        let rsc = ssdat[3][k] * rr * rr;
        let rsd = ssdat[4][k] * rr * rr * rr;
        let (rd1a, rd1b, rd1c) = (rsa - rsb, rsb - rsc, rsc - rsd);
        let (rd2a, rd2b) = (rd1a - rd1b, rd1b - rd1c);
        let rd3a = rd2a - rd2b;
        if rd1b.abs() < TINY * smax[k] {
            return -7;
        }
        let cest1 = -rd3a / rd1b;
        if !(TINY..=4.0).contains(&cest1) {
            return -7;
        }
        let corr1 = (rd2b / cest1) / (rr * rr);
        sigsq[k] = ssdat[3][k] + corr1;
    }
    if sigsq[2] < TINY {
        return -8;
    }
    let (ratp, ratm) = (sigsq[3] / sigsq[2], sigsq[1] / sigsq[2]);
    let qf = q as f64;
    let qfac1 = 0.25 * (qf * qf - 1.0);
    let qfac2 = 2.0 / (qf - 1.0);
    let bb = ratp * ratm - 1.0 - qfac1 * ratp;
    let tem = 1.0 - qfac2 * bb;
    if tem.abs() < TINY {
        return -8;
    }
    let rrb = 1.0 / tem;
    if (rrb - rr).abs() > RRTOL {
        return -9;
    }
    if rr > RRCUT {
        kflag + 3
    } else {
        kflag
    }
}

/// cvSLdet's quartic case: eliminate between the three quartics for rr, then up to three
/// Newton corrections; (rr, 2 or 3) or cvSLdet's negative flag.
fn quartic_root(qc: &[[f64; 4]; 6], ssmax: &[f64; 4], sqtol: f64) -> Result<(f64, i32), i32> {
    let mut qco = *qc;
    if qco[1][1].abs() < TINY * ssmax[1] {
        return Err(-4);
    }
    for k in [2, 3] {
        let tem = qco[1][k] / qco[1][1];
        for i in 2..=5 {
            qco[i][k] -= tem * qco[i][1];
        }
        qco[1][k] = 0.0;
    }
    if qco[2][2].abs() < TINY * ssmax[2] {
        return Err(-4);
    }
    let tem = qco[2][3] / qco[2][2];
    for i in 3..=5 {
        qco[i][3] -= tem * qco[i][2];
    }
    if qco[4][3].abs() < TINY * ssmax[3] {
        return Err(-4);
    }
    let mut rr = -qco[5][3] / qco[4][3];
    if !(TINY..=100.0).contains(&rr) {
        return Err(-5);
    }
    let quartic = |j: usize, s: f64| qc[5][j] + s * (qc[4][j] + s * s * (qc[2][j] + s * qc[1][j]));
    let mut qkr = [0.0f64; 4];
    for k in 1..=3 {
        qkr[k] = quartic(k, rr);
    }
    let sqmax = (1..=3).map(|k| qkr[k].abs() / ssmax[k]).fold(0.0, f64::max);
    if sqmax < sqtol {
        return Ok((rr, 2));
    }
    let mut sqmin = f64::INFINITY;
    for _ in 0..3 {
        let mut rrc = [0.0f64; 4];
        for k in 1..=3 {
            let qp = qc[4][k] + rr * rr * (3.0 * qc[2][k] + rr * 4.0 * qc[1][k]);
            let drr = if qp.abs() > TINY * ssmax[k] { -qkr[k] / qp } else { 0.0 };
            rrc[k] = rr + drr;
        }
        let mut qjk = [[0.0f64; 4]; 4];
        let mut sqmx = [0.0f64; 4];
        for k in 1..=3 {
            let s = rrc[k];
            let mut sqmaxk = 0.0f64;
            for j in 1..=3 {
                qjk[j][k] = quartic(j, s);
                sqmaxk = sqmaxk.max(qjk[j][k].abs() / ssmax[j]);
            }
            sqmx[k] = sqmaxk;
        }
        // The candidate with the smallest residual (cvode.c starts from sqmx[1] + 1 and
        // keeps kmin = 0 if none is smaller, which cannot happen for finite residuals).
        sqmin = sqmx[1] + 1.0;
        let mut kmin = 0;
        for k in 1..=3 {
            if sqmx[k] < sqmin {
                kmin = k;
                sqmin = sqmx[k];
            }
        }
        rr = rrc[kmin];
        if sqmin < sqtol {
            return Ok((rr, 3));
        }
        for j in 1..=3 {
            qkr[j] = qjk[j][kmin];
        }
    }
    if sqmin > sqtol {
        Err(-6)
    } else {
        Ok((rr, 3))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Norms that grow by a common ratio r from step to step (ssdat[i] = c r^{−i}, i back
    /// in time): the normal-matrix case gives rr = r, a violation above 0.98.
    fn geometric(r: f64) -> [[f64; 4]; 6] {
        let mut s = [[0.0; 4]; 6];
        for (i, row) in s.iter_mut().enumerate().skip(1) {
            for (k, v) in row.iter_mut().enumerate().skip(1) {
                *v = (k as f64) * r.powi(-(i as i32));
            }
        }
        s
    }

    #[test]
    fn a_common_ratio_is_the_characteristic_root() {
        // A ratio exactly the same for all three norms leaves sigsq's corrections 0/0
        // (rd1b = 0 when rr is exact): cvSLdet's −7, as in CVODE.
        assert_eq!(sldet(&geometric(1.0), 3), -7);
        // Norms steady to 5e-5 but with a growth unequal between k: inconsistent (−3 or −2).
        let mut s = geometric(1.0);
        s[1][1] *= 1.01;
        assert!(sldet(&s, 4) < 0);
        // Too small a minimum against the maximum: −1.
        let mut z = geometric(1.0);
        z[3][2] = 0.0;
        assert_eq!(sldet(&z, 3), -1);
    }
}
