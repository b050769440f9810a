//! Block Thomas kernels: block LU of a block-tridiagonal matrix without pivoting between
//! blocks and with partial pivoting inside each diagonal block.
//!
//! For blocks `L_i = M(i, i−1)`, `D_i = M(i, i)`, `U_i = M(i, i+1)`:
//!
//! ```text
//!   factorize:  D'_0 = D_0,   C_i = D'_i⁻¹ U_i,   D'_{i+1} = D_{i+1} − L_{i+1} C_i
//!   solve:      y_i = D'_i⁻¹ (b_i − L_i y_{i−1}),   x_i = y_i − C_i x_{i+1}
//! ```
//!
//! The algorithm is written once ([`Thomas`]) over [`BlockOps`]; [`Fixed<B, FMA>`] stores blocks
//! as stack arrays `[[f64; B]; B]` so the compiler sees every trip count (the FhSim 3.1 manual's
//! `Eigen::Matrix<double, bs, bs>` kernels for bs 1–16), [`Heap`] stores heap blocks of a
//! runtime size (its `MatrixXd` path). [`new_core`] is the one `match` that dispatches.

/// Where one CSR entry of J goes: value `csr` into `blocks[block]` (see [`Thomas`]'s
/// layout) at row-major offset `offset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct TriSlot {
    pub csr: u32,
    pub block: u32,
    pub offset: u32,
}

/// A run of consecutive CSR entries that land on consecutive offsets of one block:
/// `blocks[block][offset + t] ← −γ·values[csr + t]` for `t < len`. A dense block row of a
/// CSR row is one run, so assembling it is a scaled copy instead of an index lookup per
/// entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct TriRun {
    pub csr: u32,
    pub block: u32,
    pub offset: u32,
    pub len: u32,
}

/// The gather map of a block-tridiagonal matrix, grouped by block row so that the
/// factorization assembles each block row right before eliminating it (one pass over the
/// storage instead of three: the difference once it no longer fits in cache).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct TriGather {
    runs: Vec<TriRun>,
    /// Runs of block row `i`: `runs[row_start[i]..row_start[i + 1]]`.
    row_start: Vec<usize>,
    /// Bit `b` of `holes[i]`: block `3i + b` has entries no run writes, so it is cleared
    /// before the runs are copied in; a dense block is overwritten without being cleared.
    holes: Vec<u8>,
}

impl TriGather {
    /// From `(slot, block row)` pairs (distinct slots, in any order) of blocks of size
    /// `bs`: grouped by block row, sorted by CSR position, and merged into runs.
    pub(crate) fn new(n_blocks: usize, bs: usize, entries: &[(TriSlot, usize)]) -> Self {
        let mut by_row: Vec<(usize, TriSlot)> = entries.iter().map(|&(slot, row)| (row, slot)).collect();
        by_row.sort_unstable_by_key(|&(row, slot)| (row, slot.csr));
        let mut runs: Vec<TriRun> = Vec::new();
        let mut row_start = vec![0; n_blocks + 1];
        for (k, &(row, s)) in by_row.iter().enumerate() {
            let extends = k > 0
                && by_row[k - 1].0 == row
                && runs
                    .last()
                    .is_some_and(|r| r.block == s.block && r.csr + r.len == s.csr && r.offset + r.len == s.offset);
            match runs.last_mut() {
                Some(r) if extends => r.len += 1,
                _ => {
                    runs.push(TriRun { csr: s.csr, block: s.block, offset: s.offset, len: 1 });
                    row_start[row + 1] += 1;
                }
            }
        }
        for i in 0..n_blocks {
            row_start[i + 1] += row_start[i];
        }
        let mut covered = vec![[0usize; 3]; n_blocks];
        for &(row, s) in &by_row {
            covered[row][s.block as usize - 3 * row] += 1;
        }
        let holes =
            covered.iter().map(|c| (0..3).filter(|&b| c[b] < bs * bs).fold(0u8, |bits, b| bits | 1 << b)).collect();
        TriGather { runs, row_start, holes }
    }

