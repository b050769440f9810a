//! The stored inputs of the fuzz targets (`fuzz/regressions/<target>/`), replayed through
//! the same entry points (`fhsim::fuzz_entry`) by a plain `cargo test`, each against the
//! outcome recorded for it in [`EXPECTED`]. Two kinds of input are stored: seeds (files
//! named `seed-…`), typical inputs the fuzzer starts from; and every input that broke a
//! target, which must now give the outcome of the fixed code. Every file has exactly one
//! entry, and every entry a file.

use std::path::PathBuf;

use fhsim::fuzz_entry::{self, Outcome};

/// `(target, file, expected outcome)`. The outcome is written as
///
/// - `rejected LINE:COL TEXT`: the first error is at LINE:COL and its message contains TEXT;
/// - `accepted` (`xml`), `times N` (`time_list`), `planned N` (`sweep`, N points),
///   `components N` (`components`);
/// - `evaluated CHECKED SKIPPED` (`expression`: Jacobian entries compared with differences,
///   and left out);
/// - `reached T` (`run`: reached TEnd = T) or `failed TEXT` (the integrator's reason
///   contains TEXT);
/// - `skipped TEXT`: not tried, for the reason containing TEXT.
const EXPECTED: &[(&str, &str, &str)] = &[
    // xml
    ("xml", "seed-quickstart.xml", "accepted"),
    ("xml", "seed-unclosed.xml", "rejected 6:3 malformed XML: ill-formed document: expected `</Lib>`"),
    // 10⁶ nested elements overflowed the stack (the recursive clean-up of the tree) before
    // the nesting limit; this is the deepest nesting that fits in MAX_INPUT.
    ("xml", "nested-elements.xml", "rejected 1:392 elements are nested more than 128 deep"),
    // A `TOutput` step of 1e-300 allocated without bound before the cap of 10⁷ times.
    ("xml", "toutput-step-1e-300.xml", "rejected 20:54 TOutput gives more than 10000000 output times"),
    // time_list
    ("time_list", "seed-range", "times 101"),
    ("time_list", "seed-degenerate", "rejected 1:1 the step must be > 0"),
    // The same unbounded allocation, through the time-list grammar alone.
    ("time_list", "step-1e-300", "rejected 1:1 more than 10000 output times"),
    // A range just under the input files' cap of 10⁷ times: ranges like it made the target
    // expand millions of times per run (about 600 runs a second) until it got a cap of its
    // own.
    ("time_list", "range-of-nine-million", "rejected 1:1 more than 10000 output times"),
    // A range shorter than its step gave its end instead of its start (`0:1e10:1e-3` gave
    // 0.001, not 0).
    ("time_list", "range-shorter-than-step", "times 1"),
    // expression
    ("expression", "seed-mixed", "evaluated 7 2"),
    ("expression", "seed-nan", "evaluated 3 3"),
    // 10⁶ nested parentheses overflowed the stack of the recursive-descent parser before
    // the nesting limit; this is the deepest nesting that fits in MAX_INPUT.
    ("expression", "nested-parentheses", "rejected 1:201 expression nested more than 200 levels deep"),
    // A newline inside an expression broke the target when it wrapped the expression in an
    // XML attribute, whose value reads the newline as a space: the error was placed on the
    // attribute's first line, past its end (the `run` inputs below keep that case). The
    // target now builds the object from the text itself, where the error is on line 2.
    ("expression", "newline-in-expression", "rejected 2:1 unexpected character '@' at character 5"),
    // Rates whose floating-point values are not the exact function's: a large intermediate
    // cancels (2^38, y^82, y^83 beside smaller terms) or a sine's argument is far beyond its
    // precision (y^45). Their differences measure rounding, and the Jacobian, right, was
    // reported wrong until the check bounded the rate's rounding.
    ("expression", "cancellation-through-2-pow-38", "evaluated 3 6"),
    ("expression", "absorbed-by-y-pow-82", "evaluated 3 6"),
    ("expression", "absorbed-by-y-pow-83", "evaluated 3 6"),
    ("expression", "sin-of-y-pow-45", "evaluated 4 5"),
    // A sine whose argument turns 10¹⁶ times within a step, beside a smooth term: the
    // differences agreed on the smooth term's slope.
    ("expression", "sin-of-y-pow-45-beside-y-pow-22", "evaluated 4 5"),
    // A lone carriage return before the error: it was counted as a line break, and the
    // error placed on a line the input does not have.
    ("expression", "carriage-return-before-error", "rejected 1:2 unexpected character '''"),
    // run
    ("run", "seed-vdp.xml", "failed too much work"),
    ("run", "seed-robertson-dirk.xml", "reached 40000000000"),
    ("run", "seed-quickstart.xml", "reached 10"),
    ("run", "seed-arenstorf-erk.xml", "failed too much work: 500 steps"),
    ("run", "seed-moored-buoy.xml", "reached 60"),
    ("run", "seed-cable-ring.xml", "reached 20"),
    // `Segments="1000000000000"` aborted on allocation while the cable was built.
    ("run", "cable-1e12-segments.xml", "rejected 6:62 parameter 'Segments' must be at most 100000"),
    // 10⁶ segments took 2.7 GB and 25 s to assemble, over the fuzzer's 2 GiB memory limit.
    ("run", "cable-1e6-segments.xml", "rejected 6:62 parameter 'Segments' must be at most 100000"),
    // The net-panel twin of the cable's: 10¹⁰ nodes.
    ("run", "net-panel-1e10-nodes.xml", "rejected 6:61 Rows·Cols must be at most 100000"),
    // The same through a whole input file.
    ("run", "newline-in-expression.xml", "rejected 2:1 unexpected character '@' at character 5"),
    // Character references for newlines (`&#10;`) inside an expression: the error was placed
    // three lines below the file's only line.
    ("run", "entity-newlines-in-expression.xml", "rejected 1:120 unexpected character '@' at character 4"),
    // sweep
    ("sweep", "empty", "rejected 1:1 EOF while parsing"),
    ("sweep", "seed-brusselator", "planned 12"),
    ("sweep", "seed-chain", "planned 12"),
    ("sweep", "seed-engine-extra", "rejected 0:0 <SundialsExtra> applies to the SUNDIALS methods"),
    ("sweep", "seed-escapes", "rejected 0:0 invalid value \"x\" for <StepControl MaxSteps>"),
    ("sweep", "seed-robertson", "planned 12"),
    ("sweep", "seed-vdp", "planned 12"),
    // A syntax error after characters of more than one byte: the column was serde_json's,
    // counted in bytes, past the line's end.
    ("sweep", "multibyte-before-error", "rejected 1:25 expected `,` or `}`"),
    // components
    ("components", "seed-jonswap", "components 30"),
    ("components", "seed-bad-value", "rejected 2:6 amplitude_m must be a finite number"),
    // checkpoint: a checkpoint of fuzz_entry::CHECKPOINT_MODEL at t = 0.7, its body alone,
    // and its first half. (Written by this fhsim version: a new version refuses the first.)
    ("checkpoint", "seed-two-masses", "checkpoint read and restored"),
    ("checkpoint", "seed-two-masses-body", "checkpoint restored"),
    ("checkpoint", "seed-truncated", "checkpoint refused: truncated"),
    // cases: the example of docs/ensembles.md, a Latin hypercube zipped with a uniform sample,
    // and a statistic that does not exist.
    ("cases", "seed-grid", "cases 80"),
    ("cases", "seed-lhs", "cases 20"),
    ("cases", "seed-bad-statistic", "rejected 1:61 \"p100\" is not a statistic"),
    // An empty file: serde_json's column 0 was passed on as the position.
    ("cases", "empty", "rejected 1:1 EOF while parsing"),
    // A range of 3·10³⁴ values: the count saturated on conversion and wrapped to no case.
    (
        "cases",
        "range-of-1e34-values",
        "rejected 1:11 \"Sea.Waves.Seed\": 3.3333333333333337e34 values, more than 1000000",
    ),
];

