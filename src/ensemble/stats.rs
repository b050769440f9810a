//! The statistics of one series, reduced while it runs in bounded memory: extremes and the
//! time of the maximum, the mean and standard deviation (Welford's update), and quantiles:
//! exact (numpy's linear interpolation) while the series has at most [`SAMPLES_KEPT`]
//! samples, which are kept for it, and beyond that by the P² algorithm (R. Jain and
//! I. Chlamtac, "The P² algorithm for dynamic calculation of quantiles and histograms without
//! storing observations", Comm. ACM 28(10), 1985), five markers per quantile, run alongside
//! from the first sample.

use serde::Serialize;

/// A statistic a cases file may ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Statistic {
    /// The largest sample.
    Max,
    /// The smallest sample.
    Min,
    /// The mean.
    Mean,
    /// The standard deviation (of the samples as a population, numpy's default `ddof=0`).
    Std,
    /// A quantile, in percent (`p50` the median, `p99`).
    Percentile(u8),
    /// The time of the largest sample (the first, if it repeats).
    TMax,
}

impl Statistic {
    /// `max`, `min`, `mean`, `std`, `p1`…`p99`, `t_max`.
    pub fn parse(s: &str) -> Option<Statistic> {
        match s {
            "max" => Some(Statistic::Max),
            "min" => Some(Statistic::Min),
            "mean" => Some(Statistic::Mean),
            "std" => Some(Statistic::Std),
            "t_max" => Some(Statistic::TMax),
            _ => s
                .strip_prefix('p')
                .and_then(|p| p.parse::<u8>().ok())
                .filter(|p| (1..=99).contains(p))
                .map(Statistic::Percentile),
        }
    }

    /// The keyword (the key in a row).
    pub fn keyword(self) -> String {
        match self {
            Statistic::Max => "max".into(),
            Statistic::Min => "min".into(),
            Statistic::Mean => "mean".into(),
            Statistic::Std => "std".into(),
            Statistic::Percentile(p) => format!("p{p}"),
            Statistic::TMax => "t_max".into(),
        }
    }
}

/// One quantile by P²: five marker heights, positions and desired positions.
#[derive(Clone, Debug)]
struct P2 {
    p: f64,
    q: [f64; 5],
    n: [f64; 5],
    desired: [f64; 5],
    increment: [f64; 5],
    count: usize,
}

impl P2 {
    fn new(p: f64) -> Self {
        P2 {
            p,
            q: [0.0; 5],
            n: [0.0, 1.0, 2.0, 3.0, 4.0],
            desired: [0.0, 2.0 * p, 4.0 * p, 2.0 + 2.0 * p, 4.0],
            increment: [0.0, p / 2.0, p, (1.0 + p) / 2.0, 1.0],
            count: 0,
        }
    }

    fn add(&mut self, x: f64) {
        if self.count < 5 {
            self.q[self.count] = x;
            self.count += 1;
            if self.count == 5 {
                self.q.sort_by(f64::total_cmp);
            }
            return;
        }
        self.count += 1;
        // The cell of x, the extremes moved out to it.
        let k = if x < self.q[0] {
            self.q[0] = x;
            0
        } else if x >= self.q[4] {
            self.q[4] = x;
            3
        } else {
            (0..4).find(|&i| x < self.q[i + 1]).unwrap_or(3)
        };
        for i in k + 1..5 {
            self.n[i] += 1.0;
        }
        for i in 0..5 {
            self.desired[i] += self.increment[i];
        }
        for i in 1..4 {
            let d = self.desired[i] - self.n[i];
            if (d >= 1.0 && self.n[i + 1] - self.n[i] > 1.0) || (d <= -1.0 && self.n[i - 1] - self.n[i] < -1.0) {
                let d = d.signum();
                let parabolic = self.parabolic(i, d);
                self.q[i] =
                    if self.q[i - 1] < parabolic && parabolic < self.q[i + 1] { parabolic } else { self.linear(i, d) };
                self.n[i] += d;
            }
        }
    }

    fn parabolic(&self, i: usize, d: f64) -> f64 {
        let (q, n) = (&self.q, &self.n);
        q[i] + d / (n[i + 1] - n[i - 1])
            * ((n[i] - n[i - 1] + d) * (q[i + 1] - q[i]) / (n[i + 1] - n[i])
                + (n[i + 1] - n[i] - d) * (q[i] - q[i - 1]) / (n[i] - n[i - 1]))
    }

    fn linear(&self, i: usize, d: f64) -> f64 {
        let j = if d > 0.0 { i + 1 } else { i - 1 };
        self.q[i] + d * (self.q[j] - self.q[i]) / (self.n[j] - self.n[i])
    }

    /// The estimate; for five samples or fewer, the exact quantile with numpy's linear
    /// interpolation.
    fn value(&self) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        if self.count <= 5 {
            let mut s = self.q[..self.count].to_vec();
            s.sort_by(f64::total_cmp);
            return linear_quantile(&s, self.p);
        }
        self.q[2]
    }
}

