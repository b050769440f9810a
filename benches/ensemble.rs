//! `fhsim ensemble` on 16 cases of the moored buoy (`fixtures/marine/moored_buoy.xml`, its
//! mass from 50 to 65 t), the whole command timed with `--jobs 1` and `--jobs 2`, back to
//! back. Target on the 2-core machine: `--jobs 2` at least 1.8× faster.

mod common;

use common::criterion_config;
use criterion::{criterion_group, criterion_main, Criterion};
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

criterion_group! {
    name = benches;
    config = criterion_config(10, 500, 20);
    targets = jobs
}
criterion_main!(benches);
