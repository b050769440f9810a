//! The sea: linear (Airy) wave components superposed, their kinematics anywhere in the
//! water, as the `Environment` gives them to every object (DNV-RP-C205, 2010, §3.2).
//!
//! ```text
//!   North-East-Down: z down, z = 0 the still-water surface; the elevation η is positive up,
//!   so the surface is at z = −η. Component i, direction β (toward, from x toward y):
//!     θ = ω t − k (x cos β + y sin β) + φ,   η = a cos θ
//!     horizontal velocity  a ω F_c(z) cos θ (cos β, sin β),   ∂/∂t: −a ω² F_c sin θ
//!     vertical (down)      a ω F_s(z) sin θ,                  ∂/∂t:  a ω² F_s cos θ
//!     dynamic pressure     ρ g a F_p(z) cos θ
//!   finite depth d: F_c = cosh k(d−z)/sinh kd, F_s = sinh k(d−z)/sinh kd,
//!   F_p = cosh k(d−z)/cosh kd (written with e^{−kz} so nothing overflows); deep: all e^{−kz}
//!   ω² = g k tanh(k d)  (`dispersion.rs`)
//! ```
//!
//! With `CurrentInteraction="doppler"` the wave number comes from the relation with current
//! (ω − k U)² = g k tanh(k d) and the velocity amplitudes from σ = ω − k U ([`Sea::doppler`]).
//!
//! Above the mean surface (`Stretching`): `wheeler` (default) evaluates the profiles at
//! z' = d (z + η)/(d + η) (z' = z + η in deep water), so the crest has the values of z = 0;
//! `vertical` holds the z = 0 values up to the surface; `none` extrapolates the profiles.
//! Above the instantaneous surface (z < −η) there is no fluid: all zero. A `Ramp` T raises
//! every amplitude by ½(1 − cos(π t/T)) over the first T seconds (its rate enters ∂u/∂t).

pub mod dispersion;
mod kernels;
pub(crate) mod parse;
pub mod spectrum;

use std::f64::consts::PI;

use crate::math;

/// A 3-vector (north, east, down).
pub type Vec3 = [f64; 3];

/// One linear wave component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaveComponent {
    /// Amplitude a, m.
    pub amplitude: f64,
    /// Angular frequency ω, rad/s.
    pub omega: f64,
    /// Wave number k, rad/m (from the dispersion relation).
    pub k: f64,
    /// Direction β the component travels toward, rad, from x toward y.
    pub direction: f64,
    /// Phase φ, rad.
    pub phase: f64,
}

/// How the kinematics are taken above the mean surface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Stretching {
    /// Wheeler's stretching (the default).
    #[default]
    Wheeler,
    /// The z = 0 values held up to the surface.
    Vertical,
    /// The linear profiles extrapolated.
    None,
}

/// The fluid at a point: elevation above it, velocity, local acceleration ∂u/∂t and
/// dynamic pressure (zero above the surface).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Kinematics {
    /// η at the point's (x, y), m, positive up.
    pub elevation: f64,
    /// Velocity, m/s, NED.
    pub velocity: Vec3,
    /// ∂u/∂t, m/s², NED.
    pub acceleration: Vec3,
    /// Dynamic pressure, Pa.
    pub pressure: f64,
}

/// Superposed wave components in water of a depth (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Sea {
    components: Vec<WaveComponent>,
    /// (cos β, sin β) of each component.
    heading: Vec<(f64, f64)>,
    /// Each component's intrinsic frequency σ, the frequency in the frame moving with the
    /// current: ω without `CurrentInteraction`, ω − k U with it ([`Sea::doppler`]).
    intrinsic: Vec<f64>,
    /// The components as columns, with the profiles' constants, for the loops over them.
    columns: Columns,
    depth: Option<f64>,
    gravity: f64,
    density: f64,
    ramp: Option<f64>,
    stretching: Stretching,
}

impl Sea {
    /// The components (their `k` is recomputed from ω for this depth and gravity).
    pub fn new(mut components: Vec<WaveComponent>, depth: Option<f64>, gravity: f64, density: f64) -> Self {
        for c in &mut components {
            c.k = dispersion::wave_number(c.omega, gravity, depth);
        }
        let heading = components.iter().map(|c| (math::cos(c.direction), math::sin(c.direction))).collect();
        let intrinsic = components.iter().map(|c| c.omega).collect();
        let columns = Columns::default();
        let stretching = Stretching::default();
        let mut sea = Sea { components, heading, intrinsic, columns, depth, gravity, density, ramp: None, stretching };
        sea.precompute();
        sea
    }