    fn row(&self, i: usize) -> &[TriRun] {
        &self.runs[self.row_start[i]..self.row_start[i + 1]]
    }
}

/// Index of block `(row_block, col_block)` (`|row − col| ≤ 1`) in the storage.
pub(crate) fn block_index(row_block: usize, col_block: usize) -> usize {
    3 * row_block + 1 + col_block - row_block
}

/// Why a block factorization stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum BlockFailure {
    /// A block held a NaN or infinity (from the input, or overflow).
    NotFinite,
    Singular {
        row: usize,
        pivot: f64,
    },
}

/// The pivot criterion of [`DenseLu`](crate::linalg::DenseLu), `n·ε·max|A|`, applied to
/// each diagonal block (`n = bs`, `A` = the Schur-complement block being factorized).
pub(crate) fn pivot_threshold(max_abs: f64, bs: usize) -> f64 {
    max_abs * f64::EPSILON * bs as f64
}

/// Dense kernels on one square block, row-major.
pub(crate) trait BlockOps: Send {
    type Block: Clone + Send;
    type Piv: Clone + Send;
    /// The kernels are built for AVX2 + FMA: [`Thomas`] runs them through its `*_avx2_fma`
    /// entry points (x86_64 only: read nowhere else).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    const AVX2_FMA: bool = false;
    fn bs(&self) -> usize;
    fn zero_block(&self) -> Self::Block;
    fn zero_piv(&self) -> Self::Piv;
    fn flat_mut(b: &mut Self::Block) -> &mut [f64];
    /// `blocks[run] ← −γ·values[run]` for every run.
    #[inline(always)]
    fn scatter(blocks: &mut [Self::Block], gamma: f64, values: &[f64], runs: &[TriRun]) {
        for r in runs {
            let (csr, offset, len) = (r.csr as usize, r.offset as usize, r.len as usize);
            let dst = &mut Self::flat_mut(&mut blocks[r.block as usize])[offset..offset + len];
            for (d, &v) in dst.iter_mut().zip(&values[csr..csr + len]) {
                *d = -gamma * v;
            }
        }
    }
    /// In-place partial-pivoting LU. A pivot that is zero, non-finite or below
    /// [`pivot_threshold`] of the block is singular (row local to the block).
    fn lu(&mut self, a: &mut Self::Block, piv: &mut Self::Piv) -> Result<(), BlockFailure>;
    /// `x ← A⁻¹ x` with the factors of `lu`.
    fn solve_vec(&mut self, a: &Self::Block, piv: &Self::Piv, x: &mut [f64]);
    /// `X ← A⁻¹ X` with the factors of `lu`.
    fn solve_block(&mut self, a: &Self::Block, piv: &Self::Piv, x: &mut Self::Block);
    /// `C ← C − A B`.
    fn sub_mul_block(&mut self, c: &mut Self::Block, a: &Self::Block, b: &Self::Block);
    /// `y ← y − A x` (`y`, `x` of at least `bs` entries; the first `bs` are used).
    fn sub_mul_vec(&mut self, y: &mut [f64], a: &Self::Block, x: &[f64]);
}

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
use faer::linalg::lu::partial_pivoting::solve::{solve_in_place, solve_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::perm::PermRef;
use faer::{Accum, MatMut, MatRef, Par};

/// Multiply-add of the fixed kernels: `c + a·b`, fused when `FMA` (those kernels only run
/// inside [`Thomas`]'s AVX2 + FMA entry points, where `mul_add` is one instruction rather
/// than a libm call).
#[inline(always)]
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        c + a * b
    }
}

/// Compile-time block size `B`; `FMA` selects the build of the kernels for AVX2 + FMA,
/// chosen by [`new_core`] only where the CPU has both.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Fixed<const B: usize, const FMA: bool>;

