//! `block_tridiagonal`: block Thomas on a detected block-tridiagonal partition.
//!
//! Detection follows the FhSim 3.1 manual's four steps:
//! 1. **object chain** (two or more stateful SimObjects) — the objects and their
//!    port-Jacobian couplings form a path graph; walk it from an endpoint (the
//!    lowest-numbered one). All objects must have the same size, which becomes the block
//!    size; when the chain order differs from the state order the solver permutes the blocks.
//! 2. **intra-object** (a single SimObject) — a uniform block size in state order. The FhSim 3.1 manual scans for
//!    "the largest block size that divides the state count and matches the sparsity
//!    pattern"; taken literally the largest is always `n` (one dense block), so we take the
//!    *smallest* block size `bs ≤ 16` under which every entry lies in the block tridiagonal
//!    band: block Thomas costs ∝ `n·bs²`, so the smallest valid size is the fastest, and the
//!    cap keeps a 2D mesh (block tridiagonal only with one block per mesh row, whose size
//!    grows with the mesh) out of this solver, as the FhSim 3.1 manual routes meshes to `sparse`. When
//!    `bs` does not divide `n`, the last block is padded with identity rows.
//! 3. the partition is validated against the CSR pattern;
//! 4. otherwise [`StructureError::NotBlockTridiagonal`] names what broke it.
//!
//! The Jacobian is read from the CSR values through a gather map (CSR entry → block slot)
//! computed here once, so no N×N matrix exists (`needs_dense_jacobian() == false`).

pub(crate) mod kernel;

use std::collections::hash_map::DefaultHasher;
use std::hash::BuildHasherDefault;

use petgraph::graphmap::UnGraphMap;

use self::kernel::{block_index, new_core, BlockFailure, ThomasCore, TriGather, TriSlot};
use super::ordering::StatePermutation;
use super::{
    CsrPattern, Jacobian, LinearSolver, LinearSolverError, LinearSolverStats, SolverDescription, StructureError,
    SystemStructure,
};

const SOLVER: &str = "block_tridiagonal";

/// Largest block size the intra-object scan tries (the fixed-kernel range).
pub const MAX_INTRA_OBJECT_BLOCK_SIZE: usize = 16;

/// A block-tridiagonal partition of the states.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BlockPartition {
    /// States per block (the last block may be padded).
    pub block_size: usize,
    /// `ceil(n / block_size)`; the last block is padded when `block_size` does not divide n.
    pub n_blocks: usize,
    /// `order[new] = old`: the state order in which the blocks are contiguous.
    pub order: Vec<usize>,
    /// The objects (indices into `SystemStructure::objects`) in chain order, when the
    /// partition came from the object chain.
    pub chain: Option<Vec<usize>>,
}

impl BlockPartition {
    /// Blocks of `block_size` consecutive states in state order.
    pub fn uniform(n: usize, block_size: usize) -> Self {
        BlockPartition { block_size, n_blocks: n.div_ceil(block_size), order: (0..n).collect(), chain: None }
    }
}

/// The first entry `(row, col)` of `pattern` (original indices) whose blocks under
/// `order`/`bs` are not neighbours.
fn first_entry_outside(pattern: &CsrPattern, perm: &StatePermutation, bs: usize) -> Option<(usize, usize)> {
    pattern.entries().find(|&(i, j)| (perm.new_of(i) / bs).abs_diff(perm.new_of(j) / bs) > 1)
}

/// Cost estimate of a block Thomas factorization, in flops of the fixed-size kernels: per
/// block the LU of `D'_i` (⅔·bs³), `C_i = D'_i⁻¹U_i` (2·bs³) and `L_{i+1} C_i` (2·bs³). The
/// heap kernel (bs > 16) is weighted 1.4: on rings of 13-state bodies laid out in blocks of
/// 26 it ran at about 1/1.4 of the fixed kernels' flop rate (measured while choosing the
/// component solver's local solvers; only the ordering of the estimates matters).
pub(crate) fn thomas_flops(n_blocks: usize, bs: usize) -> f64 {
    let weight = if bs <= kernel::MAX_FIXED_BLOCK_SIZE { 1.0 } else { 1.4 };
    weight * 14.0 / 3.0 * n_blocks as f64 * (bs as f64).powi(3)
}

