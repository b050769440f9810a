//! Newton iteration, following SUNDIALS' `sunnonlinsol_newton.c`: residual, (optional) linear
//! setup, then `δ = −M⁻¹F`, `ycor += δ`, convergence test; on a recoverable failure with a
//! stale Jacobian, one retry with `jbad = true`.

use super::{ConvTest, NlsError, NonlinearSystem, SysFail};

/// The Newton solver's settings (SUNNonlinSolSetMaxIters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonParams {
    /// Iterations per solve (CVODE's default `maxcor` = 3).
    pub max_iters: usize,
}

impl Default for NewtonParams {
    fn default() -> Self {
        NewtonParams { max_iters: 3 }
    }
}

/// A Newton solver with its work vectors allocated once.
pub struct Newton {
    params: NewtonParams,
    r: Vec<f64>,
    delta: Vec<f64>,
    y0: Vec<f64>,
    /// Iterations over all solves.
    pub iters: u64,
    /// Solves that failed to converge.
    pub conv_fails: u64,
    /// Iterations of the last solve.
    pub last_iters: usize,
}

// Its vectors are written before they are read within each solve.
crate::persist_fields!(Newton { iters, conv_fails, last_iters });

impl Newton {
    /// A solver for systems of size `n`.
    pub fn new(n: usize, params: NewtonParams) -> Self {
        Newton {
            params,
            r: vec![0.0; n],
            delta: vec![0.0; n],
            y0: vec![0.0; n],
            iters: 0,
            conv_fails: 0,
            last_iters: 0,
        }
    }

    /// The current settings.
    pub fn params(&self) -> NewtonParams {
        self.params
    }

    /// Set the iterations per solve (at least 1).
    pub fn set_max_iters(&mut self, m: usize) {
        self.params.max_iters = m.max(1);
    }

    /// Solve `F(ycor) = 0` starting from the `ycor` given. `call_lsetup` asks for a linear
    /// setup before the first iteration.
    pub fn solve(
        &mut self,
        sys: &mut dyn NonlinearSystem,
        ycor: &mut [f64],
        mut call_lsetup: bool,
    ) -> Result<(), NlsError> {
        self.y0.copy_from_slice(ycor);
        let mut jbad = false;
        loop {
            ycor.copy_from_slice(&self.y0);
            // None until lsetup ran in this attempt.
            let mut jcur = None;
            let attempt = self.attempt(sys, ycor, &mut call_lsetup, jbad, &mut jcur);
            // A retry that failed before reaching its setup (e.g. the residual itself
            // failed) would fail the same way again: stop instead of looping.
            let retry = match jcur {
                Some(current) => !current,
                None => !jbad,
            };
            match attempt {
                Ok(()) => return Ok(()),
                // A stale Jacobian may be the cause: refresh it and start over.
                Err(NlsError::ConvergenceFailure | NlsError::Recoverable(_)) if retry && sys.has_lsetup() => {
                    jbad = true;
                    call_lsetup = true;
                }
                Err(e) => {
                    self.conv_fails += 1;
                    return Err(e);
                }
            }
        }
    }

    fn attempt(
        &mut self,
        sys: &mut dyn NonlinearSystem,
        ycor: &mut [f64],
        call_lsetup: &mut bool,
        jbad: bool,
        jcur: &mut Option<bool>,
    ) -> Result<(), NlsError> {
        self.last_iters = 0;
        sys.residual(ycor, &mut self.r).map_err(nls_error)?;
        if *call_lsetup {
            // A failed setup after a bad-J retry is not retried again.
            *jcur = Some(jbad);
            *jcur = Some(sys.lsetup(jbad).map_err(nls_error)?);
            *call_lsetup = false;
        }
        let mut m = 0;
        loop {
            // Counted before the linear solve, as sunnonlinsol_newton.c does (an iteration
            // whose linear solve fails still counts).
            self.iters += 1;
            self.last_iters += 1;
            for (d, r) in self.delta.iter_mut().zip(&self.r) {
                *d = -r;
            }
            sys.lsolve(&mut self.delta).map_err(nls_error)?;
            for (y, d) in ycor.iter_mut().zip(&self.delta) {
                *y += d;
            }
            match sys.conv_test(m, ycor, &self.delta) {
                ConvTest::Converged => return Ok(()),
                ConvTest::Diverged => return Err(NlsError::ConvergenceFailure),
                ConvTest::Continue => {}
            }
            m += 1;
            if m >= self.params.max_iters {
                return Err(NlsError::ConvergenceFailure);
            }
            sys.residual(ycor, &mut self.r).map_err(nls_error)?;
        }
    }
}

fn nls_error(f: SysFail) -> NlsError {
    match f {
        SysFail::Recoverable(m) => NlsError::Recoverable(m),
        SysFail::Fatal(m) => NlsError::Fatal(m),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// F(y) = y² − 2 (scalar), exact derivative: Newton converges to √2 quadratically.
    struct Sqrt2 {
        y_pred: f64,
        deriv: f64,
        setups: usize,
    }
    impl NonlinearSystem for Sqrt2 {
        fn residual(&mut self, ycor: &[f64], r: &mut [f64]) -> Result<(), SysFail> {
            let y = self.y_pred + ycor[0];
            r[0] = y * y - 2.0;
            self.deriv = 2.0 * y;
            Ok(())
        }
        fn lsetup(&mut self, _jbad: bool) -> Result<bool, SysFail> {
            self.setups += 1;
            Ok(true)
        }
        fn lsolve(&mut self, b: &mut [f64]) -> Result<(), SysFail> {
            b[0] /= self.deriv;
            Ok(())
        }
        fn conv_test(&mut self, _m: usize, _y: &[f64], d: &[f64]) -> ConvTest {
            if d[0].abs() < 1e-14 {
                ConvTest::Converged
            } else {
                ConvTest::Continue
            }
        }
    }

    #[test]
    fn newton_finds_sqrt2() {
        let mut sys = Sqrt2 { y_pred: 1.0, deriv: 0.0, setups: 0 };
        let mut nls = Newton::new(1, NewtonParams { max_iters: 10 });
        let mut ycor = [0.0];
        nls.solve(&mut sys, &mut ycor, true).unwrap();
        assert!((1.0 + ycor[0] - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(sys.setups, 1);
        assert!(nls.last_iters <= 6);
    }

    #[test]
    fn too_few_iterations_is_a_convergence_failure() {
        let mut sys = Sqrt2 { y_pred: 10.0, deriv: 0.0, setups: 0 };
        let mut nls = Newton::new(1, NewtonParams { max_iters: 2 });
        let mut ycor = [0.0];
        assert_eq!(nls.solve(&mut sys, &mut ycor, true), Err(NlsError::ConvergenceFailure));
        assert_eq!(nls.conv_fails, 1);
    }
}