fn entry(target: &str) -> fn(&[u8]) -> Outcome {
    match target {
        "xml" => fuzz_entry::xml,
        "time_list" => fuzz_entry::time_list,
        "expression" => fuzz_entry::expression,
        "run" => fuzz_entry::run,
        "sweep" => fuzz_entry::sweep,
        "components" => fuzz_entry::components,
        "checkpoint" => fuzz_entry::checkpoint,
        "cases" => fuzz_entry::cases,
        _ => panic!("no fuzz target '{target}'"),
    }
}

/// Whether `outcome` is the one `expected` writes (see [`EXPECTED`]).
fn matches(outcome: &Outcome, expected: &str) -> bool {
    let (kind, rest) = expected.split_once(' ').unwrap_or((expected, ""));
    let number = |s: &str| s.parse::<usize>().ok();
    match (kind, outcome) {
        ("rejected", Outcome::Rejected { span, message }) => {
            let (at, text) = rest.split_once(' ').unwrap_or((rest, ""));
            at == span.to_string() && message.contains(text)
        }
        ("accepted", Outcome::Accepted) => rest.is_empty(),
        ("times", Outcome::Times(n)) => number(rest) == Some(*n),
        ("planned", Outcome::Planned(n)) => number(rest) == Some(*n),
        ("components", Outcome::Components(n)) => number(rest) == Some(*n),
        ("checkpoint", Outcome::Checkpoint(what)) => what.starts_with(rest),
        ("cases", Outcome::Cases(n)) => number(rest) == Some(*n),
        ("evaluated", Outcome::Evaluated { checked, skipped }) => {
            let (c, s) = rest.split_once(' ').unwrap_or((rest, ""));
            number(c) == Some(*checked) && number(s) == Some(*skipped)
        }
        ("reached", Outcome::Reached(t)) => rest.parse::<f64>().ok() == Some(*t),
        ("failed", Outcome::Failed { message, .. }) => message.contains(rest),
        ("skipped", Outcome::Skipped(why)) => why.contains(rest),
        _ => false,
    }
}

fn regressions() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions")
}

