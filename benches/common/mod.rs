//! What the method benches share: fixtures from the crate and one timed run of a whole
//! input (the simulation built outside the timed part, no observers).
#![allow(dead_code)]

use criterion::{BatchSize, Criterion};
use fhsim::config;
use fhsim::observe::ObserverSet;
use fhsim::simulation::Simulation;
use std::time::Duration;

pub fn fixture(name: &str) -> String {
    std::fs::read_to_string(format!("{}/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

pub fn bench_problem(c: &mut Criterion, name: &str, text: &str) {
    let cfg = config::parse_str(text).expect("fixture parses");
    c.bench_function(name, |b| {
        b.iter_batched(
            || Simulation::new(&cfg).expect("fixture builds"),
            |mut sim| {
                sim.set_output_times(Vec::new());
                sim.run(&mut ObserverSet::new()).unwrap()
            },
            BatchSize::PerIteration,
        )
    });
}

/// The benches' criterion settings: `samples` samples after `warm_up_ms` of warm-up, measured
/// for `measure_s` seconds, no plots.
pub fn criterion_config(samples: usize, warm_up_ms: u64, measure_s: u64) -> Criterion {
    Criterion::default()
        .sample_size(samples)
        .warm_up_time(Duration::from_millis(warm_up_ms))
        .measurement_time(Duration::from_secs(measure_s))
        .without_plots()
}
