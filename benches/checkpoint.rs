//! The cost of checkpoints on the 1,000-segment mooring line
//! (`fixtures/marine/mooring_line_1000.xml`, 5,994 states, over its first 10 s), back to
//! back: the run without checkpoints, the run with one per second of wall time (a sink that
//! writes each as `fhsim run --checkpoint` does: serialised, written to FILE.tmp, fsynced,
//! renamed, the directory fsynced), and one checkpoint taken and written at t = 5 s.
//! Target: at most 2 % of the run, i.e. a checkpoint costs at most 20 ms at one per second.
//! Printed before: the size of a checkpoint and the time `fhsim run` took to write one for
//! the line and for the 20×10 net cage (`fixtures/marine/net_cage.xml`, 1,080 states), from
//! `--stats`.

mod common;

use common::{criterion_config, fixture};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use fhsim::checkpoint::Checkpoint;
use fhsim::config;
use fhsim::observe::ObserverSet;
use fhsim::simulation::{CheckpointSink, Simulation};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("fhsim-bench-checkpoint-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn fhsim_run(file: &Path, dir: &Path, extra: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_fhsim"))
        .args(["run", file.to_str().unwrap(), "-o", dir.to_str().unwrap(), "--quiet"])
        .args(extra)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Size and write time of the checkpoints of `file`, from a run's `--stats`.
fn report(label: &str, file: &Path, dir: &Path, every: &str) {
    let (ck, stats) = (dir.join("report.ckp"), dir.join("report.json"));
    let args = ["--checkpoint", ck.to_str().unwrap(), "--checkpoint-every", every, "--stats", stats.to_str().unwrap()];
    fhsim_run(file, dir, &args);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let c = &s["checkpoints"];
    let (n, bytes, write) =
        (c["written"].as_u64().unwrap(), c["last_bytes"].as_u64().unwrap(), c["write_s"].as_f64().unwrap());
    let wall = s["wall_s"].as_f64().unwrap();
    eprintln!(
        "{label}: {} states, a checkpoint of {:.1} kB written in {:.2} ms ({n} written, {:.2} % of the {wall:.2} s run)",
        s["n_states"],
        bytes as f64 / 1e3,
        1e3 * write / n as f64,
        100.0 * write / wall
    );
}

fn checkpoints(c: &mut Criterion) {
    let dir = scratch();
    let line = dir.join("mooring_line_1000_10s.xml");
    let text = fixture("marine/mooring_line_1000.xml")
        .replace(r#"TEnd="100""#, r#"TEnd="10""#)
        .replace(r#"TOutput="0:0.1:100""#, r#"TOutput="0:0.1:10""#);
    assert!(text.contains(r#"TEnd="10""#) && text.contains(r#"TOutput="0:0.1:10""#));
    std::fs::write(&line, text).unwrap();
    let cage = dir.join("net_cage.xml");
    std::fs::write(&cage, fixture("marine/net_cage.xml")).unwrap();
    report("net cage 20×10", &cage, &dir, "0.1s");
    report("mooring line 1000", &line, &dir, "1s");
    let cfg = config::parse_str(&std::fs::read_to_string(&line).unwrap()).unwrap();
    let build = || {
        let mut sim = Simulation::new(&cfg).unwrap();
        sim.set_output_times(Vec::new());
        sim
    };
    let path = dir.join("line.ckp");
    let mut group = c.benchmark_group("mooring_line_1000/10 s");
    group.bench_function("no checkpoints", |b| {
        b.iter_batched(build, |mut sim| sim.run(&mut ObserverSet::new()).unwrap(), BatchSize::PerIteration)
    });
    group.bench_function("a checkpoint per second", |b| {
        b.iter_batched(
            build,
            |mut sim| {
                let mut sink = EverySecond { path: &path, last: Instant::now(), written: 0 };
                sim.run_with_checkpoints(&mut ObserverSet::new(), Some(&mut sink)).unwrap();
                sink.written
            },
            BatchSize::PerIteration,
        )
    });
    group.bench_function("one checkpoint at t = 5 s", |b| {
        let mut sim = build();
        sim.advance_to(5.0).unwrap();
        b.iter(|| write_durably(&path, &sim.checkpoint().to_bytes()))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

/// The file written as the CLI writes it (src/cli/checkpoint.rs).
fn write_durably(path: &Path, bytes: &[u8]) {
    let tmp = path.with_extension("ckp.tmp");
    let mut f = std::fs::File::create(&tmp).unwrap();
    f.write_all(bytes).unwrap();
    f.sync_all().unwrap();
    std::fs::rename(&tmp, path).unwrap();
    std::fs::File::open(path.parent().unwrap()).unwrap().sync_all().unwrap();
}

/// One checkpoint per second of wall time.
struct EverySecond<'a> {
    path: &'a Path,
    last: Instant,
    written: u32,
}

impl CheckpointSink for EverySecond<'_> {
    fn due(&mut self, _t: f64) -> bool {
        self.last.elapsed() >= Duration::from_secs(1)
    }
    fn store(&mut self, checkpoint: &Checkpoint) -> std::io::Result<()> {
        write_durably(self.path, &checkpoint.to_bytes());
        self.written += 1;
        self.last = Instant::now();
        Ok(())
    }
}

criterion_group! {
    name = benches;
    config = criterion_config(10, 1000, 60);
    targets = checkpoints
}
criterion_main!(benches);
