//! The hydrodynamic lumped-mass network shared by `Cable`, `CableNetwork`, `NetCage` and
//! `NetPanel`:
//! free nodes joined by tension-only segments, with MoorDyn's node law (Hall & Goupee 2015;
//! MoorDyn v2 `Line::getStateDeriv`), and end points given by input ports.
//!
//! ```text
//!   segment a→b, unstretched l, stretched ℓ, e = (r_b − r_a)/ℓ, ℓ̇ = e·(v_b − v_a):
//!     force on a    EA (ℓ − l)/l e  when ℓ > l (else 0)  +  BA ℓ̇/l e  (on slack segments too)
//!   node: each incident segment gives half of its weight, drag and mass:
//!     weight        ½ (w − ρ V/l) g l e_z
//!     drag          u = U(z) − v, tangent q, u_t = (u·q) q, u_n = u − u_t:
//!                   ½ ρ Cdn d (l/2) |u_n| u_n + ½ ρ Cdt π d (l/2) |u_t| u_t
//!     mass          ½ [w l I + ρ V (Can (I − q qᵀ) + Cat q qᵀ)]
//!     seabed        δ = z − Depth > 0: B_z = −(k_b δ + c_b v_z) d (l/2) and MoorDyn's
//!                   friction min(μ c_f |v_h|, μ |B_z|) against the horizontal velocity
//!   waves (the Environment's sea): the drag's fluid velocity is current + waves, plus the
//!                 fluid inertia ρ V [(1 + Can) a_n + (1 + Cat) a_t] of the waves'
//!                 acceleration. Each half's buoyancy, drag, fluid inertia and added mass
//!                 count in proportion to the part of its segment under the surface (at the
//!                 node's elevation; z = 0 in calm water), within the line's radius of it
//!                 continuously (`submerged_fraction`).
//!                 The waves' gradient in the node's position is left out of the Jacobian.
//!   q: an interior node of a line (two segments of one line) uses unit(r_next − r_prev), as
//!   MoorDyn; a junction (any other count) uses each segment's own direction for its half
//!   dv/dt = M⁻¹ F   (M = a I + b q qᵀ in closed form on a line; a 3×3 solve at a junction)
//! ```
//!
//! Every law is written once over [`Real`]: `f64` for the right-hand side, dual numbers
//! seeded with the node's and its neighbours' states for the Jacobian.

use std::f64::consts::PI;

use super::ad::v3::{self, V3};
use super::ad::{Dual, Real};
use super::environment::Environment;
use super::Eval;
use crate::linalg::CsrPattern;

mod derivatives;
mod shape;

/// States per free node: [x, y, z, vx, vy, vz].
pub(crate) const NODE: usize = 6;
/// The most segments that may meet at one node (bridles and psi junctions have 3 or 4).
pub(crate) const MAX_DEGREE: usize = 5;
/// Seeds of a junction's dual numbers: itself and up to [`MAX_DEGREE`] neighbours.
const JUNCTION_SEEDS: usize = NODE * (MAX_DEGREE + 1);
/// The most segments or nodes one `Cable`, `CableNetwork`, `NetCage` or `NetPanel` may
/// have: 6·10⁵ states, which take about 270 MB to assemble (assembly grows linearly: 10⁶ nodes
/// of a lumped line took 2.7 GB and 25 s before the first step). A larger count is an input
/// error, reported by `check` before anything of that size is allocated.
pub const MAX_NODES: usize = 100_000;
/// MoorDyn v2's default `FricDamp` (N·s/m): the slope of seabed friction at low speed.
pub(crate) const FRICTION_DAMPING: f64 = 200.0;

/// A segment's material and hydrodynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LineProps {
    /// Unstretched segment length, m.
    pub l: f64,
    /// Axial stiffness EA, N.
    pub ea: f64,
    /// Internal damping BA, N·s.
    pub ba: f64,
    /// Mass per length in air, kg/m.
    pub mass_per_length: f64,
    /// Displaced volume per length, m³/m.
    pub volume_per_length: f64,
    /// Drag diameter, m.
    pub diameter: f64,
    pub cdn: f64,
    pub cdt: f64,
    pub can: f64,
    pub cat: f64,
    pub friction: f64,
    pub friction_damping: f64,
}

