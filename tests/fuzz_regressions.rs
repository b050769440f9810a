//! Every input that ever broke a fuzz target (`fuzz/regressions/<target>/`, minimized with
//! `cargo fuzz tmin`) and a few seeds, replayed through the same entry points
//! (`fhsim::fuzz_entry`) by a plain `cargo test`.

use std::path::PathBuf;

fn replay(target: &str, entry: fn(&[u8])) -> usize {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions").join(target);
    let entries = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let mut n = 0;
    for e in entries {
        let p = e.unwrap().path();
        let data = std::fs::read(&p).unwrap();
        entry(&data);
        n += 1;
    }
    n
}

#[test]
fn the_regression_corpus_replays_cleanly() {
    let total = replay("xml", fhsim::fuzz_entry::xml)
        + replay("time_list", fhsim::fuzz_entry::time_list)
        + replay("expression", fhsim::fuzz_entry::expression)
        + replay("run", fhsim::fuzz_entry::run)
        + replay("sweep", fhsim::fuzz_entry::sweep);
    assert!(total >= 8, "only {total} regression inputs");
}

/// The deepest inputs a fuzzer reaches cheaply are rejected with a clear error, not a stack
/// overflow: 10⁶ nested elements and a 10⁶-deep expression.
#[test]
fn a_million_levels_of_nesting_are_an_error() {
    let deep_xml = format!("<Contents>{}{}</Contents>", "<a>".repeat(1_000_000), "</a>".repeat(1_000_000));
    let errors = fhsim::config::parse_str(&deep_xml).expect_err("too deep");
    assert!(errors.iter().any(|e| e.message.contains("nested more than")), "{errors:?}");
    fhsim::fuzz_entry::xml(deep_xml.as_bytes());
    let deep_expr = format!("{}x{}", "(".repeat(1_000_000), ")".repeat(1_000_000));
    fhsim::fuzz_entry::expression(&deep_expr.as_bytes()[..fhsim::fuzz_entry::MAX_INPUT.min(deep_expr.len())]);
    let deep_expr = format!("{}x{}", "(".repeat(20_000), ")".repeat(20_000));
    fhsim::fuzz_entry::expression(deep_expr.as_bytes());
}
