//! Reproducible and thread-safe runs: every fixture rerun gives byte-identical CSV and the
//! same statistics (but for the timing fields), and simulations moved to eight threads give
//! the same bits as the same runs one after another.

mod common;

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every input file under fixtures/ (the data folders aside).
fn fixtures() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "xml") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&root().join("fixtures"), &mut out);
    out.sort();
    out
}

/// `fhsim run` into `dir`: the files written and the statistics without the timing fields.
fn run_cli(file: &Path, dir: &Path) -> (Vec<(String, Vec<u8>)>, serde_json::Value) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let stats = dir.join("stats.json");
    let out = common::run_command(file, dir, &stats).output().expect("run fhsim");
    assert_eq!(out.status.code(), Some(0), "{}: {}", file.display(), String::from_utf8_lossy(&out.stderr));
    let mut json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    for timing in ["setup_s", "wall_s"] {
        json.as_object_mut().unwrap().remove(timing).expect("a timing field");
    }
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    (files, json)
}

#[test]
fn every_fixture_reruns_byte_identical() {
    let all = fixtures();
    assert!(all.len() >= 20, "only {} fixtures", all.len());
    let base = std::env::temp_dir().join(format!("fhsim-rerun-{}", std::process::id()));
    for (k, file) in all.iter().enumerate() {
        let (a, sa) = run_cli(file, &base.join(format!("{k}-a")));
        let (b, sb) = run_cli(file, &base.join(format!("{k}-b")));
        assert!(!a.is_empty(), "{}: no CSV written", file.display());
        assert_eq!(a, b, "{}: CSV bytes differ between runs", file.display());
        assert_eq!(sa, sb, "{}: statistics differ between runs", file.display());
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn eight_threads_give_the_sequential_bits() {
    let names = [
        "quickstart.xml",
        "hanging_chain.xml",
        "topology/ring12.xml",
        "topology/net6x6.xml",
        "bdf/robertson.xml",
        "bdf/vdp1000.xml",
        "rk/robertson_dirk.xml",
        "rk/arenstorf_erk.xml",
    ];
    let build = |name: &str| {
        let cfg = common::parse(&common::fixture(name));
        let times: Vec<f64> =
            (0..=50).map(|k| cfg.timing.t_start + (cfg.timing.t_end - cfg.timing.t_start) * k as f64 / 50.0).collect();
        (fhsim::simulation::Simulation::new(&cfg).expect("builds"), times)
    };
    let sequential: Vec<common::Trajectory> = names
        .iter()
        .map(|n| {
            let (sim, times) = build(n);
            common::run_simulation(sim, times).1
        })
        .collect();
    // Built here, run there: a Simulation is Send.
    let handles: Vec<_> = names
        .iter()
        .map(|n| {
            let (sim, times) = build(n);
            std::thread::spawn(move || common::run_simulation(sim, times).1)
        })
        .collect();
    for ((name, seq), h) in names.iter().zip(&sequential).zip(handles) {
        let par = h.join().expect("the thread finished");
        assert_eq!(&par, seq, "{name}: the threaded run differs");
    }
}
