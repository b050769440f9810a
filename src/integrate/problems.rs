//! One set of reference problems for every method: those of the SUNDIALS 6.4.1 reference
//! runs (`fixtures/reference_runs/README.md`, their `src/problems.c`) as hand-written
//! [`OdeSystem`]s with analytical Jacobians — Robertson, Van der Pol μ = 1000, the 1-D
//! Brusselator (N = 500, interleaved, band 2/2, with the runs' IMEX split), the 200-node
//! hanging chain (written z-up like the reference runs), the Arenstorf orbit — a driven stiff
//! oscillator for stability limit detection, and Kaps' problem, a smooth nonlinear IMEX
//! problem with an exact solution for order tests.
//!
//! Test support, not part of the library's API: compiled for the crate's own tests and with
//! the `testing` feature (the integration tests and benches turn it on).

use crate::integrate::{JacobianStorage, OdeSystem, RhsError};
use crate::linalg::{CsrPattern, SystemStructure};

/// Fill `jac` (CSR values and the dense copy, if any) from an entry function.
fn fill(structure: &SystemStructure, jac: &mut JacobianStorage, mut entry: impl FnMut(usize, usize) -> f64) {
    let p = &structure.pattern;
    if let Some(d) = jac.dense.as_mut() {
        d.fill(0.0);
    }
    for i in 0..p.nrows() {
        for k in p.row_range(i) {
            let j = p.col_idx()[k];
            let v = entry(i, j);
            jac.values[k] = v;
            if let Some(d) = jac.dense.as_mut() {
                d.set(i, j, v);
            }
        }
    }
}

/// Robertson chemical kinetics (n = 3), t_final = 4e10.
pub struct Robertson {
    structure: SystemStructure,
}

impl Default for Robertson {
    fn default() -> Self {
        Robertson { structure: SystemStructure::single(CsrPattern::dense(3, 3)) }
    }
}

impl Robertson {
    /// The reference runs' final time, 4e10.
    pub const T_FINAL: f64 = 4e10;
    /// y(0) = (1, 0, 0).
    pub fn y0() -> Vec<f64> {
        vec![1.0, 0.0, 0.0]
    }
}

impl OdeSystem for Robertson {
    fn n_states(&self) -> usize {
        3
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        f[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
        f[2] = 3e7 * y[1] * y[1];
        f[1] = -f[0] - f[2];
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        let j =
            [[-0.04, 1e4 * y[2], 1e4 * y[1]], [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]], [0.0, 6e7 * y[1], 0.0]];
        fill(&self.structure, jac, |r, c| j[r][c]);
        Ok(())
    }
}

/// Van der Pol, μ = 1000 (n = 2), t_final = 3000.
pub struct VanDerPol {
    structure: SystemStructure,
    /// The stiffness parameter μ (1000 by default).
    pub mu: f64,
}

impl Default for VanDerPol {
    fn default() -> Self {
        VanDerPol { structure: SystemStructure::single(CsrPattern::dense(2, 2)), mu: 1000.0 }
    }
}

impl VanDerPol {
    /// The reference runs' final time, 3000.
    pub const T_FINAL: f64 = 3000.0;
    /// y(0) = (2, 0).
    pub fn y0() -> Vec<f64> {
        vec![2.0, 0.0]
    }
}

impl OdeSystem for VanDerPol {
    fn n_states(&self) -> usize {
        2
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        f[0] = y[1];
        f[1] = self.mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        let mu = self.mu;
        let j = [[0.0, 1.0], [-2.0 * mu * y[0] * y[1] - 1.0, mu * (1.0 - y[0] * y[0])]];
        fill(&self.structure, jac, |r, c| j[r][c]);
        Ok(())
    }
}

/// A stiff, lightly damped oscillator driven slowly, the situation of a mooring line's
/// axial modes (`fixtures/reference_runs/harness/cvode_stald.c`):
/// y1' = y2, y2' = −ω² (y1 − sin t) − 2ζω y2, ω = 1000, ζ = 0.01, y(0) = (0, 1), t_final = 20.
/// Its eigenvalues −ζω ± iω√(1 − ζ²) lie near the imaginary axis, where BDF of order 3 to 5
/// is not stable.
pub struct DrivenOscillator {
    structure: SystemStructure,
}

