//! The cable's initial shape: the discrete line at rest.

use super::*;
use crate::objects::Inputs;

/// The mooring line of `fixtures/marine/mooring_line_1000.xml` with `segments` segments.
fn mooring_line(segments: usize) -> Cable {
    let env = Environment::default().depth(50.0);
    Cable::new("L", segments)
        .environment(&env)
        .length(200.0)
        .diameter(0.1)
        .mass_per_length(150.0)
        .ea(5e8)
        .damping_ratio(0.8)
        .drag(2.0, 0.4)
        .added_mass(1.0, 0.0)
        .initial_ends([-180.0, 0.0, 50.0], [0.0, 0.0, 1.0])
}

/// The largest node acceleration of the default initial state, m/s².
fn largest_acceleration(c: &Cable) -> f64 {
    let mut x = vec![0.0; c.n_states()];
    c.default_initial_state(0, &mut x);
    let u = [-180.0, 0.0, 50.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut dx = vec![0.0; x.len()];
    c.ode(&Eval { t: 0.0, x: &x, u: Inputs::new(&u, &[0, 3, 6, 9, 12]) }, &mut dx);
    dx.chunks(NODE).map(|d| v3::norm([d[3], d[4], d[5]])).fold(0.0, f64::max)
}

#[test]
fn the_initial_shape_is_the_discrete_line_at_rest() {
    for segments in [10, 100, 1000] {
        let a = largest_acceleration(&mooring_line(segments));
        assert!(a < 1e-4, "{segments} segments: |dv/dt| up to {a} m/s² at the start");
    }
}
