//! Test support for SimObjects: central-difference checks of every analytical derivative and
//! of the declared sparsity patterns, the tests' random generator, and a builder for `<Lib>`
//! configurations. Not part of the library's API: compiled for the crate's own tests and with
//! the `testing` feature (the integration tests turn it on); nothing here is on a hot path,
//! so it allocates freely.
//!
//! For each derivative `D = ∂g/∂v` (g = f or an output port, v = x or an input port) the
//! check evaluates, column by column,
//!
//! ```text
//!   D_ij ≈ (g_i(v + h e_j) − g_i(v − h e_j)) / ((v_j + h) − (v_j − h)),   h = ε^(1/3) max(1, |v_j|)
//! ```
//!
//! (the step that balances truncation O(h²) against rounding O(ε/h)), and then
//! - compares each entry of the declared pattern with the analytical value, with the error
//!   `|a − d| / max(1, |a|, |d|)` (relative for entries above 1, absolute below);
//! - requires every difference outside the pattern to be exactly zero: g_i must not read v_j
//!   at all there, so the pattern covers the structure;
//! - lists pattern entries where both the analytical value and the difference are exactly
//!   zero, which at a random state means the pattern declares more than the structure.

use std::fmt;
use std::ops::Range;

use super::{Eval, Inputs, SimObject};
use crate::config::{Attr, ObjectConfig, Span};
use crate::linalg::CsrPattern;

/// Which derivative of an object an entry belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Derivative {
    /// ∂f/∂x.
    JacX,
    /// ∂f/∂u for one input port.
    JacU {
        /// The input port.
        input: usize,
    },
    /// ∂y/∂x for one output port.
    OutJacX {
        /// The output port.
        output: usize,
    },
    /// ∂y/∂u for one (output, input) pair.
    OutJacU {
        /// The output port.
        output: usize,
        /// The input port.
        input: usize,
    },
}

/// One compared entry.
#[derive(Clone, Debug, PartialEq)]
pub struct EntryCheck {
    /// The derivative the entry belongs to.
    pub derivative: Derivative,
    /// The row (the component of f or of the output).
    pub row: usize,
    /// The column, within the state vector or the input port.
    pub col: usize,
    /// The analytical value (0 outside the pattern).
    pub analytical: f64,
    /// The central difference.
    pub difference: f64,
    /// `|a − d| / max(1, |a|, |d|)`; infinite when the analytical value is not finite.
    pub rel_error: f64,
}

impl fmt::Display for EntryCheck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:?} ({}, {}): analytical {:e}, difference {:e}, error {:e}",
            self.derivative, self.row, self.col, self.analytical, self.difference, self.rel_error
        )
    }
}

/// The outcome of [`check_derivatives`].
#[derive(Clone, Debug, Default)]
pub struct DerivativeReport {
    /// The largest error over the pattern entries of the analytical derivatives.
    pub worst: Option<EntryCheck>,
    /// Entries outside a declared pattern whose difference is not exactly zero.
    pub outside_pattern: Vec<EntryCheck>,
    /// Pattern entries where both the analytical value and the difference are exactly zero.
    pub zeros_in_pattern: Vec<(Derivative, usize, usize)>,
    /// Patterns of the wrong shape.
    pub shape_errors: Vec<String>,
    /// Number of analytical entries compared.
    pub compared: usize,
}

impl DerivativeReport {
    /// The largest error over the compared entries (0 when none was compared).
    pub fn worst_rel_error(&self) -> f64 {
        self.worst.as_ref().map_or(0.0, |w| w.rel_error)
    }

    /// Panics, describing the first problem, unless every analytical entry is within `tol`,
    /// the patterns have the right shapes and cover the structure.
    pub fn assert_ok(&self, tol: f64) {
        assert!(self.shape_errors.is_empty(), "pattern shapes: {:?}", self.shape_errors);
        if let Some(e) = self.outside_pattern.first() {
            panic!("{} entries outside the pattern are non-zero, first {e}", self.outside_pattern.len());
        }
        if let Some(w) = &self.worst {
            assert!(w.rel_error <= tol, "worst derivative error above {tol:e}: {w}");
        }
    }

    /// [`DerivativeReport::assert_ok`], and no pattern entry is zero at this state: the
    /// patterns are exactly the structure.
    pub fn assert_exact(&self, tol: f64) {
        self.assert_ok(tol);
        assert!(self.zeros_in_pattern.is_empty(), "pattern entries that are zero: {:?}", self.zeros_in_pattern);
    }
}

