//! `auto`'s cost model: the time of one factorization of `I − γJ` and one solve under each
//! direct Engine solver, estimated from what analysis knows (n, the half-bandwidth after
//! RCM, the block structure, the fill that the symbolic analysis of the nested-dissection
//! ordering predicts), in seconds of the machine the constants were measured on.
//!
//! Each estimate is a flop count divided by the rate that solver's kernel reaches, plus a
//! per-entry, per-row or per-block overhead. The rates and overheads are fitted to
//! `benches/auto_selection.rs` on an AMD EPYC with AVX2 and FMA (rustc 1.95, faer 0.24);
//! only their ratios matter to the choice, and those follow the kernels rather than the
//! clock:
//!
//! | solver | flops | rate | overhead |
//! |---|---|---|---|
//! | dense (faer, blocked) | ⅔ n³ | 33 Gflop/s · n/(n + 60) | 4.5 ns per entry of the n×n matrix |
//! | band (after RCM) | 2 n m_l (m_l + m_u) | 4.4 Gflop/s | 40 ns per row |
//! | sparse (simplicial, nested dissection) | Σ (c + 2c²) over the columns c of L | 1 Gflop/s | 10 ns per entry of L + U |
//! | block Thomas, Woodbury | 14/3 N b³, + 8 k N b² | 7 Gflop/s (b ≤ 16), 25 Gflop/s (b > 16) | 0.31 µs per block |
//! | iterative (ILUT + BiCGSTAB) | – | – | 60 ns per entry of J (the median of 20–150 measured on diagonally dominant values is about 40) |
//!
//! Two estimates are less certain than the others, and the rule that uses them asks for a
//! margin ([`SPARSE_PIVOT_RISK`], [`ITERATIVE_MARGIN`]):
//!
//! - the sparse fill assumes diagonal pivots. On the fixtures' own Jacobians at γ = 0.05
//!   partial pivoting leaves the diagonal and the factorization took 2–6 times the
//!   estimate (the 20×10 net cage 6.0×, the 1,000-segment line 4.6×), against 1.0–1.3 on
//!   diagonally dominant values;
//! - the iterative solver's time is its iteration count, a property of the values: 20–150
//!   ns per entry of J on diagonally dominant values and on the net cage, 600–1,200 ns on
//!   the bridles and the moored buoy. `auto` therefore runs it with a small iteration limit
//!   and a direct fallback ([`crate::linalg::fallback`]).
//!
//! A solver whose estimate is within [`MARGIN`] of another's is treated as a tie, which the
//! FhSim 3.1 manual's rule breaks.

use super::blocktri::dense_flops;
use super::ordering::{nested_dissection, symmetric_factor_column_counts};
use super::CsrPattern;

/// Dense LU: faer's blocked kernel at large n (flop/s).
pub const DENSE_RATE: f64 = 33e9;
/// Dense LU: the order at which faer reaches half of [`DENSE_RATE`].
pub const DENSE_HALF_RATE_N: f64 = 60.0;
/// Dense LU: assembling the n×n matrix from the CSR values and the solve, per entry (s).
pub const DENSE_ENTRY_S: f64 = 4.5e-9;
/// Band LU after RCM (flop/s).
pub const BAND_RATE: f64 = 4.4e9;
/// Band LU and solve: per row (s).
pub const BAND_ROW_S: f64 = 40e-9;
/// Sparse simplicial LU (flop/s).
pub const SPARSE_RATE: f64 = 1.0e9;
/// Sparse LU: the symbolic work per entry of L + U (s).
pub const SPARSE_ENTRY_S: f64 = 10e-9;
/// The factor by which the sparse estimate is raised for pivoting away from the diagonal.
pub const SPARSE_PIVOT_RISK: f64 = 2.0;
/// Block Thomas with the compile-time kernels, b ≤ 16 (flop/s).
pub const THOMAS_RATE: f64 = 7e9;
/// Block Thomas with faer's kernels, b > 16 (flop/s).
pub const THOMAS_HEAP_RATE: f64 = 25e9;
/// Block Thomas: per block row (s).
pub const THOMAS_BLOCK_S: f64 = 0.31e-6;
/// ILUT + BiCGSTAB: per entry of J, for a factorization and a solve of a few iterations (s).
pub const ITERATIVE_ENTRY_S: f64 = 60e-9;
/// The iterative solver is chosen only when the best direct estimate is this many times its own.
pub const ITERATIVE_MARGIN: f64 = 2.0;
/// Estimates closer than this factor are a tie.
pub const MARGIN: f64 = 1.1;

