//! Anderson-accelerated fixed-point iteration, following SUNDIALS'
//! `sunnonlinsol_fixedpoint.c` (`SUNNonlinSolSolve_FixedPoint`, `AndersonAccelerate`).
//!
//! The solver sees the same [`NonlinearSystem`] as Newton: the fixed-point map is
//! `G(ycor) = ycor − F(ycor)`, which for CVODE's residual `F = ycor + rl1·zn1 − γ f` is
//! exactly `cvNlsFPFunction` (`rl1·(h f − zn1)`). No linear setup or solve is used.
//! Depth `m = 0` is the plain fixed-point iteration; the acceleration history restarts at
//! every solve, as in SUNDIALS (it is indexed by the iteration of the current solve).

use super::{ConvTest, NlsError, NonlinearSystem, SysFail};

/// The fixed-point solver's settings (SUNNonlinSolSetMaxIters, SUNNonlinSol_FixedPoint's `m`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedPointParams {
    /// Iterations per solve (CVODE's default `maxcor` = 3).
    pub max_iters: usize,
    /// Anderson depth `m` (0 = no acceleration).
    pub depth: usize,
}

impl Default for FixedPointParams {
    fn default() -> Self {
        FixedPointParams { max_iters: 3, depth: 0 }
    }
}

/// A fixed-point solver with its work vectors allocated once.
pub struct FixedPoint {
    params: FixedPointParams,
    /// `G(ycor)`.
    gy: Vec<f64>,
    yprev: Vec<f64>,
    delta: Vec<f64>,
    // Anderson acceleration data (SUNDIALS names).
    fv: Vec<f64>,
    gold: Vec<f64>,
    fold: Vec<f64>,
    vtemp: Vec<f64>,
    df: Vec<Vec<f64>>,
    dg: Vec<Vec<f64>>,
    q: Vec<Vec<f64>>,
    /// R of the QR factorization of the df matrix, column-major `R[j*m + i]`.
    r: Vec<f64>,
    gamma: Vec<f64>,
    imap: Vec<usize>,
    /// Iterations over all solves.
    pub iters: u64,
    /// Solves that failed to converge.
    pub conv_fails: u64,
    /// Iterations of the last solve.
    pub last_iters: usize,
}

crate::persist_fields!(FixedPoint {
    gy,
    yprev,
    delta,
    fv,
    gold,
    fold,
    vtemp,
    df,
    dg,
    q,
    r,
    gamma,
    imap,
    iters,
    conv_fails,
    last_iters
});

impl FixedPoint {
    /// A solver for systems of size `n`, with the Anderson work space for `params.depth`.
    pub fn new(n: usize, params: FixedPointParams) -> Self {
        let m = params.depth;
        FixedPoint {
            params,
            gy: vec![0.0; n],
            yprev: vec![0.0; n],
            delta: vec![0.0; n],
            fv: vec![0.0; n],
            gold: vec![0.0; n],
            fold: vec![0.0; n],
            vtemp: vec![0.0; n],
            df: vec![vec![0.0; n]; m],
            dg: vec![vec![0.0; n]; m],
            q: vec![vec![0.0; n]; m],
            r: vec![0.0; m * m],
            gamma: vec![0.0; m],
            imap: vec![0; m],
            iters: 0,
            conv_fails: 0,
            last_iters: 0,
        }
    }

    /// The settings it was built with.
    pub fn params(&self) -> FixedPointParams {
        self.params
    }

    /// Solve `ycor = G(ycor)` (i.e. `F(ycor) = 0`) starting from the `ycor` given.
    pub fn solve(&mut self, sys: &mut dyn NonlinearSystem, ycor: &mut [f64]) -> Result<(), NlsError> {
        self.last_iters = 0;
        for iter in 0..self.params.max_iters {
            self.yprev.copy_from_slice(ycor);
            // gy = G(ycor) = ycor − F(ycor)
            if let Err(e) = sys.residual(ycor, &mut self.gy) {
                self.conv_fails += 1;
                return Err(match e {
                    SysFail::Recoverable(m) => NlsError::Recoverable(m),
                    SysFail::Fatal(m) => NlsError::Fatal(m),
                });
            }
            for (g, y) in self.gy.iter_mut().zip(ycor.iter()) {
                *g = y - *g;
            }
            if self.params.depth == 0 {
                ycor.copy_from_slice(&self.gy);
            } else {
                self.anderson(ycor, iter);
            }
            self.iters += 1;
            self.last_iters += 1;
            for ((d, y), p) in self.delta.iter_mut().zip(ycor.iter()).zip(&self.yprev) {
                *d = y - p;
            }
            match sys.conv_test(iter, ycor, &self.delta) {
                ConvTest::Converged => return Ok(()),
                ConvTest::Continue => {}
                ConvTest::Diverged => {
                    self.conv_fails += 1;
                    return Err(NlsError::ConvergenceFailure);
                }
            }
        }
        self.conv_fails += 1;
        Err(NlsError::ConvergenceFailure)
    }

