//! `component`: one direct solve per connected component of the SimObject coupling graph.
//!
//! The stateful SimObjects are the nodes; the edges are the port-Jacobian couplings plus
//! every pattern entry between two objects (so the solve is exact even when a coupling is
//! missing from the list). Components share no row of `I − γJ`, so each is an independent
//! system. Within a component the objects are laid out breadth-first from a
//! pseudo-peripheral object (the Cuthill–McKee walk of
//! [`crate::linalg::ordering::rcm::cuthill_mckee_components`]),
//! which is itself bandwidth-reducing: a chain comes out in chain order, a ring or junction
//! as a band of two or three objects per level.
//!
//! Per component the local solver is one of the FhSim 3.1 manual's solver table:
//! - dense LU ([`DenseSolver`] on the CSR values), always for a single SimObject or
//!   ≤ `dense_max` (64) states;
//! - block Thomas when a correction-free block partition exists in the breadth-first
//!   layout (the smallest block size with at least three blocks, so possibly coarser than
//!   an object);
//! - the Woodbury-corrected block Thomas when near-tridiagonal detection accepts the
//!   breadth-first or the state-order layout;
//!
//! taking, among those the sparsity allows, the lowest cost estimate (see
//! `choose_local_solver`).
//!
//! Each local solver is analysed on the component's own [`SystemStructure`] and fed the
//! component's CSR values through a gather map; no N×N matrix is formed.

use super::blocktri::{
    dense_flops, smallest_tridiagonal_block_size, thomas_flops, BlockPartition, BlockTriParams, BlockTriSolver,
};
use super::cost::{dense_seconds, thomas_seconds, woodbury_seconds};
use super::dense::DenseSolver;
use super::neartri::{detect_near_tridiagonal, woodbury_flops, NearTriParams, NearTriSolver, NearTriStructure};
use super::ordering::rcm::cuthill_mckee_components;
use super::{
    CsrPattern, Jacobian, LinearSolver, LinearSolverError, LinearSolverStats, ObjectRange, SolverDescription,
    StructureError, SystemStructure,
};

const SOLVER: &str = "component";

/// The cost model's time to gather one value into a component's local CSR array (s).
const GATHER_S: f64 = 1e-9;

/// Analysis options of [`ComponentSolver`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ComponentParams {
    /// Use the runtime-size Thomas kernel in block-Thomas and Woodbury components.
    pub force_heap: bool,
    /// Components of at most this many states use dense LU (the FhSim 3.1 manual's 64).
    pub dense_max: usize,
}

impl Default for ComponentParams {
    fn default() -> Self {
        ComponentParams { force_heap: false, dense_max: 64 }
    }
}

/// One connected component and its local solver.
struct Component {
    /// `states[local] = global`.
    states: Vec<usize>,
    /// Global CSR index of each entry of the local pattern.
    csr: Vec<usize>,
    /// `Some(k0)` when `csr` is `k0, k0 + 1, …` and `states` is an increasing run too (a
    /// component in state order, e.g. a whole chain): its values and right-hand side are
    /// then slices of the global ones, used in place instead of copied.
    contiguous_from: Option<usize>,
    pattern: CsrPattern,
    values: Vec<f64>,
    rhs: Vec<f64>,
    solver: Box<dyn LinearSolver>,
    /// The cost model's estimate of its local factorization and solve (seconds).
    seconds: f64,
}

/// The `component` solver.
pub struct ComponentSolver {
    components: Vec<Component>,
    stats: LinearSolverStats,
}

/// `owner[state]` = index of the object whose range holds it.
fn state_owners(structure: &SystemStructure) -> Result<Vec<usize>, StructureError> {
    let n = structure.n();
    if structure.objects.is_empty() {
        return Ok(vec![0; n]);
    }
    let mut owner = vec![usize::MAX; n];
    for (o, r) in structure.objects.iter().enumerate() {
        for s in r.offset..r.offset + r.len {
            match owner.get_mut(s) {
                Some(slot) if *slot == usize::MAX => *slot = o,
                _ => {
                    return Err(StructureError::Invalid {
                        solver: SOLVER,
                        reason: format!("object {} overlaps another or exceeds the {n} states", r.name),
                    })
                }
            }
        }
    }
    if let Some(s) = owner.iter().position(|&o| o == usize::MAX) {
        return Err(StructureError::Invalid { solver: SOLVER, reason: format!("state {s} belongs to no object") });
    }
    Ok(owner)
}

