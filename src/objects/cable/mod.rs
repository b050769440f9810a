//! `Cable`: a hydrodynamic lumped-mass line as MoorDyn models it (Hall & Goupee 2015,
//! "Validation of a lumped-mass mooring line model with DeepCwind semisubmersible model test
//! data", Ocean Engineering 104; the formulas of MoorDyn v2's `Line.cpp`).
//!
//! ```text
//!   open (default):  A ── 1 ── 2 ── … ── N−1 ── B     N segments, N−1 free nodes;
//!                    the ends A, B are the inputs PositionA/B, VelocityA/B
//!   Closed="true":   0 ── 1 ── … ── N−1 ── 0          N segments, N nodes, no ports
//!   state group Nodes, node-major [x, y, z, vx, vy, vz]: ∂f/∂x is block-tridiagonal with
//!   6×6 blocks (plus the two corner blocks of the ring)
//! ```
//!
//! Segment j joins nodes j and j+1, unstretched length l = Length/N, stretched length ℓ,
//! unit vector e = (r_{j+1} − r_j)/ℓ and stretch rate ℓ̇ = e·(v_{j+1} − v_j):
//!
//! ```text
//!   tension     T_j = EA (ℓ − l)/l e   when ℓ > l, else 0  (a slack segment carries nothing)
//!   damping     D_j = BA ℓ̇/l e         (BA in N·s; DampingRatio ζ: BA = ζ l √(EA w));
//!               it acts on slack segments too, as in MoorDyn v2
//!   node i      F_i = T_i + D_i − T_{i−1} − D_{i−1} + W_i + Dn_i + Dt_i + B_i
//!   weight      W_i = (w − ρ A) g l e_z                          (A = π d²/4)
//!   drag        u = U(z_i) − v_i relative to the current, q_i = unit(r_{i+1} − r_{i−1}),
//!               u_t = (u·q) q, u_n = u − u_t:
//!               Dn = ½ ρ Cdn d l |u_n| u_n,   Dt = ½ ρ Cdt π d l |u_t| u_t
//!   seabed      penetration δ = z_i − Depth > 0: B_z = −(k_b δ + c_b v_z) d l, and friction
//!               against the horizontal velocity v_h: min(μ c_f |v_h|, μ |B_z|), MoorDyn v2's
//!               smoothed Coulomb law (c_f = `FrictionDamping`, its `FricDamp`, 200 N·s/m)
//!   mass        M_i = w l I + ρ A l [Can (I − q qᵀ) + Cat q qᵀ],   dv_i/dt = M_i⁻¹ F_i
//! ```
//!
//! M_i⁻¹ is applied in closed form (Sherman–Morrison: M = a I + b q qᵀ). `ForceA`/`ForceB`
//! are the forces the line exerts on its end points, the end segments' tension and damping
//! (the half-segment of weight, drag and mass at each end belongs to the body or anchor
//! there); they feed through from the end inputs. The seabed constants, the current, ρ and g
//! are the model `Environment`'s.
//!
//! Initial shape (no `<InitialCondition>`): an open line takes the elastic catenary between
//! `InitialA` and `InitialB` (`objects/catenary.rs`), with the grounded part on the seabed
//! when the lower end is on it, so a run starts near equilibrium; a straight line when no
//! catenary exists (a buoyant line, ends one above the other). A ring starts as a horizontal
//! circle around `Center` of `Radius` (default: the unstretched ring).
//!
//! Line failure: with `BreakingLoad` (N) an end parts when |ForceA| or |ForceB| first exceeds
//! it (an event the simulation adds, located by root finding); `release C.A` in an event does
//! the same. Each end that can part has a state group, `EndA` or `EndB` (6 states), dormant
//! until it parts; from then on the end's segment ends at that node, which moves under the
//! node law with the end's half segment, and the end's force is zero
//! (`LineNetwork::with_releasable`).
//!
//! The node law is one function over [`Real`](super::ad::Real): the right-hand side evaluates it on `f64`, the
//! Jacobian on dual numbers seeded with the node's and its neighbours' 18 states.

use std::f64::consts::PI;

