//! `Cable`: a lumped-mass line of `Nodes` free nodes joined by axial spring–dashpots.
//!
//! ```text
//!   open (default):  A ── 0 ── 1 ── … ── N−1 ── B      N+1 segments, A and B from inputs
//!   Closed="true":   0 ── 1 ── … ── N−1 ── 0           N segments, no ports
//!   state group Nodes (6N), node-major [x, y, z, vx, vy, vz]: ∂f/∂x is block-tridiagonal
//!   with 6×6 blocks (plus the two corner blocks of the ring)
//! ```
//!
//! The segment law is `SpringLaw` (Hooke with rest length, isotropic dashpot between
//! neighbouring nodes; see `objects/link.rs`). The two end segments are springs without a
//! dashpot: the end points' velocities are not inputs, and a dashpot against a point taken
//! to be at rest would be wrong as soon as the point moves. Outputs `ForceA`/`ForceB` are the
//! forces the cable exerts on the end points; they feed through from `PositionA`/`PositionB`.
//!
//! Parameters: `Nodes` (required, ≥ 1; ≥ 3 when closed), `Stiffness` (required, ≥ 0),
//! `Damping` (default 0), either `SegmentLength` (rest length of a segment) or `Length` (the
//! unstretched length of the whole line: `SegmentLength = Length/(N+1)` open, `Length/N`
//! closed), `NodeMass` (required, > 0), `Gravity` (default 9.81), `Closed` (default false).
//! Default initial state, at rest: open, the nodes evenly spaced on the segment from
//! `InitialA` (default 0,0,0) to `InitialB` (default `((N+1)·SegmentLength, 0, 0)`, i.e. the
//! unstretched line along north); closed, a horizontal circle around `Center` (default
//! 0,0,0) of `Radius` (default `SegmentLength/(2 sin(π/N))`, the unstretched ring).

use std::f64::consts::PI;

use super::link::SpringLaw;
use super::lumped::{rebuilding_setters, Anchor, Link, Network, MAX_NODES, NODE_STATES};
use super::mass::STANDARD_GRAVITY;
use super::params::ParamReader;
use super::{Analytical, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

#[derive(Clone, Debug)]
enum InitialShape {
    Line { a: [f64; 3], b: [f64; 3] },
    Circle { center: [f64; 3], radius: f64 },
}

/// How the rest length is given: per segment (`SegmentLength`) or for the whole line
/// (`Length`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum RestLength {
    Segment(f64),
    Total(f64),
}

/// The parameters as given; everything else is derived from them by `Cable::rebuild`.
#[derive(Clone, Debug)]
struct CableParams {
    n_nodes: usize,
    closed: bool,
    stiffness: f64,
    damping: f64,
    rest: RestLength,
    node_mass: f64,
    gravity: f64,
    initial_a: [f64; 3],
    initial_b: Option<[f64; 3]>,
    center: [f64; 3],
    radius: Option<f64>,
}

/// A lumped-mass cable (see the module documentation).
///
/// ```
/// use fhsim::objects::{cable::Cable, SimObject};
/// let c = Cable::new("C", 10).stiffness(500.0).segment_length(1.0).node_mass(0.5);
/// assert_eq!(c.n_states(), 60);
/// ```
#[derive(Clone, Debug)]
pub struct Cable {
    sig: Signature,
    p: CableParams,
    law: SpringLaw,
    network: Network,
    initial: InitialShape,
}

impl Cable {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "Cable";

    /// An open cable of `nodes` free nodes (`Nodes`), of stiffness 0, segment length 1 m and
    /// node mass 1 kg; set the parameters with the methods below.
    pub fn new(name: impl Into<String>, nodes: usize) -> Self {
        let p = CableParams {
            n_nodes: nodes,
            closed: false,
            stiffness: 0.0,
            damping: 0.0,
            rest: RestLength::Segment(1.0),
            node_mass: 1.0,
            gravity: STANDARD_GRAVITY,
            initial_a: [0.0; 3],
            initial_b: None,
            center: [0.0; 3],
            radius: None,
        };
        let sig = Signature { name: name.into(), ..Signature::default() };
        let law = SpringLaw { stiffness: 0.0, damping: 0.0, rest_length: 0.0 };
        let network = Network::new(0, 1.0, 0.0, Vec::new(), Vec::new(), Vec::new());
        let initial = InitialShape::Line { a: [0.0; 3], b: [0.0; 3] };
        Cable { sig, p, law, network, initial }.rebuild()
    }

