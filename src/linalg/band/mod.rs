//! `band`: banded LU with partial pivoting after Reverse Cuthill–McKee reordering.
//!
//! [`BandLu`] is the numeric core in LAPACK `gbtrf` storage, usable on its own (the
//! SUNDIALS-side `BAND` solver fills it directly). An n×n matrix with `kl` sub- and `ku`
//! super-diagonals is stored column by column in `ldab = 2·kl + ku + 1` rows: entry
//! `(i, j)` lives at row `kv + i − j` of column `j`, `kv = kl + ku`. The top `kl` rows hold
//! the fill that row interchanges push into U (SUNDIALS `sunlinsol_band.c` requires the
//! same stored upper bandwidth `mu + ml`).
//!
//! ```text
//!   kl = 1, ku = 1, n = 4          ab (ldab = 4 rows):
//!   [ a00 a01  .   .  ]           [  *   *   f   f  ]  ← fill rows (kl)
//!   [ a10 a11 a12  .  ]           [  *  a01 a12 a23 ]
//!   [  .  a21 a22 a23 ]           [ a00 a11 a22 a33 ]
//!   [  .   .  a32 a33 ]           [ a10 a21 a32  *  ]
//! ```
//!
//! [`BandSolver`] is the Engine's `band` solver: the ordering and bandwidth are fixed at
//! analysis, and each CSR entry has a precomputed slot in the band storage.

use super::ordering::{rcm, StatePermutation};
use super::{
    Jacobian, LinearSolver, LinearSolverError, LinearSolverStats, SolverDescription, StructureError, SystemStructure,
};

const SOLVER: &str = "band";

/// LU factorization with partial pivoting of a band matrix (LAPACK `dgbtf2`/`dgbtrs`).
#[derive(Clone, Debug)]
pub struct BandLu {
    n: usize,
    kl: usize,
    ku: usize,
    ldab: usize,
    ab: Vec<f64>,
    ipiv: Vec<usize>,
}

impl BandLu {
    /// An all-zero n×n band matrix with `kl` sub- and `ku` super-diagonals (both are
    /// clipped to `n − 1`).
    pub fn new(n: usize, kl: usize, ku: usize) -> Self {
        let cap = n.saturating_sub(1);
        let (kl, ku) = (kl.min(cap), ku.min(cap));
        let ldab = 2 * kl + ku + 1;
        BandLu { n, kl, ku, ldab, ab: vec![0.0; ldab * n], ipiv: vec![0; n] }
    }

    /// The matrix order n.
    pub fn n(&self) -> usize {
        self.n
    }
    /// The sub-diagonal count `kl` (after clipping to n − 1).
    pub fn lower(&self) -> usize {
        self.kl
    }
    /// The super-diagonal count `ku` of the matrix (after clipping; U's stored band is `kl + ku`).
    pub fn upper(&self) -> usize {
        self.ku
    }

    /// Storage index of entry `(i, j)`, `None` outside the `kl`/`ku` band.
    pub fn index(&self, i: usize, j: usize) -> Option<usize> {
        (i < self.n && j < self.n && i + self.ku >= j && j + self.kl >= i).then(|| self.storage_index(i, j))
    }

    /// Index of `(i, j)` for `j − kl − ku ≤ i ≤ j + kl` (band plus fill rows).
    #[inline]
    fn storage_index(&self, i: usize, j: usize) -> usize {
        self.kl + self.ku + i - j + j * self.ldab
    }

    /// Zeroes the matrix (and any previous factors).
    pub fn clear(&mut self) {
        self.ab.fill(0.0);
    }

    /// Mutable access to entry `(i, j)` for filling, `None` outside the band.
    pub fn entry_mut(&mut self, i: usize, j: usize) -> Option<&mut f64> {
        self.index(i, j).map(move |k| &mut self.ab[k])
    }