use super::ad::v3::{self, V3};
use super::ad::Dual;
use super::catenary::Catenary;
use super::environment::Environment;
use super::line_network::{
    port_ends, ported_network_methods, LineNetwork, LineProps, Locals, NodeRef, Segment, MAX_DEGREE, NODE,
};
use super::params::ParamReader;
use super::{Analytical, BreakingLoad, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

/// Input ports of an open cable: PositionA, PositionB, VelocityA, VelocityB (end 0 is A),
/// the layout of `line_network::port_ends`.
use super::line_network::FRICTION_DAMPING;
/// The most segments one cable may have.
pub use super::line_network::MAX_NODES as MAX_SEGMENTS;

/// How internal damping is given.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Damping {
    /// `BA`, N·s.
    Absolute(f64),
    /// `DampingRatio` ζ.
    Ratio(f64),
}

/// The parameters as given.
#[derive(Clone, Debug, PartialEq)]
struct CableParams {
    segments: usize,
    closed: bool,
    length: f64,
    diameter: f64,
    mass_per_length: f64,
    ea: f64,
    damping: Damping,
    cdn: f64,
    cdt: f64,
    can: f64,
    cat: f64,
    friction: f64,
    friction_damping: f64,
    /// `InitialA`, `InitialB` as given: they override the connections.
    initial_a: Option<[f64; 3]>,
    initial_b: Option<[f64; 3]>,
    /// The ends where the connections put them at TStart ([`SimObject::initial_inputs`]).
    connected_ends: Option<[[f64; 3]; 2]>,
    center: [f64; 3],
    radius: Option<f64>,
    env: Environment,
    /// `BreakingLoad`, N: either end parts when the force on it first exceeds it.
    breaking_load: Option<f64>,
    /// The ends that can part (0 = A, 1 = B), sorted: each has a state group.
    releasable: Vec<usize>,
}

/// The ends' names, in end order.
const END_NAMES: [&str; 2] = ["A", "B"];

/// A hydrodynamic lumped-mass line (see the module documentation).
///
/// ```
/// use fhsim::objects::{cable::Cable, SimObject};
/// let c = Cable::new("Line", 20).length(100.0).diameter(0.1).mass_per_length(150.0).ea(5e8);
/// assert_eq!(c.n_states(), 6 * 19);
/// ```
#[derive(Clone, Debug)]
pub struct Cable {
    sig: Signature,
    p: CableParams,
    props: LineProps,
    network: LineNetwork,
    n_nodes: usize,
}

impl Cable {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "Cable";

    /// An open line of `segments` segments, 1 m long, 0.1 m in diameter, 1 kg/m, EA = 1 N,
    /// without damping or hydrodynamic coefficients, in the default [`Environment`].
    pub fn new(name: impl Into<String>, segments: usize) -> Self {
        let p = CableParams {
            segments,
            closed: false,
            length: 1.0,
            diameter: 0.1,
            mass_per_length: 1.0,
            ea: 1.0,
            damping: Damping::Absolute(0.0),
            cdn: 0.0,
            cdt: 0.0,
            can: 0.0,
            cat: 0.0,
            friction: 0.0,
            friction_damping: FRICTION_DAMPING,
            initial_a: None,
            initial_b: None,
            connected_ends: None,
            center: [0.0; 3],
            radius: None,
            env: Environment::default(),
            breaking_load: None,
            releasable: Vec::new(),
        };
        let sig = Signature { name: name.into(), ..Signature::default() };
        let env = Environment::default();
        let props = LineProps::line(1.0, 0.1, 1.0, 1.0, 0.0);
        let network = LineNetwork::new(0, 0, &[], &[props], &[], &env);
        Cable { sig, p, props, network, n_nodes: 0 }.rebuild()
    }

