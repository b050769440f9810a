//! The sea: a JONSWAP record's statistics against its spectrum, the `WaveProbe` in a run,
//! and the input file's waves (DNV-RP-C205, 2010, §3.5.5).

mod common;

use std::f64::consts::PI;

use fhsim::config;
use fhsim::objects::environment::Environment;
use fhsim::objects::sea::spectrum::Jonswap;
use fhsim::simulation::Simulation;

/// The Environment of an input file whose `<Lib SimObject="Environment">` is `env`.
fn environment(env: &str) -> Result<Environment, String> {
    let xml = format!(
        r#"<Contents><OBJECTS>{env}</OBJECTS><SIMULATION><Timing TStart="0" TEnd="1"/><Integrator Method="BDF"/></SIMULATION></Contents>"#
    );
    let cfg = config::parse_str(&xml).map_err(|e| e.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("\n"))?;
    let o = cfg.objects.iter().find(|o| o.sim_object == "Environment").expect("the Environment");
    Environment::from_config(o).map_err(|e| e.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("\n"))
}

const JONSWAP: &str = r#"<Lib LibName="base" SimObject="Environment" Name="Sea">
  <Waves Type="jonswap" Hs="4" Tp="10" Gamma="3.3" Components="200" Seed="7"/>
</Lib>"#;

/// Welch's estimate of the one-sided spectral density (per rad/s) of `x` sampled every
/// `dt`: Hann-windowed segments of `n` samples overlapping by half, a direct DFT at the
/// frequencies `omegas`.
fn welch(x: &[f64], dt: f64, n: usize, omegas: &[f64]) -> Vec<f64> {
    let window: Vec<f64> = (0..n).map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos()).collect();
    let power: f64 = window.iter().map(|w| w * w).sum();
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let mut out = vec![0.0; omegas.len()];
    let mut segments = 0;
    let mut start = 0;
    while start + n <= x.len() {
        for (o, &w) in out.iter_mut().zip(omegas) {
            let (mut re, mut im) = (0.0, 0.0);
            for i in 0..n {
                let v = (x[start + i] - mean) * window[i];
                let phase = w * i as f64 * dt;
                re += v * phase.cos();
                im -= v * phase.sin();
            }
            // One-sided, per rad/s: 2 |X|² dt / (2π Σ w²).
            *o += 2.0 * (re * re + im * im) * dt / (2.0 * PI * power);
        }
        segments += 1;
        start += n / 2;
    }
    out.iter().map(|v| v / segments as f64).collect()
}

