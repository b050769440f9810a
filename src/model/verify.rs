//! `<Diagnostics><Settings><JacobianVerify/>`: every analytical block compared with central
//! differences of the object's own function, entries outside the declared pattern included.

use super::eval::{analytical_block, fd_block};
use super::fd::FdPlan;
use super::jacobian::BlockKind;
use super::{FdScratch, Model};
use crate::linalg::CsrPattern;
use crate::objects::{Eval, Inputs, PortSpec};

/// One compared entry.
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyEntry {
    /// The object's `Name`.
    pub object: String,
    /// `∂f/∂x`, `∂f/∂u`, `∂y/∂x` or `∂y/∂u`.
    pub block: &'static str,
    /// The differentiated component (`Vel[2]`, or an output component).
    pub row: String,
    /// The variable (`Pos[0]`, an input component).
    pub col: String,
    /// The object's analytical value (0 outside its declared pattern).
    pub analytical: f64,
    /// The central-difference value of the object's own function.
    pub finite_difference: f64,
    /// `|analytical − fd| / max(|analytical|, |fd|, floor)`, the floor being 10⁻³ of the block's
    /// largest magnitude (at least 10⁻¹²).
    pub rel_error: f64,
    /// The entry is outside the object's declared pattern (its analytical value is 0).
    pub outside_pattern: bool,
}

/// The outcome of one verification of every analytical block, at one (t, x).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VerifyReport {
    /// Analytical blocks compared.
    pub blocks_checked: usize,
    /// The largest `rel_error` found (0 when every entry agrees exactly).
    pub max_rel_error: f64,
    /// The worst entries, worst first (at most 10), those of left-out terms not among them.
    pub worst: Vec<VerifyEntry>,
    /// The largest `rel_error` of the entries that hold a term an object's Jacobian leaves
    /// out on purpose ([`crate::objects::SimObject::jacobian_leaves_out`], the waves'
    /// gradient), reported apart: what the omission amounts to, not an error.
    pub max_left_out: f64,
}

fn component_names(specs: &[PortSpec]) -> Vec<String> {
    let mut v = Vec::new();
    for s in specs {
        if s.width == 1 {
            v.push(s.name.clone());
        } else {
            v.extend((0..s.width).map(|k| format!("{}[{k}]", s.name)));
        }
    }
    v
}

/// `<Diagnostics>` as the model runs it: verify at the first Jacobian evaluation only
/// (`Once`), or at every one; reports are kept for the caller to print.
#[derive(Clone, Debug)]
pub struct VerifySettings {
    /// `<JacobianVerify Tol>`: the relative error above which an entry is reported as a warning
    /// (the caller applies it to `worst`).
    pub tol: f64,
    /// `<Triggers Once="true">`: verify at the first Jacobian evaluation only.
    pub once: bool,
    /// Each verification so far: the time t it ran at, and its report.
    pub reports: Vec<(f64, VerifyReport)>,
}

impl Model {
    /// Verify the analytical blocks at Jacobian evaluations, as `<JacobianVerify>` asks.
    pub fn enable_jacobian_verify(&mut self, tol: f64, once: bool) {
        self.verify = Some(VerifySettings { tol, once, reports: Vec::new() });
    }

    /// The verification reports so far: (t, report).
    pub fn verify_reports(&self) -> &[(f64, VerifyReport)] {
        self.verify.as_ref().map_or(&[], |v| &v.reports)
    }

    /// Run the configured verification now (e.g. at the initial state, from `fhsim check`).
    pub fn run_jacobian_diagnostics(&mut self, t: f64, x: &[f64]) {
        self.run_diagnostics(t, x);
    }

    pub(crate) fn run_diagnostics(&mut self, t: f64, x: &[f64]) {
        let due = self.verify.as_ref().is_some_and(|v| !v.once || v.reports.is_empty());
        if due {
            let report = self.verify_jacobian(t, x);
            if let Some(v) = self.verify.as_mut() {
                v.reports.push((t, report));
            }
        }
    }

    /// Compare every analytical block at (t, x) with central differences.
    pub fn verify_jacobian(&mut self, t: f64, x: &[f64]) -> VerifyReport {
        self.evaluate_ports(t, x);
        let mut report = VerifyReport::default();
        let mut entries: Vec<VerifyEntry> = Vec::new();
        let blocks = self.plan.blocks.clone();
        let mut scratch = FdScratch {
            vp: self.fd.vp.clone(),
            f0: self.fd.f0.clone(),
            f1: self.fd.f1.clone(),
            f2: self.fd.f2.clone(),
            u: self.fd.u.clone(),
            x: self.fd.x.clone(),
        };
        for b in blocks.iter().filter(|b| b.analytical) {
            report.blocks_checked += 1;
            let obj = self.objects[b.object].as_ref();
            let xs: &[f64] = match self.state_offset[b.object] {
                Some(off) => &x[off..off + obj.n_states()],
                None => &[],
            };
            let (u_all, offs) = self.inputs_of(b.object);
            let mut exact = vec![0.0; b.pattern.nnz()];
            analytical_block(obj, b.kind, &Eval { t, x: xs, u: Inputs::new(u_all, offs) }, &mut exact, false);
            let dense = CsrPattern::dense(b.pattern.nrows(), b.pattern.ncols());
            let mut fd = vec![0.0; dense.nnz()];
            fd_block(obj, b.kind, t, xs, u_all, offs, &FdPlan::new(&dense), true, &mut fd, &mut scratch, false);

            let states = component_names(obj.states());
            let inputs = component_names(obj.inputs());
            let port_names = |specs: &[PortSpec], p: usize| -> Vec<String> {
                let s = &specs[p];
                if s.width == 1 {
                    vec![s.name.clone()]
                } else {
                    (0..s.width).map(|k| format!("{}[{k}]", s.name)).collect()
                }
            };
            let (label, rows, cols) = match b.kind {
                BlockKind::Fx => ("∂f/∂x", states.clone(), states.clone()),
                BlockKind::Fu(p) => ("∂f/∂u", states.clone(), port_names(obj.inputs(), p)),
                BlockKind::Yx(o) => ("∂y/∂x", port_names(obj.outputs(), o), states.clone()),
                BlockKind::Yu(o, p) => ("∂y/∂u", port_names(obj.outputs(), o), port_names(obj.inputs(), p)),
            };
            let _ = inputs;
            let scale = exact.iter().chain(&fd).fold(0.0f64, |m, v| m.max(v.abs()));
            let floor = (1e-3 * scale).max(1e-12);
            for (k, (i, j)) in dense.entries().enumerate() {
                let (a, inside) = match b.pattern.find(i, j) {
                    Some(idx) => (exact[idx], true),
                    None => (0.0, false),
                };
                let d = fd[k];
                let rel = (a - d).abs() / a.abs().max(d.abs()).max(floor);
                let left_out = b.kind == BlockKind::Fx && obj.jacobian_leaves_out(&rows[i], &cols[j]);
                if left_out {
                    report.max_left_out = report.max_left_out.max(rel);
                } else if rel > 0.0 {
                    entries.push(VerifyEntry {
                        object: obj.name().to_string(),
                        block: label,
                        row: rows[i].clone(),
                        col: cols[j].clone(),
                        analytical: a,
                        finite_difference: d,
                        rel_error: rel,
                        outside_pattern: !inside,
                    });
                }
            }
        }
        entries.sort_by(|a, b| b.rel_error.total_cmp(&a.rel_error));
        entries.truncate(10);
        report.max_rel_error = entries.first().map_or(0.0, |e| e.rel_error);
        report.worst = entries;
        report
    }
}