    /// `AndersonAccelerate` of `sunnonlinsol_fixedpoint.c`: `x` holds the iterate on entry
    /// (as `yprev`) and the accelerated update on return; `self.gy` holds `G(x)`.
    fn anderson(&mut self, x: &mut [f64], iter: usize) {
        let maa = self.params.depth;
        let n = x.len();
        for v in self.imap.iter_mut() {
            *v = 0;
        }
        let i_pt = if iter == 0 { 0 } else { (iter - 1) % maa };
        for i in 0..n {
            self.fv[i] = self.gy[i] - self.yprev[i];
        }
        if iter > 0 {
            for i in 0..n {
                self.dg[i_pt][i] = self.gy[i] - self.gold[i];
                self.df[i_pt][i] = self.fv[i] - self.fold[i];
            }
        }
        self.gold.copy_from_slice(&self.gy);
        self.fold.copy_from_slice(&self.fv);
        if iter == 0 {
            x.copy_from_slice(&self.gy);
            return;
        }
        let r = &mut self.r;
        if iter == 1 {
            r[0] = dot(&self.df[i_pt], &self.df[i_pt]).sqrt();
            let inv = 1.0 / r[0];
            for i in 0..n {
                self.q[i_pt][i] = self.df[i_pt][i] * inv;
            }
            self.imap[0] = 0;
        } else if iter <= maa {
            self.vtemp.copy_from_slice(&self.df[i_pt]);
            for j in 0..iter - 1 {
                self.imap[j] = j;
                let rij = dot(&self.q[j], &self.vtemp);
                r[(iter - 1) * maa + j] = rij;
                for i in 0..n {
                    self.vtemp[i] -= rij * self.q[j][i];
                }
            }
            let rnorm = dot(&self.vtemp, &self.vtemp).sqrt();
            r[(iter - 1) * maa + iter - 1] = rnorm;
            let scale = if rnorm == 0.0 { 0.0 } else { 1.0 / rnorm };
            for i in 0..n {
                self.q[i_pt][i] = self.vtemp[i] * scale;
            }
            self.imap[iter - 1] = iter - 1;
        } else {
            // Delete the left-most column from the QR factorization (Givens rotations).
            for i in 0..maa - 1 {
                let a = r[(i + 1) * maa + i];
                let b = r[(i + 1) * maa + i + 1];
                let rtemp = (a * a + b * b).sqrt();
                let c = a / rtemp;
                let s = b / rtemp;
                r[(i + 1) * maa + i] = rtemp;
                r[(i + 1) * maa + i + 1] = 0.0;
                for j in i + 2..maa {
                    let a = r[j * maa + i];
                    let b = r[j * maa + i + 1];
                    let rt = c * a + s * b;
                    r[j * maa + i + 1] = -s * a + c * b;
                    r[j * maa + i] = rt;
                }
                for k in 0..n {
                    let qi = self.q[i][k];
                    let qi1 = self.q[i + 1][k];
                    self.q[i][k] = c * qi + s * qi1;
                    self.q[i + 1][k] = -s * qi + c * qi1;
                }
            }
            for i in 1..maa {
                for j in 0..maa - 1 {
                    r[(i - 1) * maa + j] = r[i * maa + j];
                }
            }
            self.vtemp.copy_from_slice(&self.df[i_pt]);
            for j in 0..maa - 1 {
                let rij = dot(&self.q[j], &self.vtemp);
                r[(maa - 1) * maa + j] = rij;
                for k in 0..n {
                    self.vtemp[k] -= rij * self.q[j][k];
                }
            }
            let rnorm = dot(&self.vtemp, &self.vtemp).sqrt();
            r[(maa - 1) * maa + maa - 1] = rnorm;
            for k in 0..n {
                self.q[maa - 1][k] = self.vtemp[k] / rnorm;
            }
            let mut j = 0;
            for i in i_pt + 1..maa {
                self.imap[j] = i;
                j += 1;
            }
            for i in 0..=i_pt {
                self.imap[j] = i;
                j += 1;
            }
        }
        // Least-squares problem: gamma = R⁻¹ Qᵀ fv, then x = gy − Σ gamma_i dg_imap(i).
        let laa = iter.min(maa);
        for i in 0..laa {
            self.gamma[i] = dot(&self.fv, &self.q[i]);
        }
        x.copy_from_slice(&self.gy);
        for i in (0..laa).rev() {
            let mut g = self.gamma[i];
            for j in i + 1..laa {
                g -= r[j * maa + i] * self.gamma[j];
            }
            g /= r[i * maa + i];
            self.gamma[i] = g;
            let dgi = &self.dg[self.imap[i]];
            for k in 0..n {
                x[k] -= g * dgi[k];
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// F(y) = y − cos(y) componentwise-coupled linear map: y = A y + b with ‖A‖ < 1.
    struct Contraction {
        a: [[f64; 3]; 3],
        b: [f64; 3],
        tol: f64,
    }
    impl NonlinearSystem for Contraction {
        fn residual(&mut self, y: &[f64], r: &mut [f64]) -> Result<(), SysFail> {
            for i in 0..3 {
                let g: f64 = (0..3).map(|j| self.a[i][j] * y[j]).sum::<f64>() + self.b[i];
                r[i] = y[i] - g;
            }
            Ok(())
        }
        fn lsetup(&mut self, _jbad: bool) -> Result<bool, SysFail> {
            unreachable!("fixed point never calls lsetup")
        }
        fn lsolve(&mut self, _b: &mut [f64]) -> Result<(), SysFail> {
            unreachable!("fixed point never calls lsolve")
        }
        fn conv_test(&mut self, _m: usize, _y: &[f64], d: &[f64]) -> ConvTest {
            if d.iter().map(|x| x.abs()).fold(0.0, f64::max) < self.tol {
                ConvTest::Converged
            } else {
                ConvTest::Continue
            }
        }
    }

    fn exact(sys: &Contraction) -> [f64; 3] {
        // Solve (I − A) y = b by Gaussian elimination (3×3).
        let mut m = [[0.0; 4]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = if i == j { 1.0 } else { 0.0 } - sys.a[i][j];
            }
            m[i][3] = sys.b[i];
        }
        for k in 0..3 {
            for i in k + 1..3 {
                let f = m[i][k] / m[k][k];
                for j in k..4 {
                    m[i][j] -= f * m[k][j];
                }
            }
        }
        let mut y = [0.0; 3];
        for i in (0..3).rev() {
            let mut s = m[i][3];
            for j in i + 1..3 {
                s -= m[i][j] * y[j];
            }
            y[i] = s / m[i][i];
        }
        y
    }

    fn problem() -> Contraction {
        Contraction { a: [[0.5, 0.2, 0.1], [-0.1, 0.6, 0.2], [0.2, -0.3, 0.4]], b: [1.0, -2.0, 0.5], tol: 1e-12 }
    }

    #[test]
    fn plain_fixed_point_converges_to_the_fixed_point() {
        let mut sys = problem();
        let y_ref = exact(&sys);
        let mut fp = FixedPoint::new(3, FixedPointParams { max_iters: 500, depth: 0 });
        let mut y = [0.0; 3];
        fp.solve(&mut sys, &mut y).unwrap();
        for i in 0..3 {
            assert!((y[i] - y_ref[i]).abs() < 1e-10, "{y:?} vs {y_ref:?}");
        }
    }

    #[test]
    fn anderson_acceleration_converges_faster() {
        let mut sys = problem();
        let y_ref = exact(&sys);
        let mut plain = FixedPoint::new(3, FixedPointParams { max_iters: 500, depth: 0 });
        let mut y = [0.0; 3];
        plain.solve(&mut sys, &mut y).unwrap();
        for depth in [1, 2, 3] {
            let mut aa = FixedPoint::new(3, FixedPointParams { max_iters: 500, depth });
            let mut ya = [0.0; 3];
            aa.solve(&mut sys, &mut ya).unwrap();
            for i in 0..3 {
                assert!((ya[i] - y_ref[i]).abs() < 1e-10, "depth {depth}: {ya:?} vs {y_ref:?}");
            }
            assert!(aa.last_iters < plain.last_iters, "depth {depth}: {} vs {}", aa.last_iters, plain.last_iters);
        }
    }

    #[test]
    fn iteration_limit_is_a_convergence_failure() {
        let mut sys = problem();
        let mut fp = FixedPoint::new(3, FixedPointParams { max_iters: 2, depth: 0 });
        let mut y = [0.0; 3];
        assert_eq!(fp.solve(&mut sys, &mut y), Err(NlsError::ConvergenceFailure));
        assert_eq!(fp.conv_fails, 1);
    }
}