// Index loops over the constant B are the point of these kernels (fully unrolled). Every
// method is `inline(always)` so that it is compiled inside the caller's instruction set.
// Rows being updated are copied into a local array: the accumulator then stays in
// registers across the whole inner reduction.
#[allow(clippy::needless_range_loop)]
impl<const B: usize, const FMA: bool> BlockOps for Fixed<B, FMA> {
    type Block = [[f64; B]; B];
    type Piv = [usize; B];
    const AVX2_FMA: bool = FMA;

    fn bs(&self) -> usize {
        B
    }
    fn zero_block(&self) -> Self::Block {
        [[0.0; B]; B]
    }
    fn zero_piv(&self) -> Self::Piv {
        [0; B]
    }
    #[inline(always)]
    fn flat_mut(b: &mut Self::Block) -> &mut [f64] {
        b.as_flattened_mut()
    }
    #[inline(always)]
    fn lu(&mut self, a: &mut Self::Block, piv: &mut Self::Piv) -> Result<(), BlockFailure> {
        // Column-wise lanes keep both reductions vectorizable; `v · 0` is NaN exactly
        // when v is not finite.
        let (mut max, mut nan) = ([0.0f64; B], [0.0f64; B]);
        for row in a.iter() {
            for j in 0..B {
                let v = row[j].abs();
                max[j] = if v > max[j] { v } else { max[j] };
                nan[j] += row[j] * 0.0;
            }
        }
        if nan.iter().any(|v| v.is_nan()) {
            return Err(BlockFailure::NotFinite);
        }
        let tiny = pivot_threshold(max.iter().fold(0.0, |m, &v| if v > m { v } else { m }), B);
        for k in 0..B {
            let mut p = k;
            let mut best = a[k][k].abs();
            for (i, row) in a.iter().enumerate().skip(k + 1) {
                if row[k].abs() > best {
                    best = row[k].abs();
                    p = i;
                }
            }
            piv[k] = p;
            if best.is_nan() || best <= tiny {
                return Err(BlockFailure::Singular { row: k, pivot: a[p][k] });
            }
            a.swap(k, p);
            let inv = 1.0 / a[k][k];
            // The pivot row with its first k+1 entries zeroed: each row below is then
            // updated over its whole (fixed) length, which compiles to full vectors
            // instead of a loop over the shrinking tail (the kernel ran 10% faster).
            let mut pivot_row = a[k];
            for j in 0..B {
                pivot_row[j] = if j > k { pivot_row[j] } else { 0.0 };
            }
            for row in a.iter_mut().skip(k + 1) {
                let l = row[k] * inv;
                for j in 0..B {
                    row[j] = madd::<FMA>(-l, pivot_row[j], row[j]);
                }
                row[k] = l;
            }
        }
        Ok(())
    }

    #[inline(always)]
    fn solve_vec(&mut self, a: &Self::Block, piv: &Self::Piv, x: &mut [f64]) {
        let x: &mut [f64; B] = (&mut x[..B]).try_into().expect("block-length slice");
        let mut v = *x;
        for k in 0..B {
            v.swap(k, piv[k]);
        }
        for i in 1..B {
            let mut s = v[i];
            for j in 0..i {
                s = madd::<FMA>(-a[i][j], v[j], s);
            }
            v[i] = s;
        }
        for i in (0..B).rev() {
            let mut s = v[i];
            for j in i + 1..B {
                s = madd::<FMA>(-a[i][j], v[j], s);
            }
            v[i] = s / a[i][i];
        }
        *x = v;
    }

    #[inline(always)]
    fn solve_block(&mut self, a: &Self::Block, piv: &Self::Piv, x: &mut Self::Block) {
        for k in 0..B {
            x.swap(k, piv[k]);
        }
        // Forward: row i of L⁻¹X from the rows above it, accumulated in registers.
        for i in 1..B {
            let mut acc = x[i];
            for j in 0..i {
                let l = -a[i][j];
                let xj = &x[j];
                for c in 0..B {
                    acc[c] = madd::<FMA>(l, xj[c], acc[c]);
                }
            }
            x[i] = acc;
        }
        // Backward: row i of U⁻¹(L⁻¹X) from the rows below it.
        for i in (0..B).rev() {
            let mut acc = x[i];
            for j in i + 1..B {
                let u = -a[i][j];
                let xj = &x[j];
                for c in 0..B {
                    acc[c] = madd::<FMA>(u, xj[c], acc[c]);
                }
            }
            let inv = 1.0 / a[i][i];
            for v in acc.iter_mut() {
                *v *= inv;
            }
            x[i] = acc;
        }
    }

