//! `NetCage`: a cylindrical aquaculture net of `NodesAround` nodes around × `Rings` rings,
//! hung from a top ring given by input ports, with a sinker on the bottom ring.
//!
//! ```text
//!   ring 0 (the top, z = Center z): end points, inputs PositionTop{j}, VelocityTop{j},
//!   outputs ForceTop{j}; rings 1 … K−1: free nodes (6 states each), node (k, j) at angle
//!   2πj/M, depth k·Depth/(K−1) below the top.
//!   bars: around each free ring (chords of length a = 2R sin(π/M)) and down each meridian
//!   (length h = Depth/(K−1)), tension only, with axial damping (`DampingRatio`)
//! ```
//!
//! Each bar stands for the strip of netting around it and is the `Cable`'s lumped-mass
//! segment (`objects/line_network/`, MoorDyn's law): the net's hydrodynamic load is a
//! Morison cross-flow drag on the bars, relative to the current. A mesh cell a × h of
//! solidity Sn (`Solidity`: the projected twine area over the outline area) has the
//! projected area Sn·a·h; half is given to the cell's horizontal bar and half to its
//! vertical bar, as the drag diameters d = Sn·h/2 (horizontal) and d = Sn·a/2 (vertical),
//! with the normal drag coefficient `Cd` (default 1.2, the cross-flow coefficient of a
//! circular twine at the twine Reynolds numbers of a cage in a current) and no tangential
//! drag. This is the "Morison model" of net loads (Moe-Føre et al., "Structural response of
//! high solidity net cage models in uniform flow", J. Fluids Struct. 65, 2016); the screen
//! model of Kristiansen & Faltinsen (2012), which adds the lift of the panels and the
//! shielding between the upstream and downstream netting, is not implemented, so the drag on
//! a cage of high solidity is overestimated (both nets see the free stream).
//!
//! Mass: `MassPerArea` (kg/m², in air) split between the bars in the same way, of material
//! `Density` (default 1140 kg/m³, nylon) for the buoyancy; no added mass. `SinkerMass` (kg, in
//! air, of `SinkerDensity`, default 7850 kg/m³) is spread evenly over the bottom ring's nodes.
//! `EA` is the axial stiffness of one bar (N). Initial shape: the undeformed cylinder of
//! `Radius` around `Center`.

use std::f64::consts::PI;

use super::environment::Environment;
use super::line_network::{port_ends, ported_network_methods, LineNetwork, LineProps, NodeRef, Segment, NODE};
use super::params::ParamReader;
use super::{Analytical, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

/// The most nodes of one cage.
pub use super::line_network::MAX_NODES;

/// The netting, shared with `NetPanel`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct NetMaterial {
    /// `Solidity` Sn: projected twine area over outline area.
    pub solidity: f64,
    /// `Cd`: the bars' cross-flow drag coefficient.
    pub cd: f64,
    /// `MassPerArea`, kg/m² in air.
    pub mass_per_area: f64,
    /// `Density` of the twine material, kg/m³.
    pub density: f64,
    /// `EA` of one bar, N.
    pub ea: f64,
    /// `DampingRatio` of the bars' axial damping.
    pub damping_ratio: f64,
}

impl Default for NetMaterial {
    fn default() -> Self {
        NetMaterial { solidity: 0.2, cd: 1.2, mass_per_area: 0.0, density: 1140.0, ea: 0.0, damping_ratio: 0.5 }
    }
}

impl NetMaterial {
    /// The netting's parameters from a `<Lib>` (`MassPerArea` and `EA` required).
    pub fn read(r: &mut ParamReader<'_>) -> Self {
        let d = NetMaterial::default();
        NetMaterial {
            solidity: r.f64_or("Solidity", d.solidity),
            cd: r.f64_or("Cd", d.cd),
            mass_per_area: r.f64_required("MassPerArea"),
            density: r.f64_or("Density", d.density),
            ea: r.f64_required("EA"),
            damping_ratio: r.f64_or("DampingRatio", d.damping_ratio),
        }
    }

    /// The netting's parameter errors.
    pub fn check(&self, e: &mut Vec<ParamError>) {
        for (name, v) in [("MassPerArea", self.mass_per_area), ("Density", self.density), ("EA", self.ea)] {
            ParamError::positive(e, name, v);
        }
        if !(self.solidity > 0.0 && self.solidity < 1.0) {
            e.push(ParamError::new(
                "Solidity",
                format!("parameter 'Solidity' must lie in (0, 1), got {}", self.solidity),
            ));
        }
        ParamError::non_negative(e, "Cd", self.cd);
        ParamError::non_negative(e, "DampingRatio", self.damping_ratio);
    }
}

