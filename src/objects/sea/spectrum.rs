//! Wave spectra and their discretisation into components: JONSWAP and Pierson–Moskowitz
//! (DNV-RP-C205, 2010, §3.5.5), cos-2s directional spreading (§3.5.8.7), frequencies at
//! random positions inside equal bins.

use std::f64::consts::PI;

use crate::math;

/// JONSWAP's peak width σ below and above the peak (DNV-RP-C205 §3.5.5.1).
const SIGMA_BELOW: f64 = 0.07;
const SIGMA_ABOVE: f64 = 0.09;

/// The share of m0 the default frequency band leaves out in each tail.
const TAIL: f64 = 0.005;

/// A JONSWAP spectrum (γ = 1: Pierson–Moskowitz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jonswap {
    /// Significant wave height Hs, m.
    pub hs: f64,
    /// Peak period Tp, s.
    pub tp: f64,
    /// Peak enhancement γ.
    pub gamma: f64,
}

impl Jonswap {
    /// The peak frequency ωp = 2π/Tp, rad/s.
    pub fn peak(&self) -> f64 {
        2.0 * PI / self.tp
    }

    /// S(ω), m²·s/rad: A_γ S_PM(ω) γ^exp(−½((ω − ωp)/(σ ωp))²), with
    /// S_PM = 5/16 Hs² ωp⁴ ω⁻⁵ exp(−5/4 (ω/ωp)⁻⁴) and the normalising A_γ = 1 − 0.287 ln γ.
    pub fn density(&self, omega: f64) -> f64 {
        if omega <= 0.0 {
            return 0.0;
        }
        let wp = self.peak();
        let r = wp / omega;
        let r4 = r * r * r * r;
        let pm = 5.0 / 16.0 * self.hs * self.hs * r4 / omega * math::exp(-1.25 * r4);
        if self.gamma == 1.0 {
            return pm;
        }
        let sigma = if omega <= wp { SIGMA_BELOW } else { SIGMA_ABOVE };
        let x = (omega - wp) / (sigma * wp);
        (1.0 - 0.287 * math::ln(self.gamma)) * pm * math::pow(self.gamma, math::exp(-0.5 * x * x))
    }

    /// ∫ S over [a, b] (Gauss–Legendre, 8 points on each of `pieces` equal parts).
    pub fn integral(&self, a: f64, b: f64, pieces: usize) -> f64 {
        gauss(|w| self.density(w), a, b, pieces)
    }

    /// The band holding all but 0.5 % of m0 in each tail: where the cumulative integral of S
    /// (over 0.1 ωp … 20 ωp, with the ω⁻⁵ tail beyond) crosses those shares.
    pub fn default_band(&self) -> (f64, f64) {
        let wp = self.peak();
        let n = 4000;
        let (lo, hi) = (0.1 * wp, 20.0 * wp);
        let edges: Vec<f64> = (0..=n).map(|i| lo * math::pow(hi / lo, i as f64 / n as f64)).collect();
        let parts: Vec<f64> = edges.windows(2).map(|e| self.integral(e[0], e[1], 1)).collect();
        // Beyond 20 ωp the spectrum is S_PM's ω⁻⁵ tail: ∫ = 5/64 Hs² ωp⁴ ω⁻⁴.
        let upper_tail = 5.0 / 64.0 * self.hs * self.hs * math::powi(wp / hi, 4);
        let m0 = parts.iter().sum::<f64>() + upper_tail;
        let mut below = 0.0;
        let mut w_lo = lo;
        for (k, p) in parts.iter().enumerate() {
            if below + p > TAIL * m0 {
                w_lo = edges[k];
                break;
            }
            below += p;
        }
        let mut above = upper_tail;
        let mut w_hi = hi;
        for (k, p) in parts.iter().enumerate().rev() {
            if above + p > TAIL * m0 {
                w_hi = edges[k + 1];
                break;
            }
            above += p;
        }
        (w_lo, w_hi)
    }
}

/// ∫ f over [a, b] by 8-point Gauss–Legendre on `pieces` equal parts.
pub fn gauss(f: impl Fn(f64) -> f64, a: f64, b: f64, pieces: usize) -> f64 {
    // Nodes and weights of 8-point Gauss–Legendre on [−1, 1] (Abramowitz & Stegun, table 25.4).
    const X: [f64; 4] =
        [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
    const W: [f64; 4] =
        [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];
    let h = (b - a) / pieces as f64;
    let mut sum = 0.0;
    for p in 0..pieces {
        let (mid, half) = (a + (p as f64 + 0.5) * h, 0.5 * h);
        for (x, w) in X.iter().zip(W) {
            sum += w * half * (f(mid - half * x) + f(mid + half * x));
        }
    }
    sum
}

/// The weights of `n` equal direction bins of a cos-2s spreading D(θ) ∝ cos^{2s}(θ/2) about
/// the mean direction (θ in (−π, π]), each the integral of D over its bin, normalised so
/// that they sum to one exactly (the last is one minus the others), with the bins' centre
/// offsets (rad).
pub fn cos2s_weights(s: f64, n: usize) -> Vec<(f64, f64)> {
    let width = 2.0 * PI / n as f64;
    let d = |theta: f64| math::pow(math::cos(0.5 * theta).abs(), 2.0 * s);
    let raw: Vec<f64> = (0..n).map(|j| gauss(d, -PI + j as f64 * width, -PI + (j + 1) as f64 * width, 4)).collect();
    let total: f64 = raw.iter().sum();
    let mut weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
    if let Some((last, rest)) = weights.split_last_mut() {
        *last = 1.0 - rest.iter().sum::<f64>();
    }
    weights.into_iter().enumerate().map(|(j, w)| (-PI + (j as f64 + 0.5) * width, w)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spectra_hold_their_m0_and_peak() {
        for gamma in [1.0, 3.3, 7.0] {
            let s = Jonswap { hs: 4.0, tp: 10.0, gamma };
            let wp = s.peak();
            // m0 = Hs²/16 to A_γ's accuracy (DNV-RP-C205: within a few per cent for γ ≤ 7).
            let m0 = s.integral(0.05 * wp, 40.0 * wp, 20000);
            assert!((m0 / (16.0 / 16.0) - 1.0).abs() < 0.02, "γ {gamma}: m0 {m0}");
            // The peak is at ωp.
            let at = |w: f64| s.density(w);
            assert!(at(wp) > at(wp * 0.99) && at(wp) > at(wp * 1.01), "γ {gamma}");
            // The default band holds 99 % of m0.
            let (lo, hi) = s.default_band();
            let inside = s.integral(lo, hi, 4000);
            assert!(inside / m0 > 0.99 && inside / m0 < 0.9905, "γ {gamma}: {inside} of {m0}, band {lo}..{hi}");
        }
    }

    #[test]
    fn the_directional_weights_sum_to_one_and_are_symmetric() {
        for (s, n) in [(1.0, 5), (15.0, 12), (4.0, 31)] {
            let w = cos2s_weights(s, n);
            assert_eq!(w.iter().map(|(_, w)| w).sum::<f64>(), 1.0);
            for j in 0..n {
                assert!((w[j].1 - w[n - 1 - j].1).abs() < 1e-12, "s {s}, bin {j}");
            }
        }
    }
}
