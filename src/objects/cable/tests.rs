//! The cable against central differences, slack segments, Morison drag, parameter errors
//! and line failure.

use super::*;
use crate::objects::testing::{check_derivatives, object_config, TestRng};
use crate::objects::Inputs;

fn cable(params: &[(&str, &str)], env: &Environment) -> Cable {
    Cable::from_config(&object_config(Cable::TYPE_NAME, "C", params), env).unwrap()
}

const LINE: [(&str, &str); 10] = [
    ("Segments", "6"),
    ("Length", "30"),
    ("Diameter", "0.1"),
    ("MassPerLength", "150"),
    ("EA", "5e6"),
    ("DampingRatio", "0.5"),
    ("Cdn", "1.2"),
    ("Cdt", "0.3"),
    ("Can", "1.0"),
    ("Cat", "0.2"),
];

/// Nodes moved about the initial shape, stretched on average, with random velocities.
fn random_state(c: &Cable, rng: &mut TestRng) -> Vec<f64> {
    let mut x = vec![0.0; c.n_states()];
    c.default_initial_state(0, &mut x);
    for node in x.chunks_exact_mut(NODE) {
        for (k, v) in node.iter_mut().enumerate() {
            *v += if k < 3 { rng.uniform(-0.5, 0.5) } else { rng.uniform(-1.0, 1.0) };
        }
    }
    x
}

#[test]
fn a_parted_end_moves_freely_and_pulls_nothing() {
    let env = Environment::default().depth(20.0).current_profile(vec![(0.0, [0.5, 0.2, 0.0]), (40.0, [0.1; 3])]);
    let mut params = LINE.to_vec();
    params.extend([("InitialA", "0,0,20.3"), ("InitialB", "27,0,2")]);
    let whole = cable(&params, &env);
    params.push(("BreakingLoad", "1e5"));
    let mut c = cable(&params, &env);
    assert_eq!(c.releasable_ends(), ["A", "B"]);
    assert_eq!(c.n_states(), whole.n_states() + 2 * NODE);
    let loads: Vec<f64> = c.breaking_loads().iter().map(|b| b.load).collect();
    assert_eq!(loads, [1e5, 1e5]);
    let mut rng = TestRng::new(9);
    let u = [0.0, 0.0, 20.2, 27.0, 0.5, 2.0, 0.0, 0.0, 0.0, 0.3, -0.2, 0.1];
    let offsets = [0, 3, 6, 9, 12];
    let n = whole.n_states();
    let rates = |c: &Cable, x: &[f64], u: &[f64]| {
        let mut dx = vec![f64::NAN; c.n_states()];
        c.ode(&Eval { t: 0.0, x, u: Inputs::new(u, &offsets) }, &mut dx);
        dx
    };
    let mut x = random_state(&whole, &mut rng);
    x.extend(rng.vec(2 * NODE, -1.0, 1.0));
    // Intact: the ends' nodes are dormant and the line is the one without them.
    let dx = rates(&c, &x, &u);
    assert_eq!(dx[..n], rates(&whole, &x[..n], &u)[..]);
    assert!(dx[n..].iter().all(|&v| v == 0.0));
    // The pattern holds the parted ends' entries too (it is fixed at assembly).
    check_derivatives(&c, 0.0, &x, &u).assert_ok(1e-5);
    // B parts: its node starts at the end's position and velocity, so nothing jumps.
    let before = x.clone();
    assert!(c.release("B", &Eval { t: 0.0, x: &before, u: Inputs::new(&u, &offsets) }, &mut x));
    assert_eq!(x[n + NODE..], [27.0, 0.5, 2.0, 0.3, -0.2, 0.1]);
    assert!(!c.release("B", &Eval { t: 0.0, x: &before, u: Inputs::new(&u, &offsets) }, &mut x));
    let dx = rates(&c, &x, &u);
    assert_eq!(dx[..n], rates(&whole, &x[..n], &u)[..]);
    assert!(dx[n..n + NODE].iter().all(|&v| v == 0.0), "A is intact");
    assert_eq!(dx[n + NODE..n + NODE + 3], x[n + NODE + 3..]);
    assert!(dx[n + NODE + 3..].iter().any(|&v| v != 0.0), "B's node accelerates");
    // The B input no longer matters, and B feels no force; the derivatives stay exact.
    let mut moved = u;
    moved[3..6].copy_from_slice(&[40.0, 9.0, 1.0]);
    assert_eq!(rates(&c, &x, &u), rates(&c, &x, &moved));
    let mut force = [1.0; 3];
    c.output(1, &Eval { t: 0.0, x: &x, u: Inputs::new(&moved, &offsets) }, &mut force);
    assert_eq!(force, [0.0; 3]);
    for _ in 0..3 {
        let mut y = random_state(&whole, &mut rng);
        y.extend(rng.vec(NODE, -1.0, 1.0));
        y.extend(x[n + NODE..].iter().map(|v| v + rng.uniform(-0.3, 0.3)));
        check_derivatives(&c, 0.0, &y, &u).assert_ok(1e-5);
    }
}

