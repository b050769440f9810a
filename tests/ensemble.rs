//! `fhsim ensemble`: the shards cover every case once and merge back to the unsharded rows;
//! the rows do not depend on `--jobs`; a failing case is a row and the others complete;
//! `--resume` after SIGINT completes the set; the statistics are those of the recorded
//! series, computed here from `fhsim run`'s CSV of the same case.

mod common;

use common::{fhsim, root, temp_dir};
use serde_json::Value;
use std::path::{Path, PathBuf};

const MODEL: &str = "fixtures/sea/line_in_jonswap.xml";

fn cases_file(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("cases.json");
    std::fs::write(&p, text).unwrap();
    p
}

const GRID: &str = r#"{"vary": {"Sea.Waves.Seed": {"from": 1, "to": 4}, "Sea.Waves.Direction": [0, 30, 60]},
 "outputs": ["Line.ForceB", "Probe.Elevation"],
 "statistics": ["max", "min", "mean", "std", "p50", "p99", "t_max"],
 "after": 5}"#;

fn ensemble(args: &[&str]) -> std::process::Output {
    let out = fhsim(&[&["ensemble"], args].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

/// The rows of a JSON-lines file by case index, without the wall time.
fn rows(path: &Path) -> Vec<Value> {
    let mut rows: Vec<Value> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("wall_s");
            v
        })
        .collect();
    rows.sort_by_key(|r| r["index"].as_u64().unwrap());
    rows
}

