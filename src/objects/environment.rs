//! `Environment`: the sea every marine object lives in, one per model.
//!
//! ```text
//!   <Lib LibName="base" SimObject="Environment" Name="Sea" WaterDensity="1025"
//!        Gravity="9.80665" Depth="50" SeabedStiffness="3e6" SeabedDamping="3e5"
//!        Current="0: 1.0,0,0; 50: 0.2,0,0"/>
//! ```
//!
//! North-East-Down as in FhSim: z is positive downward, z = 0 is the still-water surface,
//! the seabed (when `Depth` is given) is the plane z = Depth. `Current` is either one vector
//! (uniform) or a depth profile `z0: vx,vy,vz; z1: …` with strictly increasing depths,
//! interpolated linearly between them and held constant above the first and below the last.
//! The seabed constants are MoorDyn's `kBot`/`cBot` (pressure per metre of penetration and
//! per metre per second, applied over a node's contact area; MoorDyn's defaults, 3e6 Pa/m and
//! 3e5 Pa·s/m, from its `MoorDyn2.cpp` option table). The environment carries no state: the
//! model reads it when it builds the objects (a model without one gets [`Environment::default`]).

use std::sync::Arc;

use super::params::ParamReader;
use super::sea::{Sea, Stretching};
use super::ParamError;
use crate::config::{DataFiles, InputError, ObjectConfig};
/// A 3-vector (north, east, down).
pub type Vec3 = [f64; 3];

/// Standard gravity, m/s² (CGPM 1901; the `Gravity` default).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The sea: density, gravity, seabed and current (see the module documentation).
///
/// ```
/// use fhsim::objects::environment::Environment;
/// let env = Environment::default().depth(50.0).current_profile(vec![(0.0, [1.0, 0.0, 0.0]), (50.0, [0.0; 3])]);
/// assert_eq!(env.current_at(25.0).0, [0.5, 0.0, 0.0]);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    /// `WaterDensity`, kg/m³.
    pub water_density: f64,
    /// `Gravity`, m/s², along +z.
    pub gravity: f64,
    /// `Depth`: the seabed at z = depth (none: no seabed).
    pub depth: Option<f64>,
    /// `SeabedStiffness`, Pa/m (per unit contact area).
    pub seabed_stiffness: f64,
    /// `SeabedDamping`, Pa·s/m (per unit contact area).
    pub seabed_damping: f64,
    /// The current profile: (depth, velocity) by increasing depth; empty for still water.
    current: Vec<(f64, Vec3)>,
    /// The waves (`<Waves>` children), none in calm water.
    waves: Option<Arc<Sea>>,
}

impl Default for Environment {
    /// Sea water (1025 kg/m³), standard gravity, no seabed, still water.
    fn default() -> Self {
        Environment {
            water_density: 1025.0,
            gravity: STANDARD_GRAVITY,
            depth: None,
            seabed_stiffness: 3e6,
            seabed_damping: 3e5,
            current: Vec::new(),
            waves: None,
        }
    }
}

impl Environment {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "Environment";

    /// `Depth`: a seabed at z = `depth`.
    pub fn depth(mut self, depth: f64) -> Self {
        self.depth = Some(depth);
        self
    }
    /// `Gravity`, m/s².
    pub fn gravity(mut self, g: f64) -> Self {
        self.gravity = g;
        self
    }
    /// `WaterDensity`, kg/m³.
    pub fn water_density(mut self, rho: f64) -> Self {
        self.water_density = rho;
        self
    }
    /// `SeabedStiffness` (Pa/m) and `SeabedDamping` (Pa·s/m).
    pub fn seabed(mut self, stiffness: f64, damping: f64) -> Self {
        self.seabed_stiffness = stiffness;
        self.seabed_damping = damping;
        self
    }
    /// A uniform `Current`, m/s.
    pub fn current(mut self, v: Vec3) -> Self {
        self.current = vec![(0.0, v)];
        self
    }
    /// A `Current` depth profile: (depth, velocity) pairs by strictly increasing depth.
    pub fn current_profile(mut self, profile: Vec<(f64, Vec3)>) -> Self {
        self.current = profile;
        self
    }

    /// Whether there is any current at all (objects skip its terms in still water).
    pub fn has_current(&self) -> bool {
        self.current.iter().any(|(_, v)| v.iter().any(|&c| c != 0.0))
    }

    /// The waves.
    pub fn waves(mut self, sea: Sea) -> Self {
        self.waves = Some(Arc::new(sea));
        self
    }

    /// The same water without its waves (what a still-water computation reads).
    pub(crate) fn without_waves(&self) -> Environment {
        Environment { waves: None, ..self.clone() }
    }