impl Default for DrivenOscillator {
    fn default() -> Self {
        DrivenOscillator { structure: SystemStructure::single(CsrPattern::dense(2, 2)) }
    }
}

impl DrivenOscillator {
    /// ω, rad/s.
    pub const OMEGA: f64 = 1000.0;
    /// ζ.
    pub const ZETA: f64 = 0.01;
    /// The final time, 20.
    pub const T_FINAL: f64 = 20.0;
    /// y(0) = (0, 1).
    pub fn y0() -> Vec<f64> {
        vec![0.0, 1.0]
    }
    /// The steady response P sin t + Q cos t (and its rate) that the solution reaches once
    /// the free oscillation, decaying as e^{−ζωt}, has died out (e^{−200} at t = 20):
    /// (ω² − 1) P − 2ζω Q = ω², (ω² − 1) Q + 2ζω P = 0.
    pub fn steady(t: f64) -> [f64; 2] {
        let (w2, c) = (Self::OMEGA * Self::OMEGA, 2.0 * Self::ZETA * Self::OMEGA);
        let p = w2 * (w2 - 1.0) / ((w2 - 1.0) * (w2 - 1.0) + c * c);
        let q = -c * p / (w2 - 1.0);
        [p * t.sin() + q * t.cos(), p * t.cos() - q * t.sin()]
    }
}

impl OdeSystem for DrivenOscillator {
    fn n_states(&self) -> usize {
        2
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        let w = Self::OMEGA;
        f[0] = y[1];
        f[1] = -w * w * (y[0] - t.sin()) - 2.0 * Self::ZETA * w * y[1];
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        let w = Self::OMEGA;
        let j = [[0.0, 1.0], [-w * w, -2.0 * Self::ZETA * w]];
        fill(&self.structure, jac, |r, c| j[r][c]);
        Ok(())
    }
}

/// 1-D Brusselator, Hairer–Wanner "BRUSS" (A = 1, B = 3, α = 1/50), interleaved
/// `y[2(i−1)] = u_i`, `y[2(i−1)+1] = v_i`; band ml = mu = 2; t_final = 10.
pub struct Brusselator {
    structure: SystemStructure,
    /// Grid points N (n = 2N states).
    pub n_grid: usize,
    c: f64,
    /// The reference runs' IMEX split: the reaction terms explicit, the diffusion implicit.
    pub split: bool,
}

impl Brusselator {
    /// The reference runs' final time, 10.
    pub const T_FINAL: f64 = 10.0;

    /// N grid points, unsplit (the reference runs use N = 500).
    pub fn new(n_grid: usize) -> Self {
        let n = 2 * n_grid;
        let mut e = Vec::new();
        for k in 0..n_grid {
            let (u, v) = (2 * k, 2 * k + 1);
            e.extend([(u, u), (u, v), (v, u), (v, v)]);
            if k > 0 {
                e.extend([(u, u - 2), (v, v - 2)]);
            }
            if k + 1 < n_grid {
                e.extend([(u, u + 2), (v, v + 2)]);
            }
        }
        let alpha = 1.0 / 50.0;
        let np1 = (n_grid + 1) as f64;
        Brusselator {
            structure: SystemStructure::single(CsrPattern::from_entries(n, n, e)),
            n_grid,
            c: alpha * np1 * np1,
            split: false,
        }
    }

    /// With the reference runs' IMEX split (reaction explicit, diffusion implicit).
    pub fn split(n_grid: usize) -> Self {
        Brusselator { split: true, ..Brusselator::new(n_grid) }
    }

    /// `(u_{i−1}, v_{i−1}, u_{i+1}, v_{i+1})` with the boundary values u = 1, v = 3.
    fn neighbours(y: &[f64], k: usize, ng: usize) -> (f64, f64, f64, f64) {
        let (ul, vl) = if k > 0 { (y[2 * k - 2], y[2 * k - 1]) } else { (1.0, 3.0) };
        let (ur, vr) = if k + 1 < ng { (y[2 * k + 2], y[2 * k + 3]) } else { (1.0, 3.0) };
        (ul, vl, ur, vr)
    }