/// Compare every analytical derivative of `obj` at `(t, x, u)` with central differences and
/// check that the declared patterns cover the structure. `u` holds the inputs concatenated in
/// input-port order.
pub fn check_derivatives(obj: &dyn SimObject, t: f64, x: &[f64], u: &[f64]) -> DerivativeReport {
    let n = obj.n_states();
    assert_eq!(x.len(), n, "state length");
    let offsets = port_offsets(obj);
    assert_eq!(*offsets.last().unwrap(), u.len(), "input length");
    let input_range = |i: usize| offsets[i]..offsets[i + 1];
    let analytical = obj.analytical();
    let mut report = DerivativeReport::default();
    let mut ctx = Ctx { t, x, u, offsets: &offsets, report: &mut report };

    if n > 0 {
        let ode = |e: &Eval<'_>, out: &mut [f64]| obj.ode(e, out);
        let jac = |e: &Eval<'_>, v: &mut [f64]| obj.jac_x(e, v);
        ctx.check(Derivative::JacX, n, Wrt::X, obj.jac_x_pattern(), analytical.jac_x, &ode, &jac);
        for input in 0..obj.inputs().len() {
            let jac = |e: &Eval<'_>, v: &mut [f64]| obj.jac_u(input, e, v);
            let (p, a) = (obj.jac_u_pattern(input), analytical.jac_u);
            ctx.check(Derivative::JacU { input }, n, Wrt::U(input_range(input)), p, a, &ode, &jac);
        }
    }
    for output in 0..obj.outputs().len() {
        let width = obj.outputs()[output].width;
        let out = |e: &Eval<'_>, y: &mut [f64]| obj.output(output, e, y);
        if n > 0 {
            let jac = |e: &Eval<'_>, v: &mut [f64]| obj.out_jac_x(output, e, v);
            let (p, a) = (obj.out_jac_x_pattern(output), analytical.out_jac_x);
            ctx.check(Derivative::OutJacX { output }, width, Wrt::X, p, a, &out, &jac);
        }
        for input in 0..obj.inputs().len() {
            let jac = |e: &Eval<'_>, v: &mut [f64]| obj.out_jac_u(output, input, e, v);
            let (p, a) = (obj.out_jac_u_pattern(output, input), analytical.out_jac_u);
            let d = Derivative::OutJacU { output, input };
            ctx.check(d, width, Wrt::U(input_range(input)), p, a, &out, &jac);
        }
    }
    report
}

/// `offsets` for [`Inputs::new`] from the object's input widths.
pub fn port_offsets(obj: &dyn SimObject) -> Vec<usize> {
    let mut offsets = vec![0];
    for p in obj.inputs() {
        offsets.push(offsets.last().unwrap() + p.width);
    }
    offsets
}

/// What a derivative is taken with respect to.
enum Wrt {
    X,
    /// An input port's slice of the concatenated inputs.
    U(Range<usize>),
}

struct Ctx<'a> {
    t: f64,
    x: &'a [f64],
    u: &'a [f64],
    offsets: &'a [usize],
    report: &'a mut DerivativeReport,
}

type EvalFn<'f> = dyn Fn(&Eval<'_>, &mut [f64]) + 'f;

