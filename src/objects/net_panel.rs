//! `NetPanel`: a flat rectangular net of `Rows` × `Cols` nodes with its four corners held
//! fixed — the planar case of `NetCage`, with the same bars and the same netting parameters.
//!
//! ```text
//!   node (r, c) starts at Origin + (r·Spacing, c·Spacing, 0) (rows along north)
//!   P ── o ── o ── P       ── |  bars of length Spacing, tension only (objects/line_network/)
//!   |    |    |    |       P     a corner, held at its initial position
//!   o ── o ── o ── o
//!   |    |    |    |
//!   P ── o ── o ── P
//! ```
//!
//! State group `Nodes`: 6 per node but the corners, row-major. Parameters as `NetCage`'s:
//! `Rows`, `Cols` (required, ≥ 2), `Spacing` (required, > 0), `MassPerArea`, `EA` (one bar,
//! N) (required), `Solidity` (0.2), `Cd` (1.2), `Density` (1140), `DampingRatio` (0.5),
//! `Origin` (0,0,0); the drag, mass and buoyancy of each mesh cell go to its bars as in
//! `NetCage` (see `objects/net_cage.rs`). No ports; ρ, g and the current are the
//! `Environment`'s.

use super::environment::Environment;
use super::line_network::{LineNetwork, NodeRef, Segment, NODE};
use super::net_cage::{net_bar, NetMaterial};
use super::params::ParamReader;
use super::{Analytical, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

/// The most nodes one panel may have.
pub use super::line_network::MAX_NODES;

/// A net panel (see the module documentation).
///
/// ```
/// use fhsim::objects::{environment::Environment, net_panel::NetPanel, SimObject};
/// let p = NetPanel::new("Net", 4, 5, 0.5, &Environment::default());
/// assert_eq!(p.n_states(), 6 * (20 - 4));
/// ```
#[derive(Clone, Debug)]
pub struct NetPanel {
    sig: Signature,
    rows: usize,
    cols: usize,
    spacing: f64,
    origin: [f64; 3],
    material: NetMaterial,
    network: LineNetwork,
    /// The corners' positions (ends 0..4).
    corners: [[f64; 3]; 4],
    /// Per node (row-major): its free-node index, or None for a corner.
    free_index: Vec<Option<usize>>,
}

impl NetPanel {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "NetPanel";

    /// A `rows` × `cols` panel of `spacing` with the default netting (0.3 kg/m², EA = 1e4 N
    /// per bar) in `env`.
    pub fn new(name: impl Into<String>, rows: usize, cols: usize, spacing: f64, env: &Environment) -> Self {
        let material = NetMaterial { mass_per_area: 0.3, ea: 1e4, ..NetMaterial::default() };
        NetPanel::with_material(name.into(), rows, cols, spacing, [0.0; 3], material, env)
    }

    fn with_material(
        name: String,
        rows: usize,
        cols: usize,
        spacing: f64,
        origin: [f64; 3],
        material: NetMaterial,
        env: &Environment,
    ) -> Self {
        // At least 2×2 is built even when `check` will reject the size (never a panic first).
        let too_many = rows.checked_mul(cols).is_none_or(|n| n > MAX_NODES);
        let (r, c) = if too_many { (2, 2) } else { (rows.max(2), cols.max(2)) };
        let corner = |i: usize, j: usize| (i == 0 || i + 1 == r) && (j == 0 || j + 1 == c);
        let mut free_index = Vec::with_capacity(r * c);
        let mut corner_of = Vec::with_capacity(r * c);
        let (mut n_free, mut n_corner) = (0, 0);
        for i in 0..r {
            for j in 0..c {
                if corner(i, j) {
                    free_index.push(None);
                    corner_of.push(Some(n_corner));
                    n_corner += 1;
                } else {
                    free_index.push(Some(n_free));
                    corner_of.push(None);
                    n_free += 1;
                }
            }
        }
        let node = |i: usize, j: usize| match (free_index[i * c + j], corner_of[i * c + j]) {
            (Some(f), _) => NodeRef::Free(f),
            (None, Some(k)) => NodeRef::End(k),
            (None, None) => unreachable!("every node is free or a corner"),
        };
        let mut segments = Vec::new();
        for i in 0..r {
            for j in 0..c {
                if j + 1 < c {
                    segments.push(Segment { a: node(i, j), b: node(i, j + 1), props: 0 });
                }
                if i + 1 < r {
                    segments.push(Segment { a: node(i, j), b: node(i + 1, j), props: 0 });
                }
            }
        }
        let props = [net_bar(&material, spacing.max(f64::MIN_POSITIVE), spacing)];
        let network = LineNetwork::new(n_free, 4, &segments, &props, &[], env);
        let at = |i: usize, j: usize| [origin[0] + i as f64 * spacing, origin[1] + j as f64 * spacing, origin[2]];
        let corners = [at(0, 0), at(0, c - 1), at(r - 1, 0), at(r - 1, c - 1)];
        NetPanel {
            sig: Signature {
                name: name.clone(),
                states: vec![PortSpec::new("Nodes", NODE * n_free)],
                ..Signature::default()
            },
            rows,
            cols,
            spacing,
            origin,
            material,
            network,
            corners,
            free_index,
        }
    }

    /// From a `<Lib SimObject="NetPanel">` element.
    pub fn from_config(cfg: &ObjectConfig, env: &Environment) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let rows = r.usize_required("Rows", 2);
        let cols = r.usize_required("Cols", 2);
        let spacing = r.f64_required("Spacing");
        let material = NetMaterial::read(&mut r);
        let o = r.vec_or("Origin", &[0.0; 3]);
        let p = NetPanel::with_material(cfg.name.clone(), rows, cols, spacing, [o[0], o[1], o[2]], material, env);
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
    /// Whether node `(r, c)` is a fixed corner.
    pub fn is_pinned(&self, r: usize, c: usize) -> bool {
        (r == 0 || r + 1 == self.rows) && (c == 0 || c + 1 == self.cols)
    }
    /// The state index of node `(r, c)`'s first state (None for a corner).
    pub fn node_offset(&self, r: usize, c: usize) -> Option<usize> {
        self.free_index[r * self.cols + c].map(|f| NODE * f)
    }

    fn ends(&self) -> impl Fn(usize) -> ([f64; 3], [f64; 3]) + '_ {
        move |k| (self.corners[k], [0.0; 3])
    }
}

