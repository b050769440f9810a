//! Right-preconditioned BiCGSTAB (H. A. van der Vorst, "Bi-CGSTAB: a fast and smoothly
//! converging variant of Bi-CG for the solution of nonsymmetric linear systems", SIAM J.
//! Sci. Stat. Comput. 13(2), 1992), in the form of Barrett et al., *Templates for the
//! Solution of Linear Systems* (SIAM 1994), §2.3.8.
//!
//! Right preconditioning (`A M⁻¹ u = b`, `x = M⁻¹ u`) keeps the recurrence residual equal to
//! the true residual `b − A x`, so the stopping test `‖b − A x‖₂ ≤ tol·‖b‖₂` needs no
//! unpreconditioning. At the end the true residual is recomputed, so a recurrence that
//! drifted is not reported as converged.
//!
//! Breakdowns (ρ = (r̂, r) ≈ 0, (r̂, v) ≈ 0 or ω ≈ 0, each judged against the product of
//! the norms involved, i.e. a cosine below ε) restart the method once from the current
//! iterate with a fresh shadow residual r̂ = r; a second breakdown is reported.

use super::vecops::{axpy, dot, norm2};
use super::{LinOp, Precond};
use crate::linalg::LinearSolverError;

/// Restarts allowed after a breakdown or a false convergence of the recurrence.
const MAX_RESTARTS: usize = 1;

/// Stopping parameters of [`Bicgstab`] (the Engine's `<LinearSolver MaxIter Tol>`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BicgstabParams {
    /// Iterations (each one: two operator and two preconditioner applications).
    pub max_iter: usize,
    /// Relative residual target ‖b − A x‖₂ / ‖b‖₂.
    pub tol: f64,
}

impl Default for BicgstabParams {
    /// The Engine's `iterative` defaults (`MaxIter = 500`, `Tol = 1e-10`).
    fn default() -> Self {
        BicgstabParams { max_iter: 500, tol: 1e-10 }
    }
}

/// What one [`Bicgstab::solve`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BicgstabInfo {
    /// Iterations performed, summed over restarts.
    pub iterations: usize,
    /// ‖b − A x‖₂ / ‖b‖₂ of the returned x (recomputed, not the recurrence's value).
    pub rel_residual: f64,
    /// Whether `rel_residual` met the tolerance.
    pub converged: bool,
    /// Breakdowns met (each but the last was followed by a restart).
    pub breakdowns: usize,
}

/// BiCGSTAB with its eight work vectors allocated at construction.
pub struct Bicgstab {
    n: usize,
    params: BicgstabParams,
    r: Vec<f64>,
    r_hat: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    s: Vec<f64>,
    t: Vec<f64>,
    p_hat: Vec<f64>,
    s_hat: Vec<f64>,
}

/// Why an inner cycle stopped.
enum CycleEnd {
    /// The recurrence residual met the tolerance.
    Converged,
    Breakdown,
    MaxIter,
}

impl Bicgstab {
    /// A solver for systems of size n, with its work vectors allocated once.
    pub fn new(n: usize, params: BicgstabParams) -> Self {
        Bicgstab {
            n,
            params,
            r: vec![0.0; n],
            r_hat: vec![0.0; n],
            p: vec![0.0; n],
            v: vec![0.0; n],
            s: vec![0.0; n],
            t: vec![0.0; n],
            p_hat: vec![0.0; n],
            s_hat: vec![0.0; n],
        }
    }

    /// The system size n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The current stopping parameters.
    pub fn params(&self) -> BicgstabParams {
        self.params
    }

    /// Change the stopping parameters (the workspace is unaffected).
    pub fn set_params(&mut self, params: BicgstabParams) {
        self.params = params;
    }

