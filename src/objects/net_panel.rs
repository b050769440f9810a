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
//! `NodeMass` (required, > 0), `Gravity` (default 9.81), `Origin` (default 0,0,0). Default
//! initial state: the flat, unstretched grid in the horizontal plane, node (r, c) at
//! `Origin + (r·Spacing, c·Spacing, 0)` (rows along north), at rest.

use std::f64::consts::SQRT_2;

use super::link::SpringLaw;
use super::lumped::{Link, Network, NODE_STATES};
use super::mass::STANDARD_GRAVITY;
use super::params::ParamReader;
use super::{Analytical, Eval, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

#[derive(Clone, Debug)]
pub struct NetPanel {
    sig: Signature,
    rows: usize,
    cols: usize,
    spacing: f64,
    origin: [f64; 3],
    network: Network,
}

impl NetPanel {
    pub const TYPE_NAME: &'static str = "NetPanel";

    pub fn build(cfg: &ObjectConfig) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let rows = r.usize_required("Rows", 2);
        let cols = r.usize_required("Cols", 2);
        let stiffness = r.f64_required("Stiffness");
        let stiffness = r.non_negative("Stiffness", stiffness);
        let diagonal_stiffness = r.f64_or("DiagonalStiffness", stiffness);
        let diagonal_stiffness = r.non_negative("DiagonalStiffness", diagonal_stiffness);
        let damping = r.f64_or("Damping", 0.0);
        let damping = r.non_negative("Damping", damping);
        let spacing = r.f64_required("Spacing");
        let spacing = r.positive("Spacing", spacing);
        let node_mass = r.f64_required("NodeMass");
        let node_mass = r.positive("NodeMass", node_mass);
        let gravity = r.f64_or("Gravity", STANDARD_GRAVITY);
        let origin = r.vec_or("Origin", &[0.0; 3]);
        r.finish(false)?;

        let edge = SpringLaw { stiffness, damping, rest_length: spacing };
        let diagonal = SpringLaw { stiffness: diagonal_stiffness, damping, rest_length: spacing * SQRT_2 };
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
        let network = Network::new(n_nodes, node_mass, gravity, pinned, links, Vec::new());
        Ok(NetPanel {
            sig: Signature {
                name: cfg.name.clone(),
                states: vec![PortSpec::new("Nodes", NODE_STATES * n_nodes)],
                inputs: Vec::new(),
                outputs: Vec::new(),
            },
            rows,
            cols,
            spacing,
            origin: [origin[0], origin[1], origin[2]],
            network,
        })
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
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
        NetPanel::build(&object_config(NetPanel::TYPE_NAME, "N", params)).unwrap()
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
        let p = panel(&[
            ("Rows", "3"),
            ("Cols", "4"),
            ("Stiffness", "1e3"),
            ("Spacing", "0.25"),
            ("NodeMass", "1"),
            ("Gravity", "9.8"),
        ]);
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
        let e = NetPanel::build(&cfg).unwrap_err();
        let msgs: Vec<_> = e.iter().map(|e| e.message.as_str()).collect();
        assert!(msgs[0].contains("'Rows': '1' is not a whole number ≥ 2"), "{msgs:?}");
        assert!(msgs[1].contains("missing required parameter 'Cols'"), "{msgs:?}");
        assert!(msgs[2].contains("'Spacing' must be > 0"), "{msgs:?}");
    }
}