    /// `CurrentInteraction="doppler"` on the current `surface` (north, east) at z = 0: each
    /// component keeps its absolute frequency ω (what a fixed probe records) and takes the
    /// wave number of the relation with current, (ω − k U)² = g k tanh(k d), U the current
    /// along its direction; its orbital velocities are those of the intrinsic frequency
    /// σ = ω − k U, which the current carries past a fixed point at ω. The reason when a
    /// component is blocked (an opposing current too fast for it).
    pub fn doppler(mut self, surface: [f64; 2]) -> Result<Self, String> {
        for (i, c) in self.components.iter_mut().enumerate() {
            let (cb, sb) = self.heading[i];
            let u = surface[0] * cb + surface[1] * sb;
            let Some(k) = dispersion::wave_number_with_current(c.omega, self.gravity, self.depth, u) else {
                return Err(format!(
                    "the component of ω = {} rad/s cannot travel against the current of {} m/s along its direction (wave blocking)",
                    c.omega, -u
                ));
            };
            c.k = k;
            self.intrinsic[i] = c.omega - k * u;
        }
        self.precompute();
        Ok(self)
    }

    /// `Ramp`: the amplitudes rise over the first `t` seconds.
    pub fn ramp(mut self, t: Option<f64>) -> Self {
        self.ramp = t;
        self
    }

    /// `Stretching`.
    pub fn stretching(mut self, s: Stretching) -> Self {
        self.stretching = s;
        self
    }

    /// The components.
    pub fn components(&self) -> &[WaveComponent] {
        &self.components
    }

    /// The ramp factor and its rate at `t`.
    fn ramp_at(&self, t: f64) -> (f64, f64) {
        match self.ramp {
            Some(r) if r > 0.0 && t < r => {
                let t = t.max(0.0);
                (0.5 * (1.0 - math::cos(PI * t / r)), 0.5 * PI / r * math::sin(PI * t / r))
            }
            _ => (1.0, 0.0),
        }
    }

    /// The phases' (sin θ, cos θ) of components `from..from + sin.len()` at (x, y, t),
    /// θ = ω t − k (x cos β + y sin β) + φ: the branch-free kernels where the phases are
    /// within their range (checked once for the whole call), libm's beyond.
    fn phases(&self, x: f64, y: f64, t: f64, from: usize, sin: &mut [f64], cos: &mut [f64]) {
        let c = &self.columns;
        let to = from + sin.len();
        let reach = c.omega_max * t.abs() + c.k_max * (x.abs() + y.abs()) + 2.0 * PI;
        let cols = c.omega[from..to]
            .iter()
            .zip(&c.k[from..to])
            .zip(&c.cos_dir[from..to])
            .zip(&c.sin_dir[from..to])
            .zip(&c.phase[from..to])
            .zip(sin.iter_mut().zip(cos.iter_mut()));
        if reach < kernels::SIN_COS_LIMIT {
            for (((((w, k), cb), sb), phi), (s, co)) in cols {
                (*s, *co) = kernels::sin_cos(w * t - k * (x * cb + y * sb) + phi);
            }
        } else {
            for (((((w, k), cb), sb), phi), (s, co)) in cols {
                (*s, *co) = math::sin_cos(w * t - k * (x * cb + y * sb) + phi);
            }
        }
    }

    /// Σ a cos θ over components `from..` in chunks of [`CHUNK`], each chunk's (sin, cos)
    /// kept in `keep` while it has room.
    fn elevation_sum(&self, x: f64, y: f64, t: f64, keep: &mut [(f64, f64)]) -> f64 {
        let n = self.components.len();
        let mut sum = 0.0;
        let (mut sin, mut cos) = ([0.0; CHUNK], [0.0; CHUNK]);
        for from in (0..n).step_by(CHUNK) {
            let len = CHUNK.min(n - from);
            self.phases(x, y, t, from, &mut sin[..len], &mut cos[..len]);
            for j in 0..len {
                sum += self.columns.amplitude[from + j] * cos[j];
                if let Some(slot) = keep.get_mut(from + j) {
                    *slot = (sin[j], cos[j]);
                }
            }
        }
        sum
    }