/// A 3-hour record at the origin of a JONSWAP sea (Hs 4 m, Tp 10 s, γ 3.3, 200 components):
/// Hs = 4√m0 within 3 %, the peak of its Welch spectrum at Tp, the spectrum within 15 % of
/// the target around the peak; one seed is one record, another seed another.
#[test]
fn a_jonswap_record_has_the_spectrum_it_was_drawn_from() {
    let env = environment(JONSWAP).unwrap();
    let sea = env.sea().expect("waves");
    assert_eq!(sea.components().len(), 200);
    let dt = 0.5;
    let record: Vec<f64> = (0..21_600).map(|i| sea.elevation(0.0, 0.0, i as f64 * dt)).collect();
    let mean = record.iter().sum::<f64>() / record.len() as f64;
    let m0 = record.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / record.len() as f64;
    let hs = 4.0 * m0.sqrt();
    assert!((hs / 4.0 - 1.0).abs() < 0.03, "Hs {hs}");
    // The components carry the spectrum's integral over the band (99 % of its m0).
    let target = Jonswap { hs: 4.0, tp: 10.0, gamma: 3.3 };
    let (lo, hi) = target.default_band();
    let carried: f64 = sea.components().iter().map(|c| c.amplitude * c.amplitude / 2.0).sum();
    let exact = target.integral(lo, hi, 4000);
    assert!((carried / exact - 1.0).abs() < 1e-9, "{carried} against {exact}");
    // Welch over 1024 s segments; the estimate averaged over 0.05 rad/s bands.
    let wp = 2.0 * PI / 10.0;
    let omegas: Vec<f64> = (0..=160).map(|k| 0.3 + k as f64 * 0.005).collect();
    let s = welch(&record, dt, 2048, &omegas);
    let band = |w0: f64| {
        let inside: Vec<usize> = (0..omegas.len()).filter(|&k| (omegas[k] - w0).abs() <= 0.025).collect();
        let est = inside.iter().map(|&k| s[k]).sum::<f64>() / inside.len() as f64;
        let exact = inside.iter().map(|&k| target.density(omegas[k])).sum::<f64>() / inside.len() as f64;
        (est, exact)
    };
    let peak = omegas[(0..omegas.len()).max_by(|&a, &b| s[a].total_cmp(&s[b])).unwrap()];
    assert!((peak - wp).abs() < 0.05, "peak at {peak} rad/s against {wp}");
    for w0 in [0.9 * wp, wp, 1.1 * wp, 1.25 * wp] {
        let (est, exact) = band(w0);
        assert!((est / exact - 1.0).abs() < 0.15, "at {w0}: {est} against {exact}");
    }
    // One seed, one sea; another seed, another.
    let again = environment(JONSWAP).unwrap();
    assert_eq!(again.sea().unwrap().components(), sea.components());
    let other = environment(&JONSWAP.replace(r#"Seed="7""#, r#"Seed="8""#)).unwrap();
    assert_ne!(other.sea().unwrap().elevation(0.0, 0.0, 100.0), sea.elevation(0.0, 0.0, 100.0));
}

/// A `WaveProbe` gives the sea's elevation, velocity (with the current) and pressure as
/// outputs of a run, at its fixed point.
#[test]
fn a_wave_probe_records_the_sea_in_a_run() {
    let env = r#"<Lib LibName="base" SimObject="Environment" Name="Sea" Depth="40" Current="0.3,0,0">
      <Waves Type="regular" Height="2" Period="8" Direction="30"/>
    </Lib>"#;
    let xml = format!(
        r#"<Contents>
  <OBJECTS>
    {env}
    <Lib LibName="base" SimObject="WaveProbe" Name="P" Position="5,3,4"/>
    <Lib LibName="base" SimObject="Equations" Name="Clock"><State Name="s" Initial="0" Rate="1"/></Lib>
  </OBJECTS>
  <SIMULATION><Timing TStart="0" TEnd="7.3"/><Integrator Method="BDF"/></SIMULATION>
  <OBSERVERS><Observer Type="Csv" File="p.csv" States="all" Outputs="P.Elevation, P.Velocity, P.Pressure"/></OBSERVERS>
</Contents>"#
    );
    let mut sim = Simulation::from_xml_str(&xml).expect("builds");
    let out = sim.run(&mut fhsim::observe::ObserverSet::new()).expect("runs");
    let value = |name: &str| {
        let found = out.final_outputs.iter().find(|(n, _)| n == name).map(|(_, v)| *v);
        found.unwrap_or_else(|| panic!("{name} in {:?}", out.final_outputs))
    };
    let sea = environment(env).unwrap();
    let k = sea.sea().unwrap().kinematics([5.0, 3.0, 4.0], 7.3);
    assert_eq!(value("P.Elevation[0]"), k.elevation);
    assert_eq!(value("P.Velocity[0]"), k.velocity[0] + 0.3);
    assert_eq!(value("P.Velocity[2]"), k.velocity[2]);
    assert_eq!(value("P.Pressure[0]"), k.pressure);
    assert!(k.pressure.abs() > 100.0, "a wave is there: {}", k.pressure);
}

/// The waves' errors are located, and what is parsed but not built yet is an error.
#[test]
fn wave_errors_are_located() {
    let bad = |waves: &str| {
        environment(&format!(r#"<Lib LibName="base" SimObject="Environment" Name="Sea">{waves}</Lib>"#))
            .expect_err(waves)
    };
    assert!(bad(r#"<Waves Type="airy" Height="1" Period="5"/>"#).contains("unknown Type 'airy'"));
    assert!(bad(r#"<Waves Type="regular" Period="5"/>"#).contains("needs Height or Amplitude"));
    assert!(bad(r#"<Waves Type="jonswap" Hs="4" Tp="-1"/>"#).contains("Hs and Tp must be > 0"));
    assert!(bad(r#"<Waves Type="jonswap" Hs="4" Tp="10" Spreading="cos3s"/>"#).contains("unknown Spreading"));
    assert!(bad(r#"<Waves Type="regular" Height="1" Period="5" Heigth="2"/>"#).contains("unknown parameter 'Heigth'"));
    assert!(bad(r#"<Swell/>"#).contains("valid: Waves"));
    // Attributes that would do nothing are errors.
    assert!(bad(r#"<Waves Type="jonswap" Hs="4" Tp="10" Directions="5"/>"#).contains("need Spreading"));
    let calm = environment(r#"<Lib LibName="base" SimObject="Environment" Name="Sea" Ramp="10"/>"#);
    assert!(calm.expect_err("no waves to ramp").contains("add <Waves>"));
    // A components file given as text only: it was not loaded.
    assert!(bad(r#"<Waves Type="components" File="sea.csv"/>"#).contains("the data file 'sea.csv' was not loaded"));
    assert!(bad(r#"<Waves Type="components"/>"#).contains("needs File"));
    let doppler =
        environment(r#"<Lib LibName="base" SimObject="Environment" Name="Sea" CurrentInteraction="doppler"/>"#);
    assert!(doppler.expect_err("no waves").contains("act on waves"));
    let blocked = environment(
        r#"<Lib LibName="base" SimObject="Environment" Name="Sea" Current="-3,0,0" CurrentInteraction="doppler">
           <Waves Type="regular" Height="1" Period="4"/></Lib>"#,
    );
    assert!(blocked.expect_err("blocked").contains("wave blocking"));
}

/// A sea of the user's components (`fixtures/sea/components.xml`, its file beside it): a
/// run from another folder finds the file relative to the input, and its probe records
/// Σ a cos(ω t − k (x cos β + y sin β) + φ) with k from the dispersion relation (bisection
/// here) to 1e-12; a bad line is an error at the `File` attribute that names the file's
/// line and column, exit code 2.
#[test]
fn a_components_file_beside_the_input_is_the_sea() {
    let dir = common::temp_dir("components");
    let stats = dir.join("stats.json");
    let input = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sea/components.xml");
    let out = common::run_command(&input, &dir, &stats).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("components_probe.csv")).unwrap();
    let (g, depth, p) = (9.80665, 25.0, [3.0, -4.0]);
    let wave_number = |omega: f64| {
        let (mut lo, mut hi) = (0.0f64, 10.0f64);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g * mid * (mid * depth).tanh() < omega * omega {
                lo = mid
            } else {
                hi = mid
            }
        }
        0.5 * (lo + hi)
    };
    let file =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sea/components.csv"))
            .unwrap();
    let rows: Vec<[f64; 4]> = file
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("omega"))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    assert_eq!(rows.len(), 4);
    let mut checked = 0;
    for line in csv.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (t, eta) = (v[0], v[1]);
        let exact: f64 = rows
            .iter()
            .map(|&[w, a, phi, dir]| {
                let b = dir.to_radians();
                a * (w * t - wave_number(w) * (p[0] * b.cos() + p[1] * b.sin()) + phi).cos()
            })
            .sum();
        assert!((eta - exact).abs() < 1e-12, "t {t}: {eta} against {exact}");
        checked += 1;
    }
    assert_eq!(checked, 21);

    // A bad line: located in the data file, at the File attribute.
    let bad_dir = common::temp_dir("components_bad");
    std::fs::write(bad_dir.join("sea.csv"), "0.5, 1, 0, 0\n0.6, 1.0e, 0, 0\n").unwrap();
    let model = std::fs::read_to_string(&input).unwrap().replace("components.csv", "sea.csv");
    std::fs::write(bad_dir.join("model.xml"), &model).unwrap();
    let out = common::run_command(&bad_dir.join("model.xml"), &bad_dir, &bad_dir.join("s.json")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    let line = model.lines().position(|l| l.contains("File=\"sea.csv\"")).unwrap() + 1;
    assert!(err.contains(&format!("model.xml:{line}:")), "{err}");
    assert!(err.contains("sea.csv:2:6: amplitude_m must be a finite number, got '1.0e'"), "{err}");
    std::fs::remove_file(bad_dir.join("sea.csv")).unwrap();
    let out = common::run_command(&bad_dir.join("model.xml"), &bad_dir, &bad_dir.join("s.json")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read the data file 'sea.csv'"));
}

/// `CurrentInteraction="doppler"`: a fixed probe still records the period given, the
/// wave number is the root of (ω − k U)² = g k tanh(k d) (bisection here), and the wave
/// crest passes x = 40 m when the phase says: the elevation there against the closed form.
#[test]
fn doppler_shifted_waves_keep_their_period_and_take_the_wave_number_of_the_current() {
    let (g, d, u, omega) = (9.80665, 30.0, 0.8, 2.0 * PI / 6.0);
    let env = environment(&format!(
        r#"<Lib LibName="base" SimObject="Environment" Name="Sea" Depth="{d}" Current="{u},0,0" CurrentInteraction="doppler" Stretching="none">
           <Waves Type="regular" Amplitude="1" Period="6"/></Lib>"#
    ))
    .unwrap();
    let (mut lo, mut hi) = (0.0f64, omega / u);
    for _ in 0..200 {
        let k = 0.5 * (lo + hi);
        if (g * k * (k * d).tanh()).sqrt() + k * u < omega {
            lo = k
        } else {
            hi = k
        }
    }
    let k = 0.5 * (lo + hi);
    let still = environment(&format!(
        r#"<Lib LibName="base" SimObject="Environment" Name="Sea" Depth="{d}"><Waves Type="regular" Amplitude="1" Period="6"/></Lib>"#
    ))
    .unwrap();
    let sea = env.sea().unwrap();
    assert!((sea.components()[0].k / k - 1.0).abs() < 1e-13);
    assert!(
        sea.components()[0].k < 0.95 * still.sea().unwrap().components()[0].k,
        "a following current lengthens the waves"
    );
    for t in [0.0, 1.7, 6.0, 9.9] {
        assert!((sea.elevation(40.0, 0.0, t) - (omega * t - k * 40.0).cos()).abs() < 1e-12);
        // One period later, the same elevation at a fixed point.
        assert!((sea.elevation(40.0, 0.0, t + 6.0) - sea.elevation(40.0, 0.0, t)).abs() < 1e-12);
    }
    // The horizontal orbital speed at the surface is a σ cosh(kd)/sinh(kd), σ = ω − k U.
    let v = sea.kinematics([0.0, 0.0, 0.0], 0.0).velocity[0];
    assert!((v - (omega - k * u) / (k * d).tanh()).abs() < 1e-12, "{v}");
}

/// A fixed vertical cylinder in deep-water Airy waves: a stiff line pinned at both ends
/// (0, 0, 40) and (0, 0, 0), stretched 10 % (1 MN), with Can = 1 (Cm = 2) and no drag (the
/// inertia regime). The horizontal force its supports take is the Morison inertia force on
/// the depth its nodes stand for, ∫ ρ Cm πD²/4 a ω² e^{−kz} dz over [l/2, L − l/2] (the
/// end half-segments belong to the supports), in amplitude to 1 %; the volume is the
/// unstretched line's (MoorDyn's V = l πD²/4 per segment), 1/1.1 of the depth's.
#[test]
fn a_fixed_cylinder_feels_the_morison_inertia_force() {
    let (a, period, d, n, depth) = (0.1, 8.0, 0.1, 20, 40.0);
    let xml = format!(
        r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Environment" Name="Sea" Stretching="none" Ramp="8">
      <Waves Type="regular" Amplitude="{a}" Period="{period}"/>
    </Lib>
    <Lib LibName="base" SimObject="Cable" Name="Pile" Segments="{n}" Length="36.3636" Diameter="{d}" MassPerLength="10"
         EA="1e7" DampingRatio="0.5" Can="1" InitialA="0,0,{depth}" InitialB="0,0,0"/>
  </OBJECTS>
  <INTERCONNECTIONS>
    <Connection Pile.PositionA="0,0,{depth}" Pile.VelocityA="0,0,0" Pile.PositionB="0,0,0" Pile.VelocityB="0,0,0"/>
  </INTERCONNECTIONS>
  <SIMULATION>
    <Timing TStart="0" TEnd="32"/>
    <Integrator Method="BDF"><Tolerances RelTol="1e-7" AbsTol="1e-7"/><SundialsExtra CVodeSetMaxOrd="2"/></Integrator>
  </SIMULATION>
  <OBSERVERS><Observer Type="Csv" File="pile.csv" Outputs="Pile.ForceA, Pile.ForceB"/></OBSERVERS>
</Contents>"#
    );
    let mut sim = Simulation::from_xml_str(&xml).expect("builds");
    let times: Vec<f64> = (0..=400).map(|k| 24.0 + k as f64 * 0.02).collect();
    sim.set_output_times(times);
    let mut rec = fhsim::observe::Recorder::new();
    sim.run(&mut rec).expect("runs");
    let (fa, fb) = (rec.column("Pile.ForceA[0]").unwrap(), rec.column("Pile.ForceB[0]").unwrap());
    let amplitude = fa.iter().zip(&fb).map(|(x, y)| (x + y).abs()).fold(0.0, f64::max);
    let (rho, g) = (1025.0, fhsim::objects::mass::STANDARD_GRAVITY);
    let omega = 2.0 * PI / period;
    let k = omega * omega / g;
    let l = depth / n as f64;
    let integral = ((-k * l / 2.0).exp() - (-k * (depth - l / 2.0)).exp()) / k;
    let volume_share = 36.3636 / depth;
    let exact = rho * 2.0 * PI * d * d / 4.0 * volume_share * a * omega * omega * integral;
    assert!((amplitude / exact - 1.0).abs() < 0.01, "{amplitude} N against {exact} N");
}

/// A free prism buoy (Height 3 m, waterplane 4 m², 6 t, heave added mass 3 t, ζ ≈ 0.05):
/// in calm water it oscillates at the period hydrostatics and its mass predict,
/// 2π/(ω_n √(1 − ζ²)) with ω_n² = ρ g A/(m + a₃₃); in long regular waves (30 s) it follows
/// the surface, its heave amplitude the wave's times the hydrostatic RAO
/// 1/√((1 − r²)² + (2ζr)²), r = ω/ω_n (≈ 1.01).
#[test]
fn a_free_prism_buoy_heaves_with_long_waves_at_its_hydrostatic_rao() {
    let (rho, g) = (1025.0, fhsim::objects::mass::STANDARD_GRAVITY);
    let (m, a33, area, c) = (6000.0, 3000.0, 4.0, 1900.0);
    let z0 = m / (rho * area) - 1.5; // the prism's centre at equilibrium
    let model = |waves: &str, z_start: f64, t_end: f64| {
        let ramp = if waves.is_empty() { "" } else { r#" Ramp="30""# };
        format!(
            r#"<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Environment" Name="Sea"{ramp}>{waves}</Lib>
    <Lib LibName="base" SimObject="Body/RigidBody" Name="Buoy" Mass="{m}" Inertia="8e3,8e3,4e3" CoG="0,0,1.2"
         Volume="12" Height="3" AddedMass="3000,3000,{a33},1e3,1e3,1e3" LinearDamping="1e3,1e3,{c},1e4,1e4,1e4"/>
  </OBJECTS>
  <INTERCONNECTIONS><Connection Buoy.Force="0,0,0" Buoy.Moment="0,0,0"/></INTERCONNECTIONS>
  <INITIALIZATION><InitialCondition Buoy.Pos="0,0,{z_start}"/></INITIALIZATION>
  <SIMULATION>
    <Timing TStart="0" TEnd="{t_end}"/>
    <Integrator Method="BDF"><Tolerances RelTol="1e-9" AbsTol="1e-9"/></Integrator>
  </SIMULATION>
</Contents>"#
        )
    };
    let heave = |xml: &str, dt: f64, t_end: f64| {
        let mut sim = Simulation::from_xml_str(xml).expect("builds");
        let n = (t_end / dt).round() as usize;
        sim.set_output_times((0..=n).map(|k| k as f64 * dt).collect());
        let mut rec = fhsim::observe::Recorder::new();
        sim.run(&mut rec).expect("runs");
        (rec.times().to_vec(), rec.column("Buoy.Pos[2]").unwrap())
    };
    let k = rho * g * area;
    let omega_n = (k / (m + a33)).sqrt();
    let zeta = c / (2.0 * (k * (m + a33)).sqrt());
    // Free decay from 0.2 m down: the period from the upward zero crossings, interpolated.
    let (t, z) = heave(&model("", z0 + 0.2, 20.0), 0.001, 20.0);
    let crossings: Vec<f64> = (1..t.len())
        .filter(|&i| z[i - 1] - z0 < 0.0 && z[i] - z0 >= 0.0)
        .map(|i| t[i - 1] + (t[i] - t[i - 1]) * (z0 - z[i - 1]) / (z[i] - z[i - 1]))
        .collect();
    assert!(crossings.len() >= 4, "{crossings:?}");
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let predicted = 2.0 * PI / (omega_n * (1.0 - zeta * zeta).sqrt());
    assert!((period / predicted - 1.0).abs() < 1e-3, "period {period} s against {predicted} s");
    // Long waves: the heave follows the surface (z − z0 ≈ −η), at the RAO.
    let (a, wave_period) = (0.5, 30.0);
    let (t, z) = heave(
        &model(&format!(r#"<Waves Type="regular" Amplitude="{a}" Period="{wave_period}"/>"#), z0, 180.0),
        0.05,
        180.0,
    );
    let amplitude = t.iter().zip(&z).filter(|(t, _)| **t >= 120.0).map(|(_, z)| (z - z0).abs()).fold(0.0, f64::max);
    let r = 2.0 * PI / wave_period / omega_n;
    let rao = 1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt();
    assert!((amplitude / (a * rao) - 1.0).abs() < 2e-3, "heave {amplitude} m against {} m", a * rao);
}

/// `<JacobianVerify/>` in waves: the line's analytical blocks agree with central
/// differences to 1e-3 everywhere but where the left-out waves' gradient lives (the
/// accelerations against the positions), which the report keeps apart; there the
/// difference stands well above the differences' rounding that the same state in calm
/// water shows (measured: 5.7e-4 relative to the stiffness entries, against 3e-8 calm).
#[test]
fn jacobian_verify_in_waves_keeps_the_left_out_gradient_apart() {
    // Softer than the fixture (EA 1e8 stretches a 5 m segment by less than the differences'
    // step, and they would straddle the kink where it goes slack).
    let text = common::fixture("sea/line_in_jonswap.xml").replace(r#"EA="1e8""#, r#"EA="1e6""#);
    assert!(text.contains(r#"EA="1e6""#));
    let mut sim = Simulation::from_xml_str(&text).unwrap();
    sim.advance_to(8.0).unwrap();
    let x = sim.state().values().to_vec();
    let report = sim.model_mut().verify_jacobian(8.0, &x);
    assert!(report.blocks_checked > 0);
    assert!(report.max_rel_error < 1e-3, "{:?}", report.worst.first());
    let left_out = report.max_left_out;
    let calm = text
        .replace(r#"<Waves Type="jonswap" Hs="2" Tp="8" Gamma="3.3" Components="50" Seed="3" Direction="20"/>"#, "")
        .replace(r#" Ramp="5""#, "");
    assert_ne!(calm, text);
    let mut still = Simulation::from_xml_str(&calm).unwrap();
    let report = still.model_mut().verify_jacobian(8.0, &x);
    assert_eq!(report.max_left_out, 0.0);
    assert!(report.max_rel_error < 1e-3, "{:?}", report.worst.first());
    println!("left out in waves {left_out:e}, calm rounding {:e}", report.max_rel_error);
    assert!(left_out > 20.0 * report.max_rel_error, "the waves' gradient {left_out} against {}", report.max_rel_error);
}
