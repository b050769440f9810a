//! `NetPanel`: a `Rows`×`Cols` mesh of lumped-mass nodes with pinned corners.
//!
//! ```text
//!   node (r, c) has index r·Cols + c; state group Nodes (6·Rows·Cols), node-major
//!   [x, y, z, vx, vy, vz]
//!   P ── o ── o ── P       ── | : edge springs, Stiffness, rest Spacing
//!   |  ╳ |  ╳ |  ╳ |       ╳   : diagonal springs, DiagonalStiffness, rest Spacing·√2
//!   o ── o ── o ── o       P   : pinned corner, rates zero (rows of ∂f/∂x empty)
//!   |  ╳ |  ╳ |  ╳ |
//!   P ── o ── o ── P
//! ```
//!
//! Every link is a `SpringLaw` with the isotropic dashpot `Damping` (see `objects/link.rs`).
//! No ports. Parameters: `Rows`, `Cols` (required, ≥ 2), `Stiffness` (required, ≥ 0),
//! `DiagonalStiffness` (default `Stiffness`), `Damping` (default 0), `Spacing` (required, > 0),
//! `NodeMass` (required, > 0), `Origin` (default 0,0,0). Default
//! initial state: the flat, unstretched grid in the horizontal plane, node (r, c) at
//! `Origin + (r·Spacing, c·Spacing, 0)` (rows along north), at rest.

use std::f64::consts::SQRT_2;

use super::environment::{Environment, STANDARD_GRAVITY};
use super::link::SpringLaw;
use super::lumped::{rebuilding_setters, Link, Network, MAX_NODES, NODE_STATES};
use super::params::ParamReader;
use super::{Analytical, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

/// The parameters as given; the network is derived from them by `NetPanel::rebuild`.
#[derive(Clone, Debug)]
struct PanelParams {
    stiffness: f64,
    diagonal_stiffness: Option<f64>,
    damping: f64,
    node_mass: f64,
    gravity: f64,
}

/// A net panel (see the module documentation).
///
/// ```
/// use fhsim::objects::{net_panel::NetPanel, SimObject};
/// let p = NetPanel::new("Net", 4, 5).stiffness(200.0).spacing(0.5).node_mass(0.1);
/// assert_eq!(p.n_states(), 6 * 20);
/// ```
#[derive(Clone, Debug)]
pub struct NetPanel {
    sig: Signature,
    rows: usize,
    cols: usize,
    spacing: f64,
    origin: [f64; 3],
    p: PanelParams,
    network: Network,
}

impl NetPanel {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "NetPanel";

    /// A `rows`×`cols` panel (`Rows`, `Cols`, each ≥ 2) of spacing 1 m, stiffness 0 and
    /// node mass 1 kg; set the parameters with the methods below.
    pub fn new(name: impl Into<String>, rows: usize, cols: usize) -> Self {
        let p = PanelParams {
            stiffness: 0.0,
            diagonal_stiffness: None,
            damping: 0.0,
            node_mass: 1.0,
            gravity: STANDARD_GRAVITY,
        };
        let network = Network::new(0, 1.0, 0.0, Vec::new(), Vec::new());
        let sig = Signature { name: name.into(), ..Signature::default() };
        NetPanel { sig, rows, cols, spacing: 1.0, origin: [0.0; 3], p, network }.rebuild()
    }

    rebuilding_setters! {
        /// `Stiffness` of the edge springs, N/m (≥ 0).
        stiffness => stiffness;
        /// `Damping` of every link, N·s/m (≥ 0).
        damping => damping;
        /// `NodeMass`, kg (> 0).
        node_mass => node_mass;
        /// Gravity, m/s² along +z (from the XML: the `Environment`'s).
        gravity => gravity;
    }
    /// `DiagonalStiffness`, N/m (default: `Stiffness`).
    pub fn diagonal_stiffness(mut self, k: f64) -> Self {
        self.p.diagonal_stiffness = Some(k);
        self.rebuild()
    }
    /// `Spacing`: the rest length of an edge, m (> 0).
    pub fn spacing(mut self, s: f64) -> Self {
        self.spacing = s;
        self.rebuild()
    }
    /// `Origin`: where node (0, 0) starts.
    pub fn origin(mut self, o: [f64; 3]) -> Self {
        self.origin = o;
        self
    }

    /// Derive the links and the network from the parameters.
    fn rebuild(mut self) -> Self {
        // At least 2×2 is built even when `check` will reject the size (never a panic first).
        let too_many = self.rows.checked_mul(self.cols).is_none_or(|n| n > MAX_NODES);
        let (rows, cols) = if too_many { (2, 2) } else { (self.rows.max(2), self.cols.max(2)) };
        let p = &self.p;
        let edge = SpringLaw { stiffness: p.stiffness, damping: p.damping, rest_length: self.spacing };
        let diagonal = SpringLaw {
            stiffness: p.diagonal_stiffness.unwrap_or(p.stiffness),
            damping: p.damping,
            rest_length: self.spacing * SQRT_2,
        };
        let node = |r: usize, c: usize| r * cols + c;
        let mut links = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                if c + 1 < cols {
                    links.push(Link { a: node(r, c), b: node(r, c + 1), law: edge });
                }
                if r + 1 < rows {
                    links.push(Link { a: node(r, c), b: node(r + 1, c), law: edge });
                    if c + 1 < cols {
                        links.push(Link { a: node(r, c), b: node(r + 1, c + 1), law: diagonal });
                    }
                    if c > 0 {
                        links.push(Link { a: node(r, c), b: node(r + 1, c - 1), law: diagonal });
                    }
                }
            }
        }
        let n_nodes = rows * cols;
        let mut pinned = vec![false; n_nodes];
        for (r, c) in [(0, 0), (0, cols - 1), (rows - 1, 0), (rows - 1, cols - 1)] {
            pinned[node(r, c)] = true;
        }
        self.network = Network::new(n_nodes, p.node_mass, p.gravity, pinned, links);
        self.sig.states = vec![PortSpec::new("Nodes", NODE_STATES * n_nodes)];
        self
    }

    /// From a `<Lib SimObject="NetPanel">` element: the XML names of the parameters.
    pub fn from_config(cfg: &ObjectConfig, env: &Environment) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let rows = r.usize_required("Rows", 2);
        let cols = r.usize_required("Cols", 2);
        let mut p = NetPanel::new(&cfg.name, rows, cols).stiffness(r.f64_required("Stiffness"));
        if let Some(k) = r.f64_opt("DiagonalStiffness") {
            p = p.diagonal_stiffness(k);
        }
        let p = p
            .damping(r.f64_or("Damping", 0.0))
            .spacing(r.f64_required("Spacing"))
            .node_mass(r.f64_required("NodeMass"))
            .gravity(env.gravity);
        let o = r.vec_or("Origin", &[0.0; 3]);
        let p = p.origin([o[0], o[1], o[2]]);
        r.check(&p);
        r.finish(false)?;
        Ok(p)
    }

    /// `Rows`: the number of node rows, r = 0..Rows (along x).
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// `Cols`: the number of node columns, c = 0..Cols (along y).
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Whether node `(r, c)` is a pinned corner.
    pub fn is_pinned(&self, r: usize, c: usize) -> bool {
        (r == 0 || r + 1 == self.rows) && (c == 0 || c + 1 == self.cols)
    }
}

