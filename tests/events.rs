//! Events located by root finding (CVODE's algorithm, for every method), against published
//! and closed-form values.

use fhsim::integrate::roots::Direction;
use fhsim::observe::ObserverSet;
use fhsim::prelude::*;
use fhsim::simulation::{Event, Simulation};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

fn fixture(rel: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(rel);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// SUNDIALS' example `cvRoberts_dns` (RelTol 1e-4, AbsTol 1e-8, 1e-14, 1e-6, DENSE) with its
/// root functions g₁ = y₁ − 10⁻⁴ and g₂ = y₃ − 0.01, run to 4·10¹⁰ with the platform's pow
/// (CVODE's). `fixtures/reference_runs/robertson_roots.jsonl` holds CVODE 6.4.1's root times
/// from `harness/cvode_roots.c` under two protocols: the reference runs' (one call to TEnd
/// with the stop time set: fhsim's step sequence, so its roots agree to the last bit), and
/// the example's own (output times 0.4·10ᵏ, no stop time), which gives the published roots
/// t = 2.6391·10⁻¹ (g₂ rising) and 2.0790·10⁷ (g₁ falling).
#[test]
fn robertson_roots_are_cvodes_to_the_last_bit() {
    let runs: Vec<serde_json::Value> = fixture("reference_runs/robertson_roots.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    let roots = |protocol: &str| -> Vec<(f64, [i64; 2])> {
        let run = runs.iter().find(|r| r["protocol"] == protocol).expect("the protocol's line");
        let list = run["roots"].as_array().expect("roots").iter();
        list.map(|r| {
            let found = r["rootsfound"].as_array().unwrap();
            (r["t"].as_f64().unwrap(), [found[0].as_i64().unwrap(), found[1].as_i64().unwrap()])
        })
        .collect()
    };
    let example = roots("example");
    assert_eq!(example.len(), 2);
    assert!((example[0].0 / 2.6391e-1 - 1.0).abs() < 2e-5 && (example[1].0 / 2.0790e7 - 1.0).abs() < 3e-5);
    let cvode = roots("reference");
    let xml = fixture("bdf/robertson_classic.xml").replace(r#"Method="BDF""#, r#"Method="BDF" Pow="platform""#);
    let (events, stats) = robertson_events(&xml);
    assert_eq!(events.len(), cvode.len(), "{events:?}");
    for (e, (t, found)) in events.iter().zip(&cvode) {
        let index = if e.name == "g1" { 0 } else { 1 };
        assert_eq!(i64::from(e.sign), found[index], "{e:?}");
        assert_eq!(found[1 - index], 0);
        assert_eq!(e.t.to_bits(), t.to_bits(), "{} at {} against CVODE's {t}", e.name, e.t);
    }
    let reference = runs.iter().find(|r| r["protocol"] == "reference").unwrap();
    assert_eq!(stats.steps, reference["steps"].as_u64().unwrap());
    assert_eq!(stats.root_evals, reference["root_evals"].as_u64().unwrap());
}

/// At RelTol 1e-10 the located roots agree to 1e-8 relative with those of a run at 1e-13.
#[test]
fn robertson_roots_converge_with_the_tolerance() {
    let base = fixture("bdf/robertson_classic.xml");
    let at = |rtol: &str, scale: f64| {
        let xml = base.replace(r#"RelTol="1e-4""#, &format!(r#"RelTol="{rtol}""#)).replace(
            r#"rober.y1="1e-8" rober.y2="1e-14" rober.y3="1e-6""#,
            &format!(r#"rober.y1="{}" rober.y2="{}" rober.y3="{}""#, 1e-8 * scale, 1e-14 * scale, 1e-6 * scale),
        );
        robertson_events(&xml).0
    };
    let loose = at("1e-10", 1e-6);
    let tight = at("1e-13", 1e-9);
    assert_eq!(loose.len(), 2);
    assert_eq!(tight.len(), 2);
    for (a, b) in loose.iter().zip(&tight) {
        assert_eq!(a.name, b.name);
        assert!((a.t / b.t - 1.0).abs() < 1e-8, "{} at {} against {}", a.name, a.t, b.t);
    }
}

fn robertson_events(xml: &str) -> (Vec<fhsim::simulation::EventRecord>, fhsim::integrate::IntegratorStats) {
    let mut sim = Simulation::from_xml_str(xml).expect("the fixture builds");
    sim.add_event(Event::new("g1", Direction::Either, |_, s| s.values()[0] - 1e-4).log()).unwrap();
    sim.add_event(Event::new("g2", Direction::Either, |_, s| s.values()[2] - 0.01).log()).unwrap();
    let mut rec = Recorder::new();
    let out = sim.run(&mut rec).expect("runs");
    (out.events, out.stats)
}

const G: f64 = 9.81;
const H0: f64 = 10.0;
const E: f64 = 0.8;

/// The first `n` impact times of a ball dropped from H0 with restitution E.
fn impact_times(n: usize) -> Vec<f64> {
    let t1 = (2.0 * H0 / G).sqrt();
    let v1 = G * t1;
    let mut t = vec![t1];
    for k in 1..n {
        t.push(t[k - 1] + 2.0 * E.powi(k as i32) * v1 / G);
    }
    t
}

/// The ball, and the velocities it hits the ground with (recorded by its reset).
fn ball(integrator: &str, t_end: f64) -> (Simulation, Arc<Mutex<Vec<f64>>>) {
    let xml = format!(
        r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="Ball">
      <State Name="z" Initial="{H0}" Rate="v"/>
      <State Name="v" Initial="0" Rate="-{G}"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="{t_end}"/>
    {integrator}
  </SIMULATION>
</Contents>"#
    );
    let mut sim = Simulation::from_xml_str(&xml).expect("the ball builds");
    let impacts = Arc::new(Mutex::new(Vec::new()));
    let seen = impacts.clone();
    sim.add_event(Event::new("bounce", Direction::Falling, |_, s| s.values()[0]).reset(move |_, x| {
        seen.lock().unwrap().push(x[1]);
        x[1] *= -E;
    }))
    .unwrap();
    (sim, impacts)
}

/// A ball dropped from 10 m with restitution 0.8: the first ten impact times against the
/// closed form, and the kinetic energy after each bounce 0.64 of the one before.
#[test]
fn a_bouncing_ball_meets_the_closed_form_under_every_method() {
    let exact = impact_times(10);
    let methods = [
        ("BDF", r#"<Integrator Method="BDF"><Tolerances RelTol="1e-12" AbsTol="1e-12"/></Integrator>"#, 1e-9),
        ("DIRK", r#"<Integrator Method="DIRK"><Tolerances RelTol="1e-12" AbsTol="1e-12"/></Integrator>"#, 1e-9),
        ("ERK", r#"<Integrator Method="ERK"><Tolerances RelTol="1e-12" AbsTol="1e-12"/></Integrator>"#, 1e-9),
        // Implicit Euler's linear interpolant is first order: the located times are off by
        // O(h²·g/v) at each impact, and the velocity by O(h·g).
        (
            "BackwardEuler_i",
            r#"<Integrator Method="BackwardEuler_i"><LinearSolver Type="dense"/><StepControl FixedStep="1e-4"/></Integrator>"#,
            2e-3,
        ),
    ];
    for (name, integrator, tol) in methods {
        let (mut sim, impacts) = ball(integrator, 12.0);
        let mut rec = Recorder::new();
        let out = sim.run(&mut rec).unwrap_or_else(|e| panic!("{name}: {e}"));
        let got: Vec<f64> = out.events.iter().map(|e| e.t).collect();
        assert!(got.len() >= 10, "{name}: {got:?}");
        for (k, (t, x)) in got.iter().zip(&exact).enumerate() {
            assert!((t / x - 1.0).abs() < tol, "{name}: impact {k} at {t}, exact {x}");
        }
        let v = impacts.lock().unwrap().clone();
        assert_eq!(v.len(), got.len(), "{name}");
        for k in 1..10 {
            let ratio = (v[k] / v[k - 1]).powi(2);
            assert!((ratio / (E * E) - 1.0).abs() < 10.0 * tol, "{name}: energy ratio {ratio} at bounce {k}");
        }
    }
}

/// Events that only log leave the step sequence alone: the same steps and the same final
/// state, bit for bit, as the run without them, under BDF and ERK.
#[test]
fn logging_events_do_not_change_the_steps() {
    for rel in ["bdf/robertson_classic.xml", "rk/arenstorf_erk.xml"] {
        let xml = fixture(rel);
        let mut plain = Simulation::from_xml_str(&xml).expect("builds");
        let a = plain.run(&mut Recorder::new()).expect("runs");
        let mut watched = Simulation::from_xml_str(&xml).expect("builds");
        watched.add_event(Event::new("y0", Direction::Either, |_, s| s.values()[0] - 0.5).log()).unwrap();
        let b = watched.run(&mut Recorder::new()).expect("runs");
        assert!(!b.events.is_empty(), "{rel}: the event occurs");
        assert_eq!(a.stats.steps, b.stats.steps, "{rel}");
        assert_eq!(a.stats.err_test_fails, b.stats.err_test_fails, "{rel}");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.final_state), bits(&b.final_state), "{rel}");
        assert!(b.stats.root_evals > 0 && a.stats.root_evals == 0, "{rel}");
    }
}

/// A `stop` event ends the run at the located time, successfully, with a last row there.
#[test]
fn a_stop_event_ends_the_run_there() {
    let (mut sim, _) =
        ball(r#"<Integrator Method="BDF"><Tolerances RelTol="1e-10" AbsTol="1e-10"/></Integrator>"#, 12.0);
    sim.add_event(Event::new("done", Direction::Rising, |t, _| t - 5.0).stop()).unwrap();
    let mut rec = Recorder::new();
    let out = sim.run(&mut rec).expect("runs");
    assert_eq!(out.stopped_by.as_deref(), Some("done"));
    assert!((out.t_final - 5.0).abs() < 1e-12, "{}", out.t_final);
    assert_eq!(*rec.times().last().unwrap(), out.t_final);
    assert!(rec.times().iter().all(|&t| t <= out.t_final));
}

/// An event whose reset puts the state back just before its own threshold fires again and
/// again with time hardly advancing: the run ends with a failure naming the event (at most
/// `MAX_EVENTS_IN_SPAN` events within `PILE_UP_SPAN`·max(1, |t|) seconds), not a hang.
#[test]
fn events_piling_up_end_the_run_with_a_clear_failure() {
    let xml = r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="ramp">
      <State Name="x" Initial="-1" Rate="1"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="10"/>
    <Integrator Method="BDF"/>
  </SIMULATION>
</Contents>"#;
    let mut sim = Simulation::from_xml_str(xml).expect("builds");
    sim.add_event(Event::new("latch", Direction::Rising, |_, s| s.values()[0]).reset(|_, x| x[0] = -1e-12)).unwrap();
    let e = sim.run(&mut Recorder::new()).expect_err("piles up");
    let message = e.to_string();
    assert!(message.contains("'latch'") && message.contains("pile up"), "{message}");
    let RunError::Integration(e) = e else { panic!("{message}") };
    assert!((e.t - 1.0).abs() < 1e-6, "{}", e.t);
    let n = sim.events().len();
    assert_eq!(n, fhsim::simulation::events::MAX_EVENTS_IN_SPAN + 1, "{n}");
}

fn xml_ball(events: &str, integrator: &str) -> String {
    format!(
        r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="Ball">
      <State Name="z" Initial="{H0}" Rate="v"/>
      <State Name="v" Initial="0" Rate="-{G}"/>
      <Output Name="Height" Value="z"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="12"/>
    {integrator}
  </SIMULATION>
  <EVENTS>
{events}
  </EVENTS>
</Contents>"#
    )
}

/// The bouncing ball written in the input file: `When` over an output and a state, a `set`
/// that reads the value just before the event, and a `stop` after an `and`.
#[test]
fn events_from_the_input_file_bounce_log_and_stop() {
    let xml = xml_ball(
        r#"    <Event Name="bounce" When="Ball.Height &lt; 0" Action="set Ball.v = -0.8*Ball.v; log"/>
    <Event Name="apex" When="Ball.v &lt; 0 and t > 2" Action="log"/>
    <Event Name="done" When="t > 9 and norm(Ball.v) > 1" Action="stop"/>"#,
        r#"<Integrator Method="BDF"><Tolerances RelTol="1e-12" AbsTol="1e-12"/></Integrator>"#,
    );
    let mut sim = Simulation::from_xml_str(&xml).expect("builds");
    let out = sim.run(&mut Recorder::new()).expect("runs");
    let exact = impact_times(10);
    let bounces: Vec<f64> = out.events.iter().filter(|e| e.name == "bounce").map(|e| e.t).collect();
    assert!(bounces.len() >= 5, "{:?}", out.events);
    for (t, x) in bounces.iter().zip(&exact) {
        assert!((t / x - 1.0).abs() < 1e-9, "impact at {t}, exact {x}");
    }
    assert_eq!(out.events[0].actions, ["set Ball.v", "log"]);
    // The apex after t = 2: v falls through 0 half a bounce after the first impact.
    let t1 = exact[0];
    let apex_exact = t1 + E * G * t1 / G;
    let apex: Vec<f64> = out.events.iter().filter(|e| e.name == "apex").map(|e| e.t).collect();
    assert!((apex[0] / apex_exact - 1.0).abs() < 1e-9, "{apex:?} against {apex_exact}");
    assert_eq!(out.stopped_by.as_deref(), Some("done"));
    assert!((out.t_final - 9.0).abs() < 1e-12, "{}", out.t_final);
}

/// Errors in `<EVENTS>` are located, each with what is wrong and, for a near miss, the name
/// meant.
#[test]
fn errors_in_events_are_located() {
    let integrator = r#"<Integrator Method="BDF"/>"#;
    let cases = [
        (r#"    <Event Name="a" When="Ball.zz > 1" Action="log"/>"#, "no state or output 'zz'; did you mean 'z'?"),
        (r#"    <Event Name="a" When="Bal.z > 1" Action="log"/>"#, "Ball"),
        (r#"    <Event Name="a" When="Ball.z + 1" Action="log"/>"#, "expected a comparison"),
        (r#"    <Event Name="a" When="Ball.z > 1" Action="explode"/>"#, "unknown action 'explode'"),
        (r#"    <Event Name="a" When="Ball.z > 1" Action="set Ball.Height = 1"/>"#, "`set` changes a state"),
        (r#"    <Event Name="a" When="Ball.z > 1" Action="release Ball.A"/>"#, "has no end that can part"),
        (r#"    <Event Name="a" When="Ball.z > @" Action="log"/>"#, "unexpected character '@'"),
    ];
    for (events, expected) in cases {
        let xml = xml_ball(events, integrator);
        let e = Simulation::from_xml_str(&xml).expect_err(events).to_string();
        assert!(e.contains(expected), "{events}: {e}");
        // On the event's line (line 14 of the file), inside the attribute.
        assert!(e.contains("14:"), "{events}: {e}");
    }
}

/// `AtEvents`: an observer gets a row at each event, before the reset and after it, besides
/// its own output times.
#[test]
fn observers_at_events_get_a_row_before_and_after_each_reset() {
    let xml = xml_ball(
        r#"    <Event Name="bounce" When="Ball.Height &lt; 0" Action="set Ball.v = -0.8*Ball.v"/>"#,
        r#"<Integrator Method="BDF"><Tolerances RelTol="1e-10" AbsTol="1e-10"/></Integrator>"#,
    );
    let mut sim = Simulation::from_xml_str(&xml).expect("builds");
    let mut rec = Recorder::new();
    {
        let mut set = ObserverSet::new();
        set.add_at_events(&mut rec, vec![0.0, 12.0]);
        sim.set_output_times(set.timeline());
        sim.run(&mut set).expect("runs");
    }
    let events = sim.events().to_vec();
    assert!(events.len() >= 5, "{events:?}");
    let times = rec.times();
    assert_eq!(times.len(), 2 + 2 * events.len(), "{times:?}");
    assert_eq!((times[0], *times.last().unwrap()), (0.0, 12.0));
    for (k, e) in events.iter().enumerate() {
        let (before, after) = (rec.row(1 + 2 * k), rec.row(2 + 2 * k));
        assert_eq!((times[1 + 2 * k], times[2 + 2 * k]), (e.t, e.t));
        assert!(before[1] < 0.0 && after[1] > 0.0, "{before:?} {after:?}");
        assert_eq!(after[1], -E * before[1]);
    }
    // The attribute in the file reaches the observer's specification.
    let with_observer = xml.replace(
        "</SIMULATION>",
        r#"</SIMULATION><OBSERVERS><Observer Type="Csv" File="b.csv" AtEvents="true"/></OBSERVERS>"#,
    );
    let sim = Simulation::from_xml_str(&with_observer).expect("builds");
    assert!(sim.outputs()[0].at_events);
    let bad = xml.replace(
        "</SIMULATION>",
        r#"</SIMULATION><OBSERVERS><Observer Type="Csv" File="b.csv" AtEvents="yes"/></OBSERVERS>"#,
    );
    let e = Simulation::from_xml_str(&bad).expect_err("a bad value").to_string();
    assert!(e.contains("AtEvents") && e.contains("true"), "{e}");
}

/// `fixtures/events/line_failure.xml` with its `BreakingLoad` replaced by `load` (none when
/// empty) and `events` added.
fn line_failure(load: &str, events: &str) -> String {
    let xml = fixture("events/line_failure.xml");
    let breaking = if load.is_empty() { String::new() } else { format!(r#" BreakingLoad="{load}""#) };
    xml.replace(r#" BreakingLoad="6200""#, &breaking)
        .replace("</Contents>", &format!("<EVENTS>{events}</EVENTS></Contents>"))
}

/// A buoy on one line in a current, the line's `BreakingLoad` (6200 N) below its steady
/// tension (about 6700 N): the line parts at the buoy where the tension first crosses the
/// load in the same run without failure, and the buoy then drifts at the current's speed.
#[test]
fn a_line_parts_at_its_breaking_load_and_the_buoy_drifts_with_the_current() {
    const CROSSING: &str = r#"<Event Name="crossing" When="norm(Line.ForceB) > 6200" Action="log"/>"#;
    let run = |xml: &str| {
        let mut sim = Simulation::from_xml_str(xml).expect("builds");
        let mut rec = Recorder::with_columns(
            ["Buoy.Pos[0]", "Buoy.Pos[1]", "Buoy.Pos[2]"]
                .iter()
                .map(|n| sim.info().state_names.iter().position(|s| s == n).expect("a state"))
                .collect(),
        );
        sim.set_output_times((0..=600).map(|k| k as f64 / 10.0).collect());
        let out = sim.run(&mut rec).expect("runs");
        (out, rec)
    };
    let (failed, rec) = run(&line_failure("6200", ""));
    assert_eq!(failed.events.len(), 1, "{:?}", failed.events);
    let failure = &failed.events[0];
    assert_eq!(
        (failure.name.as_str(), failure.actions.as_slice()),
        ("Line.B breaks", &["release Line.B".to_string()][..])
    );
    // The same run where the line cannot part (the same states, so the same steps): its
    // crossing is the failure time to the last bit.
    let (intact, _) = run(&line_failure("1e12", CROSSING));
    let crossing = intact.events.iter().find(|e| e.name == "crossing").expect("the tension crosses 6200 N");
    assert_eq!(intact.events.len(), 1, "{:?}", intact.events);
    assert_eq!(failure.t.to_bits(), crossing.t.to_bits(), "{} against {}", failure.t, crossing.t);
    // Without any BreakingLoad (no end nodes, so other steps) the crossing agrees to the
    // integration's accuracy: at RelTol 1e-10 to 1e-7 (they differ by 5e-4 at 1e-6, where
    // a tension 3e-5 off moves a crossing of a tension rising 40 N/s by 8 ms).
    let tight = |xml: String| xml.replace(r#"RelTol="1e-6" AbsTol="1e-6""#, r#"RelTol="1e-10" AbsTol="1e-10""#);
    let (plain, _) = run(&tight(line_failure("", CROSSING)));
    let (tight_failure, _) = run(&tight(line_failure("6200", "")));
    let (t_plain, t_failure) = (plain.events[0].t, tight_failure.events[0].t);
    assert!((t_failure - t_plain).abs() < 1e-7 * t_plain, "{t_failure} against {t_plain}");
    assert!(failure.t > 10.0 && failure.t < 20.0 && (failure.t - t_failure).abs() < 1e-3, "{}", failure.t);
    // Afterwards: the current's 0.5 m/s, downstream, at a constant draft.
    let at = |t: f64| rec.row(rec.times().iter().position(|&s| s == t).expect("an output time")).to_vec();
    let (p40, p60) = (at(40.0), at(60.0));
    let v: Vec<f64> = p40.iter().zip(&p60).map(|(a, b)| (b - a) / 20.0).collect();
    assert!((v[0] - 0.5).abs() < 1e-6 && v[1].abs() < 1e-9 && v[2].abs() < 1e-6, "{v:?}");
}

/// `release Line.A` from an event gives the line's end a node of its own: the anchor end
/// parts at t = 5 and the buoy, line in tow, drifts downstream.
#[test]
fn an_event_releases_a_line_end() {
    let xml = line_failure("", r#"<Event Name="cut" When="t > 5" Action="release Line.A"/>"#);
    let mut sim = Simulation::from_xml_str(&xml).expect("builds");
    assert!(sim.info().state_names.iter().any(|s| s == "Line.EndA[0]"), "the end's states exist");
    let mut rec = Recorder::new();
    let out = sim.run(&mut rec).expect("runs");
    assert_eq!(out.events.len(), 1);
    assert_eq!((out.events[0].t, out.events[0].actions.as_slice()), (5.0, &["release Line.A".to_string()][..]));
    let x = rec.column("Line.EndA[0]").expect("recorded");
    let times = rec.times();
    let first_after = times.iter().position(|&t| t > 5.0).unwrap();
    assert_eq!(x[first_after - 1], -45.0, "anchored until it parts");
    assert!(*x.last().unwrap() > -44.0, "the freed end moves downstream: {}", x.last().unwrap());
}

/// `set Obj.Param`: a winch pays out a spring's rest length under a hanging mass. Before,
/// the mass rests at L₁ + m g/k; after the change at t = 1 it oscillates about L₂ + m g/k,
/// z(t) = z₂ + (z₁ − z₂) cos(ω (t − 1)), ω = √(k/m).
#[test]
fn a_winch_changes_a_rest_length_by_an_event() {
    let (m, k, g) = (2.0, 200.0, fhsim::objects::mass::STANDARD_GRAVITY);
    let (z1, z2) = (1.0 + m * g / k, 1.5 + m * g / k);
    let xml = |action: &str| {
        format!(
            r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Body/Mass" Name="M" Mass="{m}"/>
    <Lib LibName="base" SimObject="Spring" Name="Winch" Stiffness="{k}" RestLength="1"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection Winch.PosA="0,0,0" Winch.VelA="0,0,0" Winch.PosB="M.Pos" Winch.VelB="M.Vel"/>
    <Connection M.Force="Winch.ForceB"/>
  </INTERCONNECTIONS>
  <INITIALIZATION><InitialCondition M.Pos="0,0,{z1}"/></INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="3"/>
    <Integrator Method="BDF"><Tolerances RelTol="1e-11" AbsTol="1e-11"/></Integrator>
  </SIMULATION>
  <EVENTS>
    <Event Name="payout" When="t > 1" Action="{action}"/>
  </EVENTS>
</Contents>"#
        )
    };
    let mut sim = Simulation::from_xml_str(&xml("set Winch.RestLength = 1.5")).expect("builds");
    let mut rec = Recorder::new();
    sim.set_output_times((0..=30).map(|k| k as f64 / 10.0).collect());
    let out = sim.run(&mut rec).expect("runs");
    assert_eq!(out.events[0].actions, ["set Winch.RestLength"]);
    let z = rec.column("M.Pos[2]").unwrap();
    let omega = (k / m).sqrt();
    for (t, z) in rec.times().iter().zip(&z) {
        let exact = if *t <= 1.0 { z1 } else { z2 + (z1 - z2) * (omega * (t - 1.0)).cos() };
        assert!((z - exact).abs() < 1e-7, "t = {t}: {z} against {exact}");
    }
    // A parameter that cannot change, and an end that cannot part, are located errors.
    for (action, expected) in [
        ("set Winch.Damping = 1", "parameters of 'Winch' that can change: RestLength, Stiffness"),
        ("set Winch.Stiffness = 0", ""),
        ("release Winch.A", "has no end that can part"),
        ("release Wench.A", "did you mean 'Winch'?"),
    ] {
        let result = Simulation::from_xml_str(&xml(action));
        if expected.is_empty() {
            // Stiffness may change, but not to 0 (its pattern): refused when the event acts.
            let e = result.expect("builds").run(&mut Recorder::new()).expect_err("refused").to_string();
            assert!(e.contains("cannot change to or from 0") && e.contains("payout"), "{e}");
            continue;
        }
        let e = result.expect_err(action).to_string();
        assert!(e.contains(expected) && e.contains("16:"), "{action}: {e}");
    }
}

/// An event at one of an `AtEvents` observer's output times gives it one row there, not the
/// event's and the output's: the stop at t = 9 of `fixtures/events/bouncing_ball.xml`, on its
/// 0.01 s grid, and a log at t = 3.
#[test]
fn an_event_at_an_output_time_gives_one_row() {
    let xml = fixture("events/bouncing_ball.xml")
        .replace("</EVENTS>", r#"<Event Name="three" When="t > 3" Action="log"/></EVENTS>"#);
    let mut sim = Simulation::from_xml_str(&xml).expect("builds");
    let mut rec = Recorder::new();
    {
        let mut set = ObserverSet::new();
        let times: Vec<f64> = (0..=1200).map(|k| k as f64 / 100.0).collect();
        set.add_at_events(&mut rec, times.clone());
        sim.set_output_times(times);
        sim.run(&mut set).expect("runs");
    }
    assert_eq!(sim.stopped_by(), Some("done"));
    let times = rec.times();
    assert_eq!(times.iter().filter(|&&t| t == 3.0).count(), 1, "one row at the log");
    assert_eq!(times.iter().filter(|&&t| t == 9.0).count(), 1, "one row at the stop");
    assert_eq!(*times.last().unwrap(), 9.0);
    // Only the bounces (a row before and after each reset) repeat a time.
    let bounces = sim.events().iter().filter(|e| e.name == "bounce").count();
    assert_eq!(times.windows(2).filter(|w| w[0] == w[1]).count(), bounces);
}
