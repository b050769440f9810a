//! Dense column-major storage and the `dense` solver: partial-pivoting LU (faer).

use super::{Jacobian, LinearSolver, LinearSolverError, LinearSolverStats, SolverDescription};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{Mat, MatMut, MatRef, Par};

/// An n×m matrix stored column by column: entry (i, j) at `data[i + j * nrows]`.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseMat {
    nrows: usize,
    ncols: usize,
    data: Vec<f64>,
}

impl DenseMat {
    /// An all-zero `nrows × ncols` matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        DenseMat { nrows, ncols, data: vec![0.0; nrows * ncols] }
    }
    /// The matrix with entry (i, j) = `f(i, j)`.
    pub fn from_fn(nrows: usize, ncols: usize, f: impl Fn(usize, usize) -> f64) -> Self {
        let mut m = Self::zeros(nrows, ncols);
        for j in 0..ncols {
            for i in 0..nrows {
                m.data[i + j * nrows] = f(i, j);
            }
        }
        m
    }
    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }
    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }
    /// Entry (i, j).
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i + j * self.nrows]
    }
    /// Overwrite entry (i, j) with `v`.
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i + j * self.nrows] = v;
    }
    /// Add `v` to entry (i, j).
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        self.data[i + j * self.nrows] += v;
    }
    /// Set every entry to `v`.
    pub fn fill(&mut self, v: f64) {
        self.data.fill(v);
    }
    /// The column-major storage, `nrows × ncols` values.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }
    /// The column-major storage, writable.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }
    /// Column j.
    pub fn col(&self, j: usize) -> &[f64] {
        &self.data[j * self.nrows..(j + 1) * self.nrows]
    }
    /// Column j, writable.
    pub fn col_mut(&mut self, j: usize) -> &mut [f64] {
        &mut self.data[j * self.nrows..(j + 1) * self.nrows]
    }
    /// `y ← A x`.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for (j, &xj) in x.iter().enumerate() {
            for (yi, a) in y.iter_mut().zip(self.col(j)) {
                *yi += a * xj;
            }
        }
    }
    /// A faer view of the matrix (no copy).
    pub fn as_faer(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.data, self.nrows, self.ncols)
    }
    /// A writable faer view of the matrix (no copy).
    pub fn as_faer_mut(&mut self) -> MatMut<'_, f64> {
        MatMut::from_column_major_slice_mut(&mut self.data, self.nrows, self.ncols)
    }
}

/// Write every entry of `M = I − γJ` (n×n) through `set(i, j, value)`: from the dense
/// Jacobian when the solver was given one, else from the CSR values (zero elsewhere).
pub(crate) fn write_newton_matrix(gamma: f64, jac: &Jacobian<'_>, n: usize, mut set: impl FnMut(usize, usize, f64)) {
    let identity = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    match jac.dense {
        Some(d) => {
            for j in 0..n {
                for i in 0..n {
                    set(i, j, identity(i, j) - gamma * d.get(i, j));
                }
            }
        }
        None => {
            for j in 0..n {
                for i in 0..n {
                    set(i, j, identity(i, j));
                }
            }
            for (k, (i, j)) in jac.pattern.entries().enumerate() {
                set(i, j, identity(i, j) - gamma * jac.values[k]);
            }
        }
    }
}

/// Orders up to this one are factorized by the unblocked loop of [`DenseLu`] rather than by
/// faer: at n = 2–5 faer's call costs about 150 ns, three times the whole factorization and
/// solve of a band or a single fixed-size block (`benches/auto_selection.rs`, the Robertson,
/// van der Pol and Arenstorf fixtures).
pub const SMALL_DENSE_MAX: usize = 8;

/// A partial-pivoting LU factorization `P A = L U` of a square matrix, with its scratch
/// allocated once: refactorizing and solving allocate nothing. Orders up to
/// [`SMALL_DENSE_MAX`] run LAPACK's unblocked `dgetf2` loop (the largest entry of each
/// column as pivot, rows swapped as it goes) instead of faer's blocked kernel.
pub struct DenseLu {
    n: usize,
    lu: Mat<f64>,
    /// Small orders: the factors, column-major with leading dimension n, and the row
    /// swapped with row k at step k (LAPACK's `ipiv`).
    small: [f64; SMALL_DENSE_MAX * SMALL_DENSE_MAX],
    ipiv: [usize; SMALL_DENSE_MAX],
    /// `small` was written through [`DenseLu::small_matrix_mut`] since the last factorization.
    small_filled: bool,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
}

