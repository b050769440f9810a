//! `fhsim compare` end to end: its counters against `fhsim run --stats` of the same
//! configurations written out by hand, failed points, sweep errors, and the SVG plot.

mod common;

use common::{fhsim, root, temp_dir};

use serde_json::Value;
use std::path::{Path, PathBuf};

fn robertson() -> PathBuf {
    root().join("fixtures/bdf/robertson.xml")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The Robertson fixture with its `<Integrator>` element replaced by `integrator`.
fn robertson_with(integrator: &str) -> String {
    let text = common::fixture("bdf/robertson.xml");
    let start = text.find("<Integrator").unwrap();
    let end = text.find("</Integrator>").unwrap() + "</Integrator>".len();
    format!("{}{integrator}{}", &text[..start], &text[end..])
}

/// Runs a comparison, asserting exit 0; returns the JSON document and stdout.
fn compare(sweep: &str, dir: &Path, extra: &[&str]) -> (Value, String) {
    let sweep_path = dir.join("sweep.json");
    std::fs::write(&sweep_path, sweep).unwrap();
    let json = dir.join("out.json");
    let mut args: Vec<String> = vec!["compare".into(), s(&robertson()).into(), "--sweep".into(), s(&sweep_path).into()];
    args.extend(["--json".into(), s(&json).into(), "--repeats".into(), "2".into(), "--quiet".into()]);
    args.extend(extra.iter().map(|a| a.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = fhsim(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {stderr}");
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (doc, String::from_utf8(out.stdout).unwrap())
}

const TOLERANCES: [(&str, &str); 3] = [("1e-4", "1e-8"), ("1e-6", "1e-10"), ("1e-8", "1e-12")];

#[test]
fn counters_equal_those_of_fhsim_run_and_accuracy_improves_with_tolerance() {
    let dir = temp_dir("counters");
    let sweep = r#"{"rtol": [1e-4, 1e-6, 1e-8], "atol": [1e-8, 1e-10, 1e-12],
      "setups": [
        {"name": "BDF dense", "method": "BDF", "linear_solver": "DENSE", "jacobian": "dense"},
        {"name": "BDF order 2", "method": "BDF", "extra": {"CVodeSetMaxOrd": 2}},
        {"name": "DIRK", "method": "DIRK", "extra": {"ARKodeSetTableNum": "ARKODE_ESDIRK436L2SA_6_3_4"}}]}"#;
    let csv = dir.join("out.csv");
    let jsonl = dir.join("out.jsonl");
    let (doc, table) = compare(sweep, &dir, &["--csv", s(&csv), "--jsonl", s(&jsonl)]);
    let runs = doc["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 9);
    // The same configurations, written as `fhsim run` input by hand.
    let integrators = |rtol: &str, atol: &str| {
        let tol = format!(r#"<Tolerances RelTol="{rtol}" AbsTol="{atol}"/>"#);
        let jl = r#"<Jacobian Type="dense"/><LinearSolver Type="DENSE"/>"#;
        [
            format!(
                r#"<Integrator Method="BDF">{jl}{tol}<SundialsExtra CVodeSetMaxNumSteps="100000000"/></Integrator>"#
            ),
            format!(
                r#"<Integrator Method="BDF">{jl}{tol}<SundialsExtra CVodeSetMaxNumSteps="100000000" CVodeSetMaxOrd="2"/></Integrator>"#
            ),
            format!(
                r#"<Integrator Method="DIRK">{jl}{tol}<SundialsExtra ARKodeSetTableNum="ARKODE_ESDIRK436L2SA_6_3_4"/></Integrator>"#
            ),
        ]
    };
    let keys = [
        "steps",
        "step_attempts",
        "rhs_evals",
        "jac_evals",
        "lin_setups",
        "newton_iters",
        "newton_conv_fails",
        "err_test_fails",
    ];
    for (setup, name) in ["BDF dense", "BDF order 2", "DIRK"].iter().enumerate() {
        for (rtol, atol) in TOLERANCES {
            let input = dir.join(format!("{setup}-{rtol}.xml"));
            std::fs::write(&input, robertson_with(&integrators(rtol, atol)[setup])).unwrap();
            let stats = dir.join("stats.json");
            let out = common::run_command(&input, &dir, &stats).output().unwrap();
            assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
            let stats: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
            let r: f64 = rtol.parse().unwrap();
            let row = runs.iter().find(|p| p["setup"] == *name && p["rtol"].as_f64() == Some(r)).unwrap();
            assert_eq!(row["status"], "ok");
            assert!(row["steps"].as_u64().unwrap() > 0);
            for k in keys {
                assert_eq!(row[k], stats[k], "{name} at rtol {rtol}: {k}");
            }
        }
    }
    // Accuracy improves with tolerance: the reference error of the tightest BDF point is
    // far below the loosest's.
    let bdf: Vec<f64> =
        runs.iter().filter(|p| p["setup"] == "BDF dense").map(|p| p["error"].as_f64().unwrap()).collect();
    assert!(bdf[2] < bdf[0] / 100.0, "{bdf:?}");
    // The table has a row per point; the CSV and the JSONL carry the same records.
    assert_eq!(table.lines().count(), 2 + 9, "{table}");
    let csv = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let json_keys: Vec<&str> = runs[0].as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(header, json_keys);
    assert_eq!(csv.lines().count(), 10);
    let lines: Vec<Value> =
        std::fs::read_to_string(&jsonl).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 9);
    assert_eq!(lines[4]["steps"], runs[4]["steps"]);
    for key in [
        "setup",
        "rtol",
        "atol",
        "dt",
        "status",
        "t_reached",
        "error",
        "metric",
        "mescd",
        "time_min_s",
        "time_median_s",
        "time_max_s",
        "repeats",
    ] {
        assert!(runs[0].get(key).is_some(), "runs[] lacks {key}");
    }
    assert_eq!(runs[0]["repeats"], 2);
    assert!(runs[0]["time_min_s"].as_f64().unwrap() <= runs[0]["time_max_s"].as_f64().unwrap());
    let meta = &doc["meta"];
    assert_eq!(meta["reference"]["method"], "BDF");
    assert_eq!(meta["reference"]["rtol"], 1e-12);
    assert_eq!(meta["fhsim_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(meta["model_hash_fnv1a64"].as_str().unwrap().len(), 16);
}

#[test]
fn a_failing_point_is_a_row_and_the_others_complete() {
    let dir = temp_dir("failing");
    let sweep = r#"{"rtol": [1e-4, 1e-6], "atol": [1e-8, 1e-10],
      "setups": [
        {"name": "starved", "method": "BDF", "extra": {"CVodeSetMaxNumSteps": 20}},
        {"name": "BDF", "method": "BDF"}]}"#;
    let (doc, table) = compare(sweep, &dir, &[]);
    let runs = doc["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for r in &runs[..2] {
        assert_eq!(r["status"], "failed");
        assert_eq!(r["steps"], 20);
        assert!(r["t_reached"].as_f64().unwrap() < 4e10);
        assert!(r["failure"].as_str().unwrap().contains("20 steps"), "{}", r["failure"]);
        assert!(r["error"].is_null());
    }
    for r in &runs[2..] {
        assert_eq!(r["status"], "ok");
        assert_eq!(r["t_reached"], 4e10);
    }
    assert!(table.contains("| starved | 1e-4 | 1e-8 | failed at t = "), "{table}");
}

#[test]
fn sweep_errors_exit_2_naming_the_key_or_the_setup() {
    let dir = temp_dir("errors");
    let run = |sweep: &str| {
        let p = dir.join("bad.json");
        std::fs::write(&p, sweep).unwrap();
        let out = fhsim(&["compare", s(&robertson()), "--sweep", s(&p)]);
        assert_eq!(out.status.code(), Some(2));
        String::from_utf8(out.stderr).unwrap().replace(s(&p), "SWEEP")
    };
    let e =
        run("{\"rtol\": [1e-4], \"atol\": [1e-8],\n  \"setups\": [{\"name\": \"a\", \"lienar_solver\": \"DENSE\"}]}");
    assert!(e.starts_with("error: SWEEP:2:28: unknown field `lienar_solver`, expected one of"), "{e}");
    let e = run(r#"{"rtol": [1e-4], "atol": [1e-8], "colour": "red", "setups": []}"#);
    assert!(e.starts_with("error: SWEEP:1:34: unknown field `colour`"), "{e}");
    // An invalid combination, reported as `fhsim run` reports it, naming the setup.
    let e = run(
        r#"{"rtol": [1e-4], "atol": [1e-8], "setups": [{"name": "mixed", "jacobian": "sparse", "linear_solver": "DENSE"}]}"#,
    );
    assert!(
        e.starts_with(r#"error: SWEEP:1:54: setup "mixed": invalid combination <Jacobian Type="sparse"> with <LinearSolver Type="DENSE">"#),
        "{e}"
    );
    let e = run(r#"{"rtol": [1e-4], "atol": [1e-8], "setups": [{"name": "x", "method": "RK4"}]}"#);
    assert!(e.starts_with(r#"error: SWEEP:1:54: setup "x": invalid value "RK4" for <Integrator Method>"#), "{e}");
    let e = run(r#"{"rtol": [1e-4], "atol": [1e-8], "setups": [{"name": "be", "method": "BackwardEuler_i"}]}"#);
    assert!(e.contains(r#"setup "be": Method "BackwardEuler_i" takes fixed steps: give "dts""#), "{e}");
}

/// The plot: well-formed XML, one coloured line per setup, each named in the legend.
#[test]
fn svg_is_well_formed_with_one_series_per_setup() {
    use quick_xml::events::Event;
    let dir = temp_dir("svg");
    let sweep = r#"{"rtol": [1e-4, 1e-6, 1e-8], "atol": [1e-8, 1e-10, 1e-12],
      "setups": [
        {"name": "BDF", "method": "BDF"},
        {"name": "BDF order 2", "method": "BDF", "extra": {"CVodeSetMaxOrd": 2}},
        {"name": "SDIRK2", "method": "DIRK", "extra": {"ARKodeSetTableNum": "ARKODE_SDIRK_2_1_2", "ARKodeSetMaxNumSteps": 20000}}]}"#;
    let svg = dir.join("wp.svg");
    compare(sweep, &dir, &["--svg", s(&svg)]);
    let text = std::fs::read_to_string(&svg).unwrap();
    let mut reader = quick_xml::Reader::from_str(&text);
    let (mut strokes, mut texts, mut depth, mut root) = (std::collections::BTreeMap::new(), String::new(), 0i32, None);
    let mut in_text = false;
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Start(e) | Event::Empty(e) if e.name().as_ref() == "polyline" => {
                let stroke = e.try_get_attribute("stroke").unwrap().unwrap().value.to_string();
                *strokes.entry(stroke).or_insert(0) += 1;
            }
            Event::Start(e) => {
                root.get_or_insert_with(|| e.name().as_ref().to_string());
                in_text = e.name().as_ref() == "text";
                depth += 1;
            }
            Event::End(_) => {
                in_text = false;
                depth -= 1;
            }
            Event::Text(t) if in_text => texts.push_str(&t),
            Event::Eof => break,
            _ => {}
        }
    }
    assert_eq!((root.as_deref(), depth), (Some("svg"), 0));
    strokes.remove("#000000");
    // Each setup: its line and its legend sample, in its own colour.
    assert_eq!(strokes.len(), 3, "{strokes:?}");
    assert!(strokes.values().all(|&n| n == 2), "{strokes:?}");
    for name in ["BDF", "BDF order 2", "SDIRK2"] {
        assert!(texts.contains(name), "legend lacks {name}");
    }
    // SDIRK2 at 1e-8 runs out of steps: listed under the plot, not drawn.
    assert!(texts.contains("not plotted: SDIRK2 at rtol 1e-8 (failed)"), "{texts}");
}

/// A reference file (written by `fhsim run` at the default reference settings) gives the
/// very errors the reference run gives.
#[test]
fn a_reference_file_gives_the_errors_of_the_reference_run() {
    let dir = temp_dir("reffile");
    let tight = robertson_with(
        r#"<Integrator Method="BDF"><Jacobian Type="dense"/><LinearSolver Type="DENSE"/><Tolerances RelTol="1e-12" AbsTol="1e-14"/><SundialsExtra CVodeSetMaxNumSteps="100000000"/></Integrator>"#,
    );
    let input = dir.join("tight.xml");
    std::fs::write(&input, tight).unwrap();
    let out = common::run_command(&input, &dir, &dir.join("stats.json")).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    std::fs::rename(dir.join("robertson.csv"), dir.join("reference.csv")).unwrap();
    let setups = r#""setups": [{"name": "BDF"}, {"name": "DIRK", "method": "DIRK"}]"#;
    let (by_run, _) = compare(&format!(r#"{{"rtol": [1e-5], "atol": [1e-9], {setups}}}"#), &dir, &[]);
    let (by_file, _) = compare(
        &format!(r#"{{"rtol": [1e-5], "atol": [1e-9], "reference": {{"file": "reference.csv"}}, {setups}}}"#),
        &dir,
        &[],
    );
    for k in 0..2 {
        for key in ["error", "l2", "linf", "mescd", "scd"] {
            assert_eq!(by_run["runs"][k][key], by_file["runs"][k][key], "{key}");
        }
        assert!(by_run["runs"][k]["error"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(by_file["meta"]["reference"]["file"], "reference.csv");
}

/// The showcase sweeps of `fixtures/compare/` are valid against their models.
#[test]
fn showcase_sweeps_plan() {
    use fhsim::compare::{Model, Plan, Sweep};
    for (model, sweep, points) in [
        ("bdf/robertson.xml", "compare/robertson.json", 12),
        ("bdf/vdp1000.xml", "compare/vdp.json", 12),
        ("bdf/brusselator1d.xml", "compare/brusselator.json", 12),
        ("topology/chain12.xml", "compare/chain.json", 12),
    ] {
        let model = Model::parse(&common::fixture(model)).unwrap();
        let sweep = Sweep::parse(&common::fixture(sweep)).unwrap();
        let plan = Plan::new(&model, &sweep).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(plan.points().len(), points);
        assert!(plan.warnings().is_empty(), "{:?}", plan.warnings());
    }
}
