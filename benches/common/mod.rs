//! What the method benches share: fixtures from the crate and one timed run of a whole
//! input (the simulation built outside the timed part, no observers).
#![allow(dead_code)]

use criterion::{BatchSize, Criterion};
use fhsim::config;
use fhsim::integrate::engine;
use fhsim::observe::ObserverSet;
use fhsim::simulation::Simulation;

pub fn fixture(name: &str) -> String {
    std::fs::read_to_string(format!("{}/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

pub fn bench_problem(c: &mut Criterion, name: &str, text: &str) {
    let cfg = config::parse_str(text).expect("fixture parses");
    c.bench_function(name, |b| {
        b.iter_batched(
            || Simulation::new(&cfg).expect("fixture builds"),
            |mut sim| {
                let x0 = sim.model.initial_state().to_vec();
                let (t0, t1) = (sim.t0, sim.t_end);
                let mut none = ObserverSet::new();
                engine::run(&mut sim.model, sim.integrator.as_mut(), t0, &x0, t1, &mut none, &mut |_| {}).unwrap()
            },
            BatchSize::PerIteration,
        )
    });
}