impl ComponentSolver {
    /// Analysis: the connected components of the SimObject coupling graph (couplings plus pattern
    /// entries between objects), each with its own local solver chosen by cost. Fails when a state
    /// belongs to no object or a coupling names a missing object.
    pub fn analyse(structure: &SystemStructure, params: ComponentParams) -> Result<Self, StructureError> {
        let n = structure.n();
        let owner = state_owners(structure)?;
        let objects: Vec<ObjectRange> = if structure.objects.is_empty() {
            vec![ObjectRange { name: "system".into(), offset: 0, len: n }]
        } else {
            structure.objects.clone()
        };
        let m = objects.len();
        let mut edges: Vec<(usize, usize)> = (0..m).map(|o| (o, o)).collect();
        for &(a, b) in &structure.couplings {
            if a >= m || b >= m {
                return Err(StructureError::Invalid {
                    solver: SOLVER,
                    reason: format!("coupling ({a}, {b}) names an object that does not exist"),
                });
            }
            edges.push((a, b));
        }
        edges.extend(structure.pattern.entries().map(|(i, j)| (owner[i], owner[j])).filter(|(a, b)| a != b));
        let object_graph = CsrPattern::from_entries(m, m, edges);

        let mut scratch = LocalScratch { local_of: vec![usize::MAX; n], local_object: vec![usize::MAX; m] };
        let mut components = Vec::new();
        for bfs_objects in cuthill_mckee_components(&object_graph) {
            let bfs = LocalSystem::build(structure, &objects, &object_graph, &bfs_objects, &mut scratch);
            let mut state_order = bfs_objects.clone();
            state_order.sort_unstable();
            let natural = (state_order != bfs_objects)
                .then(|| LocalSystem::build(structure, &objects, &object_graph, &state_order, &mut scratch));
            components.push(choose_local_solver(bfs, natural, params)?);
        }
        Ok(ComponentSolver { components, stats: LinearSolverStats::default() })
    }

    /// The cost model's estimate of a factorization and a solve: the local solvers' estimates
    /// ([`crate::linalg::cost`]) and a gather of each component's values.
    pub fn estimated_seconds(&self) -> f64 {
        self.components.iter().map(|c| c.seconds + GATHER_S * c.csr.len() as f64).sum()
    }

    /// The local solvers' descriptions, in component order.
    pub fn local_solvers(&self) -> Vec<SolverDescription> {
        self.components.iter().map(|c| c.solver.describe()).collect()
    }
}

/// Index maps reused across components (sized once for the whole system).
struct LocalScratch {
    /// Global state → local state of the component being built.
    local_of: Vec<usize>,
    /// Global object → local object.
    local_object: Vec<usize>,
}

/// One component laid out in a given object order.
struct LocalSystem {
    /// `states[local] = global`.
    states: Vec<usize>,
    /// Global CSR index of each local pattern entry.
    csr: Vec<usize>,
    structure: SystemStructure,
}

impl LocalSystem {
    fn build(
        global: &SystemStructure,
        objects: &[ObjectRange],
        object_graph: &CsrPattern,
        order: &[usize],
        scratch: &mut LocalScratch,
    ) -> Self {
        let states: Vec<usize> =
            order.iter().flat_map(|&o| objects[o].offset..objects[o].offset + objects[o].len).collect();
        for (l, &g) in states.iter().enumerate() {
            scratch.local_of[g] = l;
        }
        for (l, &o) in order.iter().enumerate() {
            scratch.local_object[o] = l;
        }
        // Local entries sorted as CsrPattern::from_entries stores them.
        let mut entries: Vec<(usize, usize, usize)> = Vec::new();
        for (l, &g) in states.iter().enumerate() {
            for k in global.pattern.row_range(g) {
                entries.push((l, scratch.local_of[global.pattern.col_idx()[k]], k));
            }
        }
        entries.sort_unstable();
        let nc = states.len();
        let pattern = CsrPattern::from_entries(nc, nc, entries.iter().map(|&(i, j, _)| (i, j)));
        let csr = entries.iter().map(|&(_, _, k)| k).collect();
        let mut offset = 0;
        let local_objects = order
            .iter()
            .map(|&o| {
                let r = ObjectRange { name: objects[o].name.clone(), offset, len: objects[o].len };
                offset += objects[o].len;
                r
            })
            .collect();
        let mut couplings: Vec<(usize, usize)> = order
            .iter()
            .flat_map(|&a| object_graph.row(a).iter().map(move |&b| (a, b)))
            .filter(|&(a, b)| a < b)
            .map(|(a, b)| {
                let (x, y) = (scratch.local_object[a], scratch.local_object[b]);
                (x.min(y), x.max(y))
            })
            .collect();
        couplings.sort_unstable();
        LocalSystem { states, csr, structure: SystemStructure { pattern, objects: local_objects, couplings } }
    }
}

