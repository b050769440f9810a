//! Assembly, the cold path: the wiring resolved, the states laid out, the gathers of every
//! input planned against the output buffer, the Jacobian's pattern and plan derived, and
//! the initial state resolved. Every buffer an evaluation needs is sized here.

use super::jacobian::{BlockKind, JacobianPlan, PlanInput};
use super::wiring::{self, InputSource, Lookup, Wiring};
use super::{blocks, FdScratch, GatherKind, GatherOp, Model, ModelSpec, PortStep};
use crate::config::{InputError, JacobianPolicy, Warning};
use crate::linalg::{CsrPattern, ObjectRange, SystemStructure};
use crate::objects::{Eval, Inputs, SimObject};
use std::collections::HashMap;
use std::ops::Range;

impl Model {
    /// Wire the objects, lay out the states, resolve initial conditions and compute the
    /// Jacobian's pattern and plans. All errors are collected.
    pub fn assemble(objects: Vec<Box<dyn SimObject>>, spec: &ModelSpec<'_>) -> Result<Model, Vec<InputError>> {
        let wiring = wiring::resolve(&objects, &spec.object_spans, spec.connections)?;
        let nobj = objects.len();
        let states = StateLayout::new(&objects);
        let inputs = InputLayout::new(&objects);
        let ports = PortLayout::new(&objects, &wiring);
        let (gather_ops, gather_range, input_buf) = plan_gathers(&objects, &wiring, &inputs, &ports);
        let mut port_steps = ports.steps;
        let source_steps = SourceSteps::new(&port_steps, ports.len);
        mark_regathers(&mut port_steps, &gather_ops, &gather_range, &source_steps);
        let final_gather_ops = final_gathers(&port_steps, &gather_ops, &gather_range, &source_steps);

        let plan = jacobian_plan(&objects, &wiring, &states, spec.policy);
        let mut errors = Vec::new();
        if spec.policy == JacobianPolicy::Analytical {
            errors.extend(lacking_analytical_blocks(&objects, &plan, spec));
        }
        // Initial state: object defaults, overridden by <InitialCondition>.
        let (x0, given) = initial_state(&objects, &states.offset, spec, &mut errors);
        if !errors.is_empty() {
            return Err(errors);
        }

        let structure = SystemStructure {
            pattern: plan.solver_pattern.clone(),
            objects: states.ranges(&objects),
            couplings: plan.couplings.clone(),
        };
        let blocks = blocks::jacobian_blocks(&structure, &plan.exact_pattern);
        let state_range = states
            .offset
            .iter()
            .zip(&objects)
            .map(|(off, o)| off.map_or(0..0, |off| off..off + o.n_states()))
            .collect();
        let mut model = Model {
            fd: FdScratch::for_objects(&objects),
            fd_rhs_per_jac: fd_rhs_per_jacobian(&plan, nobj),
            arena: vec![0.0; plan.arena_len],
            explicit: (0..nobj).map(|i| spec.explicit.get(i).copied().unwrap_or(false)).collect(),
            objects,
            n: states.n,
            state_range,
            state_offset: states.offset,
            stateful: states.stateful,
            input_offsets: inputs.offsets,
            input_base: inputs.base,
            input_buf,
            gather_ops,
            gather_range,
            final_gather_ops,
            port_steps,
            output_buf: vec![0.0; ports.len],
            input_sources: wiring.sources.clone(),
            plan,
            structure,
            state_names: states.names,
            x0,
            fd_rhs_evals: 0,
            verify: None,
            blocks,
            warnings: Vec::new(),
        };
        model.initial_state_from_inputs(spec, &given);
        Ok(model)
    }

    /// Let objects whose initial state depends on their inputs read them at TStart, from the
    /// other objects' initial outputs ([`SimObject::initial_inputs`]), and recompute their
    /// defaults for the groups no `<InitialCondition>` gives. One pass: the outputs an object
    /// reads are those of the first defaults.
    fn initial_state_from_inputs(&mut self, spec: &ModelSpec<'_>, given: &[Vec<bool>]) {
        let t = spec.t_start;
        let before = self.x0.clone();
        self.evaluate_ports(t, &before);
        for (o, given) in given.iter().enumerate() {
            let range = self.state_range[o].clone();
            let base = self.input_base[o];
            let len = *self.input_offsets[o].last().unwrap();
            let e = Eval {
                t,
                x: &before[range.clone()],
                u: Inputs::new(&self.input_buf[base..base + len], &self.input_offsets[o]),
            };
            let obj = &mut self.objects[o];
            let Some(remarks) = obj.initial_inputs(&e) else { continue };
            let span = spec.object_spans[o];
            self.warnings.extend(remarks.into_iter().map(|message| Warning { span, message }));
            let mut start = range.start;
            for (g, group) in obj.states().iter().enumerate() {
                if !given[g] {
                    default_initial_state(spec, &**obj, g, &mut self.x0[start..start + group.width]);
                }
                start += group.width;
            }
        }
    }
}

