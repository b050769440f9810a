//! Krylov methods on abstract operators: one GMRES (SUNDIALS' SPGMR: scaled, preconditioned,
//! modified Gram–Schmidt, restarted) that serves both the Engine's `iterative_gmres` and the
//! SUNDIALS-side `SPGMR`, and BiCGSTAB for the Engine's `iterative`.

pub mod bicgstab;
pub mod spgmr;
#[cfg(test)]
pub(crate) mod testing;
mod vecops;

use super::LinearSolverError;

/// `y ← A x` for a square operator (possibly matrix-free).
pub trait LinOp {
    /// Write `A x` into `y` (both of length n); an `Err` aborts the Krylov solve.
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), LinearSolverError>;
}

/// `z ← P⁻¹ r` for a preconditioner P ≈ A.
pub trait Precond {
    /// Write `P⁻¹ r` into `z` (both of length n); an `Err` aborts the Krylov solve.
    fn apply(&mut self, r: &[f64], z: &mut [f64]) -> Result<(), LinearSolverError>;
}

/// Where the preconditioner is applied (SUNDIALS' `SUN_PREC_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PrecSide {
    /// `SUN_PREC_NONE`: no preconditioning.
    #[default]
    None,
    /// `SUN_PREC_LEFT`: solve `P⁻¹ A x = P⁻¹ b`.
    Left,
    /// `SUN_PREC_RIGHT`: solve `A P⁻¹ (P x) = b`.
    Right,
    /// `SUN_PREC_BOTH`: P on both sides, `P⁻¹ A P⁻¹ (P x) = P⁻¹ b` (the one [`Precond`] serves as
    /// left and right factor).
    Both,
}