impl Ctx<'_> {
    #[allow(clippy::too_many_arguments)]
    fn check(
        &mut self,
        derivative: Derivative,
        nrows: usize,
        wrt: Wrt,
        pattern: Option<CsrPattern>,
        has_values: bool,
        g: &EvalFn<'_>,
        jac: &EvalFn<'_>,
    ) {
        let cols = match &wrt {
            Wrt::X => 0..self.x.len(),
            Wrt::U(r) => r.clone(),
        };
        let ncols = cols.len();
        let declared = pattern.is_some();
        let pattern = pattern.unwrap_or_else(|| CsrPattern::dense(nrows, ncols));
        if pattern.nrows() != nrows || pattern.ncols() != ncols {
            self.report.shape_errors.push(format!(
                "{derivative:?}: pattern is {}×{}, expected {nrows}×{ncols}",
                pattern.nrows(),
                pattern.ncols()
            ));
            return;
        }

        // Central differences, column by column, into a dense row-major matrix.
        let mut diff = vec![0.0; nrows * ncols];
        let (mut x, mut u) = (self.x.to_vec(), self.u.to_vec());
        let (mut gp, mut gm) = (vec![0.0; nrows], vec![0.0; nrows]);
        for (c, j) in cols.clone().enumerate() {
            let v = match &wrt {
                Wrt::X => &mut x,
                Wrt::U(_) => &mut u,
            };
            let v0 = v[j];
            let h = f64::EPSILON.cbrt() * v0.abs().max(1.0);
            let (vp, vm) = (v0 + h, v0 - h);
            v[j] = vp;
            g(&Eval { t: self.t, x: &x, u: Inputs::new(&u, self.offsets) }, &mut gp);
            let v = match &wrt {
                Wrt::X => &mut x,
                Wrt::U(_) => &mut u,
            };
            v[j] = vm;
            g(&Eval { t: self.t, x: &x, u: Inputs::new(&u, self.offsets) }, &mut gm);
            let v = match &wrt {
                Wrt::X => &mut x,
                Wrt::U(_) => &mut u,
            };
            v[j] = v0;
            for i in 0..nrows {
                diff[i * ncols + c] = (gp[i] - gm[i]) / (vp - vm);
            }
        }

        // Analytical values, pre-filled with NaN so that an unwritten entry is caught.
        let mut values = vec![f64::NAN; pattern.nnz()];
        if has_values {
            jac(&Eval { t: self.t, x: self.x, u: Inputs::new(self.u, self.offsets) }, &mut values);
        }
        for i in 0..nrows {
            let row = pattern.row(i);
            for c in 0..ncols {
                let d = diff[i * ncols + c];
                match row.binary_search(&c) {
                    Ok(k) => {
                        let k = pattern.row_range(i).start + k;
                        if !has_values {
                            continue;
                        }
                        let a = values[k];
                        if a == 0.0 && d == 0.0 {
                            self.report.zeros_in_pattern.push((derivative, i, c));
                        }
                        let err = rel_error(a, d);
                        self.report.compared += 1;
                        if self.report.worst.as_ref().is_none_or(|w| err > w.rel_error) {
                            self.report.worst = Some(EntryCheck {
                                derivative,
                                row: i,
                                col: c,
                                analytical: a,
                                difference: d,
                                rel_error: err,
                            });
                        }
                    }
                    Err(_) => {
                        if declared && d != 0.0 {
                            let err = rel_error(0.0, d);
                            self.report.outside_pattern.push(EntryCheck {
                                derivative,
                                row: i,
                                col: c,
                                analytical: 0.0,
                                difference: d,
                                rel_error: err,
                            });
                        }
                    }
                }
            }
        }
    }
}

fn rel_error(a: f64, d: f64) -> f64 {
    let e = (a - d).abs() / a.abs().max(d.abs()).max(1.0);
    if e.is_finite() {
        e
    } else {
        f64::INFINITY
    }
}

/// A `<Lib LibName="base" SimObject=… Name=… …/>` configuration with the given parameter
/// attributes (all at position 1:1).
pub fn object_config(sim_object: &str, name: &str, params: &[(&str, &str)]) -> ObjectConfig {
    let span = Span { line: 1, col: 1 };
    ObjectConfig {
        lib_name: "base".into(),
        lib_name_span: Span::default(),
        sim_object: sim_object.into(),
        sim_object_span: span,
        name: name.into(),
        name_span: span,
        span,
        explicit: false,
        params: params.iter().map(|&(n, v)| Attr::new(n, v, span, span)).collect(),
        children: Vec::new(),
    }
}