/// Dense LU of order n, assembled from the CSR values, and a solve.
pub fn dense_seconds(n: usize) -> f64 {
    let nf = n as f64;
    dense_flops(n) / (DENSE_RATE * nf / (nf + DENSE_HALF_RATE_N)) + DENSE_ENTRY_S * nf * nf
}

/// Band LU with half-bandwidths (lower, upper) and a solve: partial pivoting widens U by
/// the lower half-bandwidth (LAPACK's dgbtrf storage).
pub fn band_seconds(n: usize, lower: usize, upper: usize) -> f64 {
    let (n, ml, mu) = (n as f64, lower as f64, upper as f64);
    2.0 * n * ml * (ml + mu) / BAND_RATE + BAND_ROW_S * n
}

/// What the symbolic analysis predicts for a sparse LU with diagonal pivots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SparseFill {
    /// Entries of L + U.
    pub factor_nnz: usize,
    /// Flops of the factorization.
    pub flops: f64,
}

impl SparseFill {
    /// From the column counts of the Cholesky factor of the ordered `M + Mᵀ` (`pattern`
    /// with its diagonal) under the nested-dissection ordering the `sparse` solver uses.
    pub fn nested_dissection(pattern: &CsrPattern) -> SparseFill {
        let m = pattern.with_diagonal();
        let perm = nested_dissection(&m);
        let counts = symmetric_factor_column_counts(&m, &perm);
        let n = counts.len();
        let nnz_l: usize = counts.iter().sum();
        let flops = counts
            .iter()
            .map(|&c| {
                let c = (c - 1) as f64;
                c + 2.0 * c * c
            })
            .sum();
        SparseFill { factor_nnz: 2 * nnz_l - n, flops }
    }

    /// The estimated time of a factorization and a solve with diagonal pivots.
    pub fn seconds(&self) -> f64 {
        (self.flops + 2.0 * self.factor_nnz as f64) / SPARSE_RATE + SPARSE_ENTRY_S * self.factor_nnz as f64
    }
}

fn thomas_rate(bs: usize) -> f64 {
    if bs <= super::blocktri::kernel::MAX_FIXED_BLOCK_SIZE {
        THOMAS_RATE
    } else {
        THOMAS_HEAP_RATE
    }
}

/// Block Thomas on `n_blocks` blocks of size `bs`, and a solve.
pub fn thomas_seconds(n_blocks: usize, bs: usize) -> f64 {
    let (nb, b) = (n_blocks as f64, bs as f64);
    14.0 / 3.0 * nb * b.powi(3) / thomas_rate(bs) + THOMAS_BLOCK_S * nb
}

/// Block Thomas with a Woodbury correction of rank `rank` (k Thomas solves and the LU of
/// the k×k capacitance matrix), and a solve.
pub fn woodbury_seconds(n_blocks: usize, bs: usize, rank: usize) -> f64 {
    let (nb, b, k) = (n_blocks as f64, bs as f64, rank as f64);
    thomas_seconds(n_blocks, bs) + 8.0 * k * nb * b * b / thomas_rate(bs) + dense_flops(rank) / DENSE_RATE
}

/// ILUT + BiCGSTAB on a Jacobian of `nnz` entries, at the iteration counts of
/// diagonally dominant values.
pub fn iterative_seconds(nnz: usize) -> f64 {
    ITERATIVE_ENTRY_S * nnz as f64
}
