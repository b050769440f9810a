//! The elastic catenary: the static shape and end tensions of a uniform line under its own
//! submerged weight, with an optional grounded part on a frictionless seabed.
//!
//! In the vertical plane through the ends, with the lower end (the anchor) at the origin, x
//! horizontal towards the upper end (the fairlead) and z up, a line of unstretched length L,
//! submerged weight w per unit length and axial stiffness EA reaching horizontal span X and
//! height Z satisfies (Irvine, "Cable Structures", 1981; the form of Jonkman's FAST/MAP
//! quasi-static solver):
//!
//! ```text
//!   fully suspended, V_A = V_F − wL:
//!     X = H/w [asinh(V_F/H) − asinh(V_A/H)] + H L/EA
//!     Z = H/w [√(1+(V_F/H)²) − √(1+(V_A/H)²)] + (V_F L − w L²/2)/EA
//!   touching the seabed (no friction), L_B = L − V_F/w on the bottom:
//!     X = L_B + H/w asinh(V_F/H) + H L/EA
//!     Z = H/w [√(1+(V_F/H)²) − 1] + V_F²/(2 EA w)
//! ```
//!
//! H is the horizontal tension (the same along the line), V_F the vertical tension at the
//! fairlead. Solved for (H, V_F) by Newton's method with a backtracking line search from
//! MAP's initial guess (Peyrot & Goulois 1979).

use crate::math::{asinh, tanh};

fn sqrt(x: f64) -> f64 {
    x.sqrt()
}

/// A solved catenary (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Catenary {
    /// Horizontal tension H, N.
    pub horizontal: f64,
    /// Vertical tension at the fairlead V_F, N.
    pub vertical_fairlead: f64,
    /// Unstretched length lying on the seabed (0 when suspended), m.
    pub grounded: f64,
    length: f64,
    weight: f64,
    ea: f64,
}

/// Why no catenary was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CatenaryError {
    /// Weight, length or stiffness not positive, or a zero horizontal span.
    Degenerate,
    /// Newton's method did not converge.
    NoConvergence,
}

impl Catenary {
    /// The catenary of a line of unstretched `length`, submerged `weight` per metre and
    /// stiffness `ea` spanning `span` horizontally and rising `height` from anchor to
    /// fairlead; `seabed`: the anchor lies on a seabed the line may rest on.
    pub fn solve(
        span: f64,
        height: f64,
        length: f64,
        weight: f64,
        ea: f64,
        seabed: bool,
    ) -> Result<Self, CatenaryError> {
        if !(span > 0.0 && length > 0.0 && weight > 0.0 && ea > 0.0) {
            return Err(CatenaryError::Degenerate);
        }
        let mut c = Catenary { horizontal: 0.0, vertical_fairlead: 0.0, grounded: 0.0, length, weight, ea };
        // MAP's initial guess (Peyrot & Goulois 1979).
        let chord = sqrt(span * span + height * height);
        let lambda =
            if length <= chord { 0.2 } else { sqrt(3.0 * ((length * length - height * height) / (span * span) - 1.0)) };
        let mut h = (weight * span / (2.0 * lambda)).abs().max(1e-3 * weight * length);
        let mut v = 0.5 * weight * (height / tanh(lambda) + length);
        let residual = |h: f64, v: f64| -> [f64; 2] {
            let (x, z) = c.ends(h, v, seabed);
            [x - span, z - height]
        };
        let scale = span.max(height.abs()).max(length);
        let mut r = residual(h, v);
        for _ in 0..200 {
            let norm = r[0].abs().max(r[1].abs());
            if norm < 1e-12 * scale {
                c.horizontal = h;
                c.vertical_fairlead = v;
                c.grounded = if seabed { (length - v / weight).max(0.0) } else { 0.0 };
                return Ok(c);
            }
            // Jacobian by central differences (setup code, two unknowns).
            let (dh, dv) = (1e-7 * h.abs().max(1.0), 1e-7 * v.abs().max(1.0));
            let (rh1, rh0) = (residual(h + dh, v), residual(h - dh, v));
            let (rv1, rv0) = (residual(h, v + dv), residual(h, v - dv));
            let j = [
                [(rh1[0] - rh0[0]) / (2.0 * dh), (rv1[0] - rv0[0]) / (2.0 * dv)],
                [(rh1[1] - rh0[1]) / (2.0 * dh), (rv1[1] - rv0[1]) / (2.0 * dv)],
            ];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det == 0.0 || !det.is_finite() {
                return Err(CatenaryError::NoConvergence);
            }
            let sh = -(j[1][1] * r[0] - j[0][1] * r[1]) / det;
            let sv = -(-j[1][0] * r[0] + j[0][0] * r[1]) / det;
            let mut step = 1.0;
            loop {
                let (h1, v1) = (h + step * sh, v + step * sv);
                if h1 > 0.0 {
                    let r1 = residual(h1, v1);
                    if r1[0].abs().max(r1[1].abs()) < norm || step < 1e-6 {
                        (h, v, r) = (h1, v1, r1);
                        break;
                    }
                }
                step *= 0.5;
                if step < 1e-12 {
                    return Err(CatenaryError::NoConvergence);
                }
            }
        }
        Err(CatenaryError::NoConvergence)
    }

