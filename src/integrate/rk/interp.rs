//! ARKODE's Hermite interpolant over the last step (arkode_interp.c, SUNDIALS 6.4.1,
//! `arkInterpEvaluate_Hermite` with d = 0): dense output and the stage predictors.
//!
//! With `t = t_new + τ h` (τ ∈ [−1, 0] inside the step), degree 0–3 use y and f at both
//! ends; degree 4 adds f at τ = −1/3 and degree 5 also f at τ = −2/3, each evaluated at the
//! lower-degree interpolant there (so they cost right-hand-side evaluations, which ARKODE
//! counts; the quintic evaluates the quartic twice, as the C code does).

/// The two ends of the last step.
pub struct Hermite {
    pub degree: usize,
    pub yold: Vec<f64>,
    pub fold: Vec<f64>,
    pub told: f64,
    pub tnew: f64,
    /// The step's size (`tnew − told`).
    pub h: f64,
    /// Scratch: f at the interior points and the interpolant's value there.
    fa: Vec<f64>,
    fb: Vec<f64>,
    ytmp: Vec<f64>,
    yquartic: Vec<f64>,
}

crate::persist_fields!(Hermite { degree, yold, fold, told, tnew, h, fa, fb, ytmp, yquartic });

/// The right-hand side the interpolant may need (degree ≥ 4).
pub trait FullRhs {
    fn full_rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), crate::integrate::RhsError>;
}

impl Hermite {
    pub fn new(n: usize, degree: usize) -> Hermite {
        Hermite {
            degree,
            yold: vec![0.0; n],
            fold: vec![0.0; n],
            told: 0.0,
            tnew: 0.0,
            h: 0.0,
            fa: vec![0.0; n],
            fb: vec![0.0; n],
            ytmp: vec![0.0; n],
            yquartic: vec![0.0; n],
        }
    }

    /// arkInterpInit: both ends at (t0, y0, f0).
    pub fn init(&mut self, t0: f64, y0: &[f64], f0: &[f64]) {
        self.yold.copy_from_slice(y0);
        self.fold.copy_from_slice(f0);
        self.told = t0;
        self.tnew = t0;
        self.h = 0.0;
    }

    /// arkInterpUpdate, before y_n and f_n are overwritten: the old end becomes (y_n, f_n).
    pub fn update(&mut self, yn: &[f64], fnow: &[f64], tnew: f64) {
        self.yold.copy_from_slice(yn);
        self.fold.copy_from_slice(fnow);
        self.told = self.tnew;
        self.tnew = tnew;
        self.h = tnew - self.told;
    }

    /// Degree ≤ 3 at τ: no evaluations.
    fn cubic(&self, degree: usize, tau: f64, ynew: &[f64], fnew: &[f64], out: &mut [f64]) {
        let h = self.h;
        let t2 = tau * tau;
        let t3 = t2 * tau;
        match degree {
            0 => {
                for i in 0..out.len() {
                    out[i] = 0.5 * (self.yold[i] + ynew[i]);
                }
            }
            1 => {
                for i in 0..out.len() {
                    out[i] = -tau * self.yold[i] + (1.0 + tau) * ynew[i];
                }
            }
            2 => {
                let (a0, a1, a2) = (t2, 1.0 - t2, h * (t2 + tau));
                for i in 0..out.len() {
                    out[i] = a0 * self.yold[i] + a1 * ynew[i] + a2 * fnew[i];
                }
            }
            _ => {
                let a0 = 3.0 * t2 + 2.0 * t3;
                let a1 = 1.0 - a0;
                let a2 = h * (t2 + t3);
                let a3 = h * (tau + 2.0 * t2 + t3);
                for i in 0..out.len() {
                    out[i] = a0 * self.yold[i] + a1 * ynew[i] + a2 * self.fold[i] + a3 * fnew[i];
                }
            }
        }
    }

    /// fa = f(t_new − h/3, P₃(−1/3)).
    fn eval_fa(&mut self, ynew: &[f64], fnew: &[f64], rhs: &mut dyn FullRhs) -> Result<(), crate::integrate::RhsError> {
        let mut y = std::mem::take(&mut self.ytmp);
        self.cubic(3, -1.0 / 3.0, ynew, fnew, &mut y);
        let r = rhs.full_rhs(self.tnew - self.h / 3.0, &y, &mut self.fa);
        self.ytmp = y;
        r
    }

