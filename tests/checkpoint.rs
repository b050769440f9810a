//! Checkpoints: a run killed with SIGKILL at random instants and resumed from its last
//! checkpoint writes the same bytes, reaches the same state and counts the same statistics
//! as the run that never stopped; bad checkpoint files are refused with their reason and the
//! output left untouched; the library's round trip through bytes is exact.

mod common;

use common::{fhsim, root, run_command, temp_dir};
use fhsim::checkpoint::Checkpoint;
use fhsim::observe::{Observer, OutputPosition, Recorder, StateView};
use fhsim::simulation::{CheckpointSink, Simulation};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The counters of `--stats` that must match, and the final state.
const COUNTERS: [&str; 18] = [
    "steps",
    "rhs_evals",
    "rhs_evals_jac",
    "jac_evals",
    "lin_setups",
    "newton_iters",
    "newton_conv_fails",
    "err_test_fails",
    "lin_iters",
    "lin_conv_fails",
    "prec_solves",
    "jtimes_evals",
    "last_order",
    "step_attempts",
    "rhs_evals_explicit",
    "rhs_evals_implicit",
    "root_evals",
    "stability_order_reductions",
];

fn stats(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every CSV of a directory, by file name.
fn csv_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

/// A small deterministic generator for the kill instants (a 64-bit LCG, Knuth's MMIX).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Spawn `fhsim run` with `extra` arguments and kill it with SIGKILL after `delay` (if it
/// is still running then).
fn run_and_kill(file: &Path, dir: &Path, stats: &Path, extra: &[&str], delay: Duration) {
    let mut child = run_command(file, dir, stats).args(extra).spawn().unwrap();
    let until = Instant::now() + delay;
    while Instant::now() < until {
        if child.try_wait().unwrap().is_some() {
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
}

fn run_to_end(file: &Path, dir: &Path, stats: &Path, extra: &[&str]) {
    let out = run_command(file, dir, stats).args(extra).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Kill `fixture` at `kills` random instants, resume each from its last checkpoint (every
/// other one killed again while resuming and resumed a second time) and compare every CSV
/// byte, the final state and the counters with the run that never stopped.
fn killed_runs_resume_to_the_same_bytes(name: &str, fixture: &str, every: &str, kills: usize) {
    let file = root().join(fixture);
    let base = temp_dir(&format!("kill-{name}"));
    let (full_dir, full_stats) = (base.join("full"), base.join("full.json"));
    let started = Instant::now();
    let ck_args = ["--checkpoint-every", every];
    let ck_path = base.join("reference.ckp");
    run_to_end(&file, &full_dir, &full_stats, &[&["--checkpoint", ck_path.to_str().unwrap()][..], &ck_args].concat());
    let duration = started.elapsed();
    let reference = stats(&full_stats);
    let reference_csv = csv_files(&full_dir);
    assert!(!reference_csv.is_empty());
    let mut rng = Lcg(0x5eed ^ name.len() as u64);
    let mut resumed_from_checkpoint = 0;
    for k in 0..kills {
        let dir = base.join(format!("run{k}"));
        let (ck, s) = (base.join(format!("run{k}.ckp")), base.join(format!("run{k}.json")));
        let ck_arg = ["--checkpoint", ck.to_str().unwrap()];
        let delay = duration.mul_f64(0.05 + 0.9 * rng.uniform());
        run_and_kill(&file, &dir, &s, &[&ck_arg[..], &ck_args].concat(), delay);
        let resume = ["--resume", ck.to_str().unwrap()];
        if !ck.exists() {
            // Killed before its first checkpoint: nothing to resume, the run starts over.
            run_to_end(&file, &dir, &s, &[&ck_arg[..], &ck_args].concat());
        } else {
            resumed_from_checkpoint += 1;
            if k % 2 == 1 {
                run_and_kill(&file, &dir, &s, &[&resume[..], &ck_args].concat(), duration.mul_f64(0.3 * rng.uniform()));
            }
            run_to_end(&file, &dir, &s, &[&resume[..], &ck_args].concat());
        }
        let got = stats(&s);
        assert_eq!(got["status"], "ok", "{name} run {k}");
        for key in COUNTERS {
            assert_eq!(got[key], reference[key], "{name} run {k} (killed after {delay:?}): counter {key}");
        }
        assert_eq!(got["final_state"], reference["final_state"], "{name} run {k}: final state");
        let csv = csv_files(&dir);
        assert_eq!(csv.len(), reference_csv.len(), "{name} run {k}");
        for ((n, a), (_, b)) in csv.iter().zip(&reference_csv) {
            assert!(a == b, "{name} run {k} (killed after {delay:?}): {n} differs from the uninterrupted run's");
        }
    }
    assert!(
        resumed_from_checkpoint >= kills / 2,
        "{name}: only {resumed_from_checkpoint} of {kills} kills left a checkpoint"
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_killed_bdf_moored_buoy_resumes_to_the_same_bytes() {
    killed_runs_resume_to_the_same_bytes("bdf", "fixtures/marine/moored_buoy.xml", "2steps", 20);
}

#[test]
fn a_killed_dirk_net_cage_resumes_to_the_same_bytes() {
    killed_runs_resume_to_the_same_bytes("dirk", "fixtures/checkpoint/net_cage_dirk.xml", "3steps", 20);
}

#[test]
fn a_killed_erk_orbit_resumes_to_the_same_bytes() {
    killed_runs_resume_to_the_same_bytes("erk", "fixtures/rk/arenstorf_erk.xml", "1steps", 20);
}

#[test]
fn a_killed_backward_euler_chain_resumes_to_the_same_bytes() {
    killed_runs_resume_to_the_same_bytes("be", "fixtures/hanging_chain.xml", "5steps", 20);
}

/// A line that parts at an event (a breaking load), with event rows in its CSV.
#[test]
fn a_killed_run_with_a_line_failure_resumes_to_the_same_bytes_and_events() {
    killed_runs_resume_to_the_same_bytes("events", "fixtures/events/line_failure.xml", "20steps", 20);
}

/// Rows wider than any write buffer still reach the file whole: a run of the 1,000-segment
/// line writing all its states (rows of about 45 kB) killed at random instants leaves a
/// CSV of whole rows, each a row of the uninterrupted run.
#[test]
fn a_killed_run_leaves_whole_rows_wider_than_any_buffer() {
    let base = temp_dir("whole-rows");
    let text = std::fs::read_to_string(root().join("fixtures/marine/mooring_line_1000.xml")).unwrap();
    let start = text.find("<OBSERVERS>").unwrap();
    let end = text.find("</OBSERVERS>").unwrap() + "</OBSERVERS>".len();
    let wide = format!(
        "{}<OBSERVERS><Observer Type=\"Csv\" File=\"all.csv\" TOutput=\"0:0.01:10\" States=\"all\"/></OBSERVERS>{}",
        &text[..start],
        &text[end..]
    )
    .replace("TEnd=\"100\"", "TEnd=\"10\"");
    let file = base.join("wide.xml");
    std::fs::write(&file, wide).unwrap();
    let full = base.join("full");
    run_to_end(&file, &full, &base.join("full.json"), &[]);
    let reference = std::fs::read_to_string(full.join("all.csv")).unwrap();
    let rows: Vec<&str> = reference.split_inclusive('\n').collect();
    // The CLI's BufWriter holds 8 KiB (std's default capacity).
    assert!(rows[1].len() > 4 * 8 * 1024, "a row of {} bytes", rows[1].len());
    let mut rng = Lcg(11);
    for k in 0..5 {
        let dir = base.join(format!("k{k}"));
        run_and_kill(
            &file,
            &dir,
            &base.join("k.json"),
            &[],
            Duration::from_millis(150 + (600.0 * rng.uniform()) as u64),
        );
        let got = std::fs::read_to_string(dir.join("all.csv")).unwrap_or_default();
        assert!(got.is_empty() || got.ends_with('\n'), "kill {k}: the file ends inside a row");
        for (i, row) in got.split_inclusive('\n').enumerate() {
            assert_eq!(row, rows[i], "kill {k}: row {i} is not the uninterrupted run's");
        }
    }
    let _ = std::fs::remove_dir_all(&base);
}

/// Directory contents with their bytes, to see that a refused resume changes nothing.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap_or_default();
            (p, bytes)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn bad_checkpoints_are_refused_with_their_reason_and_the_output_untouched() {
    let base = temp_dir("bad-checkpoints");
    let file = root().join("fixtures/marine/moored_buoy.xml");
    let (dir, ck) = (base.join("out"), base.join("good.ckp"));
    run_to_end(
        &file,
        &dir,
        &base.join("s.json"),
        &["--checkpoint", ck.to_str().unwrap(), "--checkpoint-every", "100steps"],
    );
    let good = std::fs::read(&ck).unwrap();
    let other_ck = base.join("other.ckp");
    let other = root().join("fixtures/events/line_failure.xml");
    run_to_end(
        &other,
        &base.join("other"),
        &base.join("o.json"),
        &["--checkpoint", other_ck.to_str().unwrap(), "--checkpoint-every", "100steps"],
    );
    let mut flipped = good.clone();
    let k = good.len() / 2;
    flipped[k] ^= 0x10;
    let mut version = Checkpoint::from_bytes(&good).unwrap();
    version.fhsim_version = "0.0.0-other".into();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated", good[..good.len() - 100].to_vec(), "truncated"),
        ("corrupted", flipped, "corrupted"),
        ("foreign", std::fs::read(&file).unwrap(), "not an fhsim checkpoint"),
        ("version", version.to_bytes(), "written by fhsim 0.0.0-other"),
        ("model", std::fs::read(&other_ck).unwrap(), "written for another model"),
        ("empty", Vec::new(), "not an fhsim checkpoint"),
    ];
    let before = snapshot(&dir);
    for (name, bytes, message) in cases {
        let bad = base.join(format!("{name}.ckp"));
        std::fs::write(&bad, &bytes).unwrap();
        let out = fhsim(&[
            "run",
            file.to_str().unwrap(),
            "-o",
            dir.to_str().unwrap(),
            "--quiet",
            "--resume",
            bad.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(message), "{name}: {stderr}");
        assert!(stderr.contains(&bad.display().to_string()), "{name}: the message names the file: {stderr}");
        assert_eq!(snapshot(&dir), before, "{name}: the output directory changed");
        assert_eq!(std::fs::read(&bad).unwrap(), bytes, "{name}: the checkpoint changed");
    }
    // An output file shorter than the checkpoint counts is refused too, and left alone.
    let csv = dir.join("moored_buoy.csv");
    let rows = std::fs::read(&csv).unwrap();
    std::fs::write(&csv, &rows[..100]).unwrap();
    let out = fhsim(&[
        "run",
        file.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--quiet",
        "--resume",
        ck.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("fewer than the"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(&csv).unwrap(), &rows[..100]);
    let _ = std::fs::remove_dir_all(&base);
}

fn from_fixture(rel: &str) -> Simulation {
    Simulation::from_xml_file(root().join(rel)).unwrap()
}

/// What a run from where a simulation is gives.
struct Ran {
    times: Vec<f64>,
    rows: Vec<Vec<u64>>,
    stats: fhsim::integrate::IntegratorStats,
    final_state: Vec<u64>,
    events: Vec<fhsim::simulation::EventRecord>,
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn run_on(sim: &mut Simulation) -> Ran {
    let mut rec = Recorder::new();
    let out = sim.run(&mut rec).unwrap();
    let rows = (0..rec.times().len()).map(|k| bits(rec.row(k))).collect();
    Ran { times: rec.times().to_vec(), rows, stats: out.stats, final_state: bits(&out.final_state), events: out.events }
}

/// The uninterrupted run's rows after `t`, and its end.
fn assert_same_run_after(t: f64, full: &Ran, got: &Ran) {
    let skip = full.times.iter().take_while(|&&s| s <= t).count();
    assert_eq!(&full.times[skip..], &got.times[..], "output times after {t}");
    assert_eq!(&full.rows[skip..], &got.rows[..], "the rows after {t}");
    assert_eq!(full.stats, got.stats, "the statistics");
    assert_eq!(full.final_state, got.final_state, "the final state");
    assert_eq!(full.events, got.events, "the events");
}

/// Checkpoint, to bytes, from bytes, restore into a freshly built simulation, run on: the
/// same as the uninterrupted run, at an output time, between two, and twice in a row.
#[test]
fn the_library_round_trip_is_the_uninterrupted_run() {
    for rel in
        ["fixtures/marine/moored_buoy.xml", "fixtures/events/line_failure.xml", "fixtures/checkpoint/net_cage_dirk.xml"]
    {
        let full = run_on(&mut from_fixture(rel));
        let times = &full.times;
        let t_end = times[times.len() - 1];
        // An output time, a time between two, and one late in the run.
        for t in [times[times.len() / 3], 0.5 * (times[5] + times[6]), 0.61 * t_end] {
            let mut first = from_fixture(rel);
            first.advance_to(t).unwrap();
            let bytes = first.checkpoint().to_bytes();
            let mut second = from_fixture(rel);
            second.restore(&Checkpoint::from_bytes(&bytes).unwrap()).unwrap();
            assert_eq!(second.t(), t);
            // Twice in a row: a checkpoint of the restored simulation, further on.
            let t2 = t + 0.25 * (t_end - t);
            second.advance_to(t2).unwrap();
            let mut third = from_fixture(rel);
            third.restore(&Checkpoint::from_bytes(&second.checkpoint().to_bytes()).unwrap()).unwrap();
            let got = run_on(&mut third);
            assert_same_run_after(t2, &full, &got);
        }
        if rel.contains("line_failure") {
            assert!(!full.events.is_empty(), "the line parts");
        }
    }
}

/// A sink that takes one checkpoint, after step `at`, and keeps it.
struct TakeOnce {
    steps: u64,
    at: u64,
    taken: Option<Checkpoint>,
}

impl CheckpointSink for TakeOnce {
    fn due(&mut self, _t: f64) -> bool {
        self.steps += 1;
        self.steps == self.at
    }
    fn store(&mut self, checkpoint: &Checkpoint) -> std::io::Result<()> {
        self.taken = Some(checkpoint.clone());
        Ok(())
    }
}

/// An observer that counts rows as a file would.
#[derive(Default)]
struct Counting {
    rows: u64,
}

impl Observer for Counting {
    fn observe(&mut self, _t: f64, _view: &StateView<'_>) -> Result<(), fhsim::observe::ObserveError> {
        self.rows += 1;
        Ok(())
    }
    fn sync(&mut self, positions: &mut Vec<OutputPosition>) -> Result<(), fhsim::observe::ObserveError> {
        positions.push(OutputPosition { name: "count".into(), rows: self.rows, bytes: 0 });
        Ok(())
    }
}

/// A checkpoint taken inside a run, after a step between two output times, restores to
/// the run that never paused, and counts the rows written before it.
#[test]
fn a_checkpoint_inside_a_run_between_output_times_resumes_exactly() {
    let rel = "fixtures/marine/moored_buoy.xml";
    let full = run_on(&mut from_fixture(rel));
    let mut sim = from_fixture(rel);
    let mut sink = TakeOnce { steps: 0, at: 137, taken: None };
    let mut counting = Counting::default();
    let paused = sim.run_with_checkpoints(&mut counting, Some(&mut sink)).unwrap();
    assert_eq!(paused.stats, full.stats, "taking a checkpoint changes nothing");
    let cp = sink.taken.expect("a checkpoint after step 137");
    let rows = cp.state.outputs[0].rows as usize;
    assert!(rows > 0 && rows < full.times.len());
    let t = cp.state.t;
    assert_eq!(full.times[rows - 1], t, "the checkpoint counts the rows up to its time");
    let mut resumed = from_fixture(rel);
    resumed.restore(&cp).unwrap();
    let got = run_on(&mut resumed);
    assert_same_run_after(t, &full, &got);
}

/// SIGINT and SIGTERM with `--checkpoint` write a checkpoint at the step they stop after,
/// exit 130, and the run resumed from it is the uninterrupted one.
#[cfg(unix)]
#[test]
fn a_signal_writes_a_checkpoint_that_resumes_exactly() {
    let file = root().join("fixtures/checkpoint/net_cage_dirk.xml");
    let base = temp_dir("signal-checkpoint");
    let (full, full_stats) = (base.join("full"), base.join("full.json"));
    run_to_end(&file, &full, &full_stats, &[]);
    let reference = stats(&full_stats);
    for signal in ["-INT", "-TERM"] {
        let (dir, s, ck) = (base.join(signal), base.join(format!("{signal}.json")), base.join(format!("{signal}.ckp")));
        // The interval is longer than the run: the only checkpoint is the signal's.
        let args = ["--checkpoint", ck.to_str().unwrap(), "--checkpoint-every", "1000s"];
        let mut child = run_command(&file, &dir, &s).args(args).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(400));
        let kill = std::process::Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
        assert!(kill.success());
        assert_eq!(child.wait().unwrap().code(), Some(130), "{signal}");
        let interrupted = stats(&s);
        assert_eq!(interrupted["status"], "interrupted", "{signal}");
        assert_eq!(interrupted["checkpoints"]["written"], 1, "{signal}");
        run_to_end(&file, &dir, &s, &["--resume", ck.to_str().unwrap()]);
        let got = stats(&s);
        for key in COUNTERS {
            assert_eq!(got[key], reference[key], "{signal}: counter {key}");
        }
        assert_eq!(got["final_state"], reference["final_state"], "{signal}");
        assert_eq!(csv_files(&dir), csv_files(&full), "{signal}: the CSV");
    }
    let _ = std::fs::remove_dir_all(&base);
}

/// Every method, backend and linear solver through the round trip: each quick fixture (and
/// variants for SPGMR with the Jacobi preconditioner, matrix-free SPGMR, the fixed-point
/// iteration and difference-quotient Jacobians) checkpointed at 40 % of its interval,
/// restored into a fresh simulation and run on gives the uninterrupted run's rows, counters,
/// final state and events to the bit.
#[test]
fn every_method_and_solver_restores_to_the_uninterrupted_run() {
    let fixtures = [
        "bdf/brusselator1d.xml",
        "bdf/chain200.xml",
        "bdf/hires.xml",
        "bdf/orego.xml",
        "bdf/robertson.xml",
        "bdf/robertson_classic.xml",
        "bdf/vdp1000.xml",
        "rk/arenstorf_erk.xml",
        "rk/brusselator1d_ark.xml",
        "rk/robertson_dirk.xml",
        "rk/vdp1000_dirk.xml",
        "topology/cable.xml",
        "topology/cable_ring.xml",
        "topology/chain12.xml",
        "topology/dense5.xml",
        "topology/groups.xml",
        "topology/net6x6.xml",
        "topology/psijunction.xml",
        "topology/ring12.xml",
        "topology/tjunction.xml",
        "events/bouncing_ball.xml",
        "sea/line_in_jonswap.xml",
        "marine/body_chain10.xml",
        "marine/cable_ring.xml",
        "marine/mooring_ring6.xml",
        "marine/two_buoys.xml",
        "quickstart.xml",
    ];
    let dense = r#"<Jacobian Type="dense"/>
      <LinearSolver Type="DENSE"/>"#;
    let variants = [
        ("bdf/robertson.xml", dense, r#"<Jacobian Type="dense"/><LinearSolver Type="SPGMR" Preconditioner="jacobi"/>"#),
        ("bdf/vdp1000.xml", dense, r#"<Jacobian Type="none"/><LinearSolver Type="SPGMR"/>"#),
        ("bdf/vdp1000.xml", dense, r#"<Jacobian Type="none"/><LinearSolver NonlinearSolver="fixed_point"/>"#),
        ("bdf/brusselator1d.xml", r#"<Jacobian Type="band"/>"#, r#"<Jacobian Type="band" Policy="fd"/>"#),
    ];
    let mut cases: Vec<(String, String)> = fixtures
        .iter()
        .map(|f| (f.to_string(), std::fs::read_to_string(root().join("fixtures").join(f)).unwrap()))
        .collect();
    for (f, from, to) in variants {
        let text = std::fs::read_to_string(root().join("fixtures").join(f)).unwrap();
        assert!(text.contains(from), "{f}: the fixture changed");
        cases.push((format!("{f} with {to}"), text.replace(from, to)));
    }
    for (name, text) in &cases {
        let build = || match Simulation::from_xml_str(text) {
            Ok(sim) => sim,
            Err(e) => panic!("{name}: {e}"),
        };
        let full = run_on(&mut build());
        let mut first = build();
        let t = first.t_start() + 0.4 * (first.t_end() - first.t_start());
        first.advance_to(t).unwrap_or_else(|e| panic!("{name}: {e}"));
        let checkpoint = Checkpoint::from_bytes(&first.checkpoint().to_bytes()).unwrap();
        let mut second = build();
        second.restore(&checkpoint).unwrap_or_else(|e| panic!("{name}: {e}"));
        let got = run_on(&mut second);
        let skip = full.times.iter().take_while(|&&s| s <= t).count();
        assert_eq!(&full.times[skip..], &got.times[..], "{name}: output times");
        assert!(full.rows[skip..] == got.rows[..], "{name}: the rows after the checkpoint differ");
        assert_eq!(full.stats, got.stats, "{name}: statistics");
        assert_eq!(full.final_state, got.final_state, "{name}: final state");
        assert_eq!(full.events, got.events, "{name}: events");
    }
}
