//! CVODE's optional inputs with SUNDIALS 6.4.1's defaults, in one place, and their
//! validation against CVODE's ranges.

use super::Q_MAX;
use crate::integrate::linsys::JacobianSource;
use crate::integrate::options::{opt_err, Family, OptionError, StepBounds};
use crate::integrate::AbsTol;

/// The nonlinear iteration (`NonlinearSolver`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NonlinearKind {
    /// Newton iteration over the configured linear solver (SUNNonlinSol_Newton, CVODE's
    /// default).
    #[default]
    Newton,
    /// Anderson-accelerated fixed-point iteration, no linear solver (SUNNonlinSol_FixedPoint).
    FixedPoint,
}

/// CVODE's optional inputs. `Default` gives SUNDIALS 6.4.1's defaults (except `max_steps`,
/// whose CVODE default 500 is per `CVode` call; here it is per `advance` call too).
#[derive(Clone, Debug, PartialEq)]
pub struct BdfOptions {
    /// Relative tolerance (`<Tolerances RelTol>`, CVodeSStolerances' `reltol`).
    pub rtol: f64,
    /// Absolute tolerance, one value or one per state (`<Tolerances AbsTol>`,
    /// CVodeSStolerances / CVodeSVtolerances).
    pub atol: AbsTol,
    /// CVodeSetMaxOrd (1..=5).
    pub max_order: usize,
    /// CVodeSetMaxNumSteps (per advance call; 0 = no limit).
    pub max_steps: u64,
    /// CVodeSetInitStep (None = cvHin estimate).
    pub h0: Option<f64>,
    /// CVodeSetMinStep.
    pub h_min: f64,
    /// CVodeSetMaxStep (None or ∞ = no limit).
    pub h_max: Option<f64>,
    /// CVodeSetMaxNonlinIters.
    pub max_nonlin_iters: usize,
    /// CVodeSetNonlinConvCoef.
    pub nonlin_conv_coef: f64,
    /// CVodeSetMaxErrTestFails.
    pub max_err_test_fails: u32,
    /// CVodeSetMaxConvFails.
    pub max_conv_fails: u32,
    /// CVodeSetMaxStepsBetweenJac (msbj).
    pub max_steps_between_jac: u64,
    /// CVodeSetLSetupFrequency (msbp).
    pub lsetup_frequency: u64,
    /// CVodeSetDeltaGammaMaxLSetup (dgmax).
    pub delta_gamma_max_lsetup: f64,
    /// CVodeSetEpsLin.
    pub eps_lin: f64,
    /// Anderson depth of the fixed-point iteration.
    pub fixed_point_depth: usize,
    /// The nonlinear iteration (CVodeSetNonlinearSolver).
    pub nonlinear: NonlinearKind,
    /// Where J comes from (CVodeSetJacFn, or one of CVODE's difference quotients).
    pub jacobian: JacobianSource,
    /// The `pow` of the step-size and order selection (the portable one unless a test
    /// reproduces a run of CVODE on the platform's).
    pub pow: crate::math::Pow,
    /// CVodeSetStabLimDet: stability limit detection at orders 3 to 5 (off in CVODE).
    pub stability_limit_detection: bool,
}

impl Default for BdfOptions {
    fn default() -> Self {
        BdfOptions {
            rtol: 1e-6,
            atol: AbsTol::Scalar(1e-10),
            max_order: Q_MAX,
            max_steps: 500,
            h0: None,
            h_min: 0.0,
            h_max: None,
            max_nonlin_iters: 3,
            nonlin_conv_coef: 0.1,
            max_err_test_fails: 7,
            max_conv_fails: 10,
            max_steps_between_jac: 51,
            lsetup_frequency: 20,
            delta_gamma_max_lsetup: 0.3,
            eps_lin: 0.05,
            fixed_point_depth: 0,
            nonlinear: NonlinearKind::Newton,
            jacobian: JacobianSource::Analytical,
            pow: crate::math::Pow::Portable,
            stability_limit_detection: false,
        }
    }
}

impl BdfOptions {
    /// Checks every option against CVODE's ranges for a run of `n` states from `(t0, y0)` to
    /// `t_stop`; gives the absolute tolerance per state and the step bounds.
    pub fn validate(&self, n: usize, y0: &[f64], t0: f64, t_stop: f64) -> Result<(Vec<f64>, StepBounds), OptionError> {
        let o = self;
        let atol = crate::integrate::checked_tolerances(n, y0, o.rtol, &o.atol).map_err(|(k, r)| opt_err(k, r))?;
        if !(1..=Q_MAX).contains(&o.max_order) {
            return Err(opt_err("CVodeSetMaxOrd", format!("{} is not in 1..=5", o.max_order)));
        }
        let bounds = StepBounds::validate(Family::Cvode, t0, t_stop, o.h0, o.h_min, o.h_max)?;
        if o.max_nonlin_iters == 0 {
            return Err(opt_err("CVodeSetMaxNonlinIters", "must be ≥ 1"));
        }
        if o.nonlin_conv_coef.is_nan() || o.nonlin_conv_coef <= 0.0 {
            return Err(opt_err("CVodeSetNonlinConvCoef", "must be > 0"));
        }
        if o.max_err_test_fails == 0 || o.max_conv_fails == 0 {
            return Err(opt_err("CVodeSetMaxErrTestFails/MaxConvFails", "must be ≥ 1"));
        }
        if o.max_steps_between_jac == 0 || o.lsetup_frequency == 0 {
            return Err(opt_err("CVodeSetMaxStepsBetweenJac/LSetupFrequency", "must be ≥ 1"));
        }
        if o.delta_gamma_max_lsetup.is_nan()
            || o.delta_gamma_max_lsetup <= 0.0
            || o.eps_lin.is_nan()
            || o.eps_lin <= 0.0
        {
            return Err(opt_err("CVodeSetDeltaGammaMaxLSetup/EpsLin", "must be > 0"));
        }
        Ok((atol, bounds))
    }
}
