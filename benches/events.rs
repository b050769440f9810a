//! The cost of watching events that never fire: the moored buoy and Robertson, each run
//! back to back without events and with three event functions that have no root (the sign
//! checks after every step are all they cost). Target: at most 5 % more time.
//!
//! On the moored buoy the cost is within the noise. Robertson is the worst case (3 states,
//! about 0.6 µs a step): there the checks cost about 8 % more instructions (callgrind), and
//! CVODE 6.4.1 itself pays 5–6 % for the same three functions on the same run
//! (`fixtures/reference_runs/harness/cvode_root_cost.c`, whose step takes twice as long).

mod common;

use common::{criterion_config, fixture};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use fhsim::config;
use fhsim::integrate::roots::Direction;
use fhsim::observe::ObserverSet;
use fhsim::simulation::{Event, Simulation};

fn run(c: &mut Criterion, name: &str, text: &str) {
    let cfg = config::parse_str(text).expect("fixture parses");
    for watched in [false, true] {
        let label = format!("{name}/{}", if watched { "3 events without a root" } else { "no events" });
        c.bench_function(&label, |b| {
            b.iter_batched(
                || {
                    let mut sim = Simulation::new(&cfg).expect("fixture builds");
                    sim.set_output_times(Vec::new());
                    if watched {
                        for (k, bound) in [1e30, 2e30, 3e30].into_iter().enumerate() {
                            let event = Event::new(format!("never{k}"), Direction::Either, move |_, s| {
                                bound - s.values()[0].abs()
                            });
                            sim.add_event(event.log()).expect("before the run");
                        }
                    }
                    sim
                },
                |mut sim| sim.run(&mut ObserverSet::new()).unwrap(),
                BatchSize::PerIteration,
            )
        });
    }
}

fn events(c: &mut Criterion) {
    run(c, "moored_buoy", &fixture("marine/moored_buoy.xml"));
    run(c, "robertson", &fixture("bdf/robertson_classic.xml"));
}

criterion_group! {
    name = benches;
    config = criterion_config(20, 300, 3);
    targets = events
}
criterion_main!(benches);