impl SimObject for NetPanel {
    fn lightly_damped_modes(&self) -> bool {
        true
    }
    fn jacobian_leaves_out(&self, row: &str, col: &str) -> bool {
        self.network.leaves_out(row, col)
    }
    fn shape(&self) -> Option<crate::geometry::ObjectShape> {
        use crate::geometry::{Local, MeshKind};
        let corner = |k: usize, c: usize| Local::Fixed(self.corners[k][c]);
        Some(self.network.mesh(MeshKind::Net, &corner))
    }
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
        ParamError::positive(&mut e, "Spacing", self.spacing);
        self.material.check(&mut e);
        e
    }

    fn default_initial_state(&self, _: usize, x0: &mut [f64]) -> bool {
        x0.fill(0.0);
        for r in 0..self.rows.max(2) {
            for c in 0..self.cols.max(2) {
                if let Some(k) = self.free_index.get(r * self.cols.max(2) + c).copied().flatten() {
                    let node = &mut x0[NODE * k..NODE * k + 3];
                    node.copy_from_slice(&[
                        self.origin[0] + r as f64 * self.spacing,
                        self.origin[1] + c as f64 * self.spacing,
                        self.origin[2],
                    ]);
                }
            }
        }
        true
    }

    fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
        self.network.rates(e.t, e.x, &self.ends(), dxdt);
    }

    fn output(&self, _: usize, _: &Eval<'_>, _: &mut [f64]) {}

    fn analytical(&self) -> Analytical {
        Analytical::ALL
    }

    fn jac_x_pattern(&self) -> Option<CsrPattern> {
        Some(self.network.pattern().clone())
    }
    fn jac_x(&self, e: &Eval<'_>, values: &mut [f64]) {
        self.network.jac_x(e.t, e.x, &self.ends(), values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::testing::{check_derivatives, object_config, TestRng};
    use crate::objects::Inputs;

    const NET: [(&str, &str); 4] = [("Spacing", "0.5"), ("MassPerArea", "0.3"), ("EA", "400"), ("Cd", "1.2")];

    fn panel(rows: &str, cols: &str, env: &Environment) -> NetPanel {
        let mut p = NET.to_vec();
        p.extend([("Rows", rows), ("Cols", cols)]);
        NetPanel::from_config(&object_config(NetPanel::TYPE_NAME, "N", &p), env).unwrap()
    }

    #[test]
    fn derivatives_match_differences_with_exact_patterns() {
        let env = Environment::default().current([0.3, 0.1, 0.0]);
        let mut rng = TestRng::new(6);
        for (rows, cols) in [("2", "3"), ("3", "3"), ("4", "5")] {
            let p = panel(rows, cols, &env);
            for _ in 0..3 {
                let mut x = vec![0.0; p.n_states()];
                p.default_initial_state(0, &mut x);
                for (k, v) in x.iter_mut().enumerate() {
                    *v += if k % 6 < 3 { rng.uniform(-0.1, 0.1) } else { rng.uniform(-1.0, 1.0) };
                }
                check_derivatives(&p, 0.0, &x, &[]).assert_exact(1e-5);
            }
        }
    }

    /// The node-block structure is the 5-point stencil of the mesh without the corners.
    #[test]
    fn pattern_is_the_2d_mesh_without_the_corners() {
        let (rows, cols) = (4, 5);
        let p = panel("4", "5", &Environment::default());
        let pattern = p.jac_x_pattern().unwrap();
        let mut blocks: Vec<_> = pattern.entries().map(|(i, j)| (i / NODE, j / NODE)).collect();
        blocks.sort_unstable();
        blocks.dedup();
        let mut expected = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                let Some(i) = p.node_offset(r, c) else { continue };
                let mut push = |r2: usize, c2: usize| {
                    if let Some(j) = p.node_offset(r2, c2) {
                        expected.push((i / NODE, j / NODE));
                    }
                };
                push(r, c);
                if c > 0 {
                    push(r, c - 1);
                }
                if c + 1 < cols {
                    push(r, c + 1);
                }
                if r > 0 {
                    push(r - 1, c);
                }
                if r + 1 < rows {
                    push(r + 1, c);
                }
            }
        }
        expected.sort_unstable();
        assert_eq!(blocks, expected);
    }

    #[test]
    fn flat_panel_at_rest_falls_with_its_weight_in_water() {
        let env = Environment::default().gravity(9.8);
        // 3 m under the surface (z down), every bar wet.
        let mut params = NET.to_vec();
        params.extend([("Rows", "3"), ("Cols", "4"), ("Origin", "0,0,3")]);
        let p = NetPanel::from_config(&object_config(NetPanel::TYPE_NAME, "N", &params), &env).unwrap();
        let mut x = vec![0.0; p.n_states()];
        p.default_initial_state(0, &mut x);
        let k = p.node_offset(1, 1).unwrap();
        assert_eq!(&x[k..k + 3], &[0.5, 0.5, 3.0]);
        let mut dx = vec![1.0; x.len()];
        p.ode(&Eval { t: 0.0, x: &x, u: Inputs::none() }, &mut dx);
        // Unstretched and at rest: only the weight less the buoyancy of nylon (1140 kg/m³).
        let g = 9.8 * (1.0 - env.water_density / 1140.0);
        for node in dx.chunks_exact(NODE) {
            for (k, v) in node.iter().enumerate() {
                let expected = if k == 5 { g } else { 0.0 };
                assert!((v - expected).abs() < 1e-12, "{node:?}");
            }
        }
    }

    #[test]
    fn parameter_errors() {
        let cfg = object_config(
            NetPanel::TYPE_NAME,
            "N",
            &[("Rows", "1"), ("EA", "1"), ("Spacing", "0"), ("MassPerArea", "1")],
        );
        let e = NetPanel::from_config(&cfg, &Environment::default()).unwrap_err();
        let msgs: Vec<_> = e.iter().map(|e| e.message.as_str()).collect();
        assert!(msgs[0].contains("'Rows': '1' is not a whole number ≥ 2"), "{msgs:?}");
        assert!(msgs[1].contains("missing required parameter 'Cols'"), "{msgs:?}");
        assert!(msgs.iter().any(|m| m.contains("'Spacing' must be > 0")), "{msgs:?}");
    }
}