    #[inline(always)]
    fn sub_mul_block(&mut self, c: &mut Self::Block, a: &Self::Block, b: &Self::Block) {
        for (ci, ai) in c.iter_mut().zip(a) {
            let mut acc = *ci;
            for (&aik, bk) in ai.iter().zip(b) {
                for j in 0..B {
                    acc[j] = madd::<FMA>(-aik, bk[j], acc[j]);
                }
            }
            *ci = acc;
        }
    }

    #[inline(always)]
    fn sub_mul_vec(&mut self, y: &mut [f64], a: &Self::Block, x: &[f64]) {
        let x: &[f64; B] = (&x[..B]).try_into().expect("block-length slice");
        for (yi, ai) in y[..B].iter_mut().zip(a) {
            let mut s = 0.0;
            for j in 0..B {
                s = madd::<FMA>(ai[j], x[j], s);
            }
            *yi -= s;
        }
    }
}

/// Runtime block size: every block a separate heap allocation of `bs²` values, handled by
/// faer's general dense kernels (its partial-pivoting LU, triangular solves and matmul), as
/// the FhSim 3.1 manual's `MatrixXd` / `PartialPivLU<MatrixXd>` path. Those are blocked and use the
/// SIMD width detected at run time, which is what large blocks need; for small blocks
/// their per-call overhead is what the fixed-size kernels avoid.
pub(crate) struct Heap {
    bs: usize,
    lu_mem: MemBuffer,
    solve_mem: MemBuffer,
}

impl Heap {
    pub(crate) fn new(bs: usize) -> Self {
        Heap {
            bs,
            lu_mem: MemBuffer::new(lu_in_place_scratch::<usize, f64>(bs, bs, Par::Seq, Default::default())),
            solve_mem: MemBuffer::new(solve_in_place_scratch::<usize, f64>(bs, bs, Par::Seq)),
        }
    }
}

impl BlockOps for Heap {
    type Block = Box<[f64]>;
    /// faer's row permutation and its inverse.
    type Piv = (Box<[usize]>, Box<[usize]>);

    fn bs(&self) -> usize {
        self.bs
    }
    fn zero_block(&self) -> Self::Block {
        vec![0.0; self.bs * self.bs].into_boxed_slice()
    }
    fn zero_piv(&self) -> Self::Piv {
        (vec![0; self.bs].into_boxed_slice(), vec![0; self.bs].into_boxed_slice())
    }
    fn flat_mut(b: &mut Self::Block) -> &mut [f64] {
        b
    }

    fn lu(&mut self, a: &mut Self::Block, piv: &mut Self::Piv) -> Result<(), BlockFailure> {
        let n = self.bs;
        if a.iter().any(|v| !v.is_finite()) {
            return Err(BlockFailure::NotFinite);
        }
        let tiny = pivot_threshold(a.iter().fold(0.0f64, |m, v| m.max(v.abs())), n);
        lu_in_place(
            MatMut::from_row_major_slice_mut(a, n, n),
            &mut piv.0,
            &mut piv.1,
            Par::Seq,
            MemStack::new(&mut self.lu_mem),
            Default::default(),
        );
        // faer does not stop at a zero pivot; check U's diagonal afterwards.
        match (0..n).find(|&k| a[k * n + k].is_nan() || a[k * n + k].abs() <= tiny) {
            Some(k) => Err(BlockFailure::Singular { row: k, pivot: a[k * n + k] }),
            None => Ok(()),
        }
    }