impl LineProps {
    /// A line of `diameter` (volume-equivalent, also the drag diameter), segment length `l`.
    pub fn line(l: f64, diameter: f64, mass_per_length: f64, ea: f64, ba: f64) -> Self {
        LineProps {
            l,
            ea,
            ba,
            mass_per_length,
            volume_per_length: PI * diameter * diameter / 4.0,
            diameter,
            cdn: 0.0,
            cdt: 0.0,
            can: 0.0,
            cat: 0.0,
            friction: 0.0,
            friction_damping: FRICTION_DAMPING,
        }
    }
}

/// One end of a segment: a free node (its index) or an end point (an input).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum NodeRef {
    Free(usize),
    End(usize),
}

/// A segment between two nodes with the index of its properties.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Segment {
    pub a: NodeRef,
    pub b: NodeRef,
    pub props: usize,
}

/// The half-segment constants one segment gives each of its nodes.
#[derive(Clone, Copy, Debug, Default)]
struct Half {
    ea_l: f64,
    ba_l: f64,
    l: f64,
    weight: f64,
    /// The half-segment's buoyancy ρ V g (N), lost above the instantaneous surface.
    buoyancy: f64,
    /// Its displaced mass ρ V (kg), for the fluid inertia force.
    displaced: f64,
    /// The line's radius d/2 (m): the band around the surface over which a segment wets.
    radius: f64,
    drag_n: f64,
    drag_t: f64,
    mass: f64,
    added_n: f64,
    added_t: f64,
    /// Seabed stiffness and damping over the half-segment's contact area.
    seabed_k: f64,
    seabed_c: f64,
    friction: f64,
    friction_damping: f64,
}

/// A free node's incident segments: the other end and the half-segment constants.
#[derive(Clone, Debug)]
struct FreeNode {
    others: Vec<NodeRef>,
    halves: Vec<Half>,
    /// Extra mass at the node (a junction's or a sinker's), kg, and its weight in water, N.
    point_mass: f64,
    point_weight: f64,
    /// Two segments of one line: MoorDyn's interior node.
    interior: bool,
}

/// Where a free node's local seeds come from: itself (slot 0), then its neighbours.
#[derive(Clone, Debug)]
pub(crate) struct LineNetwork {
    nodes: Vec<FreeNode>,
    /// Per end point: the free nodes next to it, with the end's slot in their local lists.
    end_users: Vec<Vec<(usize, usize)>>,
    /// Per end point: the segments at it (other end, half constants).
    end_segments: Vec<Vec<(NodeRef, Half)>>,
    /// Per end point: the free-node columns its force reads, (column block, seed), sorted.
    end_columns: Vec<Vec<ColumnBlock>>,
    env: Environment,
    pattern: CsrPattern,
    /// Per free node: the column blocks of its acceleration rows, sorted.
    row_blocks: Vec<Vec<ColumnBlock>>,
    /// Per end point that can part: the spare free node that carries it once released.
    spare: Vec<Option<usize>>,
    /// Per end point: released (its segments end at its spare node, which moves freely).
    released: Vec<bool>,
    /// Per free node: the end point it is the spare of.
    spare_of: Vec<Option<usize>>,
}

/// A 3-column block of a Jacobian row: its first column, the local seed it reads, and the
/// end whose release makes it live (a spare node's columns read the end's input before).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct ColumnBlock {
    col: usize,
    seed: usize,
    gate: Option<usize>,
}

impl LineNetwork {
    /// Whether ∂f/∂x's entry (`row`, `col`), node states by name (`Nodes[9]`, `EndA[1]`:
    /// six per node, position then velocity), holds the waves' gradient that the Jacobian
    /// leaves out: an acceleration against a position, in waves.
    pub(crate) fn leaves_out(&self, row: &str, col: &str) -> bool {
        let component = |name: &str| {
            let k = name.rsplit_once('[').and_then(|(_, k)| k.strip_suffix(']')).and_then(|k| k.parse::<usize>().ok());
            k.map(|k| k % NODE)
        };
        self.env.sea().is_some() && matches!((component(row), component(col)), (Some(r), Some(c)) if r >= 3 && c < 3)
    }

