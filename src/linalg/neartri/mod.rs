//! `near_tridiagonal`: block Thomas on the block-tridiagonal core plus a Woodbury
//! correction for the few blocks outside it (rings, T- and psi-junctions).
//!
//! `M = T + U Vᵀ`: `T` holds the three block diagonals; for every extra block `(i, j)`
//! (`|i − j| > 1`) with entries, `U` gets that block `E_ij` of `M` at block row `i` and `V`
//! the identity at block row `j`, so the correction rank is `k = bs × #extra blocks`
//! (the FhSim 3.1 manual's count). At factorization `Z = T⁻¹U` (k Thomas solves) and the LU of the
//! k×k capacitance matrix `S = I + VᵀZ`; a solve is
//!
//! ```text
//!   y = T⁻¹ b,   S δ = Vᵀ y,   x = y − Z δ        (Sherman–Morrison–Woodbury)
//! ```
//!
//! Detection works on the CSR pattern in state order: every block size 1–16 (and the
//! common object size of a multi-object system) is tried, the extra blocks counted, and the
//! partition with the lowest flop estimate (`woodbury_flops`) among the viable ones (the
//! FhSim 3.1 manual's rule `k < n/4`) is taken.

use std::collections::HashSet;

use super::blocktri::kernel::{new_core, ThomasCore, TriGather};
use super::blocktri::{classify_entries, factorize_core, thomas_flops};
use super::ordering::StatePermutation;
use super::{
    DenseLu, Jacobian, LinearSolver, LinearSolverError, LinearSolverStats, SolverDescription, StructureError,
    SystemStructure,
};

const SOLVER: &str = "near_tridiagonal";

/// Largest uniform block size detection tries (the fixed-kernel range).
pub const MAX_BLOCK_SIZE: usize = 16;

/// A near-tridiagonal partition: uniform blocks in state order (the last one padded when
/// `block_size` does not divide n) and the blocks outside the three diagonals.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NearTriStructure {
    /// States per block (uniform; the last block may be padded).
    pub block_size: usize,
    /// `ceil(n / block_size)`.
    pub n_blocks: usize,
    /// `(block row, block column)` with `|row − col| > 1`, sorted.
    pub extra_blocks: Vec<(usize, usize)>,
    /// Woodbury rank `k = block_size × extra_blocks.len()`.
    pub rank: usize,
}

/// Cost estimate of a factorization (see `thomas_flops`): the block Thomas of T, `k`
/// Thomas solves for `Z = T⁻¹U` (4·N·bs² flops each, weighted 2: matrix–vector work runs
/// at about half the rate of the block factorization, as measured on rings of 20 bodies)
/// and the LU of the k×k capacitance matrix.
pub(crate) fn woodbury_flops(n_blocks: usize, bs: usize, rank: usize) -> f64 {
    let k = rank as f64;
    thomas_flops(n_blocks, bs) + 2.0 * 4.0 * k * n_blocks as f64 * (bs as f64).powi(2) + 2.0 / 3.0 * k.powi(3)
}