    /// `Closed`: a ring (≥ 3 segments, no ports).
    pub fn closed(mut self, closed: bool) -> Self {
        self.p.closed = closed;
        self.rebuild()
    }
    /// `Length`: unstretched, m.
    pub fn length(mut self, l: f64) -> Self {
        self.p.length = l;
        self.rebuild()
    }
    /// `Diameter` (volume-equivalent), m.
    pub fn diameter(mut self, d: f64) -> Self {
        self.p.diameter = d;
        self.rebuild()
    }
    /// `MassPerLength`, kg/m (in air).
    pub fn mass_per_length(mut self, w: f64) -> Self {
        self.p.mass_per_length = w;
        self.rebuild()
    }
    /// `EA`, N.
    pub fn ea(mut self, ea: f64) -> Self {
        self.p.ea = ea;
        self.rebuild()
    }
    /// `BA`: internal damping, N·s.
    pub fn ba(mut self, ba: f64) -> Self {
        self.p.damping = Damping::Absolute(ba);
        self.rebuild()
    }
    /// `DampingRatio` ζ: BA = ζ l √(EA w), MoorDyn's negative BA.
    pub fn damping_ratio(mut self, zeta: f64) -> Self {
        self.p.damping = Damping::Ratio(zeta);
        self.rebuild()
    }
    /// `Cdn`, `Cdt`: normal and tangential drag coefficients.
    pub fn drag(mut self, cdn: f64, cdt: f64) -> Self {
        (self.p.cdn, self.p.cdt) = (cdn, cdt);
        self.rebuild()
    }
    /// `Can`, `Cat`: normal and tangential added-mass coefficients.
    pub fn added_mass(mut self, can: f64, cat: f64) -> Self {
        (self.p.can, self.p.cat) = (can, cat);
        self.rebuild()
    }
    /// `FrictionCoefficient` μ on the seabed and `FrictionDamping` c_f (N·s/m).
    pub fn friction(mut self, mu: f64, damping: f64) -> Self {
        (self.p.friction, self.p.friction_damping) = (mu, damping);
        self.rebuild()
    }
    /// The water, gravity, seabed and current of `env`.
    pub fn environment(mut self, env: &Environment) -> Self {
        self.p.env = env.clone();
        self.rebuild()
    }
    /// `InitialA` and `InitialB`: the ends the initial catenary hangs between, in place of
    /// where the connections put them at TStart.
    pub fn initial_ends(mut self, a: [f64; 3], b: [f64; 3]) -> Self {
        (self.p.initial_a, self.p.initial_b) = (Some(a), Some(b));
        self
    }

    /// The ends the initial shape hangs between: `InitialA`/`InitialB` where given, else
    /// where the connections put them at TStart; before the model has given them (a cable
    /// alone), A at the origin and B one length along x from A.
    pub fn initial_points(&self) -> ([f64; 3], [f64; 3]) {
        let c = self.p.connected_ends;
        let a = self.p.initial_a.or(c.map(|c| c[0])).unwrap_or([0.0; 3]);
        let b = self.p.initial_b.or(c.map(|c| c[1])).unwrap_or([a[0] + self.p.length, a[1], a[2]]);
        (a, b)
    }
    /// `Center` and `Radius` of the initial circle (closed cable).
    pub fn initial_circle(mut self, center: [f64; 3], radius: f64) -> Self {
        (self.p.center, self.p.radius) = (center, Some(radius));
        self
    }

    /// `BreakingLoad`, N: an end parts when the force on it first exceeds `load` (an event
    /// the simulation adds, located by root finding); both ends can then part.
    pub fn breaking_load(mut self, load: f64) -> Self {
        self.p.breaking_load = Some(load);
        self.p.releasable = vec![0, 1];
        self.rebuild()
    }

    /// End `end` (0 = A, 1 = B) can part, by an event's `release` or a breaking load.
    fn releasable(mut self, end: usize) -> Self {
        if !self.p.releasable.contains(&end) {
            self.p.releasable.push(end);
            self.p.releasable.sort_unstable();
        }
        self.rebuild()
    }