    /// η at (x, y, t), m, positive up.
    pub fn elevation(&self, x: f64, y: f64, t: f64) -> f64 {
        let (r, _) = self.ramp_at(t);
        r * self.elevation_sum(x, y, t, &mut [])
    }

    /// The depth the profiles are evaluated at for a point at `z` under elevation `eta`.
    fn profile_depth(&self, z: f64, eta: f64) -> f64 {
        match self.stretching {
            Stretching::Wheeler => match self.depth {
                Some(d) => d * (z + eta) / (d + eta),
                None => z + eta,
            },
            Stretching::Vertical => z.max(0.0),
            Stretching::None => z,
        }
    }

    /// The fluid's kinematics at `p` and time `t` (waves only; the current is the
    /// `Environment`'s).
    ///
    /// Two passes over the components: the elevation (Wheeler's stretching needs it), then
    /// the profiles at the stretched depth. The first pass keeps each phase's sine and
    /// cosine (on the stack, for the first [`PHASE_BUFFER`] components) for the second, so a
    /// component costs one `sincos`, one `exp` and a division, in loops the compiler runs on
    /// several components at once ([`kernels`]).
    pub fn kinematics(&self, p: Vec3, t: f64) -> Kinematics {
        let [x, y, z] = p;
        let mut phases = [(0.0f64, 0.0f64); PHASE_BUFFER];
        let kept = self.components.len().min(PHASE_BUFFER);
        let (r, _) = self.ramp_at(t);
        let eta = r * self.elevation_sum(x, y, t, &mut phases[..kept]);
        let below_bed = self.depth.is_some_and(|d| z > d);
        if z < -eta || below_bed {
            return Kinematics { elevation: eta, ..Kinematics::default() };
        }
        self.linear_with(x, y, self.profile_depth(z, eta), t, eta, &phases[..kept])
    }

    /// The linear profiles' sum at (x, y), profile depth `s`, time `t`, with the elevation
    /// `eta` there: no clipping at the surface.
    #[cfg(test)]
    fn linear(&self, x: f64, y: f64, s: f64, t: f64, eta: f64) -> Kinematics {
        self.linear_with(x, y, s, t, eta, &[])
    }

    /// [`Sea::linear`] with the (sin θ, cos θ) of the first components known. Each chunk's
    /// terms are computed side by side, then summed in order.
    fn linear_with(&self, x: f64, y: f64, s: f64, t: f64, eta: f64, known: &[(f64, f64)]) -> Kinematics {
        let c = &self.columns;
        let n = self.components.len();
        let mut sums = [0.0f64; 7];
        let (mut sin, mut cos) = ([0.0; CHUNK], [0.0; CHUNK]);
        let mut terms = [[0.0f64; CHUNK]; 5];
        for from in (0..n).step_by(CHUNK) {
            let len = CHUNK.min(n - from);
            if from + len <= known.len() {
                for j in 0..len {
                    (sin[j], cos[j]) = known[from + j];
                }
            } else {
                self.phases(x, y, t, from, &mut sin[..len], &mut cos[..len]);
            }
            let [uh, wd, duh, dwd, pr] = &mut terms;
            for j in 0..len {
                let i = from + j;
                // F_c, F_s, F_p: e^{−ks} and e^{−k(2d−s)} = e^{−2kd}/e^{−ks} (0 in deep water),
                // over 1 ∓ e^{−2kd} (1 in deep water).
                let e1 = kernels::exp(-c.k[i] * s);
                let e2 = if e1 > 0.0 { c.e2d[i] / e1 } else { 0.0 };
                let (fc, fs, fp) = ((e1 + e2) * c.inv_minus[i], (e1 - e2) * c.inv_minus[i], (e1 + e2) * c.inv_plus[i]);
                let (aw, w) = (c.velocity[i], c.omega[i]);
                uh[j] = aw * fc * cos[j];
                wd[j] = aw * fs * sin[j];
                duh[j] = -aw * w * fc * sin[j];
                dwd[j] = aw * w * fs * cos[j];
                pr[j] = c.pressure[i] * fp * cos[j];
            }
            for j in 0..len {
                let (cb, sb) = (c.cos_dir[from + j], c.sin_dir[from + j]);
                sums[0] += uh[j] * cb;
                sums[1] += uh[j] * sb;
                sums[2] += wd[j];
                sums[3] += duh[j] * cb;
                sums[4] += duh[j] * sb;
                sums[5] += dwd[j];
                sums[6] += pr[j];
            }
        }
        let (r, dr) = self.ramp_at(t);
        let mut out = Kinematics { elevation: eta, ..Kinematics::default() };
        for a in 0..3 {
            out.velocity[a] = r * sums[a];
            out.acceleration[a] = r * sums[3 + a] + dr * sums[a];
        }
        out.pressure = r * sums[6];
        out
    }

