//! Forward-mode automatic differentiation for the marine objects' Jacobians.
//!
//! The rigid body, the hydrodynamic cable and the net write their force laws once, generic
//! over [`Real`]; evaluated on `f64` they give the right-hand side, evaluated on
//! [`Dual<N>`] (a value and its N partial derivatives) they give the exact derivatives of
//! the same expressions, to rounding: an analytical Jacobian without a second,
//! hand-differentiated copy of each law that could drift from the first. Each object seeds
//! only the few states one force depends on (a cable node: its own and its two neighbours'
//! 18 states), so a Jacobian costs about N times a right-hand side over those states. Branches
//! (a slack segment, seabed contact) are taken on the value, as the `f64` evaluation takes
//! them: the derivative is that of the branch in force, as for any piecewise law.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// The scalar operations the force laws use: `f64`, or a [`Dual`] carrying derivatives.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (no derivative).
    fn cst(v: f64) -> Self;
    /// The value, without derivatives.
    fn value(self) -> f64;
    /// √x (derivative 0 at x = 0 rather than ∞, where the laws only reach 0 as a limit).
    fn sqrt(self) -> Self;
    /// |x| (derivative sign(x), 0 at 0).
    #[inline]
    fn abs(self) -> Self {
        if self.value() < 0.0 {
            -self
        } else {
            self
        }
    }
}

impl Real for f64 {
    #[inline]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline]
    fn value(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
}

/// A value and its derivatives with respect to N seeded variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// The value.
    pub v: f64,
    /// ∂value/∂(seed k), k = 0..N.
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// Variable `k` of the seeds, at value `v`.
    #[inline]
    pub fn var(v: f64, k: usize) -> Self {
        let mut d = [0.0; N];
        d[k] = 1.0;
        Dual { v, d }
    }
    /// Seeds `values` as variables `first..first + len`.
    pub fn vars<const M: usize>(values: &[f64], first: usize) -> [Self; M] {
        std::array::from_fn(|k| Dual::var(values[k], first + k))
    }
}

impl<const N: usize> Real for Dual<N> {
    #[inline]
    fn cst(v: f64) -> Self {
        Dual { v, d: [0.0; N] }
    }
    #[inline]
    fn value(self) -> f64 {
        self.v
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        let f = if s > 0.0 { 0.5 / s } else { 0.0 };
        Dual { v: s, d: self.d.map(|d| f * d) }
    }
}

macro_rules! zip_op {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let mut d = $a.d;
        for (k, $x) in d.iter_mut().enumerate() {
            let $y = $b.d[k];
            *$x = {
                let $x = *$x;
                $e
            };
        }
        d
    }};
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Dual { v: self.v + o.v, d: zip_op!(self, o, |a, b| a + b) }
    }
}
impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Dual { v: self.v - o.v, d: zip_op!(self, o, |a, b| a - b) }
    }
}
impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let (u, w) = (self.v, o.v);
        Dual { v: u * w, d: zip_op!(self, o, |a, b| a * w + u * b) }
    }
}
impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        let inv = 1.0 / o.v;
        Dual { v: q, d: zip_op!(self, o, |a, b| (a - q * b) * inv) }
    }
}
impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Dual { v: -self.v, d: self.d.map(|d| -d) }
    }
}
impl<const N: usize> AddAssign for Dual<N> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<const N: usize> SubAssign for Dual<N> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(self, c: f64) -> Self {
        Dual { v: self.v + c, d: self.d }
    }
}
impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(self, c: f64) -> Self {
        Dual { v: self.v - c, d: self.d }
    }
}
impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, c: f64) -> Self {
        Dual { v: self.v * c, d: self.d.map(|d| d * c) }
    }
}
impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, c: f64) -> Self {
        let inv = 1.0 / c;
        Dual { v: self.v / c, d: self.d.map(|d| d * inv) }
    }
}

/// 3-vector helpers over any [`Real`].
pub mod v3 {
    use super::Real;

    /// A 3-vector of `S`.
    pub type V3<S> = [S; 3];

    /// A constant vector.
    #[inline]
    pub fn cst<S: Real>(v: [f64; 3]) -> V3<S> {
        v.map(S::cst)
    }
    /// a + b.
    #[inline]
    pub fn add<S: Real>(a: V3<S>, b: V3<S>) -> V3<S> {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    /// a − b.
    #[inline]
    pub fn sub<S: Real>(a: V3<S>, b: V3<S>) -> V3<S> {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    /// s · a.
    #[inline]
    pub fn scale<S: Real>(a: V3<S>, s: S) -> V3<S> {
        [a[0] * s, a[1] * s, a[2] * s]
    }
    /// a · b.
    #[inline]
    pub fn dot<S: Real>(a: V3<S>, b: V3<S>) -> S {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    /// a × b.
    #[inline]
    pub fn cross<S: Real>(a: V3<S>, b: V3<S>) -> V3<S> {
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    }
    /// |a|.
    #[inline]
    pub fn norm<S: Real>(a: V3<S>) -> S {
        dot(a, a).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f<S: Real>(x: S, y: S) -> S {
        (x * x * y + S::cst(3.0)).sqrt() / (y - x * 2.0) + x * 0.5
    }

    #[test]
    fn derivatives_match_the_closed_form() {
        let (x, y) = (0.7, 2.3);
        let d = f(Dual::<2>::var(x, 0), Dual::<2>::var(y, 1));
        assert_eq!(d.v, f(x, y));
        let g = (x * x * y + 3.0).sqrt();
        let den = y - 2.0 * x;
        let dx = (x * y / g) / den + 2.0 * g / (den * den) + 0.5;
        let dy = (0.5 * x * x / g) / den - g / (den * den);
        assert!((d.d[0] - dx).abs() < 1e-14 && (d.d[1] - dy).abs() < 1e-14, "{d:?}");
    }
}