    /// A network of `n_free` free nodes and `n_ends` end points joined by `segments` (each
    /// with a `props` index), with extra point masses `(node, mass kg, weight N)`.
    /// Panics on a node of degree 0 or above [`MAX_DEGREE`] (the objects check first).
    pub fn new(
        n_free: usize,
        n_ends: usize,
        segments: &[Segment],
        props: &[LineProps],
        point_masses: &[(usize, f64, f64)],
        env: &Environment,
    ) -> Self {
        Self::with_releasable(n_free, n_ends, segments, props, point_masses, env, &[])
    }

    /// [`LineNetwork::new`] where the end points `releasable` (sorted) can part: each gets a
    /// spare free node after the others (free node `n_free + j` for the j-th), with the
    /// end's half of its segments. Until [`LineNetwork::release`] the spare is dormant (its
    /// rates are zero) and the segments end at the input; afterwards they end at the spare,
    /// which moves under the node law like any other node, and the end feels no force.
    pub fn with_releasable(
        n_free: usize,
        n_ends: usize,
        segments: &[Segment],
        props: &[LineProps],
        point_masses: &[(usize, f64, f64)],
        env: &Environment,
        releasable: &[usize],
    ) -> Self {
        let rho = env.water_density;
        let half = |p: &LineProps| -> Half {
            let h = 0.5 * p.l;
            let (k, c) = if env.depth.is_some() { (env.seabed_stiffness, env.seabed_damping) } else { (0.0, 0.0) };
            Half {
                ea_l: p.ea / p.l,
                ba_l: p.ba / p.l,
                l: p.l,
                weight: (p.mass_per_length - rho * p.volume_per_length) * env.gravity * h,
                buoyancy: rho * p.volume_per_length * env.gravity * h,
                displaced: rho * p.volume_per_length * h,
                radius: 0.5 * p.diameter,
                drag_n: 0.5 * rho * p.cdn * p.diameter * h,
                drag_t: 0.5 * rho * p.cdt * PI * p.diameter * h,
                mass: p.mass_per_length * h,
                added_n: rho * p.volume_per_length * h * p.can,
                added_t: rho * p.volume_per_length * h * p.cat,
                seabed_k: k * p.diameter * h,
                seabed_c: c * p.diameter * h,
                friction: p.friction,
                friction_damping: p.friction_damping,
            }
        };
        let mut spare = vec![None; n_ends];
        let mut spare_of = vec![None; n_free + releasable.len()];
        for (j, &k) in releasable.iter().enumerate() {
            spare[k] = Some(n_free + j);
            spare_of[n_free + j] = Some(k);
        }
        let mut nodes: Vec<FreeNode> = (0..n_free + releasable.len())
            .map(|_| FreeNode {
                others: Vec::new(),
                halves: Vec::new(),
                point_mass: 0.0,
                point_weight: 0.0,
                interior: false,
            })
            .collect();
        let mut end_segments = vec![Vec::new(); n_ends];
        let mut props_of: Vec<Vec<usize>> = vec![Vec::new(); nodes.len()];
        for s in segments {
            let h = half(&props[s.props]);
            for (this, other) in [(s.a, s.b), (s.b, s.a)] {
                let free = match this {
                    NodeRef::Free(i) => Some(i),
                    NodeRef::End(k) => {
                        end_segments[k].push((other, h));
                        spare[k]
                    }
                };
                if let Some(i) = free {
                    nodes[i].others.push(other);
                    nodes[i].halves.push(h);
                    props_of[i].push(s.props);
                }
            }
        }
        for &(i, m, w) in point_masses {
            nodes[i].point_mass += m;
            nodes[i].point_weight += w;
        }
        for (node, p) in nodes.iter_mut().zip(&props_of) {
            assert!((1..=MAX_DEGREE).contains(&node.others.len()), "node degree {}", node.others.len());
            node.interior = node.others.len() == 2 && p[0] == p[1] && node.point_mass == 0.0;
        }
        let mut end_users = vec![Vec::new(); n_ends];
        for (i, node) in nodes.iter().enumerate() {
            for (slot, other) in node.others.iter().enumerate() {
                if let NodeRef::End(k) = other {
                    end_users[*k].push((i, slot + 1));
                }
            }
        }
        for users in &mut end_users {
            users.sort_unstable();
        }
        let end_columns = (0..n_ends).map(|k| end_force_columns(&end_segments[k], &spare)).collect();
        let mut net = LineNetwork {
            nodes,
            end_users,
            end_columns,
            end_segments,
            env: env.clone(),
            pattern: CsrPattern::empty(0, 0),
            row_blocks: Vec::new(),
            released: vec![false; n_ends],
            spare,
            spare_of,
        };
        net.build_pattern();
        net
    }

