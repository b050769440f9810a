//! The elementary functions every result depends on, the same on every target. The
//! platform's own differ in the last bit (glibc's natively, another port on
//! `wasm32-unknown-unknown`), and under adaptive step control one bit in a step-size factor
//! changes the step sequence: a run in the browser would then not be the run on the desktop.
//! `pow` is a port of glibc's (below); the others come from the `libm` crate (the Rust port of
//! musl's libm) everywhere; `sqrt`, `abs` and the arithmetic are correctly rounded by IEEE 754
//! and need no such care.
//!
//! The step-size controllers take their `pow` as an option ([`Pow`]): the portable one by
//! default, or the platform's, which is what CVODE and ARKODE call (the CVODE 6.4.1 reference
//! runs were linked against glibc), so that the tests can reproduce those runs step for step.

/// Which `pow` a step-size controller calls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Pow {
    /// [`pow`]: the same bits on every target, glibc's on x86-64 (the default).
    #[default]
    Portable,
    /// `f64::powf`: the platform's (glibc's natively), as SUNDIALS' `SUNRpowerR` calls it.
    Platform,
}

#[cfg(test)]
thread_local! {
    /// The arguments of every [`Pow::apply`] on this thread while `Some` (tests only:
    /// `agreement` measures the ported `pow` on what the controllers ask of it).
    static RECORD: std::cell::RefCell<Option<Vec<(f64, f64)>>> = const { std::cell::RefCell::new(None) };
}

impl Pow {
    /// `x^y` with the chosen implementation.
    #[inline]
    pub fn apply(self, x: f64, y: f64) -> f64 {
        #[cfg(test)]
        RECORD.with(|r| {
            if let Some(v) = r.borrow_mut().as_mut() {
                v.push((x, y));
            }
        });
        match self {
            Pow::Portable => pow(x, y),
            Pow::Platform => x.powf(y),
        }
    }
}

mod pow;

/// `x^y`: Arm's optimized-routines algorithm, which glibc (since 2.28) and musl use, in its
/// fused build ([`pow::pow_fma`]), so that it gives the bits of glibc's `pow` on x86-64 CPUs
/// with FMA — and the same bits on every other target, wasm32 included, since each fused
/// operation is an exactly rounded `f64::mul_add`. On the step-size controllers' arguments in
/// the reference fixtures it agrees with glibc's on every call, where the `libm` crate's
/// (FreeBSD's older algorithm) agreed on 91 % (`agreement`).
#[inline]
pub fn pow(x: f64, y: f64) -> f64 {
    pow::pow_fma(x, y)
}

/// `x^n` by binary powering (the algorithm of compiler-rt's `__powidf2`, written out so that
/// no target substitutes another).
#[inline]
pub fn powi(x: f64, n: i32) -> f64 {
    let mut base = x;
    let mut e = n.unsigned_abs();
    let mut r = 1.0;
    loop {
        if e & 1 == 1 {
            r *= base;
        }
        e >>= 1;
        if e == 0 {
            break;
        }
        base *= base;
    }
    if n < 0 {
        1.0 / r
    } else {
        r
    }
}

macro_rules! unary {
    ($($(#[$doc:meta])* $name:ident => $libm:ident;)*) => {
        $(
            $(#[$doc])*
            #[inline]
            pub fn $name(x: f64) -> f64 {
                libm::$libm(x)
            }
        )*
    };
}

unary! {
    /// Sine.
    sin => sin;
    /// Cosine.
    cos => cos;
    /// Tangent.
    tan => tan;
    /// Arcsine.
    asin => asin;
    /// Arccosine.
    acos => acos;
    /// Arctangent.
    atan => atan;
    /// Hyperbolic sine.
    sinh => sinh;
    /// Hyperbolic cosine.
    cosh => cosh;
    /// Hyperbolic tangent.
    tanh => tanh;
    /// Inverse hyperbolic sine.
    asinh => asinh;
    /// `e^x`.
    exp => exp;
    /// Natural logarithm.
    ln => log;
    /// Base-10 logarithm.
    log10 => log10;
    /// Cube root.
    cbrt => cbrt;
}

/// (sin x, cos x) with one argument reduction, bit for bit [`sin`] and [`cos`] (libm's
/// `sincos`, musl's: the same reduction and kernels).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// `atan(y/x)` in the quadrant of (x, y).
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod agreement;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agree_with_the_platform_to_an_ulp_or_two() {
        for k in 0..200 {
            let x = -7.0 + 0.071 * k as f64;
            let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1e-300);
            assert!(close(sin(x), x.sin()) && close(cos(x), x.cos()) && close(exp(x), x.exp()), "{x}");
            assert!(close(atan2(x, 1.3), x.atan2(1.3)) && close(tanh(x), x.tanh()), "{x}");
            let y = x.abs() + 0.01;
            assert!(close(ln(y), y.ln()) && close(pow(y, 0.37), y.powf(0.37)) && close(cbrt(y), y.cbrt()), "{y}");
            for n in [-5, -1, 0, 1, 2, 3, 7, 16] {
                assert!(close(powi(y, n), y.powi(n)), "{y}^{n}");
            }
        }
        assert_eq!(powi(2.0, 10), 1024.0);
        assert_eq!(powi(2.0, -2), 0.25);
        assert_eq!(powi(0.0, 0), 1.0);
    }
}