/// Per component, the local solvers of the FhSim 3.1 manual's solver table that its sparsity allows — dense LU
/// (always, and alone for a single SimObject or ≤ `dense_max` states), block Thomas on a
/// correction-free partition of the breadth-first layout (at least three blocks), and the
/// Woodbury-corrected block Thomas in the breadth-first or the state-order layout — and,
/// among those, the one with the lowest factorization cost estimate. (The FhSim 3.1 manual only says
/// which kinds may serve a component; picking by cost matters for rings: of 6-state bodies
/// the breadth-first band with blocks of two bodies is 1.5× faster than the Woodbury path,
/// of 13-state bodies the Woodbury path in ring order is 1.4× faster than that band.)
fn choose_local_solver(
    bfs: LocalSystem,
    natural: Option<LocalSystem>,
    params: ComponentParams,
) -> Result<Component, StructureError> {
    enum Choice {
        Dense,
        BlockTri(usize),
        NearTri(NearTriStructure, bool),
    }
    let nc = bfs.structure.n();
    let n_objects = bfs.structure.objects.len();
    let mut best = (dense_flops(nc), Choice::Dense);
    if n_objects > 1 && nc > params.dense_max {
        if let Ok(bs) = smallest_tridiagonal_block_size(&bfs.structure.pattern, nc, 3) {
            let cost = thomas_flops(nc.div_ceil(bs), bs);
            if cost < best.0 {
                best = (cost, Choice::BlockTri(bs));
            }
        }
        for (system, is_natural) in [(Some(&bfs), false), (natural.as_ref(), true)] {
            if let Some(Ok(layout)) = system.map(|s| detect_near_tridiagonal(&s.structure)) {
                let cost = woodbury_flops(layout.n_blocks, layout.block_size, layout.rank);
                if cost < best.0 {
                    best = (cost, Choice::NearTri(layout, is_natural));
                }
            }
        }
    }
    let seconds = match &best.1 {
        Choice::Dense => dense_seconds(nc),
        Choice::BlockTri(bs) => thomas_seconds(nc.div_ceil(*bs), *bs),
        Choice::NearTri(l, _) => woodbury_seconds(l.n_blocks, l.block_size, l.rank),
    };
    let (system, solver): (LocalSystem, Box<dyn LinearSolver>) = match best.1 {
        Choice::Dense => (bfs, Box::new(DenseSolver::new(nc))),
        Choice::BlockTri(bs) => {
            let partition = BlockPartition::uniform(nc, bs);
            let params = BlockTriParams { force_heap: params.force_heap };
            let solver = BlockTriSolver::with_partition(&bfs.structure, partition, params)?;
            (bfs, Box::new(solver))
        }
        Choice::NearTri(layout, is_natural) => {
            let system = if is_natural { natural.expect("natural layout exists") } else { bfs };
            let params = NearTriParams { force_heap: params.force_heap };
            let solver = NearTriSolver::with_structure(&system.structure, layout, params)?;
            (system, Box::new(solver))
        }
    };
    let LocalSystem { states, csr, structure } = system;
    let in_order = |v: &[usize]| v.iter().enumerate().all(|(t, &k)| k == v[0] + t);
    let contiguous_from = (!csr.is_empty() && in_order(&csr) && in_order(&states)).then(|| csr[0]);
    Ok(Component {
        contiguous_from,
        values: if contiguous_from.is_some() { Vec::new() } else { vec![0.0; csr.len()] },
        rhs: if contiguous_from.is_some() { Vec::new() } else { vec![0.0; states.len()] },
        pattern: structure.pattern,
        states,
        csr,
        solver,
        seconds,
    })
}

fn summary(d: &SolverDescription) -> String {
    match (d.block_size, d.n_blocks) {
        (Some(bs), Some(nb)) => format!("{}({nb}×{bs})", d.name),
        _ => d.name.clone(),
    }
}