    fn solve_vec(&mut self, a: &Self::Block, piv: &Self::Piv, x: &mut [f64]) {
        let n = self.bs;
        let lu = MatRef::from_row_major_slice(a, n, n);
        solve_in_place(
            lu,
            lu,
            PermRef::new_checked(&piv.0, &piv.1, n),
            MatMut::from_column_major_slice_mut(&mut x[..n], n, 1),
            Par::Seq,
            MemStack::new(&mut self.solve_mem),
        );
    }

    fn solve_block(&mut self, a: &Self::Block, piv: &Self::Piv, x: &mut Self::Block) {
        let n = self.bs;
        let lu = MatRef::from_row_major_slice(a, n, n);
        solve_in_place(
            lu,
            lu,
            PermRef::new_checked(&piv.0, &piv.1, n),
            MatMut::from_row_major_slice_mut(x, n, n),
            Par::Seq,
            MemStack::new(&mut self.solve_mem),
        );
    }

    fn sub_mul_block(&mut self, c: &mut Self::Block, a: &Self::Block, b: &Self::Block) {
        let n = self.bs;
        matmul(
            MatMut::from_row_major_slice_mut(c, n, n),
            Accum::Add,
            MatRef::from_row_major_slice(a, n, n),
            MatRef::from_row_major_slice(b, n, n),
            -1.0,
            Par::Seq,
        );
    }

    fn sub_mul_vec(&mut self, y: &mut [f64], a: &Self::Block, x: &[f64]) {
        let n = self.bs;
        matmul(
            MatMut::from_column_major_slice_mut(&mut y[..n], n, 1),
            Accum::Add,
            MatRef::from_row_major_slice(a, n, n),
            MatRef::from_column_major_slice(&x[..n], n, 1),
            -1.0,
            Par::Seq,
        );
    }
}

/// The block-size-erased interface of a block Thomas factorization (one virtual call per
/// factorize/solve, never per block).
pub(crate) trait ThomasCore: Send {
    /// True for the compile-time kernels.
    fn is_fixed(&self) -> bool;
    /// Assembles `M = I − γJ` from `values` through `gather` (every other entry of the
    /// three block diagonals zero) and factorizes it in place, block row by block row; a
    /// singular row is numbered in block space.
    fn factorize(&mut self, gamma: f64, values: &[f64], gather: &TriGather) -> Result<(), BlockFailure>;
    /// `x ← M⁻¹ x` (`x` of length `n_blocks · block_size`) for an `x` that is zero before
    /// block `first_nonzero`: the forward sweep starts there (`0` for a general `x`).
    fn solve_from(&mut self, first_nonzero: usize, x: &mut [f64]);

    /// `x ← M⁻¹ x`.
    fn solve(&mut self, x: &mut [f64]) {
        self.solve_from(0, x);
    }
}

/// Storage: `blocks[3i] = L_i`, `blocks[3i + 1] = D_i`, `blocks[3i + 2] = U_i` (`L_0` and
/// `U_{N−1}` unused); after factorization `D_i` holds the LU of `D'_i` and `U_i` holds `C_i`.
pub(crate) struct Thomas<K: BlockOps> {
    ops: K,
    n_blocks: usize,
    blocks: Vec<K::Block>,
    piv: Vec<K::Piv>,
    fixed: bool,
}

impl<K: BlockOps> Thomas<K> {
    fn new(ops: K, n_blocks: usize, fixed: bool) -> Self {
        Thomas {
            blocks: vec![ops.zero_block(); 3 * n_blocks],
            piv: vec![ops.zero_piv(); n_blocks],
            ops,
            n_blocks,
            fixed,
        }
    }
}

