//! `Body/Mass`: a point mass in the North-East-Down frame (gravity along +z).
//!
//! ```text
//!   states  Pos(3), Vel(3)        x = [px, py, pz, vx, vy, vz]
//!   input   Force(3)
//!   outputs Pos, Vel
//!   dPos/dt = Vel,   dVel/dt = Force/m + (0, 0, g)
//! ```
//!
//! Parameter: `Mass` (required, > 0); gravity is the model `Environment`'s. `Pos` has no default initial
//! value (an `<InitialCondition>` must give it); `Vel` starts at rest.

use super::params::ParamReader;
use super::{Analytical, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

use super::environment::Environment;
pub use super::environment::STANDARD_GRAVITY;

/// A point mass (see the module documentation).
///
/// ```
/// use fhsim::objects::mass::Mass;
/// let m = Mass::new("M1").mass(10.0);
/// assert_eq!(m.mass_value(), 10.0);
/// ```
#[derive(Clone, Debug)]
pub struct Mass {
    sig: Signature,
    mass: f64,
    gravity: f64,
}

impl Mass {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "Body/Mass";

    /// A mass of 1 kg under standard gravity; set the parameters with the methods below.
    pub fn new(name: impl Into<String>) -> Self {
        Mass {
            sig: Signature {
                name: name.into(),
                states: vec![PortSpec::new("Pos", 3), PortSpec::new("Vel", 3)],
                inputs: vec![PortSpec::new("Force", 3)],
                outputs: vec![PortSpec::new("Pos", 3), PortSpec::new("Vel", 3)],
            },
            mass: 1.0,
            gravity: STANDARD_GRAVITY,
        }
    }

    /// `Mass`, kg (> 0).
    pub fn mass(mut self, mass: f64) -> Self {
        self.mass = mass;
        self
    }

    /// Gravity, m/s² along +z (down); from the XML, the `Environment`'s `Gravity`.
    pub fn gravity(mut self, gravity: f64) -> Self {
        self.gravity = gravity;
        self
    }

    /// From a `<Lib SimObject="Body/Mass">` element: the XML names of the parameters.
    pub fn from_config(cfg: &ObjectConfig, env: &Environment) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let m = Mass::new(&cfg.name).mass(r.f64_required("Mass")).gravity(env.gravity);
        r.check(&m);
        r.finish(false)?;
        Ok(m)
    }

    /// The mass, kg.
    pub fn mass_value(&self) -> f64 {
        self.mass
    }

    /// The gravity, m/s².
    pub fn gravity_value(&self) -> f64 {
        self.gravity
    }

    /// Offset of output `port`'s group in the state vector (`Pos` → 0, `Vel` → 3).
    fn output_offset(port: usize) -> usize {
        3 * port
    }
}

