//! SPGMR: scaled, preconditioned, restarted GMRES — a port of SUNDIALS'
//! `SUNLinSolSolve_SPGMR` (`src/sunlinsol/spgmr/sunlinsol_spgmr.c`) with its helpers
//! `SUNModifiedGS`, `SUNClassicalGS`, `SUNQRfact` and `SUNQRsol`
//! (`src/sundials/sundials_iterative.c`).
//!
//! It solves `A x = b` through the scaled, preconditioned system
//!
//! ```text
//!   Ã x̃ = b̃,   Ã = S1 P1⁻¹ A P2⁻¹ S2⁻¹,   x̃ = S2 P2 x,   b̃ = S1 P1⁻¹ b
//! ```
//!
//! where `S1`, `S2` are diagonal scalings (`s1`, `s2`, absent = identity) and `P1`/`P2` the
//! preconditioner applied on the left/right according to [`PrecSide`]. It stops when
//! `‖S1 P1⁻¹ (b − A x)‖₂ ≤ delta` (the Givens estimate of that norm, as SUNDIALS does).
//!
//! The same object serves the SUNDIALS-side `SPGMR` (left preconditioning, `s1 = s2 =` the
//! error weights, `delta` from `ε_lin`) and the Engine's `iterative_gmres` (right
//! preconditioning by ILUT, no scaling, `delta = Tol·‖b‖₂`).

use super::vecops::{axpy, dot, norm2, scale};
use super::{LinOp, PrecSide, Precond};
use crate::linalg::LinearSolverError;

/// Reorthogonalization threshold of `SUNModifiedGS`/`SUNClassicalGS` (`FACTOR = 1000`).
const GS_FACTOR: f64 = 1000.0;

const SOLVER: &str = "spgmr";

/// SPGMR options. Defaults are SUNDIALS' (`sunlinsol_spgmr.h`): `SUNSPGMR_MAXL_DEFAULT = 5`,
/// `SUNSPGMR_MAXRS_DEFAULT = 0`, `SUNSPGMR_GSTYPE_DEFAULT = SUN_MODIFIED_GS`. SUNDIALS has
/// no default side (`SUNLinSol_SPGMR` takes it); the default here is `Left`, what CVODE's
/// SPGMR users pass. Without a preconditioner the side is ignored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SpgmrParams {
    /// Krylov subspace dimension per cycle (≥ 1).
    pub maxl: usize,
    /// Restarts after the first cycle: at most `(max_restarts + 1)·maxl` iterations.
    pub max_restarts: usize,
    /// Where the preconditioner is applied. `Both` applies the one [`Precond`] on either
    /// side (P1 = P2 = P), as SUNDIALS does with a `psolve` that ignores its `lr` flag.
    pub side: PrecSide,
    /// Classical Gram–Schmidt (with one conditional reorthogonalization) instead of
    /// modified Gram–Schmidt.
    pub classical_gs: bool,
}

impl Default for SpgmrParams {
    fn default() -> Self {
        SpgmrParams { maxl: 5, max_restarts: 0, side: PrecSide::Left, classical_gs: false }
    }
}

/// Outcome of [`Spgmr::solve`] (SUNDIALS' `numiters`, `resnorm` and last flag).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpgmrInfo {
    /// Krylov iterations (SUNDIALS' `nli`), over all restarts.
    pub iterations: usize,
    /// Final `‖S1 P1⁻¹ (b − A x)‖₂` (Givens estimate).
    pub res_norm: f64,
    /// `res_norm ≤ delta` was reached (`SUN_SUCCESS`).
    pub converged: bool,
    /// Not converged, but the residual norm fell below its initial value and `x` was
    /// updated (`SUNLS_RES_REDUCED`). `converged == false && !residual_reduced` is
    /// `SUNLS_CONV_FAIL`: `x` is left at the initial guess.
    pub residual_reduced: bool,
}