/// The state vector's layout, in object order.
struct StateLayout {
    n: usize,
    /// Per object: where its states start (None for a stateless object).
    offset: Vec<Option<usize>>,
    /// Object indices of the stateful objects, in state order.
    stateful: Vec<usize>,
    /// Per object: its index among the stateful objects.
    stateful_index: Vec<Option<usize>>,
    /// `Obj.State` or `Obj.State[k]` for every state.
    names: Vec<String>,
}

impl StateLayout {
    fn new(objects: &[Box<dyn SimObject>]) -> Self {
        let nobj = objects.len();
        let mut layout = StateLayout {
            n: 0,
            offset: vec![None; nobj],
            stateful: Vec::new(),
            stateful_index: vec![None; nobj],
            names: Vec::new(),
        };
        for (i, o) in objects.iter().enumerate() {
            let ns = o.n_states();
            if ns == 0 {
                continue;
            }
            layout.offset[i] = Some(layout.n);
            layout.stateful_index[i] = Some(layout.stateful.len());
            layout.stateful.push(i);
            for g in o.states() {
                if g.width == 1 {
                    layout.names.push(format!("{}.{}", o.name(), g.name));
                } else {
                    for k in 0..g.width {
                        layout.names.push(format!("{}.{}[{k}]", o.name(), g.name));
                    }
                }
            }
            layout.n += ns;
        }
        layout
    }

    /// The stateful objects' ranges, as the linear solvers see them.
    fn ranges(&self, objects: &[Box<dyn SimObject>]) -> Vec<ObjectRange> {
        self.stateful
            .iter()
            .map(|&o| ObjectRange {
                name: objects[o].name().to_string(),
                offset: self.offset[o].unwrap(),
                len: objects[o].n_states(),
            })
            .collect()
    }
}

/// The input buffer's layout: each object's inputs in one slice, port after port.
struct InputLayout {
    /// Per object: its input ports' offsets within its slice, and the slice's length last.
    offsets: Vec<Vec<usize>>,
    /// Per object: where its slice starts.
    base: Vec<usize>,
    len: usize,
}

impl InputLayout {
    fn new(objects: &[Box<dyn SimObject>]) -> Self {
        let mut layout =
            InputLayout { offsets: Vec::with_capacity(objects.len()), base: Vec::with_capacity(objects.len()), len: 0 };
        for o in objects {
            let mut offs = vec![0];
            for p in o.inputs() {
                offs.push(offs.last().unwrap() + p.width);
            }
            layout.base.push(layout.len);
            layout.len += *offs.last().unwrap();
            layout.offsets.push(offs);
        }
        layout
    }
}

/// The output buffer's layout: the ports some input reads, in evaluation order.
struct PortLayout {
    steps: Vec<PortStep>,
    /// (object, port) → its place in the output buffer.
    offset: HashMap<(usize, usize), usize>,
    len: usize,
}

impl PortLayout {
    fn new(objects: &[Box<dyn SimObject>], wiring: &Wiring) -> Self {
        let mut layout = PortLayout { steps: Vec::new(), offset: HashMap::new(), len: 0 };
        for &(s, p) in &wiring.port_order {
            layout.offset.insert((s, p), layout.len);
            let width = objects[s].outputs()[p].width;
            let feedthrough = objects[s].output_feedthrough(p);
            layout.steps.push(PortStep {
                object: s,
                port: p,
                offset: layout.len,
                width,
                feedthrough,
                gather: feedthrough,
            });
            layout.len += width;
        }
        layout
    }
}