/// The FhSim 3.1 manual's `DetectStructure`: the cheapest viable near-tridiagonal partition.
pub fn detect_near_tridiagonal(structure: &SystemStructure) -> Result<NearTriStructure, StructureError> {
    let n = structure.n();
    if n == 0 {
        return Err(StructureError::Invalid { solver: SOLVER, reason: "the system has no states".into() });
    }
    let mut candidates: Vec<usize> = (1..=MAX_BLOCK_SIZE.min(n)).collect();
    let objects = &structure.objects;
    if objects.len() >= 2 && objects.iter().all(|o| o.len == objects[0].len) && objects[0].len > MAX_BLOCK_SIZE {
        candidates.push(objects[0].len);
    }
    let viable = |k: usize| 4 * k < n;
    let mut best: Option<(f64, NearTriStructure)> = None;
    // The non-viable candidate with the smallest rank seen (a lower bound when counting
    // stopped early), for the error message.
    let mut closest: Option<(usize, usize, usize, bool)> = None;
    for bs in candidates {
        let nb = n.div_ceil(bs);
        if nb < 2 {
            continue;
        }
        let mut extra = HashSet::new();
        let mut complete = true;
        for (i, j) in structure.pattern.entries() {
            let (bi, bj) = (i / bs, j / bs);
            if bi.abs_diff(bj) > 1 && extra.insert((bi, bj)) && !viable(bs * extra.len()) {
                complete = false;
                break;
            }
        }
        let rank = bs * extra.len();
        if !viable(rank) {
            if closest.is_none_or(|c| rank < c.0) {
                closest = Some((rank, bs, extra.len(), complete));
            }
            continue;
        }
        let cost = woodbury_flops(nb, bs, rank);
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            let mut extra_blocks: Vec<_> = extra.into_iter().collect();
            extra_blocks.sort_unstable();
            best = Some((cost, NearTriStructure { block_size: bs, n_blocks: nb, extra_blocks, rank }));
        }
    }
    match (best, closest) {
        (Some((_, s)), _) => Ok(s),
        (None, Some((rank, bs, count, complete))) => Err(StructureError::NearTridiagonalNotViable {
            rank,
            limit: n / 4,
            reason: format!(
                "closest partition: block size {bs} with {}{count} blocks outside the block tridiagonal band",
                if complete { "" } else { "at least " }
            ),
        }),
        (None, None) => Err(StructureError::NearTridiagonalNotViable {
            rank: n,
            limit: n / 4,
            reason: "fewer than two blocks".into(),
        }),
    }
}

/// Analysis options of [`NearTriSolver`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NearTriParams {
    /// Use the runtime-size Thomas kernel even for block sizes 1–16.
    pub force_heap: bool,
}

/// The `near_tridiagonal` solver.
pub struct NearTriSolver {
    layout: NearTriStructure,
    /// Identity (state order); kept for the singular-row mapping of the shared core.
    perm: StatePermutation,
    core: Box<dyn ThomasCore>,
    tri_gather: TriGather,
    /// `(csr index, extra block, row-major offset)` of the entries in extra blocks.
    extra_slots: Vec<(usize, usize, usize)>,
    /// The extra blocks of `M` (row-major, `bs²` each).
    extra_values: Vec<f64>,
    /// `Z = T⁻¹U`, column-major `n_pad × k`.
    z: Vec<f64>,
    capacitance: DenseLu,
    work: Vec<f64>,
    delta: Vec<f64>,
    stats: LinearSolverStats,
}

impl NearTriSolver {
    /// Detects the cheapest viable partition ([`detect_near_tridiagonal`]) and sets the solver up
    /// on it.
    pub fn analyse(structure: &SystemStructure, params: NearTriParams) -> Result<Self, StructureError> {
        let layout = detect_near_tridiagonal(structure)?;
        Self::with_structure(structure, layout, params)
    }

    /// Sets the solver up on a given partition (its extra blocks must cover every entry
    /// outside the tridiagonal band).
    pub fn with_structure(
        structure: &SystemStructure,
        layout: NearTriStructure,
        params: NearTriParams,
    ) -> Result<Self, StructureError> {
        let n = structure.n();
        let bs = layout.block_size;
        let invalid = |reason: String| StructureError::Invalid { solver: SOLVER, reason };
        if bs == 0 || layout.n_blocks != n.div_ceil(bs) || layout.rank != bs * layout.extra_blocks.len() {
            return Err(invalid("inconsistent near-tridiagonal layout".into()));
        }
        let perm = StatePermutation::identity(n);
        let (tri_gather, outside) = classify_entries(SOLVER, &structure.pattern, &perm, bs)?;
        let mut extra_slots = Vec::with_capacity(outside.len());
        for (k, r, c) in outside {
            let e = layout
                .extra_blocks
                .binary_search(&(r / bs, c / bs))
                .map_err(|_| invalid(format!("entry ({r}, {c}) lies in no listed extra block")))?;
            extra_slots.push((k, e, (r % bs) * bs + c % bs));
        }
        let n_pad = layout.n_blocks * bs;
        let rank = layout.rank;
        Ok(NearTriSolver {
            core: new_core(bs, layout.n_blocks, params.force_heap),
            extra_values: vec![0.0; layout.extra_blocks.len() * bs * bs],
            z: vec![0.0; n_pad * rank],
            capacitance: DenseLu::new(rank),
            work: vec![0.0; n_pad],
            delta: vec![0.0; rank],
            layout,
            perm,
            tri_gather,
            extra_slots,
            stats: LinearSolverStats::default(),
        })
    }