impl DenseLu {
    /// An n×n factorization with its storage and faer scratch allocated up front.
    pub fn new(n: usize) -> Self {
        let factor_req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default());
        let solve_req = solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq);
        DenseLu {
            n,
            lu: Mat::zeros(n, n),
            small: [0.0; SMALL_DENSE_MAX * SMALL_DENSE_MAX],
            ipiv: [0; SMALL_DENSE_MAX],
            small_filled: false,
            perm: vec![0; n],
            perm_inv: vec![0; n],
            factor_mem: MemBuffer::new(factor_req),
            solve_mem: MemBuffer::new(solve_req),
        }
    }

    /// The matrix order n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The matrix to factorize; fill it, then call [`DenseLu::factorize_in_place`].
    pub fn matrix_mut(&mut self) -> MatMut<'_, f64> {
        self.small_filled = false;
        self.lu.as_mut()
    }

    /// For orders up to [`SMALL_DENSE_MAX`]: the matrix to factorize as a column-major
    /// slice (entry (i, j) at `i + j·n`), written directly where the unblocked LU works;
    /// `None` for larger orders, which use [`DenseLu::matrix_mut`].
    pub fn small_matrix_mut(&mut self) -> Option<&mut [f64]> {
        let n = self.n;
        (n <= SMALL_DENSE_MAX).then(|| {
            self.small_filled = true;
            &mut self.small[..n * n]
        })
    }

    /// Factorize the matrix previously written through [`DenseLu::matrix_mut`]. A pivot
    /// that is zero, non-finite or below `n·ε·max|U|` is reported as singular.
    pub fn factorize_in_place(&mut self, solver: &'static str) -> Result<(), LinearSolverError> {
        let n = self.n;
        if n <= SMALL_DENSE_MAX {
            return self.factorize_small(solver);
        }
        let mut scale = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                let v = self.lu[(i, j)];
                if !v.is_finite() {
                    return Err(LinearSolverError::NotFinite { solver });
                }
                scale = scale.max(v.abs());
            }
        }
        let tiny = scale * f64::EPSILON * n as f64;
        factor::lu_in_place(
            self.lu.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(&mut self.factor_mem),
            Default::default(),
        );
        for i in 0..n {
            let p = self.lu[(i, i)];
            if p.is_nan() || p.abs() <= tiny {
                return Err(LinearSolverError::Singular { solver, row: i, pivot: p });
            }
        }
        Ok(())
    }

    /// `dgetf2`: at step k the largest |a_ik|, i ≥ k, is the pivot; one not above `tiny` is
    /// singular at row k (the first diagonal entry of U the blocked path would reject).
    fn factorize_small(&mut self, solver: &'static str) -> Result<(), LinearSolverError> {
        let n = self.n;
        if !std::mem::take(&mut self.small_filled) {
            for j in 0..n {
                for i in 0..n {
                    self.small[i + j * n] = self.lu[(i, j)];
                }
            }
        }
        let a = &mut self.small[..n * n];
        let mut scale = 0.0f64;
        for &v in a.iter() {
            if !v.is_finite() {
                return Err(LinearSolverError::NotFinite { solver });
            }
            scale = scale.max(v.abs());
        }
        let tiny = scale * f64::EPSILON * n as f64;
        for k in 0..n {
            let mut p = k;
            for i in k + 1..n {
                if a[i + k * n].abs() > a[p + k * n].abs() {
                    p = i;
                }
            }
            self.ipiv[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(k + j * n, p + j * n);
                }
            }
            let pivot = a[k + k * n];
            if pivot.is_nan() || pivot.abs() <= tiny {
                return Err(LinearSolverError::Singular { solver, row: k, pivot });
            }
            let inv = 1.0 / pivot;
            for i in k + 1..n {
                a[i + k * n] *= inv;
            }
            for j in k + 1..n {
                let akj = a[k + j * n];
                for i in k + 1..n {
                    a[i + j * n] -= a[i + k * n] * akj;
                }
            }
        }
        Ok(())
    }

    /// Solve `A x = b` in place with the last factorization (`b` on entry, `x` on return).
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        let n = self.n;
        if n <= SMALL_DENSE_MAX {
            let (a, b) = (&self.small, &mut b[..n]);
            for k in 0..n {
                b.swap(k, self.ipiv[k]);
            }
            for k in 0..n {
                let bk = b[k];
                for i in k + 1..n {
                    b[i] -= a[i + k * n] * bk;
                }
            }
            for k in (0..n).rev() {
                b[k] /= a[k + k * n];
                let bk = b[k];
                for i in 0..k {
                    b[i] -= a[i + k * n] * bk;
                }
            }
            return;
        }
        let lu = self.lu.as_ref();
        // SAFETY-free: faer's permutation type is checked on construction.
        let perm = faer::perm::PermRef::new_checked(&self.perm, &self.perm_inv, n);
        solve::solve_in_place(
            lu,
            lu,
            perm,
            MatMut::from_column_major_slice_mut(b, n, 1),
            Par::Seq,
            MemStack::new(&mut self.solve_mem),
        );
    }
}

