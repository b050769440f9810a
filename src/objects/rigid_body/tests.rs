//! The rigid body against central differences, equilibria and closed forms.

use super::*;
use crate::objects::testing::{check_derivatives, object_config, TestRng};
use crate::objects::Inputs;

fn body(params: &[(&str, &str)]) -> RigidBody {
    RigidBody::from_config(&object_config(RigidBody::TYPE_NAME, "B", params), &Environment::default()).unwrap()
}

fn full_body() -> RigidBody {
    body(&[
        ("Mass", "1200"),
        ("Inertia", "900, 1100, 700, 30, -20, 15"),
        ("CoG", "0.1, -0.2, 0.3"),
        ("Volume", "2.5"),
        ("CoB", "0, 0.1, -0.4"),
        ("Height", "2"),
        ("AddedMass", "300, 300, 500, 50, 50, 20"),
        ("LinearDamping", "10, 20, 30, 40, 50, 60"),
        ("QuadraticDamping", "1, 2, 3, 4, 5, 6"),
        ("AttachmentPoints", "1, 0, 0.5; -0.5, 0.8, 0.2"),
        ("QuatCorrection", "2"),
    ])
}

fn random_state(rng: &mut TestRng) -> Vec<f64> {
    let mut x = rng.vec(BODY_STATES, -1.0, 1.0);
    // Half submerged on average, a quaternion of norm near 1.
    x[POS + 2] = rng.uniform(-0.8, 0.8);
    let n = (x[QUAT..LIN].iter().map(|v| v * v).sum::<f64>()).sqrt();
    for q in &mut x[QUAT..LIN] {
        *q *= rng.uniform(0.95, 1.05) / n;
    }
    x
}

#[test]
fn derivatives_match_differences_with_exact_patterns() {
    let b = full_body();
    let mut rng = TestRng::new(11);
    for _ in 0..5 {
        let x = random_state(&mut rng);
        let u = rng.vec(3 * (2 + b.n_points()), -500.0, 500.0);
        check_derivatives(&b, 0.0, &x, &u).assert_exact(1e-6);
    }
}

#[test]
fn damping_in_a_sheared_current_matches_differences_and_drifts_with_it() {
    let env = Environment::default().current_profile(vec![(-1.0, [0.8, 0.1, 0.0]), (1.0, [0.2, -0.3, 0.05])]);
    let b = full_body().environment(&env).damping_in_current(true).morison(1.2, 0.5, 3.0);
    let mut rng = TestRng::new(12);
    for _ in 0..5 {
        let x = random_state(&mut rng);
        let u = rng.vec(3 * (2 + b.n_points()), -500.0, 500.0);
        check_derivatives(&b, 0.0, &x, &u).assert_exact(1e-6);
    }
    // A body moving with the current, upright, feels no damping: the same rates as a body
    // at rest in still water (only its position moves).
    let still = RigidBody::new("B").mass(10.0).inertia([1.0; 3]).damping([5.0; 6], [3.0; 6]);
    let drifting = still.clone().environment(&env).damping_in_current(true);
    let z = 0.5;
    let (u0, _) = env.current_at(z);
    let mut x = [0.0; BODY_STATES];
    (x[POS + 2], x[QUAT]) = (z, 1.0);
    x[LIN..LIN + 3].copy_from_slice(&u0);
    let loads = [0.0; 6];
    let (mut moving, mut at_rest) = ([0.0; BODY_STATES], [0.0; BODY_STATES]);
    drifting.ode(&Eval { t: 0.0, x: &x, u: Inputs::new(&loads, &[0, 3, 6]) }, &mut moving);
    x[LIN..LIN + 3].fill(0.0);
    still.ode(&Eval { t: 0.0, x: &x, u: Inputs::new(&loads, &[0, 3, 6]) }, &mut at_rest);
    assert_eq!(moving[LIN..], at_rest[LIN..], "no damping at the current's velocity");
}

#[test]
fn at_rest_in_equilibrium_the_rates_vanish() {
    // Neutrally buoyant, CoB above CoG, upright: no force, no moment.
    let env = Environment::default();
    let m = env.water_density * 2.0;
    let b = RigidBody::new("B").mass(m).inertia([1.0, 2.0, 3.0]).buoyancy(2.0, [0.0, 0.0, -0.5], None);
    let x = [0.0, 0.0, 10.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let u = [0.0; 6];
    let mut dx = [1.0; BODY_STATES];
    b.ode(&Eval { t: 0.0, x: &x, u: Inputs::new(&u, &[0, 3, 6]) }, &mut dx);
    assert!(dx.iter().all(|v| v.abs() < 1e-12), "{dx:?}");
}

#[test]
fn point_outputs_follow_the_rotation() {
    let b = RigidBody::new("B").attachment_points(vec![[1.0, 0.0, 0.0]]);
    // 90° about z: body x → world y; ω = (0, 0, 2): the point moves along −x at 2 m/s.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let x = [1.0, 2.0, 3.0, h, 0.0, 0.0, h, 0.5, 0.0, 0.0, 0.0, 0.0, 2.0];
    let u = [0.0; 9];
    let e = Eval { t: 0.0, x: &x, u: Inputs::new(&u, &[0, 3, 6, 9]) };
    let (mut pos, mut vel) = ([0.0; 3], [0.0; 3]);
    b.output(4, &e, &mut pos);
    b.output(5, &e, &mut vel);
    for (got, want) in pos.iter().zip([1.0, 3.0, 3.0]) {
        assert!((got - want).abs() < 1e-15, "{pos:?}");
    }
    for (got, want) in vel.iter().zip([-2.0, 0.5, 0.0]) {
        assert!((got - want).abs() < 1e-15, "{vel:?}");
    }
}

#[test]
fn bad_parameters_are_reported() {
    let errs = |p: &[(&str, &str)]| {
        RigidBody::from_config(&object_config(RigidBody::TYPE_NAME, "B", p), &Environment::default()).unwrap_err()
    };
    let msg = |p: &[(&str, &str)]| errs(p).iter().map(|e| e.message.clone()).collect::<Vec<_>>().join("\n");
    assert!(msg(&[("Mass", "-1"), ("Inertia", "1,1,1")]).contains("'Mass' must be > 0"));
    assert!(msg(&[("Mass", "1"), ("Inertia", "1,1")]).contains("'1,1' is not a list of 3 or 6 numbers"));
    assert!(msg(&[("Mass", "1"), ("Inertia", "1,1,1,5,0,0")]).contains("not positive definite"));
    assert!(msg(&[("Mass", "1")]).contains("missing required parameter 'Inertia'"));
    assert!(msg(&[("Mass", "1"), ("Inertia", "1,1,1"), ("AttachmentPoints", "1,2")]).contains("'1,2' is not a point"));
    assert!(msg(&[("Mass", "1"), ("Inertia", "1,1,1"), ("Volum", "1")]).contains("did you mean 'Volume'?"));
    assert!(msg(&[("Mass", "1"), ("Inertia", "1,1,1"), ("Cd", "1")]).contains("act on a body with a 'Volume'"));
}