/// A bar of length `l` standing for a strip of netting `width` wide: half of the mass and of
/// the projected twine area of the mesh cells it borders (see the module documentation).
pub(crate) fn net_bar(m: &NetMaterial, l: f64, width: f64) -> LineProps {
    let mass_per_length = m.mass_per_area * width / 2.0;
    let ba = m.damping_ratio * l * (m.ea * mass_per_length).sqrt();
    LineProps {
        cdn: m.cd,
        volume_per_length: mass_per_length / m.density,
        ..LineProps::line(l, m.solidity * width / 2.0, mass_per_length, m.ea, ba)
    }
}

/// The parameters as given.
#[derive(Clone, Debug, PartialEq)]
struct CageParams {
    around: usize,
    rings: usize,
    radius: f64,
    depth: f64,
    material: NetMaterial,
    sinker_mass: f64,
    sinker_density: f64,
    center: [f64; 3],
}

/// A cylindrical net cage (see the module documentation).
#[derive(Clone, Debug)]
pub struct NetCage {
    sig: Signature,
    p: CageParams,
    network: LineNetwork,
}

impl NetCage {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "NetCage";

    /// From a `<Lib SimObject="NetCage">` element.
    pub fn from_config(cfg: &ObjectConfig, env: &Environment) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let around = r.usize_required("NodesAround", 3);
        let rings = r.usize_required("Rings", 2);
        let p = CageParams {
            around,
            rings,
            radius: r.f64_required("Radius"),
            depth: r.f64_required("Depth"),
            material: NetMaterial::read(&mut r),
            sinker_mass: r.f64_or("SinkerMass", 0.0),
            sinker_density: r.f64_or("SinkerDensity", 7850.0),
            center: {
                let c = r.vec_or("Center", &[0.0; 3]);
                [c[0], c[1], c[2]]
            },
        };
        let cage = NetCage::new(&cfg.name, p, env);
        r.check(&cage);
        r.finish(false)?;
        Ok(cage)
    }

    fn new(name: &str, p: CageParams, env: &Environment) -> Self {
        let valid = p.around >= 3 && p.rings >= 2 && p.around.saturating_mul(p.rings) <= MAX_NODES;
        let (m, k) = if valid { (p.around, p.rings) } else { (3, 2) };
        let free = |ring: usize, j: usize| NodeRef::Free((ring - 1) * m + j % m);
        let node = |ring: usize, j: usize| if ring == 0 { NodeRef::End(j % m) } else { free(ring, j) };
        let a = 2.0 * p.radius * (PI / m as f64).sin();
        let h = p.depth / (k - 1) as f64;
        // Props 0: the horizontal bars (drag width h), 1: the vertical bars (width a).
        let props = [net_bar(&p.material, a, h), net_bar(&p.material, h, a)];
        let mut segments = Vec::new();
        for ring in 1..k {
            for j in 0..m {
                segments.push(Segment { a: free(ring, j), b: free(ring, j + 1), props: 0 });
            }
        }
        for ring in 0..k - 1 {
            for j in 0..m {
                segments.push(Segment { a: node(ring, j), b: node(ring + 1, j), props: 1 });
            }
        }
        let sinker = p.sinker_mass / m as f64;
        let sinker_weight = (sinker - env.water_density * sinker / p.sinker_density) * env.gravity;
        let sinkers: Vec<(usize, f64, f64)> = (0..m).map(|j| ((k - 2) * m + j, sinker, sinker_weight)).collect();
        let network = LineNetwork::new((k - 1) * m, m, &segments, &props, &sinkers, env);
        let mut inputs: Vec<PortSpec> = (0..m).map(|j| PortSpec::new(format!("PositionTop{j}"), 3)).collect();
        inputs.extend((0..m).map(|j| PortSpec::new(format!("VelocityTop{j}"), 3)));
        let outputs = (0..m).map(|j| PortSpec::new(format!("ForceTop{j}"), 3)).collect();
        NetCage {
            sig: Signature {
                name: name.into(),
                states: vec![PortSpec::new("Nodes", NODE * (k - 1) * m)],
                inputs,
                outputs,
            },
            p,
            network,
        }
    }

    /// The nodes around.
    pub fn nodes_around(&self) -> usize {
        self.network.n_ends()
    }

    /// The initial position of node `j` of ring `ring` (ring 0: the top).
    pub fn initial_position(&self, ring: usize, j: usize) -> [f64; 3] {
        let (m, k) = (self.nodes_around(), self.sig.states[0].width / NODE / self.nodes_around() + 1);
        let theta = 2.0 * PI * j as f64 / m as f64;
        let c = self.p.center;
        let h = self.p.depth / (k - 1) as f64;
        [
            c[0] + self.p.radius * crate::math::cos(theta),
            c[1] + self.p.radius * crate::math::sin(theta),
            c[2] + ring as f64 * h,
        ]
    }
}