/// Flop estimate of a dense partial-pivoting LU.
pub(crate) fn dense_flops(n: usize) -> f64 {
    2.0 / 3.0 * (n as f64).powi(3)
}

/// An entry `(row, col)` that a block size leaves outside the block tridiagonal band.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct OutsideBand {
    pub block_size: usize,
    pub entry: (usize, usize),
}

/// The smallest block size in `1..=max_bs` (with at least `min_blocks` blocks) under which
/// `pattern`, in its own order, is block tridiagonal; on failure the largest size tried and
/// an entry outside its band (`None` when no size had enough blocks).
pub(crate) fn smallest_tridiagonal_block_size(
    pattern: &CsrPattern,
    max_bs: usize,
    min_blocks: usize,
) -> Result<usize, Option<OutsideBand>> {
    let n = pattern.nrows();
    // An entry at distance d needs 2·bs > d, and every bs ≥ d works: scan only between.
    let mut widest = None;
    let mut width = 0;
    for (i, j) in pattern.entries() {
        if widest.is_none() || i.abs_diff(j) > width {
            width = i.abs_diff(j);
            widest = Some((i, j));
        }
    }
    let lowest = width.div_ceil(2).max(1);
    let highest = max_bs.min(n.max(1));
    let mut failure = None;
    for bs in lowest..=highest {
        if n.div_ceil(bs) < min_blocks {
            break;
        }
        match pattern.entries().find(|&(i, j)| (i / bs).abs_diff(j / bs) > 1) {
            None => return Ok(bs),
            Some(entry) => failure = Some(OutsideBand { block_size: bs, entry }),
        }
    }
    // When no size was worth scanning, the widest entry breaks the largest allowed one.
    Err(failure.or_else(|| widest.filter(|_| lowest > highest).map(|entry| OutsideBand { block_size: highest, entry })))
}

/// Step 1: the stateful objects form a chain through their couplings.
fn detect_object_chain(structure: &SystemStructure) -> Result<BlockPartition, String> {
    let objects = &structure.objects;
    let m = objects.len();
    if m < 2 {
        return Err("fewer than two stateful SimObjects".into());
    }
    let name = |o: usize| objects[o].name.as_str();
    if let Some(o) = objects.iter().position(|o| o.len != objects[0].len) {
        return Err(format!(
            "object sizes differ ({} has {} states, {} has {})",
            name(0),
            objects[0].len,
            name(o),
            objects[o].len
        ));
    }
    // petgraph without its `std` feature takes the hasher explicitly; a fixed one keeps
    // neighbour iteration (and so the messages) deterministic.
    let mut graph: UnGraphMap<usize, (), BuildHasherDefault<DefaultHasher>> =
        UnGraphMap::with_capacity_and_hasher(m, structure.couplings.len(), Default::default());
    for o in 0..m {
        graph.add_node(o);
    }
    for &(a, b) in &structure.couplings {
        if a >= m || b >= m {
            return Err(format!("coupling ({a}, {b}) names an object that does not exist"));
        }
        if a != b {
            graph.add_edge(a, b, ());
        }
    }
    if let Some(o) = (0..m).find(|&o| graph.neighbors(o).count() > 2) {
        let nb: Vec<&str> = graph.neighbors(o).map(name).collect();
        return Err(format!(
            "object {} is coupled to {} objects ({}), a chain allows two",
            name(o),
            nb.len(),
            nb.join(", ")
        ));
    }
    let components = petgraph::algo::connected_components(&graph);
    if components > 1 {
        return Err(format!("the coupling graph has {components} connected components, a chain has one"));
    }
    // Walk from the lowest-numbered endpoint; a ring has none, so walk it from object 0 to
    // name the edge that closes it.
    let start = (0..m).find(|&o| graph.neighbors(o).count() <= 1);
    let mut chain = vec![start.unwrap_or(0)];
    let mut prev = None;
    while chain.len() < m {
        let cur = *chain.last().expect("non-empty");
        let next = graph.neighbors(cur).filter(|&o| Some(o) != prev).min().expect("connected");
        prev = Some(cur);
        chain.push(next);
    }
    if start.is_none() {
        return Err(format!(
            "objects {} and {} are coupled but not neighbours in the chain (the couplings form a ring)",
            name(chain[0]),
            name(chain[m - 1])
        ));
    }
    let bs = objects[0].len;
    let order: Vec<usize> = chain.iter().flat_map(|&o| objects[o].offset..objects[o].offset + bs).collect();
    let perm = StatePermutation::new(order.clone())
        .ok_or_else(|| "the object ranges do not tile the state vector".to_string())?;
    if perm.len() != structure.n() {
        return Err("the object ranges do not tile the state vector".into());
    }
    if let Some((i, j)) = first_entry_outside(&structure.pattern, &perm, bs) {
        let (a, b) = (chain[perm.new_of(i) / bs], chain[perm.new_of(j) / bs]);
        return Err(format!(
            "entry ({i}, {j}) couples objects {} and {}, which are not neighbours in the chain",
            name(a),
            name(b)
        ));
    }
    Ok(BlockPartition { block_size: bs, n_blocks: m, order, chain: Some(chain) })
}

