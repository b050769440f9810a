//! `Simulation::geometry` on every marine fixture: at the start, each drawn position equals
//! the state or output its columns name, a line's end points equal the ports (or the
//! constants) its connections give them, measured by a second simulation that observes those
//! ports itself; the meshes' bars and the bodies' solids follow from the objects' attributes.

mod common;

use common::root;
use fhsim::config::{self, Source};
use fhsim::geometry::{Coord, Geometry, MeshKind, Shape, Solid};
use fhsim::observe::Recorder;
use fhsim::simulation::Simulation;

const FIXTURES: [&str; 15] = [
    "marine/body_chain10.xml",
    "marine/bridle_psi.xml",
    "marine/bridle_t.xml",
    "marine/cable_ring.xml",
    "marine/moored_buoy.xml",
    "marine/mooring_line_1000.xml",
    "marine/mooring_ring6.xml",
    "marine/net_cage.xml",
    "marine/two_buoys.xml",
    "marine/wd0050_surge.xml",
    "sea/components.xml",
    "sea/line_in_jonswap.xml",
    "sea/wd0050_jonswap.xml",
    "sea/wd0050_regular.xml",
    "checkpoint/net_cage_dirk.xml",
];

/// The recorded row at the start: (names, values).
fn first_row(sim: &mut Simulation) -> (Vec<String>, Vec<f64>) {
    let t0 = sim.t_start();
    sim.set_output_times(vec![t0]);
    let mut rec = Recorder::new();
    sim.run_to(&mut rec, t0).unwrap();
    assert_eq!(rec.times(), [t0], "one row at the start");
    (rec.names().to_vec(), rec.row(0).to_vec())
}

