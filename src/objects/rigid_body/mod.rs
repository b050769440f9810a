//! `Body/RigidBody`: a 6-DOF rigid body with 13 states, as FhSim's bodies.
//!
//! ```text
//!   states  Pos(3)    origin, world (North-East-Down: z down, z = 0 at the surface)
//!           Quat(4)   unit quaternion q = (w, x, y, z), body → world
//!           LinVel(3) velocity of the origin, body frame
//!           AngVel(3) angular velocity ω, body frame
//!   inputs  Force, Moment (world frame; the moment about the body origin),
//!           PointForce0, PointForce1, … (world frame, at attachment point k)
//!   outputs Pos, Quat, LinVel, AngVel; PointPos0, PointVel0, … (world frame)
//!
//!   dPos/dt = R(q̂) v                 q̂ = q/|q|
//!   dq/dt   = ½ q ⊗ (0, ω) + λ (1 − |q|²) q
//!   (M_RB + M_A) dν/dt = τ − C_RB(ν) ν        ν = (v, ω)   (Fossen 2011, eqs. 3.44–3.57)
//!   M_RB = [ m I, −m S(c) ; m S(c), I_o ],   I_o = I_c − m S(c)²
//!   C_RB(ν) ν = [ m (ω × v + ω × (ω × c)) ; m c × (ω × v) + ω × (I_o ω) ]
//! ```
//!
//! The drift term `λ (1 − |q|²) q` (`QuatCorrection` λ, 1/s, default 1) pulls |q| back to 1
//! without changing the rotation (it is along q); R is built from q̂, so the dynamics never
//! see |q| ≠ 1. τ collects, in the body frame: the inputs; gravity m g at the centre of
//! gravity `CoG` c; buoyancy; linear and quadratic damping `−D_l ν − D_q |ν| ν` (6 values each,
//! per component of ν; with `DampingInCurrent="true"` on ν_r = ν − (Rᵀ U(z), 0), the
//! velocity relative to the `Environment`'s current at the origin, Fossen 2011 §10.3).
//! `AddedMass` (6 values, diagonal, body frame, default 0) adds to the mass matrix; its
//! Coriolis part is left out (a small term at the speeds of moored bodies).
//!
//! Buoyancy: `Volume` V (m³) displaced at the centre of buoyancy `CoB` b. With `Height` H the
//! volume is a vertical prism of height H centred at b, of waterplane area V/H: the submerged
//! height is h = clamp(z_b + H/2, 0, H) for b at depth z_b (tilt is not taken into the
//! waterline), the buoyancy ρ g V h/H acts up at the centre of the submerged part. A floating
//! buoy's heave then has the hydrostatic stiffness ρ g V/H and the draft hydrostatics gives.
//! Without `Height` the whole volume is always submerged (a subsea body). ρ and g are the
//! model `Environment`'s.
//!
//! `Inertia` about the CoG in body axes: `Ixx,Iyy,Izz` or `Ixx,Iyy,Izz,Ixy,Ixz,Iyz` (the tensor's
//! entries, positive definite). `AttachmentPoints="x,y,z; x,y,z"` in body coordinates gives the
//! point ports. The laws are written once over [`Real`]: the right-hand side evaluates them
//! on `f64`, the Jacobian on dual numbers (`objects/ad.rs`), so both are the same expressions.

use nalgebra::{Matrix3, Matrix6, Vector3};

