//! The marine objects against closed forms: a torque-free rigid body, a floating body's
//! draft, the elastic catenary of a hanging and of a grounded line, a net cage's drag against
//! the Morison estimate from its solidity; and the marine fixtures with the solver `auto`
//! picks for each.

mod common;

use fhsim::objects::catenary::Catenary;
use fhsim::objects::environment::STANDARD_GRAVITY;
use fhsim::simulation::Simulation;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// A body of mass 10 kg and principal inertia (1, 2, 3) spinning mostly about the
/// intermediate axis (which is unstable: it flips every few tens of seconds), drifting at
/// (1, 0.5, 0) m/s, with no load at all: a non-stiff problem, integrated by ERK (BDF, which
/// damps oscillations a little at every step, keeps the energy to 4e-9 at RelTol 1e-12).
const TUMBLING: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Environment" Name="Space" Gravity="0"/>
    <Lib LibName="base" SimObject="Body/RigidBody" Name="B" Mass="10" Inertia="1, 2, 3"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection B.Force="0,0,0" B.Moment="0,0,0"/>
  </INTERCONNECTIONS>
  <INITIALIZATION>
    <InitialCondition B.Pos="0,0,0" B.LinVel="1,0.5,0" B.AngVel="0.01,2,0.01"/>
  </INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="100"/>
    <Integrator Method="ERK">
      <Tolerances RelTol="1e-12" AbsTol="1e-15"/>
    </Integrator>
  </SIMULATION>
</Contents>"#;

/// World linear momentum, world angular momentum about the CoG, kinetic energy.
fn invariants(x: &[f64]) -> (Vector3<f64>, Vector3<f64>, f64) {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(x[3], x[4], x[5], x[6]));
    let (v, w) = (Vector3::new(x[7], x[8], x[9]), Vector3::new(x[10], x[11], x[12]));
    let inertia = Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0));
    let energy = 0.5 * 10.0 * v.norm_squared() + 0.5 * w.dot(&(inertia * w));
    (q * (10.0 * v), q * (inertia * w), energy)
}

#[test]
fn torque_free_tumbling_conserves_momentum_energy_and_the_unit_quaternion() {
    let times: Vec<f64> = (0..=100).map(f64::from).collect();
    let (_, out) = common::run_recorded(TUMBLING, times);
    let (p0, l0, e0) = invariants(&out[0].1);
    let mut flipped = false;
    for (t, x) in &out {
        let (p, l, e) = invariants(x);
        assert!((p - p0).norm() <= 1e-9 * p0.norm(), "t = {t}: linear momentum {p} against {p0}");
        assert!((l - l0).norm() <= 1e-9 * l0.norm(), "t = {t}: angular momentum {l} against {l0}");
        assert!((e - e0).abs() <= 1e-9 * e0, "t = {t}: energy {e} against {e0}");
        let norm = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]).sqrt();
        assert!((norm - 1.0).abs() <= 1e-12, "t = {t}: |q| = {norm}");
        flipped |= x[11] < -1.0;
    }
    // The intermediate-axis instability: the spin about y reverses within the 100 s.
    assert!(flipped, "the body never flipped");
}

#[test]
fn a_floating_body_settles_at_its_hydrostatic_draft() {
    // A 2 m prism of 4 m³ (waterplane 2 m²) of 1,000 kg: draft m/(ρA) = 0.4878 m, so its
    // centre floats at z = draft − H/2. Released from z = 0 (the centre at the waterline).
    let text = r#"<?xml version="1.0" encoding="UTF-8"?>
<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Environment" Name="Sea" WaterDensity="1025"/>
    <Lib LibName="base" SimObject="Body/RigidBody" Name="B" Mass="1000" Inertia="400, 400, 300" CoG="0,0,0.4"
         Volume="4" Height="2" LinearDamping="500,500,2000,500,500,500"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection B.Force="0,0,0" B.Moment="0,0,0"/>
  </INTERCONNECTIONS>
  <INITIALIZATION>
    <InitialCondition B.Pos="0,0,0"/>
  </INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="200"/>
    <Integrator Method="BDF">
      <LinearSolver Type="auto"/>
      <Tolerances RelTol="1e-8" AbsTol="1e-10"/>
    </Integrator>
  </SIMULATION>
</Contents>"#;
    let (_, out) = common::run_recorded(text, vec![200.0]);
    let x = &out.last().unwrap().1;
    let draft = 1000.0 / (1025.0 * 2.0);
    assert!((x[2] - (draft - 1.0)).abs() < 1e-6, "z = {} against {}", x[2], draft - 1.0);
    assert!(x[7..13].iter().all(|v| v.abs() < 1e-6), "still moving: {:?}", &x[7..13]);
    assert!((x[3] - 1.0).abs() < 1e-9, "tilted: {:?}", &x[3..7]);
}

