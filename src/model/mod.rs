//! A model: SimObjects wired by connections, laid out into one state vector, with its
//! right-hand side and Jacobian.
//!
//! The model owns the objects and every buffer an evaluation needs, sized at assembly:
//! evaluating f or J allocates nothing.

pub mod blocks;
pub mod fd;
pub mod jacobian;
pub mod verify;
pub mod wiring;

use crate::config::{
    ConnectionConfig, InitialConditionConfig, InputError, JacobianPolicy, PortRef, Span, StateSelection, Tolerances,
};
use crate::integrate::{JacobianStorage, OdeSystem, RhsError};
use crate::linalg::{CsrPattern, ObjectRange, SystemStructure};
use crate::objects::{Eval, Inputs, SimObject};
use jacobian::{BlockKind, JacobianPlan, PlanInput};
use petgraph::graphmap::UnGraphMap;
use wiring::{InputSource, Lookup};

/// Everything assembly needs besides the objects: the wiring and the initial conditions,
/// from the input file or from a [`crate::simulation::ModelBuilder`].
pub struct ModelSpec<'a> {
    /// `<Connection>` attributes, in input order.
    pub connections: &'a [ConnectionConfig],
    /// `<InitialCondition>` attributes, in input order.
    pub initial_conditions: &'a [InitialConditionConfig],
    /// Spans of the objects' `<Lib>` elements, in object order (0:0 for objects built in
    /// code).
    pub object_spans: Vec<Span>,
    /// Per object: `Treatment="explicit"` (its whole right-hand side is an IMEX method's
    /// explicit part).
    pub explicit: Vec<bool>,
    /// Where the Jacobian comes from.
    pub policy: JacobianPolicy,
}

/// An assembled model: the SimObjects, their wiring and state layout, the initial state, and the
/// Jacobian's pattern and evaluation plan; it is the [`OdeSystem`] the integrators advance.
pub struct Model {
    objects: Vec<Box<dyn SimObject>>,
    n: usize,
    state_offset: Vec<Option<usize>>,
    /// Per object: its states' range in the state vector (empty for a stateless object), so
    /// the evaluation loops need no call to ask an object its size.
    state_range: Vec<std::ops::Range<usize>>,
    /// Object indices of the stateful objects, in state order.
    stateful: Vec<usize>,
    /// Per object: input port offsets relative to the object's input slice.
    input_offsets: Vec<Vec<usize>>,
    input_base: Vec<usize>,
    input_buf: Vec<f64>,
    /// Every object's inputs as copies from the output buffer, object by object; constant
    /// inputs are written into `input_buf` once, at assembly.
    gather_ops: Vec<GatherOp>,
    /// Per object: its range of `gather_ops`.
    gather_range: Vec<std::ops::Range<usize>>,
    /// The gathers still due after the output ports are evaluated: those of every object
    /// not already gathered (before one of its feedthrough outputs) after all its sources.
    final_gather_ops: Vec<GatherOp>,
    /// Output ports to evaluate, in dependency order.
    port_steps: Vec<PortStep>,
    output_buf: Vec<f64>,
    plan: JacobianPlan,
    arena: Vec<f64>,
    fd: FdScratch,
    structure: SystemStructure,
    state_names: Vec<String>,
    x0: Vec<f64>,
    fd_rhs_evals: u64,
    fd_rhs_per_jac: u64,
    verify: Option<verify::VerifySettings>,
    blocks: Vec<blocks::JacobianBlock>,
    /// Per object: `Treatment="explicit"` (its whole right-hand side is the explicit part).
    explicit: Vec<bool>,
}

/// Output ports as (object, port), with the column names of their components.
pub type OutputSelection = (Vec<(usize, usize)>, Vec<String>);

/// Which part of the right-hand side an evaluation computes (an IMEX split; the other
/// methods use the sum).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Full,
    Implicit,
    Explicit,
}