use super::ad::v3::{self, V3};
use super::ad::{Dual, Real};
use super::environment::Environment;
use super::params::ParamReader;
use super::sea::Kinematics;
use super::{Analytical, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

/// States of a rigid body.
pub const BODY_STATES: usize = 13;
const POS: usize = 0;
const QUAT: usize = 3;
const LIN: usize = 7;
const ANG: usize = 10;

/// Input ports before the point forces.
const FORCE: usize = 0;
const MOMENT: usize = 1;
const FIRST_POINT_FORCE: usize = 2;
/// Output ports before the point outputs: Pos, Quat, LinVel, AngVel.
const STATE_OUTPUTS: usize = 4;

/// The parameters as given.
#[derive(Clone, Debug, PartialEq)]
struct BodyParams {
    mass: f64,
    /// Ixx, Iyy, Izz, Ixy, Ixz, Iyz about the CoG.
    inertia: [f64; 6],
    cog: [f64; 3],
    volume: f64,
    cob: [f64; 3],
    height: Option<f64>,
    added_mass: [f64; 6],
    linear_damping: [f64; 6],
    quadratic_damping: [f64; 6],
    points: Vec<[f64; 3]>,
    quat_correction: f64,
    water_density: f64,
    gravity: f64,
    /// `DampingInCurrent`: the damping acts on the velocity relative to the current.
    damping_in_current: bool,
    /// Morison's `Cd` and `Ca` at the centre of buoyancy, and the projected `DragArea` (m²).
    cd: f64,
    ca: f64,
    drag_area: f64,
    /// The current (the `Environment`'s profile).
    env: Environment,
}

/// A 6-DOF rigid body (see the module documentation).
///
/// ```
/// use fhsim::objects::{rigid_body::RigidBody, SimObject};
/// let b = RigidBody::new("Buoy").mass(1e3).inertia([500.0, 500.0, 300.0]).attachment_points(vec![[0.0, 0.0, 1.0]]);
/// assert_eq!(b.n_states(), 13);
/// assert_eq!(b.outputs().len(), 6);
/// ```
#[derive(Clone, Debug)]
pub struct RigidBody {
    sig: Signature,
    p: BodyParams,
    /// (M_RB + M_A)⁻¹, row-major (the identity when the parameters are invalid).
    inv_mass: [[f64; 6]; 6],
    /// I_o = I_c − m S(c)², row-major.
    inertia_origin: [[f64; 3]; 3],
    /// The (row, column) entries of ∂f/∂x and of each ∂y/∂x, in CSR order, kept so that the
    /// Jacobian evaluations do not build their patterns.
    jac_x_entries: Vec<(usize, usize)>,
    out_x_entries: Vec<Vec<(usize, usize)>>,
}

impl RigidBody {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "Body/RigidBody";

    /// A 1 kg body with unit inertia, no buoyancy, damping or attachment points, in the
    /// default [`Environment`]; set the parameters with the methods below.
    pub fn new(name: impl Into<String>) -> Self {
        let env = Environment::default();
        let p = BodyParams {
            mass: 1.0,
            inertia: [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
            cog: [0.0; 3],
            volume: 0.0,
            cob: [0.0; 3],
            height: None,
            added_mass: [0.0; 6],
            linear_damping: [0.0; 6],
            quadratic_damping: [0.0; 6],
            points: Vec::new(),
            quat_correction: 1.0,
            water_density: env.water_density,
            gravity: env.gravity,
            damping_in_current: false,
            cd: 0.0,
            ca: 0.0,
            drag_area: 0.0,
            env: env.clone(),
        };
        let sig = Signature { name: name.into(), ..Signature::default() };
        RigidBody {
            sig,
            p,
            inv_mass: [[0.0; 6]; 6],
            inertia_origin: [[0.0; 3]; 3],
            jac_x_entries: Vec::new(),
            out_x_entries: Vec::new(),
        }
        .rebuild()
    }

    /// `Mass`, kg.
    pub fn mass(mut self, m: f64) -> Self {
        self.p.mass = m;
        self.rebuild()
    }
    /// `Inertia` about the CoG: the principal moments `[Ixx, Iyy, Izz]`.
    pub fn inertia(self, diagonal: [f64; 3]) -> Self {
        self.inertia_tensor([diagonal[0], diagonal[1], diagonal[2], 0.0, 0.0, 0.0])
    }
    /// `Inertia` about the CoG: `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`.
    pub fn inertia_tensor(mut self, i: [f64; 6]) -> Self {
        self.p.inertia = i;
        self.rebuild()
    }
    /// `CoG`, body frame.
    pub fn cog(mut self, c: [f64; 3]) -> Self {
        self.p.cog = c;
        self.rebuild()
    }
    /// `Volume` (m³) at `CoB`, and the prism `Height` (see the module documentation).
    pub fn buoyancy(mut self, volume: f64, cob: [f64; 3], height: Option<f64>) -> Self {
        (self.p.volume, self.p.cob, self.p.height) = (volume, cob, height);
        self.rebuild()
    }
    /// `AddedMass`, 6 diagonal values, body frame.
    pub fn added_mass(mut self, a: [f64; 6]) -> Self {
        self.p.added_mass = a;
        self.rebuild()
    }
    /// `LinearDamping` and `QuadraticDamping`, 6 values each.
    pub fn damping(mut self, linear: [f64; 6], quadratic: [f64; 6]) -> Self {
        (self.p.linear_damping, self.p.quadratic_damping) = (linear, quadratic);
        self
    }
    /// `AttachmentPoints`, body frame.
    pub fn attachment_points(mut self, points: Vec<[f64; 3]>) -> Self {
        self.p.points = points;
        self.rebuild()
    }
    /// `QuatCorrection` λ, 1/s.
    pub fn quat_correction(mut self, lambda: f64) -> Self {
        self.p.quat_correction = lambda;
        self
    }
    /// The water density, gravity and current of `env`.
    pub fn environment(mut self, env: &Environment) -> Self {
        (self.p.water_density, self.p.gravity) = (env.water_density, env.gravity);
        self.p.env = env.clone();
        self.rebuild()
    }
    /// Morison loads at the centre of buoyancy: drag ½ ρ Cd A |u − v| (u − v) on the velocity
    /// relative to waves + current (`Cd`, projected `DragArea` A), and the fluid inertia
    /// ρ V (1 + Ca) a of the waves' acceleration on the submerged volume V (`Ca`).
    pub fn morison(mut self, cd: f64, ca: f64, drag_area: f64) -> Self {
        (self.p.cd, self.p.ca, self.p.drag_area) = (cd, ca, drag_area);
        self
    }
    /// `DampingInCurrent`: the linear and quadratic damping act on the velocity relative to
    /// the `Environment`'s current at the body's origin, ν_r = ν − (Rᵀ U(z), 0) (Fossen
    /// 2011, "Handbook of Marine Craft Hydrodynamics and Motion Control", §10.3), so a free
    /// body drifts with the current. Off by default: the damping acts on ν, still water.
    pub fn damping_in_current(mut self, on: bool) -> Self {
        self.p.damping_in_current = on;
        self.rebuild()
    }

    /// The CoG inertia tensor.
    fn inertia_cog(&self) -> Matrix3<f64> {
        let [xx, yy, zz, xy, xz, yz] = self.p.inertia;
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }

    /// The signature and the constant mass matrices from the parameters.
    fn rebuild(mut self) -> Self {
        let p = &self.p;
        let m = p.mass;
        let c = Vector3::from(p.cog);
        let s = c.cross_matrix();
        let i_o = self.inertia_cog() - m * s * s;
        let mut mrb = Matrix6::<f64>::zeros();
        mrb.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * m));
        mrb.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-m * s));
        mrb.fixed_view_mut::<3, 3>(3, 0).copy_from(&(m * s));
        mrb.fixed_view_mut::<3, 3>(3, 3).copy_from(&i_o);
        for k in 0..6 {
            mrb[(k, k)] += p.added_mass[k];
        }
        let inv = mrb.try_inverse().unwrap_or_else(Matrix6::identity);
        self.inv_mass = std::array::from_fn(|i| std::array::from_fn(|j| inv[(i, j)]));
        self.inertia_origin = std::array::from_fn(|i| std::array::from_fn(|j| i_o[(i, j)]));
        let mut inputs = vec![PortSpec::new("Force", 3), PortSpec::new("Moment", 3)];
        let mut outputs: Vec<PortSpec> =
            [("Pos", 3), ("Quat", 4), ("LinVel", 3), ("AngVel", 3)].iter().map(|&(n, w)| PortSpec::new(n, w)).collect();
        for k in 0..p.points.len() {
            inputs.push(PortSpec::new(format!("PointForce{k}"), 3));
        }
        for k in 0..p.points.len() {
            outputs.push(PortSpec::new(format!("PointPos{k}"), 3));
            outputs.push(PortSpec::new(format!("PointVel{k}"), 3));
        }
        self.sig.states =
            [("Pos", 3), ("Quat", 4), ("LinVel", 3), ("AngVel", 3)].iter().map(|&(n, w)| PortSpec::new(n, w)).collect();
        (self.sig.inputs, self.sig.outputs) = (inputs, outputs);
        self.jac_x_entries = self.jac_x_structure();
        self.out_x_entries = (0..self.sig.outputs.len()).map(|o| self.out_x_structure(o).1).collect();
        self
    }

    /// From a `<Lib SimObject="Body/RigidBody">` element.
    pub fn from_config(cfg: &ObjectConfig, env: &Environment) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let mut b = RigidBody::new(&cfg.name).environment(env).mass(r.f64_required("Mass"));
        if let Some(i) = list_param(&mut r, "Inertia", &[3, 6]) {
            b = if i.len() == 3 { b.inertia([i[0], i[1], i[2]]) } else { b.inertia_tensor(to6(&i)) };
        } else if !cfg.params.iter().any(|a| a.name == "Inertia") {
            r.error(cfg.span, "missing required parameter 'Inertia' (Ixx,Iyy,Izz or Ixx,Iyy,Izz,Ixy,Ixz,Iyz)");
        }
        let cog = to3(&r.vec_or("CoG", &[0.0; 3]));
        let volume = r.f64_or("Volume", 0.0);
        let cob = to3(&r.vec_or("CoB", &[0.0; 3]));
        let height = r.f64_opt("Height");
        let added = to6(&r.vec_or("AddedMass", &[0.0; 6]));
        let lin = to6(&r.vec_or("LinearDamping", &[0.0; 6]));
        let quad = to6(&r.vec_or("QuadraticDamping", &[0.0; 6]));
        let points = match r.text("AttachmentPoints") {
            None => Vec::new(),
            Some(a) => match parse_points(&a.value) {
                Ok(p) => p,
                Err(msg) => {
                    r.error(a.value_span, format!("parameter 'AttachmentPoints': {msg}"));
                    r.mark_unreadable("AttachmentPoints");
                    Vec::new()
                }
            },
        };
        let lambda = r.f64_or("QuatCorrection", 1.0);
        let in_current = r.bool_or("DampingInCurrent", false);
        let morison = (r.f64_or("Cd", 0.0), r.f64_or("Ca", 0.0), r.f64_or("DragArea", 0.0));
        b = b
            .damping_in_current(in_current)
            .morison(morison.0, morison.1, morison.2)
            .cog(cog)
            .buoyancy(volume, cob, height)
            .added_mass(added)
            .damping(lin, quad)
            .attachment_points(points)
            .quat_correction(lambda);
        r.check(&b);
        r.finish(false)?;
        Ok(b)
    }

    /// The entries of ∂f/∂x, in CSR order.
    fn jac_x_structure(&self) -> Vec<(usize, usize)> {
        let mut entries = Vec::new();
        let sheared = (self.p.damping_in_current || self.p.cd != 0.0) && self.p.env.current_varies_with_depth();
        let depends_on_depth = (self.p.volume > 0.0 && self.p.height.is_some()) || sheared;
        for i in 0..3 {
            entries.extend((QUAT..ANG).map(|j| (POS + i, j)));
        }
        for i in QUAT..LIN {
            entries.extend((QUAT..LIN).chain(ANG..BODY_STATES).map(|j| (i, j)));
        }
        for i in LIN..BODY_STATES {
            if depends_on_depth {
                entries.push((i, POS + 2));
            }
            entries.extend((QUAT..BODY_STATES).map(|j| (i, j)));
        }
        entries.sort_unstable();
        entries
    }

    /// The width and entries of ∂(output)/∂x, in CSR order.
    fn out_x_structure(&self, output: usize) -> (usize, Vec<(usize, usize)>) {
        let (w, mut entries): (usize, Vec<(usize, usize)>) = match output {
            0 => (3, (0..3).map(|a| (a, POS + a)).collect()),
            1 => (4, (0..4).map(|a| (a, QUAT + a)).collect()),
            2 => (3, (0..3).map(|a| (a, LIN + a)).collect()),
            3 => (3, (0..3).map(|a| (a, ANG + a)).collect()),
            // Point position: Pos and Quat; point velocity: Quat and both velocities.
            _ if (output - STATE_OUTPUTS) % 2 == 0 => (
                3,
                (0..3).flat_map(|a| std::iter::once((a, POS + a)).chain((QUAT..LIN).map(move |j| (a, j)))).collect(),
            ),
            _ => (3, (0..3).flat_map(|a| (QUAT..BODY_STATES).map(move |j| (a, j))).collect()),
        };
        entries.sort_unstable();
        (w, entries)
    }

    /// The number of attachment points.
    pub fn n_points(&self) -> usize {
        self.p.points.len()
    }

    /// The rates of the 13 states at `x` under the given world-frame loads.
    #[allow(clippy::too_many_arguments)]
    fn rates<S: Real>(
        &self,
        t: f64,
        x: &[S; BODY_STATES],
        force: V3<S>,
        moment: V3<S>,
        points: &[V3<S>],
        out: &mut [S],
    ) {
        let p = &self.p;
        let q = [x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]];
        let q2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
        let r = rotation(q);
        let v: V3<S> = [x[LIN], x[LIN + 1], x[LIN + 2]];
        let w: V3<S> = [x[ANG], x[ANG + 1], x[ANG + 2]];
        // dPos/dt = R v.
        let pdot = mul(&r, v);
        out[POS..POS + 3].copy_from_slice(&pdot);
        // dq/dt = ½ q ⊗ (0, ω) + λ(1 − |q|²) q.
        let k = (S::cst(1.0) - q2) * p.quat_correction;
        let u = [q[1], q[2], q[3]];
        let uw = v3::cross(u, w);
        out[QUAT] = -v3::dot(u, w) * 0.5 + k * q[0];
        for a in 0..3 {
            out[QUAT + 1 + a] = (q[0] * w[a] + uw[a]) * 0.5 + k * u[a];
        }
        // World loads, then into the body frame.
        let mut f_world = force;
        let mut m_body = mul_t(&r, moment);
        for (pt, f) in p.points.iter().zip(points) {
            f_world = v3::add(f_world, *f);
            m_body = v3::add(m_body, v3::cross(v3::cst(*pt), mul_t(&r, *f)));
        }
        let weight: V3<S> = v3::cst([0.0, 0.0, p.mass * p.gravity]);
        let weight_b = mul_t(&r, weight);
        m_body = v3::add(m_body, v3::cross(v3::cst(p.cog), weight_b));
        f_world = v3::add(f_world, weight);
        if p.volume > 0.0 {
            // The waves at the centre of buoyancy (their gradient in the body's position is
            // left out of the Jacobian, as on the lines).
            let cob_w = v3::add([x[POS], x[POS + 1], x[POS + 2]], mul(&r, v3::cst::<S>(p.cob)));
            let at = [cob_w[0].value(), cob_w[1].value(), cob_w[2].value()];
            let sea = self.p.env.sea().map(|s| s.kinematics(at, t));
            let (lift, arm) = self.lift(x, &r, sea.map_or(0.0, |k| k.elevation));
            let lift_w: V3<S> = [S::cst(0.0), S::cst(0.0), -lift];
            let lift_b = mul_t(&r, lift_w);
            m_body = v3::add(m_body, v3::cross(arm, lift_b));
            f_world = v3::add(f_world, lift_w);
            if p.cd != 0.0 || self.p.env.sea().is_some() {
                let submerged = lift * (1.0 / (p.water_density * p.gravity));
                let fm = self.morison_force(&sea.unwrap_or_default(), x, &r, at, submerged);
                m_body = v3::add(m_body, v3::cross(v3::cst(p.cob), mul_t(&r, fm)));
                f_world = v3::add(f_world, fm);
            }
        }
        let mut tau = [S::cst(0.0); 6];
        let f_body = mul_t(&r, f_world);
        let c = v3::cst::<S>(p.cog);
        let m = p.mass;
        // τ − C_RB(ν) ν.
        let wv = v3::cross(w, v);
        let wwc = v3::cross(w, v3::cross(w, c));
        let io_w = mul_c(&self.inertia_origin, w);
        let c_ang = v3::add(v3::scale(v3::cross(c, wv), S::cst(m)), v3::cross(w, io_w));
        for a in 0..3 {
            tau[a] = f_body[a] - (wv[a] + wwc[a]) * m;
            tau[3 + a] = m_body[a] - c_ang[a];
        }
        // The velocity the damping acts on: relative to the current under DampingInCurrent.
        let v_r = if p.damping_in_current {
            let z = x[POS + 2];
            let (u0, dudz) = p.env.current_at(z.value());
            let dz = z - z.value();
            let current: V3<S> = std::array::from_fn(|a| dz * dudz[a] + u0[a]);
            v3::sub(v, mul_t(&r, current))
        } else {
            v
        };
        let nu = [v_r[0], v_r[1], v_r[2], w[0], w[1], w[2]];
        for a in 0..6 {
            tau[a] -= nu[a] * p.linear_damping[a] + nu[a] * nu[a].abs() * p.quadratic_damping[a];
        }
        for i in 0..6 {
            let mut acc = S::cst(0.0);
            for (j, t) in tau.iter().enumerate() {
                acc += *t * self.inv_mass[i][j];
            }
            out[LIN + i] = acc;
        }
    }

    /// The buoyancy (N, upward) and its point of action relative to the origin, body frame.
    fn lift<S: Real>(&self, x: &[S; BODY_STATES], r: &[[S; 3]; 3], eta: f64) -> (S, V3<S>) {
        let p = &self.p;
        let full = p.water_density * p.gravity * p.volume;
        let cob = v3::cst::<S>(p.cob);
        let Some(h) = p.height else { return (S::cst(full), cob) };
        let z_b = x[POS + 2] + mul(r, cob)[2];
        // The submerged height below the instantaneous surface z = −η (η = 0 in calm water).
        let sub = z_b + (h / 2.0 + eta);
        let (sub, shift) = if sub.value() <= 0.0 {
            (S::cst(0.0), S::cst(h / 2.0))
        } else if sub.value() >= h {
            (S::cst(h), S::cst(0.0))
        } else {
            (sub, (S::cst(h) - sub) * 0.5)
        };
        // The submerged part's centre lies `shift` below b along the world vertical.
        let arm = v3::add(cob, mul_t(r, [S::cst(0.0), S::cst(0.0), shift]));
        (sub * (full / h), arm)
    }

    /// Morison's force (world frame) at the centre of buoyancy `at` (world), where the waves
    /// are `k`, on the submerged volume `submerged`: drag on the velocity relative to waves +
    /// current, fluid inertia ρ V (1 + Ca) of the waves' acceleration. Nothing when the centre
    /// is above the surface.
    fn morison_force<S: Real>(
        &self,
        k: &Kinematics,
        x: &[S; BODY_STATES],
        r: &[[S; 3]; 3],
        at: [f64; 3],
        submerged: S,
    ) -> V3<S> {
        let p = &self.p;
        if at[2] < -k.elevation {
            return [S::cst(0.0); 3];
        }
        let (current, _) = p.env.current_at(at[2]);
        let v = [x[LIN], x[LIN + 1], x[LIN + 2]];
        let w = [x[ANG], x[ANG + 1], x[ANG + 2]];
        let v_cob = mul(r, v3::add(v, v3::cross(w, v3::cst(p.cob))));
        let rel: V3<S> = std::array::from_fn(|a| S::cst(k.velocity[a] + current[a]) - v_cob[a]);
        let drag = v3::scale(rel, v3::norm(rel) * (0.5 * p.water_density * p.cd * p.drag_area));
        let inertia = v3::scale(v3::cst::<S>(k.acceleration), submerged * (p.water_density * (1.0 + p.ca)));
        v3::add(drag, inertia)
    }

    /// Point k's world position and velocity.
    fn point<S: Real>(&self, k: usize, x: &[S; BODY_STATES]) -> (V3<S>, V3<S>) {
        let r = rotation([x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]]);
        let pk = v3::cst::<S>(self.p.points[k]);
        let pos = v3::add([x[POS], x[POS + 1], x[POS + 2]], mul(&r, pk));
        let v = [x[LIN], x[LIN + 1], x[LIN + 2]];
        let w = [x[ANG], x[ANG + 1], x[ANG + 2]];
        (pos, mul(&r, v3::add(v, v3::cross(w, pk))))
    }

    /// The `Force` and `Moment` inputs.
    fn loads(&self, e: &Eval<'_>) -> ([f64; 3], [f64; 3]) {
        (to3(e.u.port(FORCE)), to3(e.u.port(MOMENT)))
    }
}

