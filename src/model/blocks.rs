//! J as per-object blocks plus link blocks: `J[B, A] = ∂f_B/∂x_A` for every pair of stateful
//! objects that is coupled (B = A: the object's own block, including what flows back to it
//! through the ports). Each block is a view into the CSR values, mapped once at assembly.

use crate::linalg::{CsrPattern, SystemStructure};

/// One non-empty block of J.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianBlock {
    /// Row object and column object (indices into `SystemStructure::objects`).
    pub row_object: usize,
    /// The column object A (the block is ∂f_B/∂x_A).
    pub col_object: usize,
    /// The block's pattern in local coordinates (rows of B × states of A).
    pub pattern: CsrPattern,
    /// For each local entry, its index into the CSR values of J.
    pub csr_index: Vec<usize>,
}

impl JacobianBlock {
    /// The block's values, gathered from J's CSR values.
    pub fn gather(&self, csr_values: &[f64], out: &mut [f64]) {
        for (o, &k) in out.iter_mut().zip(&self.csr_index) {
            *o = csr_values[k];
        }
    }
}

/// All blocks of J, own blocks and link blocks, ordered by (row object, column object).
pub fn jacobian_blocks(structure: &SystemStructure, exact: &CsrPattern) -> Vec<JacobianBlock> {
    let owner: Vec<usize> = {
        let mut v = vec![0; structure.n()];
        for (k, r) in structure.objects.iter().enumerate() {
            v[r.offset..r.offset + r.len].fill(k);
        }
        v
    };
    // (row object, col object) → (local row, local col, CSR index) per entry.
    type Entries = std::collections::BTreeMap<(usize, usize), Vec<(usize, usize, usize)>>;
    let mut entries = Entries::new();
    for (i, j) in exact.entries() {
        let (b, a) = (owner[i], owner[j]);
        let k = structure.pattern.find(i, j).expect("the solver pattern contains the exact pattern");
        let (rb, ra) = (&structure.objects[b], &structure.objects[a]);
        entries.entry((b, a)).or_default().push((i - rb.offset, j - ra.offset, k));
    }
    entries
        .into_iter()
        .map(|((b, a), e)| {
            let (nr, nc) = (structure.objects[b].len, structure.objects[a].len);
            let pattern = CsrPattern::from_entries(nr, nc, e.iter().map(|&(i, j, _)| (i, j)));
            let mut csr_index = vec![0; pattern.nnz()];
            for &(i, j, k) in &e {
                csr_index[pattern.find(i, j).unwrap()] = k;
            }
            JacobianBlock { row_object: b, col_object: a, pattern, csr_index }
        })
        .collect()
}
