//! ILUT(p, τ): the dual-threshold incomplete LU factorization of Y. Saad, "ILUT: a dual
//! threshold incomplete LU factorization", Numer. Linear Algebra Appl. 1(4), 1994
//! (Algorithm 10.6 of Saad's *Iterative Methods for Sparse Linear Systems*, 2nd ed.;
//! details as SPARSKIT's `ilut.f`), used as the preconditioner of the Engine's
//! `iterative` and `iterative_gmres` solvers.
//!
//! Row-wise IKJ Gaussian elimination without pivoting. For row i, with τᵢ = τ·‖aᵢ‖₂:
//!
//! ```text
//!   w = aᵢ
//!   for k < i with w_k ≠ 0, in increasing k:
//!       w_k ← w_k / u_kk;  if |w_k| < τᵢ drop it, else w ← w − w_k·u_k   (u_k: row k of U)
//!   drop |w_j| < τᵢ (j ≠ i); keep the p largest |w_j| with j < i  → row i of L (unit diag)
//!                            and the p largest with j > i, plus w_i → row i of U
//! ```
//!
//! `p = ⌈FillFactor · nnz(A)/n⌉` (at least 1, at most n), so
//! `nnz(L) + nnz(U) ≤ 2·FillFactor·nnz(A) + n`. A zero pivot `w_i = 0` is replaced by
//! `(10⁻⁴ + τ)·‖aᵢ‖₂`, as SPARSKIT does; a zero row of A is reported as singular.
//!
//! [`Ilut::analyse`] sizes every buffer from the pattern (row i of L holds at most
//! min(p, i) entries, of U min(p, n−1−i)); [`Ilut::factorize`] refills them and
//! [`Precond::apply`] (forward then back substitution) allocate nothing.

use crate::linalg::krylov::Precond;
use crate::linalg::{CsrPattern, LinearSolverError, StructureError};

const SOLVER: &str = "ilut";

/// Relative part of SPARSKIT's zero-pivot replacement `(0.0001 + droptol)·‖aᵢ‖`.
const ZERO_PIVOT_REL: f64 = 1e-4;

/// Marks a column absent from the working row.
const ABSENT: usize = usize::MAX;

/// ILUT options (`FillFactor`, `DropTol` on `<LinearSolver>`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IlutParams {
    /// p = ⌈fill_factor · nnz(A)/n⌉ entries kept in each row of L and of U;
    /// `f64::INFINITY` keeps everything.
    pub fill_factor: f64,
    /// τ: entries below τ·‖aᵢ‖₂ are dropped; 0 drops nothing.
    pub drop_tol: f64,
}

impl Default for IlutParams {
    /// FillFactor 2, DropTol 10⁻⁴: within the ranges Saad (1994) uses in his experiments
    /// (τ = 10⁻⁴…10⁻², p of a few times the row length); the factor is at most about four
    /// times nnz(A).
    fn default() -> Self {
        IlutParams { fill_factor: 2.0, drop_tol: 1e-4 }
    }
}

/// The factors `A ≈ L U` (L unit lower, U upper) in row-wise storage with fixed capacity.
#[derive(Clone, Debug)]
pub struct Ilut {
    n: usize,
    params: IlutParams,
    lfil: usize,
    pattern: CsrPattern,
    /// Strict lower part of L: row i at `l_start[i]..l_start[i] + l_len[i]`.
    l_start: Vec<usize>,
    l_len: Vec<usize>,
    l_col: Vec<usize>,
    l_val: Vec<f64>,
    /// Strict upper part of U, same layout.
    u_start: Vec<usize>,
    u_len: Vec<usize>,
    u_col: Vec<usize>,
    u_val: Vec<f64>,
    /// 1 / u_ii.
    diag_inv: Vec<f64>,
    factorized: bool,
    /// Working row: values, and the position of each column in `lower`/`upper`.
    w: Vec<f64>,
    slot: Vec<usize>,
    lower: Vec<usize>,
    upper: Vec<usize>,
}