/// SPGMR with all workspace allocated at construction: [`Spgmr::solve`] allocates nothing.
pub struct Spgmr {
    n: usize,
    params: SpgmrParams,
    /// Krylov basis V[0..=maxl], each of length n, contiguous.
    v: Vec<f64>,
    /// Hessenberg matrix, (maxl+1) × maxl, row-major: H[i][j] at `i * maxl + j`.
    hes: Vec<f64>,
    /// Givens rotations (c_k, s_k) at `2k`, `2k+1`.
    givens: Vec<f64>,
    /// Right-hand side g of the least-squares problem, then its solution y.
    yg: Vec<f64>,
    /// Projections for classical Gram–Schmidt.
    gs_dots: Vec<f64>,
    xcor: Vec<f64>,
    vtemp: Vec<f64>,
    /// Z[0..maxl] = P⁻¹ s2⁻¹ V[l] under right preconditioning, when kept (see
    /// [`Spgmr::keep_preconditioned_basis`]); empty otherwise.
    z: Vec<f64>,
    zero_guess: bool,
}

impl Spgmr {
    /// Workspace for systems of size `n`. `params.maxl == 0` means the default 5, as in
    /// `SUNLinSol_SPGMR`.
    pub fn new(n: usize, params: SpgmrParams) -> Self {
        let maxl = if params.maxl == 0 { 5 } else { params.maxl };
        let params = SpgmrParams { maxl, ..params };
        Spgmr {
            n,
            params,
            v: vec![0.0; (maxl + 1) * n],
            hes: vec![0.0; (maxl + 1) * maxl],
            givens: vec![0.0; 2 * maxl],
            yg: vec![0.0; maxl + 1],
            gs_dots: vec![0.0; maxl + 1],
            xcor: vec![0.0; n],
            vtemp: vec![0.0; n],
            z: Vec::new(),
            zero_guess: false,
        }
    }

    /// Keep the right-preconditioned basis `Z = P⁻¹ s2⁻¹ V` as it is computed (the storage
    /// of flexible GMRES, Saad 1993), so that the correction `x += Z y` needs no
    /// preconditioner solve of its own: one solve fewer per call, the same result up to
    /// rounding for a fixed preconditioner. Costs `maxl · n` more storage, allocated here.
    /// Only right preconditioning uses it.
    pub fn keep_preconditioned_basis(&mut self) {
        self.z = vec![0.0; self.params.maxl * self.n];
    }

    /// The system size n the workspace was sized for.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The current parameters.
    pub fn params(&self) -> SpgmrParams {
        self.params
    }

    /// Change the side or Gram–Schmidt variant, or the restart count; `maxl` is fixed at
    /// construction (it sizes the workspace), so a different `maxl` is ignored.
    pub fn set_params(&mut self, params: SpgmrParams) {
        self.params = SpgmrParams { maxl: self.params.maxl, ..params };
    }

    /// SUNDIALS' `SUNLinSolSetZeroGuess`: the next [`Spgmr::solve`] ignores the contents of
    /// `x` and starts from x₀ = 0 (saving one operator application). One-shot: cleared
    /// when that solve returns, successful or not.
    pub fn set_zero_guess(&mut self, on: bool) {
        self.zero_guess = on;
    }

