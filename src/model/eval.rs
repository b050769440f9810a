//! Evaluation, the hot path: output ports in dependency order, inputs gathered by the
//! plans made at assembly, then f object by object, or J from the object blocks through
//! the sensitivity and Jacobian ops. Nothing here allocates.

use super::jacobian::{self, BlockKind};
use super::{fd, FdScratch, GatherKind, GatherOp, Model, Part, PortStep};
use crate::integrate::{JacobianStorage, OdeSystem, RhsError};
use crate::linalg::SystemStructure;
use crate::objects::{Eval, Inputs, SimObject};

fn gather(ops: &[GatherOp], output_buf: &[f64], input_buf: &mut [f64]) {
    for op in ops {
        let d = &mut input_buf[op.dst..op.dst + op.width];
        match op.kind {
            GatherKind::Zero => d.fill(0.0),
            // Element loops: the widths are 1 to 6, where a memcpy call costs more.
            GatherKind::Copy => d.iter_mut().zip(&output_buf[op.src..op.src + op.width]).for_each(|(a, &b)| *a = b),
            GatherKind::Add => d.iter_mut().zip(&output_buf[op.src..op.src + op.width]).for_each(|(a, &b)| *a += b),
        }
    }
}

impl Model {
    /// The values of output ports `ports` (object, port) at (t, x), concatenated into `out`.
    pub fn output_values(&mut self, t: f64, x: &[f64], ports: &[(usize, usize)], out: &mut [f64]) {
        self.evaluate_ports(t, x);
        let mut at = 0;
        for &(o, p) in ports {
            let w = self.objects[o].outputs()[p].width;
            let e = self.eval_of(t, x, o);
            self.objects[o].output(p, &e, &mut out[at..at + w]);
            at += w;
        }
    }