/// numpy's default quantile (linear interpolation between closest ranks) of sorted `s`.
pub fn linear_quantile(s: &[f64], p: f64) -> f64 {
    let h = p * (s.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(s.len() - 1);
    s[lo] + (h - lo as f64) * (s[hi] - s[lo])
}

/// Quantiles are exact up to this many samples of a series (8 bytes each are kept).
pub const SAMPLES_KEPT: usize = 8192;

/// The running statistics of one series.
#[derive(Clone, Debug)]
pub struct Reducer {
    /// The samples while there are at most [`SAMPLES_KEPT`] (kept only for quantiles).
    samples: Option<Vec<f64>>,
    count: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
    t_max: f64,
    quantiles: Vec<P2>,
}

impl Reducer {
    /// Statistics for `wanted` (only the quantiles asked for are kept).
    pub fn new(wanted: &[Statistic]) -> Self {
        let quantiles: Vec<P2> = wanted
            .iter()
            .filter_map(|s| match s {
                Statistic::Percentile(p) => Some(P2::new(*p as f64 / 100.0)),
                _ => None,
            })
            .collect();
        let samples = (!quantiles.is_empty()).then(Vec::new);
        Reducer {
            samples,
            count: 0,
            mean: 0.0,
            m2: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            t_max: f64::NAN,
            quantiles,
        }
    }

    /// The sample `x` at time `t`.
    pub fn add(&mut self, t: f64, x: f64) {
        self.count += 1;
        let delta = x - self.mean;
        self.mean += delta / self.count as f64;
        self.m2 += delta * (x - self.mean);
        if x > self.max {
            (self.max, self.t_max) = (x, t);
        }
        self.min = self.min.min(x);
        for q in &mut self.quantiles {
            q.add(x);
        }
        if let Some(kept) = &mut self.samples {
            if kept.len() < SAMPLES_KEPT {
                kept.push(x);
            } else {
                self.samples = None;
            }
        }
    }

    /// The samples so far.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The value of `s` (NaN without samples).
    pub fn value(&self, s: Statistic) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        match s {
            Statistic::Max => self.max,
            Statistic::Min => self.min,
            Statistic::Mean => self.mean,
            Statistic::Std => (self.m2 / self.count as f64).sqrt(),
            Statistic::TMax => self.t_max,
            Statistic::Percentile(p) => {
                let p = p as f64 / 100.0;
                match &self.samples {
                    Some(kept) if kept.len() as u64 == self.count => {
                        let mut sorted = kept.clone();
                        sorted.sort_by(f64::total_cmp);
                        linear_quantile(&sorted, p)
                    }
                    _ => self.quantiles.iter().find(|q| q.p == p).map_or(f64::NAN, P2::value),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A series of a moored line's kind: a mean, a slow and a fast oscillation, a deterministic
    /// jitter.
    fn series(n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.1;
                1e6 + 3e4 * (0.3 * t).sin() + 1e4 * (2.1 * t).cos() + 500.0 * ((k * 7919 % 1000) as f64 / 1000.0 - 0.5)
            })
            .collect()
    }

    #[test]
    fn the_moments_and_extremes_are_the_direct_ones() {
        let x = series(10_000);
        let mut r = Reducer::new(&[Statistic::Max, Statistic::Std]);
        for (k, &v) in x.iter().enumerate() {
            r.add(k as f64 * 0.1, v);
        }
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        let (kmax, max) =
            x.iter().enumerate().fold((0, f64::NEG_INFINITY), |a, (k, &v)| if v > a.1 { (k, v) } else { a });
        assert!((r.value(Statistic::Mean) - mean).abs() <= 1e-12 * mean);
        assert!((r.value(Statistic::Std) - std).abs() <= 1e-9 * std);
        assert_eq!(r.value(Statistic::Max), max);
        assert_eq!(r.value(Statistic::Min), x.iter().copied().fold(f64::INFINITY, f64::min));
        assert_eq!(r.value(Statistic::TMax), kmax as f64 * 0.1);
    }

    #[test]
    fn quantiles_are_exact_up_to_the_samples_kept() {
        let x = series(SAMPLES_KEPT);
        let mut sorted = x.clone();
        sorted.sort_by(f64::total_cmp);
        let mut r = Reducer::new(&[Statistic::Percentile(99)]);
        x.iter().for_each(|&v| r.add(0.0, v));
        assert_eq!(r.value(Statistic::Percentile(99)), linear_quantile(&sorted, 0.99));
    }

    #[test]
    fn p2_quantiles_are_close_to_the_sorted_ones() {
        let x = series(3 * SAMPLES_KEPT);
        let mut sorted = x.clone();
        sorted.sort_by(f64::total_cmp);
        let range = sorted[sorted.len() - 1] - sorted[0];
        for p in [50u8, 90, 99] {
            let mut r = Reducer::new(&[Statistic::Percentile(p)]);
            x.iter().for_each(|&v| r.add(0.0, v));
            let exact = linear_quantile(&sorted, p as f64 / 100.0);
            let got = r.value(Statistic::Percentile(p));
            // P² assumes samples in random order; a slowly swept oscillation is its hard case.
            assert!((got - exact).abs() < 0.02 * range, "p{p}: {got} against {exact} (range {range})");
        }
        // Five samples or fewer: exact.
        let mut r = Reducer::new(&[Statistic::Percentile(50)]);
        [3.0, 1.0, 2.0, 10.0].iter().for_each(|&v| r.add(0.0, v));
        assert_eq!(r.value(Statistic::Percentile(50)), 2.5);
    }

    #[test]
    fn statistics_parse_by_keyword() {
        assert_eq!(Statistic::parse("p99"), Some(Statistic::Percentile(99)));
        assert_eq!(Statistic::parse("t_max"), Some(Statistic::TMax));
        for bad in ["p0", "p100", "median", "P50"] {
            assert_eq!(Statistic::parse(bad), None, "{bad}");
        }
    }
}