    /// Entry `(i, j)` of the matrix (before factorization), 0 outside the band.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.index(i, j).map_or(0.0, |k| self.ab[k])
    }

    /// The raw band storage, addressed through [`BandLu::index`].
    pub fn storage_mut(&mut self) -> &mut [f64] {
        &mut self.ab
    }

    /// Factorizes in place (`dgbtf2`). A pivot that is zero, non-finite or below
    /// `n·ε·max|A|` (the criterion of [`DenseLu`](crate::linalg::DenseLu)) is reported as
    /// singular, with the row of the permuted matrix.
    pub fn factorize(&mut self) -> Result<(), LinearSolverError> {
        self.factorize_assembling(|_, _| {})
    }

    /// [`factorize`](Self::factorize) of a matrix that is assembled column by column as the
    /// elimination reaches it: `fill(j, column)` writes column `j` into its storage (the
    /// `ldab` rows of [`storage_index`](Self::index), zero on entry) just before the first
    /// step that touches it. Assembly and elimination are then one pass over the storage
    /// instead of three (clear, scatter, factorize), which is what keeps the cost linear in
    /// `n` once the band no longer fits in cache.
    pub fn factorize_assembling(&mut self, mut fill: impl FnMut(usize, &mut [f64])) -> Result<(), LinearSolverError> {
        let (n, kl, ku, ldab) = (self.n, self.kl, self.ku, self.ldab);
        let (mut scale, mut finite) = (0.0f64, true);
        // Columns below `ready` are assembled; step j touches columns up to j + kl + ku.
        let mut ready = 0;
        // Last column reached by U so far (grows by the pivot offset, LAPACK's `ju`).
        let mut ju = 0;
        for j in 0..n {
            while ready < n && ready <= j + kl + ku {
                let column = &mut self.ab[ready * ldab..(ready + 1) * ldab];
                fill(ready, column);
                for &v in column.iter() {
                    finite &= v.is_finite();
                    scale = scale.max(v.abs());
                }
                ready += 1;
            }
            let km = kl.min(n - 1 - j);
            let col = j * ldab + kl + ku; // storage index of (j, j)
            let mut p = 0;
            let mut best = self.ab[col].abs();
            for t in 1..=km {
                let v = self.ab[col + t].abs();
                if v > best {
                    best = v;
                    p = t;
                }
            }
            self.ipiv[j] = j + p;
            ju = ju.max((j + ku + p).min(n - 1));
            if p != 0 {
                for c in j..=ju {
                    let (a, b) = (self.storage_index(j, c), self.storage_index(j + p, c));
                    self.ab.swap(a, b);
                }
            }
            let inv = 1.0 / self.ab[col];
            for t in 1..=km {
                self.ab[col + t] *= inv;
            }
            for c in j + 1..=ju {
                let top = self.storage_index(j, c);
                let ajc = self.ab[top];
                if ajc != 0.0 {
                    for t in 1..=km {
                        let l = self.ab[col + t];
                        self.ab[top + t] -= l * ajc;
                    }
                }
            }
        }
        if !finite {
            return Err(LinearSolverError::NotFinite { solver: SOLVER });
        }
        // The pivots are U's diagonal; the scale of the whole matrix is known only now, so
        // they are checked after the elimination (a singular step only fills the later
        // factors with non-finite values, which are then discarded).
        let tiny = scale * f64::EPSILON * n as f64;
        match (0..n).map(|j| (j, self.ab[j * ldab + kl + ku])).find(|&(_, u)| u.is_nan() || u.abs() <= tiny) {
            Some((row, pivot)) => Err(LinearSolverError::Singular { solver: SOLVER, row, pivot }),
            None => Ok(()),
        }
    }

    /// Solves `A x = b` in place with the factors (`dgbtrs`, no transpose).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let (n, kl, kv) = (self.n, self.kl, self.kl + self.ku);
        // L⁻¹ with the interchanges in factorization order.
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            let p = self.ipiv[j];
            if p != j {
                b.swap(j, p);
            }
            let bj = b[j];
            if bj != 0.0 {
                let col = j * self.ldab + kv;
                for t in 1..=km {
                    b[j + t] -= self.ab[col + t] * bj;
                }
            }
        }
        // U⁻¹: upper triangular with kl + ku super-diagonals.
        for j in (0..n).rev() {
            let col = j * self.ldab + kv;
            b[j] /= self.ab[col];
            let bj = b[j];
            if bj != 0.0 {
                for t in 1..=kv.min(j) {
                    b[j - t] -= self.ab[col - t] * bj;
                }
            }
        }
    }
}

/// Analysis options of [`BandSolver`] (`<LinearSolver Type="band" BandUpper BandLower>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BandParams {
    /// Reorder with RCM first (the Engine's `band` always does; SUNDIALS' `BAND` does not).
    pub reorder: bool,
    /// Lower half-bandwidth override; defaults to `upper` when only that is given.
    pub lower: Option<usize>,
    /// Upper half-bandwidth override.
    pub upper: Option<usize>,
    /// Drop pattern entries outside an overridden band instead of rejecting the pattern
    /// (what SUNDIALS' band Jacobian does with them).
    pub allow_outside_band: bool,
}