#[test]
fn every_stored_input_gives_its_recorded_outcome() {
    let mut wrong = Vec::new();
    for &(target, file, expected) in EXPECTED {
        let path = regressions().join(target).join(file);
        let data = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        // A broken invariant panics: caught, so that every input is reported.
        let got = match std::panic::catch_unwind(|| entry(target)(&data)) {
            Ok(outcome) if matches(&outcome, expected) => continue,
            Ok(outcome) => outcome.to_string(),
            Err(payload) => {
                let message = payload
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| payload.downcast_ref::<&str>().copied())
                    .unwrap_or("(no message)");
                format!("a panic: {message}")
            }
        };
        let got: String = got.chars().take(400).collect();
        wrong.push(format!("{target}/{file}: expected '{expected}', got '{got}'"));
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn every_stored_input_has_an_entry_and_every_target_its_inputs() {
    let targets = ["xml", "time_list", "expression", "run", "sweep", "components", "checkpoint", "cases"];
    let mut stored = Vec::new();
    for dir in std::fs::read_dir(regressions()).unwrap() {
        let dir = dir.unwrap();
        let target = dir.file_name().into_string().unwrap();
        if !dir.file_type().unwrap().is_dir() {
            continue;
        }
        assert!(targets.contains(&target.as_str()), "fuzz/regressions/{target}/ is no target's");
        for f in std::fs::read_dir(dir.path()).unwrap() {
            stored.push((target.clone(), f.unwrap().file_name().into_string().unwrap()));
        }
    }
    stored.sort();
    let mut listed: Vec<(String, String)> = EXPECTED.iter().map(|(t, f, _)| (t.to_string(), f.to_string())).collect();
    listed.sort();
    let before = listed.len();
    listed.dedup();
    assert_eq!(listed.len(), before, "an input listed twice in EXPECTED");
    assert_eq!(stored, listed, "the files under fuzz/regressions/ and the entries of EXPECTED differ");
    for t in targets {
        assert!(EXPECTED.iter().any(|(target, ..)| *target == t), "no stored input for the target {t}");
    }
}

/// The deepest inputs a fuzzer reaches cheaply are rejected with a clear error, not a stack
/// overflow: 10⁶ nested elements and a 10⁶-deep expression (beyond MAX_INPUT, so through
/// the library directly), and a 20,000-deep expression through the target.
#[test]
fn a_million_levels_of_nesting_are_an_error() {
    let deep_xml = format!("<Contents>{}{}</Contents>", "<a>".repeat(1_000_000), "</a>".repeat(1_000_000));
    let errors = fhsim::config::parse_str(&deep_xml).expect_err("too deep");
    assert!(errors.iter().any(|e| e.message.contains("nested more than")), "{errors:?}");
    let deep_expr = format!("{}x{}", "(".repeat(20_000), ")".repeat(20_000));
    match fuzz_entry::expression(deep_expr.as_bytes()) {
        Outcome::Rejected { message, .. } => assert!(message.contains("nested more than 200 levels deep"), "{message}"),
        other => panic!("a 20,000-deep expression: {other}"),
    }
    let deep_expr = format!("{}x{}", "(".repeat(1_000_000), ")".repeat(1_000_000));
    let xml = format!(
        r#"<Contents><OBJECTS><Lib LibName="base" SimObject="Equations" Name="e"><State Name="x" Initial="1" Rate="{deep_expr}"/></Lib></OBJECTS><SIMULATION><Timing TStart="0" TEnd="1"/><Integrator Method="BDF"/></SIMULATION></Contents>"#
    );
    let err = fhsim::Simulation::from_xml_str(&xml).expect_err("too deep");
    assert!(err.to_string().contains("nested more than 200 levels deep"), "{err}");
}

/// The matcher of [`EXPECTED`] tells outcomes apart: each kind of outcome matches its own
/// line only, and a wrong position, count or text does not match.
#[test]
fn the_outcome_matcher_rejects_what_differs() {
    let rejected =
        Outcome::Rejected { span: fhsim::config::Span { line: 3, col: 14 }, message: "unknown attribute 'X'".into() };
    assert!(matches(&rejected, "rejected 3:14 unknown attribute"));
    assert!(!matches(&rejected, "rejected 3:15 unknown attribute"));
    assert!(!matches(&rejected, "rejected 3:14 unknown element"));
    assert!(!matches(&rejected, "accepted"));
    assert!(matches(&Outcome::Times(101), "times 101"));
    assert!(!matches(&Outcome::Times(100), "times 101"));
    let evaluated = Outcome::Evaluated { checked: 9, skipped: 1 };
    assert!(matches(&evaluated, "evaluated 9 1") && !matches(&evaluated, "evaluated 9 0"));
    assert!(matches(&Outcome::Reached(1.0), "reached 1") && !matches(&Outcome::Reached(1.5), "reached 1"));
    let failed = Outcome::Failed { t: 0.5, message: "too much work: 500 steps".into() };
    assert!(matches(&failed, "failed too much work") && !matches(&failed, "reached 0.5"));
    assert!(matches(&Outcome::Accepted, "accepted") && !matches(&Outcome::Accepted, "times 0"));
}