/// A chain line between the fixed points `a` and `b`, run for 60 s from its default initial
/// shape (the catenary relaxed onto the discrete line's equilibrium) with the full dynamics:
/// drag, internal damping and, with `depth`, the seabed.
fn line_model(segments: usize, length: f64, a: [f64; 3], b: [f64; 3], depth: Option<f64>) -> String {
    let fmt = |p: [f64; 3]| format!("{},{},{}", p[0], p[1], p[2]);
    let depth = depth.map_or(String::new(), |d| format!(r#" Depth="{d}""#));
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Environment" Name="Sea"{depth}/>
    <Lib LibName="base" SimObject="Cable" Name="L" Segments="{segments}" Length="{length}" Diameter="0.1"
         MassPerLength="150" EA="5e8" DampingRatio="0.8" Cdn="2.0" Cdt="0.4" Can="1.0"
         InitialA="{a}" InitialB="{b}"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection L.PositionA="{a}" L.VelocityA="0,0,0" L.PositionB="{b}" L.VelocityB="0,0,0"/>
  </INTERCONNECTIONS>
  <SIMULATION>
    <Timing TStart="0" TEnd="60"/>
    <Integrator Method="BDF">
      <LinearSolver Type="auto"/>
      <Tolerances RelTol="1e-6" AbsTol="1e-6"/>
      <SundialsExtra CVodeSetMaxOrd="2"/>
    </Integrator>
  </SIMULATION>
  <OBSERVERS>
    <Observer Type="Csv" File="line.csv" TOutput="60" Outputs="L.ForceA, L.ForceB"/>
  </OBSERVERS>
</Contents>"#,
        a = fmt(a),
        b = fmt(b),
    )
}

/// The submerged weight per metre of the lines above.
fn chain_weight() -> f64 {
    (150.0 - 1025.0 * std::f64::consts::PI * 0.01 / 4.0) * STANDARD_GRAVITY
}

/// Runs `text` to its end; returns the final state and the end-force magnitudes, after
/// checking that the line is at rest there.
fn settle(text: &str) -> (Vec<f64>, f64, f64) {
    let mut sim = Simulation::from_xml_str(text).unwrap();
    let mut rec = fhsim::observe::Recorder::new();
    let out = sim.run(&mut rec).unwrap();
    let speed = out.final_state.chunks(6).map(|n| n[3].hypot(n[4]).hypot(n[5])).fold(0.0, f64::max);
    assert!(speed < 1e-4, "a node still moves at {speed} m/s");
    let force = |port: &str| {
        let get = |k: usize| out.final_outputs.iter().find(|(n, _)| *n == format!("L.{port}[{k}]")).unwrap().1;
        (get(0).powi(2) + get(1).powi(2) + get(2).powi(2)).sqrt()
    };
    (out.final_state, force("ForceA"), force("ForceB"))
}

/// The tension of the catenary `c` (submerged weight `w` per metre) at unstretched arc length
/// `s` from the anchor: √(H² + V(s)²), V(s) = V_A + w s on a suspended line and w (s − L_B)
/// beyond the grounded length L_B, H on the seabed (Irvine 1981, frictionless seabed).
///
/// A `Cable`'s end forces are its end segments' tensions, which are the catenary's half a
/// segment in from each end: a lumped-mass line puts each segment's weight on its two nodes,
/// so segment j carries the continuous line's tension at its midpoint. The tensions at the
/// ends themselves are larger by about (w l/2)·V/T: 0.34 % for the hanging line below, 0.42 %
/// at the fairlead of the grounded one.
fn catenary_tension(c: &Catenary, w: f64, s: f64) -> f64 {
    let v = if c.grounded > 0.0 { w * (s - c.grounded).max(0.0) } else { c.vertical_anchor() + w * s };
    c.horizontal.hypot(v)
}

#[test]
fn a_hanging_line_settles_to_the_elastic_catenary() {
    // 100 m of chain in 200 segments between two points 80 m apart at equal depth.
    let text = line_model(200, 100.0, [0.0, 0.0, 10.0], [80.0, 0.0, 10.0], None);
    let (x, fa, fb) = settle(&text);
    let (w, l) = (chain_weight(), 0.5);
    let c = Catenary::solve(80.0, 0.0, 100.0, w, 5e8, false).unwrap();
    for (f, want) in [(fa, catenary_tension(&c, w, l / 2.0)), (fb, catenary_tension(&c, w, 100.0 - l / 2.0))] {
        // Measured 2026-12-23: 2.1e-6 at both ends; bound 5e-6.
        assert!((f - want).abs() <= 5e-6 * want, "end tension {f} against the catenary's {want}");
    }
    let sag = x.chunks(6).map(|n| n[2] - 10.0).fold(0.0, f64::max);
    let want = -c.position(50.0).1;
    // Measured 2026-12-23: 1.33e-5 (the lowest node is at mid-span, s = 50 m); bound 2e-5.
    assert!((sag - want).abs() <= 2e-5 * want, "sag {sag} against {want}");
}

#[test]
fn a_grounded_mooring_line_settles_to_the_catenary_with_seabed_contact() {
    // 200 m of chain in 200 segments from an anchor on the seabed at 50 m to a fairlead at 1 m,
    // 180 m away.
    let (anchor, fairlead) = ([0.0, 0.0, 50.0], [180.0, 0.0, 1.0]);
    let text = line_model(200, 200.0, anchor, fairlead, Some(50.0));
    let (x, fa, fb) = settle(&text);
    let (w, l) = (chain_weight(), 1.0);
    let c = Catenary::solve(180.0, 49.0, 200.0, w, 5e8, true).unwrap();
    assert!(c.grounded > 10.0, "the reference line should rest on the seabed: {c:?}");
    for (f, want) in [(fa, catenary_tension(&c, w, l / 2.0)), (fb, catenary_tension(&c, w, 200.0 - l / 2.0))] {
        // Measured 2026-12-23: 1.38e-4 at the anchor, 8.8e-5 at the fairlead (the discrete
        // line's H is 1e-4 above the catenary's); bound 2e-4.
        assert!((f - want).abs() <= 2e-4 * want, "end tension {f} against the catenary's {want}");
    }
    // Touchdown: the first node from the anchor no longer pressed into the seabed.
    let lifted = x.chunks(6).position(|n| n[2] <= 50.0).unwrap();
    let touchdown = x[6 * lifted];
    let want = c.position(c.grounded).0;
    assert!((touchdown - want).abs() <= 1.0, "touchdown at x = {touchdown} against {want} (segments of 1 m)");
}

#[test]
fn every_marine_fixture_runs_with_the_solver_its_comment_names() {
    let cases = [
        ("moored_buoy.xml", "band"),
        ("two_buoys.xml", "band"),
        ("body_chain10.xml", "block_tridiagonal"),
        ("mooring_ring6.xml", "component"),
        ("cable_ring.xml", "near_tridiagonal"),
        ("bridle_t.xml", "near_tridiagonal"),
        ("bridle_psi.xml", "near_tridiagonal"),
        ("net_cage.xml", "ilut"),
    ];
    for (file, preconditioner) in cases {
        let text = common::fixture(&format!("marine/{file}"));
        let sim = Simulation::from_xml_str(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
        let info = sim.info();
        assert_eq!(
            (info.linear_solver.as_str(), info.preconditioner.as_deref()),
            ("SPGMR", Some(preconditioner)),
            "{file}"
        );
        assert!(text.contains(&format!("preconditioned by {preconditioner}")), "{file}'s comment");
        // Every analytical block of every object against central differences (as
        // <JacobianVerify/> does), away from the initial rest state. The chains are made
        // softer for this: a chain segment of EA = 5e8 N is stretched by less than the
        // difference step (10⁻⁵ of a coordinate of 100 m) and the differences would straddle
        // the kink where it goes slack.
        if matches!(file, "bridle_t.xml" | "bridle_psi.xml" | "net_cage.xml") {
            // Central differences straddle the laws' kinks there: the bridles start as
            // straight lines and the net as its undeformed cylinder, every segment at its
            // unstretched length, where it goes slack. The
            // same laws are checked in the moored buoy here and, at random states, in the
            // objects' own tests (junctions included).
            continue;
        }
        let soft = text
            .replace(r#"EA="5e8""#, r#"EA="5e6""#)
            .replace(r#"EA="2.5e8""#, r#"EA="2.5e6""#)
            .replace(r#"EA="1e7""#, r#"EA="1e5""#);
        let mut sim = Simulation::from_xml_str(&soft).unwrap_or_else(|e| panic!("{file}: {e}"));
        sim.advance_to(0.5).unwrap_or_else(|e| panic!("{file}: {e}"));
        let x = sim.state().values().to_vec();
        let report = sim.model_mut().verify_jacobian(0.5, &x);
        assert!(report.blocks_checked > 0, "{file}");
        // 10⁻³: an entry far below its block's largest carries the differences' rounding
        // (ε·|f|/h); the objects' own tests check every block to 10⁻⁵ at random states.
        assert!(report.max_rel_error < 1e-3, "{file}: {:?}", report.worst.first());
    }
    // What auto picks for the net cage when the file does not give the sparse Jacobian.
    let text = common::fixture("marine/net_cage.xml")
        .replace("<Jacobian Type=\"sparse\"/>\n      <LinearSolver Type=\"SPGMR\"/>", "<LinearSolver Type=\"auto\"/>");
    let sim = Simulation::from_xml_str(&text).unwrap();
    assert_eq!(sim.info().preconditioner.as_deref(), Some("ilut"));
    assert!(text.contains("auto picks SPGMR preconditioned by\n     ilut"));
}

/// A 10 × 5 net cage (5 m radius, 5 m deep, a 200 kg sinker) in a current of 0.5 m/s,
/// solved by `linear_solver`, run until it is at rest.
fn small_cage(linear_solver: &str) -> String {
    let m = 10;
    let top = |j: usize| {
        let th = 2.0 * std::f64::consts::PI * j as f64 / m as f64;
        // The top ring 1 m under the surface: the estimate counts every bar wet.
        format!("{},{},1", 5.0 * fhsim::math::cos(th), 5.0 * fhsim::math::sin(th))
    };
    let pos: Vec<String> = (0..m).map(|j| format!(r#"Cage.PositionTop{j}="{}""#, top(j))).collect();
    let vel: Vec<String> = (0..m).map(|j| format!(r#"Cage.VelocityTop{j}="0,0,0""#)).collect();
    let outs: Vec<String> = (0..m).map(|j| format!("Cage.ForceTop{j}")).collect();
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Environment" Name="Sea" Current="0.5,0,0"/>
    <Lib LibName="base" SimObject="NetCage" Name="Cage" NodesAround="{m}" Rings="5" Radius="5" Depth="5"
         Solidity="0.2" Cd="1.2" MassPerArea="0.3" EA="5e5" DampingRatio="0.5" SinkerMass="200"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection {}/>
    <Connection {}/>
  </INTERCONNECTIONS>
  <SIMULATION>
    <Timing TStart="0" TEnd="300"/>
    <Integrator Method="BDF">
      {linear_solver}
      <Tolerances RelTol="1e-9" AbsTol="1e-9"/>
      <SundialsExtra CVodeSetMaxOrd="2"/>
    </Integrator>
  </SIMULATION>
  <OBSERVERS>
    <Observer Type="Csv" File="cage.csv" TOutput="300" Outputs="{}"/>
  </OBSERVERS>
</Contents>"#,
        pos.join(" "),
        vel.join(" "),
        outs.join(", ")
    )
}

/// The Morison drag along the current (0.5 m/s along x) on the netting of `small_cage`, from
/// its solidity, bar by bar: a cross-flow drag ½ ρ Cd d l |u_n| u_n on each twine, u_n the part
/// of the current normal to it (Moe-Føre et al. 2016, the "Morison model" of a net). A mesh
/// cell a × h (a = 2R sin(π/M) around, h = Depth/(K−1) down) of solidity Sn has the projected
/// twine area Sn a h, half in its horizontal and half in its vertical twines: the twines of a
/// bar around (length a) are those of the strip h wide about it, of diameter Sn h/2, and those
/// of a bar down (length h) of diameter Sn a/2. `node(k, j)` is the position of node j of ring
/// k (ring 0: the top, held by the inputs).
///
/// Only the drag the free nodes carry is counted: as on a `Cable`, the half of a bar at an end
/// point (the upper halves of the bars from the top ring, here 1.9 % of the drag) is left to
/// what holds that point, and is not in the `ForceTop` outputs.
fn cage_morison_drag(node: impl Fn(usize, usize) -> [f64; 3]) -> f64 {
    let (m, k, radius, depth) = (10, 5, 5.0, 5.0);
    let (rho, cd, sn, u) = (1025.0, 1.2, 0.2, [0.5, 0.0, 0.0]);
    let a = 2.0 * radius * (std::f64::consts::PI / m as f64).sin();
    let h = depth / (k - 1) as f64;
    let bar = |p: [f64; 3], q: [f64; 3], d: f64, l: f64| {
        let t = Vector3::new(q[0] - p[0], q[1] - p[1], q[2] - p[2]).normalize();
        let u = Vector3::from(u);
        let un = u - t * u.dot(&t);
        0.5 * rho * cd * d * l * un.norm() * un.x
    };
    let mut drag = 0.0;
    for ring in 0..k {
        for j in 0..m {
            if ring > 0 {
                drag += bar(node(ring, j), node(ring, (j + 1) % m), sn * h / 2.0, a);
            }
            if ring + 1 < k {
                // The upper half of a bar from the top ring is left to the collar.
                let share = if ring == 0 { 0.5 } else { 1.0 };
                drag += share * bar(node(ring, j), node(ring + 1, j), sn * a / 2.0, h);
            }
        }
    }
    drag
}

#[test]
fn a_net_cage_in_a_current_settles_to_its_morison_drag_with_every_linear_solver() {
    let drag = |solver: &str| {
        let mut sim = Simulation::from_xml_str(&small_cage(solver)).unwrap();
        let out = sim.run(&mut fhsim::observe::Recorder::new()).unwrap();
        let speed = out.final_state.chunks(6).map(|n| n[3].hypot(n[4]).hypot(n[5])).fold(0.0, f64::max);
        assert!(speed < 1e-6, "{solver}: a node still moves at {speed} m/s");
        // The current's drag on the net is what the collar holds against it: Σ ForceTop_x.
        let drag: f64 = out.final_outputs.iter().filter(|(n, _)| n.ends_with("[0]")).map(|(_, v)| v).sum();
        (drag, sim.info().linear_solver.clone(), out.final_state)
    };
    let (dense, _, x) = drag(r#"<LinearSolver Type="DENSE"/>"#);
    // The top ring where the inputs hold it, the rings below as the net settled.
    let (m, radius) = (10, 5.0);
    let node = |ring: usize, j: usize| -> [f64; 3] {
        if ring == 0 {
            let th = 2.0 * std::f64::consts::PI * j as f64 / m as f64;
            [radius * fhsim::math::cos(th), radius * fhsim::math::sin(th), 1.0]
        } else {
            let i = 6 * ((ring - 1) * m + j);
            [x[i], x[i + 1], x[i + 2]]
        }
    };
    // (1) The Morison drag of the net as it settled: at rest, nothing else pulls the netting
    // along x (weight, buoyancy and the sinker are vertical), so the collar holds exactly this.
    let settled = cage_morison_drag(node);
    // (2) The same on the undeformed cylinder (every node where the net starts): the current
    // pushes the lower rings downstream and tilts the twines, so the settled net's drag is
    // smaller. Neither estimate has the shielding of the downstream netting by the upstream
    // netting, nor the panels' lift (Kristiansen & Faltinsen 2012), which the model leaves
    // out as well; both take Cd as constant.
    let h = 5.0 / 4.0;
    let undeformed = cage_morison_drag(|ring, j| {
        let th = 2.0 * std::f64::consts::PI * j as f64 / m as f64;
        [radius * th.cos(), radius * th.sin(), 1.0 + ring as f64 * h]
    });
    // Measured 2026-12-23: the drag (1,999 N) is the settled estimate to 1.6e-12 (bound 1e-9)
    // and 0.647 of the undeformed one (3,089 N; bounds 0.62 to 0.67).
    assert!((dense - settled).abs() <= 1e-9 * settled, "drag {dense} N against the Morison estimate {settled} N");
    let ratio = dense / undeformed;
    assert!((0.62..=0.67).contains(&ratio), "drag {dense} N: {ratio} of {undeformed} N on the undeformed net");
    for solver in [
        r#"<Jacobian Type="band"/><LinearSolver Type="BAND"/>"#,
        r#"<Jacobian Type="sparse"/><LinearSolver Type="SPGMR"/>"#,
        r#"<LinearSolver Type="SPGMR" Preconditioner="jacobi"/>"#,
    ] {
        let (d, name, _) = drag(solver);
        assert!((d - dense).abs() <= 1e-8 * dense, "{name}: drag {d} N against {dense} N with DENSE");
    }
}

/// A line given only its connections starts from them: the initial shape is the one that
/// `InitialA`/`InitialB` repeating the connections give, to the bit (and the first
/// tension with it, not the 10¹¹ N of a line stretched from a default end); ends on another
/// object's outputs are read at TStart; a given point more than 1 % of the length from its
/// connection is a warning.
#[test]
fn a_line_without_initial_points_starts_from_its_connections_at_tstart() {
    let (a, b) = ([-180.0, 0.0, 50.0], [0.0, 0.0, 1.0]);
    let given = line_model(40, 200.0, a, b, Some(50.0));
    let connected = given.replace(r#"InitialA="-180,0,50" InitialB="0,0,1""#, "");
    assert_ne!(connected, given, "the test's edit must remove the initial points");
    let x0 = |text: &str| Simulation::from_xml_str(text).unwrap().model().initial_state().to_vec();
    let reference = x0(&given);
    assert_eq!(x0(&connected), reference);
    assert!(Simulation::from_xml_str(&given).unwrap().warnings().is_empty());

    // End B on an Equations output, read at TStart = 5: the point (0, 0, 1).
    let moving = connected
        .replace(r#"L.PositionB="0,0,1""#, r#"L.PositionB="F.Pos""#)
        .replace(r#"TStart="0""#, r#"TStart="5""#)
        .replace(
            "  </OBJECTS>",
            r#"    <Lib LibName="base" SimObject="Equations" Name="F"><Output Name="Pos" Value="t - 5; 0; 1"/></Lib>
  </OBJECTS>"#,
        );
    assert_ne!(moving, connected);
    assert_eq!(x0(&moving), reference);

    // InitialB 5 m (2.5 % of the length) from its connection: used, with a warning naming it.
    let off = given.replace(r#"InitialB="0,0,1""#, r#"InitialB="0,5,1""#);
    let sim = Simulation::from_xml_str(&off).unwrap();
    let w: Vec<_> = sim.warnings().iter().map(|w| w.message.clone()).collect();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("InitialB lies 5.0000 m from where its connection puts end B"), "{}", w[0]);
    let x = sim.model().initial_state();
    assert!((x[6 * 38 + 1] - 5.0 * 39.0 / 40.0).abs() < 0.5, "the shape hangs from InitialB: {}", x[6 * 38 + 1]);
    // 1 m (0.5 %): no warning.
    let near = given.replace(r#"InitialB="0,0,1""#, r#"InitialB="0,1,1""#);
    assert!(Simulation::from_xml_str(&near).unwrap().warnings().is_empty());
}

/// A line hanging in the air above calm water (z = 0 is the surface, z down) carries its
/// weight in air: the vertical end forces sum to w g (L − l), the free nodes' share (the end
/// half-segments belong to the supports), not the submerged weight (5.4 % less); the same
/// line under water carries the submerged weight.
#[test]
fn a_line_above_the_surface_carries_its_weight_in_air() {
    let (segments, length) = (20, 40.0);
    let l = length / segments as f64;
    for (z, per_metre) in [(-20.0, 150.0 * STANDARD_GRAVITY), (20.0, chain_weight())] {
        let text = line_model(segments, length, [0.0, 0.0, z], [30.0, 0.0, z], None);
        let mut sim = Simulation::from_xml_str(&text).unwrap();
        let mut rec = fhsim::observe::Recorder::new();
        let out = sim.run(&mut rec).unwrap();
        let get = |name: &str| out.final_outputs.iter().find(|(n, _)| n == name).unwrap().1;
        let vertical = get("L.ForceA[2]") + get("L.ForceB[2]");
        let expected = per_metre * (length - l);
        assert!((vertical / expected - 1.0).abs() < 1e-6, "z {z}: {vertical} N against {expected} N");
    }
}