    /// u_i(0) = 1 + sin(2π x_i), v_i(0) = 3, with x_i = i/(N + 1), i = 1..=N.
    pub fn y0(&self) -> Vec<f64> {
        let mut y = vec![0.0; 2 * self.n_grid];
        for k in 0..self.n_grid {
            let x = (k + 1) as f64 / (self.n_grid + 1) as f64;
            y[2 * k] = 1.0 + (2.0 * std::f64::consts::PI * x).sin();
            y[2 * k + 1] = 3.0;
        }
        y
    }
}

impl OdeSystem for Brusselator {
    fn n_states(&self) -> usize {
        2 * self.n_grid
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        let ng = self.n_grid;
        let c = self.c;
        for k in 0..ng {
            let (u, v) = (y[2 * k], y[2 * k + 1]);
            let (ul, vl, ur, vr) = Brusselator::neighbours(y, k, ng);
            let uuv = u * u * v;
            f[2 * k] = 1.0 + uuv - 4.0 * u + c * (ul - 2.0 * u + ur);
            f[2 * k + 1] = 3.0 * u - uuv + c * (vl - 2.0 * v + vr);
        }
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        self.fill_jacobian(y, jac, true);
        Ok(())
    }
    fn has_explicit_part(&self) -> bool {
        self.split
    }
    fn rhs_explicit(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        if !self.split {
            f.fill(0.0);
            return Ok(());
        }
        let _ = t;
        for k in 0..self.n_grid {
            let (u, v) = (y[2 * k], y[2 * k + 1]);
            let uuv = u * u * v;
            f[2 * k] = 1.0 + uuv - 4.0 * u;
            f[2 * k + 1] = 3.0 * u - uuv;
        }
        Ok(())
    }
    fn rhs_implicit(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        if !self.split {
            return self.rhs(t, y, f);
        }
        let ng = self.n_grid;
        let c = self.c;
        for k in 0..ng {
            let (u, v) = (y[2 * k], y[2 * k + 1]);
            let (ul, vl, ur, vr) = Brusselator::neighbours(y, k, ng);
            f[2 * k] = c * (ul - 2.0 * u + ur);
            f[2 * k + 1] = c * (vl - 2.0 * v + vr);
        }
        Ok(())
    }
    fn jacobian_implicit(&mut self, _t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        self.fill_jacobian(y, jac, !self.split);
        Ok(())
    }
}

impl Brusselator {
    /// ∂f/∂y, or only the diffusion part's (constant) when `reaction` is false.
    fn fill_jacobian(&self, y: &[f64], jac: &mut JacobianStorage, reaction: bool) {
        let c = self.c;
        let r = if reaction { 1.0 } else { 0.0 };
        fill(&self.structure, jac, |i, j| {
            let k = i / 2;
            let (u, v) = (y[2 * k], y[2 * k + 1]);
            let row_u = i % 2 == 0;
            match (row_u, j as isize - i as isize) {
                (true, 0) => r * (2.0 * u * v - 4.0) - 2.0 * c,
                (true, 1) => r * u * u,
                (false, -1) => r * (3.0 - 2.0 * u * v),
                (false, 0) => -r * u * u - 2.0 * c,
                (_, 2) | (_, -2) => c,
                _ => 0.0,
            }
        });
    }
}

type Mat3 = [[f64; 3]; 3];

/// Hanging spring–mass chain (K nodes, 6 states each), z-up with gravity along −z as in the
/// reference runs; block-tridiagonal Jacobian (pattern: full 6×6 blocks), band ml = 11, mu = 6
/// for the exact structure; t_final = 10.
pub struct Chain {
    structure: SystemStructure,
    /// Nodes K (n = 6K states).
    pub nodes: usize,
    k: f64,
    c: f64,
    m: f64,
    g: f64,
    l0: f64,
}

impl Chain {
    /// The reference runs' final time, 10.
    pub const T_FINAL: f64 = 10.0;

    /// K nodes with stiffness k = 1e4, damping c = 10, mass m = 1, g = 9.81 and rest length
    /// L0 = 1 (the reference runs use K = 200).
    pub fn new(nodes: usize) -> Self {
        let n = 6 * nodes;
        let mut e = Vec::new();
        for i in 0..nodes {
            for j in i.saturating_sub(1)..=(i + 1).min(nodes - 1) {
                for a in 0..6 {
                    for b in 0..6 {
                        e.push((6 * i + a, 6 * j + b));
                    }
                }
            }
        }
        Chain {
            structure: SystemStructure::single(CsrPattern::from_entries(n, n, e)),
            nodes,
            k: 1e4,
            c: 10.0,
            m: 1.0,
            g: 9.81,
            l0: 1.0,
        }
    }

