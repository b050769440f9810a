//! Fill-reducing orderings of sparse patterns, computed once at analysis, and the symbolic
//! fill count they are judged by.
//!
//! Permutations follow one convention throughout: `perm[new] = old`.

pub mod nested_dissection;
#[cfg(test)]
pub(crate) mod test_patterns;

pub use nested_dissection::nested_dissection;

use super::CsrPattern;

const NONE: usize = usize::MAX;

/// Number of entries (diagonal included) of the Cholesky factor `L` of the symmetrized
/// pattern `P (A + Aᵀ) Pᵀ`, with `perm[new] = old`: the fill an LU factorization with
/// diagonal pivots produces in each of `L` and `U`.
///
/// Elimination tree by Liu's path-compressed ancestor walk, then the row subtrees
/// (Liu, "The role of elimination trees in sparse factorization", SIAM J. Matrix Anal.
/// Appl. 11, 1990); time O(nnz(L)).
pub fn symmetric_factor_nnz(pattern: &CsrPattern, perm: &[usize]) -> usize {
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
    let mut nnz = n;
    for i in 0..n {
        mark[i] = i;
        for &j in b.row(i) {
            if j >= i {
                break;
            }
            let mut r = j;
            while mark[r] != i {
                mark[r] = i;
                nnz += 1;
                r = parent[r];
            }
        }
    }
    nnz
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