    /// Solve `A x = b` to `‖S1 P1⁻¹ (b − A x)‖₂ ≤ delta`.
    ///
    /// `x` holds the initial guess on entry (or is set to 0 first after
    /// [`Spgmr::set_zero_guess`]) and the solution on return. `s1`, `s2` are the diagonal
    /// scalings (all entries > 0). `prec = None` means no preconditioning whatever
    /// `params.side` says; `side = None` ignores a given preconditioner.
    ///
    /// Non-convergence is `Ok` with `converged = false` (see [`SpgmrInfo`]); a failure of
    /// the operator or preconditioner is returned as it came; a non-finite initial
    /// residual is `NotFinite`; a breakdown of the Hessenberg QR (SUNDIALS'
    /// `SUNLS_QRFACT_FAIL`/`SUNLS_QRSOL_FAIL`) is `Singular`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        a: &mut dyn LinOp,
        prec: Option<&mut dyn Precond>,
        x: &mut [f64],
        b: &[f64],
        s1: Option<&[f64]>,
        s2: Option<&[f64]>,
        delta: f64,
    ) -> Result<SpgmrInfo, LinearSolverError> {
        let zero_guess = std::mem::take(&mut self.zero_guess);
        self.solve_impl(a, prec, x, b, s1, s2, delta, zero_guess)
    }

    #[allow(clippy::too_many_arguments)]
    fn solve_impl(
        &mut self,
        a: &mut dyn LinOp,
        mut prec: Option<&mut dyn Precond>,
        x: &mut [f64],
        b: &[f64],
        s1: Option<&[f64]>,
        s2: Option<&[f64]>,
        delta: f64,
        zero_guess: bool,
    ) -> Result<SpgmrInfo, LinearSolverError> {
        let n = self.n;
        assert_eq!(x.len(), n, "spgmr: x has the wrong length");
        assert_eq!(b.len(), n, "spgmr: b has the wrong length");
        if let Some(s) = s1 {
            assert_eq!(s.len(), n, "spgmr: s1 has the wrong length");
        }
        if let Some(s) = s2 {
            assert_eq!(s.len(), n, "spgmr: s2 has the wrong length");
        }
        let maxl = self.params.maxl;
        let side = if prec.is_some() { self.params.side } else { PrecSide::None };
        let pre_left = matches!(side, PrecSide::Left | PrecSide::Both);
        let pre_right = matches!(side, PrecSide::Right | PrecSide::Both);
        let classical = self.params.classical_gs;
        let keep_z = pre_right && !pre_left && !self.z.is_empty();

        let Spgmr { v, hes, givens, yg, gs_dots, xcor, vtemp, z, .. } = self;

        // vtemp = r₀ = b − A x₀.
        if zero_guess {
            x.fill(0.0);
            vtemp.copy_from_slice(b);
        } else {
            a.apply(x, vtemp)?;
            for (r, bi) in vtemp.iter_mut().zip(b) {
                *r = bi - *r;
            }
        }
        // V[0] = s1 P1⁻¹ r₀.
        {
            let v0 = &mut v[..n];
            match prec.as_deref_mut() {
                Some(p) if pre_left => p.apply(vtemp, v0)?,
                _ => v0.copy_from_slice(vtemp),
            }
            if let Some(s1) = s1 {
                mul_in_place(v0, s1);
            }
        }
        let beta = norm2(&v[..n]);
        if !beta.is_finite() {
            return Err(LinearSolverError::NotFinite { solver: SOLVER });
        }
        let mut info = SpgmrInfo { iterations: 0, res_norm: beta, converged: false, residual_reduced: false };
        if beta <= delta {
            info.converged = true;
            return Ok(info);
        }

        let mut r_norm = beta;
        let mut rho = beta;
        xcor.fill(0.0);

        for ntries in 0..=self.params.max_restarts {
            hes.fill(0.0);
            let mut rotation_product = 1.0;
            scale(1.0 / r_norm, &mut v[..n]);

            let mut krydim = 0;
            let mut converged = false;
            for l in 0..maxl {
                info.iterations += 1;
                krydim = l + 1;
                {
                    let (head, tail) = v.split_at_mut((l + 1) * n);
                    let vl = &head[l * n..];
                    let vl1 = &mut tail[..n];
                    // vtemp = P2⁻¹ s2⁻¹ V[l]
                    vtemp.copy_from_slice(vl);
                    if let Some(s2) = s2 {
                        div_in_place(vtemp, s2);
                    }
                    if let Some(p) = prec.as_deref_mut().filter(|_| pre_right) {
                        vl1.copy_from_slice(vtemp);
                        p.apply(vl1, vtemp)?;
                        if keep_z {
                            z[l * n..(l + 1) * n].copy_from_slice(vtemp);
                        }
                    }
                    // V[l+1] = s1 P1⁻¹ A P2⁻¹ s2⁻¹ V[l]
                    a.apply(vtemp, vl1)?;
                    if let Some(p) = prec.as_deref_mut().filter(|_| pre_left) {
                        p.apply(vl1, vtemp)?;
                        vl1.copy_from_slice(vtemp);
                    }
                    if let Some(s1) = s1 {
                        mul_in_place(vl1, s1);
                    }
                }
                let h_next = if classical {
                    classical_gs(v, n, hes, maxl, l + 1, gs_dots)
                } else {
                    modified_gs(v, n, hes, maxl, l + 1)
                };
                hes[(l + 1) * maxl + l] = h_next;

                if !qr_update(krydim, hes, maxl, givens) {
                    return Err(LinearSolverError::Singular { solver: SOLVER, row: l, pivot: 0.0 });
                }
                rotation_product *= givens[2 * l + 1];
                rho = (rotation_product * r_norm).abs();
                info.res_norm = rho;
                // h_next = 0 is a lucky breakdown: the Krylov space is invariant and the
                // least-squares solution is exact (then rho = 0 as well).
                if rho <= delta || h_next == 0.0 {
                    converged = true;
                    break;
                }
                scale(1.0 / h_next, &mut v[(l + 1) * n..(l + 2) * n]);
            }

            // Least squares: y = argmin ‖r_norm e₁ − H y‖, then xcor += V y (or Z y).
            yg[0] = r_norm;
            yg[1..=krydim].fill(0.0);
            if let Some(row) = qr_solve(krydim, hes, maxl, givens, yg) {
                return Err(LinearSolverError::Singular { solver: SOLVER, row, pivot: 0.0 });
            }
            let basis: &[f64] = if keep_z { z } else { v };
            for k in 0..krydim {
                axpy(yg[k], &basis[k * n..(k + 1) * n], xcor);
            }

            if converged {
                info.converged = true;
                apply_correction(prec, pre_right && !keep_z, s2.filter(|_| !keep_z), xcor, vtemp, x)?;
                return Ok(info);
            }
            if ntries == self.params.max_restarts {
                break;
            }

            // Restart: the residual is V_{krydim+1} times the last column of Q (scaled).
            let mut s_product = 1.0;
            for i in (1..=krydim).rev() {
                yg[i] = s_product * givens[2 * i - 2];
                s_product *= givens[2 * i - 1];
            }
            yg[0] = s_product;
            r_norm *= s_product;
            for g in yg[..=krydim].iter_mut() {
                *g *= r_norm;
            }
            r_norm = r_norm.abs();
            let (v0, rest) = v.split_at_mut(n);
            scale(yg[0], v0);
            for k in 1..=krydim {
                axpy(yg[k], &rest[(k - 1) * n..k * n], v0);
            }
        }

        // Not converged: keep the iterate if the residual norm went down.
        if rho < beta {
            info.residual_reduced = true;
            apply_correction(prec, pre_right && !keep_z, s2.filter(|_| !keep_z), xcor, vtemp, x)?;
        }
        Ok(info)
    }
}