    /// Node i (1-based) at z = −i·L0 on the vertical through the anchor, with velocity
    /// (s, s²/2, 0), s = i/K.
    pub fn y0(&self) -> Vec<f64> {
        let mut y = vec![0.0; 6 * self.nodes];
        for i in 0..self.nodes {
            let s = (i + 1) as f64 / self.nodes as f64;
            y[6 * i + 2] = -((i + 1) as f64) * self.l0;
            y[6 * i + 3] = s;
            y[6 * i + 4] = 0.5 * s * s;
        }
        y
    }

    fn pos(y: &[f64], i: isize) -> [f64; 3] {
        if i < 0 {
            [0.0; 3]
        } else {
            let b = 6 * i as usize;
            [y[b], y[b + 1], y[b + 2]]
        }
    }

    fn vel(y: &[f64], i: isize) -> [f64; 3] {
        if i < 0 {
            [0.0; 3]
        } else {
            let b = 6 * i as usize + 3;
            [y[b], y[b + 1], y[b + 2]]
        }
    }

    /// Add F_ab (the force on a from the link to b) to `f`, with the reference runs' operation
    /// order (`chain_link_force` in problems.c), so that round-off matches.
    fn add_link_force(&self, y: &[f64], a: isize, b: isize, f: &mut [f64; 3]) {
        let (pa, pb, wa, wb) = (Self::pos(y, a), Self::pos(y, b), Self::vel(y, a), Self::vel(y, b));
        let mut d = [0.0; 3];
        let mut l2 = 0.0;
        for k in 0..3 {
            d[k] = pb[k] - pa[k];
            l2 += d[k] * d[k];
        }
        let len = l2.sqrt();
        let s = self.k * (len - self.l0) / len;
        for k in 0..3 {
            f[k] += s * d[k] + self.c * (wb[k] - wa[k]);
        }
    }

    /// K_ab = ∂F_ab/∂p_b = k[(1 − L0/L) I + (L0/L³) d dᵀ] (`chain_link_block`).
    fn link_block(&self, y: &[f64], a: isize, b: isize) -> Mat3 {
        let (pa, pb) = (Self::pos(y, a), Self::pos(y, b));
        let mut d = [0.0; 3];
        let mut l2 = 0.0;
        for k in 0..3 {
            d[k] = pb[k] - pa[k];
            l2 += d[k] * d[k];
        }
        let len = l2.sqrt();
        let aa = self.k * (1.0 - self.l0 / len);
        let bb = self.k * self.l0 / (len * l2);
        let mut kk = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                kk[r][c] = (if r == c { aa } else { 0.0 }) + bb * d[r] * d[c];
            }
        }
        kk
    }
}

impl OdeSystem for Chain {
    fn n_states(&self) -> usize {
        6 * self.nodes
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        let kn = self.nodes as isize;
        for i in 0..kn {
            let b = 6 * i as usize;
            let mut force = [0.0, 0.0, -self.m * self.g];
            self.add_link_force(y, i, i - 1, &mut force);
            if i < kn - 1 {
                self.add_link_force(y, i, i + 1, &mut force);
            }
            for r in 0..3 {
                f[b + r] = y[b + 3 + r];
                f[b + 3 + r] = force[r] / self.m;
            }
        }
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        let kn = self.nodes as isize;
        // Per node: K of the link to i−1 and to i+1.
        let links: Vec<(Mat3, Option<Mat3>)> = (0..kn)
            .map(|i| (self.link_block(y, i, i - 1), (i < kn - 1).then(|| self.link_block(y, i, i + 1))))
            .collect();
        let (c, m) = (self.c, self.m);
        fill(&self.structure, jac, |row, col| {
            let (i, a) = ((row / 6) as isize, row % 6);
            let (j, b) = ((col / 6) as isize, col % 6);
            if a < 3 {
                // p_i' = w_i
                return if i == j && b == a + 3 { 1.0 } else { 0.0 };
            }
            let r = a - 3;
            let (kl, kr) = &links[i as usize];
            let mut v = 0.0;
            if b < 3 {
                let s = b;
                if j == i {
                    v -= kl[r][s];
                    if let Some(kr) = kr {
                        v -= kr[r][s];
                    }
                } else if j == i - 1 {
                    v += kl[r][s];
                } else if j == i + 1 {
                    v += kr.map_or(0.0, |k| k[r][s]);
                }
            } else if b - 3 == r {
                let links_here = if kr.is_some() { 2.0 } else { 1.0 };
                if j == i {
                    v -= c * links_here;
                } else if j == i - 1 || (j == i + 1 && kr.is_some()) {
                    v += c;
                }
            }
            v / m
        });
        Ok(())
    }
}

