//! `sparse`: sparse LU of `M = I − γJ` with a fill-reducing column ordering computed once.
//!
//! Analysis builds the compressed-column pattern of `M` (the pattern of J plus the
//! diagonal), a map from J's CSR entries to M's CSC slots, and the column ordering `Q`:
//!
//! - `nd` (default): the in-house multilevel nested dissection of
//!   [`crate::linalg::ordering::nested_dissection()`] on the graph of `M + Mᵀ`;
//! - `colamd`: faer's COLAMD (Davis et al., ACM TOMS 30, 2004), which orders for `MᵀM`;
//! - `natural`: the identity.
//!
//! Each factorization scatters the values into the CSC array and runs faer's simplicial
//! (Gilbert–Peierls, left-looking) LU with partial pivoting, `P M Q = L U`, into factor
//! storage and a scratch [`MemBuffer`] kept across calls. faer 0.24's supernodal LU is
//! not used: its numeric factor exposes neither its diagonal nor its entry count, so the
//! singularity check below would be impossible, and it allocates per call.
//!
//! Partial pivoting picks the largest entry of each column, so the row order is a numeric
//! choice; when `M` is column diagonally dominant (small γ, the common Newton case) the
//! diagonal is always chosen and `P = Qᵀ`: `Q` then acts as a symmetric ordering, which is
//! what nested dissection optimises.
//!
//! faer accepts zero pivots silently; a pivot that is zero, non-finite or not above
//! `n·ε·max|M|` (the dense solver's bound) is reported as [`LinearSolverError::Singular`].

use super::ordering::{nested_dissection, symmetric_factor_nnz};
use super::{
    CsrPattern, Jacobian, LinearSolver, LinearSolverError, LinearSolverStats, SolverDescription, StructureError,
    SystemStructure,
};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::perm::PermRef;
use faer::sparse::linalg::colamd;
use faer::sparse::linalg::lu::simplicial::{self, SimplicialLu};
use faer::sparse::linalg::LuError;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

const SOLVER: &str = "sparse";

/// The fill-reducing column ordering (`<LinearSolver Type="sparse" Ordering=…>`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SparseOrdering {
    /// Multilevel nested dissection (METIS style), the default.
    #[default]
    NestedDissection,
    /// Column approximate minimum degree (faer's COLAMD).
    Colamd,
    /// The identity.
    Natural,
}

impl SparseOrdering {
    /// The keyword as written in the configuration (`nd`, `colamd`, `natural`).
    pub fn keyword(self) -> &'static str {
        match self {
            SparseOrdering::NestedDissection => "nd",
            SparseOrdering::Colamd => "colamd",
            SparseOrdering::Natural => "natural",
        }
    }

    /// Parses a keyword (case-insensitive); `None` when it is not one of the three.
    pub fn from_keyword(s: &str) -> Option<Self> {
        match s.to_ascii_lowercase().as_str() {
            "nd" => Some(SparseOrdering::NestedDissection),
            "colamd" => Some(SparseOrdering::Colamd),
            "natural" => Some(SparseOrdering::Natural),
            _ => None,
        }
    }
}

/// Parameters of the `sparse` solver.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SparseParams {
    /// `<LinearSolver Ordering>`: the fill-reducing column ordering (default nested dissection).
    pub ordering: SparseOrdering,
}

/// Sparse LU of `I − γJ`: ordering and CSC structure fixed at analysis, numeric
/// refactorization into persistent storage.
pub struct SparseLuSolver {
    n: usize,
    ordering: SparseOrdering,
    /// CSC pattern of M (sorted row indices).
    m_pattern: SymbolicSparseColMat<usize>,
    /// CSC values of M, refilled by each factorization.
    m_values: Vec<f64>,
    /// For each entry of J's CSR pattern, its slot in `m_values`.
    jac_to_csc: Vec<usize>,
    /// Slot of the diagonal entry (i, i) in `m_values`.
    diag_slot: Vec<usize>,
    /// Number of entries of J's pattern, checked against each Jacobian handed in.
    jac_nnz: usize,
    col_perm: Vec<usize>,
    col_perm_inv: Vec<usize>,
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    lu: SimplicialLu<usize, f64>,
    /// Scratch for factorization and solve (the larger of the two), sized at analysis.
    scratch: MemBuffer,
    /// nnz(L + U) predicted at analysis for diagonal pivots.
    predicted_factor_nnz: usize,
    /// nnz(L + U) of the last successful factorization (0 before the first).
    last_factor_nnz: usize,
    factorized: bool,
    stats: LinearSolverStats,
}