    /// The components as columns, with the profiles' constants.
    fn precompute(&mut self) {
        let comps = &self.components;
        let col = |f: &dyn Fn(usize) -> f64| (0..comps.len()).map(f).collect::<Vec<f64>>();
        let e2d = col(&|i| self.depth.map_or(0.0, |d| math::exp(-2.0 * comps[i].k * d)));
        self.columns = Columns {
            omega: col(&|i| comps[i].omega),
            k: col(&|i| comps[i].k),
            cos_dir: col(&|i| self.heading[i].0),
            sin_dir: col(&|i| self.heading[i].1),
            phase: col(&|i| comps[i].phase),
            amplitude: col(&|i| comps[i].amplitude),
            velocity: col(&|i| comps[i].amplitude * self.intrinsic[i]),
            pressure: col(&|i| self.density * self.gravity * comps[i].amplitude),
            inv_minus: e2d.iter().map(|e| 1.0 / (1.0 - e)).collect(),
            inv_plus: e2d.iter().map(|e| 1.0 / (1.0 + e)).collect(),
            e2d,
            omega_max: comps.iter().map(|c| c.omega.abs()).fold(0.0, f64::max),
            k_max: comps.iter().map(|c| c.k.abs()).fold(0.0, f64::max),
        };
    }
}

/// The components the loops take at a time.
const CHUNK: usize = 64;

/// Components whose phases [`Sea::kinematics`] keeps between its passes.
pub const PHASE_BUFFER: usize = 256;

/// The components as columns: ω, k, cos β, sin β, φ, a; a σ (the velocity amplitude), ρ g a
/// (the pressure's); e^{−2kd}, 1/(1 − e^{−2kd}), 1/(1 + e^{−2kd}) (0, 1, 1 in deep water);
/// the largest ω and k, which bound the phases.
#[derive(Clone, Debug, Default, PartialEq)]
struct Columns {
    omega: Vec<f64>,
    k: Vec<f64>,
    cos_dir: Vec<f64>,
    sin_dir: Vec<f64>,
    phase: Vec<f64>,
    amplitude: Vec<f64>,
    velocity: Vec<f64>,
    pressure: Vec<f64>,
    e2d: Vec<f64>,
    inv_minus: Vec<f64>,
    inv_plus: Vec<f64>,
    omega_max: f64,
    k_max: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.80665;
    const RHO: f64 = 1025.0;

    fn component(amplitude: f64, period: f64, direction_deg: f64, phase: f64) -> WaveComponent {
        let omega = 2.0 * PI / period;
        WaveComponent { amplitude, omega, k: 0.0, direction: direction_deg.to_radians(), phase }
    }

    /// Two components of different directions, in 40 m of water and in deep water.
    fn seas() -> Vec<Sea> {
        let c = vec![component(0.8, 9.0, 20.0, 0.3), component(0.5, 6.0, -45.0, 1.9)];
        vec![
            Sea::new(c.clone(), Some(40.0), G, RHO).stretching(Stretching::None),
            Sea::new(c, None, G, RHO).stretching(Stretching::None),
        ]
    }