    /// The node law and the signature from the parameters.
    fn rebuild(mut self) -> Self {
        let p = &self.p;
        let min = if p.closed { 3 } else { 2 };
        // Built at a valid size even when `check` will reject the count (never a panic first).
        let n = if p.segments > MAX_SEGMENTS { min } else { p.segments.max(min) };
        self.n_nodes = if p.closed { n } else { n - 1 };
        let l = p.length / n as f64;
        let ba = match p.damping {
            Damping::Absolute(ba) => ba,
            // MoorDyn v2 `Line::setup`: a negative BA is a damping ratio, BA = −BA·l·√(EA·w).
            Damping::Ratio(zeta) => zeta * l * (p.ea * p.mass_per_length).sqrt(),
        };
        let props = LineProps {
            cdn: p.cdn,
            cdt: p.cdt,
            can: p.can,
            cat: p.cat,
            friction: p.friction,
            friction_damping: p.friction_damping,
            ..LineProps::line(l, p.diameter, p.mass_per_length, p.ea, ba)
        };
        let m = self.n_nodes;
        let segments: Vec<Segment> = if p.closed {
            (0..m).map(|i| Segment { a: NodeRef::Free(i), b: NodeRef::Free((i + 1) % m), props: 0 }).collect()
        } else {
            let node = |k: usize| match k {
                0 => NodeRef::End(0),
                k if k == m + 1 => NodeRef::End(1),
                k => NodeRef::Free(k - 1),
            };
            (0..=m).map(|k| Segment { a: node(k), b: node(k + 1), props: 0 }).collect()
        };
        let n_ends = if p.closed { 0 } else { 2 };
        let releasable: &[usize] = if p.closed { &[] } else { &p.releasable };
        self.network = LineNetwork::with_releasable(m, n_ends, &segments, &[props], &[], &p.env, releasable);
        self.props = props;
        self.sig.states = vec![PortSpec::new("Nodes", NODE * self.n_nodes)];
        // A parted end's node: dormant until it parts (`LineNetwork::with_releasable`).
        self.sig.states.extend(releasable.iter().map(|&k| PortSpec::new(format!("End{}", END_NAMES[k]), NODE)));
        (self.sig.inputs, self.sig.outputs) = if p.closed {
            (Vec::new(), Vec::new())
        } else {
            (
                ["PositionA", "PositionB", "VelocityA", "VelocityB"].iter().map(|&s| PortSpec::new(s, 3)).collect(),
                vec![PortSpec::new("ForceA", 3), PortSpec::new("ForceB", 3)],
            )
        };
        self
    }

    /// From a `<Lib SimObject="Cable">` element.
    pub fn from_config(cfg: &ObjectConfig, env: &Environment) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let closed = r.bool_or("Closed", false);
        let mut c = Cable::new(&cfg.name, r.usize_required("Segments", 1))
            .environment(env)
            .closed(closed)
            .length(r.f64_required("Length"))
            .diameter(r.f64_required("Diameter"))
            .mass_per_length(r.f64_required("MassPerLength"))
            .ea(r.f64_required("EA"));
        c = match (r.f64_opt("BA"), r.f64_opt("DampingRatio")) {
            (Some(_), Some(_)) => {
                r.error(cfg.span, "give either 'BA' or 'DampingRatio', not both");
                c
            }
            (Some(ba), None) => c.ba(ba),
            (None, Some(z)) => c.damping_ratio(z),
            (None, None) => c,
        };
        c = c
            .drag(r.f64_or("Cdn", 0.0), r.f64_or("Cdt", 0.0))
            .added_mass(r.f64_or("Can", 0.0), r.f64_or("Cat", 0.0))
            .friction(r.f64_or("FrictionCoefficient", 0.0), r.f64_or("FrictionDamping", FRICTION_DAMPING));
        if let Some(load) = r.f64_opt("BreakingLoad") {
            c = c.breaking_load(load);
        }
        if closed {
            c.p.center = to3(&r.vec_or("Center", &[0.0; 3]));
            c.p.radius = r.f64_opt("Radius");
        } else {
            let mut point = |name| {
                let v = r.vec_or(name, &[f64::NAN; 3]);
                (!v[0].is_nan()).then(|| to3(&v))
            };
            (c.p.initial_a, c.p.initial_b) = (point("InitialA"), point("InitialB"));
        }
        r.check(&c);
        r.finish(false)?;
        Ok(c)
    }

    /// The number of free nodes.
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }
    /// The number of segments.
    pub fn n_segments(&self) -> usize {
        if self.p.closed {
            self.n_nodes
        } else {
            self.n_nodes + 1
        }
    }
    /// Whether the cable is a ring.
    pub fn is_closed(&self) -> bool {
        self.p.closed
    }
    /// The unstretched length of one segment, m.
    pub fn segment_length(&self) -> f64 {
        self.props.l
    }
    /// The submerged weight per metre, N/m.
    pub fn submerged_weight(&self) -> f64 {
        let env = &self.p.env;
        (self.props.mass_per_length - env.water_density * self.props.volume_per_length) * env.gravity
    }

    /// The catenary the initial shape follows, if one exists: (catenary, horizontal unit
    /// vector from A towards B, which end is the anchor).
    pub fn initial_catenary(&self) -> Option<(Catenary, [f64; 2], bool)> {
        if self.p.initial_b.is_none() && self.p.connected_ends.is_none() {
            return None;
        }
        let (a, b) = self.initial_points();
        // The lower end (larger z in NED) is the anchor.
        let a_is_anchor = a[2] >= b[2];
        let (lo, hi) = if a_is_anchor { (a, b) } else { (b, a) };
        let dx = [hi[0] - lo[0], hi[1] - lo[1]];
        let span = dx[0].hypot(dx[1]);
        let on_seabed = self.p.env.depth.is_some_and(|d| (lo[2] - d).abs() <= 1e-6 * d.max(1.0));
        let w = self.submerged_weight();
        let c = Catenary::solve(span, lo[2] - hi[2], self.p.length, w, self.p.ea, on_seabed).ok()?;
        Some((c, [dx[0] / span, dx[1] / span], a_is_anchor))
    }
}