impl<K: BlockOps> Thomas<K> {
    #[inline(always)]
    fn factorize_impl(&mut self, gamma: f64, values: &[f64], gather: &TriGather) -> Result<(), BlockFailure> {
        let bs = self.ops.bs();
        for i in 0..self.n_blocks {
            let holes = gather.holes[i];
            for (b, block) in self.blocks[3 * i..3 * i + 3].iter_mut().enumerate() {
                if holes & 1 << b != 0 {
                    K::flat_mut(block).fill(0.0);
                }
            }
            K::scatter(&mut self.blocks, gamma, values, gather.row(i));
            let d = K::flat_mut(&mut self.blocks[3 * i + 1]);
            for r in 0..bs {
                d[r * bs + r] += 1.0;
            }
            if i > 0 {
                // D_i ← D_i − L_i C_{i−1}
                let (before, after) = self.blocks.split_at_mut(3 * i);
                let (l, d) = after.split_at_mut(1);
                self.ops.sub_mul_block(&mut d[0], &l[0], &before[3 * i - 1]);
            }
            self.ops.lu(&mut self.blocks[3 * i + 1], &mut self.piv[i]).map_err(|f| match f {
                BlockFailure::Singular { row, pivot } => BlockFailure::Singular { row: i * bs + row, pivot },
                other => other,
            })?;
            if i + 1 < self.n_blocks {
                // C_i ← D'_i⁻¹ U_i
                let (d, u) = self.blocks.split_at_mut(3 * i + 2);
                self.ops.solve_block(&d[3 * i + 1], &self.piv[i], &mut u[0]);
            }
        }
        Ok(())
    }

    #[inline(always)]
    fn solve_impl(&mut self, first_nonzero: usize, x: &mut [f64]) {
        let bs = self.ops.bs();
        // Before the first non-zero block the forward sweep only produces zeros.
        for i in first_nonzero.min(self.n_blocks)..self.n_blocks {
            if i > first_nonzero {
                let (prev, cur) = x.split_at_mut(i * bs);
                self.ops.sub_mul_vec(cur, &self.blocks[3 * i], &prev[(i - 1) * bs..]);
            }
            self.ops.solve_vec(&self.blocks[3 * i + 1], &self.piv[i], &mut x[i * bs..(i + 1) * bs]);
        }
        for i in (0..self.n_blocks.saturating_sub(1)).rev() {
            let (cur, next) = x.split_at_mut((i + 1) * bs);
            self.ops.sub_mul_vec(&mut cur[i * bs..], &self.blocks[3 * i + 2], next);
        }
    }
}

// The entry points compiled with AVX2 and FMA enabled; everything they inline (the
// algorithm and the fixed kernels are `inline(always)`) is compiled for them too. They are
// methods rather than a wrapper taking a closure: a closure LLVM chose not to inline was
// compiled without the features, and `mul_add` in it became a call to the software `fma`
// (seen once while changing the kernels: 16× slower). Only called for kernels that
// [`new_core`] chose after detecting both features.
#[cfg(target_arch = "x86_64")]
impl<K: BlockOps> Thomas<K> {
    #[target_feature(enable = "avx2,fma")]
    unsafe fn factorize_avx2_fma(
        &mut self,
        gamma: f64,
        values: &[f64],
        gather: &TriGather,
    ) -> Result<(), BlockFailure> {
        self.factorize_impl(gamma, values, gather)
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn solve_avx2_fma(&mut self, first_nonzero: usize, x: &mut [f64]) {
        self.solve_impl(first_nonzero, x)
    }
}

impl<K: BlockOps> ThomasCore for Thomas<K> {
    fn is_fixed(&self) -> bool {
        self.fixed
    }

    fn factorize(&mut self, gamma: f64, values: &[f64], gather: &TriGather) -> Result<(), BlockFailure> {
        #[cfg(target_arch = "x86_64")]
        if K::AVX2_FMA {
            // SAFETY: `AVX2_FMA` kernels are only built by `new_core` on a CPU with both.
            return unsafe { self.factorize_avx2_fma(gamma, values, gather) };
        }
        self.factorize_impl(gamma, values, gather)
    }

