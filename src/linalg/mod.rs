//! Linear algebra for the Newton systems `(I − γJ) Δx = r`.
//!
//! Every solver lives in its own folder behind one three-phase interface, as faer and
//! SUNDIALS separate them:
//!
//! 1. **analyse** — a solver's constructor takes the [`SystemStructure`] (the fixed CSR
//!    pattern of J and the SimObject topology) and does all ordering / symbolic work once;
//! 2. **factorize(γ, J)** — numeric work for `M = I − γJ`, reusing the symbolic part;
//! 3. **solve** — `M x = b` in place.
//!
//! The Jacobian reaches a solver as [`Jacobian`]: values in the fixed CSR pattern, plus a
//! dense N×N matrix *only* for solvers whose [`LinearSolver::needs_dense_jacobian`] is true
//! (the "dense Jacobian bypass": nobody else ever causes one to be allocated).
//!
//! Nothing in this module knows about ODEs, XML or SimObjects beyond the index ranges in
//! [`SystemStructure`].

pub mod band;
pub mod blocktri;
pub mod component;
pub mod cost;
pub mod dense;
pub mod factory;
pub mod fallback;
pub mod ilut;
pub mod iterative;
pub mod krylov;
pub mod neartri;
pub mod ordering;
pub mod pattern;
pub mod select;
pub mod sparse;
pub mod sundials_dense;
#[cfg(any(test, feature = "testing"))]
pub mod testing;

pub use dense::{DenseLu, DenseMat};
pub use pattern::CsrPattern;
pub use sparse::{SparseLuSolver, SparseOrdering, SparseParams};

use thiserror::Error;

/// A stateful SimObject's slice of the state vector, in state order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjectRange {
    /// The object's `Name` from the input (`system` for the anonymous whole-system object).
    pub name: String,
    /// Index of the object's first state in the state vector.
    pub offset: usize,
    /// Number of states the object owns.
    pub len: usize,
}

/// What a solver may look at when it analyses the system: fixed for the whole run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SystemStructure {
    /// Pattern of J (square, N×N). The diagonal is always included, since `I − γJ` has it.
    pub pattern: CsrPattern,
    /// Stateful SimObjects in state-vector order; their ranges tile `0..N`.
    pub objects: Vec<ObjectRange>,
    /// Pairs `(a, b)` with `a < b` of stateful objects (indices into `objects`) whose states
    /// are coupled in J in either direction (port-Jacobian links). Each pair once, sorted.
    pub couplings: Vec<(usize, usize)>,
}

impl SystemStructure {
    /// A structure with one anonymous object covering the whole pattern (tests, benches).
    pub fn single(pattern: CsrPattern) -> Self {
        let n = pattern.nrows();
        SystemStructure {
            pattern,
            objects: vec![ObjectRange { name: "system".into(), offset: 0, len: n }],
            couplings: Vec::new(),
        }
    }

    /// The system size N (rows of the pattern).
    pub fn n(&self) -> usize {
        self.pattern.nrows()
    }

    /// Fraction of structurally non-zero entries, nnz / N².
    pub fn density(&self) -> f64 {
        let n = self.n() as f64;
        if n == 0.0 {
            return 0.0;
        }
        self.pattern.nnz() as f64 / (n * n)
    }
}

/// The Jacobian J = ∂f/∂x as handed to [`LinearSolver::factorize`].
#[derive(Clone, Copy, Debug)]
pub struct Jacobian<'a> {
    /// The fixed pattern the solver was analysed on.
    pub pattern: &'a CsrPattern,
    /// One value per pattern entry, in CSR order.
    pub values: &'a [f64],
    /// The same matrix densely; `Some` only when the solver asked for it.
    pub dense: Option<&'a DenseMat>,
}

/// How the integrator must treat a solver (SUNDIALS' `SUNLinearSolver_Type`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverKind {
    /// Solves `M x = b` exactly up to rounding.
    Direct,
    /// Solves to a tolerance; may fail to converge (a recoverable failure).
    Iterative,
}

/// Counters a solver keeps over its lifetime.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearSolverStats {
    /// Calls to [`LinearSolver::factorize`].
    pub factorizations: u64,
    /// Calls to [`LinearSolver::solve_in_place`].
    pub solves: u64,
    /// Krylov iterations summed over all solves (0 for direct solvers).
    pub iterations: u64,
    /// Solves that did not reach the tolerance.
    pub conv_fails: u64,
    /// Preconditioner applications.
    pub prec_solves: u64,
}

