//! Runs `examples/custom_object.rs` as a test: a user-written SimObject registered for XML and
//! used from the builder, verified against its own Jacobian and the small-angle solution.

#[path = "../examples/custom_object.rs"]
#[allow(dead_code)]
mod example;

#[test]
fn custom_pendulum_runs_from_xml_and_builder_with_a_verified_jacobian() {
    example::main().expect("the example runs");
}
