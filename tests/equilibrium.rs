//! A chain of 10 masses hanging from a fixed point settles (long run, damping) onto the
//! hand-computed static equilibrium: spring j carries the weight of the masses below it.

mod common;

use approx::assert_abs_diff_eq;

#[test]
fn hanging_chain_reaches_static_equilibrium() {
    let (n, m, g, k, rest) = (10usize, 1.0, fhsim::objects::environment::STANDARD_GRAVITY, 100.0, 1.0);
    let text = common::fixture("hanging_chain.xml");
    let (_sim, out) = common::run_recorded(&text, vec![300.0]);
    let (t, x) = out.last().unwrap();
    assert_eq!(*t, 300.0);
    let mut z = 0.0;
    for i in 1..=n {
        // Spring i (above mass i) carries masses i..=n: extension (n − i + 1)·m·g / k.
        z += rest + (n - i + 1) as f64 * m * g / k;
        let p = &x[6 * (i - 1)..6 * (i - 1) + 3];
        let v = &x[6 * (i - 1) + 3..6 * i];
        // North-East-Down: the chain hangs straight down along +z.
        assert_abs_diff_eq!(p[0], 0.0, epsilon = 1e-6);
        assert_abs_diff_eq!(p[1], 0.0, epsilon = 1e-6);
        assert_abs_diff_eq!(p[2], z, epsilon = 1e-6);
        for w in v {
            assert_abs_diff_eq!(*w, 0.0, epsilon = 1e-6);
        }
    }
}