/// R(q/|q|): the rotation matrix of the normalised quaternion, body → world.
fn rotation<S: Real>(q: [S; 4]) -> [[S; 3]; 3] {
    let n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    let s = S::cst(2.0) / n2;
    let [w, x, y, z] = q;
    let one = S::cst(1.0);
    [
        [one - (y * y + z * z) * s, (x * y - w * z) * s, (x * z + w * y) * s],
        [(x * y + w * z) * s, one - (x * x + z * z) * s, (y * z - w * x) * s],
        [(x * z - w * y) * s, (y * z + w * x) * s, one - (x * x + y * y) * s],
    ]
}

fn mul<S: Real>(r: &[[S; 3]; 3], v: V3<S>) -> V3<S> {
    std::array::from_fn(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}
fn mul_t<S: Real>(r: &[[S; 3]; 3], v: V3<S>) -> V3<S> {
    std::array::from_fn(|i| r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2])
}
fn mul_c<S: Real>(m: &[[f64; 3]; 3], v: V3<S>) -> V3<S> {
    std::array::from_fn(|i| v[0] * m[i][0] + v[1] * m[i][1] + v[2] * m[i][2])
}

fn to3(v: &[f64]) -> [f64; 3] {
    [v[0], v[1], v[2]]
}
fn to6(v: &[f64]) -> [f64; 6] {
    std::array::from_fn(|k| v[k])
}

