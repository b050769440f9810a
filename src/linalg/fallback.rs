//! `auto`'s iterative solver: ILUT + BiCGSTAB with a small iteration limit, and a direct
//! solver it falls back to for the rest of the run when an ILUT factorization breaks down
//! or a solve does not converge within that limit.
//!
//! The cost model ([`crate::linalg::cost`]) can only guess an iterative solver's time, which
//! is its iteration count and so a property of the values: on the fixtures' Jacobians it
//! ranged from 20 to 1,200 ns per entry of J. The limit bounds what a wrong guess costs (one
//! factorization and [`FALLBACK_MAX_ITER`] iterations), and the fallback keeps the run
//! exact: the switch re-factorizes the direct solver with the γ and the values of the last
//! factorization, kept for that purpose, and solves the same right-hand side again. Both
//! solvers are analysed at setup, so nothing allocates when it happens. Which solver ran is
//! decided by the values alone, so runs stay deterministic.

use super::iterative::{IterativeParams, IterativeSolver};
use super::{
    CsrPattern, Jacobian, LinearSolver, LinearSolverError, LinearSolverStats, SolverDescription, SolverKind,
    StructureError, SystemStructure,
};

/// BiCGSTAB iterations per solve before the direct solver takes over: the 20×10 net cage's
/// Jacobian needs 17, 46 and 137 at γ = 0.01, 0.05 and 0.2, the moored buoy's 12, 206 and
/// more than 500 (against a band LU 5 times cheaper than 100 iterations there).
pub const FALLBACK_MAX_ITER: usize = 100;

/// ILUT + BiCGSTAB, falling back to a direct solver for good.
pub struct IterativeWithFallback {
    iterative: IterativeSolver,
    direct: Box<dyn LinearSolver>,
    pattern: CsrPattern,
    /// γ and J of the last factorization, and the right-hand side of the current solve.
    gamma: f64,
    values: Vec<f64>,
    rhs: Vec<f64>,
    fallen_back: bool,
    stats: LinearSolverStats,
}

impl IterativeWithFallback {
    /// Analysis of both solvers, BiCGSTAB limited to `max_iter` iterations per solve
    /// ([`FALLBACK_MAX_ITER`] under `auto`).
    pub fn analyse(
        structure: &SystemStructure,
        direct: Box<dyn LinearSolver>,
        max_iter: usize,
    ) -> Result<Self, StructureError> {
        let params = IterativeParams { max_iter, ..Default::default() };
        Ok(IterativeWithFallback {
            iterative: IterativeSolver::analyse(structure, params)?,
            direct,
            pattern: structure.pattern.clone(),
            gamma: 0.0,
            values: vec![0.0; structure.pattern.nnz()],
            rhs: vec![0.0; structure.n()],
            fallen_back: false,
            stats: LinearSolverStats::default(),
        })
    }

    /// True once the direct solver has taken over.
    pub fn fallen_back(&self) -> bool {
        self.fallen_back
    }

    fn fall_back(&mut self) -> Result<(), LinearSolverError> {
        self.fallen_back = true;
        let jac = Jacobian { pattern: &self.pattern, values: &self.values, dense: None };
        self.direct.factorize(self.gamma, &jac)
    }
}

impl LinearSolver for IterativeWithFallback {
    fn describe(&self) -> SolverDescription {
        let it = self.iterative.describe();
        SolverDescription {
            detail: format!(
                "{}; falls back to {} for the rest of the run when a solve does not converge",
                it.detail,
                self.direct.describe().name
            ),
            ..it
        }
    }

    fn kind(&self) -> SolverKind {
        if self.fallen_back {
            self.direct.kind()
        } else {
            SolverKind::Iterative
        }
    }

    /// Whether the fallback was taken: it holds for the rest of the run.
    fn save_history(&self) -> crate::checkpoint::Value {
        use crate::checkpoint::Persist;
        crate::checkpoint::Value::Record(vec![("fallen_back".into(), self.fallen_back.save())])
    }

    fn load_history(&mut self, saved: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        crate::checkpoint::persist::Fields::of(saved, &["fallen_back"])?.load_into(&mut self.fallen_back)
    }

    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError> {
        self.stats.factorizations += 1;
        if self.fallen_back {
            return self.direct.factorize(gamma, jac);
        }
        self.gamma = gamma;
        self.values.copy_from_slice(jac.values);
        match self.iterative.factorize(gamma, jac) {
            Err(LinearSolverError::NotFinite { solver }) => Err(LinearSolverError::NotFinite { solver }),
            Err(_) => self.fall_back(),
            Ok(()) => Ok(()),
        }
    }

    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError> {
        self.stats.solves += 1;
        if !self.fallen_back {
            self.rhs.copy_from_slice(b);
            match self.iterative.solve_in_place(b) {
                Ok(()) => return Ok(()),
                Err(LinearSolverError::NotFinite { solver }) => return Err(LinearSolverError::NotFinite { solver }),
                Err(_) => {
                    self.fall_back()?;
                    b.copy_from_slice(&self.rhs);
                }
            }
        }
        self.direct.solve_in_place(b)
    }

    /// Calls are counted once, whichever solver served them; the Krylov counters are the
    /// iterative solver's.
    fn stats(&self) -> LinearSolverStats {
        let it = self.iterative.stats();
        LinearSolverStats {
            iterations: it.iterations,
            conv_fails: it.conv_fails,
            prec_solves: it.prec_solves,
            ..self.stats
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::band::{BandParams, BandSolver};
    use crate::linalg::testing::{self, Conditioning, XorShift64};

    fn solver(s: &SystemStructure, max_iter: usize) -> IterativeWithFallback {
        let band = BandSolver::analyse(s, BandParams::default()).unwrap();
        IterativeWithFallback::analyse(s, Box::new(band), max_iter).unwrap()
    }

    #[test]
    fn iterates_on_easy_values_and_matches_the_dense_solve() {
        let s = testing::mesh(6, 6, 6, false);
        let mut rng = XorShift64::new(3);
        let values = testing::random_jacobian(&s.pattern, &mut rng, Conditioning::DiagonallyDominant);
        let mut f = solver(&s, FALLBACK_MAX_ITER);
        let err = testing::solve_error_against_dense(&mut f, &s, 0.1, &values, &mut rng).unwrap();
        assert!(err < 1e-8, "relative error {err:e}");
        assert!(!f.fallen_back());
        assert!(f.stats().iterations > 0);
    }

    #[test]
    fn falls_back_to_the_direct_solver_and_stays_exact() {
        let s = testing::mesh(6, 6, 6, false);
        let mut rng = XorShift64::new(5);
        // One BiCGSTAB iteration cannot reach 1e-10 on values that need pivoting.
        let mut f = solver(&s, 1);
        for _ in 0..3 {
            let values = testing::random_jacobian(&s.pattern, &mut rng, Conditioning::NeedsPivoting { gamma: 1.0 });
            let err = testing::solve_error_against_dense(&mut f, &s, 1.0, &values, &mut rng).unwrap();
            // The band LU's own accuracy on these ill-conditioned matrices.
            assert!(err < 1e-8, "relative error {err:e}");
            assert!(f.fallen_back());
        }
    }
}
