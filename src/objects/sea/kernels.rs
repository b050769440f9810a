//! Branch-free sine, cosine and exponential for the sea's loops over components, so that the
//! compiler can run them on several components at once: musl's polynomial kernels (`__sin.c`,
//! `__cos.c`, the libm crate's port) after a one-stage Cody–Waite reduction, and a degree-13
//! Taylor polynomial of e^r on |r| ≤ ln 2 / 2. Integers come out of the floating-point
//! round-to-integer trick (x + 1.5·2⁵² − 1.5·2⁵²), so every operation is IEEE arithmetic and
//! a result is the same on every target, wasm32 included.
//!
//! Accuracy (tested against libm over the ranges the sea uses): within 2 ulp of libm's, or
//! within 2e-20 absolute for a sine or cosine near its zeros (1e-21 below |x| = 1e5), for
//! |x| ≤ [`SIN_COS_LIMIT`]; e^x for x in [−700, 700] (below −700 it gives e^−700 ≈ 1e−304).

// The coefficients as musl writes them (more digits than an f64 holds; each rounds to the
// kernel's bits).
#![allow(clippy::excessive_precision)]

/// 1.5·2⁵²: (x + MAGIC) − MAGIC rounds x to the nearest integer for |x| < 2⁵¹, and the low
/// bits of x + MAGIC hold that integer.
const MAGIC: f64 = 6755399441055744.0;

/// The largest |x| the reduction serves to 1e-21: n·(π/2)'s leading part (33 bits) is then
/// exact (musl's `__rem_pio2` first stage, for |x| < 2²⁰·π/2).
pub const SIN_COS_LIMIT: f64 = 1.6e6;

// __rem_pio2.c (musl): 2/π, π/2 in a 33-bit leading part and its tail.
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
const PIO2_1: f64 = 1.57079632673412561417e+00;
const PIO2_1T: f64 = 6.07710050650619224932e-11;

// __sin.c (musl): sin(x) ≈ x + S1 x³ + … + S6 x¹³ on [−π/4, π/4].
const S1: f64 = -1.66666666666666324348e-01;
const S2: f64 = 8.33333333332248946124e-03;
const S3: f64 = -1.98412698298579493134e-04;
const S4: f64 = 2.75573137070700676789e-06;
const S5: f64 = -2.50507602534068634195e-08;
const S6: f64 = 1.58969099521155010221e-10;

// __cos.c (musl): cos(x) ≈ 1 − x²/2 + C1 x⁴ + … + C6 x¹⁴ on [−π/4, π/4].
const C1: f64 = 4.16666666666666019037e-02;
const C2: f64 = -1.38888888888741095749e-03;
const C3: f64 = 2.48015872894767294178e-05;
const C4: f64 = -2.75573143513906633035e-07;
const C5: f64 = 2.08757232129817482790e-09;
const C6: f64 = -1.13596475577881948265e-11;

/// (sin x, cos x) for |x| ≤ [`SIN_COS_LIMIT`].
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let shifted = x * INV_PIO2 + MAGIC;
    let n = shifted - MAGIC;
    let quadrant = shifted.to_bits() & 3;
    // x − n π/2 as y0 + y1.
    let r = x - n * PIO2_1;
    let w = n * PIO2_1T;
    let y0 = r - w;
    let y1 = (r - y0) - w;
    let z = y0 * y0;
    let zz = z * z;
    // __sin(y0, y1, 1)
    let rs = S2 + z * (S3 + z * S4) + z * zz * (S5 + z * S6);
    let v = z * y0;
    let sin = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * S1);
    // __cos(y0, y1)
    let rc = z * (C1 + z * (C2 + z * C3)) + zz * zz * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_hz = 1.0 - hz;
    let cos = one_hz + (((1.0 - one_hz) - hz) + (z * rc - y0 * y1));
    // Quadrant q: (sin, cos) of x are (s, c), (c, −s), (−s, −c), (−c, s).
    let swap = quadrant & 1 == 1;
    let (a, b) = if swap { (cos, sin) } else { (sin, cos) };
    let sign_sin = if quadrant & 2 == 2 { -1.0 } else { 1.0 };
    let sign_cos = if (quadrant + 1) & 2 == 2 { -1.0 } else { 1.0 };
    (sign_sin * a, sign_cos * b)
}

const LOG2E: f64 = std::f64::consts::LOG2_E;
// e_exp.c (musl): ln 2 as a leading part with 32 trailing zero bits and its tail.
const LN2_HI: f64 = 6.93147180369123816490e-01;
const LN2_LO: f64 = 1.90821492927058770002e-10;

/// e^x for x in [−700, 700] (clamped there).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    let x = x.clamp(-700.0, 700.0);
    let shifted = x * LOG2E + MAGIC;
    let n = shifted - MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // e^r, |r| ≤ 0.347: Taylor to r¹³ (the next term is below 4e-18), Horner.
    let mut p = 1.0 / 6227020800.0;
    for k in (1..=12).rev() {
        p = p * r + 1.0 / FACTORIALS[k];
    }
    let p = p * r + 1.0;
    // 2ⁿ from n's bits in `shifted` (n + 2⁵¹ in the low mantissa bits: 2⁵¹ ≡ 0 mod 2¹¹).
    let n_bits = shifted.to_bits().wrapping_sub(MAGIC.to_bits());
    let scale = f64::from_bits(n_bits.wrapping_add(1023) << 52);
    p * scale
}

/// k! for k = 0 … 12.
const FACTORIALS: [f64; 13] =
    [1.0, 1.0, 2.0, 6.0, 24.0, 120.0, 720.0, 5040.0, 40320.0, 362880.0, 3628800.0, 39916800.0, 479001600.0];

#[cfg(test)]
mod tests {
    use super::*;

    /// Against libm (musl's, the crate's portable functions) at 200,000 arguments spread
    /// over the ranges the sea uses: the phases ω t − k x + φ of a long run, and −k s.
    #[test]
    fn kernels_agree_with_libm() {
        let mut state = 0x9E3779B97F4A7C15u64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let ulp = |v: f64| f64::EPSILON * v.abs().max(f64::MIN_POSITIVE);
        for _ in 0..200_000 {
            let scale = [1.0, 10.0, 1e3, 1e5, SIN_COS_LIMIT][(uniform() * 5.0) as usize];
            let x = (2.0 * uniform() - 1.0) * scale;
            let (s, c) = sin_cos(x);
            let (ls, lc) = (libm::sin(x), libm::cos(x));
            let floor = if x.abs() < 1e5 { 1e-21 } else { 2e-20 };
            assert!((s - ls).abs() <= (2.0 * ulp(ls)).max(floor), "sin {x}: {s} against {ls}");
            assert!((c - lc).abs() <= (2.0 * ulp(lc)).max(floor), "cos {x}: {c} against {lc}");
            let y = -700.0 * uniform() + 5.0 * uniform();
            let (e, le) = (exp(y), libm::exp(y));
            assert!((e - le).abs() <= 2.0 * ulp(le), "exp {y}: {e} against {le}");
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(-800.0) > 0.0 && exp(-800.0) < 1e-303);
    }
}