impl Default for BandParams {
    fn default() -> Self {
        BandParams { reorder: true, lower: None, upper: None, allow_outside_band: false }
    }
}

/// Marks a CSR entry that lies outside the band and is dropped.
const DROPPED: usize = usize::MAX;

/// The `band` solver: `P (I − γJ) Pᵀ` in a [`BandLu`], `P` from RCM.
pub struct BandSolver {
    lu: BandLu,
    perm: StatePermutation,
    /// The CSR entries of J by column of the band storage: column `j` receives
    /// `(csr index, row in the column)` for the entries `column_entries[column_start[j]..
    /// column_start[j + 1]]`, in storage order (so the elimination assembles each column as
    /// it reaches it).
    column_entries: Vec<(u32, u32)>,
    column_start: Vec<usize>,
    dropped: usize,
    work: Vec<f64>,
    stats: LinearSolverStats,
}

impl BandSolver {
    /// Analysis: the RCM ordering (unless `params.reorder` is off), the bandwidths (detected, or
    /// the overrides in `params`) and each CSR entry's slot in the band storage. Fails when an
    /// entry lies outside an overridden band and `allow_outside_band` is off.
    pub fn analyse(structure: &SystemStructure, params: BandParams) -> Result<Self, StructureError> {
        let pattern = &structure.pattern;
        let n = structure.n();
        if pattern.ncols() != n {
            return Err(StructureError::Invalid { solver: SOLVER, reason: "pattern is not square".into() });
        }
        let perm = if params.reorder {
            StatePermutation::new(rcm(pattern)).expect("rcm returns a permutation")
        } else {
            StatePermutation::identity(n)
        };
        let (mut lower, mut upper) = (0, 0);
        for (i, j) in pattern.entries() {
            let (pi, pj) = (perm.new_of(i), perm.new_of(j));
            if pi > pj {
                lower = lower.max(pi - pj);
            } else {
                upper = upper.max(pj - pi);
            }
        }
        let detected = (lower, upper);
        if let Some(u) = params.upper {
            upper = u;
            lower = params.lower.unwrap_or(u);
        } else if let Some(l) = params.lower {
            lower = l;
        }
        let lu = BandLu::new(n, lower, upper);
        let mut slots = Vec::with_capacity(pattern.nnz());
        let mut dropped = 0;
        for (i, j) in pattern.entries() {
            let (pi, pj) = (perm.new_of(i), perm.new_of(j));
            match lu.index(pi, pj) {
                Some(k) => slots.push(k),
                None if params.allow_outside_band => {
                    dropped += 1;
                    slots.push(DROPPED);
                }
                None => {
                    return Err(StructureError::Invalid {
                        solver: SOLVER,
                        reason: format!(
                            "entry ({i}, {j}) lies outside the band (lower {}, upper {}; the \
                             pattern needs lower {}, upper {})",
                            lu.lower(),
                            lu.upper(),
                            detected.0,
                            detected.1
                        ),
                    })
                }
            }
        }
        let ldab = 2 * lu.lower() + lu.upper() + 1;
        let mut by_storage: Vec<(usize, u32)> =
            slots.iter().enumerate().filter(|&(_, &k)| k != DROPPED).map(|(csr, &k)| (k, csr as u32)).collect();
        by_storage.sort_unstable();
        let mut column_start = vec![0; n + 1];
        for &(k, _) in &by_storage {
            column_start[k / ldab + 1] += 1;
        }
        for j in 0..n {
            column_start[j + 1] += column_start[j];
        }
        let column_entries = by_storage.iter().map(|&(k, csr)| (csr, (k % ldab) as u32)).collect();
        Ok(BandSolver {
            lu,
            perm,
            column_entries,
            column_start,
            dropped,
            work: vec![0.0; n],
            stats: LinearSolverStats::default(),
        })
    }

    /// The ordering used (`order[new] = old`).
    pub fn permutation(&self) -> &StatePermutation {
        &self.perm
    }

    /// The numeric core.
    pub fn band_lu(&self) -> &BandLu {
        &self.lu
    }
}