    /// The number of end points.
    pub fn n_ends(&self) -> usize {
        self.end_segments.len()
    }

    /// Part end point `end` (one made releasable): its segments end at its spare node from
    /// now on, which starts at the end's (position, velocity) `at`, written into the
    /// spare's states in `x`. False when the end cannot part or has parted already.
    pub fn release(&mut self, end: usize, at: (V3<f64>, V3<f64>), x: &mut [f64]) -> bool {
        let Some(m) = self.spare.get(end).copied().flatten() else { return false };
        if self.released[end] {
            return false;
        }
        self.released[end] = true;
        x[NODE * m..NODE * m + 3].copy_from_slice(&at.0);
        x[NODE * m + 3..NODE * m + 6].copy_from_slice(&at.1);
        true
    }

    /// Which ends have parted (a checkpoint's part of the object).
    pub fn released(&self) -> &[bool] {
        &self.released
    }

    /// Take the parted ends of a checkpoint (the spares' states come with the state).
    pub fn load_released(&mut self, saved: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        crate::checkpoint::Persist::load(&mut self.released, saved)
    }

    /// Whether free node `i` is a spare whose end has not parted (its rates are zero).
    #[inline]
    fn dormant(&self, i: usize) -> bool {
        self.spare_of[i].is_some_and(|k| !self.released[k])
    }

    /// Whether a column block is live: always, or once its end has parted.
    #[inline]
    fn live(&self, gate: Option<usize>) -> bool {
        gate.is_none_or(|k| self.released[k])
    }

    /// The free node whose states a local `r` reads, and the end that gates it: a free
    /// node always, an end's spare once it parts, an end that cannot part never.
    fn column_node(&self, r: NodeRef) -> Option<(usize, Option<usize>)> {
        match r {
            NodeRef::Free(j) => Some((j, None)),
            NodeRef::End(k) => self.spare[k].map(|m| (m, Some(k))),
        }
    }

    pub fn pattern(&self) -> &CsrPattern {
        &self.pattern
    }

    /// Whether node `i`'s acceleration depends on its own velocity, and on neighbour slot
    /// `slot`'s (1-based) velocity.
    fn velocity_dependence(&self, i: usize, slot: usize) -> bool {
        let node = &self.nodes[i];
        if slot == 0 {
            let hydro = node.halves.iter().any(|h| h.drag_n != 0.0 || h.drag_t != 0.0 || h.ba_l != 0.0);
            hydro || self.env.depth.is_some()
        } else {
            node.halves[slot - 1].ba_l != 0.0
        }
    }

    fn build_pattern(&mut self) {
        let n = NODE * self.nodes.len();
        let mut entries = Vec::new();
        let mut row_blocks = Vec::with_capacity(self.nodes.len());
        for i in 0..self.nodes.len() {
            let row = NODE * i;
            entries.extend((0..3).map(|a| (row + a, row + 3 + a)));
            let mut blocks = Vec::new();
            let locals = std::iter::once(NodeRef::Free(i)).chain(self.nodes[i].others.iter().copied());
            for (slot, r) in locals.enumerate() {
                let Some((j, gate)) = self.column_node(r) else { continue };
                blocks.push(ColumnBlock { col: NODE * j, seed: NODE * slot, gate });
                if self.velocity_dependence(i, slot) {
                    blocks.push(ColumnBlock { col: NODE * j + 3, seed: NODE * slot + 3, gate });
                }
            }
            blocks.sort_unstable();
            blocks.dedup_by_key(|b| b.col);
            for b in &blocks {
                let col = b.col;
                entries.extend((0..3).flat_map(|a| (0..3).map(move |b| (row + 3 + a, col + b))));
            }
            row_blocks.push(blocks);
        }
        self.pattern = CsrPattern::from_entries(n, n, entries);
        self.row_blocks = row_blocks;
    }