impl LinearSolver for ComponentSolver {
    fn describe(&self) -> SolverDescription {
        // Runs of equal local solvers are counted: "3 × block_tridiagonal(10×6), dense".
        let mut parts: Vec<(String, usize)> = Vec::new();
        for c in &self.components {
            let s = summary(&c.solver.describe());
            match parts.last_mut() {
                Some((last, count)) if *last == s => *count += 1,
                _ => parts.push((s, 1)),
            }
        }
        let detail = parts
            .into_iter()
            .map(|(s, count)| if count > 1 { format!("{count} × {s}") } else { s })
            .collect::<Vec<_>>()
            .join(", ");
        SolverDescription {
            name: SOLVER.into(),
            n_components: Some(self.components.len()),
            detail,
            ..Default::default()
        }
    }

    fn factorize(&mut self, gamma: f64, jac: &Jacobian<'_>) -> Result<(), LinearSolverError> {
        self.stats.factorizations += 1;
        for c in &mut self.components {
            let values = match c.contiguous_from {
                Some(k0) => &jac.values[k0..k0 + c.csr.len()],
                None => {
                    for (v, &k) in c.values.iter_mut().zip(&c.csr) {
                        *v = jac.values[k];
                    }
                    &c.values
                }
            };
            let local = Jacobian { pattern: &c.pattern, values, dense: None };
            c.solver.factorize(gamma, &local).map_err(|e| match e {
                LinearSolverError::Singular { row, pivot, .. } => LinearSolverError::Singular {
                    solver: SOLVER,
                    row: c.states.get(row).copied().unwrap_or(row),
                    pivot,
                },
                LinearSolverError::NotFinite { .. } => LinearSolverError::NotFinite { solver: SOLVER },
                other => other,
            })?;
        }
        Ok(())
    }

    fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), LinearSolverError> {
        self.stats.solves += 1;
        for c in &mut self.components {
            if c.contiguous_from.is_some() {
                c.solver.solve_in_place(&mut b[c.states[0]..c.states[0] + c.states.len()])?;
                continue;
            }
            for (r, &g) in c.rhs.iter_mut().zip(&c.states) {
                *r = b[g];
            }
            c.solver.solve_in_place(&mut c.rhs)?;
            for (r, &g) in c.rhs.iter().zip(&c.states) {
                b[g] = *r;
            }
        }
        Ok(())
    }

    /// Each component's solver's history, in component order.
    fn save_history(&self) -> crate::checkpoint::Value {
        crate::checkpoint::Value::List(self.components.iter().map(|c| c.solver.save_history()).collect())
    }

    fn load_history(&mut self, saved: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        use crate::checkpoint::{PersistError, Value};
        let Value::List(parts) = saved else { return Err(PersistError::new("expected a list of components")) };
        if parts.len() != self.components.len() {
            return Err(PersistError::new(format!(
                "{} components where this run has {}",
                parts.len(),
                self.components.len()
            )));
        }
        for (k, (c, v)) in self.components.iter_mut().zip(parts).enumerate() {
            c.solver.load_history(v).map_err(|e| e.within(&k.to_string()))?;
        }
        Ok(())
    }

    fn stats(&self) -> LinearSolverStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::testing::{self, Conditioning, XorShift64};

    fn check(
        structure: &SystemStructure,
        params: ComponentParams,
        seed: u64,
    ) -> (SolverDescription, Vec<SolverDescription>) {
        let mut solver = ComponentSolver::analyse(structure, params).unwrap();
        let mut rng = XorShift64::new(seed);
        for (gamma, cond) in testing::value_cases() {
            let values = testing::random_jacobian(&structure.pattern, &mut rng, cond);
            let err = testing::solve_error_against_dense(&mut solver, structure, gamma, &values, &mut rng).unwrap();
            assert!(err < 1e-10, "relative error {err:e} ({cond:?}, {:?})", solver.describe());
        }
        (solver.describe(), solver.local_solvers())
    }

    #[test]
    fn chains_are_block_thomas_in_chain_order() {
        for size in [6, 13] {
            for n in [1, 2, 3, 10] {
                let (d, locals) = check(&testing::chain(n, size, true), ComponentParams::default(), n as u64);
                assert_eq!(d.n_components, Some(1));
                if n * size <= 64 {
                    assert_eq!(locals[0].name, "dense");
                } else {
                    assert_eq!((locals[0].name.as_str(), locals[0].block_size), ("block_tridiagonal", Some(size)));
                }
            }
        }
        // A scrambled state order is walked in chain order all the same.
        let (_, locals) = check(&testing::scrambled_chain(20, 6), ComponentParams::default(), 5);
        assert_eq!((locals[0].name.as_str(), locals[0].block_size), ("block_tridiagonal", Some(6)));
    }

    #[test]
    fn rings_and_junctions_become_coarser_bands() {
        // BFS from one object of a ring visits two per level: blocks of two objects.
        let (_, locals) = check(&testing::ring(20, 6, true), ComponentParams::default(), 1);
        assert_eq!((locals[0].name.as_str(), locals[0].block_size), ("block_tridiagonal", Some(12)));
        // Rings of 13-state bodies: the Woodbury path in ring order is cheaper.
        let (_, locals) = check(&testing::ring(20, 13, true), ComponentParams::default(), 13);
        assert_eq!((locals[0].name.as_str(), locals[0].block_size), ("near_tridiagonal", Some(13)));
        // Odd ring: the last block is padded.
        let (_, locals) = check(&testing::ring(21, 6, true), ComponentParams::default(), 2);
        assert_eq!(locals[0].name, "block_tridiagonal");
        for s in [testing::t_junction(12, 5, 6, true), testing::psi_junction(15, 4, 13, true)] {
            let (_, locals) = check(&s, ComponentParams::default(), 3);
            assert!(["block_tridiagonal", "near_tridiagonal"].contains(&locals[0].name.as_str()), "{locals:?}");
        }
        check(&testing::ring(12, 6, true), ComponentParams { force_heap: true, dense_max: 0 }, 4);
    }

    #[test]
    fn mass_spring_topologies() {
        let (_, locals) = check(&testing::mass_spring_chain(20, true), ComponentParams::default(), 11);
        assert_eq!((locals[0].name.as_str(), locals[0].block_size), ("block_tridiagonal", Some(6)));
        let (_, locals) = check(&testing::mass_spring_ring(20, true), ComponentParams::default(), 12);
        assert!(["block_tridiagonal", "near_tridiagonal"].contains(&locals[0].name.as_str()), "{locals:?}");
    }

    #[test]
    fn independent_groups_are_separate_components() {
        let s = testing::groups(&[12, 1, 4, 12], 6);
        let (d, locals) = check(&s, ComponentParams::default(), 6);
        assert_eq!(d.n_components, Some(4));
        let names: Vec<&str> = locals.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["block_tridiagonal", "dense", "dense", "block_tridiagonal"]);
        assert_eq!(d.detail, "block_tridiagonal(12×6), 2 × dense, block_tridiagonal(12×6)");
    }

    #[test]
    fn meshes_and_single_objects_fall_back_to_dense() {
        let (d, locals) = check(&testing::mesh(5, 5, 6, false), ComponentParams::default(), 7);
        assert_eq!((d.n_components, locals[0].name.as_str()), (Some(1), "dense"));
        // A multi-object mesh in BFS order is banded by anti-diagonals: still structured.
        let (_, locals) = check(&testing::mesh(6, 6, 6, true), ComponentParams::default(), 8);
        assert_eq!(locals.len(), 1);
        check(&testing::small_dense(20), ComponentParams::default(), 9);
    }

    #[test]
    fn couplings_missing_from_the_list_still_join_components() {
        let mut s = testing::chain(12, 6, true);
        s.couplings.retain(|&(a, _)| a != 5);
        let (d, _) = check(&s, ComponentParams::default(), 10);
        assert_eq!(d.n_components, Some(1));
    }

    #[test]
    fn singular_rows_are_reported_in_global_numbering() {
        let s = testing::groups(&[12, 12], 6);
        let mut solver = ComponentSolver::analyse(&s, ComponentParams::default()).unwrap();
        let mut values =
            testing::random_jacobian(&s.pattern, &mut XorShift64::new(1), Conditioning::DiagonallyDominant);
        // Zero the rows of object M13's first state, and set J_ii = 1/γ: M row is zero.
        let row = 13 * 6;
        for k in s.pattern.row_range(row) {
            values[k] = if s.pattern.col_idx()[k] == row { 2.0 } else { 0.0 };
        }
        let err = solver.factorize(0.5, &Jacobian { pattern: &s.pattern, values: &values, dense: None }).unwrap_err();
        assert!(matches!(err, LinearSolverError::Singular { solver: "component", .. }), "{err}");
    }
}
