//! Numerical faults end to end, through the `fhsim` binary: a singular Newton matrix (under
//! every Engine solver and every sparse ordering), an iterative solver that does not
//! converge, and a Jacobian that stays non-finite. Each gives a clean failure — exit 1, the
//! time reached, the reason, a hint naming what to change — never a panic, and each keeps
//! the CSV written up to the failure and writes the statistics with the failure.

mod common;

use std::path::PathBuf;

struct Failed {
    stderr: String,
    csv: String,
    stats: serde_json::Value,
}

/// Run `xml` (whose observer writes `out.csv`) and expect a solver failure.
fn run_failing(name: &str, xml: &str) -> Failed {
    let dir = std::env::temp_dir().join(format!("fhsim-faults-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file: PathBuf = dir.join(format!("{name}.xml"));
    std::fs::write(&file, xml).unwrap();
    let stats = dir.join("stats.json");
    let out = common::run_command(&file, &dir, &stats).output().expect("run fhsim");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
    assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    let csv = std::fs::read_to_string(dir.join("out.csv")).unwrap_or_else(|e| panic!("{name}: out.csv: {e}"));
    let stats = serde_json::from_str(&std::fs::read_to_string(&stats).expect("stats written")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    Failed { stderr, csv, stats }
}

/// x' = 100 x under BackwardEuler_i with h = 0.01: I − hJ = 1 − 1 = 0, exactly singular, and
/// StepMin = FixedStep leaves no smaller step to try.
fn singular(linear_solver: &str) -> String {
    format!(
        r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="E">
      <State Name="a" Initial="1" Rate="100*a"/>
      <State Name="b" Initial="2" Rate="100*b"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="1"/>
    <Integrator Method="BackwardEuler_i">
      <LinearSolver {linear_solver}/>
      <StepControl FixedStep="0.01" StepMin="0.01"/>
    </Integrator>
  </SIMULATION>
  <OBSERVERS>
    <Observer Type="Csv" File="out.csv" TOutput="0:0.5:1" States="all"/>
  </OBSERVERS>
</Contents>"#
    )
}

#[test]
fn a_singular_newton_matrix_fails_cleanly_under_every_engine_solver_and_ordering() {
    for ls in [
        r#"Type="dense""#,
        r#"Type="band""#,
        r#"Type="sparse" Ordering="nd""#,
        r#"Type="sparse" Ordering="colamd""#,
        r#"Type="sparse" Ordering="natural""#,
        r#"Type="iterative""#,
        r#"Type="iterative_gmres""#,
        r#"Type="block_tridiagonal""#,
        r#"Type="near_tridiagonal""#,
        r#"Type="component""#,
    ] {
        let f = run_failing("singular", &singular(ls));
        assert!(f.stderr.contains("integration failed at t = 0: linear solver failure: "), "{ls}: {}", f.stderr);
        assert!(f.stderr.contains("matrix is numerically singular (pivot 0e0 at row 0)"), "{ls}: {}", f.stderr);
        assert!(f.stderr.contains("hint: the Newton matrix I − γJ is singular at this step"), "{ls}: {}", f.stderr);
        // The output up to the failure: the header and the initial state.
        assert_eq!(f.csv, "Time,E.a,E.b\n0,1,2\n", "{ls}");
        assert_eq!(f.stats["status"], "failed", "{ls}");
        assert_eq!(f.stats["t_final"], 0.0, "{ls}");
        assert!(f.stats["failure"].as_str().unwrap().contains("numerically singular"), "{ls}");
    }
}

#[test]
fn an_iterative_solver_that_does_not_converge_fails_cleanly() {
    // A fully coupled, well-conditioned system (I − hJ far from singular), an ILUT that
    // drops everything off the diagonal, and one iteration at 1e-14: both Krylov solvers
    // stop short.
    for ty in ["iterative", "iterative_gmres"] {
        let xml = singular(&format!(r#"Type="{ty}" MaxIter="1" Tol="1e-14" DropTol="0.99" FillFactor="1""#))
            .replace(r#"Rate="100*a""#, r#"Rate="-30*a + 20*b""#)
            .replace(r#"Rate="100*b""#, r#"Rate="10*a - 50*b""#);
        let f = run_failing("krylov", &xml);
        assert!(f.stderr.contains("no convergence after 1 iterations"), "{ty}: {}", f.stderr);
        assert!(f.stderr.contains("hint: the iterative solver did not converge: raise <LinearSolver MaxIter>"), "{ty}");
        assert_eq!(f.csv, "Time,E.a,E.b\n0,1,2\n", "{ty}");
        assert_eq!(f.stats["status"], "failed");
    }
}

#[test]
fn a_persistently_non_finite_jacobian_fails_naming_object_state_and_time() {
    // d(−√x)/dx = −∞ at x = 0, where the solution stays: every Jacobian evaluation is
    // non-finite, each is recovered from by a step cut until the method gives up.
    let xml = r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="E">
      <State Name="y" Initial="1" Rate="-y"/>
      <State Name="x" Initial="0" Rate="-sqrt(x)"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="1"/>
    METHOD
  </SIMULATION>
  <OBSERVERS>
    <Observer Type="Csv" File="out.csv" TOutput="0:0.5:1" States="all"/>
  </OBSERVERS>
</Contents>"#;
    for method in [
        r#"<Integrator Method="BDF"><Jacobian Type="dense"/><LinearSolver Type="DENSE"/></Integrator>"#,
        r#"<Integrator Method="DIRK"><Jacobian Type="dense"/><LinearSolver Type="DENSE"/></Integrator>"#,
        r#"<Integrator Method="BackwardEuler_i"><StepControl FixedStep="0.01"/></Integrator>"#,
    ] {
        let f = run_failing("jacobian", &xml.replace("METHOD", method));
        assert!(
            f.stderr.contains("the model produced a non-finite value and the failure is unrecoverable: the Jacobian of 'E' is not finite at t = "),
            "{method}: {}",
            f.stderr
        );
        assert!(f.stderr.contains("(in the row of state E.x)"), "{method}: {}", f.stderr);
        assert!(f.stderr.contains("hint: the model produced NaN or Inf"), "{method}");
        assert_eq!(f.csv, "Time,E.y,E.x\n0,1,0\n", "{method}");
        assert_eq!(f.stats["status"], "failed");
        // The step was cut first (recoverable), then the method gave up.
        assert!(f.stats["newton_conv_fails"].as_u64().unwrap() >= 2, "{method}: {}", f.stats);
    }
}