    /// Solve `A x = b` with `x` the initial guess on entry; `prec = None` is no
    /// preconditioning. Not converging is `Ok` with `converged = false`; operator and
    /// preconditioner failures and a non-finite `b` or residual are `Err`.
    pub fn solve(
        &mut self,
        a: &mut dyn LinOp,
        mut prec: Option<&mut dyn Precond>,
        x: &mut [f64],
        b: &[f64],
    ) -> Result<BicgstabInfo, LinearSolverError> {
        let n = self.n;
        assert_eq!(x.len(), n, "bicgstab: x has the wrong length");
        assert_eq!(b.len(), n, "bicgstab: b has the wrong length");
        let tol = self.params.tol;
        let mut info = BicgstabInfo { iterations: 0, rel_residual: 0.0, converged: false, breakdowns: 0 };

        let b_norm = norm2(b);
        if !b_norm.is_finite() {
            return Err(LinearSolverError::NotFinite { solver: "bicgstab" });
        }
        if b_norm == 0.0 {
            x.fill(0.0);
            info.converged = true;
            return Ok(info);
        }
        info.rel_residual = self.true_residual(a, x, b)? / b_norm;
        if !info.rel_residual.is_finite() {
            return Err(LinearSolverError::NotFinite { solver: "bicgstab" });
        }

        let mut restarts = 0;
        loop {
            if info.rel_residual <= tol {
                info.converged = true;
                return Ok(info);
            }
            let end = self.cycle(a, prec.as_deref_mut(), x, b_norm, &mut info)?;
            info.rel_residual = self.true_residual(a, x, b)? / b_norm;
            if !info.rel_residual.is_finite() {
                return Err(LinearSolverError::NotFinite { solver: "bicgstab" });
            }
            match end {
                CycleEnd::Converged => {}
                CycleEnd::Breakdown => info.breakdowns += 1,
                CycleEnd::MaxIter => {
                    info.converged = info.rel_residual <= tol;
                    return Ok(info);
                }
            }
            if info.rel_residual > tol {
                if restarts == MAX_RESTARTS || info.iterations >= self.params.max_iter {
                    return Ok(info);
                }
                restarts += 1;
            }
        }
    }

    /// `r ← b − A x`, returning ‖r‖₂.
    fn true_residual(&mut self, a: &mut dyn LinOp, x: &[f64], b: &[f64]) -> Result<f64, LinearSolverError> {
        a.apply(x, &mut self.r)?;
        for (ri, bi) in self.r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        Ok(norm2(&self.r))
    }

    /// One BiCGSTAB run from the residual in `self.r`, with shadow residual r̂ = r.
    fn cycle<'p>(
        &mut self,
        a: &mut dyn LinOp,
        mut prec: Option<&mut (dyn Precond + 'p)>,
        x: &mut [f64],
        b_norm: f64,
        info: &mut BicgstabInfo,
    ) -> Result<CycleEnd, LinearSolverError> {
        let eps = f64::EPSILON;
        let tol = self.params.tol;
        let Bicgstab { r, r_hat, p, v, s, t, p_hat, s_hat, .. } = self;
        r_hat.copy_from_slice(r);
        let r_hat_norm = norm2(r_hat);
        let (mut rho_prev, mut alpha, mut omega) = (1.0, 1.0, 1.0);
        let mut first = true;

        while info.iterations < self.params.max_iter {
            info.iterations += 1;
            let rho = dot(r_hat, r);
            if rho.abs() <= eps * r_hat_norm * norm2(r) {
                return Ok(CycleEnd::Breakdown);
            }
            if first {
                p.copy_from_slice(r);
                first = false;
            } else {
                let beta = (rho / rho_prev) * (alpha / omega);
                for i in 0..p.len() {
                    p[i] = r[i] + beta * (p[i] - omega * v[i]);
                }
            }
            apply_prec(prec.as_deref_mut(), p, p_hat)?;
            a.apply(p_hat, v)?;
            let r_hat_v = dot(r_hat, v);
            if r_hat_v.abs() <= eps * r_hat_norm * norm2(v) {
                return Ok(CycleEnd::Breakdown);
            }
            alpha = rho / r_hat_v;
            for i in 0..s.len() {
                s[i] = r[i] - alpha * v[i];
            }
            let s_norm = norm2(s);
            if s_norm <= tol * b_norm {
                axpy(alpha, p_hat, x);
                r.copy_from_slice(s);
                return Ok(CycleEnd::Converged);
            }
            apply_prec(prec.as_deref_mut(), s, s_hat)?;
            a.apply(s_hat, t)?;
            let t_norm = norm2(t);
            let t_s = dot(t, s);
            if t_norm == 0.0 || t_s.abs() <= eps * t_norm * s_norm {
                // ω ≈ 0: keep the half step, which reduced the residual to s.
                axpy(alpha, p_hat, x);
                r.copy_from_slice(s);
                return Ok(CycleEnd::Breakdown);
            }
            omega = t_s / (t_norm * t_norm);
            for i in 0..x.len() {
                x[i] += alpha * p_hat[i] + omega * s_hat[i];
                r[i] = s[i] - omega * t[i];
            }
            rho_prev = rho;
            if norm2(r) <= tol * b_norm {
                return Ok(CycleEnd::Converged);
            }
        }
        Ok(CycleEnd::MaxIter)
    }
}