/// `x ← x + P2⁻¹ s2⁻¹ xcor` (xcor is overwritten); with the kept basis `xcor` is already
/// `Z y` and the caller passes neither the preconditioner nor `s2`.
fn apply_correction(
    prec: Option<&mut dyn Precond>,
    pre_right: bool,
    s2: Option<&[f64]>,
    xcor: &mut [f64],
    vtemp: &mut [f64],
    x: &mut [f64],
) -> Result<(), LinearSolverError> {
    if let Some(s2) = s2 {
        div_in_place(xcor, s2);
    }
    match prec {
        Some(p) if pre_right => {
            p.apply(xcor, vtemp)?;
            axpy(1.0, vtemp, x);
        }
        _ => axpy(1.0, xcor, x),
    }
    Ok(())
}

fn mul_in_place(x: &mut [f64], s: &[f64]) {
    for (xi, si) in x.iter_mut().zip(s) {
        *xi *= si;
    }
}

fn div_in_place(x: &mut [f64], s: &[f64]) {
    for (xi, si) in x.iter_mut().zip(s) {
        *xi /= si;
    }
}

/// `SUNModifiedGS` with full orthogonalization: orthogonalize V[k] against V[0..k], store
/// the projections in column k−1 of H and return the new norm of V[k]. Reorthogonalizes
/// once when the norm dropped by more than `GS_FACTOR`·ε relative.
fn modified_gs(v: &mut [f64], n: usize, hes: &mut [f64], maxl: usize, k: usize) -> f64 {
    let (basis, rest) = v.split_at_mut(k * n);
    let vk = &mut rest[..n];
    let vk_norm = norm2(vk);
    for i in 0..k {
        let vi = &basis[i * n..(i + 1) * n];
        let h = dot(vi, vk);
        hes[i * maxl + k - 1] = h;
        axpy(-h, vi, vk);
    }
    let mut new_norm = norm2(vk);

    // SUNDIALS' test: reorthogonalize only when FACTOR·‖v‖ + ‖w‖ == FACTOR·‖v‖.
    let temp = GS_FACTOR * vk_norm;
    if temp + new_norm != temp {
        return new_norm;
    }
    let mut new_norm_2 = 0.0;
    for i in 0..k {
        let vi = &basis[i * n..(i + 1) * n];
        let p = dot(vi, vk);
        let temp = GS_FACTOR * hes[i * maxl + k - 1];
        if temp + p == temp {
            continue;
        }
        hes[i * maxl + k - 1] += p;
        axpy(-p, vi, vk);
        new_norm_2 += p * p;
    }
    if new_norm_2 != 0.0 {
        let p = new_norm * new_norm - new_norm_2;
        new_norm = if p > 0.0 { p.sqrt() } else { 0.0 };
    }
    new_norm
}

