//! The spring–dashpot lumped-mass network of `NetPanel`.
//!
//! Nodes of equal mass carry 6 states each, laid out node-major in one state group:
//!
//! ```text
//!   x[6i .. 6i+3] = p_i (position),   x[6i+3 .. 6i+6] = v_i (velocity)
//!   dp_i/dt = v_i
//!   dv_i/dt = Σ_links F_i / m + (0, 0, g)       (NED: gravity along +z)
//!   pinned node: dp_i/dt = dv_i/dt = 0 (its rows of ∂f/∂x are empty)
//! ```
//!
//! A *link* joins two nodes with a [`SpringLaw`]. The pattern of ∂f/∂x is built once from
//! the links' structure, together with
//! the value slot of every contribution, so `jac_x` only accumulates into fixed positions.

use super::link::{sub, SpringLaw, Vec3};
use super::Eval;
use crate::linalg::CsrPattern;

/// States per node.
pub(crate) const NODE_STATES: usize = 6;

#[derive(Clone, Copy, Debug)]
pub(crate) struct Link {
    pub a: usize,
    pub b: usize,
    pub law: SpringLaw,
}

/// Value slots of one 3×3 block (`None`: structurally zero).
type BlockSlots = [[Option<usize>; 3]; 3];

/// Where one link's contributions go: `[row end][column end]` with ends (a, b).
#[derive(Clone, Debug)]
struct LinkSlots {
    stiffness: [[BlockSlots; 2]; 2],
    damping: [[[Option<usize>; 3]; 2]; 2],
}

#[derive(Clone, Debug)]
pub(crate) struct Network {
    node_mass: f64,
    gravity: f64,
    pinned: Vec<bool>,
    links: Vec<Link>,
    pattern: CsrPattern,
    /// Slots of the dp/dt = v identities.
    identity_slots: Vec<usize>,
    link_slots: Vec<LinkSlots>,
}

impl Network {
    /// Links must join distinct nodes below `n_nodes`.
    pub fn new(n_nodes: usize, node_mass: f64, gravity: f64, pinned: Vec<bool>, links: Vec<Link>) -> Self {
        assert_eq!(pinned.len(), n_nodes);
        assert!(links.iter().all(|l| l.a != l.b && l.a < n_nodes && l.b < n_nodes));
        let n = NODE_STATES * n_nodes;
        let pos = |node: usize, a: usize| NODE_STATES * node + a;
        let vel = |node: usize, a: usize| NODE_STATES * node + 3 + a;

        let mut entries = Vec::new();
        for (i, _) in pinned.iter().enumerate().filter(|(_, &p)| !p) {
            entries.extend((0..3).map(|a| (pos(i, a), vel(i, a))));
        }
        for l in &links {
            for row in [l.a, l.b].into_iter().filter(|&r| !pinned[r]) {
                for col in [l.a, l.b] {
                    entries.extend(l.law.stiffness_entries().map(|(i, j)| (vel(row, i), pos(col, j))));
                    if l.law.has_damping() {
                        entries.extend((0..3).map(|a| (vel(row, a), vel(col, a))));
                    }
                }
            }
        }
        let pattern = CsrPattern::from_entries(n, n, entries);

        let block = |row: usize, col: usize, law: &SpringLaw| -> BlockSlots {
            let s = law.stiffness_structure();
            let mut b = [[None; 3]; 3];
            if !pinned[row] {
                for i in 0..3 {
                    for j in 0..3 {
                        if s[i][j] {
                            b[i][j] = pattern.find(vel(row, i), pos(col, j));
                        }
                    }
                }
            }
            b
        };
        let identity_slots = (0..n_nodes)
            .filter(|&i| !pinned[i])
            .flat_map(|i| (0..3).map(move |a| (i, a)))
            .map(|(i, a)| pattern.find(pos(i, a), vel(i, a)).expect("identity entry"))
            .collect();
        let link_slots = links
            .iter()
            .map(|l| {
                let ends = [l.a, l.b];
                let mut slots = LinkSlots { stiffness: [[[[None; 3]; 3]; 2]; 2], damping: [[[None; 3]; 2]; 2] };
                for (r, &row) in ends.iter().enumerate() {
                    for (c, &col) in ends.iter().enumerate() {
                        slots.stiffness[r][c] = block(row, col, &l.law);
                        if l.law.has_damping() && !pinned[row] {
                            for a in 0..3 {
                                slots.damping[r][c][a] = pattern.find(vel(row, a), vel(col, a));
                            }
                        }
                    }
                }
                slots
            })
            .collect();
        Network { node_mass, gravity, pinned, links, pattern, identity_slots, link_slots }
    }