    /// The state (r, v) of node `r`: a free node from `x`, an end from the inputs, a parted
    /// end from its spare node in `x`.
    #[inline]
    fn state(&self, r: NodeRef, x: &[f64], ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>)) -> (V3<f64>, V3<f64>) {
        let free = |i: usize| {
            let k = NODE * i;
            ([x[k], x[k + 1], x[k + 2]], [x[k + 3], x[k + 4], x[k + 5]])
        };
        match r {
            NodeRef::Free(i) => free(i),
            NodeRef::End(k) => match self.spare[k] {
                Some(m) if self.released[k] => free(m),
                _ => ends(k),
            },
        }
    }

    /// The force on `a` of a segment a→b (tension and damping).
    #[inline]
    fn segment<S: Real>(h: &Half, ra: V3<S>, va: V3<S>, rb: V3<S>, vb: V3<S>) -> V3<S> {
        let d = v3::sub(rb, ra);
        let len = v3::norm(d);
        if len.value() == 0.0 {
            return [S::cst(0.0); 3];
        }
        let e = v3::scale(d, S::cst(1.0) / len);
        let stretch_rate = v3::dot(e, v3::sub(vb, va));
        let tension = if len.value() > h.l { (len - h.l) * h.ea_l } else { S::cst(0.0) };
        // The damping acts on slack segments too, as in MoorDyn v2 (`Line::getStateDeriv`).
        v3::scale(e, tension + stretch_rate * h.ba_l)
    }

    /// Drag of a half-segment with tangent q at a node at depth `z` moving at `v`.
    #[inline]
    fn drag<S: Real>(&self, h: &Half, z: S, v: V3<S>, q: V3<S>, wave: &V3<f64>) -> V3<S> {
        if h.drag_n == 0.0 && h.drag_t == 0.0 {
            return [S::cst(0.0); 3];
        }
        let (u0, dudz) = self.env.current_at(z.value());
        // The current as a function of the node's depth (linear in z on its interval); the
        // waves' velocity at the node, held constant in the node's position.
        let dz = z - z.value();
        let current: V3<S> = std::array::from_fn(|a| dz * dudz[a] + u0[a] + wave[a]);
        let u = v3::sub(current, v);
        let ut = v3::scale(q, v3::dot(u, q));
        let un = v3::sub(u, ut);
        v3::add(v3::scale(un, v3::norm(un) * h.drag_n), v3::scale(ut, v3::norm(ut) * h.drag_t))
    }

    /// The seabed's force on a node at (r, v) over its halves' contact area: the normal
    /// spring–damper, then MoorDyn v2's friction on the node's whole normal force,
    /// min(μ c_f |v_h|, μ |N|) against the horizontal velocity (`Line::getStateDeriv`).
    #[inline]
    fn seabed<S: Real>(&self, halves: &[Half], r: V3<S>, v: V3<S>) -> V3<S> {
        let zero = [S::cst(0.0); 3];
        let Some(depth) = self.env.depth else { return zero };
        let pen = r[2] - depth;
        if pen.value() <= 0.0 {
            return zero;
        }
        let (k, c) = halves.iter().fold((0.0, 0.0), |(k, c), h| (k + h.seabed_k, c + h.seabed_c));
        let normal = pen * k + v[2] * c;
        let mut f = [S::cst(0.0), S::cst(0.0), -normal];
        let (mu, cf) = (halves[0].friction, halves[0].friction_damping);
        if mu > 0.0 {
            let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            let limit = normal.abs() * mu;
            if speed.value() * mu * cf <= limit.value() {
                f[0] = v[0] * (-mu * cf);
                f[1] = v[1] * (-mu * cf);
            } else {
                let s = limit / speed;
                f[0] = -v[0] * s;
                f[1] = -v[1] * s;
            }
        }
        f
    }

    /// The acceleration of free node `i` at time `t` (None: calm water, whatever the
    /// waves) from its local states: slot 0 itself, slot k its k-th neighbour.
    pub fn accel<S: Real>(&self, i: usize, t: Option<f64>, local: &[(V3<S>, V3<S>)]) -> V3<S> {
        let node = &self.nodes[i];
        let (r, v) = local[0];
        let mut f = [S::cst(0.0), S::cst(0.0), S::cst(node.point_weight)];
        for (k, h) in node.halves.iter().enumerate() {
            let (rk, vk) = local[k + 1];
            f = v3::add(f, Self::segment(h, r, v, rk, vk));
            f[2] += S::cst(h.weight);
        }
        f = v3::add(f, self.seabed(&node.halves, r, v));
        // The waves at the node (their gradient in the node's position is left out of the
        // Jacobian), and how much of each half is under the surface there (calm: z = 0).
        let sea = t.and_then(|t| self.env.sea().map(|s| s.kinematics([r[0].value(), r[1].value(), r[2].value()], t)));
        let (wave, wave_acc, eta) = match sea {
            Some(k) => (k.velocity, k.acceleration, k.elevation),
            None => ([0.0; 3], [0.0; 3], 0.0),
        };
        let mut wet = [S::cst(1.0); MAX_DEGREE];
        for (k, h) in node.halves.iter().enumerate() {
            wet[k] = submerged_fraction(r[2] + eta, local[k + 1].0[2] + eta, h.radius);
            if wet[k].value() < 1.0 {
                // The buoyancy lost above the surface (z down: the weight grows).
                f[2] += (S::cst(1.0) - wet[k]) * h.buoyancy;
            }
        }
        // Drag and fluid inertia of half k, in proportion to its wet part.
        let fluid = |k: usize, h: &Half, q: V3<S>| {
            let mut g = self.drag(h, r[2], v, q, &wave);
            if sea.is_some() {
                g = v3::add(g, Self::fluid_inertia(h, q, &wave_acc));
            }
            if wet[k].value() < 1.0 {
                g = v3::scale(g, wet[k]);
            }
            g
        };
        if node.interior {
            let (h0, h1) = (&node.halves[0], &node.halves[1]);
            let t = v3::sub(local[2].0, local[1].0);
            let q = unit(t);
            f = v3::add(f, fluid(0, h0, q));
            f = v3::add(f, fluid(1, h1, q));
            // M = a I + b q qᵀ (the added mass of the wet parts); M⁻¹ f = (f − b/(a + b) q (q·f))/a.
            let (w0, w1) = (wet[0], wet[1]);
            let a = S::cst(h0.mass + h1.mass) + w0 * h0.added_n + w1 * h1.added_n;
            let b = w0 * h0.added_t + w1 * h1.added_t - w0 * h0.added_n - w1 * h1.added_n;
            let corr = v3::scale(q, v3::dot(q, f) * (b / (a + b)));
            return v3::scale(v3::sub(f, corr), S::cst(1.0) / a);
        }
        // A junction: each half with its own segment's direction.
        let mut m = [[S::cst(0.0); 3]; 3];
        for (a, row) in m.iter_mut().enumerate() {
            row[a] = S::cst(node.point_mass);
        }
        for (k, h) in node.halves.iter().enumerate() {
            let q = unit(v3::sub(local[k + 1].0, r));
            f = v3::add(f, fluid(k, h, q));
            for a in 0..3 {
                for b in 0..3 {
                    let qq = q[a] * q[b];
                    let eye = if a == b { S::cst(h.mass) + wet[k] * h.added_n } else { S::cst(0.0) };
                    m[a][b] += qq * (wet[k] * (h.added_t - h.added_n)) + eye;
                }
            }
        }
        solve3(&m, f)
    }

    /// The fluid inertia force on a half-segment of tangent q in a fluid accelerating at
    /// `acc`: ρ V [(1 + Can) a_n + (1 + Cat) a_t], MoorDyn v2's (`Line::getStateDeriv`).
    #[inline]
    fn fluid_inertia<S: Real>(h: &Half, q: V3<S>, acc: &V3<f64>) -> V3<S> {
        let a: V3<S> = v3::cst(*acc);
        let at = v3::scale(q, v3::dot(a, q));
        let an = v3::sub(a, at);
        let (cn, ct) = (h.displaced + h.added_n, h.displaced + h.added_t);
        v3::add(v3::scale(an, S::cst(cn)), v3::scale(at, S::cst(ct)))
    }

    /// The locals of node `i` at (x, ends), as `f64`.
    fn locals(&self, i: usize, x: &[f64], ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>)) -> Locals<f64> {
        let mut l = [([0.0; 3], [0.0; 3]); MAX_DEGREE + 1];
        l[0] = self.state(NodeRef::Free(i), x, ends);
        for (k, &o) in self.nodes[i].others.iter().enumerate() {
            l[k + 1] = self.state(o, x, ends);
        }
        l
    }

    /// The right-hand side of every free node.
    pub fn rates(&self, t: f64, x: &[f64], ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>), dxdt: &mut [f64]) {
        for i in 0..self.nodes.len() {
            let k = NODE * i;
            if self.dormant(i) {
                dxdt[k..k + NODE].fill(0.0);
                continue;
            }
            let l = self.locals(i, x, ends);
            let acc = self.accel(i, Some(t), &l[..self.nodes[i].others.len() + 1]);
            dxdt[k..k + 3].copy_from_slice(&l[0].1);
            dxdt[k + 3..k + 6].copy_from_slice(&acc);
        }
    }

    /// The force on end `end` (none once it has parted).
    pub fn end_force(&self, end: usize, x: &[f64], ends: &dyn Fn(usize) -> (V3<f64>, V3<f64>), y: &mut [f64]) {
        let (r, v) = ends(end);
        let mut f = [0.0; 3];
        if self.released[end] {
            y.copy_from_slice(&f);
            return;
        }
        for (other, h) in &self.end_segments[end] {
            let (ro, vo) = self.state(*other, x, ends);
            f = v3::add(f, Self::segment(h, r, v, ro, vo));
        }
        y.copy_from_slice(&f);
    }
}

