//! Helpers shared by the integration tests.
#![allow(dead_code)]

use fhsim::config::{self, SimConfig};
use fhsim::observe::Recorder;
use fhsim::simulation::Simulation;

/// Runs the `fhsim` binary with `args`.
pub fn fhsim(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_fhsim")).args(args).output().expect("run fhsim")
}

/// The crate root.
pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty directory for one test (named after the process and `name`).
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("fhsim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `fhsim run FILE -o DIR --stats STATS --quiet`, ready to run or spawn.
pub fn run_command(file: &std::path::Path, dir: &std::path::Path, stats: &std::path::Path) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_fhsim"));
    c.args(["run", file.to_str().unwrap(), "-o", dir.to_str().unwrap(), "--stats", stats.to_str().unwrap(), "--quiet"]);
    c
}

pub fn parse(text: &str) -> SimConfig {
    match config::parse_str(text) {
        Ok(c) => c,
        Err(e) => panic!("input errors: {e:#?}"),
    }
}

pub fn fixture(name: &str) -> String {
    std::fs::read_to_string(format!("{}/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// Outputs as recorded: (t, x) pairs.
pub type Trajectory = Vec<(f64, Vec<f64>)>;

/// Run a whole input at the given output times; returns the recorded states.
pub fn run_recorded(text: &str, times: Vec<f64>) -> (Simulation, Trajectory) {
    let sim = Simulation::from_xml_str(text).unwrap_or_else(|e| panic!("setup errors: {e}"));
    run_simulation(sim, times)
}

/// Run a built simulation at the given output times; returns it with the recorded states.
pub fn run_simulation(mut sim: Simulation, times: Vec<f64>) -> (Simulation, Trajectory) {
    sim.set_output_times(times);
    let mut rec = Recorder::new();
    sim.run(&mut rec).expect("run");
    let out = (0..rec.times().len()).map(|k| (rec.times()[k], rec.row(k).to_vec())).collect();
    (sim, out)
}

/// Dense solve by Gaussian elimination with partial pivoting (an independent reference).
pub fn gauss_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs())).unwrap();
        a.swap(k, p);
        b.swap(k, p);
        let (top, bottom) = a.split_at_mut(k + 1);
        let pivot_row = &top[k];
        for (i, row) in bottom.iter_mut().enumerate() {
            let f = row[k] / pivot_row[k];
            for (x, p) in row[k..].iter_mut().zip(&pivot_row[k..]) {
                *x -= f * p;
            }
            b[k + 1 + i] -= f * b[k];
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| a[i][j] * x[j]).sum();
        x[i] = (b[i] - s) / a[i][i];
    }
    x
}