/// The tests' one random generator ([`crate::testing::XorShift64`]) under the name the
/// object tests use.
pub use crate::testing::XorShift64 as TestRng;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::{Analytical, PortSpec, Signature};

    /// f = (x0² + u0, x0 x1), with a deliberately wrong ∂f1/∂x1 and a pattern that omits
    /// ∂f0/∂u0: the checker must find both.
    struct Faulty {
        sig: Signature,
    }

    impl SimObject for Faulty {
        fn signature(&self) -> &Signature {
            &self.sig
        }
        fn type_name(&self) -> &'static str {
            "Faulty"
        }
        fn ode(&self, e: &Eval<'_>, dxdt: &mut [f64]) {
            dxdt[0] = e.x[0] * e.x[0] + e.u.port(0)[0];
            dxdt[1] = e.x[0] * e.x[1];
        }
        fn output(&self, _: usize, _: &Eval<'_>, _: &mut [f64]) {}
        fn analytical(&self) -> Analytical {
            Analytical { jac_x: true, jac_u: true, ..Analytical::NONE }
        }
        fn jac_x_pattern(&self) -> Option<CsrPattern> {
            Some(CsrPattern::from_entries(2, 2, [(0, 0), (0, 1), (1, 0), (1, 1)]))
        }
        fn jac_x(&self, e: &Eval<'_>, v: &mut [f64]) {
            v.copy_from_slice(&[2.0 * e.x[0], 0.0, e.x[1], 2.0 * e.x[0]]);
        }
        fn jac_u_pattern(&self, _: usize) -> Option<CsrPattern> {
            Some(CsrPattern::empty(2, 1))
        }
    }

    #[test]
    fn finds_wrong_values_missing_entries_and_spare_entries() {
        let sig = Signature {
            name: "faulty".into(),
            states: vec![PortSpec::new("x", 2)],
            inputs: vec![PortSpec::new("u", 1)],
            outputs: Vec::new(),
        };
        let obj = Faulty { sig };
        let r = check_derivatives(&obj, 0.0, &[1.5, 3.0], &[0.25]);
        let w = r.worst.clone().unwrap();
        assert_eq!((w.derivative, w.row, w.col), (Derivative::JacX, 1, 1));
        assert!((w.analytical - 3.0).abs() < 1e-15 && (w.difference - 1.5).abs() < 1e-8);
        // Entries (0,0) and (1,0) are right to central-difference accuracy.
        assert_eq!(r.outside_pattern.len(), 1);
        assert_eq!(r.outside_pattern[0].derivative, Derivative::JacU { input: 0 });
        assert!((r.outside_pattern[0].difference - 1.0).abs() < 1e-9);
        assert_eq!(r.zeros_in_pattern, vec![(Derivative::JacX, 0, 1)]);
        assert_eq!(r.compared, 4);
    }

    #[test]
    fn registry_builds_every_type_and_rejects_unknown_ones() {
        let params: [&[(&str, &str)]; 9] = [
            &[("Mass", "1")],
            &[("Mass", "1"), ("Inertia", "1,1,1")],
            &[("Stiffness", "1")],
            &[("Segments", "3"), ("Length", "3"), ("Diameter", "0.1"), ("MassPerLength", "1"), ("EA", "1e3")],
            // CableNetwork takes its lines as child elements: with none it is empty.
            &[],
            &[
                ("NodesAround", "4"),
                ("Rings", "3"),
                ("Radius", "2"),
                ("Depth", "2"),
                ("MassPerArea", "0.3"),
                ("EA", "1e4"),
            ],
            &[("Rows", "3"), ("Cols", "3"), ("Spacing", "1"), ("MassPerArea", "1"), ("EA", "1")],
            &[("Position", "0,0,1")],
            // Equations takes child elements, not attributes: with none it is an empty object.
            &[],
        ];
        let registry = crate::objects::Registry::builtin();
        let types: Vec<&str> = registry.types("base").collect();
        assert_eq!(
            types,
            [
                "Body/Mass",
                "Body/RigidBody",
                "Spring",
                "Cable",
                "CableNetwork",
                "NetCage",
                "NetPanel",
                "WaveProbe",
                "Equations"
            ]
        );
        assert_eq!(types.len(), params.len());
        for (ty, p) in types.iter().zip(params) {
            let obj = registry.build(&object_config(ty, "X", p), &Default::default()).unwrap();
            assert_eq!((obj.type_name(), obj.name()), (*ty, "X"));
        }
        let e = registry.build(&object_config("Body/Rigid", "X", &[]), &Default::default()).err().unwrap();
        assert!(e[0].message.contains("unknown SimObject 'Body/Rigid'; valid: Body/Mass, Body/RigidBody, Spring, Cable, CableNetwork, NetCage, NetPanel"));
    }

    #[test]
    fn rng_is_uniform_enough() {
        let mut rng = TestRng::new(7);
        let v = rng.vec(10_000, -1.0, 1.0);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        assert!(mean.abs() < 0.03 && v.iter().all(|x| (-1.0..1.0).contains(x)));
    }
}
