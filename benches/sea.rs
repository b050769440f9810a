//! The cost of the sea: the WD0050 line (410 segments, its fairlead in surge,
//! `fixtures/marine/wd0050_surge.xml`) in a 100-component JONSWAP sea against the same line
//! in calm water, at the same settings: the fixture's BDF (RelTol 1e-4, AbsTol 1e-5, fhsim's
//! defaults) over 10 s from t = 20 s, and one right-hand side and one Jacobian of the model
//! at the initial state. Target: the run in waves at most 2× the calm one.
//!
//! Measured (2 cores, AMD EPYC): the right-hand side costs 66 µs calm and 0.80 ms in the
//! sea, 20 ns per node and component (the phase's sine and cosine, the profile's `exp` and
//! a division, in loops of branch-free kernels the compiler runs two components at a time:
//! `src/objects/sea/kernels.rs`; libm's functions took 1.30 ms), and the run 4.5× the calm
//! one (6.24 s against 1.38 s): the waves' kinematics dominate, as they do MoorDyn's (its
//! run in the 30-component JONSWAP sea costs about 8× its run in a regular wave).

mod common;

use common::{criterion_config, fixture};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use fhsim::config;
use fhsim::integrate::{JacobianStorage, OdeSystem};
use fhsim::observe::ObserverSet;
use fhsim::simulation::Simulation;

/// The WD0050 line, calm or in the 100-component sea, with `integrator`, over `seconds`.
fn model(sea: bool, integrator: &str, seconds: f64) -> String {
    let text = fixture("marine/wd0050_surge.xml");
    let waves =
        r#"SeabedDamping="1e4"><Waves Type="jonswap" Hs="4" Tp="10" Gamma="3.3" Components="100" Seed="1"/></Lib>"#;
    let text = if sea { text.replace(r#"SeabedDamping="1e4"/>"#, waves) } else { text };
    assert_eq!(text.contains("<Waves"), sea);
    let start = text.find("<Integrator").unwrap();
    let end = text.find("</Integrator>").unwrap() + "</Integrator>".len();
    let text = format!("{}{integrator}{}", &text[..start], &text[end..]);
    let text = text.replace(r#"TStart="0" TEnd="100""#, &format!(r#"TStart="20" TEnd="{}""#, 20.0 + seconds));
    let (a, b) = (text.find("<OBSERVERS>").unwrap(), text.find("</OBSERVERS>").unwrap() + "</OBSERVERS>".len());
    format!("{}{}", &text[..a], &text[b..])
}

const BDF: &str = r#"<Integrator Method="BDF"><Tolerances RelTol="1e-4" AbsTol="1e-5"/></Integrator>"#;

fn sea(c: &mut Criterion) {
    for waves in [false, true] {
        let label = if waves { "100-component sea" } else { "calm" };
        let cfg = config::parse_str(&model(waves, BDF, 10.0)).expect("parses");
        let mut once = Simulation::new(&cfg).unwrap();
        assert_eq!(once.model().n_states(), 6 * 409);
        let out = once.run(&mut ObserverSet::new()).unwrap();
        eprintln!("{label}: t {} steps {} rhs {}", out.t_final, out.stats.steps, out.stats.rhs_evals);
        c.bench_function(&format!("wd0050/10 s of surge/{label}"), |b| {
            b.iter_batched(
                || {
                    let mut sim = Simulation::new(&cfg).expect("builds");
                    sim.set_output_times(Vec::new());
                    sim
                },
                |mut sim| sim.run(&mut ObserverSet::new()).unwrap(),
                BatchSize::PerIteration,
            )
        });
        let mut sim = Simulation::new(&cfg).expect("builds");
        let x0 = sim.model().initial_state().to_vec();
        let model = sim.model_mut();
        let mut f = vec![0.0; x0.len()];
        c.bench_function(&format!("wd0050/rhs/{label}"), |b| b.iter(|| model.rhs(1.0, &x0, &mut f).unwrap()));
        let mut jac = JacobianStorage::new(model.structure(), false);
        c.bench_function(&format!("wd0050/jacobian/{label}"), |b| {
            b.iter(|| model.jacobian(1.0, &x0, &mut jac).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = criterion_config(10, 300, 20);
    targets = sea
}
criterion_main!(benches);