/// The Arenstorf orbit (Hairer–Nørsett–Wanner I, Sect. II.0), non-stiff, n = 4; periodic
/// with period T, so y(T) = y(0) exactly.
pub struct Arenstorf {
    structure: SystemStructure,
}

impl Default for Arenstorf {
    fn default() -> Self {
        Arenstorf { structure: SystemStructure::single(CsrPattern::dense(4, 4)) }
    }
}

impl Arenstorf {
    const MU: f64 = 0.012277471;
    /// The period T = 17.0652165601579625588917206249 (read from its decimal text, so the
    /// double is the correctly rounded one).
    pub fn t_final() -> f64 {
        "17.0652165601579625588917206249".parse().expect("a number")
    }
    /// y(0) = (0.994, 0, 0, −2.00158510637908252240537862224).
    pub fn y0() -> Vec<f64> {
        vec![0.994, 0.0, 0.0, "-2.00158510637908252240537862224".parse().expect("a number")]
    }
}

impl OdeSystem for Arenstorf {
    fn n_states(&self) -> usize {
        4
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    /// In the operation order of the reference runs' problems.c.
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        let (mu, mup) = (Arenstorf::MU, 1.0 - Arenstorf::MU);
        let (a, b, q) = (y[0] + mu, y[0] - mup, y[1]);
        let (r1, r2) = (a * a + q * q, b * b + q * q);
        let (d1, d2) = (r1 * r1.sqrt(), r2 * r2.sqrt());
        f[0] = y[2];
        f[1] = y[3];
        f[2] = y[0] + 2.0 * y[3] - mup * a / d1 - mu * b / d2;
        f[3] = q - 2.0 * y[2] - mup * q / d1 - mu * q / d2;
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        let (mu, mup) = (Arenstorf::MU, 1.0 - Arenstorf::MU);
        let (a, b, q) = (y[0] + mu, y[0] - mup, y[1]);
        let (r1, r2) = (a * a + q * q, b * b + q * q);
        let (s1, s2) = (1.0 / (r1 * r1.sqrt()), 1.0 / (r2 * r2.sqrt()));
        let (t1, t2) = (3.0 * s1 / r1, 3.0 * s2 / r2);
        let cross = mup * t1 * a * q + mu * t2 * b * q;
        let j = [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [1.0 - mup * (s1 - t1 * a * a) - mu * (s2 - t2 * b * b), cross, 0.0, 2.0],
            [cross, 1.0 - mup * (s1 - t1 * q * q) - mu * (s2 - t2 * q * q), -2.0, 0.0],
        ];
        fill(&self.structure, jac, |r, c| j[r][c]);
        Ok(())
    }
}

/// Kaps' problem with ε = 1: `y1' = −3 y1 + y2²`, `y2' = y1 − y2 − y2²`, exact solution
/// `y2 = e^{−t}`, `y1 = e^{−2t}`. Split as an IMEX problem: the linear terms implicit, the
/// quadratic ones explicit, so both parts are non-zero and nonlinear coupling is exercised.
pub struct Kaps {
    structure: SystemStructure,
    /// Whether the IMEX split is on (linear terms implicit, quadratic ones explicit).
    pub split: bool,
}

impl Kaps {
    /// Kaps' problem, IMEX-split when `split`.
    pub fn new(split: bool) -> Kaps {
        Kaps { structure: SystemStructure::single(CsrPattern::dense(2, 2)), split }
    }
    /// y(0) = (1, 1).
    pub fn y0() -> Vec<f64> {
        vec![1.0, 1.0]
    }
    /// The exact solution `(e^{−2t}, e^{−t})`.
    pub fn exact(t: f64) -> Vec<f64> {
        vec![(-2.0 * t).exp(), (-t).exp()]
    }
}