    fn solve_from(&mut self, first_nonzero: usize, x: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if K::AVX2_FMA {
            // SAFETY: as in `factorize`.
            return unsafe { self.solve_avx2_fma(first_nonzero, x) };
        }
        self.solve_impl(first_nonzero, x)
    }
}

/// Largest block size with a compile-time kernel.
pub(crate) const MAX_FIXED_BLOCK_SIZE: usize = 16;

/// The block Thomas factorization for `n_blocks` blocks of size `bs`: a compile-time
/// kernel for `bs` in 1–16 unless `force_heap`, else the heap kernel.
pub(crate) fn new_core(bs: usize, n_blocks: usize, force_heap: bool) -> Box<dyn ThomasCore> {
    let fma = has_avx2_fma();
    macro_rules! dispatch {
        ($($b:literal)*) => {
            match bs {
                $($b if !force_heap && fma => Box::new(Thomas::new(Fixed::<$b, true>, n_blocks, true)),
                  $b if !force_heap => Box::new(Thomas::new(Fixed::<$b, false>, n_blocks, true)),)*
                _ => Box::new(Thomas::new(Heap::new(bs), n_blocks, false)),
            }
        };
    }
    dispatch!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// Whether the CPU runs the AVX2 + FMA build of the fixed kernels.
fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::testing::XorShift64;

    /// Random block-tridiagonal `M` (dense, row-major) and its slots, with J = (I − M)/γ.
    fn random_system(bs: usize, nb: usize, rng: &mut XorShift64) -> (Vec<f64>, TriGather, Vec<f64>) {
        let n = bs * nb;
        let mut m = vec![0.0; n * n];
        let mut slots = Vec::new();
        let mut j_values = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (bi, bj) = (i / bs, j / bs);
                if bi.abs_diff(bj) <= 1 {
                    // Small diagonal: the in-block pivoting is exercised.
                    let v = if i == j { 0.01 * rng.symmetric() } else { rng.symmetric() };
                    m[i * n + j] = v;
                    let slot = TriSlot {
                        csr: j_values.len() as u32,
                        block: block_index(bi, bj) as u32,
                        offset: ((i % bs) * bs + j % bs) as u32,
                    };
                    slots.push((slot, bi));
                    // γ = 1: J = I − M.
                    j_values.push(if i == j { 1.0 - v } else { -v });
                }
            }
        }
        (m, TriGather::new(nb, bs, &slots), j_values)
    }

    #[test]
    fn fixed_and_heap_kernels_invert_the_matrix() {
        let mut rng = XorShift64::new(11);
        for bs in [1, 2, 3, 5, 13, 16, 17] {
            for nb in [1, 2, 5] {
                let (m, slots, values) = random_system(bs, nb, &mut rng);
                let n = bs * nb;
                let x: Vec<f64> = (0..n).map(|_| rng.symmetric()).collect();
                let b: Vec<f64> = (0..n).map(|i| (0..n).map(|j| m[i * n + j] * x[j]).sum()).collect();
                for force_heap in [false, true] {
                    let mut core = new_core(bs, nb, force_heap);
                    assert_eq!(core.is_fixed(), bs <= 16 && !force_heap);
                    core.factorize(1.0, &values, &slots).unwrap();
                    let mut y = b.clone();
                    core.solve(&mut y);
                    let err = y.iter().zip(&x).fold(0.0f64, |e, (a, b)| e.max((a - b).abs()));
                    assert!(err < 1e-9, "bs {bs} nb {nb} heap {force_heap}: error {err:e}");
                }
            }
        }
    }

    /// Both builds of the fixed kernels (`new_core` picks one per CPU, so only one of them
    /// runs through it here) against the known solution.
    #[test]
    fn baseline_and_fma_builds_agree() {
        fn solve_with<const B: usize, const FMA: bool>(
            nb: usize,
            values: &[f64],
            g: &TriGather,
            b: &[f64],
        ) -> Vec<f64> {
            let mut core = Thomas::new(Fixed::<B, FMA>, nb, true);
            core.factorize(1.0, values, g).unwrap();
            let mut y = b.to_vec();
            core.solve(&mut y);
            y
        }
        let mut rng = XorShift64::new(5);
        let nb = 4;
        let (m, slots, values) = random_system(13, nb, &mut rng);
        let n = 13 * nb;
        let x: Vec<f64> = (0..n).map(|_| rng.symmetric()).collect();
        let b: Vec<f64> = (0..n).map(|i| (0..n).map(|j| m[i * n + j] * x[j]).sum()).collect();
        let mut builds = vec![solve_with::<13, false>(nb, &values, &slots, &b)];
        // The FMA build may only run where the CPU has AVX2 + FMA.
        if has_avx2_fma() {
            builds.push(solve_with::<13, true>(nb, &values, &slots, &b));
        }
        for y in builds {
            let err = y.iter().zip(&x).fold(0.0f64, |e, (a, b)| e.max((a - b).abs()));
            assert!(err < 1e-9, "error {err:e}");
        }
    }

    /// A block the pattern does not fill holds the previous factorization's fill-in until
    /// it is cleared: refactorizing with new values must give the new system's solution.
    #[test]
    fn refactorization_clears_blocks_the_pattern_leaves_open() {
        let (bs, nb) = (4, 5);
        let mut rng = XorShift64::new(23);
        let (m_dense, _, _) = random_system(bs, nb, &mut rng);
        let n = bs * nb;
        // Keep the diagonal blocks dense and one entry of each off-diagonal block.
        let keep = |i: usize, j: usize| i / bs == j / bs || (i % bs == 0 && j % bs == 1);
        let (mut slots, mut entries) = (Vec::new(), Vec::new());
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                if (i / bs).abs_diff(j / bs) <= 1 && keep(i, j) {
                    let slot = TriSlot {
                        csr: slots.len() as u32,
                        block: block_index(i / bs, j / bs) as u32,
                        offset: ((i % bs) * bs + j % bs) as u32,
                    };
                    slots.push((slot, i / bs));
                    entries.push((i, j));
                    m[i * n + j] = m_dense[i * n + j];
                }
            }
        }
        let gather = TriGather::new(nb, bs, &slots);
        // γ = 1: J = I − M.
        let values_of =
            |m: &[f64]| -> Vec<f64> { entries.iter().map(|&(i, j)| f64::from(i == j) - m[i * n + j]).collect() };
        for force_heap in [false, true] {
            let mut core = new_core(bs, nb, force_heap);
            core.factorize(1.0, &values_of(&m), &gather).unwrap();
            // New values in the same pattern.
            let m2: Vec<f64> = m.iter().map(|&v| if v != 0.0 { v * 1.5 } else { 0.0 }).collect();
            core.factorize(1.0, &values_of(&m2), &gather).unwrap();
            let x: Vec<f64> = (0..n).map(|_| rng.symmetric()).collect();
            let mut y: Vec<f64> = (0..n).map(|i| (0..n).map(|j| m2[i * n + j] * x[j]).sum()).collect();
            core.solve(&mut y);
            let err = y.iter().zip(&x).fold(0.0f64, |e, (a, b)| e.max((a - b).abs()));
            assert!(err < 1e-9, "heap {force_heap}: error {err:e}");
        }
    }

    #[test]
    fn zero_block_is_singular() {
        for force_heap in [false, true] {
            let mut core = new_core(3, 2, force_heap);
            // J = I/γ everywhere on the diagonal, nothing else: M = 0.
            let slots: Vec<(TriSlot, usize)> = (0..6u32)
                .map(|i| {
                    let b = i as usize / 3;
                    (TriSlot { csr: i, block: block_index(b, b) as u32, offset: (i % 3) * 4 }, b)
                })
                .collect();
            let gather = TriGather::new(2, 3, &slots);
            assert_eq!(core.factorize(0.5, &[2.0; 6], &gather), Err(BlockFailure::Singular { row: 0, pivot: 0.0 }));
            assert_eq!(core.factorize(0.5, &[f64::INFINITY; 6], &gather), Err(BlockFailure::NotFinite));
        }
    }
}
