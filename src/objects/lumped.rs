//! Lumped-mass networks: the state, rates and derivatives shared by `Cable` and `NetPanel`.
//!
//! Nodes of equal mass carry 6 states each, laid out node-major in one state group:
//!
//! ```text
//!   x[6i .. 6i+3] = p_i (position),   x[6i+3 .. 6i+6] = v_i (velocity)
//!   dp_i/dt = v_i
//!   dv_i/dt = (Σ_links F_i + Σ_anchors F_i)/m + (0, 0, g)       (NED: gravity along +z)
//!   pinned node: dp_i/dt = dv_i/dt = 0 (its rows of ∂f/∂x are empty)
//! ```
//!
//! A *link* joins two nodes with a [`SpringLaw`]; an *anchor* joins a node to a point given by
//! an input port (a spring without dashpot, since the point's velocity is not an input).
//! Anchor `i` reads input port `i` and produces output port `i`, the force the network exerts
//! on that point. The pattern of ∂f/∂x is built once from the links' structure, together with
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

#[derive(Clone, Copy, Debug)]
pub(crate) struct Anchor {
    pub node: usize,
    /// Spring only: its damping is ignored.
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
    n_nodes: usize,
    node_mass: f64,
    gravity: f64,
    pinned: Vec<bool>,
    links: Vec<Link>,
    anchors: Vec<Anchor>,
    pattern: CsrPattern,
    /// Slots of the dp/dt = v identities.
    identity_slots: Vec<usize>,
    link_slots: Vec<LinkSlots>,
    /// Slot of row v_node, column p_node for each anchor.
    anchor_slots: Vec<BlockSlots>,
}

impl Network {
    /// Links must join distinct nodes below `n_nodes`; anchors must name such nodes.
    pub fn new(
        n_nodes: usize,
        node_mass: f64,
        gravity: f64,
        pinned: Vec<bool>,
        links: Vec<Link>,
        anchors: Vec<Anchor>,
    ) -> Self {
        assert_eq!(pinned.len(), n_nodes);
        assert!(links.iter().all(|l| l.a != l.b && l.a < n_nodes && l.b < n_nodes));
        assert!(anchors.iter().all(|a| a.node < n_nodes));
        let anchors: Vec<Anchor> =
            anchors.into_iter().map(|a| Anchor { law: SpringLaw { damping: 0.0, ..a.law }, ..a }).collect();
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
        for an in anchors.iter().filter(|an| !pinned[an.node]) {
            entries.extend(an.law.stiffness_entries().map(|(i, j)| (vel(an.node, i), pos(an.node, j))));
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
        let anchor_slots = anchors.iter().map(|an| block(an.node, an.node, &an.law)).collect();
        Network {
            n_nodes,
            node_mass,
            gravity,
            pinned,
            links,
            anchors,
            pattern,
            identity_slots,
            link_slots,
            anchor_slots,
        }
    }

    pub fn n_states(&self) -> usize {
        NODE_STATES * self.n_nodes
    }

    pub fn pattern(&self) -> &CsrPattern {
        &self.pattern
    }

    /// The anchor point of anchor `i` (input port `i`) and its node's position.
    #[inline]
    fn anchor_d(&self, i: usize, e: &Eval<'_>) -> Vec3 {
        let node = self.anchors[i].node;
        sub(e.u.port(i), &e.x[NODE_STATES * node..NODE_STATES * node + 3])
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
        for (i, an) in self.anchors.iter().enumerate() {
            if !self.pinned[an.node] {
                let f = an.law.force(&self.anchor_d(i, e), &[0.0; 3]);
                let r = NODE_STATES * an.node + 3;
                for a in 0..3 {
                    dxdt[r + a] += inv_m * f[a];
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
        // Anchor force on the node s(P − p): ∂/∂p = −K.
        for (i, (an, slots)) in self.anchors.iter().zip(&self.anchor_slots).enumerate() {
            let k = an.law.stiffness_matrix(&self.anchor_d(i, e));
            add_block(values, slots, &k, -inv_m);
        }
    }

    /// Pattern of ∂f/∂(input `i`): rows v_node, the anchor's stiffness structure.
    pub fn jac_u_pattern(&self, i: usize) -> CsrPattern {
        let an = &self.anchors[i];
        let rows = if self.pinned[an.node] { None } else { Some(NODE_STATES * an.node + 3) };
        let entries = rows.into_iter().flat_map(|r| an.law.stiffness_entries().map(move |(a, b)| (r + a, b)));
        CsrPattern::from_entries(self.n_states(), 3, entries)
    }

    /// ∂f/∂P = K/m on the node's velocity rows (CSR order = row-major order of K's entries).
    pub fn jac_u(&self, i: usize, e: &Eval<'_>, values: &mut [f64]) {
        let an = &self.anchors[i];
        if self.pinned[an.node] {
            return;
        }
        let k = an.law.stiffness_matrix(&self.anchor_d(i, e));
        for ((a, b), v) in an.law.stiffness_entries().zip(values.iter_mut()) {
            *v = k[a][b] / self.node_mass;
        }
    }

    /// Output `i`: the force on anchor point `i`, `−s(P − p_node)`.
    pub fn anchor_force(&self, i: usize, e: &Eval<'_>, y: &mut [f64]) {
        let f = self.anchors[i].law.force(&self.anchor_d(i, e), &[0.0; 3]);
        for a in 0..3 {
            y[a] = -f[a];
        }
    }

    /// ∂(output `i`)/∂x: `K` on the node's position columns.
    pub fn anchor_force_x_pattern(&self, i: usize) -> CsrPattern {
        let an = &self.anchors[i];
        let c = NODE_STATES * an.node;
        CsrPattern::from_entries(3, self.n_states(), an.law.stiffness_entries().map(|(a, b)| (a, c + b)))
    }

    /// ∂(output `i`)/∂(input `i`) = −K; the other inputs do not enter.
    pub fn anchor_force_u_pattern(&self, output: usize, input: usize) -> CsrPattern {
        if output == input {
            CsrPattern::from_entries(3, 3, self.anchors[output].law.stiffness_entries())
        } else {
            CsrPattern::empty(3, 3)
        }
    }

    /// Values of ∂(output `i`)/∂x (`sign` = 1) or ∂(output `i`)/∂(input `i`) (`sign` = −1).
    pub fn anchor_force_jac(&self, i: usize, sign: f64, e: &Eval<'_>, values: &mut [f64]) {
        let an = &self.anchors[i];
        let k = an.law.stiffness_matrix(&self.anchor_d(i, e));
        for ((a, b), v) in an.law.stiffness_entries().zip(values.iter_mut()) {
            *v = sign * k[a][b];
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