/// Every object's gathers (its range of them per object) and the input buffer with the
/// constant inputs written in.
fn plan_gathers(
    objects: &[Box<dyn SimObject>],
    wiring: &Wiring,
    inputs: &InputLayout,
    ports: &PortLayout,
) -> (Vec<GatherOp>, Vec<Range<usize>>, Vec<f64>) {
    let mut gather_ops: Vec<GatherOp> = Vec::new();
    let mut gather_range = Vec::with_capacity(objects.len());
    let mut input_buf = vec![0.0; inputs.len];
    for (i, o) in objects.iter().enumerate() {
        let first = gather_ops.len();
        for (p, src) in wiring.sources[i].iter().enumerate() {
            let dst = inputs.base[i] + inputs.offsets[i][p];
            let width = o.inputs()[p].width;
            match src {
                InputSource::Sum(terms) if terms.is_empty() => {
                    gather_ops.push(GatherOp { dst, src: 0, width, kind: GatherKind::Zero })
                }
                InputSource::Sum(terms) => gather_ops.extend(terms.iter().enumerate().map(|(k, t)| GatherOp {
                    dst,
                    src: ports.offset[t],
                    width,
                    kind: if k == 0 { GatherKind::Copy } else { GatherKind::Add },
                })),
                InputSource::Constant(v) => input_buf[dst..dst + width].copy_from_slice(v),
            }
        }
        let mut own = gather_ops.split_off(first);
        // Copies before adds, so that an input's first source is copied before the
        // others are added (the order within each kind is kept).
        own.sort_by_key(|op| op.kind != GatherKind::Copy);
        coalesce(&mut own);
        gather_ops.extend(own);
        gather_range.push(first..gather_ops.len());
    }
    (gather_ops, gather_range, input_buf)
}

/// Merges each copy that continues the previous one in both buffers into it (a spring's
/// `PosA` and `VelA` read a mass's adjacent `Pos` and `Vel`: one copy of 6).
fn coalesce(ops: &mut Vec<GatherOp>) {
    let mut out: Vec<GatherOp> = Vec::with_capacity(ops.len());
    for &op in ops.iter() {
        match out.last_mut() {
            Some(last)
                if last.kind == op.kind
                    && op.kind != GatherKind::Zero
                    && last.dst + last.width == op.dst
                    && last.src + last.width == op.src =>
            {
                last.width += op.width
            }
            _ => out.push(op),
        }
    }
    *ops = out;
}

/// The port step that writes each element of the output buffer (a coalesced copy can span
/// several ports).
struct SourceSteps {
    step_at: Vec<usize>,
}

impl SourceSteps {
    fn new(port_steps: &[PortStep], out_len: usize) -> Self {
        let mut step_at = vec![0usize; out_len];
        for (k, st) in port_steps.iter().enumerate() {
            step_at[st.offset..st.offset + st.width].fill(k);
        }
        SourceSteps { step_at }
    }

    /// The port steps that write what `op` reads, as a range (empty for a zero input).
    fn of(&self, op: &GatherOp) -> Range<usize> {
        if op.kind == GatherKind::Zero {
            return 0..0;
        }
        let steps = &self.step_at[op.src..op.src + op.width];
        let (lo, hi) = steps.iter().fold((usize::MAX, 0), |(lo, hi), &k| (lo.min(k), hi.max(k)));
        lo..hi + 1
    }
}

/// A feedthrough port need not gather again when no source of its object was evaluated
/// since the object's previous gather.
fn mark_regathers(
    port_steps: &mut [PortStep],
    gather_ops: &[GatherOp],
    gather_range: &[Range<usize>],
    sources: &SourceSteps,
) {
    let mut last_gathered: Vec<Option<usize>> = vec![None; gather_range.len()];
    for (k, st) in port_steps.iter_mut().enumerate() {
        if !st.feedthrough {
            continue;
        }
        if let Some(prev) = last_gathered[st.object] {
            let ops = &gather_ops[gather_range[st.object].clone()];
            // Some source written at a step in prev..k.
            st.gather = ops.iter().map(|op| sources.of(op)).any(|r| r.start < k && r.end > prev);
        }
        if st.gather {
            last_gathered[st.object] = Some(k);
        }
    }
}

