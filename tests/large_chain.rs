//! A chain of 10,000 masses (60,000 states) runs with `block_tridiagonal` in a few hundred MB:
//! no N×N matrix is ever allocated (the dense Jacobian bypass). Alone in its test binary so
//! that the peak memory measured is this run's.

mod common;

fn chain_input(n: usize) -> String {
    let mut s = String::from("<Contents><OBJECTS>\n");
    for i in 1..=n {
        s += &format!("<Lib LibName=\"base\" SimObject=\"Body/Mass\" Name=\"M{i}\" Mass=\"1\"/>\n");
        s += &format!("<Lib LibName=\"base\" SimObject=\"Spring\" Name=\"S{i}\" Stiffness=\"100\" Damping=\"2\" RestLength=\"1\"/>\n");
    }
    s += "</OBJECTS><INTERCONNECTIONS>\n";
    for i in 1..=n {
        let (pa, va) = if i == 1 {
            ("0,0,0".into(), "0,0,0".into())
        } else {
            (format!("M{}.Pos", i - 1), format!("M{}.Vel", i - 1))
        };
        s += &format!(
            "<Connection S{i}.PosA=\"{pa}\" S{i}.VelA=\"{va}\" S{i}.PosB=\"M{i}.Pos\" S{i}.VelB=\"M{i}.Vel\"/>\n"
        );
        let below = if i < n { format!(" + S{}.ForceA", i + 1) } else { String::new() };
        s += &format!("<Connection M{i}.Force=\"S{i}.ForceB{below}\"/>\n");
    }
    s += "</INTERCONNECTIONS><INITIALIZATION>\n";
    for i in 1..=n {
        s += &format!("<InitialCondition M{i}.Pos=\"{},0,{i}\"/>\n", 0.1 * i as f64);
    }
    s += "</INITIALIZATION><SIMULATION><Timing TStart=\"0\" TEnd=\"0.05\"/>\
          <Integrator Method=\"BackwardEuler_i\"><LinearSolver Type=\"block_tridiagonal\"/>\
          <StepControl FixedStep=\"0.01\"/></Integrator></SIMULATION></Contents>";
    s
}

/// Peak resident memory of this process in MB, from Linux's `/proc/self/status`; a
/// missing or unreadable entry fails the test rather than skipping the memory check.
#[cfg(target_os = "linux")]
fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).expect("VmHWM in /proc/self/status");
    let kb: f64 = line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("VmHWM value in kB");
    kb / 1024.0
}

#[test]
fn ten_thousand_masses_with_block_tridiagonal() {
    let n = 10_000;
    let (sim, out) = common::run_recorded(&chain_input(n), vec![0.0, 0.05]);
    assert_eq!(sim.info().n_states, 6 * n);
    assert_eq!(sim.info().linear_solver, "block_tridiagonal");
    assert_eq!(sim.stats().steps, 5);
    // The top mass is pulled up by its spring (stretched to 1.005 by the initial 0.1 m
    // offset) and down by gravity; everything stays finite and moves.
    let x = &out[1].1;
    assert!(x.iter().all(|v| v.is_finite()));
    // A dense 60,000² Jacobian alone would need 28.8 GB.
    #[cfg(target_os = "linux")]
    {
        let mb = peak_rss_mb();
        assert!(mb < 500.0, "peak memory {mb:.0} MB");
    }
}