    fn quartic(&self, tau: f64, ynew: &[f64], fnew: &[f64], out: &mut [f64]) {
        let h = self.h;
        let (t2, t3, t4) = (tau * tau, tau * tau * tau, tau * tau * tau * tau);
        let a0 = -6.0 * t2 - 16.0 * t3 - 9.0 * t4;
        let a1 = 1.0 - a0;
        let a2 = h / 4.0 * (-5.0 * t2 - 14.0 * t3 - 9.0 * t4);
        let a3 = h * (tau + 2.0 * t2 + t3);
        let a4 = h * 27.0 / 4.0 * (-t4 - 2.0 * t3 - t2);
        for i in 0..out.len() {
            out[i] = a0 * self.yold[i] + a1 * ynew[i] + a2 * self.fold[i] + a3 * fnew[i] + a4 * self.fa[i];
        }
    }

    /// The interpolant of degree `min(order, self.degree)` at `t`, with (y_new, f_new) the
    /// current end. Returns the right-hand-side evaluations it spent.
    pub fn evaluate(
        &mut self,
        t: f64,
        order: usize,
        ynew: &[f64],
        fnew: &[f64],
        rhs: &mut dyn FullRhs,
        out: &mut [f64],
    ) -> Result<u64, crate::integrate::RhsError> {
        let degree = order.min(self.degree);
        let tau = if self.h == 0.0 { 0.0 } else { (t - self.tnew) / self.h };
        match degree {
            0..=3 => {
                self.cubic(degree, tau, ynew, fnew, out);
                Ok(0)
            }
            4 => {
                self.eval_fa(ynew, fnew, rhs)?;
                self.quartic(tau, ynew, fnew, out);
                Ok(1)
            }
            _ => {
                // As arkInterpEvaluate_Hermite: fa from P₄(−1/3) (which itself evaluates fa at
                // P₃(−1/3)), fb from P₄(−2/3) (evaluating fa at P₃(−1/3) again).
                // The f at P₄(−1/3) lands in fa and is overwritten when the second quartic
                // re-evaluates fa, so the final combination uses f at P₃(−1/3), as in C.
                let h = self.h;
                let mut y = std::mem::take(&mut self.yquartic);
                self.eval_fa(ynew, fnew, rhs)?;
                self.quartic(-1.0 / 3.0, ynew, fnew, &mut y);
                rhs.full_rhs(self.tnew - h / 3.0, &y, &mut self.fa)?;
                self.eval_fa(ynew, fnew, rhs)?;
                self.quartic(-2.0 / 3.0, ynew, fnew, &mut y);
                let r = rhs.full_rhs(self.tnew - 2.0 * h / 3.0, &y, &mut self.fb);
                self.yquartic = y;
                r?;
                let (t2, t3, t4, t5) =
                    (tau * tau, crate::math::powi(tau, 3), crate::math::powi(tau, 4), crate::math::powi(tau, 5));
                let a0 = 54.0 * t5 + 135.0 * t4 + 110.0 * t3 + 30.0 * t2;
                let a1 = 1.0 - a0;
                let a2 = h / 4.0 * (27.0 * t5 + 63.0 * t4 + 49.0 * t3 + 13.0 * t2);
                let a3 = h / 4.0 * (27.0 * t5 + 72.0 * t4 + 67.0 * t3 + 26.0 * t2 + 4.0 * tau);
                let a4 = h / 4.0 * (81.0 * t5 + 189.0 * t4 + 135.0 * t3 + 27.0 * t2);
                let a5 = h / 4.0 * (81.0 * t5 + 216.0 * t4 + 189.0 * t3 + 54.0 * t2);
                for i in 0..out.len() {
                    out[i] = a0 * self.yold[i]
                        + a1 * ynew[i]
                        + a2 * self.fold[i]
                        + a3 * fnew[i]
                        + a4 * self.fa[i]
                        + a5 * self.fb[i];
                }
                Ok(4)
            }
        }
    }
}