/// One step of gathering inputs, planned at assembly so that an evaluation is a loop over
/// a flat list: `input_buf[dst..dst + width]` = (or +=) `output_buf[src..src + width]`.
#[derive(Clone, Copy, Debug)]
struct GatherOp {
    dst: usize,
    src: usize,
    width: usize,
    kind: GatherKind,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum GatherKind {
    /// The first (usually only) source of an input.
    Copy,
    /// A further source of a summed input.
    Add,
    /// An input summed from no source.
    Zero,
}

/// An output port to evaluate: its object, port, place in the output buffer, width,
/// whether it reads the object's inputs, and whether they are gathered first (a
/// feedthrough port whose object's inputs were not gathered yet in this evaluation, or
/// some of whose sources changed since).
#[derive(Clone, Copy, Debug)]
struct PortStep {
    object: usize,
    port: usize,
    offset: usize,
    width: usize,
    feedthrough: bool,
    gather: bool,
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

pub(crate) struct FdScratch {
    vp: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
    f2: Vec<f64>,
    u: Vec<f64>,
    x: Vec<f64>,
}

impl Model {
    /// Wire the objects, lay out the states, resolve initial conditions and compute the
    /// Jacobian's pattern and plans. All errors are collected.
    pub fn assemble(objects: Vec<Box<dyn SimObject>>, spec: &ModelSpec<'_>) -> Result<Model, Vec<InputError>> {
        let wiring = wiring::resolve(&objects, &spec.object_spans, spec.connections)?;
        let nobj = objects.len();

        // State layout in object order.
        let mut state_offset = vec![None; nobj];
        let mut stateful = Vec::new();
        let mut stateful_index = vec![None; nobj];
        let mut n = 0;
        let mut state_names = Vec::new();
        for (i, o) in objects.iter().enumerate() {
            let ns = o.n_states();
            if ns > 0 {
                state_offset[i] = Some(n);
                stateful_index[i] = Some(stateful.len());
                stateful.push(i);
                for g in o.states() {
                    if g.width == 1 {
                        state_names.push(format!("{}.{}", o.name(), g.name));
                    } else {
                        for k in 0..g.width {
                            state_names.push(format!("{}.{}[{k}]", o.name(), g.name));
                        }
                    }
                }
                n += ns;
            }
        }

        // Input buffers and gather plans; output buffer for the ports that are read.
        let mut input_offsets = Vec::with_capacity(nobj);
        let mut input_base = Vec::with_capacity(nobj);
        let mut in_len = 0;
        for o in &objects {
            let mut offs = vec![0];
            for p in o.inputs() {
                offs.push(offs.last().unwrap() + p.width);
            }
            input_base.push(in_len);
            in_len += *offs.last().unwrap();
            input_offsets.push(offs);
        }
        let mut out_offset = std::collections::HashMap::new();
        let mut port_steps = Vec::new();
        let mut out_len = 0;
        for &(s, p) in &wiring.port_order {
            out_offset.insert((s, p), out_len);
            let width = objects[s].outputs()[p].width;
            let feedthrough = objects[s].output_feedthrough(p);
            port_steps.push(PortStep { object: s, port: p, offset: out_len, width, feedthrough, gather: feedthrough });
            out_len += width;
        }
        let mut gather_ops: Vec<GatherOp> = Vec::new();
        let mut gather_range = Vec::with_capacity(nobj);
        let mut input_buf = vec![0.0; in_len];
        for (i, o) in objects.iter().enumerate() {
            let first = gather_ops.len();
            for (p, src) in wiring.sources[i].iter().enumerate() {
                let dst = input_base[i] + input_offsets[i][p];
                let width = o.inputs()[p].width;
                match src {
                    InputSource::Sum(terms) if terms.is_empty() => {
                        gather_ops.push(GatherOp { dst, src: 0, width, kind: GatherKind::Zero })
                    }
                    InputSource::Sum(terms) => gather_ops.extend(terms.iter().enumerate().map(|(k, t)| GatherOp {
                        dst,
                        src: out_offset[t],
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
        // An object gathered before its last feedthrough output, when every source it reads
        // was evaluated before that, holds its final inputs already.
        // The port step that writes each element of the output buffer (a coalesced copy can
        // span several ports).
        let mut step_at = vec![0usize; out_len];
        for (k, st) in port_steps.iter().enumerate() {
            step_at[st.offset..st.offset + st.width].fill(k);
        }
        let source_steps = |op: &GatherOp| -> std::ops::Range<usize> {
            if op.kind == GatherKind::Zero {
                return 0..0;
            }
            let steps = &step_at[op.src..op.src + op.width];
            let (lo, hi) = steps.iter().fold((usize::MAX, 0), |(lo, hi), &k| (lo.min(k), hi.max(k)));
            lo..hi + 1
        };
        // A feedthrough port need not gather again when no source of its object was
        // evaluated since the object's previous gather.
        let mut last_gathered: Vec<Option<usize>> = vec![None; nobj];
        for (k, st) in port_steps.iter_mut().enumerate() {
            if !st.feedthrough {
                continue;
            }
            if let Some(prev) = last_gathered[st.object] {
                let ops = &gather_ops[gather_range[st.object].clone()];
                // Some source written at a step in prev..k.
                st.gather = ops.iter().map(source_steps).any(|r| r.start < k && r.end > prev);
            }
            if st.gather {
                last_gathered[st.object] = Some(k);
            }
        }
        let mut final_gather_ops = Vec::new();
        for (i, range) in gather_range.iter().enumerate() {
            let ops = &gather_ops[range.clone()];
            let last_gather = port_steps.iter().rposition(|st| st.object == i && st.gather);
            let last_source =
                ops.iter().filter(|op| op.kind != GatherKind::Zero).map(|op| source_steps(op).end - 1).max();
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

        // Jacobian plan.
        let policy = spec.policy;
        let n_states: Vec<usize> = objects.iter().map(|o| o.n_states()).collect();
        let input_widths: Vec<Vec<usize>> =
            objects.iter().map(|o| o.inputs().iter().map(|p| p.width).collect()).collect();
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
        let plan = JacobianPlan::build(&PlanInput {
            n,
            state_offset: &state_offset,
            n_states: &n_states,
            input_widths: &input_widths,
            output_widths: &output_widths,
            sources: &sources,
            feedthrough: &feedthrough,
            port_order: &wiring.port_order,
            patterns: &patterns,
            analytical: &analytical,
            stateful_index: &stateful_index,
        });

        let mut errors = Vec::new();
        if policy == JacobianPolicy::Analytical {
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
            for (o, what) in lacking {
                errors.push(InputError::new(
                    spec.object_spans[o],
                    format!(
                        "<Jacobian Policy=\"analytical\">: '{}' ({}) has no analytical {}; use Policy=\"auto\" to fill it by differences",
                        objects[o].name(),
                        objects[o].type_name(),
                        what.join(", ")
                    ),
                ));
            }
        }

        // Initial state: object defaults, overridden by <InitialCondition>.
        let x0 = initial_state(&objects, &state_offset, spec, &mut errors);
        if !errors.is_empty() {
            return Err(errors);
        }

        let ranges = stateful
            .iter()
            .map(|&o| ObjectRange {
                name: objects[o].name().to_string(),
                offset: state_offset[o].unwrap(),
                len: n_states[o],
            })
            .collect();
        let structure = SystemStructure {
            pattern: plan.solver_pattern.clone(),
            objects: ranges,
            couplings: plan.couplings.clone(),
        };

        let max_arg = n_states.iter().chain(input_widths.iter().flatten()).copied().max().unwrap_or(0);
        let max_fun = n_states.iter().chain(output_widths.iter().flatten()).copied().max().unwrap_or(0);
        let max_in = input_offsets.iter().map(|o| *o.last().unwrap()).max().unwrap_or(0);
        let fd = FdScratch {
            vp: vec![0.0; max_arg],
            f0: vec![0.0; max_fun],
            f1: vec![0.0; max_fun],
            f2: vec![0.0; max_fun],
            u: vec![0.0; max_in],
            x: vec![0.0; n_states.iter().copied().max().unwrap_or(0)],
        };
        let mut per_object = vec![0u64; nobj];
        for b in &plan.blocks {
            if let Some(f) = &b.fd {
                per_object[b.object] += f.n_groups() as u64;
            }
        }
        let fd_rhs_per_jac = per_object.into_iter().max().unwrap_or(0);
        let arena = vec![0.0; plan.arena_len];
        let state_range =
            state_offset.iter().zip(&objects).map(|(off, o)| off.map_or(0..0, |off| off..off + o.n_states())).collect();

        Ok(Model {
            objects,
            n,
            state_range,
            state_offset,
            stateful,
            input_offsets,
            input_base,
            input_buf,
            gather_ops,
            gather_range,
            final_gather_ops,
            port_steps,
            output_buf: vec![0.0; out_len],
            plan,
            arena,
            fd,
            structure,
            state_names,
            x0,
            fd_rhs_evals: 0,
            fd_rhs_per_jac,
            verify: None,
            blocks: Vec::new(),
            explicit: (0..nobj).map(|i| spec.explicit.get(i).copied().unwrap_or(false)).collect(),
        })
        .map(|mut m: Model| {
            m.blocks = blocks::jacobian_blocks(&m.structure, &m.plan.exact_pattern);
            m
        })
    }

    /// The size N of the state vector.
    pub fn n_states(&self) -> usize {
        self.n
    }
    /// The SimObjects, in input order.
    pub fn objects(&self) -> &[Box<dyn SimObject>] {
        &self.objects
    }
    /// `Obj.State` or `Obj.State[i]` for every state, in state order.
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }
    /// The initial state: `<InitialCondition>` values, else each object's defaults.
    pub fn initial_state(&self) -> &[f64] {
        &self.x0
    }
    /// J's pattern and the stateful objects' ranges and couplings, as the linear solvers analyse
    /// them.
    pub fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    /// J as object blocks and link blocks (views into the CSR values).
    pub fn jacobian_blocks(&self) -> &[blocks::JacobianBlock] {
        &self.blocks
    }

    /// J's structurally non-zero entries (the solver pattern adds the diagonal).
    pub fn exact_pattern(&self) -> &CsrPattern {
        &self.plan.exact_pattern
    }
    /// ∂f/∂x at (t, x) as an sprs CSR matrix in the exact pattern (no forced diagonal).
    pub fn jacobian_csmat(&mut self, t: f64, x: &[f64]) -> Result<sprs::CsMat<f64>, RhsError> {
        let mut jac = JacobianStorage::new(&self.structure, false);
        self.jacobian(t, x, &mut jac)?;
        let exact = &self.plan.exact_pattern;
        let full = &self.structure.pattern;
        let data: Vec<f64> = exact.entries().map(|(i, j)| full.find(i, j).map_or(0.0, |k| jac.values[k])).collect();
        let n = self.n;
        Ok(sprs::CsMat::new((n, n), exact.row_ptr().to_vec(), exact.col_idx().to_vec(), data))
    }

    /// True when every derivative block is analytical, so J needs no difference quotients (never
    /// under `<Jacobian Policy="fd">`).
    pub fn jacobian_is_fully_analytical(&self) -> bool {
        self.plan.blocks.iter().all(|b| b.analytical)
    }
    /// The coupling graph of the stateful objects (nodes: indices into `structure().objects`).
    pub fn coupling_graph(&self) -> UnGraphMap<usize, ()> {
        let mut g = UnGraphMap::new();
        for i in 0..self.stateful.len() {
            g.add_node(i);
        }
        for &(a, b) in &self.plan.couplings {
            g.add_edge(a, b, ());
        }
        g
    }

    /// Number of connected components of the coupling graph.
    pub fn n_components(&self) -> usize {
        petgraph::algo::connected_components(&self.coupling_graph())
    }

    /// Global state indices and column names for an observer's selection.
    pub fn select_states(&self, sel: &StateSelection) -> Result<Vec<usize>, Vec<InputError>> {
        match sel {
            StateSelection::All => Ok((0..self.n).collect()),
            StateSelection::List(refs) => {
                let lookup = Lookup::new(&self.objects);
                let mut idx = Vec::new();
                let mut errors = Vec::new();
                for r in refs {
                    let o = match lookup.object(r) {
                        Ok(o) => o,
                        Err(e) => {
                            errors.push(e);
                            continue;
                        }
                    };
                    let Some(off) = self.state_offset[o] else {
                        errors.push(InputError::new(r.span, format!("'{}' has no states to observe", r.object)));
                        continue;
                    };
                    if r.port.is_empty() {
                        idx.extend(off..off + self.objects[o].n_states());
                        continue;
                    }
                    match lookup.state(r) {
                        Ok((_, g)) => {
                            let start: usize = self.objects[o].states()[..g].iter().map(|s| s.width).sum();
                            let w = self.objects[o].states()[g].width;
                            idx.extend(off + start..off + start + w);
                        }
                        Err(e) => errors.push(e),
                    }
                }
                if errors.is_empty() {
                    Ok(idx)
                } else {
                    Err(errors)
                }
            }
        }
    }

    /// The output ports an observer's `Outputs` names, as (object, port), and their column
    /// names `Obj.Port[k]`.
    pub fn select_outputs(&self, refs: &[PortRef]) -> Result<OutputSelection, Vec<InputError>> {
        let lookup = Lookup::new(&self.objects);
        let mut ports = Vec::new();
        let mut names = Vec::new();
        let mut errors = Vec::new();
        for r in refs {
            match lookup.output(r) {
                Ok((o, p)) => {
                    ports.push((o, p));
                    let spec = &self.objects[o].outputs()[p];
                    names.extend((0..spec.width).map(|k| format!("{}.{}[{k}]", r.object, spec.name)));
                }
                Err(e) => errors.push(e),
            }
        }
        if errors.is_empty() {
            Ok((ports, names))
        } else {
            Err(errors)
        }
    }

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

    /// The per-state absolute tolerances.
    pub fn abs_tol_vector(&self, tol: &Tolerances) -> Result<Vec<f64>, Vec<InputError>> {
        let mut v = vec![tol.abs_tol; self.n];
        let lookup = Lookup::new(&self.objects);
        let mut errors = Vec::new();
        for e in &tol.per_state {
            match lookup.state(&e.state) {
                Ok((o, g)) => {
                    let off = self.state_offset[o].unwrap();
                    let start: usize = self.objects[o].states()[..g].iter().map(|s| s.width).sum();
                    let w = self.objects[o].states()[g].width;
                    v[off + start..off + start + w].fill(e.value);
                }
                Err(err) => errors.push(err),
            }
        }
        if errors.is_empty() {
            Ok(v)
        } else {
            Err(errors)
        }
    }

    fn gather_inputs(&mut self, obj: usize) {
        let ops = &self.gather_ops[self.gather_range[obj].clone()];
        gather(ops, &self.output_buf, &mut self.input_buf);
    }

    fn object_x<'a>(&self, x: &'a [f64], obj: usize) -> &'a [f64] {
        &x[self.state_range[obj].clone()]
    }

    /// Evaluate every output port that some input reads, then gather every object's inputs.
    fn evaluate_ports(&mut self, t: f64, x: &[f64]) {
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

fn initial_state(
    objects: &[Box<dyn SimObject>],
    state_offset: &[Option<usize>],
    spec: &ModelSpec<'_>,
    errors: &mut Vec<InputError>,
) -> Vec<f64> {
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
            if !given[o][g] && !obj.default_initial_state(g, &mut x0[start..start + w]) {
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
    x0
}

impl Model {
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