impl SimObject for Mass {
    fn signature(&self) -> &Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        Self::TYPE_NAME
    }

    fn check(&self) -> Vec<ParamError> {
        let mut e = Vec::new();
        ParamError::positive(&mut e, "Mass", self.mass);
        ParamError::finite(&mut e, "Gravity", [self.gravity]);
        e
    }

    fn default_initial_state(&self, group: usize, x0: &mut [f64]) -> bool {
        x0.fill(0.0);
        group == 1
    }

    fn shape(&self) -> Option<crate::geometry::ObjectShape> {
        use crate::geometry::{Local, ObjectShape};
        // A point mass has no size: a sphere of 0.1 m marks it.
        Some(ObjectShape::Point { position: [0, 1, 2].map(Local::State), radius: 0.1 })
    }

    fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
        let force = e.u.port(0);
        dxdt[..3].copy_from_slice(&e.x[3..6]);
        for a in 0..3 {
            dxdt[3 + a] = force[a] / self.mass;
        }
        dxdt[5] += self.gravity;
    }

    fn output(&self, port: usize, e: &Eval<'_>, y: &mut [f64]) {
        let o = Self::output_offset(port);
        y.copy_from_slice(&e.x[o..o + 3]);
    }

    fn analytical(&self) -> Analytical {
        Analytical::ALL
    }

    /// Only dPos/dVel = I.
    fn jac_x_pattern(&self) -> Option<CsrPattern> {
        Some(CsrPattern::from_entries(6, 6, (0..3).map(|a| (a, 3 + a))))
    }
    fn jac_x(&self, _: &Eval<'_>, values: &mut [f64]) {
        values.fill(1.0);
    }

    /// dVel/dForce = I/m.
    fn jac_u_pattern(&self, _: usize) -> Option<CsrPattern> {
        Some(CsrPattern::from_entries(6, 3, (0..3).map(|a| (3 + a, a))))
    }
    fn jac_u(&self, _: usize, _: &Eval<'_>, values: &mut [f64]) {
        values.fill(1.0 / self.mass);
    }

    fn out_jac_x_pattern(&self, output: usize) -> Option<CsrPattern> {
        let o = Self::output_offset(output);
        Some(CsrPattern::from_entries(3, 6, (0..3).map(|a| (a, o + a))))
    }
    fn out_jac_x(&self, _: usize, _: &Eval<'_>, values: &mut [f64]) {
        values.fill(1.0);
    }

    /// The outputs are states: no feed-through.
    fn out_jac_u_pattern(&self, _: usize, _: usize) -> Option<CsrPattern> {
        Some(CsrPattern::empty(3, 3))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::testing::{check_derivatives, object_config, TestRng};
    use crate::objects::Inputs;

    fn mass(params: &[(&str, &str)]) -> Mass {
        Mass::from_config(&object_config(Mass::TYPE_NAME, "M1", params), &Environment::default()).unwrap()
    }

    #[test]
    fn constant_force_gives_f_over_m_plus_gravity() {
        let cfg = object_config(Mass::TYPE_NAME, "M1", &[("Mass", "4")]);
        let m = Mass::from_config(&cfg, &Environment::default().gravity(9.5)).unwrap();
        let x = [1.0, 2.0, 3.0, -0.5, 0.25, 2.0];
        let force = [8.0, -2.0, 6.0];
        let mut dx = [0.0; 6];
        m.ode(&Eval { t: 0.0, x: &x, u: Inputs::new(&force, &[0, 3]) }, &mut dx);
        assert_eq!(dx, [-0.5, 0.25, 2.0, 2.0, -0.5, 1.5 + 9.5]);
        let mut y = [0.0; 3];
        m.output(1, &Eval { t: 0.0, x: &x, u: Inputs::new(&force, &[0, 3]) }, &mut y);
        assert_eq!(y, [-0.5, 0.25, 2.0]);
        assert_eq!(mass(&[("Mass", "1")]).gravity_value(), STANDARD_GRAVITY);
    }

    #[test]
    fn derivatives_match_differences_with_exact_patterns() {
        let m = mass(&[("Mass", "2.5")]);
        let mut rng = TestRng::new(1);
        for _ in 0..5 {
            let x = rng.vec(6, -3.0, 3.0);
            let u = rng.vec(3, -10.0, 10.0);
            let r = check_derivatives(&m, 0.3, &x, &u);
            r.assert_exact(1e-6);
            assert_eq!(r.compared, 3 + 3 + 3 + 3);
        }
    }

    #[test]
    fn default_initial_state_requires_pos() {
        let m = mass(&[("Mass", "1")]);
        let mut x0 = [7.0; 3];
        assert!(!m.default_initial_state(0, &mut x0));
        assert!(m.default_initial_state(1, &mut x0));
        assert_eq!(x0, [0.0; 3]);
    }

    #[test]
    fn bad_parameters_are_reported() {
        let errs = |p: &[(&str, &str)]| {
            Mass::from_config(&object_config(Mass::TYPE_NAME, "M1", p), &Environment::default()).unwrap_err()
        };
        assert!(errs(&[])[0].message.contains("missing required parameter 'Mass'"));
        assert!(errs(&[("Mass", "-1")])[0].message.contains("must be > 0"));
        assert!(errs(&[("Mass", "x")])[0].message.contains("not a finite number"));
        let e = errs(&[("Mass", "1"), ("Stiffness", "3")]);
        assert!(e[0].message.contains("unknown parameter 'Stiffness'; valid parameters: Mass"));
        let e = errs(&[("Mass", "1"), ("Gravity", "9.8")]);
        assert!(e[0].message.contains("'Gravity' is set on the model's Environment object"), "{e:?}");
        let e = errs(&[("Masss", "1")]);
        assert!(e.iter().any(|e| e.message.contains("unknown parameter 'Masss'; did you mean 'Mass'?")), "{e:?}");
    }
}