/// The gathers still due after every port is evaluated. An object gathered before its last
/// feedthrough output, when every source it reads was evaluated before that, holds its
/// final inputs already.
fn final_gathers(
    port_steps: &[PortStep],
    gather_ops: &[GatherOp],
    gather_range: &[Range<usize>],
    sources: &SourceSteps,
) -> Vec<GatherOp> {
    let mut final_gather_ops = Vec::new();
    for (i, range) in gather_range.iter().enumerate() {
        let ops = &gather_ops[range.clone()];
        let last_gather = port_steps.iter().rposition(|st| st.object == i && st.gather);
        let last_source = ops.iter().filter(|op| op.kind != GatherKind::Zero).map(|op| sources.of(op).end - 1).max();
        let current = match (last_gather, last_source) {
            (Some(g), Some(src)) => src < g,
            (Some(_), None) => true,
            (None, _) => false,
        };
        if !current {
            final_gather_ops.extend_from_slice(ops);
        }
    }
    coalesce(&mut final_gather_ops);
    final_gather_ops
}

/// The Jacobian plan from the objects' block patterns and the wiring; under
/// `<Jacobian Policy="fd">` no block is analytical.
fn jacobian_plan(
    objects: &[Box<dyn SimObject>],
    wiring: &Wiring,
    states: &StateLayout,
    policy: JacobianPolicy,
) -> JacobianPlan {
    let n_states: Vec<usize> = objects.iter().map(|o| o.n_states()).collect();
    let input_widths: Vec<Vec<usize>> = objects.iter().map(|o| o.inputs().iter().map(|p| p.width).collect()).collect();
    let output_widths: Vec<Vec<usize>> =
        objects.iter().map(|o| o.outputs().iter().map(|p| p.width).collect()).collect();
    let sources: Vec<Vec<Vec<(usize, usize)>>> = wiring
        .sources
        .iter()
        .map(|ports| {
            ports
                .iter()
                .map(|s| match s {
                    InputSource::Sum(t) => t.clone(),
                    InputSource::Constant(_) => Vec::new(),
                })
                .collect()
        })
        .collect();
    let feedthrough: Vec<Vec<bool>> =
        objects.iter().map(|o| (0..o.outputs().len()).map(|p| o.output_feedthrough(p)).collect()).collect();
    let patterns = |o: usize, k: BlockKind| -> Option<CsrPattern> {
        let obj = &objects[o];
        match k {
            BlockKind::Fx => obj.jac_x_pattern(),
            BlockKind::Fu(p) => obj.jac_u_pattern(p),
            BlockKind::Yx(out) => obj.out_jac_x_pattern(out),
            BlockKind::Yu(out, p) => obj.out_jac_u_pattern(out, p),
        }
    };
    let analytical = |o: usize, k: BlockKind| -> bool {
        if policy == JacobianPolicy::Fd {
            return false;
        }
        let a = objects[o].analytical();
        match k {
            BlockKind::Fx => a.jac_x,
            BlockKind::Fu(_) => a.jac_u,
            BlockKind::Yx(_) => a.out_jac_x,
            BlockKind::Yu(..) => a.out_jac_u,
        }
    };
    JacobianPlan::build(&PlanInput {
        n: states.n,
        state_offset: &states.offset,
        n_states: &n_states,
        input_widths: &input_widths,
        output_widths: &output_widths,
        sources: &sources,
        feedthrough: &feedthrough,
        port_order: &wiring.port_order,
        patterns: &patterns,
        analytical: &analytical,
        stateful_index: &states.stateful_index,
    })
}

