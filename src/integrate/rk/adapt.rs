//! ARKODE's step-size adaptivity (arkode_adapt.c, SUNDIALS 6.4.1 `arkAdapt` and the six
//! controllers; 7.3's Söderlind controllers are the same formulas with exponents
//! 1/(p + 1), which [`AdaptParams::order_offset`] gives).

use super::options::{AdaptParams, Controller};
use crate::integrate::ONEPSM;

/// `1 − 1e-6`, the lower end of the fixed-step window's tolerance (arkode_impl.h, SUNDIALS
/// 6.4.1).
const ONEMSM: f64 = 0.999999;

/// The error and step history of accepted steps.
#[derive(Clone, Copy, Debug)]
pub struct Adapt {
    pub params: AdaptParams,
    /// bias·dsm of the last two accepted steps (1 before there are any).
    ehist: [f64; 2],
    /// The last two accepted step sizes (0 before there are any).
    hhist: [f64; 2],
    /// The order the controller's exponents use (p, or p + 1).
    order: f64,
}

crate::persist_fields!(Adapt { ehist, hhist, order });

/// What `arkAdapt` needs beyond the history.
#[derive(Clone, Copy, Debug)]
pub struct AdaptInput {
    pub h: f64,
    pub dsm: f64,
    /// The step count the Gustafsson controllers see (nst + 1 for an accepted step).
    pub nst: u64,
    pub etamax: f64,
    pub h_min: f64,
    pub hmax_inv: f64,
}

impl Adapt {
    pub fn new(params: AdaptParams, embedding_order: u32) -> Adapt {
        Adapt { params, ehist: [1.0; 2], hhist: [0.0; 2], order: f64::from(embedding_order + params.order_offset) }
    }

    /// The history of a fresh start (after `ARKodeReInit`).
    pub fn reset(&mut self) {
        (self.ehist, self.hhist) = ([1.0; 2], [0.0; 2]);
    }

    /// arkAdapt: the ratio η = h_new/h for an error estimate `dsm` (accepted or not).
    pub fn eta(&self, x: AdaptInput) -> f64 {
        let p = &self.params;
        let h = x.h;
        let k = self.order;
        let floor = p.error_floor;
        let e1 = (p.bias * x.dsm).max(floor);
        let e2 = self.ehist[0].max(floor);
        let e3 = self.ehist[1].max(floor);
        let [k1, k2, k3] = p.gains;
        let pow = |x: f64, y: f64| p.pow.apply(x, y);
        let mut h_acc = match p.controller {
            Controller::Pid => h * pow(e1, -k1 / k) * pow(e2, k2 / k) * pow(e3, -k3 / k),
            Controller::Pi => h * pow(e1, -k1 / k) * pow(e2, k2 / k),
            Controller::I => h * pow(e1, -k1 / k),
            Controller::ExpGus | Controller::ImpGus | Controller::ImExGus if x.nst < 2 => h * pow(e1, -1.0 / k),
            Controller::ExpGus => h * pow(e1, -k1 / k) * pow(e1 / e2, -k2 / k),
            Controller::ImpGus => h * (h / self.hhist[0]) * pow(e1, -k1 / k) * pow(e1 / e2, -k2 / k),
            Controller::ImExGus => {
                // As coded in arkAdaptImExGus: the implicit estimate uses k3 for both exponents.
                let imp = h * (h / self.hhist[0]) * pow(e1, -k3 / k) * pow(e1 / e2, -k3 / k);
                let exp = h * pow(e1, -k1 / k) * pow(e1 / e2, -k2 / k);
                imp.abs().min(exp.abs()) * h.signum()
            }
        };
        let dir = h.signum();
        h_acc *= p.safety;
        h_acc = dir * h_acc.abs().min((x.etamax * h).abs());
        h_acc = dir * h_acc.abs().max((p.min_reduction * h).abs());
        // No explicit stability bound (arkExpStab returns 0: h_cfl = 1e30 |h|).
        if x.dsm <= 1.0
            && h_acc.abs() > (h * p.fixed_lb * ONEMSM).abs()
            && h_acc.abs() < (h * p.fixed_ub * ONEPSM).abs()
        {
            h_acc = h;
        }
        let mut eta = h_acc / h;
        eta = eta.max(x.h_min / h.abs());
        eta / (h.abs() * x.hmax_inv * eta).max(1.0)
    }

    /// arkCompleteStep: record an accepted step.
    pub fn accept(&mut self, h: f64, dsm: f64) {
        self.ehist[1] = self.ehist[0];
        self.ehist[0] = self.params.bias * dsm;
        self.hhist[1] = self.hhist[0];
        self.hhist[0] = h;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(dsm: f64) -> AdaptInput {
        AdaptInput { h: 0.1, dsm, nst: 5, etamax: 20.0, h_min: 0.0, hmax_inv: 0.0 }
    }

    #[test]
    fn i_controller_is_the_classical_formula() {
        let a = Adapt::new(AdaptParams::ARKSTEP_73, 3);
        // h_new = 0.9 h dsm^(−1/4), outside the [1, 1] window.
        let eta = a.eta(input(0.01));
        assert!((eta - 0.9 * 0.01f64.powf(-0.25)).abs() < 1e-14, "{eta}");
    }

    #[test]
    fn pid_uses_the_history_and_the_keep_window() {
        let mut a = Adapt::new(AdaptParams::ARKSTEP_641, 3);
        a.accept(0.1, 0.5);
        a.accept(0.1, 0.25);
        let e = |d: f64| 1.5 * d;
        let expect = 0.96 * e(0.2).powf(-0.58 / 3.0) * e(0.25).powf(0.21 / 3.0) * e(0.5).powf(-0.1 / 3.0);
        let eta = a.eta(input(0.2));
        if (1.0..1.5).contains(&expect) {
            assert_eq!(eta, 1.0);
        } else {
            assert!((eta - expect).abs() < 1e-14, "{eta} vs {expect}");
        }
        // A failed step is never kept and never cut below etamin.
        let eta = a.eta(input(1e6));
        assert!((eta - 0.1).abs() < 1e-15, "{eta}");
    }
}