    /// Central differences of the velocity field: ∇·u = 0 and ∇×u = 0 at points below the
    /// troughs, and ∂u/∂t equals the acceleration.
    #[test]
    fn the_field_is_divergence_free_irrotational_and_its_acceleration_is_du_dt() {
        let h = 1e-4;
        for sea in seas() {
            for p in [[3.0, -2.0, 4.0], [10.0, 7.0, 15.0], [-5.0, 1.0, 30.0]] {
                let t = 12.3;
                let u = |q: Vec3, t: f64| sea.kinematics(q, t).velocity;
                let d = |axis: usize| {
                    let (mut a, mut b) = (p, p);
                    a[axis] += h;
                    b[axis] -= h;
                    let (ua, ub) = (u(a, t), u(b, t));
                    [0, 1, 2].map(|c| (ua[c] - ub[c]) / (2.0 * h))
                };
                let (dx, dy, dz) = (d(0), d(1), d(2));
                let scale = 1.0; // m/s per m: the gradients are of order a ω k ≈ 0.1
                assert!((dx[0] + dy[1] + dz[2]).abs() < 1e-8 * scale, "div at {p:?}");
                assert!((dy[2] - dz[1]).abs() < 1e-8 && (dz[0] - dx[2]).abs() < 1e-8 && (dx[1] - dy[0]).abs() < 1e-8);
                let (ua, ub) = (u(p, t + h), u(p, t - h));
                let acc = sea.kinematics(p, t).acceleration;
                for c in 0..3 {
                    assert!(((ua[c] - ub[c]) / (2.0 * h) - acc[c]).abs() < 1e-8, "∂u/∂t at {p:?}");
                }
            }
        }
    }

    /// The linearised surface conditions at z = 0: ∂η/∂t is the upward velocity, and the
    /// dynamic pressure is ρ g η; at the seabed the vertical velocity vanishes.
    #[test]
    fn the_surface_and_seabed_conditions_hold() {
        let h = 1e-5;
        for sea in seas() {
            for (x, y, t) in [(0.0, 0.0, 0.0), (4.0, -3.0, 7.7), (20.0, 11.0, 31.4)] {
                // The linear profiles at z = 0, whether or not it is under water now.
                let k = sea.linear(x, y, 0.0, t, sea.elevation(x, y, t));
                let deta = (sea.elevation(x, y, t + h) - sea.elevation(x, y, t - h)) / (2.0 * h);
                assert!((deta + k.velocity[2]).abs() < 1e-8, "kinematic condition: {deta} against {}", -k.velocity[2]);
                assert!((k.pressure - RHO * G * k.elevation).abs() < 1e-9 * RHO * G, "dynamic condition");
                if let Some(d) = sea.depth {
                    assert!(sea.kinematics([x, y, d], t).velocity[2].abs() < 1e-15, "no flow through the seabed");
                }
            }
        }
    }

    /// Deep water, one component: the particles move on circles of radius a e^{−kz} at the
    /// speed a ω e^{−kz}, and the wave number is ω²/g.
    #[test]
    fn deep_water_orbits_are_circles_decaying_with_depth() {
        let sea = Sea::new(vec![component(1.5, 10.0, 30.0, 0.0)], None, G, RHO).stretching(Stretching::None);
        let c = sea.components()[0];
        assert_eq!(c.k, c.omega * c.omega / G);
        for z in [0.0, 5.0, 20.0, 60.0] {
            for t in [0.0, 1.3, 4.7] {
                let v = sea.linear(2.0, 1.0, z, t, 0.0).velocity;
                let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                let expected = c.amplitude * c.omega * (-c.k * z).exp();
                assert!((speed / expected - 1.0).abs() < 1e-12, "z {z}: {speed} against {expected}");
                // The horizontal velocity points along the direction of travel (or against it).
                assert!((v[1] * c.direction.cos() - v[0] * c.direction.sin()).abs() < 1e-12);
            }
        }
    }