impl OdeSystem for Kaps {
    fn n_states(&self) -> usize {
        2
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        f[0] = -3.0 * y[0] + y[1] * y[1];
        f[1] = y[0] - y[1] - y[1] * y[1];
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        let j = [[-3.0, 2.0 * y[1]], [1.0, -1.0 - 2.0 * y[1]]];
        fill(&self.structure, jac, |r, c| j[r][c]);
        Ok(())
    }
    fn has_explicit_part(&self) -> bool {
        self.split
    }
    fn rhs_explicit(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        if self.split {
            f[0] = y[1] * y[1];
            f[1] = -y[1] * y[1];
        } else {
            f.fill(0.0);
        }
        Ok(())
    }
    fn rhs_implicit(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        if !self.split {
            return self.rhs(t, y, f);
        }
        f[0] = -3.0 * y[0];
        f[1] = y[0] - y[1];
        Ok(())
    }
    fn jacobian_implicit(&mut self, t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        if !self.split {
            return self.jacobian(t, y, jac);
        }
        let j = [[-3.0, 0.0], [1.0, -1.0]];
        fill(&self.structure, jac, |r, c| j[r][c]);
        Ok(())
    }
}

/// Fault injection: `inner` whose first `failures` Jacobian evaluations report a non-finite
/// entry, as a model whose Jacobian overflows near one state does. Every implicit method
/// must recover (refresh J and cut the step, as CVODE does after a recoverable failure of
/// its linear setup) and then take the steps it takes on `inner`.
pub struct FaultyJacobian<P: OdeSystem> {
    /// The problem.
    pub inner: P,
    /// Failures still to inject.
    pub failures: u32,
    /// Failures injected so far.
    pub injected: u32,
}

impl<P: OdeSystem> FaultyJacobian<P> {
    /// `inner` with `failures` failing Jacobian evaluations first.
    pub fn new(inner: P, failures: u32) -> Self {
        FaultyJacobian { inner, failures, injected: 0 }
    }
}

impl<P: OdeSystem> OdeSystem for FaultyJacobian<P> {
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }
    fn structure(&self) -> &SystemStructure {
        self.inner.structure()
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        self.inner.rhs(t, y, f)
    }
    fn jacobian_is_analytical(&self) -> bool {
        self.inner.jacobian_is_analytical()
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        if self.failures > 0 {
            self.failures -= 1;
            self.injected += 1;
            return Err(RhsError::JacobianNonFinite { object: "faulty".into(), state: Some("y[0]".into()), t });
        }
        self.inner.jacobian(t, y, jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::dq::DqJacobian;

    /// Analytical Jacobians against CVODE's DQ Jacobian (an independent finite difference).
    fn check(sys: &mut dyn OdeSystem, y: &[f64], tol: f64) {
        let structure = sys.structure().clone();
        let n = y.len();
        let mut fy = vec![0.0; n];
        sys.rhs(0.0, y, &mut fy).unwrap();
        let mut ja = JacobianStorage::new(&structure, false);
        sys.jacobian(0.0, y, &mut ja).unwrap();
        let mut jd = JacobianStorage::new(&structure, false);
        // Weights of 1: the increments are √ε·|y_j| (all y_j are away from 0 here).
        let ewt = vec![1.0; n];
        DqJacobian::sparse(&structure).evaluate(sys, 0.0, y, &fy, &ewt, 1e-6, &mut jd).unwrap();
        let scale = ja.values.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for k in 0..ja.values.len() {
            assert!(
                (ja.values[k] - jd.values[k]).abs() <= tol * scale,
                "entry {k}: {} vs {}",
                ja.values[k],
                jd.values[k]
            );
        }
    }

    #[test]
    fn analytical_jacobians_match_difference_quotients() {
        check(&mut Robertson::default(), &[0.9, 3e-5, 0.1], 1e-6);
        check(&mut VanDerPol::default(), &[1.3, -0.7], 1e-6);
        let mut b = Brusselator::new(20);
        let y = b.y0();
        check(&mut b, &y, 1e-6);
        let mut c = Chain::new(6);
        let mut y = c.y0();
        for (i, v) in y.iter_mut().enumerate() {
            *v += 0.1 * (i as f64).sin() + 0.37;
        }
        check(&mut c, &y, 1e-5);
    }
}
