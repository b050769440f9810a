//! The linear dispersion relation ω² = g k tanh(k d) (DNV-RP-C205 §3.2.2.4), solved for the
//! wave number k by Newton's method from Fenton & McKee's explicit approximation (1990,
//! "On calculating the lengths of water waves", Coastal Engineering 14), which is within
//! 1.5 % everywhere; three or four iterations reach the 1e-14 relative tolerance.

/// The relative change of k at which Newton's method stops.
const TOLERANCE: f64 = 1e-14;

/// The wave number k (rad/m) of angular frequency `omega` (rad/s) in water of `depth` (m;
/// None: deep water, k = ω²/g) under gravity `g`.
pub fn wave_number(omega: f64, g: f64, depth: Option<f64>) -> f64 {
    let deep = omega * omega / g;
    let Some(d) = depth else { return deep };
    if omega == 0.0 {
        return 0.0;
    }
    let kd0 = deep * d;
    if kd0 > 40.0 {
        // tanh(k d) = 1 to the last bit: the deep-water value is exact.
        return deep;
    }
    // Fenton & McKee (1990), eq. 8: k d ≈ k₀d / tanh((k₀d)^{3/4})^{2/3}.
    let mut k = kd0 / crate::math::pow(crate::math::tanh(crate::math::pow(kd0, 0.75)), 2.0 / 3.0) / d;
    for _ in 0..50 {
        let t = crate::math::tanh(k * d);
        let f = g * k * t - omega * omega;
        let df = g * (t + k * d * (1.0 - t * t));
        let step = f / df;
        k -= step;
        if step.abs() <= TOLERANCE * k {
            break;
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    /// k from bisection on the relation itself, to the last bit: an independent reference.
    fn bisection(omega: f64, g: f64, d: f64) -> f64 {
        let (mut lo, mut hi) = (0.0f64, omega * omega / g * 1e3 + 10.0 / d);
        for _ in 0..400 {
            let mid = 0.5 * (lo + hi);
            if g * mid * (mid * d).tanh() < omega * omega {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn both_limits_and_intermediate_depths() {
        let g = 9.80665;
        // Deep water: k = ω²/g exactly without a seabed, and to 1e-14 when d ≫ the wavelength.
        for omega in [0.2, 0.628, 1.5, 4.0] {
            assert_eq!(wave_number(omega, g, None), omega * omega / g);
            let k = wave_number(omega, g, Some(5000.0));
            assert!((k / (omega * omega / g) - 1.0).abs() < 1e-14, "{omega}: {k}");
        }
        // Shallow water: k → ω/√(g d) as k d → 0 (to the first correction, (k d)²/6).
        for d in [0.5, 2.0, 10.0] {
            let omega = 0.01;
            let k = wave_number(omega, g, Some(d));
            let shallow = omega / (g * d).sqrt();
            assert!((k / shallow - 1.0).abs() < (shallow * d).powi(2), "{d}: {k} against {shallow}");
        }
        // Everything in between, against bisection: 1e-14 relative.
        for d in [1.0, 12.0, 50.0, 200.0] {
            for omega in [0.05, 0.3, 0.628, 1.0, 2.5] {
                let (k, exact) = (wave_number(omega, g, Some(d)), bisection(omega, g, d));
                assert!((k / exact - 1.0).abs() < 1e-14, "d {d}, ω {omega}: {k} against {exact}");
            }
        }
    }
}
