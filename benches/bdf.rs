//! Method="BDF" on the reference problems of the CVODE 6.4.1 reference runs (fixtures/bdf/), integration only: the
//! simulation is built outside the timed part, so the times compare with CVODE's solve
//! times from the CVODE 6.4.1 reference runs' harness (`fixtures/reference_runs/README.md`; `cvode_anchor --problem … --reps 5`, run back to back).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use fhsim::config;
use fhsim::integrate::engine;
use fhsim::observe::ObserverSet;
use fhsim::simulation::Simulation;
use std::time::Duration;

fn fixture(name: &str) -> String {
    std::fs::read_to_string(format!("{}/fixtures/bdf/{name}.xml", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn bench_problem(c: &mut Criterion, name: &str, text: &str) {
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

fn reference_problems(c: &mut Criterion) {
    for name in ["robertson", "robertson_classic", "vdp1000", "brusselator1d", "chain200"] {
        bench_problem(c, &format!("bdf/{name}"), &fixture(name));
    }
    let spgmr = |name: &str, prec: &str| {
        fixture(name)
            .replace(r#"<Jacobian Type="band"/>"#, r#"<Jacobian Type="none"/>"#)
            .replace(r#"Type="BAND""#, &format!(r#"Type="SPGMR" Preconditioner="{prec}""#))
    };
    for prec in ["none", "jacobi", "block_tridiagonal"] {
        bench_problem(c, &format!("bdf/chain200_spgmr_{prec}"), &spgmr("chain200", prec));
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .without_plots()
}

criterion_group! { name = benches; config = config(); targets = reference_problems }
criterion_main!(benches);