/// The free-node columns the force on an end reads, sorted: its free neighbours', and the
/// spares of neighbouring ends that can part (`spare`, per end).
fn end_force_columns(segments: &[(NodeRef, Half)], spare: &[Option<usize>]) -> Vec<ColumnBlock> {
    let mut cols = Vec::new();
    for (s, (other, h)) in segments.iter().enumerate() {
        let (j, gate) = match *other {
            NodeRef::Free(j) => (j, None),
            NodeRef::End(k) => match spare[k] {
                Some(m) => (m, Some(k)),
                None => continue,
            },
        };
        cols.push(ColumnBlock { col: NODE * j, seed: NODE * (s + 1), gate });
        if h.ba_l != 0.0 {
            cols.push(ColumnBlock { col: NODE * j + 3, seed: NODE * (s + 1) + 3, gate });
        }
    }
    cols.sort_unstable();
    cols
}

/// A node's own state and its neighbours', slot by slot.
pub(crate) type Locals<S> = [(V3<S>, V3<S>); MAX_DEGREE + 1];

#[inline]
/// The part of a straight segment of radius `radius` under the surface, its ends' axes
/// `da` and `db` below it (negative: above): the mean along the segment of its cross
/// section's wet part, taken as (depth + radius)/(2 radius) clamped to [0, 1]. Continuous
/// in both depths, a floating line included (MoorDyn v2's `Line::calcSubSeg` pads the
/// crossing segment by the radius but jumps from 1 to 0 for one lying at the surface):
/// 1 with both ends a radius deep or more, 0 a radius above, and for a segment crossing the
/// surface steeply the wet end's depth over the depth difference, as MoorDyn's.
fn submerged_fraction<S: Real>(da: S, db: S, radius: f64) -> S {
    let (a, b) = (da.value(), db.value());
    if a >= radius && b >= radius {
        return S::cst(1.0);
    }
    if a <= -radius && b <= -radius {
        return S::cst(0.0);
    }
    // u(s) = α + β s, s ∈ [0, 1], the wet part (d + r)/(2r) along the segment; its clamp's
    // antiderivative H: 0, u²/2, u − ½.
    let w = 0.5 / radius;
    let alpha = (da + radius) * w;
    let beta = (db - da) * w;
    let clamp = |u: S| {
        if u.value() <= 0.0 {
            S::cst(0.0)
        } else if u.value() >= 1.0 {
            S::cst(1.0)
        } else {
            u
        }
    };
    if beta.value().abs() < 1e-7 {
        // A segment level with the surface: the mean is the middle's (to O(β²)).
        return clamp(alpha + beta * 0.5);
    }
    let antiderivative = |u: S| {
        if u.value() <= 0.0 {
            S::cst(0.0)
        } else if u.value() >= 1.0 {
            u - 0.5
        } else {
            u * u * 0.5
        }
    };
    (antiderivative(alpha + beta) - antiderivative(alpha)) / beta
}