    /// `Closed`: a ring with no end points (needs ≥ 3 nodes).
    pub fn closed(mut self, closed: bool) -> Self {
        self.p.closed = closed;
        self.rebuild()
    }
    rebuilding_setters! {
        /// `Stiffness` of a segment, N/m (≥ 0).
        stiffness => stiffness;
        /// `Damping` of a segment's dashpot, N·s/m (≥ 0).
        damping => damping;
        /// `NodeMass`, kg (> 0).
        node_mass => node_mass;
        /// `Gravity`, m/s² along +z.
        gravity => gravity;
    }
    /// `SegmentLength`: the rest length of one segment, m.
    pub fn segment_length(mut self, l: f64) -> Self {
        self.p.rest = RestLength::Segment(l);
        self.rebuild()
    }
    /// `Length`: the unstretched length of the whole line, m.
    pub fn length(mut self, l: f64) -> Self {
        self.p.rest = RestLength::Total(l);
        self.rebuild()
    }
    /// `InitialA` and `InitialB`: the ends of the initial straight line (open cable).
    pub fn initial_line(mut self, a: [f64; 3], b: [f64; 3]) -> Self {
        self.p.initial_a = a;
        self.p.initial_b = Some(b);
        self.rebuild()
    }
    /// `Center` and `Radius` of the initial circle (closed cable).
    pub fn initial_circle(mut self, center: [f64; 3], radius: f64) -> Self {
        self.p.center = center;
        self.p.radius = Some(radius);
        self.rebuild()
    }

    /// Derive the law, the network, the ports and the initial shape from the parameters.
    fn rebuild(mut self) -> Self {
        let p = &self.p;
        let closed = p.closed;
        // At least one node (three closed) is built even when `check` will reject the count,
        // so that the object never panics before it is reported.
        let n = if p.n_nodes > MAX_NODES {
            1
        } else if closed {
            p.n_nodes.max(3)
        } else {
            p.n_nodes.max(1)
        };
        let n_segments = if closed { n } else { n + 1 };
        let rest_length = match p.rest {
            RestLength::Segment(l) => l,
            RestLength::Total(l) => l / n_segments as f64,
        };
        let law = SpringLaw { stiffness: p.stiffness, damping: p.damping, rest_length };
        let links: Vec<Link> = if closed {
            (0..n).map(|i| Link { a: i, b: (i + 1) % n, law }).collect()
        } else {
            (1..n).map(|i| Link { a: i - 1, b: i, law }).collect()
        };
        let anchors = if closed { Vec::new() } else { vec![Anchor { node: 0, law }, Anchor { node: n - 1, law }] };
        self.network = Network::new(n, p.node_mass, p.gravity, vec![false; n], links, anchors);
        self.initial = if closed {
            let radius = p.radius.unwrap_or(rest_length / (2.0 * crate::math::sin(PI / n as f64)));
            InitialShape::Circle { center: p.center, radius }
        } else {
            let a = p.initial_a;
            let b = p.initial_b.unwrap_or([a[0] + n_segments as f64 * rest_length, a[1], a[2]]);
            InitialShape::Line { a, b }
        };
        (self.sig.inputs, self.sig.outputs) = if closed {
            (Vec::new(), Vec::new())
        } else {
            (
                vec![PortSpec::new("PositionA", 3), PortSpec::new("PositionB", 3)],
                vec![PortSpec::new("ForceA", 3), PortSpec::new("ForceB", 3)],
            )
        };
        self.sig.states = vec![PortSpec::new("Nodes", NODE_STATES * n)];
        self.law = law;
        self
    }