/// A comma list whose length is one of `lens` (`None` when absent or wrong, with an error).
fn list_param(r: &mut ParamReader<'_>, name: &'static str, lens: &[usize]) -> Option<Vec<f64>> {
    let a = r.text(name)?;
    let v: Result<Vec<f64>, _> = a.value.split(',').map(|s| s.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if lens.contains(&v.len()) && v.iter().all(|x| x.is_finite()) => Some(v),
        _ => {
            let counts: Vec<String> = lens.iter().map(|l| l.to_string()).collect();
            let span = a.value_span;
            r.error(
                span,
                format!("parameter '{name}': '{}' is not a list of {} numbers", a.value, counts.join(" or ")),
            );
            r.mark_unreadable(name);
            None
        }
    }
}

/// `x,y,z; x,y,z; …`.
pub(crate) fn parse_points(text: &str) -> Result<Vec<[f64; 3]>, String> {
    text.split(';')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            let v: Result<Vec<f64>, _> = s.split(',').map(|c| c.trim().parse::<f64>()).collect();
            match v {
                Ok(v) if v.len() == 3 && v.iter().all(|c| c.is_finite()) => Ok([v[0], v[1], v[2]]),
                _ => Err(format!("'{}' is not a point x,y,z", s.trim())),
            }
        })
        .collect()
}

