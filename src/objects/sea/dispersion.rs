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

/// The wave number of a component of absolute frequency `omega` (as a fixed probe sees it)
/// on a current of speed `u` along its direction (negative: against it), from the
/// dispersion relation with current (ω − k U)² = g k tanh(k d) (DNV-RP-C205 §3.2.3), on the
/// branch where the intrinsic frequency σ = ω − k U is positive and that meets the
/// current-free root at U = 0. None when the waves are blocked (an opposing current faster
/// than the waves can travel against: no such root).
pub fn wave_number_with_current(omega: f64, g: f64, depth: Option<f64>, u: f64) -> Option<f64> {
    if u == 0.0 || omega == 0.0 {
        return Some(wave_number(omega, g, depth));
    }
    // h(k) = √(g k tanh k d) + k U − ω: its root is the wave number. √(g k tanh k d) is
    // increasing and concave in k, so h is increasing for U > 0 (one root, below ω/U) and
    // rises to a maximum and falls for U < 0 (the root on the rising side, when the maximum
    // is positive).
    let intrinsic = |k: f64| (g * k * depth.map_or(1.0, |d| crate::math::tanh(k * d))).sqrt();
    let h = |k: f64| intrinsic(k) + k * u - omega;
    let bisect = |mut lo: f64, mut hi: f64, f: &dyn Fn(f64) -> f64| {
        // f(lo) < 0 < f(hi); to the last bit of k.
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if f(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let k_free = wave_number(omega, g, depth);
    let hi = if u > 0.0 {
        omega / u
    } else {
        // The maximum of h: where h' = σ'(k) + U changes sign (σ' is decreasing).
        let dh = |k: f64| {
            let e = 1e-7 * k;
            (h(k + e) - h(k - e)) / (2.0 * e)
        };
        let mut top = k_free;
        while dh(top) > 0.0 {
            top *= 2.0;
            if top > 1e12 * k_free {
                return None;
            }
        }
        let peak = bisect(k_free.min(top) * 1e-6, top, &|k| -dh(k));
        if h(peak) <= 0.0 {
            return None;
        }
        peak
    };
    Some(bisect(0.0, hi, &h))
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

    /// The relation with current holds to rounding on both sides of U = 0, meets the
    /// current-free root as U → 0, shortens the waves against the current and lengthens them
    /// with it, and blocks deep-water waves exactly where the closed form does (an
    /// opposing current of g/(4ω)).
    #[test]
    fn the_relation_with_current() {
        let g = 9.80665;
        for depth in [None, Some(30.0), Some(8.0)] {
            for omega in [0.3, 0.628, 1.2] {
                let k0 = wave_number(omega, g, depth);
                assert_eq!(wave_number_with_current(omega, g, depth, 0.0), Some(k0));
                for u in [-0.5, -0.1, 0.1, 1.0, 2.0] {
                    let k = wave_number_with_current(omega, g, depth, u).unwrap();
                    let tanh = depth.map_or(1.0, |d| (k * d).tanh());
                    let (lhs, rhs) = ((omega - k * u).powi(2), g * k * tanh);
                    assert!((lhs / rhs - 1.0).abs() < 1e-13, "ω {omega} U {u}: {lhs} against {rhs}");
                    assert!(omega - k * u > 0.0);
                    assert!(if u > 0.0 { k < k0 } else { k > k0 }, "ω {omega} U {u}: {k} against {k0}");
                }
                let near = wave_number_with_current(omega, g, depth, 1e-9).unwrap();
                assert!((near / k0 - 1.0).abs() < 1e-7);
            }
        }
        let omega = 1.0;
        let blocking = g / (4.0 * omega);
        assert!(wave_number_with_current(omega, g, None, -blocking * 0.999).is_some());
        assert!(wave_number_with_current(omega, g, None, -blocking * 1.001).is_none());
    }
}
