//! fhsim's `Cable` against stored MoorDyn 2.7.2 results for the line of
//! `fixtures/marine/mooring_line_1000.xml` (200 m of chain in 1,000 segments, from an anchor on
//! the seabed in 50 m of water to a fairlead 1 m deep, 180 m away): the fairlead tension over
//! the fixture's 100 s surge run, and the line's static shape. The MoorDyn results, their
//! input file and how they were made are in `fixtures/marine/moordyn/` (README.md there);
//! `tools/moordyn/make_reference.py` makes them again.
//!
//! MoorDyn's frame has z up with the surface at z = 0; fhsim's fixture has z down, with the
//! seabed at z = 50: a MoorDyn point (x, y, z) is fhsim's (x, y, −z).

mod common;

use std::path::PathBuf;

use fhsim::objects::catenary::Catenary;
use fhsim::simulation::Simulation;

/// A file of `fixtures/marine/moordyn/`; a missing or unreadable file fails the test.
fn reference(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/marine/moordyn").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    read_csv(&text)
}

/// A CSV file with one header line: its column names and its rows of numbers.
fn read_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().expect("an empty CSV file").split(',').map(|s| s.trim().to_string()).collect();
    let rows = lines
        .map(|l| l.split(',').map(|s| s.trim().parse::<f64>().unwrap_or_else(|e| panic!("{l:?}: {e}"))).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// The fairlead tension of fhsim's run of the fixture (`fhsim run`, its CSV observer, every
/// 0.1 s for 100 s) against MoorDyn's, the tension of the top segment (its `GetLineFairTen`,
/// the tension and internal damping of segment N, which is what fhsim's `ForceB` is: the
/// force the line exerts on its end point).
#[test]
fn the_fairlead_tension_of_the_1000_segment_line_follows_moordyn() {
    let (md_header, md_rows) = reference("fairlead_tension.csv");
    let (md_t, md_f) = (column(&md_header, "time"), column(&md_header, "seg_tension"));

    let dir = common::temp_dir("moordyn-reference");
    let fixture = common::root().join("fixtures/marine/mooring_line_1000.xml");
    let stats = dir.join("stats.json");
    let out = common::run_command(&fixture, &dir, &stats).output().expect("run fhsim");
    assert!(out.status.success(), "fhsim run failed: {}", String::from_utf8_lossy(&out.stderr));
    let (fh_header, fh_rows) = read_csv(&std::fs::read_to_string(dir.join("fairlead.csv")).unwrap());
    let t_col = column(&fh_header, "Time");
    let f_cols: Vec<usize> = (0..3).map(|k| column(&fh_header, &format!("Line.ForceB[{k}]"))).collect();
    let _ = std::fs::remove_dir_all(&dir);

    assert_eq!(fh_rows.len(), md_rows.len(), "fhsim writes {} rows, MoorDyn {}", fh_rows.len(), md_rows.len());
    assert_eq!(md_rows.len(), 1001, "the series covers 0 to 100 s every 0.1 s");
    let mut sum_sq = 0.0;
    let mut worst: f64 = 0.0;
    for (fh, md) in fh_rows.iter().zip(&md_rows) {
        assert!((fh[t_col] - md[md_t]).abs() < 1e-6, "output times {} and {}", fh[t_col], md[md_t]);
        let tension = f_cols.iter().map(|&c| fh[c] * fh[c]).sum::<f64>().sqrt();
        let d = tension - md[md_f];
        sum_sq += d * d;
        worst = worst.max(d.abs());
    }
    let mean = md_rows.iter().map(|r| r[md_f]).sum::<f64>() / md_rows.len() as f64;
    let rms = (sum_sq / md_rows.len() as f64).sqrt() / mean;
    let worst = worst / mean;
    // Measured 2026-12-23: RMS 3.85e-4 of MoorDyn's mean tension (144.3 kN), at worst 4.11e-3
    // (as tools/moordyn/compare.py reports); bounds 6e-4 and 6e-3.
    assert!(rms <= 6e-4, "RMS difference {rms:e} of the mean tension {mean} N");
    assert!(worst <= 6e-3, "largest difference {worst:e} of the mean tension {mean} N");
}

/// The nodes of a stored MoorDyn line of `segments` segments, in fhsim's frame.
fn moordyn_nodes(name: &str, segments: usize) -> Vec<[f64; 3]> {
    let (header, rows) = reference(name);
    let (cx, cy, cz) = (column(&header, "x"), column(&header, "y"), column(&header, "z"));
    let nodes: Vec<[f64; 3]> = rows.iter().map(|r| [r[cx], r[cy], -r[cz]]).collect();
    assert_eq!(nodes.len(), segments + 1, "{name}: the nodes of {segments} segments");
    assert!(dist(nodes[0], ANCHOR) < 1e-9 && dist(nodes[segments], FAIRLEAD) < 1e-9, "{name}: the ends");
    nodes
}

/// The fixture's anchor and (initial) fairlead, fhsim's frame.
const ANCHOR: [f64; 3] = [-180.0, 0.0, 50.0];
const FAIRLEAD: [f64; 3] = [0.0, 0.0, 1.0];

fn dist(p: [f64; 3], q: [f64; 3]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// fhsim's initial state of the fixture in `segments` segments (the elastic catenary relaxed
/// onto the discrete line's static equilibrium: `Cable`'s initial shape): its free nodes.
fn fhsim_initial_nodes(segments: usize) -> Vec<[f64; 3]> {
    let text = common::fixture("marine/mooring_line_1000.xml")
        .replace(r#"Segments="1000""#, &format!(r#"Segments="{segments}""#));
    let sim = Simulation::from_xml_str(&text).unwrap();
    let x = sim.state().values();
    assert_eq!(x.len(), 6 * (segments - 1));
    x.chunks(6).map(|n| [n[0], n[1], n[2]]).collect()
}

/// The same discrete line at rest in both programs: MoorDyn's static solve of the line in 100
/// segments, converged far beyond MoorDyn's default (threshIC 1e-7: the stored nodes' force
/// residual is below 0.02 N per node, against a node weight of 2,784 N), against fhsim's
/// initial state of the same line. Both lay the grounded part into the seabed spring.
#[test]
fn the_static_line_matches_moordyns_static_solve() {
    let md = moordyn_nodes("static_nodes_100.csv", 100);
    let fh = fhsim_initial_nodes(100);
    let worst = fh.iter().zip(&md[1..100]).map(|(p, q)| dist(*p, *q)).fold(0.0, f64::max);
    // Measured 2026-12-23: 1.5e-5 m; bound 3e-5 m.
    assert!(worst <= 3e-5, "a node {worst} m from MoorDyn's");
}

/// The elastic catenary of `objects/catenary.rs` (continuous, on a rigid seabed) against the
/// nodes of MoorDyn's lines at rest: the grounded part, away from the anchor and the
/// touchdown, lies stretched by H/EA and pressed into MoorDyn's seabed spring by the weight,
/// δ = w/(k_b d); the suspended part, away from the touchdown, follows the catenary to within
/// what the discrete line and the elastic seabed (a touchdown spread over metres) change.
#[test]
fn the_elastic_catenary_matches_moordyns_static_lines() {
    // The fixture's line: 150 kg/m of 0.1 m diameter in water of 1025 kg/m³, on a seabed of
    // 3e6 Pa/m.
    let w = (150.0 - 1025.0 * std::f64::consts::PI * 0.01 / 4.0) * fhsim::objects::environment::STANDARD_GRAVITY;
    let delta = w / (3e6 * 0.1);
    let c = Catenary::solve(180.0, 49.0, 200.0, w, 5e8, true).unwrap();
    let touchdown = c.grounded;
    // The largest differences (grounded x, grounded z − δ, suspended) of a stored line.
    let compare = |name: &str, segments: usize| {
        let md = moordyn_nodes(name, segments);
        let mut worst = [0.0_f64; 3];
        for (i, p) in md.iter().enumerate() {
            let s = 200.0 * i as f64 / segments as f64;
            let (h, up) = c.position(s);
            let (dx, dz) = (p[0] - (ANCHOR[0] + h), p[2] - (ANCHOR[2] - up));
            if s > 5.0 && s < touchdown - 10.0 {
                worst[0] = worst[0].max(dx.abs());
                worst[1] = worst[1].max((dz - delta).abs());
            } else if s > touchdown + 10.0 {
                worst[2] = worst[2].max(dx.hypot(dz));
            }
        }
        worst
    };
    // MoorDyn's static solve in 100 segments, converged (as above).
    let [gx, gz, suspended] = compare("static_nodes_100.csv", 100);
    // Measured 2026-12-23: grounded x 6.5e-6 m (of a stretch H s/EA of up to 1.6 cm), grounded
    // z − δ 6.9e-7 m (δ = 4.6 mm), suspended 3.1e-3 m; bounds 1e-5, 1.5e-6 and 4e-3 m.
    assert!(gx <= 1e-5, "100 segments: a grounded node {gx} m from the catenary along x");
    assert!(gz <= 1.5e-6, "100 segments: a grounded node {gz} m from the catenary's depth + {delta} m");
    assert!(suspended <= 4e-3, "100 segments: a suspended node {suspended} m from the catenary");
    // The 1,000 segments the surge run starts from, after MoorDyn's static solve at its
    // default threshIC 0.001, which stops before the discrete equilibrium (its end tensions
    // still differ in H by 57 N, and fhsim's equilibrium is 1.7 mm away), close to the
    // continuous catenary.
    let [gx, gz, suspended] = compare("initial_nodes_1000.csv", 1000);
    // Measured 2026-12-23: grounded x 9.9e-6 m, grounded z − δ 5.5e-7 m, suspended 5.9e-5 m;
    // bounds 1.5e-5, 1e-6 and 1e-4 m.
    assert!(gx <= 1.5e-5, "1000 segments: a grounded node {gx} m from the catenary along x");
    assert!(gz <= 1e-6, "1000 segments: a grounded node {gz} m from the catenary's depth + {delta} m");
    assert!(suspended <= 1e-4, "1000 segments: a suspended node {suspended} m from the catenary");
}

/// MoorDyn's WD0050 chain (410 segments) with its fairlead held still at the surface, in a
/// regular wave and in a JONSWAP sea of listed components, against MoorDyn 2.7.2's fairlead
/// tension series in `fixtures/sea/moordyn/` (`tools/moordyn/waves.py --reference` makes
/// them; `fixtures/sea/moordyn/README.md`): the RMS of the difference at most 10 % of the
/// RMS of MoorDyn's fluctuation about its mean, the means within 0.2 %.
#[test]
fn the_wd0050_line_in_waves_follows_moordyn() {
    for case in ["regular", "jonswap"] {
        let path = common::root().join(format!("fixtures/sea/moordyn/wd0050_{case}.csv"));
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let (md_header, md_rows) = read_csv(&text);
        let (md_t, md_f) = (column(&md_header, "time"), column(&md_header, "seg_tension"));
        let dir = common::temp_dir(&format!("moordyn-waves-{case}"));
        // From MoorDyn's static shape, as tools/moordyn/waves.py runs it (MoorDyn's solver
        // stops short of the discrete equilibrium; the relaxation would count as a
        // difference). The model is written beside the fixture, for its components file.
        let fixture = common::root().join(format!("fixtures/sea/wd0050_{case}.xml"));
        let text = std::fs::read_to_string(&fixture).unwrap();
        let (_, nodes) = read_csv(
            &std::fs::read_to_string(common::root().join("fixtures/sea/moordyn/wd0050_initial_nodes.csv")).unwrap(),
        );
        assert_eq!(nodes.len(), 409, "the interior nodes of 410 segments");
        let values: Vec<String> = nodes.iter().map(|n| format!("{},{},{},0,0,0", n[0], n[1], n[2])).collect();
        let ic = format!(
            "  <INITIALIZATION>\n    <InitialCondition Line.Nodes=\"{}\"/>\n  </INITIALIZATION>\n  <SIMULATION>",
            values.join(",")
        );
        let model = dir.join(format!("wd0050_{case}.xml"));
        std::fs::write(&model, text.replacen("  <SIMULATION>", &ic, 1)).unwrap();
        if case == "jonswap" {
            std::fs::copy(common::root().join("fixtures/sea/wd0050_jonswap.csv"), dir.join("wd0050_jonswap.csv"))
                .unwrap();
        }
        let out = common::run_command(&model, &dir, &dir.join("stats.json")).output().expect("run fhsim");
        assert!(out.status.success(), "{case}: {}", String::from_utf8_lossy(&out.stderr));
        let (fh_header, fh_rows) = read_csv(&std::fs::read_to_string(dir.join(format!("wd0050_{case}.csv"))).unwrap());
        let _ = std::fs::remove_dir_all(&dir);
        let f_cols: Vec<usize> = (0..3).map(|k| column(&fh_header, &format!("Line.ForceB[{k}]"))).collect();
        assert_eq!(fh_rows.len(), md_rows.len(), "{case}: rows");
        let md: Vec<f64> = md_rows.iter().map(|r| r[md_f]).collect();
        let fh: Vec<f64> = fh_rows.iter().map(|r| f_cols.iter().map(|&c| r[c] * r[c]).sum::<f64>().sqrt()).collect();
        for (a, b) in fh_rows.iter().zip(&md_rows) {
            assert!((a[column(&fh_header, "Time")] - b[md_t]).abs() < 1e-6);
        }
        let n = md.len() as f64;
        let mean = md.iter().sum::<f64>() / n;
        let fluctuation = (md.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        let rms = (md.iter().zip(&fh).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / n).sqrt();
        let fh_mean = fh.iter().sum::<f64>() / n;
        println!(
            "{case}: RMS difference {:.2} % of MoorDyn's fluctuation ({fluctuation:.0} N), means {mean:.0} and {fh_mean:.0} N",
            100.0 * rms / fluctuation
        );
        assert!(fluctuation > 1e3, "{case}: the waves move the tension ({fluctuation} N RMS)");
        assert!(rms <= 0.10 * fluctuation, "{case}: RMS difference {rms} N of a fluctuation of {fluctuation} N");
        assert!((fh_mean / mean - 1.0).abs() <= 2e-3, "{case}: means {fh_mean} and {mean}");
    }
}