impl Cable {
    /// Newton's method on the static equilibrium of the lumped-mass line (every node at rest
    /// with zero acceleration) between fixed ends `a` and `b`, from the catenary in `x`: the
    /// discrete line's own equilibrium (the lumped masses, the seabed springs), as MoorDyn's
    /// initial-condition solver finds it, so that a run starts without a transient. The
    /// system is block-tridiagonal in 3×3 blocks, solved by block elimination. Near the
    /// touchdown point a chord of the catenary is shorter than its arc and a segment starts
    /// slack, which leaves the Jacobian singular, and contact and slackness switch on and off
    /// on the way; so each step is an implicit Euler step of the overdamped flow ẋ = a(x)
    /// (pseudo-transient continuation, MoorDyn's dynamic relaxation made implicit): the
    /// diagonal is shifted by μ I, μ = 1/Δτ following the residual. The best shape is kept.
    fn relax(&self, x: &mut [f64], a: [f64; 3], b: [f64; 3]) {
        use nalgebra::{Matrix3, Vector3};
        let n = self.n_nodes;
        let zero = [0.0; 3];
        let pos = |x: &[f64], i: isize| -> [f64; 3] {
            if i < 0 {
                a
            } else if i as usize >= n {
                b
            } else {
                to3(&x[NODE * i as usize..])
            }
        };
        let residual = |x: &[f64], i: usize| -> V3<Dual<9>> {
            let i = i as isize;
            let c = v3::cst::<Dual<9>>(zero);
            // The network's order of neighbours: A side first, then B side.
            let mut l: Locals<Dual<9>> = [(c, c); MAX_DEGREE + 1];
            l[0] = (Dual::vars(&pos(x, i), 3), c);
            l[1] = (Dual::vars(&pos(x, i - 1), 0), c);
            l[2] = (Dual::vars(&pos(x, i + 1), 6), c);
            self.network.accel(i as usize, None, &l[..3])
        };
        let norm = |x: &[f64]| {
            (0..n).map(|i| v3::norm(residual(x, i).map(|d| d.v))).fold(0.0, |m: f64, r| {
                if r.is_nan() {
                    f64::INFINITY
                } else {
                    m.max(r)
                }
            })
        };
        let block = |r: &V3<Dual<9>>, seed: usize| Matrix3::from_fn(|i, j| r[i].d[seed + j]);
        let mut current = norm(x);
        let tol = 1e-9 * self.p.env.gravity.abs().max(1.0);
        // The shift starts at 10⁻³ of the axial stiffness per node mass.
        let shift0 = 1e-3 * self.props.ea / self.props.l / (self.props.mass_per_length * self.props.l);
        let mut shift = shift0;
        let mut best = (current, x.to_vec());
        let mut rhs = vec![Vector3::zeros(); n];
        let mut upper = vec![Matrix3::zeros(); n];
        'newton: for _ in 0..200 {
            if current < tol {
                break;
            }
            // Forward elimination of J Δ = −r (block Thomas).
            for i in 0..n {
                let r = residual(x, i);
                let (l, mut d, u) = (block(&r, 0), block(&r, 3), block(&r, 6));
                let mut f = -Vector3::from(r.map(|v| v.v));
                if i > 0 {
                    d -= l * upper[i - 1];
                    f -= l * rhs[i - 1];
                }
                d -= Matrix3::identity() * shift;
                let Some(inv) = d.try_inverse() else { break 'newton };
                (upper[i], rhs[i]) = (inv * u, inv * f);
            }
            for i in (0..n.saturating_sub(1)).rev() {
                rhs[i] = rhs[i] - upper[i] * rhs[i + 1];
            }
            let start = x.to_vec();
            for i in 0..n {
                for k in 0..3 {
                    x[NODE * i + k] = start[NODE * i + k] + rhs[i][k];
                }
            }
            let next = norm(x);
            if next.is_finite() {
                // Switched evolution relaxation (Mulder & van Leer 1985): the pseudo time step
                // 1/μ grows as the residual falls, to Newton's method at convergence.
                shift = (shift * next / current).clamp(0.0, 1e6 * shift0);
                current = next;
                best = if next < best.0 { (next, x.to_vec()) } else { best };
            } else {
                x.copy_from_slice(&start);
                shift *= 100.0;
            }
        }
        x.copy_from_slice(&best.1);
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
        let min = if p.closed { 3 } else { 2 };
        if p.segments < min {
            let what = if p.closed { "a closed cable needs" } else { "a cable needs" };
            e.push(ParamError::new("Segments", format!("{what} 'Segments' ≥ {min}, got {}", p.segments)));
        }
        if p.segments > MAX_SEGMENTS {
            e.push(ParamError::new(
                "Segments",
                format!("parameter 'Segments' must be at most {MAX_SEGMENTS}, got {}", p.segments),
            ));
        }
        ParamError::positive(&mut e, "Length", p.length);
        ParamError::positive(&mut e, "Diameter", p.diameter);
        ParamError::positive(&mut e, "MassPerLength", p.mass_per_length);
        ParamError::positive(&mut e, "EA", p.ea);
        match p.damping {
            Damping::Absolute(ba) => ParamError::non_negative(&mut e, "BA", ba),
            Damping::Ratio(z) => ParamError::non_negative(&mut e, "DampingRatio", z),
        }
        for (name, v) in [
            ("Cdn", p.cdn),
            ("Cdt", p.cdt),
            ("Can", p.can),
            ("Cat", p.cat),
            ("FrictionCoefficient", p.friction),
            ("FrictionDamping", p.friction_damping),
        ] {
            ParamError::non_negative(&mut e, name, v);
        }
        if let (true, Some(radius)) = (p.closed, p.radius) {
            ParamError::positive(&mut e, "Radius", radius);
        }
        if let Some(load) = p.breaking_load {
            ParamError::positive(&mut e, "BreakingLoad", load);
            if p.closed {
                e.push(ParamError::new("BreakingLoad", "a closed cable has no ends to part"));
            }
        }
        e
    }