    /// The span and height reached for tensions (h, v).
    fn ends(&self, h: f64, v: f64, seabed: bool) -> (f64, f64) {
        let (l, w, ea) = (self.length, self.weight, self.ea);
        if seabed && v < w * l {
            let v = v.max(0.0);
            let lb = l - v / w;
            let x = lb + h / w * asinh(v / h) + h * l / ea;
            let z = h / w * (sqrt(1.0 + (v / h) * (v / h)) - 1.0) + v * v / (2.0 * ea * w);
            (x, z)
        } else {
            let va = v - w * l;
            let x = h / w * (asinh(v / h) - asinh(va / h)) + h * l / ea;
            let z = h / w * (sqrt(1.0 + (v / h) * (v / h)) - sqrt(1.0 + (va / h) * (va / h)))
                + (v * l - w * l * l / 2.0) / ea;
            (x, z)
        }
    }

    /// The point at unstretched arc length `s` from the anchor: (horizontal, height) from it.
    pub fn position(&self, s: f64) -> (f64, f64) {
        let (h, w, ea) = (self.horizontal, self.weight, self.ea);
        let lb = self.grounded;
        if s <= lb {
            return (s * (1.0 + h / ea), 0.0);
        }
        // The suspended part from its lower end: vertical tension va there, arc s' along it.
        let (x0, va, s1) = if lb > 0.0 { (lb * (1.0 + h / ea), 0.0, s - lb) } else { (0.0, self.vertical_anchor(), s) };
        let v = va + w * s1;
        let x = x0 + h / w * (asinh(v / h) - asinh(va / h)) + h * s1 / ea;
        let z = h / w * (sqrt(1.0 + (v / h) * (v / h)) - sqrt(1.0 + (va / h) * (va / h)))
            + (va * s1 + w * s1 * s1 / 2.0) / ea;
        (x, z)
    }

    /// The vertical tension at the anchor (negative when the line pulls the anchor down
    /// there is none: 0 with a grounded part).
    pub fn vertical_anchor(&self) -> f64 {
        if self.grounded > 0.0 {
            0.0
        } else {
            self.vertical_fairlead - self.weight * self.length
        }
    }

    /// The tension magnitude at the fairlead, N.
    pub fn fairlead_tension(&self) -> f64 {
        self.horizontal.hypot(self.vertical_fairlead)
    }

    /// The tension magnitude at the anchor, N.
    pub fn anchor_tension(&self) -> f64 {
        self.horizontal.hypot(self.vertical_anchor())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An inextensible line hanging between two points at equal height: the classical
    /// catenary y = a cosh(x/a), half-length L/2 = a sinh(X/(2a)), H = w a.
    #[test]
    fn symmetric_inextensible_catenary_matches_cosh() {
        let (span, length, w) = (80.0, 100.0, 50.0);
        let c = Catenary::solve(span, 0.0, length, w, 1e15, false).unwrap();
        let a = c.horizontal / w;
        assert!((a * libm::sinh(span / (2.0 * a)) - length / 2.0).abs() < 1e-8);
        assert!((c.vertical_fairlead - w * length / 2.0).abs() < 1e-6);
        let (x, z) = c.position(length / 2.0);
        assert!((x - span / 2.0).abs() < 1e-8, "{x}");
        let sag = a * (libm::cosh(span / (2.0 * a)) - 1.0);
        assert!((z + sag).abs() < 1e-8, "{z} {sag}");
        let (x, z) = c.position(length);
        assert!((x - span).abs() < 1e-8 && z.abs() < 1e-8);
    }

    #[test]
    fn grounded_line_reaches_the_fairlead_and_rests_on_the_bottom() {
        let (span, height, length, w, ea) = (190.0, 50.0, 200.0, 1000.0, 5e8);
        let c = Catenary::solve(span, height, length, w, ea, true).unwrap();
        assert!(c.grounded > 0.0 && c.grounded < length);
        assert!((c.vertical_fairlead - w * (length - c.grounded)).abs() < 1e-6 * c.vertical_fairlead);
        let (x, z) = c.position(length);
        assert!((x - span).abs() < 1e-7 && (z - height).abs() < 1e-7, "{x} {z}");
        assert_eq!(c.position(c.grounded / 2.0).1, 0.0);
        assert_eq!(c.anchor_tension(), c.horizontal);
    }
}