/// What the solver chose at analysis (for `fhsim check` and the run statistics).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolverDescription {
    /// Resolved solver keyword (`dense`, `band`, `block_tridiagonal`, …).
    pub name: String,
    /// Band solvers: half-bandwidths after reordering.
    pub bandwidth_lower: Option<usize>,
    /// Upper half-bandwidth (with `bandwidth_lower`).
    pub bandwidth_upper: Option<usize>,
    /// Block solvers: block size and number of blocks.
    pub block_size: Option<usize>,
    /// Number of blocks (with `block_size`).
    pub n_blocks: Option<usize>,
    /// Component solver: number of connected components.
    pub n_components: Option<usize>,
    /// Sparse LU: entries of L + U after the symbolic factorization.
    pub factor_nnz: Option<usize>,
    /// Free text, e.g. "ordering nd" or "woodbury rank 12".
    pub detail: String,
}

/// A numeric failure in factorize or solve. All are recoverable for an integrator: it may
/// refresh the Jacobian or cut the step.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum LinearSolverError {
    /// A zero, tiny or non-finite pivot: `I − γJ` is (numerically) singular.
    #[error("{solver}: matrix is numerically singular (pivot {pivot:e} at row {row})")]
    Singular {
        /// The solver's keyword.
        solver: &'static str,
        /// Row of the failing pivot, mapped back to state order where the solver permutes.
        row: usize,
        /// The pivot's value (0 for a structurally zero pivot).
        pivot: f64,
    },
    /// An iterative solver did not reach its tolerance (iteration limit exhausted, or a breakdown).
    #[error("{solver}: no convergence after {iterations} iterations (relative residual {residual:e})")]
    NoConvergence {
        /// The solver's keyword.
        solver: &'static str,
        /// Iterations performed.
        iterations: usize,
        /// The relative residual ‖b − M x‖₂ / ‖b‖₂ reached.
        residual: f64,
    },
    /// A NaN or infinity in the matrix or the right-hand side.
    #[error("{solver}: non-finite value in the matrix or right-hand side")]
    NotFinite {
        /// The solver's keyword.
        solver: &'static str,
    },
}

/// A failure at analysis: the structure the solver needs is not there. Fatal (a
/// configuration error reported at startup).
#[derive(Clone, Debug, Error, PartialEq)]
pub enum StructureError {
    /// `block_tridiagonal` found no block-tridiagonal partition of the pattern.
    #[error("block_tridiagonal: no block-tridiagonal structure: {reason}")]
    NotBlockTridiagonal {
        /// What broke the structure, for the error message.
        reason: String,
    },
    /// `near_tridiagonal`: every partition needs a Woodbury correction of rank k ≥ n/4.
    #[error(
        "near_tridiagonal: structure not viable: correction rank k = {rank} is not below n/4 = {limit} ({reason})"
    )]
    NearTridiagonalNotViable {
        /// The smallest correction rank k found (a lower bound when counting stopped early).
        rank: usize,
        /// n/4, the rank the correction must stay below.
        limit: usize,
        /// Which partition came closest (or why there is none), for the error message.
        reason: String,
    },
    /// Any other structural problem (non-square pattern, inconsistent partition, bad parameter, …).
    #[error("{solver}: {reason}")]
    Invalid {
        /// The solver's keyword.
        solver: &'static str,
        /// What is wrong, for the error message.
        reason: String,
    },
}

/// The interface every linear solver implements (analysis happens in its constructor).
pub trait LinearSolver: Send {
    /// The resolved keyword and what analysis found.
    fn describe(&self) -> SolverDescription;

    /// Direct or iterative (SUNDIALS' `SUNLinSolGetType`); direct unless the solver says otherwise.
    fn kind(&self) -> SolverKind {
        SolverKind::Direct
    }

    /// True when [`Jacobian::dense`] must be provided to [`LinearSolver::factorize`].
    fn needs_dense_jacobian(&self) -> bool {
        false
    }

    /// Numeric phase: factorize `M = I − γJ` (`J` in the pattern given at analysis).
    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError>;

    /// Solve `M x = b` in place (`b` on entry, `x` on return).
    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError>;

    /// The counters accumulated since construction.
    fn stats(&self) -> LinearSolverStats;

    /// What the solver carries from one factorization to the next besides the factors (a
    /// fallback it took), for checkpoints: nothing unless a solver says so.
    fn save_history(&self) -> crate::checkpoint::Value {
        crate::checkpoint::Value::empty()
    }

    /// Take what [`LinearSolver::save_history`] saved, before the factors are rebuilt.
    fn load_history(&mut self, saved: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        crate::checkpoint::persist::Fields::of(saved, &[]).map(|_| ())
    }
}

/// `y ← (I − γJ) x` from the CSR values; shared by iterative solvers and tests.
pub fn newton_matrix_mul(gamma: f64, jac: &Jacobian<'_>, x: &[f64], y: &mut [f64]) {
    let p = jac.pattern;
    for i in 0..p.nrows() {
        let mut acc = 0.0;
        for k in p.row_range(i) {
            acc += jac.values[k] * x[p.col_idx()[k]];
        }
        y[i] = x[i] - gamma * acc;
    }
}
