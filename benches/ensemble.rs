//! `fhsim ensemble` on 16 cases of the moored buoy (`fixtures/marine/moored_buoy.xml`, its
//! mass from 50 to 65 t), the whole command timed with `--jobs 1` and `--jobs 2`, back to
//! back. Target on the 2-core machine: `--jobs 2` at least 1.8× faster.
//!
//! Then the cost of one case outside its integration, for three models (a moored buoy, a
//! line in a JONSWAP sea, Robertson's `Equations` compiled to native code): the model file
//! read with a case's value (`read`), the simulation built from it alone (`build, cold`) and
//! with the line shapes an earlier case left in the plan's cache (`build, shared`, what
//! every case after the first costs in `fhsim ensemble`), against the run (`integrate`).

mod common;

use common::criterion_config;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use fhsim::ensemble;
use fhsim::model::InitialStateCache;
use fhsim::objects::Registry;
use fhsim::observe::ObserverSet;
use fhsim::simulation::Simulation;
use std::path::PathBuf;
use std::process::Command;

fn jobs(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("fhsim-bench-ensemble-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = dir.join("cases.json");
    let text = r#"{"vary": {"Buoy.Mass": {"from": 50000, "to": 65000, "step": 1000}},
        "outputs": ["BuoyLine0.ForceB", "Buoy.Pos"], "statistics": ["max", "mean", "std", "p99"], "after": 10}"#;
    std::fs::write(&cases, text).unwrap();
    let model = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/marine/moored_buoy.xml");
    let out = dir.join("rows.jsonl");
    let run = |jobs: &str| {
        let status = Command::new(env!("CARGO_BIN_EXE_fhsim"))
            .args(["ensemble", model.to_str().unwrap(), "--cases", cases.to_str().unwrap()])
            .args(["--jobs", jobs, "--out", out.to_str().unwrap(), "--quiet"])
            .status()
            .unwrap();
        assert!(status.success());
    };
    let mut group = c.benchmark_group("ensemble/16 moored-buoy cases");
    group.sampling_mode(criterion::SamplingMode::Flat);
    group.bench_function("--jobs 1", |b| b.iter(|| run("1")));
    group.bench_function("--jobs 2", |b| b.iter(|| run("2")));
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

fn per_case(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let models = [
        ("moored buoy", "marine/moored_buoy.xml", r#"{"Buoy.Mass": 55000}"#),
        ("line in JONSWAP sea", "sea/line_in_jonswap.xml", r#"{"Sea.Waves.Seed": 7}"#),
        ("Robertson (Equations)", "bdf/robertson.xml", r#"{"rtol": 1e-7}"#),
    ];
    for (label, file, case) in models {
        let path = root.join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let dir = path.parent().unwrap();
        let objects = ensemble::Plan::object_names(&text).unwrap();
        let values = ensemble::parse_overrides(case, &objects).expect("the case's keys");
        let cfg = ensemble::model_config(&text, Some(dir), &values).expect("the case reads");
        let registry = Registry::builtin();
        let shared = InitialStateCache::new();
        Simulation::with_initial_states(&cfg, &registry, &shared).expect("the case builds");
        let mut group = c.benchmark_group(format!("ensemble/one case/{label}"));
        group.bench_function("read", |b| b.iter(|| ensemble::model_config(&text, Some(dir), &values).unwrap()));
        group.bench_function("build, cold", |b| b.iter(|| Simulation::new(&cfg).unwrap()));
        group.bench_function("build, shared", |b| {
            b.iter(|| Simulation::with_initial_states(&cfg, &registry, &shared).unwrap())
        });
        group.bench_function("integrate", |b| {
            b.iter_batched(
                || Simulation::with_initial_states(&cfg, &registry, &shared).unwrap(),
                |mut sim| sim.run(&mut ObserverSet::new()).unwrap(),
                BatchSize::PerIteration,
            )
        });
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = criterion_config(10, 500, 20);
    targets = jobs, per_case
}
criterion_main!(benches);
