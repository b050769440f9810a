//! Orderings of sparsity graphs, computed once at analysis: reverse Cuthill–McKee (band),
//! nested dissection (sparse LU), the symbolic fill count orderings are judged by, and the
//! state permutation solvers apply.
//!
//! Permutations follow one convention throughout: `perm[new] = old`, as
//! [`CsrPattern::permuted`](crate::linalg::CsrPattern::permuted).

pub mod nested_dissection;
pub mod rcm;
#[cfg(test)]
pub(crate) mod test_patterns;

pub use nested_dissection::nested_dissection;
pub use rcm::rcm;

use super::CsrPattern;

const NONE: usize = usize::MAX;

/// Number of entries (diagonal included) of the Cholesky factor `L` of the symmetrized
/// pattern `P (A + Aᵀ) Pᵀ`, with `perm[new] = old`: the fill an LU factorization with
/// diagonal pivots produces in each of `L` and `U`.
pub fn symmetric_factor_nnz(pattern: &CsrPattern, perm: &[usize]) -> usize {
    symmetric_factor_column_counts(pattern, perm).iter().sum()
}

/// The column counts (diagonal included) of that Cholesky factor `L`, in the permuted
/// numbering: what a factorization's flop count is computed from.
///
/// Elimination tree by Liu's path-compressed ancestor walk, then the row subtrees
/// (Liu, "The role of elimination trees in sparse factorization", SIAM J. Matrix Anal.
/// Appl. 11, 1990); time O(nnz(L)).
pub fn symmetric_factor_column_counts(pattern: &CsrPattern, perm: &[usize]) -> Vec<usize> {
    let n = pattern.nrows();
    assert_eq!(perm.len(), n, "permutation length");
    let b = pattern.symmetrized().permuted(perm);
    let mut parent = vec![NONE; n];
    let mut ancestor = vec![NONE; n];
    for i in 0..n {
        for &j in b.row(i) {
            if j >= i {
                break;
            }
            let mut r = j;
            while ancestor[r] != NONE && ancestor[r] != i {
                let next = ancestor[r];
                ancestor[r] = i;
                r = next;
            }
            if ancestor[r] == NONE {
                ancestor[r] = i;
                parent[r] = i;
            }
        }
    }
    // Row i of L is the union of the etree paths from each j < i in row i of B up to i.
    let mut mark = vec![NONE; n];
    let mut counts = vec![1; n];
    for i in 0..n {
        mark[i] = i;
        for &j in b.row(i) {
            if j >= i {
                break;
            }
            let mut r = j;
            while mark[r] != i {
                mark[r] = i;
                counts[r] += 1;
                r = parent[r];
            }
        }
    }
    counts
}

/// True when `perm` holds each of `0..n` exactly once.
pub fn is_permutation(perm: &[usize], n: usize) -> bool {
    if perm.len() != n {
        return false;
    }
    let mut seen = vec![false; n];
    for &p in perm {
        if p >= n || seen[p] {
            return false;
        }
        seen[p] = true;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_count_of_arrow_matrix_depends_on_order() {
        // Arrow: vertex 0 coupled to all others. Eliminating the hub first fills the
        // whole matrix (n(n+1)/2 entries); eliminating it last creates no fill (2n − 1).
        let n = 6;
        let p = CsrPattern::from_entries(n, n, (0..n).flat_map(|i| [(i, i), (0, i), (i, 0)]));
        let hub_first: Vec<usize> = (0..n).collect();
        let hub_last: Vec<usize> = (1..n).chain([0]).collect();
        assert_eq!(symmetric_factor_nnz(&p, &hub_first), n * (n + 1) / 2);
        assert_eq!(symmetric_factor_nnz(&p, &hub_last), 2 * n - 1);
    }

    #[test]
    fn permutation_check() {
        assert!(is_permutation(&[2, 0, 1], 3));
        assert!(!is_permutation(&[2, 0, 0], 3));
        assert!(!is_permutation(&[0, 1], 3));
        assert!(!is_permutation(&[0, 1, 3], 3));
    }
}

/// A symmetric state permutation fixed at analysis, for solvers that factorize `P M Pᵀ`:
/// `order[new] = old` and its inverse. The solve gathers the right-hand side into the new
/// order and scatters the solution back; both are O(n) and allocate nothing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StatePermutation {
    order: Vec<usize>,
    inverse: Vec<usize>,
}

impl StatePermutation {
    /// From `order[new] = old`; `None` when `order` is not a permutation of `0..len`.
    pub fn new(order: Vec<usize>) -> Option<Self> {
        let mut inverse = vec![usize::MAX; order.len()];
        for (new, &old) in order.iter().enumerate() {
            if old >= order.len() || inverse[old] != usize::MAX {
                return None;
            }
            inverse[old] = new;
        }
        Some(StatePermutation { order, inverse })
    }

    /// The identity permutation of `0..n`.
    pub fn identity(n: usize) -> Self {
        StatePermutation { order: (0..n).collect(), inverse: (0..n).collect() }
    }

    /// The number of states n it permutes.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True for the permutation of zero states.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// `order[new] = old`.
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    /// The new position of state `old`.
    pub fn new_of(&self, old: usize) -> usize {
        self.inverse[old]
    }

    /// The state that moved to position `new`.
    pub fn old_of(&self, new: usize) -> usize {
        self.order[new]
    }

    /// `dst[new] = src[old]` for the first `len()` entries of `dst`.
    pub fn gather(&self, src: &[f64], dst: &mut [f64]) {
        for (d, &old) in dst.iter_mut().zip(&self.order) {
            *d = src[old];
        }
    }

    /// `dst[old] = src[new]`.
    pub fn scatter(&self, src: &[f64], dst: &mut [f64]) {
        for (s, &old) in src.iter().zip(&self.order) {
            dst[old] = *s;
        }
    }
}