/// Step 2: a uniform block size in state order.
fn detect_intra_object(structure: &SystemStructure) -> Result<BlockPartition, String> {
    let n = structure.n();
    if n == 0 {
        return Err("the system has no states".into());
    }
    match smallest_tridiagonal_block_size(&structure.pattern, MAX_INTRA_OBJECT_BLOCK_SIZE, 1) {
        Ok(bs) => Ok(BlockPartition::uniform(n, bs)),
        Err(Some(OutsideBand { block_size: bs, entry: (i, j) })) => Err(format!(
            "no block size up to {MAX_INTRA_OBJECT_BLOCK_SIZE} makes the pattern block tridiagonal \
             (entry ({i}, {j}) lies outside the block tridiagonal band for block size {bs})"
        )),
        Err(None) => {
            Err(format!("no block size up to {MAX_INTRA_OBJECT_BLOCK_SIZE} makes the pattern block tridiagonal"))
        }
    }
}

/// The FhSim 3.1 manual's detection: the object chain for two or more stateful SimObjects, the
/// intra-object scan for a single one, validated against the pattern. (The intra-object
/// scan is not applied to several objects: independent groups laid out one after the other
/// would pass it although they are no chain, and the FhSim 3.1 manual routes them to `component`.)
pub fn detect_block_tridiagonal(structure: &SystemStructure) -> Result<BlockPartition, StructureError> {
    let found =
        if structure.objects.len() >= 2 { detect_object_chain(structure) } else { detect_intra_object(structure) };
    found.map_err(|reason| StructureError::NotBlockTridiagonal { reason })
}

/// The gather map of the entries in the band, and those outside as `(csr index, new row,
/// new col)`.
pub(crate) type ClassifiedEntries = (TriGather, Vec<(usize, usize, usize)>);

/// The gather map of the CSR entries of `pattern` inside the block tridiagonal band of a
/// partition, and the entries outside it (`(csr index, new row, new col)`).
pub(crate) fn classify_entries(
    solver: &'static str,
    pattern: &CsrPattern,
    perm: &StatePermutation,
    bs: usize,
) -> Result<ClassifiedEntries, StructureError> {
    let n_blocks = perm.len().div_ceil(bs);
    let too_big = || StructureError::Invalid { solver, reason: "more than 2³² block entries".into() };
    let mut slots = Vec::with_capacity(pattern.nnz());
    let mut outside = Vec::new();
    for (k, (i, j)) in pattern.entries().enumerate() {
        let (r, c) = (perm.new_of(i), perm.new_of(j));
        let (bi, bj) = (r / bs, c / bs);
        if bi.abs_diff(bj) > 1 {
            outside.push((k, r, c));
            continue;
        }
        let slot = TriSlot {
            csr: u32::try_from(k).map_err(|_| too_big())?,
            block: u32::try_from(block_index(bi, bj)).map_err(|_| too_big())?,
            offset: u32::try_from((r % bs) * bs + c % bs).map_err(|_| too_big())?,
        };
        slots.push((slot, bi));
    }
    Ok((TriGather::new(n_blocks, bs, &slots), outside))
}

