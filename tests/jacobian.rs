//! Assembled Jacobians against central differences of the whole right-hand side, and the
//! assembled sparsity against the structurally non-zero entries.

mod common;

use fhsim::integrate::{JacobianStorage, OdeSystem};
use fhsim::model::Model;
use fhsim::simulation::build_model;

/// Central differences of the model's rhs, dense (row-major n×n).
fn fd_jacobian(model: &mut Model, t: f64, x: &[f64]) -> Vec<Vec<f64>> {
    let n = x.len();
    let mut j = vec![vec![0.0; n]; n];
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut xp = x.to_vec();
    for c in 0..n {
        let h = f64::EPSILON.cbrt() * x[c].abs().max(1.0);
        xp[c] = x[c] + h;
        model.rhs(t, &xp, &mut fp).unwrap();
        xp[c] = x[c] - h;
        model.rhs(t, &xp, &mut fm).unwrap();
        xp[c] = x[c];
        for r in 0..n {
            j[r][c] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    j
}

/// Compare the assembled J with differences, and the exact pattern with the non-zeros.
fn check_model(text: &str, perturb: f64) {
    let cfg = common::parse(text);
    let mut model = build_model(&cfg, cfg.integrator.jacobian.policy).expect("model");
    let mut x = model.initial_state().to_vec();
    // A generic point: perturb every state deterministically.
    for (i, v) in x.iter_mut().enumerate() {
        *v += perturb * ((i as f64 * 1.618).sin() + 0.3);
    }
    let mut jac = JacobianStorage::new(model.structure(), true);
    model.jacobian(0.3, &x, &mut jac).unwrap();
    let dense = jac.dense.as_ref().unwrap();
    let fd = fd_jacobian(&mut model, 0.3, &x);
    let scale = fd.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let exact = model.exact_pattern().clone();
    for (r, fd_row) in fd.iter().enumerate() {
        for (c, &d) in fd_row.iter().enumerate() {
            let a = dense.get(r, c);
            let err = (a - d).abs() / a.abs().max(d.abs()).max(1.0);
            assert!(err < 1e-6, "J[{r}][{c}] = {a} vs differences {d}");
            let structural = d.abs() > 1e-7 * scale;
            let in_pattern = exact.find(r, c).is_some();
            assert_eq!(structural, in_pattern, "entry ({r},{c}): value {d}, in pattern {in_pattern}");
        }
    }
}

#[test]
fn mass_spring_chain_jacobian_and_sparsity() {
    check_model(&common::fixture("quickstart.xml"), 0.05);
}

#[test]
fn equations_symbolic_jacobian_and_sparsity() {
    let text = r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="e">
      <Parameter Name="a" Value="0.7"/>
      <State Name="p" Initial="0.4" Rate="sin(p)*q + a*exp(-r^2) - atan2(q, 2)"/>
      <State Name="q" Initial="1.3" Rate="sqrt(q*q + 1) - log(2 + cos(p)) + max(p, 0.1*q)"/>
      <State Name="r" Initial="-0.6" Rate="pow(abs(r) + 1, 1.5) / (1 + p^2) + tanh(t*r)"/>
      <State Name="s" Initial="2" Rate="-s"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="1"/>
    <Integrator Method="BackwardEuler_i"><StepControl FixedStep="0.1"/></Integrator>
  </SIMULATION>
</Contents>"#;
    check_model(text, 0.1);
}

#[test]
fn equations_input_driven_by_mass_output() {
    // An Equations object reading a Mass output: the port link ∂f_E/∂x_M in the global J.
    let text = r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Body/Mass" Name="M" Mass="2"/>
    <Lib LibName="base" SimObject="Equations" Name="E">
      <Input Name="p" Width="3"/>
      <State Name="w" Initial="0.5" Rate="-w + p[0]*p[2] + sin(p[1])"/>
      <Output Name="F" Value="-w; 0; w*p[2]"/>
    </Lib>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection E.p="M.Pos" M.Force="E.F"/>
  </INTERCONNECTIONS>
  <INITIALIZATION>
    <InitialCondition M.Pos="0.2,0.1,1" M.Vel="0,0,0"/>
  </INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="1"/>
    <Integrator Method="BackwardEuler_i"><StepControl FixedStep="0.1"/></Integrator>
  </SIMULATION>
</Contents>"#;
    check_model(text, 0.1);
}

#[test]
fn jacobian_verify_finds_no_error_in_builtin_objects() {
    let cfg = common::parse(&common::fixture("quickstart.xml"));
    let mut model = build_model(&cfg, cfg.integrator.jacobian.policy).unwrap();
    let x: Vec<f64> = model.initial_state().iter().enumerate().map(|(i, v)| v + 0.01 * (i as f64).cos()).collect();
    let report = model.verify_jacobian(0.0, &x);
    assert!(report.blocks_checked > 0);
    assert!(report.max_rel_error < 1e-6, "{report:#?}");
}

#[test]
fn fd_policy_matches_analytical() {
    let text = common::fixture("quickstart.xml");
    let cfg = common::parse(&text);
    let mut exact = build_model(&cfg, fhsim::config::JacobianPolicy::Auto).unwrap();
    let mut fd = build_model(&cfg, fhsim::config::JacobianPolicy::Fd).unwrap();
    assert!(exact.jacobian_is_analytical());
    assert!(!fd.jacobian_is_analytical());
    let x: Vec<f64> = exact.initial_state().iter().enumerate().map(|(i, v)| v + 0.03 * (i as f64).sin()).collect();
    let mut ja = JacobianStorage::new(exact.structure(), false);
    let mut jf = JacobianStorage::new(fd.structure(), false);
    exact.jacobian(0.0, &x, &mut ja).unwrap();
    fd.jacobian(0.0, &x, &mut jf).unwrap();
    assert_eq!(exact.structure().pattern, fd.structure().pattern);
    for (a, f) in ja.values.iter().zip(&jf.values) {
        assert!((a - f).abs() <= 1e-5 * a.abs().max(1.0), "{a} vs {f}");
    }
}

#[test]
fn object_and_link_blocks_match_the_dense_jacobian() {
    let cfg = common::parse(&common::fixture("quickstart.xml"));
    let mut model = build_model(&cfg, cfg.integrator.jacobian.policy).unwrap();
    let x: Vec<f64> = model.initial_state().iter().enumerate().map(|(i, v)| v + 0.02 * (i as f64).sin()).collect();
    let mut jac = JacobianStorage::new(model.structure(), true);
    model.jacobian(0.0, &x, &mut jac).unwrap();
    let dense = jac.dense.as_ref().unwrap();
    let blocks = model.jacobian_blocks();
    // A chain of 10 masses: 10 own blocks and 2 × 9 links between neighbours.
    assert_eq!(blocks.iter().filter(|b| b.row_object == b.col_object).count(), 10);
    assert_eq!(blocks.iter().filter(|b| b.row_object != b.col_object).count(), 18);
    assert!(blocks.iter().all(|b| b.row_object.abs_diff(b.col_object) <= 1));
    let mut covered = 0;
    for b in blocks {
        let (rb, ra) = (&model.structure().objects[b.row_object], &model.structure().objects[b.col_object]);
        let mut v = vec![0.0; b.pattern.nnz()];
        b.gather(&jac.values, &mut v);
        for (k, (i, j)) in b.pattern.entries().enumerate() {
            assert_eq!(v[k], dense.get(rb.offset + i, ra.offset + j));
        }
        covered += b.pattern.nnz();
    }
    assert_eq!(covered, model.exact_pattern().nnz());
}

#[test]
fn coupling_graph_of_independent_chains() {
    // Two chains of three masses each, hanging from two fixed points: two components.
    let mut objects = String::new();
    let mut conns = String::new();
    let mut inits = String::new();
    for g in ["A", "B"] {
        for i in 1..=3 {
            objects += &format!("<Lib LibName=\"base\" SimObject=\"Body/Mass\" Name=\"{g}{i}\" Mass=\"1\"/>\n");
            objects += &format!(
                "<Lib LibName=\"base\" SimObject=\"Spring\" Name=\"{g}S{i}\" Stiffness=\"50\" RestLength=\"1\"/>\n"
            );
            let (pa, va) = if i == 1 {
                ("0,0,0".to_string(), "0,0,0".to_string())
            } else {
                (format!("{g}{}.Pos", i - 1), format!("{g}{}.Vel", i - 1))
            };
            conns += &format!("<Connection {g}S{i}.PosA=\"{pa}\" {g}S{i}.VelA=\"{va}\" {g}S{i}.PosB=\"{g}{i}.Pos\" {g}S{i}.VelB=\"{g}{i}.Vel\"/>\n");
            let below = if i < 3 { format!(" + {g}S{}.ForceA", i + 1) } else { String::new() };
            conns += &format!("<Connection {g}{i}.Force=\"{g}S{i}.ForceB{below}\"/>\n");
            inits += &format!("<InitialCondition {g}{i}.Pos=\"0,0,{i}\"/>\n");
        }
    }
    let text = format!(
        "<Contents><OBJECTS>{objects}</OBJECTS><INTERCONNECTIONS>{conns}</INTERCONNECTIONS>\
         <INITIALIZATION>{inits}</INITIALIZATION><SIMULATION><Timing TEnd=\"1\"/>\
         <Integrator Method=\"BackwardEuler_i\"><StepControl FixedStep=\"0.1\"/></Integrator></SIMULATION></Contents>"
    );
    let cfg = common::parse(&text);
    let model = build_model(&cfg, cfg.integrator.jacobian.policy).unwrap();
    let s = model.structure();
    assert_eq!(s.objects.len(), 6);
    assert_eq!(s.couplings, vec![(0, 1), (1, 2), (3, 4), (4, 5)]);
    assert_eq!(model.n_components(), 2);
    check_model(&text, 0.05);
}

/// A stateful object with no analytical derivatives: x' = −x·|x|.
struct NoDerivatives {
    sig: fhsim::objects::Signature,
}

impl fhsim::objects::SimObject for NoDerivatives {
    fn signature(&self) -> &fhsim::objects::Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        "Test/NoDerivatives"
    }
    fn ode(&self, e: &fhsim::objects::Eval<'_>, dxdt: &mut [f64]) {
        for (d, x) in dxdt.iter_mut().zip(e.x) {
            *d = -x * x.abs();
        }
    }
    fn output(&self, _: usize, _: &fhsim::objects::Eval<'_>, _: &mut [f64]) {}
}

#[test]
fn analytical_policy_names_objects_without_derivatives_and_fd_fills_them() {
    use fhsim::config::{JacobianPolicy, Span};
    use fhsim::model::ModelSpec;
    let cfg = common::parse(&common::fixture("topology/dense5.xml"));
    let obj = || -> Vec<Box<dyn fhsim::objects::SimObject>> {
        let sig = fhsim::objects::Signature {
            name: "plain".into(),
            states: vec![fhsim::objects::PortSpec::new("x", 2)],
            ..Default::default()
        };
        vec![Box::new(NoDerivatives { sig })]
    };
    // The fixture supplies the (empty) wiring; the model is the test object alone.
    let spec_no_ic = |policy| ModelSpec {
        connections: &cfg.connections,
        initial_conditions: &cfg.initial_conditions,
        object_spans: vec![Span { line: 7, col: 3 }],
        explicit: vec![false],
        policy,
        t_start: 0.0,
        initial_states: None,
    };
    let err = Model::assemble(obj(), &spec_no_ic(JacobianPolicy::Analytical)).err().expect("analytical is refused");
    assert!(err[0].message.contains("'plain'") && err[0].message.contains("∂f/∂x"), "{}", err[0].message);
    assert_eq!(err[0].span, Span { line: 7, col: 3 });
    // auto: filled by differences over the object's own block.
    let mut model = Model::assemble(obj(), &spec_no_ic(JacobianPolicy::Auto)).unwrap();
    assert!(!model.jacobian_is_analytical());
    let x = [0.7, -1.3];
    let mut jac = JacobianStorage::new(model.structure(), true);
    model.jacobian(0.0, &x, &mut jac).unwrap();
    let d = jac.dense.unwrap();
    assert!((d.get(0, 0) - (-2.0 * 0.7)).abs() < 1e-6);
    assert!((d.get(1, 1) - (-2.0 * 1.3)).abs() < 1e-6);
    assert_eq!(d.get(0, 1), 0.0);
}