impl SimObject for NetCage {
    fn signature(&self) -> &Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        Self::TYPE_NAME
    }

    fn check(&self) -> Vec<ParamError> {
        let p = &self.p;
        let mut e = Vec::new();
        if p.around < 3 {
            e.push(ParamError::new("NodesAround", format!("parameter 'NodesAround' must be ≥ 3, got {}", p.around)));
        }
        if p.rings < 2 {
            e.push(ParamError::new("Rings", format!("parameter 'Rings' must be ≥ 2, got {}", p.rings)));
        }
        if p.around.saturating_mul(p.rings) > MAX_NODES {
            e.push(ParamError::new("NodesAround", format!("NodesAround·Rings must be at most {MAX_NODES}")));
        }
        for (name, v) in [("Radius", p.radius), ("Depth", p.depth), ("SinkerDensity", p.sinker_density)] {
            ParamError::positive(&mut e, name, v);
        }
        p.material.check(&mut e);
        ParamError::non_negative(&mut e, "SinkerMass", p.sinker_mass);
        e
    }

    fn default_initial_state(&self, _: usize, x0: &mut [f64]) -> bool {
        x0.fill(0.0);
        let m = self.nodes_around();
        for (i, node) in x0.chunks_exact_mut(NODE).enumerate() {
            node[..3].copy_from_slice(&self.initial_position(i / m + 1, i % m));
        }
        true
    }

    ported_network_methods!(Net);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::testing::{check_derivatives, object_config, TestRng};
    use crate::objects::Inputs;

    fn cage(params: &[(&str, &str)], env: &Environment) -> NetCage {
        NetCage::from_config(&object_config(NetCage::TYPE_NAME, "Cage", params), env).unwrap()
    }

    const SMALL: [(&str, &str); 8] = [
        ("NodesAround", "5"),
        ("Rings", "4"),
        ("Radius", "5"),
        ("Depth", "6"),
        ("MassPerArea", "0.3"),
        ("EA", "2e4"),
        ("SinkerMass", "100"),
        ("Center", "0,0,1"),
    ];

    fn top_inputs(c: &NetCage, rng: &mut TestRng) -> Vec<f64> {
        let m = c.nodes_around();
        let mut u: Vec<f64> = (0..m).flat_map(|j| c.initial_position(0, j)).collect();
        u.extend(rng.vec(3 * m, -0.3, 0.3));
        u
    }

    #[test]
    fn derivatives_match_differences() {
        let env = Environment::default().current([0.5, 0.2, 0.0]);
        let c = cage(&SMALL, &env);
        assert_eq!(c.n_states(), 6 * 5 * 3);
        // Random states clear of the tension-only kink: the generator started at 21 puts one
        // meridian bar so close to its rest length that the central difference straddles the
        // slack switch.
        let mut rng = TestRng::new(22);
        for _ in 0..3 {
            let mut x = vec![0.0; c.n_states()];
            c.default_initial_state(0, &mut x);
            for (k, v) in x.iter_mut().enumerate() {
                *v += if k % 6 < 3 { rng.uniform(-0.3, 0.3) } else { rng.uniform(-0.5, 0.5) };
            }
            let u = top_inputs(&c, &mut rng);
            check_derivatives(&c, 0.0, &x, &u).assert_exact(1e-5);
        }
    }

    /// One node of an undeformed cage moved at speed V along y through still water: the drag
    /// on it is the Morison cross-flow drag ½ρ Cd d l |u_n| u_n of its four half-bars, two
    /// vertical (all of V normal to them) and two horizontal chords at ±36° to y (M = 5), whose
    /// normal components V sin 36° pull along −y with V² sin³ 36° each, the x parts cancelling.
    #[test]
    fn a_towed_net_feels_the_morison_drag() {
        let env = Environment::default().gravity(0.0);
        let mut params = SMALL.to_vec();
        params[6] = ("SinkerMass", "0");
        params.extend([("Solidity", "0.25"), ("DampingRatio", "0")]);
        let c = cage(&params, &env);
        let m = c.nodes_around();
        let mut x = vec![0.0; c.n_states()];
        c.default_initial_state(0, &mut x);
        let v = 2.0;
        x[4] = v;
        let mut u: Vec<f64> = (0..m).flat_map(|j| c.initial_position(0, j)).collect();
        u.extend(std::iter::repeat_n(0.0, 3 * m));
        let offsets: Vec<usize> = (0..=2 * m).map(|k| 3 * k).collect();
        let mut dx = vec![0.0; c.n_states()];
        c.ode(&Eval { t: 0.0, x: &x, u: Inputs::new(&u, &offsets) }, &mut dx);
        let (a, h, rho, cd, sn) = (2.0 * 5.0 * (PI / 5.0).sin(), 2.0, env.water_density, 1.2, 0.25);
        let vertical = 2.0 * 0.5 * rho * cd * (sn * a / 2.0) * (h / 2.0) * v * v;
        let horizontal = 2.0 * 0.5 * rho * cd * (sn * h / 2.0) * (a / 2.0) * v * v * (PI / 5.0).sin().powi(3);
        // The node carries half of each of its four bars: one mesh cell of netting.
        let mass = 0.3 * a * h;
        let fy = -(vertical + horizontal);
        assert!((dx[4] * mass - fy).abs() < 1e-9 * fy.abs(), "{} against {fy}", dx[4] * mass);
    }
}