    fn initial_inputs(&mut self, e: &Eval<'_>) -> Option<Vec<String>> {
        if self.p.closed {
            return None;
        }
        let ends = port_ends(e, 2);
        let connected = [ends(0).0, ends(1).0];
        self.p.connected_ends = Some(connected);
        let given = [self.p.initial_a, self.p.initial_b];
        // A given point more than 1 % of the length from its connection: the run starts with
        // that end's segment far from its rest length (or slack), a transient the user may
        // not want.
        let remarks = (0..2)
            .filter_map(|k| {
                let g = given[k]?;
                let off = v3::norm(v3::sub(g, connected[k]));
                (off > 0.01 * self.p.length).then(|| {
                    let at = connected[k].map(|v| format!("{v}")).join(",");
                    format!(
                        "'{}': Initial{} lies {off:.4} m from where its connection puts end {} at TStart ({at}), more than 1 % of the line's length; the initial shape hangs from Initial{}",
                        self.name(), END_NAMES[k], END_NAMES[k], END_NAMES[k]
                    )
                })
            })
            .collect();
        Some(remarks)
    }

    fn releasable_ends(&self) -> Vec<String> {
        self.p.releasable.iter().map(|&k| END_NAMES[k].to_string()).collect()
    }

    fn allow_release(&mut self, end: &str) -> Result<(), String> {
        match END_NAMES.iter().position(|&n| n == end) {
            Some(_) if self.p.closed => Err(format!("'{}' is a closed cable: it has no ends to part", self.name())),
            Some(k) => {
                *self = self.clone().releasable(k);
                Ok(())
            }
            None => Err(format!("a Cable's ends are A and B, not '{end}'")),
        }
    }

