//! `DENSE` on the SUNDIALS side: SUNDIALS' own dense LU (`sundials_dense.c`, denseGETRF /
//! denseGETRS: column-major, partial pivoting, the same operation order), so that BDF runs
//! have CVODE's round-off and therefore CVODE's step sequence. The Engine's `dense` uses
//! faer's blocked LU instead, which is faster on large matrices but rounds differently —
//! enough to change CVODE's step counts on Robertson.

use super::dense::write_newton_matrix;
use super::{Jacobian, LinearSolver, LinearSolverError, LinearSolverStats, SolverDescription};

/// SUNDIALS' `DENSE` linear solver (SUNDIALS 6.4.1 `SUNLinSol_Dense`): forms `I − γJ` from the
/// dense Jacobian and factorizes it with `denseGETRF`'s operation order.
pub struct SundialsDenseSolver {
    n: usize,
    /// M = I − γJ and then its LU factors, column-major: entry (i, j) at `a[j * n + i]`.
    a: Vec<f64>,
    pivots: Vec<usize>,
    stats: LinearSolverStats,
}

impl SundialsDenseSolver {
    /// The solver for an n×n system (storage allocated once).
    pub fn new(n: usize) -> Self {
        SundialsDenseSolver { n, a: vec![0.0; n * n], pivots: vec![0; n], stats: LinearSolverStats::default() }
    }
}

impl LinearSolver for SundialsDenseSolver {
    fn describe(&self) -> SolverDescription {
        SolverDescription { name: "DENSE".into(), ..Default::default() }
    }

    fn needs_dense_jacobian(&self) -> bool {
        true
    }

    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError> {
        let n = self.n;
        let a = &mut self.a;
        write_newton_matrix(gamma, jac, n, |i, j, v| a[j * n + i] = v);
        if a.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolverError::NotFinite { solver: "DENSE" });
        }
        self.stats.factorizations += 1;
        // denseGETRF: for each column k, pivot on the largest |a_ik|, swap rows, scale the
        // subdiagonal by 1/a_kk, then update the trailing columns.
        for k in 0..n {
            let col = k * n;
            let mut l = k;
            for i in k + 1..n {
                if a[col + i].abs() > a[col + l].abs() {
                    l = i;
                }
            }
            self.pivots[k] = l;
            if a[col + l] == 0.0 {
                // SUNDIALS returns k+1 here: a zero pivot (an exactly singular matrix).
                return Err(LinearSolverError::Singular { solver: "DENSE", row: k, pivot: 0.0 });
            }
            if l != k {
                for j in 0..n {
                    a.swap(j * n + l, j * n + k);
                }
            }
            let mult = 1.0 / a[col + k];
            for i in k + 1..n {
                a[col + i] *= mult;
            }
            for j in k + 1..n {
                let akj = a[j * n + k];
                if akj != 0.0 {
                    for i in k + 1..n {
                        a[j * n + i] -= akj * a[col + i];
                    }
                }
            }
        }
        Ok(())
    }

    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError> {
        let n = self.n;
        let a = &self.a;
        self.stats.solves += 1;
        // denseGETRS: permute, forward solve with unit L, back solve with U.
        for k in 0..n {
            let pk = self.pivots[k];
            if pk != k {
                b.swap(k, pk);
            }
        }
        for k in 0..n.saturating_sub(1) {
            let bk = b[k];
            for i in k + 1..n {
                b[i] -= a[k * n + i] * bk;
            }
        }
        for k in (1..n).rev() {
            b[k] /= a[k * n + k];
            let bk = b[k];
            for i in 0..k {
                b[i] -= a[k * n + i] * bk;
            }
        }
        if n > 0 {
            b[0] /= a[0];
        }
        Ok(())
    }

    fn stats(&self) -> LinearSolverStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::testing::{self, Conditioning, XorShift64};

    #[test]
    fn solves_like_the_dense_reference() {
        for s in [testing::small_dense(7), testing::chain(5, 3, true), testing::ring(6, 2, false)] {
            let mut rng = XorShift64::new(3);
            for (gamma, cond) in
                [(0.1, Conditioning::DiagonallyDominant), (1.0, Conditioning::NeedsPivoting { gamma: 1.0 })]
            {
                let values = testing::random_jacobian(&s.pattern, &mut rng, cond);
                let mut solver = SundialsDenseSolver::new(s.n());
                let err = testing::solve_error_against_dense(&mut solver, &s, gamma, &values, &mut rng).unwrap();
                assert!(err < 1e-10, "relative error {err:e}");
            }
        }
    }
}