/// `SUNClassicalGS`: all projections from the unmodified V[k], one conditional
/// reorthogonalization pass when the norm dropped by more than `GS_FACTOR`.
fn classical_gs(v: &mut [f64], n: usize, hes: &mut [f64], maxl: usize, k: usize, dots: &mut [f64]) -> f64 {
    let (basis, rest) = v.split_at_mut(k * n);
    let vk = &mut rest[..n];
    let vk_norm = norm2(vk);
    for i in 0..k {
        dots[i] = dot(&basis[i * n..(i + 1) * n], vk);
    }
    for i in 0..k {
        hes[i * maxl + k - 1] = dots[i];
        axpy(-dots[i], &basis[i * n..(i + 1) * n], vk);
    }
    let mut new_norm = norm2(vk);
    if GS_FACTOR * new_norm < vk_norm {
        for i in 0..k {
            dots[i] = dot(&basis[i * n..(i + 1) * n], vk);
        }
        for i in 0..k {
            hes[i * maxl + k - 1] += dots[i];
            axpy(-dots[i], &basis[i * n..(i + 1) * n], vk);
        }
        new_norm = norm2(vk);
    }
    new_norm
}

/// Givens rotation (c, s) zeroing `t2` in (t1, t2), as `SUNQRfact` computes it.
fn givens_rotation(t1: f64, t2: f64) -> (f64, f64) {
    if t2 == 0.0 {
        (1.0, 0.0)
    } else if t2.abs() >= t1.abs() {
        let t = t1 / t2;
        let s = -1.0 / (1.0 + t * t).sqrt();
        (-s * t, s)
    } else {
        let t = t2 / t1;
        let c = 1.0 / (1.0 + t * t).sqrt();
        (c, -c * t)
    }
}

/// `SUNQRfact` with `job ≠ 0`: column `m−1` of H was just added; apply the previous
/// rotations to it and compute a new one. False when the new diagonal of R is zero.
fn qr_update(m: usize, hes: &mut [f64], maxl: usize, givens: &mut [f64]) -> bool {
    let col = m - 1;
    for k in 0..col {
        let (c, s) = (givens[2 * k], givens[2 * k + 1]);
        let t1 = hes[k * maxl + col];
        let t2 = hes[(k + 1) * maxl + col];
        hes[k * maxl + col] = c * t1 - s * t2;
        hes[(k + 1) * maxl + col] = s * t1 + c * t2;
    }
    let t1 = hes[col * maxl + col];
    let t2 = hes[m * maxl + col];
    let (c, s) = givens_rotation(t1, t2);
    givens[2 * col] = c;
    givens[2 * col + 1] = s;
    // The rotated subdiagonal entry is zero and is not stored: H[m][col] keeps the
    // Gram–Schmidt norm, which SPGMR still needs to normalize V[m].
    let r = c * t1 - s * t2;
    hes[col * maxl + col] = r;
    r != 0.0
}