impl Ilut {
    /// Size the factor for matrices with `pattern` (square).
    pub fn analyse(pattern: &CsrPattern, params: IlutParams) -> Result<Self, StructureError> {
        let n = pattern.nrows();
        if pattern.ncols() != n {
            return Err(StructureError::Invalid {
                solver: SOLVER,
                reason: format!("matrix is {}×{}, not square", n, pattern.ncols()),
            });
        }
        if params.fill_factor.is_nan() || params.fill_factor < 0.0 {
            return Err(StructureError::Invalid {
                solver: SOLVER,
                reason: format!("FillFactor must be ≥ 0, got {}", params.fill_factor),
            });
        }
        if params.drop_tol.is_nan() || params.drop_tol < 0.0 {
            return Err(StructureError::Invalid {
                solver: SOLVER,
                reason: format!("DropTol must be ≥ 0, got {}", params.drop_tol),
            });
        }
        let avg = if n == 0 { 0.0 } else { pattern.nnz() as f64 / n as f64 };
        let lfil = (params.fill_factor * avg).ceil().clamp(1.0, n.max(1) as f64) as usize;

        let mut l_start = Vec::with_capacity(n);
        let mut u_start = Vec::with_capacity(n);
        let (mut l_cap, mut u_cap) = (0, 0);
        for i in 0..n {
            l_start.push(l_cap);
            u_start.push(u_cap);
            l_cap += lfil.min(i);
            u_cap += lfil.min(n - 1 - i);
        }
        Ok(Ilut {
            n,
            params,
            lfil,
            pattern: pattern.clone(),
            l_start,
            l_len: vec![0; n],
            l_col: vec![0; l_cap],
            l_val: vec![0.0; l_cap],
            u_start,
            u_len: vec![0; n],
            u_col: vec![0; u_cap],
            u_val: vec![0.0; u_cap],
            diag_inv: vec![0.0; n],
            factorized: false,
            w: vec![0.0; n],
            slot: vec![ABSENT; n],
            lower: Vec::with_capacity(n),
            upper: Vec::with_capacity(n),
        })
    }

    /// The matrix order n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The fill factor and drop tolerance it was analysed with.
    pub fn params(&self) -> IlutParams {
        self.params
    }

    /// p: the most entries kept in one row of L and of U.
    pub fn lfil(&self) -> usize {
        self.lfil
    }

    /// Entries of L + U after the last factorization (diagonal included, unit diagonal of
    /// L not).
    pub fn factor_nnz(&self) -> usize {
        self.l_len.iter().sum::<usize>() + self.u_len.iter().sum::<usize>() + self.n
    }

