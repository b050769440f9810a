//! `Spring`: a stateless linear spring–damper between two points.
//!
//! ```text
//!   inputs  PosA, PosB, VelA, VelB (3 each)
//!   outputs ForceA (force on A), ForceB = −ForceA
//!   d = PosB − PosA, L = |d|:   ForceA = k (L − L0) d/L + c (VelB − VelA)
//! ```
//!
//! Parameters: `Stiffness` (required, ≥ 0), `Damping` (default 0, ≥ 0), `RestLength`
//! (default 0, ≥ 0). The law, its derivatives and the short-link rule (no NaN as L → 0) are
//! in `objects/link.rs`. Both outputs feed through from the inputs.

use super::link::{sub, SpringLaw};
use super::params::ParamReader;
use super::{Analytical, Eval, ParamError, PortSpec, Signature, SimObject};
use crate::config::{InputError, ObjectConfig};
use crate::linalg::CsrPattern;

/// Input ports, in declaration order.
const POS_A: usize = 0;
const POS_B: usize = 1;
const VEL_A: usize = 2;
const VEL_B: usize = 3;

/// A spring–damper between two points (see the module documentation).
///
/// ```
/// use fhsim::objects::spring::Spring;
/// let s = Spring::new("S1").stiffness(100.0).damping(2.0).rest_length(1.0);
/// assert_eq!(s.stiffness_value(), 100.0);
/// ```
#[derive(Clone, Debug)]
pub struct Spring {
    sig: Signature,
    law: SpringLaw,
}

impl Spring {
    /// The `SimObject` name in the input file.
    pub const TYPE_NAME: &'static str = "Spring";

    /// A spring of stiffness 0, no damping and rest length 0; set them with the methods below.
    pub fn new(name: impl Into<String>) -> Self {
        Spring {
            sig: Signature {
                name: name.into(),
                states: Vec::new(),
                inputs: ["PosA", "PosB", "VelA", "VelB"].iter().map(|&n| PortSpec::new(n, 3)).collect(),
                outputs: vec![PortSpec::new("ForceA", 3), PortSpec::new("ForceB", 3)],
            },
            law: SpringLaw { stiffness: 0.0, damping: 0.0, rest_length: 0.0 },
        }
    }

    /// `Stiffness`, N/m (≥ 0).
    pub fn stiffness(mut self, k: f64) -> Self {
        self.law.stiffness = k;
        self
    }
    /// `Damping`, N·s/m (≥ 0).
    pub fn damping(mut self, c: f64) -> Self {
        self.law.damping = c;
        self
    }
    /// `RestLength`, m (≥ 0).
    pub fn rest_length(mut self, l0: f64) -> Self {
        self.law.rest_length = l0;
        self
    }

    /// From a `<Lib SimObject="Spring">` element: the XML names of the parameters.
    pub fn from_config(cfg: &ObjectConfig) -> Result<Self, Vec<InputError>> {
        let mut r = ParamReader::new(cfg);
        let s = Spring::new(&cfg.name)
            .stiffness(r.f64_required("Stiffness"))
            .damping(r.f64_or("Damping", 0.0))
            .rest_length(r.f64_or("RestLength", 0.0));
        r.check(&s);
        r.finish(false)?;
        Ok(s)
    }

    /// The stiffness, N/m.
    pub fn stiffness_value(&self) -> f64 {
        self.law.stiffness
    }
    /// The damping, N·s/m.
    pub fn damping_value(&self) -> f64 {
        self.law.damping
    }
    /// The rest length, m.
    pub fn rest_length_value(&self) -> f64 {
        self.law.rest_length
    }

    /// +1 for `ForceA`, −1 for `ForceB`.
    fn output_sign(output: usize) -> f64 {
        if output == 0 {
            1.0
        } else {
            -1.0
        }
    }

    /// The sign of ∂ForceA/∂input: −K and −cI for end A, +K and +cI for end B.
    fn input_sign(input: usize) -> f64 {
        if input == POS_A || input == VEL_A {
            -1.0
        } else {
            1.0
        }
    }
}

impl SpringLaw {
    /// The errors of a law's parameters, under the XML names of `Spring`, `Cable` and
    /// `NetPanel`.
    pub(crate) fn check(&self, errors: &mut Vec<ParamError>) {
        ParamError::non_negative(errors, "Stiffness", self.stiffness);
        ParamError::non_negative(errors, "Damping", self.damping);
    }
}