/// The 13 states of `e.x` as an array.
fn state(x: &[f64]) -> [f64; BODY_STATES] {
    std::array::from_fn(|k| x[k])
}

impl SimObject for RigidBody {
    fn jacobian_leaves_out(&self, row: &str, col: &str) -> bool {
        // The waves at the centre of buoyancy move with the body's pose.
        self.p.env.sea().is_some()
            && (row.starts_with("LinVel") || row.starts_with("AngVel"))
            && (col.starts_with("Pos") || col.starts_with("Quat"))
    }
    fn signature(&self) -> &Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        Self::TYPE_NAME
    }

    fn check(&self) -> Vec<ParamError> {
        let p = &self.p;
        let mut e = Vec::new();
        ParamError::positive(&mut e, "Mass", p.mass);
        for (name, v) in [("Cd", p.cd), ("Ca", p.ca), ("DragArea", p.drag_area)] {
            ParamError::non_negative(&mut e, name, v);
        }
        if p.volume <= 0.0 && (p.cd != 0.0 || p.ca != 0.0 || p.drag_area != 0.0) {
            e.push(ParamError::new("Cd", "Morison loads ('Cd', 'Ca', 'DragArea') act on a body with a 'Volume'"));
        }
        if self.inertia_cog().cholesky().is_none() {
            e.push(ParamError::new("Inertia", format!("the inertia tensor {:?} is not positive definite", p.inertia)));
        }
        ParamError::non_negative(&mut e, "Volume", p.volume);
        if let Some(h) = p.height {
            ParamError::positive(&mut e, "Height", h);
        }
        for (name, v) in [("AddedMass", p.added_mass), ("LinearDamping", p.linear_damping)] {
            if v.iter().any(|c| *c < 0.0) {
                e.push(ParamError::new(name, format!("parameter '{name}' must be ≥ 0, got {v:?}")));
            }
        }
        if p.quadratic_damping.iter().any(|c| *c < 0.0) {
            e.push(ParamError::new("QuadraticDamping", "parameter 'QuadraticDamping' must be ≥ 0"));
        }
        ParamError::non_negative(&mut e, "QuatCorrection", p.quat_correction);
        if p.points.len() > MAX_POINTS {
            e.push(ParamError::new(
                "AttachmentPoints",
                format!("at most {MAX_POINTS} attachment points, got {}", p.points.len()),
            ));
        }
        e
    }

    fn default_initial_state(&self, group: usize, x0: &mut [f64]) -> bool {
        x0.fill(0.0);
        match group {
            0 => false,
            1 => {
                x0[0] = 1.0;
                true
            }
            _ => true,
        }
    }

    fn shape(&self) -> Option<crate::geometry::ObjectShape> {
        use crate::geometry::{Local, ObjectShape, Solid};
        let p = &self.p;
        // The buoyant prism of `Height` and `Volume` as an upright cylinder of its waterplane
        // area V/H; a volume without a height as the sphere of that volume, centred at CoB; a
        // body without a volume as a box of 1 m.
        let (solid, centre) = match p.height {
            Some(h) if p.volume > 0.0 => {
                (Solid::Cylinder { radius: (p.volume / (std::f64::consts::PI * h)).sqrt(), height: h }, p.cob)
            }
            _ if p.volume > 0.0 => {
                (Solid::Sphere { radius: (3.0 * p.volume / (4.0 * std::f64::consts::PI)).cbrt() }, p.cob)
            }
            _ => (Solid::Box { size: [1.0; 3] }, p.cog),
        };
        Some(ObjectShape::Body {
            position: [0, 1, 2].map(|k| Local::State(POS + k)),
            orientation: [0, 1, 2, 3].map(|k| Local::State(QUAT + k)),
            solid,
            centre,
        })
    }

    fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
        let (f, m) = self.loads(e);
        let n = self.p.points.len();
        // At most a few points: a fixed-size buffer keeps the step free of allocation.
        let mut buf = [[0.0; 3]; MAX_POINTS];
        for (k, b) in buf.iter_mut().enumerate().take(n) {
            *b = to3(e.u.port(FIRST_POINT_FORCE + k));
        }
        self.rates(e.t, &state(e.x), f, m, &buf[..n], dxdt);
    }

    fn output(&self, port: usize, e: &Eval<'_>, y: &mut [f64]) {
        match port {
            0 => y.copy_from_slice(&e.x[POS..POS + 3]),
            1 => y.copy_from_slice(&e.x[QUAT..QUAT + 4]),
            2 => y.copy_from_slice(&e.x[LIN..LIN + 3]),
            3 => y.copy_from_slice(&e.x[ANG..ANG + 3]),
            _ => {
                let k = (port - STATE_OUTPUTS) / 2;
                let (pos, vel) = self.point(k, &state(e.x));
                y.copy_from_slice(if (port - STATE_OUTPUTS) % 2 == 0 { &pos } else { &vel });
            }
        }
    }

    fn analytical(&self) -> Analytical {
        Analytical::ALL
    }

    fn jac_x_pattern(&self) -> Option<CsrPattern> {
        Some(CsrPattern::from_entries(BODY_STATES, BODY_STATES, self.jac_x_entries.iter().copied()))
    }
    fn jac_x(&self, e: &Eval<'_>, values: &mut [f64]) {
        let x: [Dual<BODY_STATES>; BODY_STATES] = Dual::vars(e.x, 0);
        let (f, m) = self.loads(e);
        let n = self.p.points.len();
        let mut buf = [[Dual::cst(0.0); 3]; MAX_POINTS];
        for (k, b) in buf.iter_mut().enumerate().take(n) {
            *b = v3::cst(to3(e.u.port(FIRST_POINT_FORCE + k)));
        }
        let mut out = [Dual::cst(0.0); BODY_STATES];
        self.rates(e.t, &x, v3::cst(f), v3::cst(m), &buf[..n], &mut out);
        for (&(i, j), v) in self.jac_x_entries.iter().zip(values.iter_mut()) {
            *v = out[i].d[j];
        }
    }

    /// Every input drives the accelerations (rows LinVel, AngVel).
    fn jac_u_pattern(&self, _: usize) -> Option<CsrPattern> {
        Some(CsrPattern::from_entries(BODY_STATES, 3, (LIN..BODY_STATES).flat_map(|i| (0..3).map(move |j| (i, j)))))
    }
    fn jac_u(&self, input: usize, e: &Eval<'_>, values: &mut [f64]) {
        let x = state(e.x).map(Dual::<3>::cst);
        let n = self.p.points.len();
        let port = |k: usize| -> V3<Dual<3>> {
            if k == input {
                Dual::vars(e.u.port(k), 0)
            } else {
                v3::cst(to3(e.u.port(k)))
            }
        };
        let mut buf = [[Dual::cst(0.0); 3]; MAX_POINTS];
        for (k, b) in buf.iter_mut().enumerate().take(n) {
            *b = port(FIRST_POINT_FORCE + k);
        }
        let mut out = [Dual::cst(0.0); BODY_STATES];
        self.rates(e.t, &x, port(FORCE), port(MOMENT), &buf[..n], &mut out);
        for (k, v) in values.iter_mut().enumerate() {
            *v = out[LIN + k / 3].d[k % 3];
        }
    }

    fn out_jac_x_pattern(&self, output: usize) -> Option<CsrPattern> {
        let (w, entries) = self.out_x_structure(output);
        Some(CsrPattern::from_entries(w, BODY_STATES, entries))
    }
    fn out_jac_x(&self, output: usize, e: &Eval<'_>, values: &mut [f64]) {
        if output < STATE_OUTPUTS {
            values.fill(1.0);
            return;
        }
        let x: [Dual<BODY_STATES>; BODY_STATES] = Dual::vars(e.x, 0);
        let k = (output - STATE_OUTPUTS) / 2;
        let (pos, vel) = self.point(k, &x);
        let y = if (output - STATE_OUTPUTS) % 2 == 0 { pos } else { vel };
        for (&(i, j), v) in self.out_x_entries[output].iter().zip(values.iter_mut()) {
            *v = y[i].d[j];
        }
    }

    /// No output feeds through from an input.
    fn out_jac_u_pattern(&self, output: usize, input: usize) -> Option<CsrPattern> {
        Some(CsrPattern::empty(self.sig.outputs[output].width, self.sig.inputs[input].width))
    }
}

/// The most attachment points one body may have.
pub const MAX_POINTS: usize = 32;
#[cfg(test)]
mod tests;