    /// Compute the factors of the matrix with `values` in the analysed pattern (CSR order).
    pub fn factorize(&mut self, values: &[f64]) -> Result<(), LinearSolverError> {
        assert_eq!(values.len(), self.pattern.nnz(), "ilut: values do not match the pattern");
        self.factorized = false;
        if values.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolverError::NotFinite { solver: SOLVER });
        }
        for i in 0..self.n {
            self.factor_row(i, values)?;
        }
        self.factorized = true;
        Ok(())
    }

    fn factor_row(&mut self, i: usize, values: &[f64]) -> Result<(), LinearSolverError> {
        let lfil = self.lfil;
        let Ilut {
            pattern,
            l_start,
            l_len,
            l_col,
            l_val,
            u_start,
            u_len,
            u_col,
            u_val,
            diag_inv,
            w,
            slot,
            lower,
            upper,
            ..
        } = self;

        // Load row i; the diagonal is always in the working row (slot marks it with i).
        lower.clear();
        upper.clear();
        w[i] = 0.0;
        slot[i] = i;
        let mut norm_sq = 0.0;
        for k in pattern.row_range(i) {
            let (j, a) = (pattern.col_idx()[k], values[k]);
            norm_sq += a * a;
            w[j] = a;
            if j < i {
                slot[j] = lower.len();
                lower.push(j);
            } else if j > i {
                slot[j] = upper.len();
                upper.push(j);
            }
        }
        let row_norm = norm_sq.sqrt();
        if row_norm == 0.0 {
            for &j in lower.iter().chain(upper.iter()) {
                slot[j] = ABSENT;
            }
            slot[i] = ABSENT;
            return Err(LinearSolverError::Singular { solver: SOLVER, row: i, pivot: 0.0 });
        }
        let tau = self.params.drop_tol * row_norm;

        // Eliminate with the rows of U, smallest column first; fill with column < i
        // joins `lower` and is eliminated in its turn.
        let mut next = 0;
        while next < lower.len() {
            let (mut pos, mut k) = (next, lower[next]);
            for (p, &c) in lower.iter().enumerate().skip(next + 1) {
                if c < k {
                    (pos, k) = (p, c);
                }
            }
            lower.swap(next, pos);
            slot[lower[next]] = next;
            slot[lower[pos]] = pos;

            let fact = w[k] * diag_inv[k];
            if fact.abs() < tau || fact == 0.0 {
                // Dropped multiplier: remove k from the row (order no longer matters).
                w[k] = 0.0;
                slot[k] = ABSENT;
                lower.swap_remove(next);
                if next < lower.len() {
                    slot[lower[next]] = next;
                }
                continue;
            }
            w[k] = fact;
            let row_k = u_start[k]..u_start[k] + u_len[k];
            for (&j, &u) in u_col[row_k.clone()].iter().zip(&u_val[row_k]) {
                if slot[j] == ABSENT {
                    w[j] = -fact * u;
                    if j < i {
                        slot[j] = lower.len();
                        lower.push(j);
                    } else {
                        slot[j] = upper.len();
                        upper.push(j);
                    }
                } else {
                    w[j] -= fact * u;
                }
            }
            next += 1;
        }

        // L row: the lfil largest multipliers (all already ≥ τᵢ).
        let keep = lower.len().min(lfil);
        if keep < lower.len() {
            lower.select_nth_unstable_by(keep, |&a, &b| w[b].abs().total_cmp(&w[a].abs()));
        }
        let start = l_start[i];
        for (t, &j) in lower[..keep].iter().enumerate() {
            l_col[start + t] = j;
            l_val[start + t] = w[j];
        }
        l_len[i] = keep;

        // U row: drop below τᵢ, then the lfil largest.
        let mut t = 0;
        while t < upper.len() {
            if w[upper[t]].abs() < tau || w[upper[t]] == 0.0 {
                let j = upper.swap_remove(t);
                w[j] = 0.0;
                slot[j] = ABSENT;
            } else {
                t += 1;
            }
        }
        let keep = upper.len().min(lfil);
        if keep < upper.len() {
            upper.select_nth_unstable_by(keep, |&a, &b| w[b].abs().total_cmp(&w[a].abs()));
        }
        let start = u_start[i];
        for (t, &j) in upper[..keep].iter().enumerate() {
            u_col[start + t] = j;
            u_val[start + t] = w[j];
        }
        u_len[i] = keep;

        let mut pivot = w[i];
        if pivot == 0.0 {
            pivot = (ZERO_PIVOT_REL + self.params.drop_tol) * row_norm;
        }

        // Reset the working row for the next one.
        for &j in lower.iter().chain(upper.iter()) {
            w[j] = 0.0;
            slot[j] = ABSENT;
        }
        w[i] = 0.0;
        slot[i] = ABSENT;

        if !pivot.is_finite() {
            return Err(LinearSolverError::NotFinite { solver: SOLVER });
        }
        diag_inv[i] = 1.0 / pivot;
        Ok(())
    }
}

