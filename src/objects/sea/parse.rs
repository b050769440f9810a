//! `<Waves>` children of the `Environment` element, read into wave components.
//!
//! ```xml
//! <Waves Type="regular" Height="6" Period="10" Direction="0" Phase="0"/>
//! <Waves Type="jonswap" Hs="4" Tp="10" Gamma="3.3" Components="200" Seed="7"
//!        FrequencyRange="0.3,2.5" Direction="30" Spreading="cos2s" SpreadingExponent="8" Directions="9"/>
//! <Waves Type="pierson-moskowitz" Hs="4" Tp="10" Seed="7"/>
//! ```
//!
//! A spectrum's band [ωmin, ωmax] (default: all but 0.5 % of m0 in each tail,
//! [`Jonswap::default_band`]) is cut into `Components` equal bins; bin i's component has the
//! spectrum's integral over the bin as its variance a²/2 (so the components carry exactly
//! ∫ S over the band), its frequency at a uniformly random position inside the bin, and a
//! uniformly random phase. With spreading, each bin's variance is shared among `Directions`
//! directions by the cos-2s weights ([`cos2s_weights`]), each with its own random phase.
//! The random numbers: ChaCha8 keyed by `Seed` (the key's first 8 bytes the seed,
//! little-endian, the rest zero), each uniform number the top 53 bits of the next `u64`
//! over 2⁵³, drawn in the order bin by bin: position, then a phase per direction. One
//! seed is one sea on every platform.

use std::f64::consts::PI;

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use super::spectrum::{cos2s_weights, Jonswap};
use super::WaveComponent;
use crate::config::{Element, InputError, ObjectConfig};
use crate::objects::params::ParamReader;

/// The most components one `<Waves>` may give (components × directions).
pub const MAX_COMPONENTS: usize = 100_000;

/// A uniform number in [0, 1) from the generator (the top 53 bits).
fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The generator of `seed`.
fn generator(seed: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    ChaCha8Rng::from_seed(key)
}

/// The components of one `<Waves>` element of `env` (the Environment's `<Lib>`); `k` is
/// left for [`super::Sea::new`].
pub(crate) fn waves(env: &ObjectConfig, el: &Element) -> Result<Vec<WaveComponent>, Vec<InputError>> {
    let cfg = ObjectConfig { params: el.attrs.clone(), span: el.span, children: el.children.clone(), ..env.clone() };
    let mut r = ParamReader::new(&cfg);
    let ty = r.text("Type").map(|a| (a.value.trim().to_ascii_lowercase(), a.value_span));
    let direction = r.f64_or("Direction", 0.0).to_radians();
    let mut out = Vec::new();
    match ty.as_ref().map(|(t, s)| (t.as_str(), *s)) {
        Some(("regular", _)) => {
            let amplitude = match (r.f64_opt("Height"), r.f64_opt("Amplitude")) {
                (Some(h), None) => h / 2.0,
                (None, Some(a)) => a,
                _ => {
                    r.error(el.span, "<Waves Type=\"regular\"> needs Height or Amplitude (one of them)");
                    f64::NAN
                }
            };
            let period = r.f64_required("Period");
            let phase = r.f64_or("Phase", 0.0).to_radians();
            if !(period > 0.0 && period.is_finite()) {
                r.error(r.object().span, format!("<Waves>: 'Period' must be > 0, got {period}"));
            }
            if amplitude < 0.0 {
                r.error(el.span, "<Waves>: the wave height must be ≥ 0");
            }
            out.push(WaveComponent { amplitude, omega: 2.0 * PI / period, k: 0.0, direction, phase });
        }
        Some((kind @ ("jonswap" | "pierson-moskowitz"), _)) => {
            let hs = r.f64_required("Hs");
            let tp = r.f64_required("Tp");
            let gamma = if kind == "jonswap" { r.f64_or("Gamma", 3.3) } else { 1.0 };
            let n = r.usize_or("Components", 200, 1);
            let seed = r.f64_or("Seed", 0.0);
            let band = r.vec_or("FrequencyRange", &[f64::NAN, f64::NAN]);
            let spreading = r.text("Spreading").map(|a| (a.value.trim().to_string(), a.value_span));
            let s = r.f64_or("SpreadingExponent", 1.0);
            let directions = r.usize_or("Directions", 1, 1);
            let mut problems: Vec<String> = Vec::new();
            if !(hs > 0.0 && tp > 0.0) {
                problems.push(format!("Hs and Tp must be > 0, got {hs} and {tp}"));
            }
            if !(1.0..=20.0).contains(&gamma) {
                problems.push(format!("Gamma must be within 1…20, got {gamma}"));
            }
            if !(seed >= 0.0 && seed.fract() == 0.0 && seed < 2f64.powi(53)) {
                problems.push(format!("Seed must be a whole number ≥ 0, got {seed}"));
            }
            let spread_given =
                ["SpreadingExponent", "Directions"].iter().any(|n| el.attrs.iter().any(|a| a.name == *n));
            if spreading.is_none() && spread_given {
                problems.push("SpreadingExponent and Directions need Spreading=\"cos2s\"".into());
            }
            let weights = match &spreading {
                None => vec![(0.0, 1.0)],
                Some((name, _)) if name == "cos2s" => {
                    if !(s > 0.0 && s.is_finite()) {
                        problems.push(format!("SpreadingExponent must be > 0, got {s}"));
                    }
                    cos2s_weights(s.max(1e-3), directions)
                }
                Some((name, span)) => {
                    r.error(*span, format!("<Waves>: unknown Spreading '{name}'; valid: cos2s"));
                    problems.push(String::new());
                    vec![(0.0, 1.0)]
                }
            };
            if n.saturating_mul(weights.len()) > MAX_COMPONENTS {
                problems.push(format!("at most {MAX_COMPONENTS} components (Components × Directions)"));
            }
            let spectrum = Jonswap { hs, tp, gamma };
            let given = !band[0].is_nan();
            let (lo, hi) = if given && band.len() == 2 { (band[0], band[1]) } else { (f64::NAN, f64::NAN) };
            let (lo, hi) = if !given && problems.is_empty() { spectrum.default_band() } else { (lo, hi) };
            if given && !(band.len() == 2 && lo > 0.0 && hi > lo) {
                problems.push("FrequencyRange must be 'wmin,wmax' rad/s with 0 < wmin < wmax".into());
            }
            for p in problems.iter().filter(|p| !p.is_empty()) {
                r.error(el.span, format!("<Waves Type=\"{kind}\">: {p}"));
            }
            let ok = problems.is_empty();
            if ok {
                let mut rng = generator(seed as u64);
                let width = (hi - lo) / n as f64;
                for i in 0..n {
                    let a = lo + i as f64 * width;
                    let omega = a + uniform(&mut rng) * width;
                    let variance = spectrum.integral(a, a + width, 4);
                    for &(offset, w) in &weights {
                        let phase = 2.0 * PI * uniform(&mut rng);
                        let amplitude = (2.0 * variance * w).sqrt();
                        out.push(WaveComponent { amplitude, omega, k: 0.0, direction: direction + offset, phase });
                    }
                }
            }
        }
        Some(("components", span)) => {
            r.text("File");
            r.error(span, "<Waves Type=\"components\"> (a file of components) is not supported yet");
        }
        Some((other, span)) => {
            r.error(span, format!("<Waves>: unknown Type '{other}'; valid: regular, jonswap, pierson-moskowitz"))
        }
        None => r.error(el.span, "<Waves> needs a Type (regular, jonswap, pierson-moskowitz)"),
    }
    r.finish(false)?;
    Ok(out)
}
