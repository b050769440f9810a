//! BackwardEuler_i on a linear system x' = A x reproduces x_{n+1} = (I − hA)⁻¹ x_n.

mod common;

const A: [[f64; 3]; 3] = [[-2.0, 1.0, 0.0], [1.0, -3.0, 0.5], [0.2, 0.0, -1.0]];

fn input(h: f64, t_end: f64) -> String {
    format!(
        r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="lin">
      <State Name="x1" Initial="1" Rate="-2*x1 + x2"/>
      <State Name="x2" Initial="-0.5" Rate="x1 - 3*x2 + 0.5*x3"/>
      <State Name="x3" Initial="2" Rate="0.2*x1 - x3"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="{t_end}"/>
    <Integrator Method="BackwardEuler_i">
      <LinearSolver Type="dense"/>
      <StepControl FixedStep="{h}"/>
    </Integrator>
  </SIMULATION>
</Contents>
"#
    )
}

#[test]
fn linear_recurrence_to_1e_12() {
    let h = 0.1;
    let n_steps = 20;
    let times: Vec<f64> = (0..=n_steps).map(|k| k as f64 * h).collect();
    let (sim, out) = common::run_recorded(&input(h, n_steps as f64 * h), times);
    assert_eq!(out.len(), n_steps + 1);
    assert_eq!(sim.stats().steps, n_steps as u64);
    let m: Vec<Vec<f64>> =
        (0..3).map(|i| (0..3).map(|j| if i == j { 1.0 } else { 0.0 } - h * A[i][j]).collect()).collect();
    let mut x = vec![1.0, -0.5, 2.0];
    for (k, (t, got)) in out.iter().enumerate() {
        assert!((t - k as f64 * h).abs() < 1e-12);
        for i in 0..3 {
            let rel = (got[i] - x[i]).abs() / x[i].abs().max(1e-300);
            assert!(rel < 1e-12, "step {k}, x{i}: {} vs {} (rel {rel:e})", got[i], x[i]);
        }
        x = common::gauss_solve(m.clone(), x);
    }
}

/// x_{n+1} = (I − hA)⁻¹ x_n.
fn be_step(h: f64, x: Vec<f64>) -> Vec<f64> {
    let m: Vec<Vec<f64>> =
        (0..3).map(|i| (0..3).map(|j| if i == j { 1.0 } else { 0.0 } - h * A[i][j]).collect()).collect();
    common::gauss_solve(m, x)
}

#[test]
fn output_times_inside_a_step_are_its_linear_interpolant() {
    // FixedStep 0.3 with outputs every 0.25: the steps stay 0.3 (the last one ends on TEnd,
    // 0.1) and each output is the interpolant of the step it falls in.
    let (sim, out) = common::run_recorded(&input(0.3, 1.0), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
    assert_eq!(sim.stats().steps, 4);
    let x0 = vec![1.0, -0.5, 2.0];
    let x1 = be_step(0.3, x0.clone());
    let x2 = be_step(0.3, x1.clone());
    let x3 = be_step(0.3, x2.clone());
    let x4 = be_step(0.1, x3.clone());
    let lerp = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> { a.iter().zip(b).map(|(a, b)| a + s * (b - a)).collect() };
    let expected = [
        (0.0, x0.clone()),
        (0.25, lerp(&x0, &x1, 0.25 / 0.3)),
        (0.5, lerp(&x1, &x2, (0.5 - 0.3) / 0.3)),
        (0.75, lerp(&x2, &x3, (0.75 - 0.6) / 0.3)),
        (1.0, x4),
    ];
    assert_eq!(out.len(), expected.len());
    for ((t, got), (te, want)) in out.iter().zip(&expected) {
        assert_eq!(t, te);
        for i in 0..3 {
            assert!(
                (got[i] - want[i]).abs() < 1e-12 * want[i].abs().max(1.0),
                "t = {t}, x{i}: {} vs {}",
                got[i],
                want[i]
            );
        }
    }
}