#[test]
fn derivatives_match_differences_open_and_closed() {
    let env = Environment::default().depth(20.0).current_profile(vec![(0.0, [0.5, 0.2, 0.0]), (40.0, [0.1, 0.0, 0.0])]);
    let mut rng = TestRng::new(5);
    let mut params = LINE.to_vec();
    params.extend([("InitialA", "0,0,20.3"), ("InitialB", "27,0,2"), ("FrictionCoefficient", "0.5")]);
    let open = cable(&params, &env);
    for _ in 0..4 {
        let x = random_state(&open, &mut rng);
        let u = [0.0, 0.0, 20.2, 27.0, 0.5, 2.0, 0.0, 0.0, 0.0, 0.3, -0.2, 0.1];
        check_derivatives(&open, 0.0, &x, &u).assert_exact(1e-5);
    }
    let mut ring = LINE.to_vec();
    ring.extend([("Closed", "true"), ("Center", "0,0,5")]);
    let ring = cable(&ring, &env);
    for _ in 0..3 {
        check_derivatives(&ring, 0.0, &random_state(&ring, &mut rng), &[]).assert_exact(1e-5);
    }
}

#[test]
fn a_slack_segment_carries_nothing() {
    // Two segments of 1 m without damping, the ends 1.2 m apart and the node between
    // them: with the node at 0.5 m the first segment is slack and pulls nothing.
    let c =
        Cable::new("C", 2).length(2.0).ea(1e3).mass_per_length(2.0).environment(&Environment::default().gravity(0.0));
    let x = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
    let u = [0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let e = Eval { t: 0.0, x: &x, u: crate::objects::Inputs::new(&u, &[0, 3, 6, 9, 12]) };
    let mut dx = [0.0; 6];
    c.ode(&e, &mut dx);
    // Only the second segment (1.5 m, stretched 0.5 m) acts: 500 N on a node of 2 kg
    // (half of each segment's mass).
    assert!((dx[3] - 500.0 / 2.0).abs() < 1e-9, "{dx:?}");
    let mut fa = [0.0; 3];
    c.output(0, &e, &mut fa);
    assert_eq!(fa, [0.0; 3]);
}

/// A straight unstretched line towed at speed V through still water, broadside and then
/// along its axis: every free node feels the Morison drag of its length l,
/// ½ρ Cdn d l V² normal and ½ρ Cdt π d l V² tangential, against its mass with the
/// added mass of that direction.
#[test]
fn a_towed_line_feels_the_morison_drag() {
    let env = Environment::default().gravity(0.0);
    let c = cable(&LINE, &env);
    let (rho, d, l, w, v) = (env.water_density, 0.1, 5.0, 150.0, 1.5);
    let area = PI * d * d / 4.0;
    for (direction, drag, added) in [
        (1, 0.5 * rho * 1.2 * d * l * v * v, rho * area * l * 1.0),
        (0, 0.5 * rho * 0.3 * PI * d * l * v * v, rho * area * l * 0.2),
    ] {
        let mut x = vec![0.0; c.n_states()];
        c.default_initial_state(0, &mut x);
        // 10 m under the surface (z down), every segment wet.
        let mut u = vec![0.0, 0.0, 10.0, 30.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for node in x.chunks_mut(NODE) {
            node[2] += 10.0;
            node[3 + direction] = v;
        }
        u[6 + direction] = v;
        u[9 + direction] = v;
        let e = Eval { t: 0.0, x: &x, u: crate::objects::Inputs::new(&u, &[0, 3, 6, 9, 12]) };
        let mut dx = vec![0.0; x.len()];
        c.ode(&e, &mut dx);
        for node in dx.chunks(NODE) {
            let want = -drag / (w * l + added);
            assert!((node[3 + direction] - want).abs() < 1e-12 * want.abs(), "{node:?}, want {want}");
        }
    }
}

#[test]
fn parameter_errors() {
    let env = Environment::default();
    let errs = |p: &[(&str, &str)]| {
        let e = Cable::from_config(&object_config(Cable::TYPE_NAME, "C", p), &env).unwrap_err();
        e.iter().map(|e| e.message.clone()).collect::<Vec<_>>().join("\n")
    };
    let mut p = LINE.to_vec();
    p[2] = ("Diameter", "0");
    assert!(errs(&p).contains("'Diameter' must be > 0"));
    let mut p = LINE.to_vec();
    p.push(("BA", "3"));
    assert!(errs(&p).contains("either 'BA' or 'DampingRatio'"));
    let mut p = LINE.to_vec();
    p[0] = ("Segments", "2");
    p.push(("Closed", "true"));
    assert!(errs(&p).contains("closed cable needs 'Segments' ≥ 3"));
    let mut p = LINE.to_vec();
    p.push(("Stiffness", "3"));
    assert!(errs(&p).contains("unknown parameter 'Stiffness'"));
}