fn apply_prec<'p>(prec: Option<&mut (dyn Precond + 'p)>, r: &[f64], z: &mut [f64]) -> Result<(), LinearSolverError> {
    match prec {
        Some(p) => p.apply(r, z),
        None => {
            z.copy_from_slice(r);
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::krylov::testing::{dense_solve, random_dense, rel_err, DenseOp, FailingOp, LuPrecond, Rng};
    use crate::linalg::DenseMat;

    #[test]
    fn matches_dense_lu_on_random_systems() {
        let mut rng = Rng::new(11);
        for &n in &[1usize, 2, 3, 20, 100] {
            let a = random_dense(n, 2.0, &mut rng);
            let b = rng.vector(n);
            let exact = dense_solve(&a, &b);
            let mut s = Bicgstab::new(n, BicgstabParams { max_iter: 200, tol: 1e-13 });
            let mut x = vec![0.0; n];
            let info = s.solve(&mut DenseOp(&a), None, &mut x, &b).unwrap();
            assert!(info.converged, "n = {n}: {info:?}");
            assert!(info.rel_residual <= 1e-13);
            assert!(rel_err(&x, &exact) < 1e-10, "n = {n}: {}", rel_err(&x, &exact));
        }
    }

    #[test]
    fn exact_preconditioner_converges_in_one_iteration() {
        let mut rng = Rng::new(12);
        let n = 40;
        let a = random_dense(n, 0.4, &mut rng);
        let b = rng.vector(n);
        let mut p = LuPrecond::new(&a);
        let mut s = Bicgstab::new(n, BicgstabParams { max_iter: 50, tol: 1e-12 });
        let mut x = vec![0.0; n];
        let info = s.solve(&mut DenseOp(&a), Some(&mut p), &mut x, &b).unwrap();
        assert!(info.converged);
        assert_eq!(info.iterations, 1);
        assert!(rel_err(&x, &dense_solve(&a, &b)) < 1e-12);
    }

    #[test]
    fn initial_guess_is_used() {
        let mut rng = Rng::new(13);
        let n = 30;
        let a = random_dense(n, 2.0, &mut rng);
        let b = rng.vector(n);
        let exact = dense_solve(&a, &b);
        let mut s = Bicgstab::new(n, BicgstabParams::default());
        let mut x = exact.clone();
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b).unwrap();
        assert!(info.converged);
        assert_eq!(info.iterations, 0);
        assert_eq!(x, exact);
    }

    #[test]
    fn iteration_limit_reports_true_residual() {
        let mut rng = Rng::new(14);
        let n = 60;
        let a = random_dense(n, 0.3, &mut rng);
        let b = rng.vector(n);
        let mut s = Bicgstab::new(n, BicgstabParams { max_iter: 3, tol: 1e-12 });
        let mut x = vec![0.0; n];
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b).unwrap();
        assert!(!info.converged);
        assert_eq!(info.iterations, 3);
        let mut ax = vec![0.0; n];
        a.mul_vec(&x, &mut ax);
        let r: f64 = ax.iter().zip(&b).map(|(p, q)| (q - p).powi(2)).sum::<f64>().sqrt();
        assert!((info.rel_residual - r / norm2(&b)).abs() < 1e-14);
        assert!(info.rel_residual > 1e-12);
    }

    #[test]
    fn breakdown_is_detected_and_reported() {
        // A swaps the components: with b = e₁, v = A r = e₂ ⟂ r̂ = e₁, so α is undefined
        // at the first step, and a restart from x = 0 meets the same breakdown.
        let a = DenseMat::from_fn(2, 2, |i, j| if i != j { 1.0 } else { 0.0 });
        let mut s = Bicgstab::new(2, BicgstabParams::default());
        let mut x = vec![0.0; 2];
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &[1.0, 0.0]).unwrap();
        assert!(!info.converged);
        assert_eq!(info.breakdowns, 2);
        assert_eq!(info.iterations, 2);
        assert_eq!(info.rel_residual, 1.0);
        // The same matrix with b = (1, 1) is solved in one step (x = (1, 1)).
        let mut x = vec![0.0; 2];
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &[1.0, 1.0]).unwrap();
        assert!(info.converged && info.breakdowns == 0);
        assert!(rel_err(&x, &[1.0, 1.0]) < 1e-15);
    }

    #[test]
    fn failures_propagate_and_zero_rhs_is_trivial() {
        let mut s = Bicgstab::new(2, BicgstabParams::default());
        let mut x = vec![0.0; 2];
        let e = s.solve(&mut FailingOp, None, &mut x, &[1.0, 0.0]);
        assert_eq!(e, Err(LinearSolverError::NotFinite { solver: "test operator" }));
        let e = s.solve(&mut FailingOp, None, &mut x, &[f64::INFINITY, 0.0]);
        assert_eq!(e, Err(LinearSolverError::NotFinite { solver: "bicgstab" }));
        let mut x = vec![3.0; 2];
        let info = s.solve(&mut FailingOp, None, &mut x, &[0.0, 0.0]).unwrap();
        assert!(info.converged && x == vec![0.0, 0.0]);
    }
}