fn unit<S: Real>(t: V3<S>) -> V3<S> {
    let n = v3::norm(t);
    if n.value() > 0.0 {
        v3::scale(t, S::cst(1.0) / n)
    } else {
        [S::cst(0.0); 3]
    }
}

/// `m⁻¹ f` for a symmetric positive definite 3×3 `m`, by Cramer's rule.
fn solve3<S: Real>(m: &[[S; 3]; 3], f: V3<S>) -> V3<S> {
    let det3 = |c: [V3<S>; 3]| -> S { v3::dot(c[0], v3::cross(c[1], c[2])) };
    let cols = [[m[0][0], m[1][0], m[2][0]], [m[0][1], m[1][1], m[2][1]], [m[0][2], m[1][2], m[2][2]]];
    let det = det3(cols);
    std::array::from_fn(|k| {
        let mut c = cols;
        c[k] = f;
        det3(c) / det
    })
}

/// The end states of a network whose `n` ends are input ports: `Position` of end k is
/// input k, its `Velocity` input n + k (`Cable`, `CableNetwork`, `NetCage`).
pub(crate) fn port_ends<'a>(e: &'a Eval<'a>, n: usize) -> impl Fn(usize) -> (V3<f64>, V3<f64>) + 'a {
    move |k| {
        let (p, v) = (e.u.port(k), e.u.port(n + k));
        ([p[0], p[1], p[2]], [v[0], v[1], v[2]])
    }
}

