//! The Gumbel distribution of the maxima of runs that differ only in their sea's seed, and
//! its most probable maximum: the characteristic extreme a mooring analysis reports (DNV's
//! offshore standard for position mooring, DNV-OS-E301, takes the most probable maximum line
//! tension of a Gumbel distribution fitted to the maxima of simulations with different
//! seeds). Fitted by maximum likelihood.

/// A Gumbel distribution, `F(x) = exp(−exp(−(x − location)/scale))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gumbel {
    /// μ: the mode, which is the most probable maximum.
    pub location: f64,
    /// β > 0.
    pub scale: f64,
}

/// Euler–Mascheroni γ: the Gumbel mean is μ + γβ.
const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;

impl Gumbel {
    /// The maximum-likelihood fit of `x` (at least two distinct values): β solves
    /// `β = x̄ − Σ x e^{−x/β} / Σ e^{−x/β}` (Newton's method from the moments' estimate
    /// β = s√6/π), then `μ = −β ln(mean e^{−x/β})`. The sums are taken about the mean, so
    /// tensions of 10⁶ N do not overflow.
    pub fn fit(x: &[f64]) -> Option<Gumbel> {
        let n = x.len() as f64;
        if x.len() < 2 || x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mean = x.iter().sum::<f64>() / n;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        if sd <= 0.0 {
            return None;
        }
        let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
        // g(β) = β − x̄ + Σ x w / Σ w with w = e^{−x/β} (here in deviations d, x̄ = 0).
        let g = |b: f64| {
            let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
            for &v in &d {
                let w = (-v / b).exp();
                (s0, s1, s2) = (s0 + w, s1 + v * w, s2 + v * v * w);
            }
            let r = s1 / s0;
            // d/dβ (Σ v w / Σ w) = (Σ v² w / Σ w − r²) / β².
            (b + r, 1.0 + (s2 / s0 - r * r) / (b * b))
        };
        let mut b = sd * 6f64.sqrt() / std::f64::consts::PI;
        for _ in 0..100 {
            let (f, df) = g(b);
            let next = (b - f / df).max(b / 10.0);
            if (next - b).abs() <= 1e-14 * b {
                b = next;
                break;
            }
            b = next;
        }
        let m = d.iter().map(|v| (-v / b).exp()).sum::<f64>() / n;
        Some(Gumbel { location: mean - b * m.ln(), scale: b })
    }

    /// The most probable maximum (the mode).
    pub fn most_probable_maximum(&self) -> f64 {
        self.location
    }

    /// The mean, μ + γβ.
    pub fn mean(&self) -> f64 {
        self.location + EULER_GAMMA * self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log_likelihood(x: &[f64], mu: f64, beta: f64) -> f64 {
        x.iter().map(|v| -(beta.ln()) - (v - mu) / beta - (-(v - mu) / beta).exp()).sum()
    }

    /// Against the likelihood maximised directly (a golden-section search over β with μ at
    /// its optimum for each β): the fit is the maximum to 1e-9, on maxima of a line's tension.
    #[test]
    fn the_fit_maximises_the_likelihood() {
        let x = [1.021e6, 1.034e6, 1.018e6, 1.052e6, 1.027e6, 1.041e6, 1.019e6, 1.030e6, 1.066e6, 1.024e6];
        let fit = Gumbel::fit(&x).unwrap();
        let mu_of =
            |b: f64| -b * (x.iter().map(|v| (-v / b + 1.03e6 / b).exp()).sum::<f64>() / x.len() as f64).ln() + 1.03e6;
        let (mut lo, mut hi) = (1.0, 1e6);
        let phi = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..200 {
            let (a, b) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
            if log_likelihood(&x, mu_of(a), a) > log_likelihood(&x, mu_of(b), b) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let beta = 0.5 * (lo + hi);
        assert!((fit.scale - beta).abs() <= 1e-6 * beta, "β {} against {beta}", fit.scale);
        assert!(
            (fit.location - mu_of(beta)).abs() <= 1e-9 * fit.location,
            "μ {} against {}",
            fit.location,
            mu_of(beta)
        );
        assert!(log_likelihood(&x, fit.location, fit.scale) >= log_likelihood(&x, mu_of(beta), beta) - 1e-9);
        assert_eq!(fit.most_probable_maximum(), fit.location);
        assert!(Gumbel::fit(&[1.0]).is_none() && Gumbel::fit(&[2.0, 2.0]).is_none());
    }
}
