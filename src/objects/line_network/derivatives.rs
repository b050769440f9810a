//! The line network's derivatives: ∂f/∂x, ∂f/∂(end inputs) and the end forces'
//! derivatives, all from the node law on dual numbers seeded with a node's and its
//! neighbours' states, in the patterns `LineNetwork` builds.

use super::v3::{self, V3};
use super::{CsrPattern, Dual, LineNetwork, Locals, Real, JUNCTION_SEEDS, NODE};

impl LineNetwork {
    /// Node `i`'s acceleration with derivatives by its locals' states (slot s: seeds 6s..6s+6).
    fn accel_dual(&self, i: usize, t: f64, x: &[f64], ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>)) -> DualAccel {
        let l = self.locals(i, x, ends);
        let n = self.nodes[i].others.len() + 1;
        if n <= 3 {
            let d: Locals<Dual<18>> = std::array::from_fn(|s| seed_pair(&l, s));
            DualAccel::Small(self.accel(i, Some(t), &d[..n]))
        } else {
            let d: Locals<Dual<JUNCTION_SEEDS>> = std::array::from_fn(|s| seed_pair(&l, s));
            DualAccel::Large(self.accel(i, Some(t), &d[..n]))
        }
    }

    /// ∂f/∂x in [`LineNetwork::pattern`]'s order.
    pub fn jac_x(&self, t: f64, x: &[f64], ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>), values: &mut [f64]) {
        let mut k = 0;
        for i in 0..self.nodes.len() {
            let blocks = &self.row_blocks[i];
            if self.dormant(i) {
                let len = 3 + 9 * blocks.len();
                values[k..k + len].fill(0.0);
                k += len;
                continue;
            }
            values[k..k + 3].fill(1.0);
            k += 3;
            let acc = self.accel_dual(i, t, x, ends);
            for a in 0..3 {
                for block in blocks {
                    let live = self.live(block.gate);
                    for b in 0..3 {
                        values[k] = if live { acc.d(a, block.seed + b) } else { 0.0 };
                        k += 1;
                    }
                }
            }
        }
    }

    /// Whether the velocity of end `end` enters the accelerations (through damping).
    fn end_velocity_enters(&self, end: usize) -> bool {
        self.end_segments[end].iter().any(|(_, h)| h.ba_l != 0.0)
    }

    /// The pattern of ∂f/∂(end `end`'s position, or its velocity).
    pub fn jac_end_pattern(&self, end: usize, velocity: bool) -> CsrPattern {
        let n = NODE * self.nodes.len();
        if velocity && !self.end_velocity_enters(end) {
            return CsrPattern::empty(n, 3);
        }
        let mut rows: Vec<usize> = self.end_users[end].iter().map(|&(i, _)| i).collect();
        rows.sort_unstable();
        rows.dedup();
        CsrPattern::from_entries(
            n,
            3,
            rows.into_iter().flat_map(|i| (0..9).map(move |e| (NODE * i + 3 + e / 3, e % 3))),
        )
    }

    /// ∂f/∂(end position or velocity) in [`LineNetwork::jac_end_pattern`]'s order.
    pub fn jac_end(
        &self,
        end: usize,
        velocity: bool,
        t: f64,
        x: &[f64],
        ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>),
        values: &mut [f64],
    ) {
        if values.is_empty() {
            return;
        }
        let users = &self.end_users[end];
        let mut k = 0;
        let mut idx = 0;
        while idx < users.len() {
            let i = users[idx].0;
            if self.released[end] || self.dormant(i) {
                // The node reads the end's spare (or is dormant): nothing of the input.
                values[k..k + 9].fill(0.0);
                k += 9;
                while idx < users.len() && users[idx].0 == i {
                    idx += 1;
                }
                continue;
            }
            let acc = self.accel_dual(i, t, x, ends);
            for a in 0..3 {
                for b in 0..3 {
                    // One end may meet a node through several segments: their seeds add.
                    values[k] = users[idx..]
                        .iter()
                        .take_while(|u| u.0 == i)
                        .map(|&(_, slot)| acc.d(a, NODE * slot + if velocity { 3 } else { 0 } + b))
                        .sum();
                    k += 1;
                }
            }
            while idx < users.len() && users[idx].0 == i {
                idx += 1;
            }
        }
    }

    /// The force the network exerts on end `end`, with derivatives by the end's state (seeds
    /// 0..6) and its neighbours' (6s..6s+6).
    fn end_force_dual(
        &self,
        end: usize,
        x: &[f64],
        ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>),
    ) -> V3<Dual<JUNCTION_SEEDS>> {
        let (r, v) = ends(end);
        let (r, v) = (Dual::vars(&r, 0), Dual::vars(&v, 3));
        let mut f = [Dual::cst(0.0); 3];
        for (s, (other, h)) in self.end_segments[end].iter().enumerate() {
            let (ro, vo) = self.state(*other, x, ends);
            let base = NODE * (s + 1);
            f = v3::add(f, Self::segment(h, r, v, Dual::vars(&ro, base), Dual::vars(&vo, base + 3)));
        }
        f
    }

    pub fn end_force_x_pattern(&self, end: usize) -> CsrPattern {
        let cols = &self.end_columns[end];
        let n = NODE * self.nodes.len();
        CsrPattern::from_entries(
            3,
            n,
            (0..3).flat_map(|a| cols.iter().flat_map(move |c| (0..3).map(move |b| (a, c.col + b)))),
        )
    }

    /// ∂(force on end)/∂x; the columns of one free node met twice add up (never the case
    /// for the objects here: a node meets an end through one segment).
    pub fn end_force_jac_x(
        &self,
        end: usize,
        x: &[f64],
        ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>),
        values: &mut [f64],
    ) {
        if self.released[end] {
            values.fill(0.0);
            return;
        }
        let f = self.end_force_dual(end, x, ends);
        let mut k = 0;
        for fa in &f {
            for c in &self.end_columns[end] {
                let live = self.live(c.gate);
                for b in 0..3 {
                    values[k] = if live { fa.d[c.seed + b] } else { 0.0 };
                    k += 1;
                }
            }
        }
    }

    /// The pattern of ∂(force on end `output`)/∂(end `input`'s position or velocity).
    pub fn end_force_u_pattern(&self, output: usize, input: usize, velocity: bool) -> CsrPattern {
        if output == input && (!velocity || self.end_velocity_enters(output)) {
            CsrPattern::from_entries(3, 3, (0..9).map(|e| (e / 3, e % 3)))
        } else {
            CsrPattern::empty(3, 3)
        }
    }

    pub fn end_force_jac_u(
        &self,
        end: usize,
        velocity: bool,
        x: &[f64],
        ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>),
        values: &mut [f64],
    ) {
        if values.is_empty() {
            return;
        }
        if self.released[end] {
            values.fill(0.0);
            return;
        }
        let f = self.end_force_dual(end, x, ends);
        let seed = if velocity { 3 } else { 0 };
        for a in 0..3 {
            for b in 0..3 {
                values[3 * a + b] = f[a].d[seed + b];
            }
        }
    }
}

fn seed_pair<const N: usize>(l: &Locals<f64>, s: usize) -> (V3<Dual<N>>, V3<Dual<N>>) {
    if s < l.len() && NODE * s + NODE <= N {
        (Dual::vars(&l[s].0, NODE * s), Dual::vars(&l[s].1, NODE * s + 3))
    } else {
        ([Dual::cst(0.0); 3], [Dual::cst(0.0); 3])
    }
}

/// A node's acceleration as dual numbers of either size (on the stack: it lives for one
/// node's Jacobian rows, and boxing the large one would allocate inside a step).
#[allow(clippy::large_enum_variant)]
enum DualAccel {
    Small(V3<Dual<18>>),
    Large(V3<Dual<JUNCTION_SEEDS>>),
}

impl DualAccel {
    #[inline]
    fn d(&self, a: usize, seed: usize) -> f64 {
        match self {
            DualAccel::Small(v) => v[a].d[seed],
            DualAccel::Large(v) => v[a].d[seed],
        }
    }
}