    /// The sea's waves, if any.
    pub fn sea(&self) -> Option<&Sea> {
        self.waves.as_deref()
    }

    /// Whether the current changes with depth (a profile of more than one point).
    pub fn current_varies_with_depth(&self) -> bool {
        self.current.len() > 1
    }

    /// The current at depth `z` and its derivative d(current)/dz (zero outside the profile
    /// and for a uniform current; at a profile depth, the slope of the segment below it).
    pub fn current_at(&self, z: f64) -> (Vec3, Vec3) {
        let c = &self.current;
        match c.len() {
            0 => ([0.0; 3], [0.0; 3]),
            1 => (c[0].1, [0.0; 3]),
            _ if z < c[0].0 => (c[0].1, [0.0; 3]),
            _ if z >= c[c.len() - 1].0 => (c[c.len() - 1].1, [0.0; 3]),
            _ => {
                let k = c.partition_point(|(zk, _)| *zk <= z) - 1;
                let ((z0, v0), (z1, v1)) = (c[k], c[k + 1]);
                let s = (z - z0) / (z1 - z0);
                let mut v = [0.0; 3];
                let mut dv = [0.0; 3];
                for a in 0..3 {
                    v[a] = v0[a] + s * (v1[a] - v0[a]);
                    dv[a] = (v1[a] - v0[a]) / (z1 - z0);
                }
                (v, dv)
            }
        }
    }

    /// The parameter values this environment rejects.
    pub fn check(&self) -> Vec<ParamError> {
        let mut e = Vec::new();
        ParamError::positive(&mut e, "WaterDensity", self.water_density);
        ParamError::finite(&mut e, "Gravity", [self.gravity]);
        if let Some(d) = self.depth {
            ParamError::positive(&mut e, "Depth", d);
        }
        ParamError::non_negative(&mut e, "SeabedStiffness", self.seabed_stiffness);
        ParamError::non_negative(&mut e, "SeabedDamping", self.seabed_damping);
        if self.current.windows(2).any(|w| w[1].0 <= w[0].0 || w[1].0.is_nan()) {
            e.push(ParamError::new("Current", "the depths of a 'Current' profile must increase strictly"));
        }
        e
    }

    /// From a `<Lib SimObject="Environment">` element without data files.
    pub fn from_config(cfg: &ObjectConfig) -> Result<Self, Vec<InputError>> {
        Environment::from_config_with(cfg, &DataFiles::default())
    }

    /// From a `<Lib SimObject="Environment">` element, with the text of the files its
    /// `<Waves Type="components" File>` name.
    pub fn from_config_with(cfg: &ObjectConfig, files: &DataFiles) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let d = Environment::default();
        let mut env = Environment {
            water_density: r.f64_or("WaterDensity", d.water_density),
            gravity: r.f64_or("Gravity", d.gravity),
            depth: r.f64_opt("Depth"),
            seabed_stiffness: r.f64_or("SeabedStiffness", d.seabed_stiffness),
            seabed_damping: r.f64_or("SeabedDamping", d.seabed_damping),
            current: Vec::new(),
            waves: None,
        };
        let ramp = r.f64_opt("Ramp");
        let stretching = r.text("Stretching").map(|a| (a.value.trim().to_ascii_lowercase(), a.value_span));
        let stretching_given = stretching.is_some();
        let stretching = match stretching.as_ref().map(|(s, span)| (s.as_str(), *span)) {
            None | Some(("wheeler", _)) => Stretching::Wheeler,
            Some(("vertical", _)) => Stretching::Vertical,
            Some(("none", _)) => Stretching::None,
            Some((other, span)) => {
                r.error(span, format!("parameter 'Stretching': unknown '{other}'; valid: wheeler, vertical, none"));
                Stretching::Wheeler
            }
        };
        let interaction = r.text("CurrentInteraction").map(|a| (a.value.trim().to_ascii_lowercase(), a.value_span));
        let doppler = match interaction.as_ref().map(|(s, span)| (s.as_str(), *span)) {
            None | Some(("none", _)) => false,
            Some(("doppler", _)) => true,
            Some((other, span)) => {
                r.error(span, format!("parameter 'CurrentInteraction': unknown '{other}'; valid: none, doppler"));
                false
            }
        };
        if let Some(t) = ramp.filter(|t| *t < 0.0) {
            r.error(r.object().span, format!("parameter 'Ramp' must be ≥ 0, got {t}"));
        }
        let mut components = Vec::new();
        let mut child_errors = Vec::new();
        for el in &cfg.children {
            if el.name != "Waves" {
                let msg = format!(
                    "object '{}' (Environment): unexpected child element <{}>; valid: Waves",
                    cfg.name, el.name
                );
                child_errors.push(InputError::new(el.span, msg));
                continue;
            }
            match super::sea::parse::waves(cfg, el, files) {
                Ok(mut c) => components.append(&mut c),
                Err(mut e) => child_errors.append(&mut e),
            }
        }
        if cfg.children.is_empty() && (ramp.is_some() || stretching_given || interaction.is_some()) {
            r.error(
                r.object().span,
                "'Ramp', 'Stretching' and 'CurrentInteraction' act on waves: add <Waves> to this Environment",
            );
        }
        if let Some(a) = r.text("Current") {
            match parse_current(&a.value) {
                Ok(c) => env.current = c,
                Err(msg) => {
                    let span = a.value_span;
                    r.error(span, format!("parameter 'Current': {msg}"));
                    r.mark_unreadable("Current");
                }
            }
        }
        if !cfg.children.is_empty() {
            let sea = Sea::new(components, env.depth, env.gravity, env.water_density).ramp(ramp).stretching(stretching);
            let sea = if doppler {
                let (u, _) = env.current_at(0.0);
                sea.doppler([u[0], u[1]]).unwrap_or_else(|why| {
                    r.error(r.object().span, format!("CurrentInteraction=\"doppler\": {why}"));
                    Sea::new(Vec::new(), env.depth, env.gravity, env.water_density)
                })
            } else {
                sea
            };
            env.waves = Some(Arc::new(sea));
        }
        for e in env.check() {
            r.param_error(e);
        }
        match r.finish(true) {
            Ok(()) if child_errors.is_empty() => Ok(env),
            Ok(()) => Err(child_errors),
            Err(mut e) => {
                e.append(&mut child_errors);
                Err(e)
            }
        }
    }
}