/// Under `<Jacobian Policy="analytical">`: one error per object whose blocks are not all
/// analytical, naming the derivatives it lacks.
fn lacking_analytical_blocks(
    objects: &[Box<dyn SimObject>],
    plan: &JacobianPlan,
    spec: &ModelSpec<'_>,
) -> Vec<InputError> {
    let mut lacking: Vec<(usize, Vec<&'static str>)> = Vec::new();
    for b in plan.blocks.iter().filter(|b| !b.analytical) {
        let what = match b.kind {
            BlockKind::Fx => "∂f/∂x",
            BlockKind::Fu(_) => "∂f/∂u",
            BlockKind::Yx(_) => "∂y/∂x",
            BlockKind::Yu(..) => "∂y/∂u",
        };
        match lacking.iter_mut().find(|(o, _)| *o == b.object) {
            Some((_, w)) if !w.contains(&what) => w.push(what),
            Some(_) => {}
            None => lacking.push((b.object, vec![what])),
        }
    }
    lacking
        .into_iter()
        .map(|(o, what)| {
            InputError::new(
                spec.object_spans[o],
                format!(
                    "<Jacobian Policy=\"analytical\">: '{}' ({}) has no analytical {}; use Policy=\"auto\" to fill it by differences",
                    objects[o].name(),
                    objects[o].type_name(),
                    what.join(", ")
                ),
            )
        })
        .collect()
}

impl FdScratch {
    /// Scratch for the largest block any of `objects` has.
    fn for_objects(objects: &[Box<dyn SimObject>]) -> Self {
        let max_states = objects.iter().map(|o| o.n_states()).max().unwrap_or(0);
        let max_input = objects.iter().flat_map(|o| o.inputs().iter().map(|p| p.width)).max().unwrap_or(0);
        let max_output = objects.iter().flat_map(|o| o.outputs().iter().map(|p| p.width)).max().unwrap_or(0);
        let max_inputs = objects.iter().map(|o| o.inputs().iter().map(|p| p.width).sum::<usize>()).max().unwrap_or(0);
        let max_arg = max_states.max(max_input);
        let max_fun = max_states.max(max_output);
        FdScratch {
            vp: vec![0.0; max_arg],
            f0: vec![0.0; max_fun],
            f1: vec![0.0; max_fun],
            f2: vec![0.0; max_fun],
            u: vec![0.0; max_inputs],
            x: vec![0.0; max_states],
        }
    }
}

/// What one Jacobian's differences cost in full right-hand sides: the objects difference
/// their own functions, so the object whose blocks need the most column groups sets it.
fn fd_rhs_per_jacobian(plan: &JacobianPlan, nobj: usize) -> u64 {
    let mut per_object = vec![0u64; nobj];
    for b in &plan.blocks {
        if let Some(f) = &b.fd {
            per_object[b.object] += f.n_groups() as u64;
        }
    }
    per_object.into_iter().max().unwrap_or(0)
}

/// The initial state: each object's defaults, overridden by `<InitialCondition>`, and which
/// groups the conditions give; a state with neither is an error.
fn initial_state(
    objects: &[Box<dyn SimObject>],
    state_offset: &[Option<usize>],
    spec: &ModelSpec<'_>,
    errors: &mut Vec<InputError>,
) -> (Vec<f64>, Vec<Vec<bool>>) {
    let n: usize = objects.iter().map(|o| o.n_states()).sum();
    let mut x0 = vec![0.0; n];
    let mut given: Vec<Vec<bool>> = objects.iter().map(|o| vec![false; o.states().len()]).collect();
    let lookup = Lookup::new(objects);
    for ic in spec.initial_conditions {
        match lookup.state(&ic.state) {
            Ok((o, g)) => {
                let w = objects[o].states()[g].width;
                if ic.values.len() != w {
                    errors.push(InputError::new(
                        ic.value_span,
                        format!(
                            "width mismatch: state {}.{} has width {w}, the initial condition has {} values",
                            ic.state.object,
                            ic.state.port,
                            ic.values.len()
                        ),
                    ));
                    // Reported once: not again as a missing initial condition.
                    given[o][g] = true;
                    continue;
                }
                let start: usize = objects[o].states()[..g].iter().map(|s| s.width).sum();
                let off = state_offset[o].unwrap() + start;
                x0[off..off + w].copy_from_slice(&ic.values);
                given[o][g] = true;
            }
            Err(e) => errors.push(e),
        }
    }
    for (o, obj) in objects.iter().enumerate() {
        let Some(off) = state_offset[o] else { continue };
        let mut start = off;
        for (g, spec_g) in obj.states().iter().enumerate() {
            let w = spec_g.width;
            if !given[o][g] && !default_initial_state(spec, &**obj, g, &mut x0[start..start + w]) {
                errors.push(InputError::new(
                    spec.object_spans[o],
                    format!(
                        "missing initial condition for {}.{} ({} has no default); add <InitialCondition {}.{}=\"…\"/> to <INITIALIZATION>",
                        obj.name(),
                        spec_g.name,
                        obj.type_name(),
                        obj.name(),
                        spec_g.name
                    ),
                ));
            }
            start += w;
        }
    }
    (x0, given)
}

/// [`SimObject::default_initial_state`], from the spec's cache when it has one.
fn default_initial_state(spec: &ModelSpec<'_>, obj: &dyn SimObject, group: usize, x0: &mut [f64]) -> bool {
    match spec.initial_states {
        Some(cache) => cache.default_initial_state(obj, group, x0),
        None => obj.default_initial_state(group, x0),
    }
}