/// Assembles `I − γJ` into `core` and factorizes it, with the errors in the numbering of
/// the original states.
pub(crate) fn factorize_core(
    solver: &'static str,
    core: &mut dyn ThomasCore,
    perm: &StatePermutation,
    gamma: f64,
    values: &[f64],
    gather: &TriGather,
) -> Result<(), LinearSolverError> {
    core.factorize(gamma, values, gather).map_err(|f| match f {
        BlockFailure::NotFinite => LinearSolverError::NotFinite { solver },
        BlockFailure::Singular { row, pivot } => {
            LinearSolverError::Singular { solver, row: if row < perm.len() { perm.old_of(row) } else { row }, pivot }
        }
    })
}

/// Analysis options of [`BlockTriSolver`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BlockTriParams {
    /// Use the runtime-size kernel even for block sizes 1–16 (benchmarks).
    pub force_heap: bool,
}

/// The `block_tridiagonal` solver.
pub struct BlockTriSolver {
    partition: BlockPartition,
    perm: StatePermutation,
    core: Box<dyn ThomasCore>,
    gather: TriGather,
    work: Vec<f64>,
    stats: LinearSolverStats,
}

impl BlockTriSolver {
    /// Detects the partition ([`detect_block_tridiagonal`]) and sets the solver up.
    pub fn analyse(structure: &SystemStructure, params: BlockTriParams) -> Result<Self, StructureError> {
        let partition = detect_block_tridiagonal(structure)?;
        Self::with_partition(structure, partition, params)
    }

    /// Sets the solver up on a given partition, validated against the pattern.
    pub fn with_partition(
        structure: &SystemStructure,
        partition: BlockPartition,
        params: BlockTriParams,
    ) -> Result<Self, StructureError> {
        let n = structure.n();
        let bs = partition.block_size;
        let invalid = |reason: String| StructureError::NotBlockTridiagonal { reason };
        if bs == 0 || partition.n_blocks != n.div_ceil(bs) {
            return Err(invalid(format!("{} blocks of size {bs} do not cover {n} states", partition.n_blocks)));
        }
        let perm = StatePermutation::new(partition.order.clone())
            .filter(|p| p.len() == n)
            .ok_or_else(|| invalid("the block order is not a permutation of the states".into()))?;
        let (gather, outside) = classify_entries(SOLVER, &structure.pattern, &perm, bs)?;
        if let Some(&(k, _, _)) = outside.first() {
            let (i, j) = structure.pattern.entries().nth(k).expect("entry index");
            return Err(invalid(format!(
                "entry ({i}, {j}) lies outside the block tridiagonal band for block size {bs}"
            )));
        }
        Ok(BlockTriSolver {
            core: new_core(bs, partition.n_blocks, params.force_heap),
            work: vec![0.0; partition.n_blocks * bs],
            partition,
            perm,
            gather,
            stats: LinearSolverStats::default(),
        })
    }

    /// The partition the solver was set up on.
    pub fn partition(&self) -> &BlockPartition {
        &self.partition
    }
}