/// `vx,vy,vz` or `z0: vx,vy,vz; z1: …`.
fn parse_current(text: &str) -> Result<Vec<(f64, Vec3)>, String> {
    let vector = |s: &str| -> Result<Vec3, String> {
        let v: Result<Vec<f64>, _> = s.split(',').map(|c| c.trim().parse::<f64>()).collect();
        match v {
            Ok(v) if v.len() == 3 && v.iter().all(|c| c.is_finite()) => Ok([v[0], v[1], v[2]]),
            _ => Err(format!("'{}' is not a vector of 3 numbers", s.trim())),
        }
    };
    if !text.contains(':') {
        return Ok(vec![(0.0, vector(text)?)]);
    }
    text.split(';')
        .filter(|s| !s.trim().is_empty())
        .map(|entry| {
            let (z, v) = entry.split_once(':').ok_or_else(|| format!("'{}' is not 'depth: vx,vy,vz'", entry.trim()))?;
            let z = z.trim().parse::<f64>().ok().filter(|z| z.is_finite());
            let z = z.ok_or_else(|| format!("'{}' does not start with a depth", entry.trim()))?;
            Ok((z, vector(v)?))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::testing::object_config;

    fn env(params: &[(&str, &str)]) -> Result<Environment, Vec<InputError>> {
        Environment::from_config(&object_config(Environment::TYPE_NAME, "Sea", params))
    }

    #[test]
    fn profile_interpolates_linearly_and_holds_outside() {
        let e = env(&[("Current", "10: 1,0,0; 30: 0,2,0"), ("Depth", "40")]).unwrap();
        assert_eq!(e.current_at(0.0), ([1.0, 0.0, 0.0], [0.0; 3]));
        assert_eq!(e.current_at(20.0), ([0.5, 1.0, 0.0], [-0.05, 0.1, 0.0]));
        assert_eq!(e.current_at(35.0).0, [0.0, 2.0, 0.0]);
        assert_eq!(e.depth, Some(40.0));
        let u = env(&[("Current", "0.3, -0.1, 0")]).unwrap();
        assert_eq!(u.current_at(17.0), ([0.3, -0.1, 0.0], [0.0; 3]));
        assert_eq!(env(&[]).unwrap(), Environment::default());
        assert_eq!(Environment::default().gravity, 9.80665);
    }

    #[test]
    fn bad_values_are_reported_at_their_parameter() {
        let msg = |p: &[(&str, &str)]| env(p).unwrap_err()[0].message.clone();
        assert!(msg(&[("Current", "1,2")]).contains("'1,2' is not a vector of 3 numbers"));
        assert!(msg(&[("Current", "10: 1,0,0; 5: 0,0,0")]).contains("must increase strictly"));
        assert!(msg(&[("Depth", "-3")]).contains("'Depth' must be > 0"));
        assert!(msg(&[("WaterDensity", "0")]).contains("'WaterDensity' must be > 0"));
        assert!(msg(&[("Densiti", "3")]).contains("unknown parameter 'Densiti'"));
    }
}