impl SimObject for Spring {
    fn signature(&self) -> &Signature {
        &self.sig
    }
    fn type_name(&self) -> &'static str {
        Self::TYPE_NAME
    }

    fn check(&self) -> Vec<ParamError> {
        let mut e = Vec::new();
        self.law.check(&mut e);
        ParamError::non_negative(&mut e, "RestLength", self.law.rest_length);
        e
    }

    /// The two parameters an event may have set.
    fn save_run_state(&self) -> crate::checkpoint::Value {
        use crate::checkpoint::{Persist, Value};
        Value::Record(vec![
            ("rest_length".into(), self.law.rest_length.save()),
            ("stiffness".into(), self.law.stiffness.save()),
        ])
    }

    fn load_run_state(&mut self, saved: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        let mut f = crate::checkpoint::persist::Fields::of(saved, &["rest_length", "stiffness"])?;
        let mut law = self.law;
        f.load_into(&mut law.rest_length)?;
        f.load_into(&mut law.stiffness)?;
        if law.stiffness_structure() != self.law.stiffness_structure() {
            return Err(crate::checkpoint::PersistError::new("a stiffness of 0 in one run only"));
        }
        self.law = law;
        Ok(())
    }

    /// A winch pays out or hauls in (`RestLength`); a stiffness may change too.
    fn changeable_params(&self) -> &'static [&'static str] {
        &["RestLength", "Stiffness"]
    }

    fn set_param(&mut self, name: &str, value: f64) -> Result<(), String> {
        let mut law = self.law;
        match name {
            "RestLength" => law.rest_length = value,
            "Stiffness" => law.stiffness = value,
            _ => return Err(format!("parameter '{name}' of a Spring cannot change during a run")),
        }
        let trial = Spring { sig: self.sig.clone(), law };
        if let Some(e) = trial.check().into_iter().next() {
            return Err(e.message);
        }
        // The Jacobian's pattern was fixed at assembly from which of them are zero.
        if trial.law.stiffness_structure() != self.law.stiffness_structure() {
            return Err(format!(
                "{name} cannot change to or from 0 during a run (the Jacobian's pattern depends on it)"
            ));
        }
        *self = trial;
        Ok(())
    }

    fn ode(&self, _: &Eval<'_>, _: &mut [f64]) {}

    fn output(&self, port: usize, e: &Eval<'_>, y: &mut [f64]) {
        let d = sub(e.u.port(POS_B), e.u.port(POS_A));
        let dv = sub(e.u.port(VEL_B), e.u.port(VEL_A));
        let f = self.law.force(&d, &dv);
        let s = Self::output_sign(port);
        for a in 0..3 {
            y[a] = s * f[a];
        }
    }

    fn output_feedthrough(&self, _: usize) -> bool {
        true
    }

    fn analytical(&self) -> Analytical {
        Analytical::ALL
    }

    fn jac_x_pattern(&self) -> Option<CsrPattern> {
        Some(CsrPattern::empty(0, 0))
    }
    fn jac_u_pattern(&self, _: usize) -> Option<CsrPattern> {
        Some(CsrPattern::empty(0, 3))
    }
    fn out_jac_x_pattern(&self, _: usize) -> Option<CsrPattern> {
        Some(CsrPattern::empty(3, 0))
    }

    fn out_jac_u_pattern(&self, _: usize, input: usize) -> Option<CsrPattern> {
        Some(if input == POS_A || input == POS_B {
            CsrPattern::from_entries(3, 3, self.law.stiffness_entries())
        } else if self.law.has_damping() {
            CsrPattern::identity(3)
        } else {
            CsrPattern::empty(3, 3)
        })
    }

    fn out_jac_u(&self, output: usize, input: usize, e: &Eval<'_>, values: &mut [f64]) {
        let s = Self::output_sign(output) * Self::input_sign(input);
        if input == POS_A || input == POS_B {
            let k = self.law.stiffness_matrix(&sub(e.u.port(POS_B), e.u.port(POS_A)));
            for ((i, j), v) in self.law.stiffness_entries().zip(values.iter_mut()) {
                *v = s * k[i][j];
            }
        } else {
            values.fill(s * self.law.damping);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::testing::{check_derivatives, object_config, TestRng};
    use crate::objects::Inputs;

    fn spring(params: &[(&str, &str)]) -> Spring {
        Spring::from_config(&object_config(Spring::TYPE_NAME, "S", params)).unwrap()
    }

    fn forces(s: &Spring, u: &[f64]) -> ([f64; 3], [f64; 3]) {
        let offsets = [0, 3, 6, 9, 12];
        let e = Eval { t: 0.0, x: &[], u: Inputs::new(u, &offsets) };
        let (mut fa, mut fb) = ([0.0; 3], [0.0; 3]);
        s.output(0, &e, &mut fa);
        s.output(1, &e, &mut fb);
        (fa, fb)
    }

    #[test]
    fn derivatives_match_differences_with_exact_patterns() {
        let mut rng = TestRng::new(2);
        let cases: [&[(&str, &str)]; 4] = [
            &[("Stiffness", "120"), ("Damping", "3.5"), ("RestLength", "1.3")],
            &[("Stiffness", "40"), ("RestLength", "0.7")],
            &[("Stiffness", "40"), ("Damping", "2")],
            &[("Stiffness", "0"), ("Damping", "2")],
        ];
        for params in cases {
            let s = spring(params);
            for _ in 0..5 {
                let u = rng.vec(12, -2.0, 2.0);
                let r = check_derivatives(&s, 0.0, &[], &u);
                r.assert_exact(1e-6);
                // ForceA and ForceB each against PosA, PosB (9 or 3 or 0 entries) and VelA, VelB.
                let k = s.law.stiffness_entries().count();
                let c = if s.law.has_damping() { 3 } else { 0 };
                assert_eq!(r.compared, 2 * (2 * k + 2 * c), "{params:?}");
            }
        }
    }

    #[test]
    fn rest_length_and_equal_velocities_give_no_force() {
        let s = spring(&[("Stiffness", "1000"), ("Damping", "10"), ("RestLength", "2")]);
        // |PosB − PosA| = |(1.2, −1.6, 0)| = 2.
        let u = [1.0, 1.0, 1.0, 2.2, -0.6, 1.0, 0.3, -0.4, 0.5, 0.3, -0.4, 0.5];
        let (fa, fb) = forces(&s, &u);
        for a in 0..3 {
            assert!(fa[a].abs() < 1e-12 && fb[a].abs() < 1e-12, "{fa:?}");
        }
    }

    #[test]
    fn stretched_spring_pulls_the_ends_together_and_dashpot_opposes_separation() {
        let s = spring(&[("Stiffness", "10"), ("Damping", "2"), ("RestLength", "1")]);
        // B is 3 m north of A, both at rest: |F| = 10 (3 − 1) = 20, A pulled north.
        let mut u = [0.0; 12];
        u[3] = 3.0;
        let close = |f: [f64; 3], g: [f64; 3]| (0..3).all(|a| (f[a] - g[a]).abs() < 1e-12 * 20.0);
        let (fa, fb) = forces(&s, &u);
        assert!(close(fa, [20.0, 0.0, 0.0]) && close(fb, [-20.0, 0.0, 0.0]), "{fa:?} {fb:?}");
        // B moving east at 1.5 m/s drags A east with c·1.5 = 3.
        u[10] = 1.5;
        assert!(close(forces(&s, &u).0, [20.0, 3.0, 0.0]));
    }

    #[test]
    fn coincident_ends_give_finite_forces_and_derivatives() {
        let s = spring(&[("Stiffness", "10"), ("Damping", "1"), ("RestLength", "1")]);
        let mut u = [0.5; 12];
        u[9] = 1.5;
        let (fa, _) = forces(&s, &u);
        assert_eq!(fa, [1.0, 0.0, 0.0]);
        let offsets = [0, 3, 6, 9, 12];
        let mut k = [0.0; 9];
        s.out_jac_u(0, POS_B, &Eval { t: 0.0, x: &[], u: Inputs::new(&u, &offsets) }, &mut k);
        assert!(k.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn negative_parameters_are_rejected() {
        let cfg = object_config(Spring::TYPE_NAME, "S", &[("Stiffness", "-1"), ("Damping", "-2"), ("Mass", "1")]);
        let e = Spring::from_config(&cfg).unwrap_err();
        assert_eq!(e.len(), 3, "{e:?}");
        assert!(e[0].message.contains("'Stiffness' must be ≥ 0"));
        assert!(e[1].message.contains("'Damping' must be ≥ 0"));
        assert!(e[2].message.contains("valid parameters: Damping, RestLength, Stiffness"));
    }
}
