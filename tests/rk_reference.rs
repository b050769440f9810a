//! Methods DIRK, ARK and ERK through the input files (fixtures/rk/, fixtures/bdf/): fhsim's
//! defaults finish where ARKODE 6.4.1's fail, ARKODE 6.4.1's settings given as keys
//! reproduce its counts in the reference runs (fixtures/reference_runs/results.jsonl), and
//! every result is checked against the reference final states (fixtures/bdf/refs/).

mod common;

fn reference(name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(format!("{}/fixtures/bdf/refs/{name}.txt", env!("CARGO_MANIFEST_DIR")))
        .unwrap_or_else(|e| panic!("reference {name}: {e}"));
    text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')).map(|l| l.trim().parse().unwrap()).collect()
}

/// scd over the non-zero reference components.
fn scd(x: &[f64], r: &[f64]) -> f64 {
    -x.iter().zip(r).filter(|(_, r)| **r != 0.0).map(|(x, r)| (x - r).abs() / r.abs()).fold(0.0, f64::max).log10()
}

struct Run {
    stats: fhsim::integrate::IntegratorStats,
    table: Option<String>,
    scd: f64,
}

fn run(text: &str, reference_name: &str) -> Run {
    let cfg = common::parse(text);
    let t_end = cfg.timing.t_end;
    let (sim, out) = common::run_recorded(text, vec![t_end]);
    let x = &out.last().unwrap().1;
    Run {
        stats: sim.integrator.stats(),
        table: sim.info.butcher_table.clone(),
        scd: scd(x, &reference(reference_name)),
    }
}

fn within(what: &str, ours: u64, theirs: u64) {
    let d = (ours as f64 - theirs as f64) / theirs as f64;
    assert!(d.abs() <= 0.15, "{what}: {ours} vs ARKODE 6.4.1's {theirs} ({:+.1} %)", 100.0 * d);
}

#[test]
fn dirk_with_fhsim_defaults_finishes_robertson_and_van_der_pol() {
    let r = run(&common::fixture("rk/robertson_dirk.xml"), "robertson");
    assert_eq!(r.table.as_deref(), Some("ARKODE_ESDIRK436L2SA_6_3_4"));
    eprintln!("robertson DIRK: {} steps, {} attempts, scd {:.2}", r.stats.steps, r.stats.step_attempts, r.scd);
    assert!(r.scd >= 3.0, "scd {:.2}", r.scd);
    let r = run(&common::fixture("rk/vdp1000_dirk.xml"), "vdp1000");
    eprintln!("vdp1000 DIRK: {} steps, {} attempts, scd {:.2}", r.stats.steps, r.stats.step_attempts, r.scd);
    assert!(r.scd >= 4.4, "scd {:.2}", r.scd);
}

#[test]
fn arkode_641_defaults_as_keys_reproduce_the_reference_runs() {
    // ERK on the Arenstorf orbit with ARKODE 6.4.1's defaults: 1103 steps, 5784 f
    // evaluations, scd 4.51 (ERKStep, ZONNEVELD_5_3_4).
    let r = run(&common::fixture("rk/arenstorf_erk.xml"), "arenstorf");
    assert_eq!(r.table.as_deref(), Some("ARKODE_ZONNEVELD_5_3_4"));
    within("arenstorf steps", r.stats.steps, 1103);
    within("arenstorf nfe", r.stats.rhs_evals_explicit, 5784);
    assert!(r.scd >= 4.51 - 0.3, "scd {:.2}", r.scd);
    // DIRK with ark_robertson.c's tuned settings on Robertson at rtol 1e-6: 1514 steps,
    // 44414 f_I evaluations, scd 4.17 (ARKStep, SDIRK_5_3_4).
    let text = common::fixture("rk/robertson_dirk.xml")
        .replace(r#"<Integrator Method="DIRK">"#, r#"<Integrator Method="DIRK" Defaults="SUNDIALS-6.4.1">"#)
        .replace(
            r#"<SundialsExtra ARKodeSetMaxNumSteps="100000000"/>"#,
            r#"<SundialsExtra ARKodeSetMaxNumSteps="100000000" ARKodeSetInitStep="1e-10" ARKodeSetMaxErrTestFails="20"
               ARKodeSetMaxNonlinIters="8" ARKodeSetNonlinConvCoef="1e-7" ARKodeSetPredictorMethod="1"/>"#,
        );
    let r = run(&text, "robertson");
    assert_eq!(r.table.as_deref(), Some("ARKODE_SDIRK_5_3_4"));
    within("robertson steps", r.stats.steps, 1514);
    within("robertson nfi", r.stats.rhs_evals_implicit, 44414);
    assert!(r.scd >= 4.17 - 0.3, "scd {:.2}", r.scd);
}
