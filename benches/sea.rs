//! The cost of the sea: the WD0050 line (410 segments, `fixtures/sea/wd0050_regular.xml`)
//! in a 100-component JONSWAP sea against the same line in calm water, at the same
//! settings: 200 fixed steps of `BackwardEuler_i` (the same steps in both, so the ratio is
//! the waves' cost per step: the kinematics at every node in every right-hand side and
//! Jacobian), and one right-hand side and one Jacobian of the model at the initial state.
//! Target: the run in waves at most 2× the calm one.

mod common;

use common::{criterion_config, fixture};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use fhsim::config;
use fhsim::integrate::{JacobianStorage, OdeSystem};
use fhsim::observe::ObserverSet;
use fhsim::simulation::Simulation;

/// The WD0050 line, calm or in the 100-component sea, with `integrator`, over `seconds`.
fn model(sea: bool, integrator: &str, seconds: f64) -> String {
    let text = fixture("sea/wd0050_regular.xml");
    let waves =
        if sea { r#"<Waves Type="jonswap" Hs="4" Tp="10" Gamma="3.3" Components="100" Seed="1"/>"# } else { "" };
    let text = text.replace(r#"<Waves Type="regular" Height="6" Period="10" Direction="0"/>"#, waves);
    let start = text.find("<Integrator").unwrap();
    let end = text.find("</Integrator>").unwrap() + "</Integrator>".len();
    let text = format!("{}{integrator}{}", &text[..start], &text[end..]);
    let text = text.replace(r#"TEnd="60""#, &format!(r#"TEnd="{seconds}""#));
    let (a, b) = (text.find("<OBSERVERS>").unwrap(), text.find("</OBSERVERS>").unwrap() + "</OBSERVERS>".len());
    format!("{}{}", &text[..a], &text[b..])
}

const FIXED: &str = r#"<Integrator Method="BackwardEuler_i"><StepControl FixedStep="0.01"/></Integrator>"#;

fn sea(c: &mut Criterion) {
    for waves in [false, true] {
        let label = if waves { "100-component sea" } else { "calm" };
        let cfg = config::parse_str(&model(waves, FIXED, 2.0)).expect("parses");
        assert!(Simulation::new(&cfg).unwrap().model().n_states() == 6 * 409);
        c.bench_function(&format!("wd0050/200 BackwardEuler_i steps/{label}"), |b| {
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
    config = criterion_config(20, 300, 4);
    targets = sea
}
criterion_main!(benches);