impl SimObject for NetPanel {
    fn signature(&self) -> &Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        Self::TYPE_NAME
    }

    fn check(&self) -> Vec<ParamError> {
        let mut e = Vec::new();
        for (param, v) in [("Rows", self.rows), ("Cols", self.cols)] {
            if v < 2 {
                e.push(ParamError::new(param, format!("parameter '{param}' must be ≥ 2, got {v}")));
            }
        }
        if self.rows.checked_mul(self.cols).is_none_or(|n| n > MAX_NODES) {
            e.push(ParamError::new(
                "Rows",
                format!(
                    "a panel of {} × {} nodes is too large; Rows·Cols must be at most {MAX_NODES}",
                    self.rows, self.cols
                ),
            ));
        }
        ParamError::non_negative(&mut e, "Stiffness", self.p.stiffness);
        if let Some(k) = self.p.diagonal_stiffness {
            ParamError::non_negative(&mut e, "DiagonalStiffness", k);
        }
        ParamError::non_negative(&mut e, "Damping", self.p.damping);
        ParamError::positive(&mut e, "Spacing", self.spacing);
        ParamError::positive(&mut e, "NodeMass", self.p.node_mass);
        e
    }

    fn default_initial_state(&self, _: usize, x0: &mut [f64]) -> bool {
        x0.fill(0.0);
        for (i, node) in x0.chunks_exact_mut(NODE_STATES).enumerate() {
            let (r, c) = (i / self.cols, i % self.cols);
            node[0] = self.origin[0] + r as f64 * self.spacing;
            node[1] = self.origin[1] + c as f64 * self.spacing;
            node[2] = self.origin[2];
        }
        true
    }

    fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
        self.network.rates(e, dxdt);
    }

    fn output(&self, _: usize, _: &Eval<'_>, _: &mut [f64]) {}

    fn analytical(&self) -> Analytical {
        Analytical::ALL
    }

    fn jac_x_pattern(&self) -> Option<CsrPattern> {
        Some(self.network.pattern().clone())
    }
    fn jac_x(&self, e: &Eval<'_>, values: &mut [f64]) {
        self.network.jac_x(e, values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::testing::{check_derivatives, object_config, TestRng};
    use crate::objects::Inputs;

    fn panel(params: &[(&str, &str)]) -> NetPanel {
        NetPanel::from_config(&object_config(NetPanel::TYPE_NAME, "N", params), &Environment::default()).unwrap()
    }

    fn random_state(p: &NetPanel, rng: &mut TestRng) -> Vec<f64> {
        let mut x = vec![0.0; p.n_states()];
        p.default_initial_state(0, &mut x);
        for node in x.chunks_exact_mut(NODE_STATES) {
            for (k, v) in node.iter_mut().enumerate() {
                *v += if k < 3 { rng.uniform(-0.2, 0.2) } else { rng.uniform(-1.0, 1.0) };
            }
        }
        x
    }

    #[test]
    fn derivatives_match_differences_with_exact_patterns() {
        let mut rng = TestRng::new(6);
        for (rows, cols) in [("2", "2"), ("2", "3"), ("4", "5")] {
            let p = panel(&[
                ("Rows", rows),
                ("Cols", cols),
                ("Stiffness", "400"),
                ("DiagonalStiffness", "150"),
                ("Damping", "2"),
                ("Spacing", "0.5"),
                ("NodeMass", "0.3"),
            ]);
            for _ in 0..3 {
                check_derivatives(&p, 0.0, &random_state(&p, &mut rng), &[]).assert_exact(1e-6);
            }
        }
    }

    /// The node-block structure is the 9-point stencil with the corners' rows removed.
    #[test]
    fn pattern_is_the_2d_mesh_with_empty_pinned_rows() {
        let (rows, cols) = (4, 5);
        let p = panel(&[
            ("Rows", "4"),
            ("Cols", "5"),
            ("Stiffness", "1"),
            ("Damping", "1"),
            ("Spacing", "1"),
            ("NodeMass", "1"),
        ]);
        let pattern = p.jac_x_pattern().unwrap();
        let mut blocks: Vec<_> = pattern.entries().map(|(i, j)| (i / NODE_STATES, j / NODE_STATES)).collect();
        blocks.sort_unstable();
        blocks.dedup();
        let mut expected = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                if p.is_pinned(r, c) {
                    continue;
                }
                for r2 in r.saturating_sub(1)..(r + 2).min(rows) {
                    for c2 in c.saturating_sub(1)..(c + 2).min(cols) {
                        expected.push((r * cols + c, r2 * cols + c2));
                    }
                }
            }
        }
        expected.sort_unstable();
        assert_eq!(blocks, expected);
        for (r, c) in [(0, 0), (0, 4), (3, 0), (3, 4)] {
            let i = NODE_STATES * (r * cols + c);
            assert!((i..i + NODE_STATES).all(|row| pattern.row(row).is_empty()));
        }
        // An interior node row block: 3 identity + 3 rows × 9 blocks × (3 K + 1 c).
        let i = NODE_STATES * (cols + 1);
        assert_eq!((i..i + NODE_STATES).map(|row| pattern.row(row).len()).sum::<usize>(), 3 + 3 * 9 * 4);
    }

    #[test]
    fn flat_panel_at_rest_falls_with_gravity_except_the_corners() {
        let params = [("Rows", "3"), ("Cols", "4"), ("Stiffness", "1e3"), ("Spacing", "0.25"), ("NodeMass", "1")];
        let cfg = object_config(NetPanel::TYPE_NAME, "N", &params);
        let p = NetPanel::from_config(&cfg, &Environment::default().gravity(9.8)).unwrap();
        let mut x = vec![0.0; p.n_states()];
        p.default_initial_state(0, &mut x);
        assert_eq!(&x[NODE_STATES * 5..NODE_STATES * 5 + 3], &[0.25, 0.25, 0.0]);
        let mut dx = vec![1.0; x.len()];
        p.ode(&Eval { t: 0.0, x: &x, u: Inputs::none() }, &mut dx);
        for (i, node) in dx.chunks_exact(NODE_STATES).enumerate() {
            let pinned = p.is_pinned(i / 4, i % 4);
            for (k, v) in node.iter().enumerate() {
                let expected = if k == 5 && !pinned { 9.8 } else { 0.0 };
                assert!((v - expected).abs() < 1e-9, "node {i}: {node:?}");
            }
        }
    }

    #[test]
    fn parameter_errors() {
        let cfg = object_config(
            NetPanel::TYPE_NAME,
            "N",
            &[("Rows", "1"), ("Stiffness", "1"), ("Spacing", "0"), ("NodeMass", "1")],
        );
        let e = NetPanel::from_config(&cfg, &Environment::default()).unwrap_err();
        let msgs: Vec<_> = e.iter().map(|e| e.message.as_str()).collect();
        assert!(msgs[0].contains("'Rows': '1' is not a whole number ≥ 2"), "{msgs:?}");
        assert!(msgs[1].contains("missing required parameter 'Cols'"), "{msgs:?}");
        assert!(msgs[2].contains("'Spacing' must be > 0"), "{msgs:?}");
    }
}
