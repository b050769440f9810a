//! `<Waves>` children of the `Environment` element, read into wave components.
//!
//! ```xml
//! <Waves Type="regular" Height="6" Period="10" Direction="0" Phase="0"/>
//! <Waves Type="jonswap" Hs="4" Tp="10" Gamma="3.3" Components="200" Seed="7"
//!        FrequencyRange="0.3,2.5" Direction="30" Spreading="cos2s" SpreadingExponent="8" Directions="9"/>
//! <Waves Type="pierson-moskowitz" Hs="4" Tp="10" Seed="7"/>
//! <Waves Type="components" File="sea.csv"/>
//! ```
//!
//! A components file (relative to the input file) has one component per line,
//! `omega_rad_s, amplitude_m, phase_rad, direction_deg`, separated by commas (or blanks),
//! after an optional header line of those names; `#` starts a comment. Each line is one
//! a·cos(ω t − k (x cos β + y sin β) + φ), taken exactly as written.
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
use crate::config::{DataFiles, Element, InputError, ObjectConfig};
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
pub(crate) fn waves(
    env: &ObjectConfig,
    el: &Element,
    files: &DataFiles,
) -> Result<Vec<WaveComponent>, Vec<InputError>> {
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
        Some(("components", _)) => match r.text("File").map(|a| (a.value.trim().to_string(), a.value_span)) {
            None => r.error(el.span, "<Waves Type=\"components\"> needs File=\"…\" (a CSV file of components)"),
            Some((path, span)) => match files.get(&path) {
                None => r.error(span, DataFiles::missing(&path)),
                Some(text) => match components_csv(text) {
                    Ok(c) => out = c,
                    Err(e) => r.error(span, format!("<Waves File=\"{path}\">: {path}:{e}")),
                },
            },
        },
        Some((other, span)) => r.error(
            span,
            format!("<Waves>: unknown Type '{other}'; valid: regular, jonswap, pierson-moskowitz, components"),
        ),
        None => r.error(el.span, "<Waves> needs a Type (regular, jonswap, pierson-moskowitz, components)"),
    }
    r.finish(false)?;
    Ok(out)
}

/// The columns of a components file, in order.
const COLUMNS: [&str; 4] = ["omega_rad_s", "amplitude_m", "phase_rad", "direction_deg"];

/// The components of a components file; the error as `LINE:COL: message`.
pub(crate) fn components_csv(text: &str) -> Result<Vec<WaveComponent>, String> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("");
        if line.trim().is_empty() {
            continue;
        }
        // Fields with the column (1-based) where each starts.
        let mut fields = Vec::new();
        let mut start = None;
        for (c, ch) in line.char_indices().chain([(line.len(), ',')]) {
            let sep = ch == ',' || ch.is_whitespace();
            match (sep, start) {
                (false, None) => start = Some(c),
                (true, Some(s)) => {
                    fields.push((&line[s..c], line[..s].chars().count() + 1));
                    start = None;
                }
                _ => {}
            }
        }
        let at = |col: usize, msg: String| format!("{}:{col}: {msg}", i + 1);
        if out.is_empty() && fields.iter().map(|f| f.0).eq(COLUMNS) {
            continue;
        }
        if fields.len() != 4 {
            return Err(at(
                1,
                format!("a component has 4 values ({}), this line has {}", COLUMNS.join(", "), fields.len()),
            ));
        }
        let mut v = [0.0; 4];
        for (k, (field, col)) in fields.iter().enumerate() {
            v[k] = match field.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                _ => return Err(at(*col, format!("{} must be a finite number, got '{field}'", COLUMNS[k]))),
            };
        }
        if v[0] <= 0.0 {
            return Err(at(fields[0].1, format!("omega_rad_s must be > 0, got {}", v[0])));
        }
        if v[1] < 0.0 {
            return Err(at(fields[1].1, format!("amplitude_m must be ≥ 0, got {}", v[1])));
        }
        if out.len() == MAX_COMPONENTS {
            return Err(at(1, format!("at most {MAX_COMPONENTS} components")));
        }
        out.push(WaveComponent { omega: v[0], amplitude: v[1], k: 0.0, phase: v[2], direction: v[3].to_radians() });
    }
    if out.is_empty() {
        return Err(format!("1:1: no components (one per line: {})", COLUMNS.join(", ")));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_components_file_is_read_exactly_and_its_errors_are_located() {
        let text = "omega_rad_s, amplitude_m, phase_rad, direction_deg\n# a comment\n0.6283185307179586, 1.5, 0.25, 30\n\n1.1 0.2 -3 -45  # blanks work too\n";
        let c = components_csv(text).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(
            (c[0].omega, c[0].amplitude, c[0].phase, c[0].direction),
            (0.6283185307179586, 1.5, 0.25, 30f64.to_radians())
        );
        assert_eq!((c[1].omega, c[1].amplitude, c[1].phase, c[1].direction), (1.1, 0.2, -3.0, -45f64.to_radians()));
        for (bad, expected) in [
            ("1, 2, 3\n", "1:1: a component has 4 values"),
            ("0.5, 1, 0, 0\n0.6, x, 0, 0\n", "2:6: amplitude_m must be a finite number, got 'x'"),
            ("  -0.5, 1, 0, 0\n", "1:3: omega_rad_s must be > 0"),
            ("0.5, -1, 0, 0\n", "1:6: amplitude_m must be ≥ 0"),
            ("# nothing\n", "1:1: no components"),
        ] {
            let e = components_csv(bad).unwrap_err();
            assert!(e.starts_with(expected), "{bad:?}: {e}");
        }
    }
}