impl LinearSolver for BandSolver {
    fn describe(&self) -> SolverDescription {
        let mut detail = if self.perm.order().iter().enumerate().all(|(a, &b)| a == b) {
            "natural ordering".to_string()
        } else {
            "RCM ordering".to_string()
        };
        if self.dropped > 0 {
            detail.push_str(&format!(", {} entries outside the band dropped", self.dropped));
        }
        SolverDescription {
            name: SOLVER.into(),
            bandwidth_lower: Some(self.lu.lower()),
            bandwidth_upper: Some(self.lu.upper()),
            detail,
            ..Default::default()
        }
    }

    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError> {
        self.stats.factorizations += 1;
        let (entries, start, values) = (&self.column_entries, &self.column_start, jac.values);
        let diagonal_row = self.lu.lower() + self.lu.upper();
        let fill = |j: usize, column: &mut [f64]| {
            column.fill(0.0);
            for &(csr, row) in &entries[start[j]..start[j + 1]] {
                column[row as usize] = -gamma * values[csr as usize];
            }
            column[diagonal_row] += 1.0;
        };
        self.lu.factorize_assembling(fill).map_err(|e| match e {
            LinearSolverError::Singular { solver, row, pivot } => {
                LinearSolverError::Singular { solver, row: self.perm.old_of(row), pivot }
            }
            other => other,
        })
    }

    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError> {
        self.stats.solves += 1;
        self.perm.gather(b, &mut self.work);
        self.lu.solve_in_place(&mut self.work);
        self.perm.scatter(&self.work, b);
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
    use crate::linalg::CsrPattern;

    fn check(structure: &SystemStructure, params: BandParams, seed: u64) {
        let mut rng = XorShift64::new(seed);
        let mut solver = BandSolver::analyse(structure, params).unwrap();
        for (gamma, cond) in testing::value_cases() {
            let values = testing::random_jacobian(&structure.pattern, &mut rng, cond);
            let err = testing::solve_error_against_dense(&mut solver, structure, gamma, &values, &mut rng).unwrap();
            assert!(err < 1e-10, "relative error {err:e} ({cond:?}, n = {})", structure.n());
        }
    }

    #[test]
    fn band_lu_alone_matches_dense() {
        // Unsymmetric band (kl = 2, ku = 1) whose first pivot is zero.
        let (n, kl, ku) = (9, 2, 1);
        let mut rng = XorShift64::new(3);
        let mut lu = BandLu::new(n, kl, ku);
        let mut entries = Vec::new();
        let mut values = Vec::new();
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let v = if i == j && i == 0 { 0.0 } else { rng.symmetric() };
                *lu.entry_mut(i, j).unwrap() = v;
                entries.push((i, j));
                values.push(v);
            }
        }
        assert!(lu.entry_mut(0, 2).is_none() && lu.entry_mut(3, 0).is_none());
        let pattern = CsrPattern::from_entries(n, n, entries);
        lu.factorize().unwrap();
        let b: Vec<f64> = (0..n).map(|_| rng.symmetric()).collect();
        // A = I − γJ with γ = −1 and J = A − I, i.e. the reference solves A x = b.
        let j_values: Vec<f64> =
            pattern.entries().zip(&values).map(|((i, j), &v)| if i == j { v - 1.0 } else { v }).collect();
        let reference = testing::dense_reference_solve(-1.0, &pattern, &j_values, &b).unwrap();
        let mut x = b;
        lu.solve_in_place(&mut x);
        assert!(testing::relative_error(&x, &reference) < 1e-12);
    }

    #[test]
    fn matches_dense_on_every_topology() {
        let mut cases = Vec::new();
        for size in [6, 13] {
            for n in [1, 2, 3, 10] {
                cases.push(testing::chain(n, size, true));
                cases.push(testing::chain(n, size, false));
            }
        }
        cases.extend([
            testing::scrambled_chain(9, 6),
            testing::ring(12, 6, false),
            testing::ring(7, 13, true),
            testing::t_junction(10, 4, 6, true),
            testing::psi_junction(9, 3, 6, false),
            testing::mesh(5, 6, 6, false),
            testing::groups(&[3, 1, 4], 6),
            testing::small_dense(12),
            testing::random_sparse(200, 1, 5),
            testing::mass_spring_chain(15, true),
            testing::mass_spring_ring(15, false),
        ]);
        for (seed, s) in cases.iter().enumerate() {
            check(s, BandParams::default(), seed as u64);
            check(s, BandParams { reorder: false, ..Default::default() }, seed as u64 + 100);
        }
    }

    #[test]
    fn rcm_narrows_a_scrambled_chain() {
        let s = testing::scrambled_chain(20, 6);
        let natural = BandSolver::analyse(&s, BandParams { reorder: false, ..Default::default() }).unwrap().describe();
        let reordered = BandSolver::analyse(&s, BandParams::default()).unwrap().describe();
        assert_eq!(reordered.bandwidth_lower, Some(11));
        assert_eq!(reordered.bandwidth_upper, Some(11));
        assert!(natural.bandwidth_upper.unwrap() > 50);
    }

    #[test]
    fn overrides_and_entries_outside_the_band() {
        let s = testing::chain(5, 2, true); // half-bandwidth 3
        let wide = BandParams { reorder: false, upper: Some(5), ..Default::default() };
        let d = BandSolver::analyse(&s, wide).unwrap().describe();
        assert_eq!((d.bandwidth_lower, d.bandwidth_upper), (Some(5), Some(5)));
        check(&s, wide, 9);
        let narrow = BandParams { reorder: false, upper: Some(2), lower: Some(1), ..Default::default() };
        let err = BandSolver::analyse(&s, narrow).err().unwrap();
        assert!(err.to_string().contains("outside the band"), "{err}");
        // SUNDIALS' BAND: the entries are dropped, so the solve is that of the band part.
        let mut solver = BandSolver::analyse(&s, BandParams { allow_outside_band: true, ..narrow }).unwrap();
        assert!(solver.describe().detail.contains("dropped"));
        let mut rng = XorShift64::new(4);
        let values = testing::random_jacobian(&s.pattern, &mut rng, Conditioning::DiagonallyDominant);
        let kept: Vec<f64> =
            s.pattern.entries().zip(&values).map(|((i, j), &v)| if j > i + 2 || i > j + 1 { 0.0 } else { v }).collect();
        solver.factorize(0.1, &Jacobian { pattern: &s.pattern, values: &values, dense: None }).unwrap();
        let b: Vec<f64> = (0..s.n()).map(|_| rng.symmetric()).collect();
        let reference = testing::dense_reference_solve(0.1, &s.pattern, &kept, &b).unwrap();
        let mut x = b;
        solver.solve_in_place(&mut x).unwrap();
        assert!(testing::relative_error(&x, &reference) < 1e-12);
    }

    #[test]
    fn singular_matrix_is_reported() {
        // M = I − γJ with J = I/γ on a chain block: M has a zero row block.
        let s = testing::chain(4, 3, true);
        let mut solver = BandSolver::analyse(&s, BandParams::default()).unwrap();
        let gamma = 0.5;
        let values: Vec<f64> = s.pattern.entries().map(|(i, j)| if i == j { 1.0 / gamma } else { 0.0 }).collect();
        let err = solver.factorize(gamma, &Jacobian { pattern: &s.pattern, values: &values, dense: None }).unwrap_err();
        assert!(matches!(err, LinearSolverError::Singular { solver: "band", .. }), "{err}");
        // Rank-deficient but not trivially zero: rows 0 and 1 of M equal. Dyadic values
        // keep every operation exact, so the elimination produces an exact zero pivot.
        let mut rng = XorShift64::new(2);
        let mut values: Vec<f64> = s.pattern.entries().map(|_| (rng.below(17) as f64 - 8.0) / 8.0).collect();
        for (k, (i, j)) in s.pattern.entries().enumerate() {
            if i == 1 {
                let k0 = s.pattern.find(0, j).unwrap();
                let shift = match j {
                    0 => -1.0 / gamma,
                    1 => 1.0 / gamma,
                    _ => 0.0,
                };
                values[k] = values[k0] + shift;
            }
        }
        let err = solver.factorize(gamma, &Jacobian { pattern: &s.pattern, values: &values, dense: None }).unwrap_err();
        assert!(matches!(err, LinearSolverError::Singular { .. }), "{err}");
        let nan = vec![f64::NAN; s.pattern.nnz()];
        let err = solver.factorize(gamma, &Jacobian { pattern: &s.pattern, values: &nan, dense: None }).unwrap_err();
        assert!(matches!(err, LinearSolverError::NotFinite { .. }));
    }
}