#[test]
fn shards_cover_every_case_once_and_merge_back_to_the_unsharded_rows() {
    let dir = temp_dir("ensemble-shards");
    let cases = cases_file(&dir, GRID);
    let model = root().join(MODEL);
    let (m, c) = (model.to_str().unwrap(), cases.to_str().unwrap());
    let all = dir.join("all.jsonl");
    ensemble(&[m, "--cases", c, "--jobs", "1", "--out", all.to_str().unwrap(), "--quiet"]);
    let reference = rows(&all);
    assert_eq!(reference.len(), 12);
    for n in [1usize, 2, 5, 12, 13] {
        let mut parts = Vec::new();
        for k in 1..=n {
            let part = dir.join(format!("part{k}of{n}.jsonl"));
            ensemble(&[m, "--cases", c, "--shard", &format!("{k}/{n}"), "--out", part.to_str().unwrap(), "--quiet"]);
            parts.push(part);
        }
        let mut seen: Vec<u64> = parts.iter().flat_map(|p| rows(p)).map(|r| r["index"].as_u64().unwrap()).collect();
        seen.sort();
        assert_eq!(seen, (0..12).collect::<Vec<u64>>(), "{n} shards: every case exactly once");
        let merged = dir.join(format!("merged{n}.jsonl"));
        let mut args: Vec<&str> = vec!["merge"];
        args.extend(parts.iter().map(|p| p.to_str().unwrap()));
        args.extend(["--out", merged.to_str().unwrap()]);
        ensemble(&args);
        assert_eq!(rows(&merged), reference, "{n} shards merged");
        // Merged rows are in case order.
        let order: Vec<u64> = std::fs::read_to_string(&merged)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<Value>(l).unwrap()["index"].as_u64().unwrap())
            .collect();
        assert_eq!(order, (0..12).collect::<Vec<u64>>());
    }
    // Merging the unsharded run's own rows, dealt into shards and each shard reversed,
    // restores its file byte for byte: merge keeps every row's text and only orders them.
    let text = std::fs::read_to_string(&all).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut parts = Vec::new();
    for k in 0..5 {
        let mut part: Vec<&str> = lines.iter().enumerate().filter(|(i, _)| i % 5 == k).map(|(_, l)| *l).collect();
        part.reverse();
        let path = dir.join(format!("dealt{k}.jsonl"));
        std::fs::write(&path, part.join("\n") + "\n").unwrap();
        parts.push(path);
    }
    let merged = dir.join("merged-dealt.jsonl");
    let mut args: Vec<&str> = vec!["merge"];
    args.extend(parts.iter().map(|p| p.to_str().unwrap()));
    args.extend(["--out", merged.to_str().unwrap()]);
    ensemble(&args);
    assert_eq!(std::fs::read(&merged).unwrap(), text.as_bytes(), "the unsharded output, byte for byte");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rows_do_not_depend_on_the_number_of_jobs() {
    let dir = temp_dir("ensemble-jobs");
    let cases = cases_file(&dir, GRID);
    let model = root().join(MODEL);
    let (m, c) = (model.to_str().unwrap(), cases.to_str().unwrap());
    let (one, two) = (dir.join("one.jsonl"), dir.join("two.jsonl"));
    ensemble(&[m, "--cases", c, "--jobs", "1", "--out", one.to_str().unwrap(), "--quiet"]);
    let printed = ensemble(&[m, "--cases", c, "--jobs", "2", "--out", two.to_str().unwrap()]);
    assert_eq!(rows(&one), rows(&two));
    // The summary's Gumbel fit over the seeds of one direction is the fit of the rows' maxima.
    let maxima: Vec<f64> = rows(&one)
        .iter()
        .filter(|r| r["overrides"]["Sea.Waves.Direction"] == 30)
        .map(|r| r["statistics"]["|Line.ForceB|"]["max"].as_f64().unwrap())
        .collect();
    assert_eq!(maxima.len(), 4);
    let mpm = fhsim::ensemble::Gumbel::fit(&maxima).unwrap().most_probable_maximum();
    let stderr = String::from_utf8_lossy(&printed.stderr);
    let line =
        format!("Gumbel of |Line.ForceB| max over 4 seeds (Sea.Waves.Direction = 30): most probable maximum {mpm:.6e}");
    assert!(stderr.contains(&line), "{line}\nnot in\n{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failing_case_is_a_row_and_the_others_complete() {
    let dir = temp_dir("ensemble-failure");
    let text =
        r#"{"vary": {"step_control.MaxSteps": [100000, 3, 100000]}, "combine": "zip", "outputs": ["Line.ForceB"]}"#;
    let cases = cases_file(&dir, text);
    let model = root().join(MODEL);
    let out = dir.join("rows.jsonl");
    ensemble(&[model.to_str().unwrap(), "--cases", cases.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    let rows = rows(&out);
    let status: Vec<&str> = rows.iter().map(|r| r["status"].as_str().unwrap()).collect();
    assert_eq!(status, ["ok", "failed", "ok"]);
    assert!(rows[1]["reason"].as_str().unwrap().contains("too much work"), "{}", rows[1]);
    assert!(rows[1]["t_reached"].as_f64().unwrap() < 20.0);
    assert_eq!(rows[0]["statistics"], rows[2]["statistics"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A statistic of `series` after `after`, computed directly (numpy's definitions: the
/// population standard deviation, linear-interpolation quantiles).
fn direct(times: &[f64], series: &[f64], after: f64) -> (f64, f64, f64, f64, f64, Vec<f64>) {
    let kept: Vec<(f64, f64)> = times.iter().zip(series).filter(|(t, _)| **t >= after).map(|(t, x)| (*t, *x)).collect();
    let n = kept.len() as f64;
    let mean = kept.iter().map(|p| p.1).sum::<f64>() / n;
    let std = (kept.iter().map(|p| (p.1 - mean).powi(2)).sum::<f64>() / n).sqrt();
    let (t_max, max) = kept.iter().fold((f64::NAN, f64::NEG_INFINITY), |a, p| if p.1 > a.1 { *p } else { a });
    let min = kept.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let mut sorted: Vec<f64> = kept.iter().map(|p| p.1).collect();
    sorted.sort_by(f64::total_cmp);
    (max, min, mean, std, t_max, sorted)
}

#[test]
fn the_statistics_are_those_of_the_recorded_series() {
    let dir = temp_dir("ensemble-statistics");
    let text = r#"{"vary": {"Sea.Waves.Seed": [7]}, "outputs": ["Line.ForceB", "Probe.Elevation"],
        "statistics": ["max", "min", "mean", "std", "t_max", "p50", "p99"], "after": 5}"#;
    let cases = cases_file(&dir, text);
    let model_text = std::fs::read_to_string(root().join(MODEL)).unwrap();
    let model = dir.join("model.xml");
    std::fs::write(&model, &model_text).unwrap();
    let (out, series) = (dir.join("rows.jsonl"), dir.join("series"));
    let args = ["--out", out.to_str().unwrap(), "--series", series.to_str().unwrap(), "--quiet"];
    ensemble(&[&[model.to_str().unwrap(), "--cases", cases.to_str().unwrap()][..], &args].concat());
    let row = rows(&out).remove(0);
    // The same case through `fhsim run`: the seed written into the file.
    assert!(model_text.contains(r#"Seed="3""#));
    let case = dir.join("case.xml");
    std::fs::write(&case, model_text.replace(r#"Seed="3""#, r#"Seed="7""#)).unwrap();
    let run = fhsim(&["run", case.to_str().unwrap(), "-o", dir.to_str().unwrap(), "--quiet"]);
    assert!(run.status.success());
    let csv = std::fs::read_to_string(dir.join("line_in_jonswap.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let data: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let times: Vec<f64> = data.iter().map(|r| r[0]).collect();
    let column = |name: &str| -> Vec<f64> {
        let j = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
        data.iter().map(|r| r[j]).collect()
    };
    // `--series`: the run's output columns, to the character.
    let kept = ["Time", "Line.ForceB[0]", "Line.ForceB[1]", "Line.ForceB[2]", "Probe.Elevation[0]"];
    let at: Vec<usize> = kept.iter().map(|k| header.iter().position(|h| h == k).unwrap()).collect();
    let expected: String = csv
        .lines()
        .map(|l| {
            let fields: Vec<&str> = l.split(',').collect();
            at.iter().map(|&j| fields[j]).collect::<Vec<_>>().join(",") + "\n"
        })
        .collect();
    assert_eq!(std::fs::read_to_string(series.join("case-0.csv")).unwrap(), expected);
    let f: Vec<Vec<f64>> = (0..3).map(|k| column(&format!("Line.ForceB[{k}]"))).collect();
    let norm: Vec<f64> =
        (0..times.len()).map(|i| (f[0][i].powi(2) + f[1][i].powi(2) + f[2][i].powi(2)).sqrt()).collect();
    let mut checked = 0;
    for (name, series) in [
        ("Line.ForceB[2]", f[2].clone()),
        ("Probe.Elevation[0]", column("Probe.Elevation[0]")),
        ("|Line.ForceB|", norm),
    ] {
        let s = &row["statistics"][name];
        let (max, min, mean, std, t_max, sorted) = direct(&times, &series, 5.0);
        assert_eq!(s["max"].as_f64().unwrap(), max, "{name} max");
        assert_eq!(s["min"].as_f64().unwrap(), min, "{name} min");
        assert_eq!(s["t_max"].as_f64().unwrap(), t_max, "{name} t_max");
        let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-12 * scale.max(1e-300);
        assert!(close(s["mean"].as_f64().unwrap(), mean, mean.abs().max(std)), "{name} mean");
        assert!((s["std"].as_f64().unwrap() - std).abs() <= 1e-9 * std, "{name} std");
        // numpy's quantiles (linear interpolation), exact for a series this short.
        for (key, p) in [("p50", 0.5), ("p99", 0.99)] {
            let h = p * (sorted.len() - 1) as f64;
            let (lo, frac) = (h.floor() as usize, h - h.floor());
            let exact = sorted[lo] + frac * (sorted[(lo + 1).min(sorted.len() - 1)] - sorted[lo]);
            let got = s[key].as_f64().unwrap();
            assert!((got - exact).abs() <= 1e-12 * exact.abs(), "{name} {key}: {got} against {exact}");
        }
        checked += 1;
    }
    assert_eq!(checked, 3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn resume_after_sigint_completes_the_set_with_the_same_rows() {
    let dir = temp_dir("ensemble-resume");
    let text = r#"{"vary": {"Sea.Waves.Seed": {"from": 1, "to": 40}}, "outputs": ["Line.ForceB"], "after": 5}"#;
    let cases = cases_file(&dir, text);
    let model = root().join(MODEL);
    let (m, c) = (model.to_str().unwrap(), cases.to_str().unwrap());
    let full = dir.join("full.jsonl");
    ensemble(&[m, "--cases", c, "--jobs", "1", "--out", full.to_str().unwrap(), "--quiet"]);
    let out = dir.join("rows.jsonl");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_fhsim"))
        .args(["ensemble", m, "--cases", c, "--jobs", "1", "--out", out.to_str().unwrap(), "--quiet"])
        .spawn()
        .unwrap();
    // Interrupted once some rows are written.
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&out).map_or(0, |t| t.lines().count()) < 3 {
        assert!(start.elapsed().as_secs() < 60, "no rows");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let partial = rows(&out).len();
    assert!((3..40).contains(&partial), "{partial} rows before the interrupt");
    ensemble(&[m, "--cases", c, "--jobs", "2", "--out", out.to_str().unwrap(), "--resume", "--quiet"]);
    assert_eq!(rows(&out), rows(&full));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_cases_are_located_and_nothing_runs() {
    let dir = temp_dir("ensemble-bad");
    let model = root().join(MODEL);
    let out = dir.join("rows.jsonl");
    for (text, expected) in [
        (
            "{\"vary\": {\"Sea.Waves.Seed\": [1]},\n \"outputs\": [\"Line.ForceB\"], \"after\": \"x\"}",
            ":2:30: \"after\" must be a time",
        ),
        (
            "{\"vary\": {\"Se.Mass\": [1]}, \"outputs\": [\"Line.ForceB\"]}",
            ":1:11: \"Se.Mass\": the model has no object 'Se'",
        ),
        ("{\"vary\": {\"Line.EA\": [1e8, -5]}, \"outputs\": [\"Line.ForceB\"]}", "case 1 (Line.EA = -5)"),
        ("{\"vary\": {\"Line.EA\": [1e8]}, \"outputs\": [\"Line.Nothing\"]}", "case 0 (Line.EA = 100000000)"),
    ] {
        let cases = cases_file(&dir, text);
        let r = fhsim(&[
            "ensemble",
            model.to_str().unwrap(),
            "--cases",
            cases.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{text}: {stderr}");
        assert!(stderr.contains(expected), "{text}: {stderr}");
        assert!(!out.exists(), "{text}: rows were written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A case that panics is a row with the panic's message, and the other cases complete.
#[test]
fn a_panicking_case_is_a_row_and_the_others_complete() {
    use fhsim::ensemble::{pool, Cases, Plan};
    let text = std::fs::read_to_string(root().join(MODEL)).unwrap();
    let objects = Plan::object_names(&text).unwrap();
    let cases =
        Cases::parse(r#"{"vary": {"Sea.Waves.Seed": [1, 2, 3]}, "outputs": ["Line.ForceB"]}"#, &objects).unwrap();
    let plan = Plan::new(&text, root().join(MODEL).parent(), cases, 2).unwrap();
    // The series of case 1 cannot be opened in a way no error reports: a panic.
    let series = |index: usize| -> Result<Box<dyn fhsim::observe::Observer>, String> {
        if index == 1 {
            panic!("the series of case 1 panicked");
        }
        Ok(Box::new(fhsim::observe::Recorder::new()))
    };
    let mut rows = Vec::new();
    pool::run_cases(&plan, &[0, 1, 2], 2, None, Some(&series), |row| rows.push(row));
    rows.sort_by_key(|r| r.case.index);
    let status: Vec<&str> = rows.iter().map(|r| r.status).collect();
    assert_eq!(status, ["ok", "panicked", "ok"]);
    assert_eq!(rows[1].reason.as_deref(), Some("panicked: the series of case 1 panicked"));
    assert!(rows[1].json_line().contains(r#""status":"panicked""#));
    // Without the series the same cases give the same statistics.
    let mut plain = Vec::new();
    pool::run_cases(&plan, &[0, 2], 1, None, None, |row| plain.push(row));
    plain.sort_by_key(|r| r.case.index);
    assert_eq!(plain[0].statistics, rows[0].statistics);
    assert_eq!(plain[1].statistics, rows[2].statistics);
}

/// The bits of a state vector.
fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn cases_that_leave_the_lines_alone_share_their_relaxed_shapes_bit_for_bit() {
    use fhsim::ensemble::{model_config, parse_overrides, Plan};
    use fhsim::model::InitialStateCache;
    use fhsim::objects::Registry;
    use fhsim::observe::ObserverSet;
    use fhsim::simulation::Simulation;
    let path = root().join("fixtures/marine/moored_buoy.xml");
    let text = std::fs::read_to_string(&path).unwrap();
    let objects = Plan::object_names(&text).unwrap();
    let config = |case: &str| model_config(&text, path.parent(), &parse_overrides(case, &objects).unwrap()).unwrap();
    let cache = InitialStateCache::new();
    let mut kept = 0;
    for (k, case) in [r#"{"Buoy.Mass": 50000}"#, r#"{"Buoy.Mass": 65000}"#, r#"{"rtol": 1e-7}"#].iter().enumerate() {
        let cfg = config(case);
        let mut alone = Simulation::new(&cfg).unwrap();
        let mut shared = Simulation::with_initial_states(&cfg, &Registry::builtin(), &cache).unwrap();
        assert_eq!(bits(alone.model().initial_state()), bits(shared.model().initial_state()), "{case}");
        if k == 0 {
            // Three lines, each relaxed from its given ends and then from its connections.
            kept = cache.len();
            assert!(kept >= 3, "{kept} shapes kept");
        } else {
            assert_eq!(cache.len(), kept, "{case}: the lines' shapes are reused, none added");
        }
        for sim in [&mut alone, &mut shared] {
            sim.set_output_times(Vec::new());
            sim.run_to(&mut ObserverSet::new(), 5.0).unwrap();
        }
        assert_eq!(bits(alone.state().values()), bits(shared.state().values()), "{case}");
        assert_eq!(alone.stats(), shared.stats(), "{case}");
    }
    // A case that changes a line computes that line's own shape.
    let cfg = config(r#"{"BuoyLine0.Length": 205}"#);
    let shared = Simulation::with_initial_states(&cfg, &Registry::builtin(), &cache).unwrap();
    assert!(cache.len() > kept, "a longer line has a shape of its own");
    let alone = Simulation::new(&cfg).unwrap();
    assert_eq!(bits(alone.model().initial_state()), bits(shared.model().initial_state()));
    let default = Simulation::new(&config("{}")).unwrap();
    assert_ne!(bits(default.model().initial_state()), bits(shared.model().initial_state()));
}