    /// From a `<Lib SimObject="Cable">` element: the XML names of the parameters.
    pub fn from_config(cfg: &ObjectConfig) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let closed = r.bool_or("Closed", false);
        let n_nodes = r.usize_required("Nodes", 1);
        let mut c = Cable::new(&cfg.name, n_nodes)
            .closed(closed)
            .stiffness(r.f64_required("Stiffness"))
            .damping(r.f64_or("Damping", 0.0));
        c = match (r.f64_opt("SegmentLength"), r.f64_opt("Length")) {
            (Some(s), None) => c.segment_length(s),
            (None, Some(l)) => c.length(l),
            (Some(_), Some(_)) => {
                r.error(cfg.span, "give either 'SegmentLength' or 'Length', not both");
                c
            }
            (None, None) => {
                let given = |n: &str| cfg.params.iter().any(|a| a.name == n);
                if !given("SegmentLength") && !given("Length") {
                    r.error(cfg.span, "missing required parameter 'SegmentLength' (or 'Length')");
                }
                c.segment_length(0.0)
            }
        };
        c = c.node_mass(r.f64_required("NodeMass")).gravity(r.f64_or("Gravity", STANDARD_GRAVITY));
        if closed {
            let center = to3(&r.vec_or("Center", &[0.0; 3]));
            if let Some(radius) = r.f64_opt("Radius") {
                c = c.initial_circle(center, radius);
            } else {
                c.p.center = center;
                c = c.rebuild();
            }
        } else {
            let a = to3(&r.vec_or("InitialA", &[0.0; 3]));
            c.p.initial_a = a;
            let b = r.vec_or("InitialB", &[f64::NAN; 3]);
            c.p.initial_b = (!b[0].is_nan()).then(|| to3(&b));
            c = c.rebuild();
        }
        r.check(&c);
        r.finish(false)?;
        Ok(c)
    }

    /// The number of free nodes.
    pub fn n_nodes(&self) -> usize {
        self.network_nodes()
    }
    fn network_nodes(&self) -> usize {
        self.sig.states[0].width / NODE_STATES
    }
    /// Whether the cable is a ring.
    pub fn is_closed(&self) -> bool {
        self.p.closed
    }
    /// Rest length of one segment.
    pub fn segment_length_value(&self) -> f64 {
        self.law.rest_length
    }
}

fn to3(v: &[f64]) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

