//! Stability limit detection against CVODE 6.4.1 on the driven stiff oscillator
//! (`fixtures/reference_runs/harness/cvode_stald.c`, whose output the constants below are):
//! with SUNDIALS' dense LU and the platform's `pow`, every counter, the order reductions
//! included, is CVODE's, with detection off and on; the final state agrees with the steady
//! response to the tolerance.

use super::*;
use crate::integrate::problems::DrivenOscillator;
use crate::linalg::sundials_dense::SundialsDenseSolver as Dense;

/// `cvode_stald` against libsundials-cvode6 6.4.1: steps, nfe, nje, nlu, nni, ncfn, netf,
/// and the order reductions (CVodeGetNumStabLimOrderReds).
const OFF: [u64; 8] = [32593, 41227, 559, 4384, 41224, 0, 2001, 0];
const ON: [u64; 8] = [43276, 58388, 766, 7792, 58385, 0, 3334, 1009];

#[test]
fn stability_limit_detection_is_cvodes_step_for_step() {
    for (on, cvode) in [(false, OFF), (true, ON)] {
        let o = BdfOptions { stability_limit_detection: on, ..opts(1e-6, AbsTol::Scalar(1e-8)) };
        let mut sys = DrivenOscillator::default();
        let t_final = DrivenOscillator::T_FINAL;
        let linear = BdfLinear::Direct(Box::new(Dense::new(2)));
        let mut bdf = Bdf::new(&mut sys, 0.0, &DrivenOscillator::y0(), t_final, o, linear).unwrap();
        let mut y = vec![0.0; 2];
        advance(&mut bdf, &mut sys, t_final, &mut y).unwrap();
        let s = bdf.stats();
        let ours = [
            s.steps,
            s.rhs_evals - s.rhs_evals_jac,
            s.jac_evals,
            s.lin_setups,
            s.newton_iters,
            s.newton_conv_fails,
            s.err_test_fails,
            s.stability_order_reductions,
        ];
        assert_eq!(ours, cvode, "detection {on}: (steps, nfe, nje, nlu, nni, ncfn, netf, nor)");
        let exact = DrivenOscillator::steady(t_final);
        assert!((y[0] - exact[0]).abs() < 1e-5 && (y[1] - exact[1]).abs() < 1e-3, "{y:?} against {exact:?}");
    }
}
