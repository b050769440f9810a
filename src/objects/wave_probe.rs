//! `WaveProbe`: the sea at a point, so that observers record it like anything else.
//!
//! ```text
//!   <Lib LibName="base" SimObject="WaveProbe" Name="P" Position="0,0,5"/>  fixed point
//!   <Lib LibName="base" SimObject="WaveProbe" Name="P"/>                   input Position(3)
//!   outputs  Elevation(1)     η at the point's (x, y), m, positive up
//!            Velocity(3)      waves + current, m/s, NED (zero above the surface)
//!            Acceleration(3)  the waves' ∂u/∂t, m/s² (the current is steady)
//!            Pressure(1)      the waves' dynamic pressure, Pa
//! ```
//!
//! No states. The kinematics are the `Environment`'s ([`crate::objects::sea::Sea`]).

use super::environment::Environment;
use super::params::ParamReader;
use super::{Eval, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};

/// The sea at a fixed or a moving point (see the module documentation).
#[derive(Clone, Debug)]
pub struct WaveProbe {
    sig: Signature,
    position: Option<[f64; 3]>,
    env: Environment,
}

impl WaveProbe {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "WaveProbe";

    /// A probe at the fixed `position`, or (None) at its `Position` input, in `env`.
    pub fn new(name: impl Into<String>, position: Option<[f64; 3]>, env: &Environment) -> Self {
        let inputs = if position.is_some() { Vec::new() } else { vec![PortSpec::new("Position", 3)] };
        let outputs = [("Elevation", 1), ("Velocity", 3), ("Acceleration", 3), ("Pressure", 1)]
            .iter()
            .map(|&(n, w)| PortSpec::new(n, w))
            .collect();
        let sig = Signature { name: name.into(), states: Vec::new(), inputs, outputs };
        WaveProbe { sig, position, env: env.clone() }
    }

    /// From a `<Lib SimObject="WaveProbe">` element.
    pub fn from_config(cfg: &ObjectConfig, env: &Environment) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let p = r.vec_or("Position", &[f64::NAN; 3]);
        let position = (!p[0].is_nan()).then(|| [p[0], p[1], p[2]]);
        r.finish(false)?;
        Ok(WaveProbe::new(&cfg.name, position, env))
    }
}

impl SimObject for WaveProbe {
    fn signature(&self) -> &Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        Self::TYPE_NAME
    }

    fn ode(&self, _: &Eval<'_>, _: &mut [f64]) {}

    fn shape(&self) -> Option<crate::geometry::ObjectShape> {
        use crate::geometry::{Local, ObjectShape};
        let position = match self.position {
            Some(p) => p.map(Local::Fixed),
            None => [0, 1, 2].map(|component| Local::Input { port: 0, component }),
        };
        Some(ObjectShape::Point { position, radius: 0.25 })
    }

    fn output(&self, port: usize, e: &Eval<'_>, y: &mut [f64]) {
        let p = self.position.unwrap_or_else(|| {
            let u = e.u.port(0);
            [u[0], u[1], u[2]]
        });
        let k = self.env.sea().map(|s| s.kinematics(p, e.t)).unwrap_or_default();
        let in_water = p[2] >= -k.elevation;
        match port {
            0 => y[0] = k.elevation,
            1 => {
                let (current, _) = if in_water { self.env.current_at(p[2]) } else { ([0.0; 3], [0.0; 3]) };
                for a in 0..3 {
                    y[a] = k.velocity[a] + current[a];
                }
            }
            2 => y.copy_from_slice(&k.acceleration),
            _ => y[0] = k.pressure,
        }
    }

    fn output_feedthrough(&self, _: usize) -> bool {
        self.position.is_none()
    }
}