    /// Wheeler's stretching gives the crest the values of z = 0, nothing lives above the
    /// surface, `vertical` holds the z = 0 values above the mean surface, and the ramp
    /// raises the amplitudes by ½(1 − cos(π t/T)).
    #[test]
    fn stretching_the_surface_and_the_ramp() {
        let c = vec![component(2.0, 8.0, 0.0, 0.0)];
        let linear = Sea::new(c.clone(), Some(30.0), G, RHO).stretching(Stretching::None);
        let wheeler = Sea::new(c.clone(), Some(30.0), G, RHO);
        let vertical = Sea::new(c.clone(), Some(30.0), G, RHO).stretching(Stretching::Vertical);
        let t = 0.0; // a crest at x = 0: η = 2
        let eta = wheeler.elevation(0.0, 0.0, t);
        assert_eq!(eta, 2.0);
        let at_crest = wheeler.kinematics([0.0, 0.0, -eta], t);
        let at_zero = linear.kinematics([0.0, 0.0, 0.0], t);
        assert_eq!((at_crest.velocity, at_crest.pressure), (at_zero.velocity, at_zero.pressure));
        assert_eq!(vertical.kinematics([0.0, 0.0, -1.0], t).velocity, at_zero.velocity);
        // Above the surface: no fluid.
        let above = wheeler.kinematics([0.0, 0.0, -eta - 0.01], t);
        assert_eq!((above.velocity, above.acceleration, above.pressure), ([0.0; 3], [0.0; 3], 0.0));
        // The seabed stays where it is under Wheeler's map.
        assert!(wheeler.kinematics([0.0, 0.0, 30.0], t).velocity[2].abs() < 1e-15);
        // The ramp.
        let ramped = Sea::new(c, Some(30.0), G, RHO).ramp(Some(20.0));
        assert_eq!(ramped.elevation(0.0, 0.0, 0.0), 0.0);
        assert!((ramped.elevation(0.0, 0.0, 10.0) - 0.5 * linear.elevation(0.0, 0.0, 10.0)).abs() < 1e-12);
        assert_eq!(ramped.elevation(0.0, 0.0, 24.0), linear.elevation(0.0, 0.0, 24.0));
    }

    /// With the Doppler shift, a component in deep water is the current-free wave seen from
    /// a frame moving with the current: its velocity at (x + U t, t) relative to the current
    /// is the current-free field of σ at x, and the field stays divergence-free.
    #[test]
    fn the_doppler_shifted_field_is_the_intrinsic_wave_carried_by_the_current() {
        let u = [0.6, -0.2];
        let c = component(1.0, 8.0, 30.0, 0.4);
        let shifted = Sea::new(vec![c], None, G, RHO).stretching(Stretching::None).doppler(u).unwrap();
        let k = shifted.components()[0].k;
        let sigma = shifted.intrinsic[0];
        let along = u[0] * 30f64.to_radians().cos() + u[1] * 30f64.to_radians().sin();
        assert!((sigma * sigma / (G * k) - 1.0).abs() < 1e-13 && (c.omega - k * along - sigma).abs() < 1e-14);
        // The same wave at rest in the water: frequency σ (its k is then σ²/g = k).
        let intrinsic = Sea::new(vec![WaveComponent { omega: sigma, ..c }], None, G, RHO).stretching(Stretching::None);
        assert!((intrinsic.components()[0].k / k - 1.0).abs() < 1e-13);
        for t in [0.0, 3.3, 17.0] {
            let p = [2.0, -1.0, 3.0];
            let moved = [p[0] + u[0] * t, p[1] + u[1] * t, p[2]];
            let (a, b) = (shifted.kinematics(moved, t), intrinsic.kinematics(p, t));
            for ax in 0..3 {
                assert!(
                    (a.velocity[ax] - b.velocity[ax]).abs() < 1e-12,
                    "t {t}: {:?} against {:?}",
                    a.velocity,
                    b.velocity
                );
            }
            assert!((a.elevation - b.elevation).abs() < 1e-12);
        }
        // Blocking at g/(4ω) = 3.12 m/s against the waves: 2.60 m/s passes, 3.46 m/s blocks.
        assert!(Sea::new(vec![c], None, G, RHO).doppler([-3.0, 0.0]).is_ok());
        assert!(Sea::new(vec![c], None, G, RHO).doppler([-4.0, 0.0]).is_err());
    }

    /// The phases kept between the passes (and computed again past [`PHASE_BUFFER`]) give
    /// the kinematics of the profiles summed term by term, to the bit.
    #[test]
    fn the_kept_phases_are_the_phases() {
        let c: Vec<WaveComponent> = (0..300)
            .map(|i| component(0.01 + 0.001 * i as f64, 4.0 + 0.05 * i as f64, 3.0 * i as f64, 0.1 * i as f64))
            .collect();
        for depth in [Some(35.0), None] {
            let sea = Sea::new(c.clone(), depth, G, RHO);
            for (p, t) in [([3.0, 1.0, 2.0], 4.5), ([-20.0, 7.0, 12.0], 31.0)] {
                let eta = sea.elevation(p[0], p[1], t);
                let k = sea.kinematics(p, t);
                assert_eq!(k, sea.linear(p[0], p[1], sea.profile_depth(p[2], eta), t, eta));
                assert!(k.velocity[0] != 0.0);
            }
        }
    }
}