impl Precond for Ilut {
    /// `z ← U⁻¹ L⁻¹ r`.
    fn apply(&mut self, r: &[f64], z: &mut [f64]) -> Result<(), LinearSolverError> {
        assert!(self.factorized, "ilut: apply before a successful factorize");
        z.copy_from_slice(r);
        for i in 0..self.n {
            let row = self.l_start[i]..self.l_start[i] + self.l_len[i];
            let mut acc = z[i];
            for (&j, &l) in self.l_col[row.clone()].iter().zip(&self.l_val[row]) {
                acc -= l * z[j];
            }
            z[i] = acc;
        }
        for i in (0..self.n).rev() {
            let row = self.u_start[i]..self.u_start[i] + self.u_len[i];
            let mut acc = z[i];
            for (&j, &u) in self.u_col[row.clone()].iter().zip(&self.u_val[row]) {
                acc -= u * z[j];
            }
            z[i] = acc * self.diag_inv[i];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::krylov::testing::{
        chain_pattern, csr_to_dense, dense_solve, mesh_pattern, random_jacobian, random_pattern, rel_err, Rng,
    };
    use crate::linalg::DenseMat;

    /// The factors as dense matrices (L with its unit diagonal).
    fn dense_factors(f: &Ilut) -> (DenseMat, DenseMat) {
        let n = f.n;
        let mut l = DenseMat::zeros(n, n);
        let mut u = DenseMat::zeros(n, n);
        for i in 0..n {
            l.set(i, i, 1.0);
            u.set(i, i, 1.0 / f.diag_inv[i]);
            for t in 0..f.l_len[i] {
                l.set(i, f.l_col[f.l_start[i] + t], f.l_val[f.l_start[i] + t]);
            }
            for t in 0..f.u_len[i] {
                u.set(i, f.u_col[f.u_start[i] + t], f.u_val[f.u_start[i] + t]);
            }
        }
        (l, u)
    }

    fn product(l: &DenseMat, u: &DenseMat) -> DenseMat {
        let n = l.nrows();
        DenseMat::from_fn(n, n, |i, j| (0..n).map(|k| l.get(i, k) * u.get(k, j)).sum())
    }

    /// M = I − J for a random diagonally dominant J in `pattern`.
    fn newton_values(pattern: &CsrPattern, rng: &mut Rng) -> Vec<f64> {
        let mut v = random_jacobian(pattern, 0.7, rng);
        for (k, (i, j)) in pattern.entries().enumerate() {
            v[k] = if i == j { 1.0 } else { 0.0 } - v[k];
        }
        v
    }

    #[test]
    fn no_dropping_and_unlimited_fill_is_the_exact_lu() {
        let mut rng = Rng::new(21);
        let unlimited = IlutParams { fill_factor: f64::INFINITY, drop_tol: 0.0 };
        for pattern in [chain_pattern(6, 3), mesh_pattern(5, 4, 2), random_pattern(40, 3, &mut rng)] {
            let values = newton_values(&pattern, &mut rng);
            let a = csr_to_dense(&pattern, &values);
            let mut f = Ilut::analyse(&pattern, unlimited).unwrap();
            assert_eq!(f.lfil(), pattern.nrows());
            f.factorize(&values).unwrap();
            let (l, u) = dense_factors(&f);
            let lu = product(&l, &u);
            let n = pattern.nrows();
            for i in 0..n {
                for j in 0..n {
                    assert!((lu.get(i, j) - a.get(i, j)).abs() < 1e-13, "({i},{j})");
                }
            }
            let b = rng.vector(n);
            let mut z = vec![0.0; n];
            f.apply(&b, &mut z).unwrap();
            assert!(rel_err(&z, &dense_solve(&a, &b)) < 1e-12);
        }
    }

    #[test]
    fn dual_threshold_on_a_hand_example() {
        // Row 2 = (1, 0, 10): multiplier 0.1 on row 0 creates fill −0.1 at (2, 1), whose
        // multiplier is −0.01; τ₂ = τ·‖a₂‖ = τ·√101.
        let a = DenseMat::from_fn(3, 3, |i, j| match (i, j) {
            (0, 0) | (1, 1) | (2, 2) => 10.0,
            (0, 1) | (2, 0) => 1.0,
            _ => 0.0,
        });
        let pattern = CsrPattern::from_entries(3, 3, [(0, 0), (0, 1), (1, 1), (2, 0), (2, 2)]);
        let values: Vec<f64> = pattern.entries().map(|(i, j)| a.get(i, j)).collect();
        // (τ, expected L row 2)
        let cases: [(f64, [f64; 2]); 3] = [
            (0.0, [0.1, -0.01]),
            (0.005, [0.1, 0.0]), // τ₂ = 0.050: the fill multiplier goes
            (0.02, [0.0, 0.0]),  // τ₂ = 0.201: the first multiplier goes too
        ];
        for (tau, expect) in cases {
            let params = IlutParams { fill_factor: f64::INFINITY, drop_tol: tau };
            let mut f = Ilut::analyse(&pattern, params).unwrap();
            f.factorize(&values).unwrap();
            let (l, u) = dense_factors(&f);
            assert!((l.get(2, 0) - expect[0]).abs() < 1e-15, "τ = {tau}");
            assert!((l.get(2, 1) - expect[1]).abs() < 1e-15, "τ = {tau}");
            assert_eq!(u.get(2, 2), 10.0);
            assert_eq!((u.get(0, 1), u.get(1, 1)), (1.0, 10.0));
        }
    }

    #[test]
    fn fill_limit_keeps_the_largest_entries() {
        // Row 3 of a dense 4×4 lower part: with p = 1, only the largest multiplier stays.
        let pattern = CsrPattern::from_entries(4, 4, (0..4).flat_map(|i| [(i, i), (3, i)]));
        let mut values = vec![0.0; pattern.nnz()];
        for (k, (i, j)) in pattern.entries().enumerate() {
            values[k] = match (i, j) {
                (3, 0) => 0.5,
                (3, 1) => -3.0,
                (3, 2) => 1.0,
                _ => 4.0,
            };
        }
        // nnz/n = 7/4, fill_factor 0.5 → p = ⌈0.875⌉ = 1.
        let mut f = Ilut::analyse(&pattern, IlutParams { fill_factor: 0.5, drop_tol: 0.0 }).unwrap();
        assert_eq!(f.lfil(), 1);
        f.factorize(&values).unwrap();
        let (l, _) = dense_factors(&f);
        assert_eq!((l.get(3, 0), l.get(3, 1), l.get(3, 2)), (0.0, -0.75, 0.0));
    }

    #[test]
    fn dropping_bounds_the_factor_and_still_preconditions() {
        let mut rng = Rng::new(22);
        let pattern = mesh_pattern(12, 12, 2);
        let values = newton_values(&pattern, &mut rng);
        let a = csr_to_dense(&pattern, &values);
        let mut exact = Ilut::analyse(&pattern, IlutParams { fill_factor: f64::INFINITY, drop_tol: 0.0 }).unwrap();
        exact.factorize(&values).unwrap();
        let mut f = Ilut::analyse(&pattern, IlutParams::default()).unwrap();
        f.factorize(&values).unwrap();
        let p = f.lfil();
        assert!((0..f.n).all(|i| f.l_len[i] <= p && f.u_len[i] <= p));
        assert!(f.factor_nnz() <= 2 * p * f.n + f.n);
        assert!(f.factor_nnz() < exact.factor_nnz());
        // A useful approximation: ‖I − (LU)⁻¹A‖ small on a random vector.
        let n = f.n;
        let x = rng.vector(n);
        let mut ax = vec![0.0; n];
        a.mul_vec(&x, &mut ax);
        let mut z = vec![0.0; n];
        f.apply(&ax, &mut z).unwrap();
        assert!(rel_err(&z, &x) < 1e-2, "{}", rel_err(&z, &x));
    }

    #[test]
    fn zero_pivot_is_replaced_and_zero_row_is_singular() {
        // [[0, 1], [1, 0]]: u₀₀ = 0 becomes (1e-4 + τ)·‖a₀‖ = 1e-4 + τ.
        let pattern = CsrPattern::from_entries(2, 2, [(0, 0), (0, 1), (1, 0), (1, 1)]);
        let tau = 1e-3;
        let mut f = Ilut::analyse(&pattern, IlutParams { fill_factor: 4.0, drop_tol: tau }).unwrap();
        f.factorize(&[0.0, 1.0, 1.0, 0.0]).unwrap();
        assert!((1.0 / f.diag_inv[0] - (1e-4 + tau)).abs() < 1e-18);
        // Row 1: multiplier 1/u₀₀, pivot 0 − (1/u₀₀)·1.
        assert!((1.0 / f.diag_inv[1] + 1.0 / (1e-4 + tau)).abs() < 1e-9);

        let pattern = CsrPattern::from_entries(2, 2, [(0, 0), (1, 1)]);
        let mut f = Ilut::analyse(&pattern, IlutParams::default()).unwrap();
        let e = f.factorize(&[1.0, 0.0]);
        assert_eq!(e, Err(LinearSolverError::Singular { solver: "ilut", row: 1, pivot: 0.0 }));
        assert_eq!(f.factorize(&[f64::NAN, 1.0]), Err(LinearSolverError::NotFinite { solver: "ilut" }));
        // After failures, a good matrix factorizes (the working row was reset).
        f.factorize(&[2.0, 4.0]).unwrap();
        let mut z = vec![0.0; 2];
        f.apply(&[1.0, 1.0], &mut z).unwrap();
        assert_eq!(z, vec![0.5, 0.25]);
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        let p = CsrPattern::identity(3);
        assert!(Ilut::analyse(&p, IlutParams { fill_factor: -1.0, drop_tol: 0.0 }).is_err());
        assert!(Ilut::analyse(&p, IlutParams { fill_factor: 1.0, drop_tol: f64::NAN }).is_err());
        assert!(Ilut::analyse(&CsrPattern::empty(2, 3), IlutParams::default()).is_err());
    }
}