    /// The partition the solver was set up on.
    pub fn layout(&self) -> &NearTriStructure {
        &self.layout
    }
}

impl LinearSolver for NearTriSolver {
    fn describe(&self) -> SolverDescription {
        let kernel = if self.core.is_fixed() { "fixed-size" } else { "heap" };
        SolverDescription {
            name: SOLVER.into(),
            block_size: Some(self.layout.block_size),
            n_blocks: Some(self.layout.n_blocks),
            detail: format!(
                "woodbury rank {} ({} extra blocks), {kernel} kernel",
                self.layout.rank,
                self.layout.extra_blocks.len()
            ),
            ..Default::default()
        }
    }

    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError> {
        self.stats.factorizations += 1;
        let bs = self.layout.block_size;
        self.extra_values.fill(0.0);
        let mut finite = true;
        for &(k, e, off) in &self.extra_slots {
            let v = -gamma * jac.values[k];
            finite &= v.is_finite();
            self.extra_values[e * bs * bs + off] = v;
        }
        if !finite {
            return Err(LinearSolverError::NotFinite { solver: SOLVER });
        }
        factorize_core(SOLVER, self.core.as_mut(), &self.perm, gamma, jac.values, &self.tri_gather)?;
        let rank = self.layout.rank;
        if rank == 0 {
            return Ok(());
        }
        let n_pad = self.work.len();
        // Z = T⁻¹U: column c of extra block e is column c of E_e placed at block row i.
        for (e, &(bi, _)) in self.layout.extra_blocks.iter().enumerate() {
            for c in 0..bs {
                let col = &mut self.z[(e * bs + c) * n_pad..(e * bs + c + 1) * n_pad];
                col.fill(0.0);
                for r in 0..bs {
                    col[bi * bs + r] = self.extra_values[e * bs * bs + r * bs + c];
                }
                self.core.solve_from(bi, col);
            }
        }
        // S = I + VᵀZ: row block e' of VᵀZ is block row j_{e'} of Z.
        let mut s = self.capacitance.matrix_mut();
        for t in 0..rank {
            let col = &self.z[t * n_pad..(t + 1) * n_pad];
            for (e2, &(_, bj)) in self.layout.extra_blocks.iter().enumerate() {
                for r in 0..bs {
                    s[(e2 * bs + r, t)] = col[bj * bs + r];
                }
            }
            s[(t, t)] += 1.0;
        }
        self.capacitance.factorize_in_place(SOLVER)
    }

    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError> {
        self.stats.solves += 1;
        let n = b.len();
        self.work[..n].copy_from_slice(b);
        self.work[n..].fill(0.0);
        self.core.solve(&mut self.work);
        let rank = self.layout.rank;
        if rank > 0 {
            let bs = self.layout.block_size;
            for (e, &(_, bj)) in self.layout.extra_blocks.iter().enumerate() {
                self.delta[e * bs..(e + 1) * bs].copy_from_slice(&self.work[bj * bs..(bj + 1) * bs]);
            }
            self.capacitance.solve_in_place(&mut self.delta);
            let n_pad = self.work.len();
            for (t, &d) in self.delta.iter().enumerate() {
                if d != 0.0 {
                    for (w, z) in self.work.iter_mut().zip(&self.z[t * n_pad..(t + 1) * n_pad]) {
                        *w -= z * d;
                    }
                }
            }
        }
        b.copy_from_slice(&self.work[..n]);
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

    fn check(structure: &SystemStructure, params: NearTriParams, seed: u64) -> NearTriStructure {
        let mut solver = NearTriSolver::analyse(structure, params).unwrap();
        let mut rng = XorShift64::new(seed);
        for (gamma, cond) in testing::value_cases() {
            let values = testing::random_jacobian(&structure.pattern, &mut rng, cond);
            let err = testing::solve_error_against_dense(&mut solver, structure, gamma, &values, &mut rng).unwrap();
            assert!(err < 1e-10, "relative error {err:e} ({cond:?}, {:?})", solver.describe());
        }
        solver.layout().clone()
    }

    #[test]
    fn rings_have_the_two_closing_blocks() {
        for (size, nodes) in [(6, 20), (13, 10), (6, 9)] {
            for multi in [false, true] {
                for force_heap in [false, true] {
                    let l = check(&testing::ring(nodes, size, multi), NearTriParams { force_heap }, 1);
                    assert_eq!(l.block_size, size);
                    assert_eq!(l.extra_blocks, vec![(0, nodes - 1), (nodes - 1, 0)]);
                    assert_eq!(l.rank, 2 * size);
                }
            }
        }
    }

    #[test]
    fn junctions_have_two_extra_blocks_per_branch() {
        let l = check(&testing::t_junction(12, 5, 6, false), NearTriParams::default(), 2);
        assert_eq!((l.block_size, l.extra_blocks.clone()), (6, vec![(6, 12), (12, 6)]));
        let l = check(&testing::t_junction(10, 4, 13, true), NearTriParams::default(), 3);
        assert_eq!(l.rank, 26);
        let l = check(&testing::psi_junction(15, 4, 6, false), NearTriParams::default(), 4);
        assert_eq!((l.block_size, l.extra_blocks.len(), l.rank), (6, 4, 24));
        let l = check(&testing::psi_junction(12, 3, 6, true), NearTriParams { force_heap: true }, 5);
        assert_eq!(l.extra_blocks.len(), 4);
    }

    #[test]
    fn pure_chains_and_groups_have_rank_zero() {
        for size in [6, 13] {
            for n in [1, 2, 3, 10] {
                let l = check(&testing::chain(n, size, true), NearTriParams::default(), n as u64);
                assert_eq!(l.rank, 0);
            }
        }
        for s in [testing::groups(&[4, 1, 5], 6), testing::small_dense(12)] {
            assert_eq!(check(&s, NearTriParams::default(), 11).rank, 0);
        }
        let l = check(&testing::chain(10, 13, false), NearTriParams::default(), 9);
        assert_eq!((l.block_size, l.rank), (13, 0));
    }

    #[test]
    fn mass_spring_rings() {
        for multi in [false, true] {
            let l = check(&testing::mass_spring_ring(15, multi), NearTriParams::default(), 7);
            assert_eq!((l.block_size, l.extra_blocks.len()), (6, 2));
        }
    }

    #[test]
    fn large_objects_use_the_object_block_size() {
        let l = check(&testing::ring(12, 17, true), NearTriParams::default(), 6);
        assert_eq!((l.block_size, l.rank), (17, 34));
    }

    #[test]
    fn meshes_and_short_rings_are_not_viable() {
        let err = detect_near_tridiagonal(&testing::mesh(8, 8, 6, false)).unwrap_err();
        match err {
            StructureError::NearTridiagonalNotViable { rank, limit, .. } => {
                assert_eq!(limit, 8 * 8 * 6 / 4);
                assert!(rank >= limit);
            }
            other => panic!("{other}"),
        }
        // A ring of 7 nodes of 6 states: k = 12 is not below n/4 = 10.5.
        let err = NearTriSolver::analyse(&testing::ring(7, 6, false), NearTriParams::default()).err().unwrap();
        assert!(matches!(err, StructureError::NearTridiagonalNotViable { .. }), "{err}");
        assert!(err.to_string().contains("not below n/4"), "{err}");
    }

    #[test]
    fn singular_matrix_is_reported() {
        let s = testing::ring(10, 6, false);
        let mut solver = NearTriSolver::analyse(&s, NearTriParams::default()).unwrap();
        let gamma = 0.5;
        let values: Vec<f64> = s.pattern.entries().map(|(i, j)| if i == j { 1.0 / gamma } else { 0.0 }).collect();
        let jac = Jacobian { pattern: &s.pattern, values: &values, dense: None };
        assert!(matches!(solver.factorize(gamma, &jac), Err(LinearSolverError::Singular { .. })));
    }
}