/// `dense`: forms `I − γJ` from the dense Jacobian and factorizes it with partial pivoting.
pub struct DenseSolver {
    lu: DenseLu,
    stats: LinearSolverStats,
}

impl DenseSolver {
    /// The `dense` solver for an n×n system (storage allocated once).
    pub fn new(n: usize) -> Self {
        DenseSolver { lu: DenseLu::new(n), stats: LinearSolverStats::default() }
    }
}

impl LinearSolver for DenseSolver {
    fn describe(&self) -> SolverDescription {
        SolverDescription { name: "dense".into(), ..Default::default() }
    }

    fn needs_dense_jacobian(&self) -> bool {
        true
    }

    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError> {
        let n = self.lu.n();
        if let Some(a) = self.lu.small_matrix_mut() {
            write_newton_matrix(gamma, jac, n, |i, j, v| a[i + j * n] = v);
        } else {
            let mut m = self.lu.matrix_mut();
            write_newton_matrix(gamma, jac, n, |i, j, v| m[(i, j)] = v);
        }
        self.stats.factorizations += 1;
        self.lu.factorize_in_place("dense")
    }

    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError> {
        self.stats.solves += 1;
        self.lu.solve_in_place(b);
        Ok(())
    }

    fn stats(&self) -> LinearSolverStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::CsrPattern;

    #[test]
    fn dense_solver_inverts_i_minus_gamma_j() {
        let n = 7;
        let j = DenseMat::from_fn(n, n, |i, k| ((i * 7 + k * 3) % 5) as f64 - 2.0 + if i == k { 9.0 } else { 0.0 });
        let pattern = CsrPattern::dense(n, n);
        let values: Vec<f64> = pattern.entries().map(|(i, k)| j.get(i, k)).collect();
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
        let gamma = 0.3;
        // b = (I − γJ) x
        let mut jx = vec![0.0; n];
        j.mul_vec(&x, &mut jx);
        let b: Vec<f64> = (0..n).map(|i| x[i] - gamma * jx[i]).collect();
        for dense in [Some(&j), None] {
            let mut s = DenseSolver::new(n);
            s.factorize(gamma, &Jacobian { pattern: &pattern, values: &values, dense }).unwrap();
            let mut y = b.clone();
            s.solve_in_place(&mut y).unwrap();
            for i in 0..n {
                assert!((y[i] - x[i]).abs() < 1e-12 * x[i].abs().max(1.0));
            }
        }
    }

    #[test]
    fn small_and_blocked_paths_solve_alike() {
        // Orders on both sides of SMALL_DENSE_MAX, with pivoting needed (zero diagonal).
        for n in [1, 2, 3, 5, SMALL_DENSE_MAX, SMALL_DENSE_MAX + 1, 12] {
            let a = DenseMat::from_fn(n, n, |i, k| if i == k { 0.0 } else { ((i * 5 + k * 3) % 7) as f64 - 2.5 });
            let a = if n == 1 { DenseMat::from_fn(1, 1, |_, _| 2.0) } else { a };
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
            let mut b = vec![0.0; n];
            a.mul_vec(&x, &mut b);
            let mut lu = DenseLu::new(n);
            let mut m = lu.matrix_mut();
            for j in 0..n {
                for i in 0..n {
                    m[(i, j)] = a.get(i, j);
                }
            }
            lu.factorize_in_place("dense").unwrap();
            lu.solve_in_place(&mut b);
            for i in 0..n {
                assert!((b[i] - x[i]).abs() < 1e-12, "n = {n}: x[{i}] = {} against {}", b[i], x[i]);
            }
        }
    }

    #[test]
    fn singular_matrix_is_reported() {
        let mut lu = DenseLu::new(2);
        {
            let mut m = lu.matrix_mut();
            m[(0, 0)] = 1.0;
            m[(0, 1)] = 2.0;
            m[(1, 0)] = 2.0;
            m[(1, 1)] = 4.0;
        }
        assert!(matches!(lu.factorize_in_place("dense"), Err(LinearSolverError::Singular { .. })));
    }
}