/// The value of output `Src.Port` at the start, from a simulation of `text` that observes it.
fn port_at_start(path: &std::path::Path, port: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let observer = format!(r#"<OBSERVERS><Observer Type="Csv" File="x.csv" TOutput="0" Outputs="{port}"/>"#);
    let text = text.replacen("<OBSERVERS>", &observer, 1);
    let text = if text.contains("<OBSERVERS>") {
        text
    } else {
        text.replace("</Contents>", &format!("{observer}</OBSERVERS></Contents>"))
    };
    let mut cfg = config::parse_str(&text).unwrap();
    config::load_data_files(&mut cfg, path.parent().unwrap()).unwrap();
    let mut sim = Simulation::new(&cfg).unwrap();
    let (names, row) = first_row(&mut sim);
    (0..).map_while(|k| names.iter().position(|n| *n == format!("{port}[{k}]")).map(|j| row[j])).collect()
}

fn attr(cfg: &config::SimConfig, object: &str, name: &str) -> Option<f64> {
    let o = cfg.objects.iter().find(|o| o.name == object)?;
    o.params.iter().find(|a| a.name == name).and_then(|a| a.value.trim().parse().ok())
}

#[test]
fn every_marine_fixture_draws_its_positions_from_the_states_and_ports_they_name() {
    for file in FIXTURES {
        let path = root().join("fixtures").join(file);
        let cfg = config::parse_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let mut sim = Simulation::from_xml_file(&path).unwrap();
        let n_states = sim.model().n_states();
        let geometry = sim.geometry();
        let (names, row) = first_row(&mut sim);
        assert!(!geometry.shapes.is_empty(), "{file}: no shape");
        let mut ends_checked = 0;
        for drawn in &geometry.shapes {
            let (object, shape) = (drawn.object.as_str(), &drawn.shape);
            for (p, position) in shape.positions().into_iter().zip(Geometry::positions_at(shape, &row)) {
                for (c, coord) in p.iter().enumerate() {
                    match *coord {
                        Coord::Column(k) if k < n_states => {
                            let name = &names[k];
                            assert!(name.starts_with(&format!("{object}.")), "{file}: {object} draws {name}");
                            assert_eq!(sim.state_by_name(name), Some(row[k]), "{file}: {name}");
                        }
                        Coord::Column(k) => {
                            // An end on another object's output: the port one of the object's
                            // connections names, with the value that port has.
                            let (port, index) = names[k].rsplit_once('[').unwrap();
                            let connected = cfg.connections.iter().any(|conn| {
                                conn.input.object == object
                                    && matches!(&conn.source, Source::Sum(t) if t.len() == 1 && format!("{}.{}", t[0].object, t[0].port) == port)
                            });
                            assert!(connected, "{file}: {object} draws {port}, which no connection of it reads");
                            let value =
                                port_at_start(&path, port)[index.trim_end_matches(']').parse::<usize>().unwrap()];
                            assert_eq!(position[c].to_bits(), value.to_bits(), "{file}: {object} at {}", names[k]);
                            ends_checked += 1;
                        }
                        Coord::Value { value } => {
                            // A fixed end: a constant in one of the object's connections, or
                            // an attribute of its own.
                            let constant = cfg.connections.iter().any(|conn| {
                                conn.input.object == object
                                    && matches!(&conn.source, Source::Constant(v) if v.get(c) == Some(&value))
                            });
                            let own = cfg.objects.iter().find(|o| o.name == object).is_some_and(|o| {
                                o.params
                                    .iter()
                                    .any(|a| a.value.split([',', ';']).any(|v| v.trim().parse() == Ok(value)))
                            });
                            assert!(constant || own, "{file}: {object} draws the fixed {value}, given nowhere");
                            ends_checked += 1;
                        }
                    }
                }
            }
            check_shape(file, &cfg, object, shape);
            // Every bar joins two nodes about its length apart: a line's end drawn at the
            // wrong port would be a line's length away from its first node.
            if let Shape::Mesh { bars, .. } = shape {
                let xyz = Geometry::positions_at(shape, &row);
                for b in bars {
                    let (p, q) = (xyz[b.a as usize], xyz[b.b as usize]);
                    let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                    assert!(
                        d > 0.2 * b.rest_length && d < 1.5 * b.rest_length,
                        "{file}: {object}: a bar of {} m spans {d} m",
                        b.rest_length
                    );
                }
            }
        }
        let lines =
            geometry.shapes.iter().filter(|s| matches!(s.shape, Shape::Mesh { kind: MeshKind::Line, .. })).count();
        let closed =
            cfg.objects.iter().filter(|o| o.params.iter().any(|a| a.name == "Closed" || a.name == "Radius")).count();
        assert!(lines == 0 || ends_checked > 0 || closed > 0, "{file}: no end point checked");
        let environment = cfg.objects.iter().find(|o| o.sim_object == "Environment");
        assert_eq!(geometry.seabed, environment.and_then(|o| attr(&cfg, &o.name, "Depth")), "{file}: seabed");
        let waves = cfg.objects.iter().any(|o| o.children.iter().any(|c| c.name == "Waves"));
        assert_eq!(geometry.surface.is_some(), waves, "{file}: the sea surface");
        // The bounds are the smallest box around every position at the start.
        let mut bounds = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
        for drawn in &geometry.shapes {
            for p in Geometry::positions_at(&drawn.shape, &row) {
                for k in 0..3 {
                    bounds[0][k] = bounds[0][k].min(p[k]);
                    bounds[1][k] = bounds[1][k].max(p[k]);
                }
            }
        }
        assert_eq!(geometry.bounds, bounds, "{file}: bounds");
    }
}

/// A line's bars add up to its length, one per segment; a body's solid follows from its
/// `Volume` and `Height`.
fn check_shape(file: &str, cfg: &config::SimConfig, object: &str, shape: &Shape<Coord>) {
    let sim_object = |name: &str| cfg.objects.iter().find(|o| o.name == name).unwrap().sim_object.clone();
    match shape {
        Shape::Mesh { bars, nodes, .. } => {
            for b in bars {
                assert!(
                    (b.a as usize) < nodes.len() && (b.b as usize) < nodes.len(),
                    "{file}: {object}: a bar off the mesh"
                );
                assert!(b.rest_length > 0.0 && b.ea > 0.0, "{file}: {object}");
            }
            if sim_object(object) == "Cable" {
                let (segments, length) = (attr(cfg, object, "Segments").unwrap(), attr(cfg, object, "Length").unwrap());
                assert_eq!(bars.len(), segments as usize, "{file}: {object}: one bar per segment");
                let total: f64 = bars.iter().map(|b| b.rest_length).sum();
                assert!((total - length).abs() < 1e-9 * length, "{file}: {object}: bars {total} m, line {length} m");
                if let Some(ea) = attr(cfg, object, "EA") {
                    assert!(bars.iter().all(|b| (b.ea - ea).abs() <= 1e-9 * ea), "{file}: {object}: EA");
                }
            }
        }
        Shape::Body { solid, .. } => {
            let (volume, height) = (attr(cfg, object, "Volume").unwrap_or(0.0), attr(cfg, object, "Height"));
            match (*solid, height) {
                (Solid::Cylinder { radius, height: h }, Some(height)) => {
                    assert_eq!(h, height, "{file}: {object}");
                    let v = std::f64::consts::PI * radius * radius * h;
                    assert!(
                        (v - volume).abs() < 1e-9 * volume,
                        "{file}: {object}: the cylinder holds {v} m³, not {volume}"
                    );
                }
                (Solid::Sphere { radius }, None) => {
                    let v = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
                    assert!((v - volume).abs() < 1e-9 * volume, "{file}: {object}: the sphere holds {v} m³");
                }
                (Solid::Box { .. }, _) => assert_eq!(volume, 0.0, "{file}: {object}"),
                other => panic!("{file}: {object}: {other:?} for Volume {volume}, Height {height:?}"),
            }
        }
        Shape::Point { .. } => {}
    }
}

#[test]
fn the_sea_surface_follows_the_waves_and_the_geometry_serializes() {
    let path = root().join("fixtures/sea/line_in_jonswap.xml");
    let mut sim = Simulation::from_xml_file(&path).unwrap();
    let geometry = sim.geometry();
    let grid = geometry.surface.clone().expect("waves: a surface");
    assert_eq!((grid.x.len(), grid.y.len()), (33, 33));
    // The probe at (0, 0) records the elevation the surface has there.
    let mut rec = Recorder::new();
    sim.run_to(&mut rec, 8.0).unwrap();
    let eta = rec.column("Probe.Elevation[0]").unwrap();
    let t = rec.times().to_vec();
    let k = t.len() - 1;
    assert!(eta[k].abs() > 1e-3, "the sea moves at t = {}", t[k]);
    assert_eq!(sim.sea_elevation(t[k], 0.0, 0.0).to_bits(), eta[k].to_bits());
    let json = serde_json::to_value(&geometry).unwrap();
    assert_eq!(json["shapes"].as_array().unwrap().len(), geometry.shapes.len());
    assert_eq!(json["seabed"], 30.0);
}