impl SparseLuSolver {
    /// Analysis: CSC structure of `M`, value map, column ordering and scratch, all once.
    pub fn analyse(structure: &SystemStructure, params: SparseParams) -> Result<Self, StructureError> {
        let pattern = &structure.pattern;
        let n = pattern.nrows();
        if pattern.ncols() != n {
            return Err(StructureError::Invalid {
                solver: SOLVER,
                reason: format!("pattern is {}×{}, not square", n, pattern.ncols()),
            });
        }
        let m_csr = pattern.with_diagonal();
        let (col_ptr, row_idx, csr_to_csc) = csr_to_csc_layout(&m_csr);
        let jac_to_csc: Vec<usize> =
            pattern.entries().map(|(i, j)| csr_to_csc[m_csr.find(i, j).expect("J's pattern is inside M's")]).collect();
        let diag_slot: Vec<usize> = (0..n).map(|i| csr_to_csc[m_csr.find(i, i).expect("M has its diagonal")]).collect();
        let m_pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);

        let col_perm = match params.ordering {
            SparseOrdering::NestedDissection => nested_dissection(&m_csr),
            SparseOrdering::Colamd => colamd_order(&m_pattern)?,
            SparseOrdering::Natural => (0..n).collect(),
        };
        let mut col_perm_inv = vec![0; n];
        for (new, &old) in col_perm.iter().enumerate() {
            col_perm_inv[old] = new;
        }
        // Diagonal pivots make L and U each the Cholesky pattern of Q(M + Mᵀ)Qᵀ.
        let predicted_factor_nnz = 2 * symmetric_factor_nnz(&m_csr, &col_perm) - n;

        let scratch = MemBuffer::new(StackReq::any_of(&[
            simplicial::factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n),
            simplicial::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq),
        ]));
        Ok(SparseLuSolver {
            n,
            ordering: params.ordering,
            m_values: vec![0.0; m_pattern.row_idx().len()],
            m_pattern,
            jac_to_csc,
            diag_slot,
            jac_nnz: pattern.nnz(),
            col_perm,
            col_perm_inv,
            row_perm: vec![0; n],
            row_perm_inv: vec![0; n],
            lu: SimplicialLu::new(),
            scratch,
            predicted_factor_nnz,
            last_factor_nnz: 0,
            factorized: false,
            stats: LinearSolverStats::default(),
        })
    }

    /// Entries of `L + U` (L's unit diagonal not counted): of the last factorization, or the
    /// analysis prediction for diagonal pivots before the first.
    pub fn factor_nnz(&self) -> usize {
        if self.factorized {
            self.last_factor_nnz
        } else {
            self.predicted_factor_nnz
        }
    }

    /// Entries of `L + U` predicted at analysis, assuming diagonal pivots.
    pub fn predicted_factor_nnz(&self) -> usize {
        self.predicted_factor_nnz
    }

    /// The column ordering the solver was analysed with.
    pub fn ordering(&self) -> SparseOrdering {
        self.ordering
    }

    /// The column ordering, `perm[new] = old`.
    pub fn column_permutation(&self) -> &[usize] {
        &self.col_perm
    }
}

/// CSC arrays of a CSR pattern and, per CSR entry, its CSC slot.
fn csr_to_csc_layout(csr: &CsrPattern) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let (n, nnz) = (csr.ncols(), csr.nnz());
    let mut col_ptr = vec![0; n + 1];
    for &j in csr.col_idx() {
        col_ptr[j + 1] += 1;
    }
    for j in 0..n {
        col_ptr[j + 1] += col_ptr[j];
    }
    let mut next = col_ptr.clone();
    let mut row_idx = vec![0; nnz];
    let mut slot = vec![0; nnz];
    // Rows visited in ascending order, so each column's row indices come out sorted.
    for i in 0..csr.nrows() {
        for k in csr.row_range(i) {
            let j = csr.col_idx()[k];
            row_idx[next[j]] = i;
            slot[k] = next[j];
            next[j] += 1;
        }
    }
    (col_ptr, row_idx, slot)
}