impl SimObject for Cable {
    fn signature(&self) -> &Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        Self::TYPE_NAME
    }

    fn check(&self) -> Vec<ParamError> {
        let p = &self.p;
        let mut e = Vec::new();
        let min = if p.closed { 3 } else { 1 };
        if p.n_nodes < min {
            let what = if p.closed { "a closed cable needs" } else { "a cable needs" };
            e.push(ParamError::new("Nodes", format!("{what} 'Nodes' ≥ {min}, got {}", p.n_nodes)));
        }
        if p.n_nodes > MAX_NODES {
            e.push(ParamError::new(
                "Nodes",
                format!("parameter 'Nodes' must be at most {MAX_NODES}, got {}", p.n_nodes),
            ));
        }
        self.law.check(&mut e);
        match p.rest {
            RestLength::Segment(l) => ParamError::non_negative(&mut e, "SegmentLength", l),
            RestLength::Total(l) => ParamError::non_negative(&mut e, "Length", l),
        }
        ParamError::positive(&mut e, "NodeMass", p.node_mass);
        if let (true, Some(radius)) = (p.closed, p.radius) {
            ParamError::non_negative(&mut e, "Radius", radius);
        }
        e
    }

    fn default_initial_state(&self, _: usize, x0: &mut [f64]) -> bool {
        x0.fill(0.0);
        let n = self.network_nodes();
        for (i, node) in x0.chunks_exact_mut(NODE_STATES).enumerate() {
            let p = match self.initial {
                InitialShape::Line { a, b } => {
                    let s = (i + 1) as f64 / (n + 1) as f64;
                    [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])]
                }
                InitialShape::Circle { center, radius } => {
                    let theta = 2.0 * PI * i as f64 / n as f64;
                    [
                        center[0] + radius * crate::math::cos(theta),
                        center[1] + radius * crate::math::sin(theta),
                        center[2],
                    ]
                }
            };
            node[..3].copy_from_slice(&p);
        }
        true
    }

    fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
        self.network.rates(e, dxdt);
    }

    fn output(&self, port: usize, e: &Eval<'_>, y: &mut [f64]) {
        self.network.anchor_force(port, e, y);
    }

    fn output_feedthrough(&self, _: usize) -> bool {
        true
    }

    fn analytical(&self) -> Analytical {
        Analytical::ALL
    }

    fn jac_x_pattern(&self) -> Option<CsrPattern> {
        Some(self.network.pattern().clone())
    }
    fn jac_x(&self, e: &Eval<'_>, values: &mut [f64]) {
        self.network.jac_x(e, values);
    }

    fn jac_u_pattern(&self, input: usize) -> Option<CsrPattern> {
        Some(self.network.jac_u_pattern(input))
    }
    fn jac_u(&self, input: usize, e: &Eval<'_>, values: &mut [f64]) {
        self.network.jac_u(input, e, values);
    }

    fn out_jac_x_pattern(&self, output: usize) -> Option<CsrPattern> {
        Some(self.network.anchor_force_x_pattern(output))
    }
    fn out_jac_x(&self, output: usize, e: &Eval<'_>, values: &mut [f64]) {
        self.network.anchor_force_jac(output, 1.0, e, values);
    }

    fn out_jac_u_pattern(&self, output: usize, input: usize) -> Option<CsrPattern> {
        Some(self.network.anchor_force_u_pattern(output, input))
    }
    fn out_jac_u(&self, output: usize, input: usize, e: &Eval<'_>, values: &mut [f64]) {
        if output == input {
            self.network.anchor_force_jac(output, -1.0, e, values);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::testing::{check_derivatives, object_config, TestRng};
    use crate::objects::Inputs;

    fn cable(params: &[(&str, &str)]) -> Cable {
        Cable::from_config(&object_config(Cable::TYPE_NAME, "C", params)).unwrap()
    }

    /// Random positions around the default line (so segment lengths vary around the rest
    /// length) and random velocities.
    fn random_state(c: &Cable, rng: &mut TestRng) -> Vec<f64> {
        let mut x = vec![0.0; c.n_states()];
        c.default_initial_state(0, &mut x);
        for node in x.chunks_exact_mut(NODE_STATES) {
            for (k, v) in node.iter_mut().enumerate() {
                *v += if k < 3 { rng.uniform(-0.4, 0.4) } else { rng.uniform(-2.0, 2.0) };
            }
        }
        x
    }

    /// Block-tridiagonal 6×6 structure: the node blocks (i, j) that hold entries.
    fn node_blocks(p: &CsrPattern) -> Vec<(usize, usize)> {
        let mut b: Vec<_> = p.entries().map(|(i, j)| (i / NODE_STATES, j / NODE_STATES)).collect();
        b.dedup();
        b.sort_unstable();
        b.dedup();
        b
    }

    #[test]
    fn open_cable_derivatives_match_differences_with_exact_patterns() {
        let mut rng = TestRng::new(3);
        for (nodes, damping) in [("1", "0"), ("2", "1.5"), ("7", "4")] {
            let c = cable(&[
                ("Nodes", nodes),
                ("Stiffness", "300"),
                ("Damping", damping),
                ("Length", "6"),
                ("NodeMass", "1.7"),
                ("InitialA", "0,0,0"),
                ("InitialB", "5,1,2"),
            ]);
            for _ in 0..3 {
                let x = random_state(&c, &mut rng);
                let u: Vec<f64> = [rng.vec(3, -0.5, 0.5), rng.vec(3, 4.5, 5.5)].concat();
                check_derivatives(&c, 0.0, &x, &u).assert_exact(1e-6);
            }
        }
    }

    #[test]
    fn open_cable_pattern_is_block_tridiagonal() {
        let c =
            cable(&[("Nodes", "5"), ("Stiffness", "10"), ("Damping", "1"), ("SegmentLength", "1"), ("NodeMass", "1")]);
        let p = c.jac_x_pattern().unwrap();
        let expected: Vec<_> =
            (0..5usize).flat_map(|i| (i.saturating_sub(1)..(i + 2).min(5)).map(move |j| (i, j))).collect();
        assert_eq!(node_blocks(&p), expected);
        // Per interior node row block: 3 identity + 3 rows × (3 neighbour blocks × (3 K + 1 c)).
        let interior_nnz: usize = (12..18).map(|i| p.row(i).len()).sum();
        assert_eq!(interior_nnz, 3 + 3 * 3 * 4);
        let (lo, up) = p.bandwidths();
        // As the chain of the CVODE 6.4.1 reference runs: row vz_i → column x_{i−1}, row vx_i → column vx_{i+1}.
        assert_eq!((lo, up), (11, 6));
    }

    #[test]
    fn ring_derivatives_and_pattern() {
        let mut rng = TestRng::new(4);
        let c = cable(&[
            ("Nodes", "6"),
            ("Closed", "true"),
            ("Stiffness", "80"),
            ("Damping", "2"),
            ("Length", "6"),
            ("NodeMass", "0.5"),
        ]);
        assert!(c.inputs().is_empty() && c.outputs().is_empty());
        for _ in 0..3 {
            check_derivatives(&c, 0.0, &random_state(&c, &mut rng), &[]).assert_exact(1e-6);
        }
        let blocks = node_blocks(&c.jac_x_pattern().unwrap());
        assert!(blocks.contains(&(0, 5)) && blocks.contains(&(5, 0)) && !blocks.contains(&(0, 3)));
        assert_eq!(blocks.len(), 6 * 3);
        // The smallest ring: every node neighbours both others.
        let c = cable(&[
            ("Nodes", "3"),
            ("Closed", "true"),
            ("Stiffness", "80"),
            ("Damping", "2"),
            ("SegmentLength", "1"),
            ("NodeMass", "0.5"),
        ]);
        check_derivatives(&c, 0.0, &random_state(&c, &mut rng), &[]).assert_exact(1e-6);
        assert_eq!(node_blocks(&c.jac_x_pattern().unwrap()).len(), 9);
    }

    #[test]
    fn unstretched_ring_at_rest_only_feels_gravity() {
        let c = cable(&[
            ("Nodes", "8"),
            ("Closed", "true"),
            ("Stiffness", "1e4"),
            ("SegmentLength", "0.5"),
            ("NodeMass", "2"),
        ]);
        let mut x = vec![0.0; c.n_states()];
        c.default_initial_state(0, &mut x);
        let mut dx = vec![1.0; x.len()];
        c.ode(&Eval { t: 0.0, x: &x, u: Inputs::none() }, &mut dx);
        for node in dx.chunks_exact(NODE_STATES) {
            for (k, v) in node.iter().enumerate() {
                let expected = if k == 5 { STANDARD_GRAVITY } else { 0.0 };
                assert!((v - expected).abs() < 1e-9, "{node:?}");
            }
        }
    }

    /// Momentum balance: Σ m a_i = N m g ẑ − ForceA − ForceB (internal forces cancel; the end
    /// points push back on the cable with the reactions).
    #[test]
    fn momentum_balance_with_end_forces() {
        let mut rng = TestRng::new(5);
        let (n, m) = (9, 0.8);
        let c = cable(&[
            ("Nodes", "9"),
            ("Stiffness", "500"),
            ("Damping", "3"),
            ("Length", "12"),
            ("NodeMass", "0.8"),
            ("InitialB", "10,0,3"),
        ]);
        let x = random_state(&c, &mut rng);
        let u = [rng.uniform(-0.3, 0.3), 0.1, -0.2, 10.0, 0.2, 3.1];
        let offsets = [0, 3, 6];
        let e = Eval { t: 0.0, x: &x, u: Inputs::new(&u, &offsets) };
        let mut dx = vec![0.0; x.len()];
        c.ode(&e, &mut dx);
        let (mut fa, mut fb) = ([0.0; 3], [0.0; 3]);
        c.output(0, &e, &mut fa);
        c.output(1, &e, &mut fb);
        for a in 0..3 {
            let momentum_rate: f64 = dx.chunks_exact(NODE_STATES).map(|node| m * node[3 + a]).sum();
            let weight = if a == 2 { n as f64 * m * STANDARD_GRAVITY } else { 0.0 };
            let external = weight - fa[a] - fb[a];
            assert!((momentum_rate - external).abs() < 1e-10 * (1.0 + fa[a].abs() + fb[a].abs()), "axis {a}");
        }
    }

    /// A cable hanging between two fixed points at the same height: Newton on the rates
    /// (dv/dt = 0, with the full Jacobian) finds the static shape; there the end forces
    /// carry the weight, half each, and are mirror images.
    #[test]
    fn hanging_cable_equilibrium_is_symmetric_and_carries_its_weight() {
        let (n, m) = (7, 0.5);
        let c = cable(&[
            ("Nodes", "7"),
            ("Stiffness", "2000"),
            ("Damping", "1"),
            ("Length", "10"),
            ("NodeMass", "0.5"),
            ("InitialA", "0,0,0"),
            ("InitialB", "8,0,0"),
        ]);
        let u = [0.0, 0.0, 0.0, 8.0, 0.0, 0.0];
        let offsets = [0, 3, 6];
        let mut x = vec![0.0; c.n_states()];
        c.default_initial_state(0, &mut x);
        // Start near the parabola of the right arc length (depth ≈ 2.45), on the hanging side:
        // the inverted arch is an equilibrium too.
        for (i, node) in x.chunks_exact_mut(NODE_STATES).enumerate() {
            let s = (i + 1) as f64 / (n + 1) as f64;
            node[2] = 10.4 * s * (1.0 - s);
        }
        let pattern = c.jac_x_pattern().unwrap();
        let mut values = vec![0.0; pattern.nnz()];
        let nn = x.len();
        let mut residual = vec![0.0; nn];
        for _ in 0..50 {
            let e = Eval { t: 0.0, x: &x, u: Inputs::new(&u, &offsets) };
            c.ode(&e, &mut residual);
            if residual.iter().map(|r| r.abs()).fold(0.0, f64::max) < 1e-11 {
                break;
            }
            c.jac_x(&e, &mut values);
            let mut dense = vec![0.0; nn * nn];
            for ((i, j), v) in pattern.entries().zip(&values) {
                dense[i * nn + j] = *v;
            }
            let step = dense_solve(nn, &mut dense, &mut residual);
            for (xi, s) in x.iter_mut().zip(step) {
                *xi -= s;
            }
        }
        let e = Eval { t: 0.0, x: &x, u: Inputs::new(&u, &offsets) };
        c.ode(&e, &mut residual);
        assert!(residual.iter().all(|r| r.abs() < 1e-9), "not converged: {residual:?}");
        let (mut fa, mut fb) = ([0.0; 3], [0.0; 3]);
        c.output(0, &e, &mut fa);
        c.output(1, &e, &mut fb);
        let weight = n as f64 * m * STANDARD_GRAVITY;
        // Each end point is pulled down (+z) by half the weight, and toward the middle.
        assert!((fa[2] - weight / 2.0).abs() < 1e-8 && (fb[2] - weight / 2.0).abs() < 1e-8, "{fa:?} {fb:?}");
        assert!((fa[0] + fb[0]).abs() < 1e-8 && fa[0] > 0.0, "{fa:?} {fb:?}");
        assert!(fa[1].abs() < 1e-10 && fb[1].abs() < 1e-10);
        // Mirror-symmetric shape: node i and node n−1−i have the same depth.
        for i in 0..n {
            let j = n - 1 - i;
            assert!((x[NODE_STATES * i + 2] - x[NODE_STATES * j + 2]).abs() < 1e-9);
            assert!((x[NODE_STATES * i] + x[NODE_STATES * j] - 8.0).abs() < 1e-9);
        }
    }

    /// Gaussian elimination with partial pivoting (test reference only): solves `a s = b`.
    fn dense_solve(n: usize, a: &mut [f64], b: &mut [f64]) -> Vec<f64> {
        for k in 0..n {
            let p = (k..n).max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs())).unwrap();
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            b.swap(k, p);
            for i in k + 1..n {
                let f = a[i * n + k] / a[k * n + k];
                for j in k..n {
                    a[i * n + j] -= f * a[k * n + j];
                }
                b[i] -= f * b[k];
            }
        }
        let mut s = vec![0.0; n];
        for k in (0..n).rev() {
            let sum: f64 = (k + 1..n).map(|j| a[k * n + j] * s[j]).sum();
            s[k] = (b[k] - sum) / a[k * n + k];
        }
        s
    }

    #[test]
    fn parameter_errors() {
        let errs = |p: &[(&str, &str)]| Cable::from_config(&object_config(Cable::TYPE_NAME, "C", p)).unwrap_err();
        let e = errs(&[("Stiffness", "1"), ("NodeMass", "1")]);
        assert!(e.iter().any(|e| e.message.contains("missing required parameter 'Nodes'")));
        assert!(e.iter().any(|e| e.message.contains("'SegmentLength' (or 'Length')")));
        let e =
            errs(&[("Nodes", "2"), ("Closed", "true"), ("Stiffness", "1"), ("SegmentLength", "1"), ("NodeMass", "1")]);
        assert!(e[0].message.contains("closed cable needs 'Nodes' ≥ 3"));
        let e = errs(&[("Nodes", "2"), ("Stiffness", "1"), ("SegmentLength", "1"), ("Length", "3"), ("NodeMass", "1")]);
        assert!(e[0].message.contains("either 'SegmentLength' or 'Length'"));
        // Closed-only parameters are unknown on an open cable.
        let e = errs(&[("Nodes", "2"), ("Stiffness", "1"), ("SegmentLength", "1"), ("NodeMass", "1"), ("Radius", "1")]);
        assert!(e[0].message.contains("unknown parameter 'Radius'"), "{e:?}");
        let e = errs(&[("Nodes", "0"), ("Stiffness", "1"), ("SegmentLength", "1"), ("NodeMass", "1")]);
        assert!(e[0].message.contains("not a whole number ≥ 1"));
    }
}