    pub fn pattern(&self) -> &CsrPattern {
        &self.pattern
    }

    #[inline]
    fn link_d(&self, l: &Link, x: &[f64]) -> (Vec3, Vec3) {
        let (a, b) = (NODE_STATES * l.a, NODE_STATES * l.b);
        (sub(&x[b..b + 3], &x[a..a + 3]), sub(&x[b + 3..b + 6], &x[a + 3..a + 6]))
    }

    pub fn rates(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
        let x = e.x;
        for (i, &pinned) in self.pinned.iter().enumerate() {
            let r = NODE_STATES * i;
            if pinned {
                dxdt[r..r + NODE_STATES].fill(0.0);
            } else {
                dxdt[r..r + 3].copy_from_slice(&x[r + 3..r + 6]);
                dxdt[r + 3..r + 6].copy_from_slice(&[0.0, 0.0, self.gravity]);
            }
        }
        let inv_m = 1.0 / self.node_mass;
        for l in &self.links {
            let (d, dv) = self.link_d(l, x);
            let f = l.law.force(&d, &dv);
            for (node, sign) in [(l.a, inv_m), (l.b, -inv_m)] {
                if !self.pinned[node] {
                    let r = NODE_STATES * node + 3;
                    for a in 0..3 {
                        dxdt[r + a] += sign * f[a];
                    }
                }
            }
        }
    }

    pub fn jac_x(&self, e: &Eval<'_>, values: &mut [f64]) {
        values.fill(0.0);
        for &s in &self.identity_slots {
            values[s] = 1.0;
        }
        let inv_m = 1.0 / self.node_mass;
        // Row end r, column end c: the force on a is F, on b is −F; ∂F/∂p_a = −K, ∂F/∂p_b = K.
        let sign = |r: usize, c: usize| if r == c { -inv_m } else { inv_m };
        for (l, slots) in self.links.iter().zip(&self.link_slots) {
            let (d, _) = self.link_d(l, e.x);
            let k = l.law.stiffness_matrix(&d);
            for r in 0..2 {
                for c in 0..2 {
                    add_block(values, &slots.stiffness[r][c], &k, sign(r, c));
                    for slot in slots.damping[r][c].iter().flatten() {
                        values[*slot] += sign(r, c) * l.law.damping;
                    }
                }
            }
        }
    }
}

#[inline]
fn add_block(values: &mut [f64], slots: &BlockSlots, k: &[[f64; 3]; 3], scale: f64) {
    for i in 0..3 {
        for j in 0..3 {
            if let Some(s) = slots[i][j] {
                values[s] += scale * k[i][j];
            }
        }
    }
}

/// The most nodes one `Cable` or `NetPanel` may have: 6·10⁵ states, which take about 270 MB
/// to assemble (measured: 10⁶ nodes took 2.7 GB and 25 s before the first step). A larger
/// count is an input error, reported by `check` and never allocated before it (the objects
/// build at most this many).
pub const MAX_NODES: usize = 100_000;

/// Builder setters of `Cable` and `NetPanel` that store one parameter (in `self.p`) and
/// derive the object again from all of them.
macro_rules! rebuilding_setters {
    ($($(#[$doc:meta])* $name:ident => $field:ident;)*) => {
        $(
            $(#[$doc])*
            pub fn $name(mut self, value: f64) -> Self {
                self.p.$field = value;
                self.rebuild()
            }
        )*
    };
}
pub(crate) use rebuilding_setters;