    fn breaking_loads(&self) -> Vec<BreakingLoad> {
        let Some(load) = self.p.breaking_load.filter(|_| !self.p.closed) else { return Vec::new() };
        (0..2).map(|k| BreakingLoad { end: END_NAMES[k].into(), port: k, load }).collect()
    }

    fn save_run_state(&self) -> crate::checkpoint::Value {
        use crate::checkpoint::{Persist, Value};
        Value::Record(vec![("released".into(), self.network.released().to_vec().save())])
    }

    fn load_run_state(&mut self, saved: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        let (name, v) = crate::checkpoint::persist::Fields::of(saved, &["released"])?.next_value();
        self.network.load_released(v).map_err(|e| e.within(name))
    }

    fn release(&mut self, end: &str, e: &Eval<'_>, x: &mut [f64]) -> bool {
        let Some(k) = END_NAMES.iter().position(|&n| n == end) else { return false };
        let at = port_ends(e, self.network.n_ends())(k);
        self.network.release(k, at, x)
    }

    fn initial_state_key(&self, group: usize) -> Option<String> {
        // The shape reads the parameters, the ends and the still water (the relaxation
        // evaluates no waves: `accel` at no time); f64's Debug text is its shortest
        // round-trip form, so equal texts are equal bits.
        let p = CableParams { env: self.p.env.without_waves(), ..self.p.clone() };
        (group == 0).then(|| format!("{p:?} {:?} {}", self.props, self.n_nodes))
    }

    fn default_initial_state(&self, group: usize, x0: &mut [f64]) -> bool {
        x0.fill(0.0);
        if group > 0 {
            // A dormant end node sits at its end's initial point (it moves once it parts).
            let k = self.p.releasable[group - 1];
            let (a, b) = self.initial_points();
            x0[..3].copy_from_slice(if k == 0 { &a } else { &b });
            return true;
        }
        let n = self.n_nodes;
        let segments = self.n_segments();
        if self.p.closed {
            let radius = self.p.radius.unwrap_or(self.props.l / (2.0 * crate::math::sin(PI / n as f64)));
            let c = self.p.center;
            for (i, node) in x0.chunks_exact_mut(NODE).enumerate() {
                let theta = 2.0 * PI * i as f64 / n as f64;
                node[0] = c[0] + radius * crate::math::cos(theta);
                node[1] = c[1] + radius * crate::math::sin(theta);
                node[2] = c[2];
            }
            return true;
        }
        let (a, b) = self.initial_points();
        let catenary = self.initial_catenary();
        if let Some((cat, dir, a_is_anchor)) = catenary {
            let anchor = if a_is_anchor { a } else { b };
            for (i, node) in x0.chunks_exact_mut(NODE).enumerate() {
                // Arc length from the anchor of free node i (counted from A).
                let from_a = (i + 1) as f64 * self.props.l;
                let s = if a_is_anchor { from_a } else { self.p.length - from_a };
                let (h, up) = cat.position(s);
                node[0] = anchor[0] + dir[0] * h;
                node[1] = anchor[1] + dir[1] * h;
                node[2] = anchor[2] - up;
            }
        } else {
            for (i, node) in x0.chunks_exact_mut(NODE).enumerate() {
                let s = (i + 1) as f64 / segments as f64;
                for k in 0..3 {
                    node[k] = a[k] + s * (b[k] - a[k]);
                }
            }
        }
        if catenary.is_some() {
            self.relax(x0, a, b);
        }
        true
    }

    ported_network_methods!(Line);
}
#[cfg(test)]
mod tests;

#[cfg(test)]
mod initial_shape_tests;