fn colamd_order(m: &SymbolicSparseColMat<usize>) -> Result<Vec<usize>, StructureError> {
    let n = m.ncols();
    let mut perm = vec![0; n];
    let mut perm_inv = vec![0; n];
    let mut mem = MemBuffer::new(colamd::order_scratch::<usize>(n, n, m.row_idx().len()));
    colamd::order(&mut perm, &mut perm_inv, m.as_ref(), colamd::Control::default(), MemStack::new(&mut mem))
        .map_err(|e| StructureError::Invalid { solver: SOLVER, reason: format!("COLAMD failed: {e:?}") })?;
    Ok(perm)
}

impl LinearSolver for SparseLuSolver {
    fn describe(&self) -> SolverDescription {
        SolverDescription {
            name: SOLVER.into(),
            factor_nnz: Some(self.factor_nnz()),
            detail: format!(
                "ordering {}, simplicial LU, predicted nnz(L+U) {}",
                self.ordering.keyword(),
                self.predicted_factor_nnz
            ),
            ..Default::default()
        }
    }

    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError> {
        assert_eq!(jac.values.len(), self.jac_nnz, "Jacobian values do not match the analysed pattern");
        self.stats.factorizations += 1;
        self.factorized = false;
        self.m_values.fill(0.0);
        for (&v, &slot) in jac.values.iter().zip(&self.jac_to_csc) {
            self.m_values[slot] = -gamma * v;
        }
        for &slot in &self.diag_slot {
            self.m_values[slot] += 1.0;
        }
        let mut scale = 0.0f64;
        for &v in &self.m_values {
            if !v.is_finite() {
                return Err(LinearSolverError::NotFinite { solver: SOLVER });
            }
            scale = scale.max(v.abs());
        }
        let n = self.n;
        let a = SparseColMatRef::new(self.m_pattern.as_ref(), &self.m_values);
        let col_perm = PermRef::new_checked(&self.col_perm, &self.col_perm_inv, n);
        let result = simplicial::factorize_simplicial_numeric_lu(
            &mut self.row_perm,
            &mut self.row_perm_inv,
            &mut self.lu,
            a,
            col_perm,
            MemStack::new(&mut self.scratch),
        );
        match result {
            Ok(()) => {}
            Err(LuError::SymbolicSingular { index }) => {
                return Err(LinearSolverError::Singular { solver: SOLVER, row: self.col_perm[index], pivot: 0.0 });
            }
            // Only allocation failure or index overflow: not a numeric condition.
            Err(LuError::Generic(e)) => panic!("sparse LU storage: {e:?}"),
        }
        // U's pivot of column k is its entry in row k (faer stores it last in the column).
        let tiny = scale * f64::EPSILON * n as f64;
        let u = self.lu.u_factor_unsorted();
        for k in 0..n {
            let rows = u.row_idx_of_col_raw(k);
            let vals = u.val_of_col(k);
            let pivot = rows.iter().rposition(|&r| r == k).map_or(0.0, |p| vals[p]);
            if !pivot.is_finite() || pivot.abs() <= tiny {
                return Err(LinearSolverError::Singular { solver: SOLVER, row: self.row_perm[k], pivot });
            }
        }
        self.last_factor_nnz = self.lu.l_factor_unsorted().compute_nnz() + u.compute_nnz() - n;
        self.factorized = true;
        Ok(())
    }

    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError> {
        assert!(self.factorized, "sparse: solve without a successful factorization");
        assert_eq!(b.len(), self.n, "right-hand side length");
        self.stats.solves += 1;
        if !b.iter().all(|v| v.is_finite()) {
            return Err(LinearSolverError::NotFinite { solver: SOLVER });
        }
        let n = self.n;
        let row_perm = PermRef::new_checked(&self.row_perm, &self.row_perm_inv, n);
        let col_perm = PermRef::new_checked(&self.col_perm, &self.col_perm_inv, n);
        self.lu.solve_in_place_with_conj(
            row_perm,
            col_perm,
            Conj::No,
            MatMut::from_column_major_slice_mut(b, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
        if !b.iter().all(|v| v.is_finite()) {
            return Err(LinearSolverError::NotFinite { solver: SOLVER });
        }
        Ok(())
    }

    fn stats(&self) -> LinearSolverStats {
        self.stats
    }
}

#[cfg(test)]
mod tests;