    /// The index of the object named `name`.
    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.name() == name)
    }

    /// Part end `end` of object `obj` at (t, x), an event's action between steps
    /// ([`SimObject::release`]): the freed node's states are written into `x`. False when
    /// the end had parted already.
    pub fn release_end(&mut self, obj: usize, end: &str, t: f64, x: &mut [f64]) -> bool {
        self.evaluate_ports(t, x);
        let range = self.state_range[obj].clone();
        // The values just before, as the object reads them; its states are written after.
        let before = x[range.clone()].to_vec();
        let base = self.input_base[obj];
        let len = *self.input_offsets[obj].last().unwrap();
        let e = Eval { t, x: &before, u: Inputs::new(&self.input_buf[base..base + len], &self.input_offsets[obj]) };
        self.objects[obj].release(end, &e, &mut x[range])
    }

    /// Set changeable parameter `name` of object `obj` ([`SimObject::set_param`]).
    pub fn set_param(&mut self, obj: usize, name: &str, value: f64) -> Result<(), String> {
        self.objects[obj].set_param(name, value)
    }

    fn gather_inputs(&mut self, obj: usize) {
        let ops = &self.gather_ops[self.gather_range[obj].clone()];
        gather(ops, &self.output_buf, &mut self.input_buf);
    }

    fn object_x<'a>(&self, x: &'a [f64], obj: usize) -> &'a [f64] {
        &x[self.state_range[obj].clone()]
    }

    /// Evaluate every output port that some input reads, then gather every object's inputs.
    pub(super) fn evaluate_ports(&mut self, t: f64, x: &[f64]) {
        for k in 0..self.port_steps.len() {
            let PortStep { object: s, port: p, offset: off, width: w, gather: gather_first, .. } = self.port_steps[k];
            if gather_first {
                self.gather_inputs(s);
            }
            let base = self.input_base[s];
            let len = *self.input_offsets[s].last().unwrap();
            let e = Eval {
                t,
                x: &x[self.state_range[s].clone()],
                u: Inputs::new(&self.input_buf[base..base + len], &self.input_offsets[s]),
            };
            self.objects[s].output(p, &e, &mut self.output_buf[off..off + w]);
        }
        gather(&self.final_gather_ops, &self.output_buf, &mut self.input_buf);
    }

    fn eval_of<'a>(&'a self, t: f64, x: &'a [f64], obj: usize) -> Eval<'a> {
        let base = self.input_base[obj];
        let len = *self.input_offsets[obj].last().unwrap();
        Eval {
            t,
            x: self.object_x(x, obj),
            u: Inputs::new(&self.input_buf[base..base + len], &self.input_offsets[obj]),
        }
    }

    /// Fill the object blocks of the arena at the current inputs (after `evaluate_ports`).
    fn fill_object_blocks(&mut self, t: f64, x: &[f64], implicit: bool) {
        let Model { objects, plan, arena, fd, input_base, input_offsets, input_buf, state_offset, explicit, .. } = self;
        for b in &plan.blocks {
            let obj = objects[b.object].as_ref();
            let xs: &[f64] = match state_offset[b.object] {
                Some(off) => &x[off..off + obj.n_states()],
                None => &[],
            };
            let base = input_base[b.object];
            let offs = &input_offsets[b.object];
            let u_all = &input_buf[base..base + *offs.last().unwrap()];
            let values = &mut arena[b.offset..b.offset + b.pattern.nnz()];
            let ode_block = matches!(b.kind, BlockKind::Fx | BlockKind::Fu(_));
            if implicit && ode_block && explicit[b.object] {
                // The implicit part of an explicitly treated object is 0.
                values.fill(0.0);
            } else if b.analytical {
                analytical_block(obj, b.kind, &Eval { t, x: xs, u: Inputs::new(u_all, offs) }, values, implicit);
            } else {
                let plan_fd = b.fd.as_ref().expect("a block without analytical values has a difference plan");
                fd_block(obj, b.kind, t, xs, u_all, offs, plan_fd, false, values, fd, implicit);
            }
        }
    }

    /// Inputs of object `obj` at the last evaluation: (all values, port offsets).
    pub(crate) fn inputs_of(&self, obj: usize) -> (&[f64], &[usize]) {
        let base = self.input_base[obj];
        let offs = &self.input_offsets[obj];
        (&self.input_buf[base..base + *offs.last().unwrap()], offs)
    }

    /// f, or one part of it, object by object at the current port values.
    fn eval_rhs(&mut self, part: Part, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), RhsError> {
        self.evaluate_ports(t, x);
        for k in 0..self.stateful.len() {
            let o = self.stateful[k];
            let range = self.state_range[o].clone();
            let off = range.start;
            let e = self.eval_of(t, x, o);
            let out = &mut dxdt[range];
            let obj = self.objects[o].as_ref();
            match (part, self.explicit[o]) {
                (Part::Full, _) | (Part::Explicit, true) => obj.ode(&e, out),
                (Part::Implicit, true) => out.fill(0.0),
                (Part::Implicit, false) => obj.ode_implicit(&e, out),
                (Part::Explicit, false) => obj.ode_explicit(&e, out),
            }
            if let Some(k) = out.iter().position(|v| !v.is_finite()) {
                let state = self.state_names.get(off + k).cloned();
                return Err(RhsError::NonFinite { object: self.objects[o].name().to_string(), state, t });
            }
        }
        Ok(())
    }

    /// J, or the Jacobian of the implicit part, in the fixed pattern.
    fn eval_jacobian(&mut self, implicit: bool, t: f64, x: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        self.evaluate_ports(t, x);
        self.fill_object_blocks(t, x, implicit);
        let sens_start = self.plan.sens_start;
        self.arena[sens_start..].fill(0.0);
        jacobian::run_ops_in_place(&self.plan.sens_ops, &mut self.arena);
        jac.values.fill(0.0);
        jacobian::run_ops(&self.plan.jac_ops, &self.arena, &mut jac.values);
        self.fd_rhs_evals += self.fd_rhs_per_jac;
        if let Some(k) = jac.values.iter().position(|v| !v.is_finite()) {
            let (row, _) = self.structure.pattern.entries().nth(k).unwrap_or((0, 0));
            let obj = self.structure.objects.iter().find(|r| row >= r.offset && row < r.offset + r.len);
            let state = self.state_names.get(row).cloned();
            let object = obj.map_or(String::new(), |r| r.name.clone());
            return Err(RhsError::JacobianNonFinite { object, state, t });
        }
        jac.scatter_to_dense(&self.structure);
        Ok(())
    }
}

impl OdeSystem for Model {
    fn n_states(&self) -> usize {
        self.n
    }