impl LinearSolver for BlockTriSolver {
    fn describe(&self) -> SolverDescription {
        let kernel = if self.core.is_fixed() { "fixed-size" } else { "heap" };
        let origin = if self.partition.chain.is_some() { "object chain" } else { "intra-object" };
        SolverDescription {
            name: SOLVER.into(),
            block_size: Some(self.partition.block_size),
            n_blocks: Some(self.partition.n_blocks),
            detail: format!("{origin}, {kernel} kernel"),
            ..Default::default()
        }
    }

    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError> {
        self.stats.factorizations += 1;
        factorize_core(SOLVER, self.core.as_mut(), &self.perm, gamma, jac.values, &self.gather)
    }

    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError> {
        self.stats.solves += 1;
        self.perm.gather(b, &mut self.work);
        self.core.solve(&mut self.work);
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
    use crate::linalg::testing::{self, XorShift64};

    fn check(structure: &SystemStructure, params: BlockTriParams, seed: u64) -> SolverDescription {
        let mut solver = BlockTriSolver::analyse(structure, params).unwrap();
        let mut rng = XorShift64::new(seed);
        for (gamma, cond) in testing::value_cases() {
            let values = testing::random_jacobian(&structure.pattern, &mut rng, cond);
            let err = testing::solve_error_against_dense(&mut solver, structure, gamma, &values, &mut rng).unwrap();
            assert!(err < 1e-10, "relative error {err:e} ({cond:?}, {:?})", solver.describe());
        }
        solver.describe()
    }

    #[test]
    fn object_chains_use_object_blocks() {
        for size in [6, 13] {
            for n in [1, 2, 3, 10] {
                for force_heap in [false, true] {
                    let d = check(&testing::chain(n, size, true), BlockTriParams { force_heap }, n as u64);
                    assert_eq!(d.detail.contains("fixed-size"), !force_heap);
                    if n == 1 {
                        // One dense object: the smallest valid partition is two half-blocks.
                        assert_eq!((d.block_size, d.n_blocks), (Some(size.div_ceil(2)), Some(2)));
                    } else {
                        assert_eq!((d.block_size, d.n_blocks), (Some(size), Some(n)), "{d:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn chain_in_scrambled_state_order_is_permuted() {
        let s = testing::scrambled_chain(10, 6);
        let p = detect_block_tridiagonal(&s).unwrap();
        assert_eq!(p.block_size, 6);
        let chain = p.chain.clone().unwrap();
        assert_eq!(chain.len(), 10);
        // Consecutive chain objects are coupled.
        assert!(chain.windows(2).all(|w| s.couplings.contains(&(w[0].min(w[1]), w[0].max(w[1])))));
        check(&s, BlockTriParams::default(), 3);
    }

    #[test]
    fn single_object_chain_finds_the_node_block_size() {
        for size in [6, 13] {
            for n in [2, 3, 10] {
                let s = testing::chain(n, size, false);
                let d = check(&s, BlockTriParams::default(), 7);
                assert_eq!(d.block_size, Some(size), "{d:?}");
                assert_eq!(d.detail, "intra-object, fixed-size kernel");
            }
        }
        // 20 nodes of 17 states: beyond the scan cap, so not block tridiagonal.
        assert!(detect_block_tridiagonal(&testing::chain(20, 17, false)).is_err());
        // ...but as a multi-object chain it is, on the heap kernel.
        let d = check(&testing::chain(5, 17, true), BlockTriParams::default(), 8);
        assert_eq!((d.block_size, d.detail.as_str()), (Some(17), "object chain, heap kernel"));
    }

    #[test]
    fn mass_spring_chains_use_node_blocks() {
        for multi in [false, true] {
            let d = check(&testing::mass_spring_chain(12, multi), BlockTriParams::default(), 6);
            assert_eq!((d.block_size, d.n_blocks), (Some(6), Some(12)), "{d:?}");
        }
        assert!(detect_block_tridiagonal(&testing::mass_spring_ring(12, false)).is_err());
    }

    #[test]
    fn small_dense_object_is_two_blocks() {
        let d = check(&testing::small_dense(12), BlockTriParams::default(), 4);
        assert_eq!((d.block_size, d.n_blocks), (Some(6), Some(2)));
    }

    #[test]
    fn padding_when_the_block_size_does_not_divide_n() {
        // Scalar pentadiagonal of size 11: block size 2, last block padded.
        let n: usize = 11;
        let e = (0..n).flat_map(|i| (i.saturating_sub(2)..(i + 3).min(n)).map(move |j| (i, j)));
        let s = SystemStructure::single(CsrPattern::from_entries(n, n, e));
        let d = check(&s, BlockTriParams::default(), 2);
        assert_eq!((d.block_size, d.n_blocks), (Some(2), Some(6)));
    }

    #[test]
    fn rings_meshes_and_junctions_are_rejected_with_a_reason() {
        let err = detect_block_tridiagonal(&testing::ring(10, 6, true)).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("objects M0 and M9 are coupled but not neighbours"), "{msg}");
        let err = BlockTriSolver::analyse(&testing::ring(20, 6, false), BlockTriParams::default()).err().unwrap();
        assert!(matches!(err, StructureError::NotBlockTridiagonal { .. }));
        let msg = err.to_string();
        assert!(msg.contains("entry (0, 119) lies outside the block tridiagonal band for block size 16"), "{msg}");
        let err = detect_block_tridiagonal(&testing::mesh(6, 6, 6, false)).unwrap_err();
        assert!(matches!(err, StructureError::NotBlockTridiagonal { .. }), "{err}");
        let err = detect_block_tridiagonal(&testing::mesh(4, 4, 6, true)).unwrap_err().to_string();
        assert!(err.contains("is coupled to"), "{err}");
        let err = detect_block_tridiagonal(&testing::t_junction(8, 3, 6, true)).unwrap_err().to_string();
        assert!(err.contains("object M4 is coupled to 3 objects (M3, M5, M8)"), "{err}");
        // Couplings that miss a pattern entry: the pattern decides.
        let mut s = testing::chain(4, 6, true);
        s.pattern = CsrPattern::from_entries(24, 24, s.pattern.entries().chain([(0, 23)]));
        let err = detect_block_tridiagonal(&s).unwrap_err().to_string();
        assert!(err.contains("entry (0, 23) couples objects M0 and M3, which are not neighbours"), "{err}");
        let err = detect_block_tridiagonal(&testing::groups(&[4, 4], 6)).unwrap_err().to_string();
        assert!(err.contains("2 connected components"), "{err}");
    }

    #[test]
    fn a_partition_that_misses_entries_is_rejected() {
        let s = testing::chain(4, 6, true);
        let err = BlockTriSolver::with_partition(&s, BlockPartition::uniform(24, 3), BlockTriParams::default())
            .err()
            .unwrap();
        assert!(err.to_string().contains("lies outside the block tridiagonal band for block size 3"), "{err}");
    }

    #[test]
    fn zero_scalar_pivot_is_singular_not_garbage() {
        // Block Thomas does not pivot between blocks: a tridiagonal M with zero diagonal
        // (fine for dense LU with pivoting) must be reported, not solved wrongly.
        let n = 40;
        let s = SystemStructure::single(CsrPattern::from_entries(
            n,
            n,
            (0..n).flat_map(|i| [(i, i), (i, (i + 1).min(n - 1)), (i, i.saturating_sub(1))]),
        ));
        let mut solver = BlockTriSolver::analyse(&s, BlockTriParams::default()).unwrap();
        assert_eq!(solver.describe().block_size, Some(1));
        let values: Vec<f64> = s.pattern.entries().map(|(i, j)| if i == j { 1.0 } else { 0.5 }).collect();
        let err = solver.factorize(1.0, &Jacobian { pattern: &s.pattern, values: &values, dense: None }).unwrap_err();
        assert!(matches!(err, LinearSolverError::Singular { row: 0, .. }), "{err}");
    }

    #[test]
    fn singular_and_non_finite_matrices_are_reported() {
        let s = testing::chain(3, 6, true);
        let mut solver = BlockTriSolver::analyse(&s, BlockTriParams::default()).unwrap();
        let gamma = 0.25;
        let values: Vec<f64> = s.pattern.entries().map(|(i, j)| if i == j { 1.0 / gamma } else { 0.0 }).collect();
        let jac = Jacobian { pattern: &s.pattern, values: &values, dense: None };
        assert!(matches!(
            solver.factorize(gamma, &jac),
            Err(LinearSolverError::Singular { solver: "block_tridiagonal", row: 0, .. })
        ));
        let nan = vec![f64::NAN; s.pattern.nnz()];
        let jac = Jacobian { pattern: &s.pattern, values: &nan, dense: None };
        assert!(matches!(solver.factorize(gamma, &jac), Err(LinearSolverError::NotFinite { .. })));
    }
}