/// `SUNQRsol`: `b ← Qb`, then solve `R y = b` in place (y in `b[..m]`). Returns the row
/// of a zero diagonal of R, if any.
fn qr_solve(m: usize, hes: &[f64], maxl: usize, givens: &[f64], b: &mut [f64]) -> Option<usize> {
    for k in 0..m {
        let (c, s) = (givens[2 * k], givens[2 * k + 1]);
        let (t1, t2) = (b[k], b[k + 1]);
        b[k] = c * t1 - s * t2;
        b[k + 1] = s * t1 + c * t2;
    }
    for k in (0..m).rev() {
        let d = hes[k * maxl + k];
        if d == 0.0 {
            return Some(k);
        }
        b[k] /= d;
        for i in 0..k {
            b[i] -= b[k] * hes[i * maxl + k];
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::krylov::testing::{dense_solve, random_dense, rel_err, DenseOp, FailingOp, LuPrecond, Rng};
    use crate::linalg::DenseMat;

    fn params(maxl: usize, max_restarts: usize, side: PrecSide, classical_gs: bool) -> SpgmrParams {
        SpgmrParams { maxl, max_restarts, side, classical_gs }
    }

    /// ‖s1 P⁻¹ (b − A x)‖₂ computed directly.
    fn scaled_residual(a: &DenseMat, x: &[f64], b: &[f64], s1: Option<&[f64]>, prec: Option<&mut LuPrecond>) -> f64 {
        let n = b.len();
        let mut r = vec![0.0; n];
        a.mul_vec(x, &mut r);
        for i in 0..n {
            r[i] = b[i] - r[i];
        }
        let mut z = r.clone();
        if let Some(p) = prec {
            p.apply(&r, &mut z).unwrap();
        }
        if let Some(s) = s1 {
            for i in 0..n {
                z[i] *= s[i];
            }
        }
        norm2(&z)
    }

    #[test]
    fn unpreconditioned_matches_dense_lu_both_gram_schmidt_variants() {
        let mut rng = Rng::new(1);
        for &n in &[1usize, 2, 3, 17, 60] {
            let a = random_dense(n, 2.0, &mut rng);
            let b = rng.vector(n);
            let exact = dense_solve(&a, &b);
            for classical in [false, true] {
                let mut s = Spgmr::new(n, params(n.min(40), 10, PrecSide::None, classical));
                let mut x = vec![0.0; n];
                s.set_zero_guess(true);
                let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, None, None, 1e-13).unwrap();
                assert!(info.converged, "n = {n}: {info:?}");
                assert!(rel_err(&x, &exact) < 1e-10, "n = {n}: {}", rel_err(&x, &exact));
                // The Givens estimate is the true residual norm (no scaling, no precond).
                let true_res = scaled_residual(&a, &x, &b, None, None);
                assert!(info.res_norm <= 1e-13);
                assert!(true_res < 1e-11, "true residual {true_res}");
            }
        }
    }

    /// The diagonal of `a` as preconditioner, counting its applications.
    struct DiagonalCounting<'a> {
        a: &'a DenseMat,
        applied: usize,
    }

    impl Precond for DiagonalCounting<'_> {
        fn apply(&mut self, r: &[f64], z: &mut [f64]) -> Result<(), LinearSolverError> {
            self.applied += 1;
            for (i, (zi, ri)) in z.iter_mut().zip(r).enumerate() {
                *zi = ri / self.a.get(i, i);
            }
            Ok(())
        }
    }

    #[test]
    fn the_kept_right_preconditioned_basis_saves_one_solve_and_gives_the_same_answer() {
        let mut rng = Rng::new(9);
        let n = 40;
        let a = random_dense(n, 3.0, &mut rng);
        let b = rng.vector(n);
        let w: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
        // Restarted (maxl 4, 5 restarts) and scaled, so that Z spans several cycles.
        for keep in [false, true] {
            let mut s = Spgmr::new(n, params(4, 5, PrecSide::Right, false));
            if keep {
                s.keep_preconditioned_basis();
            }
            let mut p = DiagonalCounting { a: &a, applied: 0 };
            let mut x = vec![0.0; n];
            s.set_zero_guess(true);
            let info = s.solve(&mut DenseOp(&a), Some(&mut p), &mut x, &b, Some(&w), Some(&w), 1e-11).unwrap();
            assert!(info.converged, "{info:?}");
            assert!(rel_err(&x, &dense_solve(&a, &b)) < 1e-9, "keep {keep}");
            // One application per iteration, and one more for the correction unless kept.
            assert_eq!(p.applied, info.iterations + usize::from(!keep), "keep {keep}");
        }
    }

    #[test]
    fn exact_preconditioner_converges_in_one_iteration_left_right_both() {
        let mut rng = Rng::new(2);
        let n = 30;
        let a = random_dense(n, 0.5, &mut rng); // not easy without a preconditioner
        let b = rng.vector(n);
        let exact = dense_solve(&a, &b);
        for side in [PrecSide::Left, PrecSide::Right] {
            let mut p = LuPrecond::new(&a);
            let mut s = Spgmr::new(n, params(5, 0, side, false));
            let mut x = vec![0.0; n];
            s.set_zero_guess(true);
            let info = s.solve(&mut DenseOp(&a), Some(&mut p), &mut x, &b, None, None, 1e-10).unwrap();
            assert!(info.converged);
            assert_eq!(info.iterations, 1, "{side:?}");
            assert!(rel_err(&x, &exact) < 1e-12, "{side:?}");
        }
        // Both with P1 = P2 = A: the preconditioned operator is A⁻¹, not the identity, so
        // several iterations are needed, but the answer is still A⁻¹b.
        let mut p = LuPrecond::new(&a);
        let mut s = Spgmr::new(n, params(30, 0, PrecSide::Both, false));
        let mut x = vec![0.0; n];
        let info = s.solve(&mut DenseOp(&a), Some(&mut p), &mut x, &b, None, None, 1e-12).unwrap();
        assert!(info.converged);
        assert!(rel_err(&x, &exact) < 1e-9, "{}", rel_err(&x, &exact));
    }

    #[test]
    fn restarts_reach_the_solution_and_count_iterations() {
        let mut rng = Rng::new(3);
        let n = 80;
        let a = random_dense(n, 2.0, &mut rng);
        let b = rng.vector(n);
        let exact = dense_solve(&a, &b);
        // One cycle of 4 cannot reach 1e-12; 60 restarts of 4 can.
        let mut s = Spgmr::new(n, params(4, 0, PrecSide::None, false));
        let mut x = vec![0.0; n];
        s.set_zero_guess(true);
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, None, None, 1e-12).unwrap();
        assert!(!info.converged && info.residual_reduced);
        assert_eq!(info.iterations, 4);
        // x is the cycle's iterate: its true residual equals the reported estimate.
        let r = scaled_residual(&a, &x, &b, None, None);
        assert!((r - info.res_norm).abs() < 1e-10 * norm2(&b), "{r} vs {}", info.res_norm);

        s.set_params(params(4, 60, PrecSide::None, false));
        let mut x = vec![0.0; n];
        s.set_zero_guess(true);
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, None, None, 1e-12).unwrap();
        assert!(info.converged, "{info:?}");
        assert!(info.iterations > 4 && info.iterations <= 4 * 61);
        assert!(rel_err(&x, &exact) < 1e-10);
        // The residual estimate carried across restarts is the true residual.
        let r = scaled_residual(&a, &x, &b, None, None);
        assert!(r <= 1.01e-12 + 1e-14, "{r}");
    }

    #[test]
    fn nonzero_initial_guess_is_refined() {
        let mut rng = Rng::new(4);
        let n = 25;
        let a = random_dense(n, 2.0, &mut rng);
        let b = rng.vector(n);
        let exact = dense_solve(&a, &b);
        let mut s = Spgmr::new(n, params(25, 0, PrecSide::None, false));
        // Start from the exact solution perturbed in one component.
        let mut x = exact.clone();
        x[3] += 1e-3;
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, None, None, 1e-14).unwrap();
        assert!(info.converged);
        assert!(rel_err(&x, &exact) < 1e-12);
        // Starting at the solution needs no iteration and leaves x alone.
        let mut x = exact.clone();
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, None, None, 1e-10).unwrap();
        assert_eq!(info.iterations, 0);
        assert_eq!(x, exact);
        // Zero guess ignores garbage in x and is one-shot.
        let mut x = vec![1e30; n];
        s.set_zero_guess(true);
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, None, None, 1e-13).unwrap();
        assert!(info.converged && rel_err(&x, &exact) < 1e-11);
        assert!(!s.zero_guess);
    }

    #[test]
    fn scaling_vectors_define_the_stopping_norm() {
        let mut rng = Rng::new(5);
        let n = 40;
        let a = random_dense(n, 2.0, &mut rng);
        let b = rng.vector(n);
        let s1: Vec<f64> = (0..n).map(|i| 10f64.powi((i % 5) as i32 - 2)).collect();
        let s2: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        // Without iterating, res_norm is ‖s1 b‖ (left scaling only, x₀ = 0).
        let mut s = Spgmr::new(n, params(3, 0, PrecSide::None, false));
        let mut x = vec![0.0; n];
        s.set_zero_guess(true);
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, Some(&s1), Some(&s2), 1e30).unwrap();
        let expect: f64 = b.iter().zip(&s1).map(|(bi, si)| (bi * si).powi(2)).sum::<f64>().sqrt();
        assert_eq!(info.iterations, 0);
        assert!((info.res_norm - expect).abs() < 1e-14 * expect);

        // After a partial solve, res_norm is ‖s1 (b − A x)‖ (not the unscaled norm), with
        // and without s2, for both left and right preconditioning.
        for side in [PrecSide::Left, PrecSide::Right] {
            for s2v in [None, Some(&s2[..])] {
                let mut p = LuPrecond::new(&random_dense(n, 2.0, &mut Rng::new(99)));
                let mut s = Spgmr::new(n, params(6, 0, side, false));
                let mut x = vec![0.0; n];
                s.set_zero_guess(true);
                let info = s.solve(&mut DenseOp(&a), Some(&mut p), &mut x, &b, Some(&s1), s2v, 0.0).unwrap();
                assert_eq!(info.iterations, 6);
                let lp = if side == PrecSide::Left { Some(&mut p) } else { None };
                let r = scaled_residual(&a, &x, &b, Some(&s1), lp);
                assert!((r - info.res_norm).abs() < 1e-9 * r, "{side:?}: {r} vs {}", info.res_norm);
                let unscaled = scaled_residual(&a, &x, &b, None, None);
                assert!((unscaled - r).abs() > 1e-3 * r);
            }
        }
        // A full solve with scaling still gives A⁻¹b.
        let exact = dense_solve(&a, &b);
        let mut s = Spgmr::new(n, params(40, 0, PrecSide::None, false));
        let mut x = vec![0.0; n];
        s.set_zero_guess(true);
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, Some(&s1), Some(&s2), 1e-12).unwrap();
        assert!(info.converged);
        assert!(rel_err(&x, &exact) < 1e-10);
    }

    #[test]
    fn unconverged_solve_reports_failure() {
        let mut rng = Rng::new(6);
        let n = 50;
        // Hard spectrum (eigenvalues around 0.3 with radius 0.58): slow without a
        // preconditioner.
        let a = random_dense(n, 0.3, &mut rng);
        let b = rng.vector(n);
        let mut s = Spgmr::new(n, params(5, 1, PrecSide::None, false));
        let mut x = vec![0.0; n];
        s.set_zero_guess(true);
        let info = s.solve(&mut DenseOp(&a), None, &mut x, &b, None, None, 1e-12).unwrap();
        assert!(!info.converged);
        assert_eq!(info.iterations, 10);
        assert!(info.res_norm > 1e-12 && info.res_norm < norm2(&b));
        assert!(info.residual_reduced);
        let r = scaled_residual(&a, &x, &b, None, None);
        assert!((r - info.res_norm).abs() < 1e-9 * r);

        // A 90° rotation: one GMRES step makes no progress from x₀ = 0 (SUNLS_CONV_FAIL),
        // and x stays at the initial guess.
        let rot = DenseMat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => -1.0,
            (1, 0) => 1.0,
            _ => 0.0,
        });
        let mut s = Spgmr::new(2, params(1, 0, PrecSide::None, false));
        let mut x = vec![0.0; 2];
        let info = s.solve(&mut DenseOp(&rot), None, &mut x, &[1.0, 0.0], None, None, 1e-8).unwrap();
        assert!(!info.converged && !info.residual_reduced);
        assert_eq!(info.res_norm, 1.0);
        assert_eq!(x, vec![0.0, 0.0]);
    }

    #[test]
    fn operator_failure_and_non_finite_input_propagate() {
        let mut s = Spgmr::new(3, SpgmrParams::default());
        let mut x = vec![0.0; 3];
        s.set_zero_guess(true);
        let e = s.solve(&mut FailingOp, None, &mut x, &[1.0, 2.0, 3.0], None, None, 1e-8);
        assert_eq!(e, Err(LinearSolverError::NotFinite { solver: "test operator" }));
        let a = DenseMat::from_fn(3, 3, |i, j| if i == j { 1.0 } else { 0.0 });
        let e = s.solve(&mut DenseOp(&a), None, &mut x, &[1.0, f64::NAN, 3.0], None, None, 1e-8);
        assert_eq!(e, Err(LinearSolverError::NotFinite { solver: "spgmr" }));
    }

    #[test]
    fn default_params_are_sundials_defaults() {
        let p = SpgmrParams::default();
        assert_eq!((p.maxl, p.max_restarts, p.classical_gs), (5, 0, false));
        assert_eq!(Spgmr::new(4, SpgmrParams { maxl: 0, ..p }).params().maxl, 5);
    }
}