    fn structure(&self) -> &SystemStructure {
        &self.structure
    }

    fn rhs(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), RhsError> {
        self.eval_rhs(Part::Full, t, x, dxdt)
    }

    fn jacobian_is_analytical(&self) -> bool {
        self.jacobian_is_fully_analytical()
    }

    fn jacobian(&mut self, t: f64, x: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        self.run_diagnostics(t, x);
        self.eval_jacobian(false, t, x, jac)
    }

    fn has_explicit_part(&self) -> bool {
        self.stateful.iter().any(|&o| self.explicit[o] || self.objects[o].has_explicit_part())
    }

    fn rhs_explicit(&mut self, t: f64, x: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        self.eval_rhs(Part::Explicit, t, x, f)
    }

    fn rhs_implicit(&mut self, t: f64, x: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        self.eval_rhs(Part::Implicit, t, x, f)
    }

    fn jacobian_implicit(&mut self, t: f64, x: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        self.eval_jacobian(true, t, x, jac)
    }

    fn jacobian_fd_rhs_evals(&self) -> u64 {
        self.fd_rhs_evals
    }
}

/// An object's analytical derivative block (of the implicit part of its right-hand side
/// when `implicit`).
pub(crate) fn analytical_block(obj: &dyn SimObject, kind: BlockKind, e: &Eval<'_>, values: &mut [f64], implicit: bool) {
    match kind {
        BlockKind::Fx if implicit => obj.jac_x_implicit(e, values),
        BlockKind::Fu(p) if implicit => obj.jac_u_implicit(p, e, values),
        BlockKind::Fx => obj.jac_x(e, values),
        BlockKind::Fu(p) => obj.jac_u(p, e, values),
        BlockKind::Yx(o) => obj.out_jac_x(o, e, values),
        BlockKind::Yu(o, p) => obj.out_jac_u(o, p, e, values),
    }
}

/// An object's derivative block by differences of its own function, inputs held fixed.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fd_block(
    obj: &dyn SimObject,
    kind: BlockKind,
    t: f64,
    xs: &[f64],
    u_all: &[f64],
    offs: &[usize],
    plan: &fd::FdPlan,
    central: bool,
    values: &mut [f64],
    s: &mut FdScratch,
    implicit: bool,
) {
    let nx = xs.len();
    let FdScratch { vp, f0, f1, f2, u, x: xbuf } = s;
    let call = |e: &Eval<'_>, out: &mut [f64]| match kind {
        BlockKind::Fx | BlockKind::Fu(_) if implicit => obj.ode_implicit(e, out),
        BlockKind::Fx | BlockKind::Fu(_) => obj.ode(e, out),
        BlockKind::Yx(o) | BlockKind::Yu(o, _) => obj.output(o, e, out),
    };
    let rows = match kind {
        BlockKind::Fx | BlockKind::Fu(_) => nx,
        BlockKind::Yx(o) | BlockKind::Yu(o, _) => obj.outputs()[o].width,
    };
    match kind {
        BlockKind::Fx | BlockKind::Yx(_) => {
            let mut f = |v: &[f64], out: &mut [f64]| call(&Eval { t, x: v, u: Inputs::new(u_all, offs) }, out);
            f(xs, &mut f0[..rows]);
            plan.fill(xs, &f0[..rows], &mut vp[..nx], &mut f1[..rows], &mut f2[..rows], central, values, &mut f);
        }
        BlockKind::Fu(p) | BlockKind::Yu(_, p) => {
            let r = offs[p]..offs[p + 1];
            let ubuf = &mut u[..u_all.len()];
            ubuf.copy_from_slice(u_all);
            xbuf[..nx].copy_from_slice(xs);
            let xb = &xbuf[..nx];
            let mut f = |v: &[f64], out: &mut [f64]| {
                ubuf[r.clone()].copy_from_slice(v);
                call(&Eval { t, x: xb, u: Inputs::new(ubuf, offs) }, out)
            };
            let port0 = &u_all[r.clone()];
            f(port0, &mut f0[..rows]);
            plan.fill(
                port0,
                &f0[..rows],
                &mut vp[..r.len()],
                &mut f1[..rows],
                &mut f2[..rows],
                central,
                values,
                &mut f,
            );
        }
    }
}