/// The [`crate::objects::SimObject`] methods of an object that is its `self.network` with the
/// ends on input ports as [`port_ends`] lays them out and the outputs `Force<End>`, the
/// forces on the ends (which feed through from the inputs).
macro_rules! ported_network_methods {
    ($kind:ident) => {
        fn jacobian_leaves_out(&self, row: &str, col: &str) -> bool {
            self.network.leaves_out(row, col)
        }

        fn shape(&self) -> Option<$crate::geometry::ObjectShape> {
            use $crate::geometry::{Local, MeshKind};
            // End k is input port k (the ends' positions come first).
            let end = |k: usize, component: usize| Local::Input { port: k, component };
            Some(self.network.mesh(MeshKind::$kind, &end))
        }

        fn lightly_damped_modes(&self) -> bool {
            true
        }

        fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
            let n = self.network.n_ends();
            self.network.rates(e.t, e.x, &port_ends(e, n), dxdt);
        }
        fn output(&self, port: usize, e: &Eval<'_>, y: &mut [f64]) {
            let n = self.network.n_ends();
            self.network.end_force(port, e.x, &port_ends(e, n), y);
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
            let n = self.network.n_ends();
            self.network.jac_x(e.t, e.x, &port_ends(e, n), values);
        }
        fn jac_u_pattern(&self, input: usize) -> Option<CsrPattern> {
            let n = self.network.n_ends();
            Some(self.network.jac_end_pattern(input % n, input >= n))
        }
        fn jac_u(&self, input: usize, e: &Eval<'_>, values: &mut [f64]) {
            let n = self.network.n_ends();
            self.network.jac_end(input % n, input >= n, e.t, e.x, &port_ends(e, n), values);
        }
        fn out_jac_x_pattern(&self, output: usize) -> Option<CsrPattern> {
            Some(self.network.end_force_x_pattern(output))
        }
        fn out_jac_x(&self, output: usize, e: &Eval<'_>, values: &mut [f64]) {
            let n = self.network.n_ends();
            self.network.end_force_jac_x(output, e.x, &port_ends(e, n), values);
        }
        fn out_jac_u_pattern(&self, output: usize, input: usize) -> Option<CsrPattern> {
            let n = self.network.n_ends();
            Some(self.network.end_force_u_pattern(output, input % n, input >= n))
        }
        fn out_jac_u(&self, output: usize, input: usize, e: &Eval<'_>, values: &mut [f64]) {
            let n = self.network.n_ends();
            if output == input % n {
                self.network.end_force_jac_u(output, input >= n, e.x, &port_ends(e, n), values);
            }
        }
    };
}
pub(crate) use ported_network_methods;
