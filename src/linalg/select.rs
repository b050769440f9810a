//! `Type="auto"`: the FhSim 3.1 manual's nine-priority (section "Automatic Selection") linear-solver selection, computed once from the
//! cached sparsity pattern and the SimObject graph.
//!
//! | rule | condition | solver |
//! |---|---|---|
//! | 1 | n < 30 | dense |
//! | 2 | pure block-tridiagonal chain detected | block_tridiagonal |
//! | 3 | single SimObject, density < 0.5, near-tridiagonal viable | near_tridiagonal |
//! | 4 | single SimObject, density < 0.5, not viable | falls to 5–7 |
//! | 5 | ≥ 2 stateful SimObjects, density < 0.5 | component |
//! | 6 | density < 0.25 and bandwidth < n/4 | band |
//! | 7 | density < 0.25 and n ≥ 5000 | iterative |
//! | 8 | density < 0.25 | sparse |
//! | 9 | otherwise | dense |
//!
//! "Bandwidth" in rule 6 is the larger half-bandwidth of the pattern after RCM reordering,
//! i.e. what the `band` solver would factorize with. Rule 4 never selects: when it applies,
//! the reason of the rule that does select records it.
//!
//! fhsim adds a tenth rule after the page's: where rule 3, 5, 6, 8 or 9 applied, the cost
//! model of [`crate::linalg::cost`] estimates one factorization and solve under each direct
//! solver the structure allows (dense, band, sparse, and near_tridiagonal and component
//! where they apply) and, when another is cheaper than the rule's solver by more than
//! [`MARGIN`], rule 10 picks it and its reason says which rule it departed from and why.
//! Measured (`benches/auto_selection.rs`): on 2D meshes of one SimObject nested-dissection
//! sparse LU rather than band (1.3× faster at 10×10 nodes, 3.1× at 60×60), on random sparse
//! patterns whose fill is near dense the dense LU, and on several small components of chains
//! the near-tridiagonal block Thomas rather than one dense LU per component. Rules 1 and 2
//! stand (their solvers are within 1.15× of the fastest measured), and so does rule 7: an
//! iterative solver's cost is a property of the values, not of the structure.

use super::blocktri::detect_block_tridiagonal;
use super::component::ComponentSolver;
use super::cost::{
    band_seconds, dense_seconds, iterative_seconds, woodbury_seconds, SparseFill, ITERATIVE_MARGIN, MARGIN,
    SPARSE_PIVOT_RISK,
};
use super::fallback::FALLBACK_MAX_ITER;
use super::neartri::detect_near_tridiagonal;
use super::ordering::rcm;
use super::{CsrPattern, StructureError, SystemStructure};

/// The Engine's solver keywords (`<LinearSolver Type=…>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EngineSolverKind {
    /// `dense`: partial-pivoting LU.
    Dense,
    /// `band`: banded LU after reverse Cuthill–McKee.
    Band,
    /// `sparse`: sparse LU with a fill-reducing ordering.
    Sparse,
    /// `iterative`: ILUT-preconditioned BiCGSTAB.
    Iterative,
    /// `iterative_gmres`: ILUT-preconditioned restarted GMRES (never chosen automatically).
    IterativeGmres,
    /// `block_tridiagonal`: block Thomas.
    BlockTridiagonal,
    /// `near_tridiagonal`: block Thomas with a Woodbury correction.
    NearTridiagonal,
    /// `component`: one direct solve per connected component.
    Component,
}

impl EngineSolverKind {
    /// The keyword as written in `<LinearSolver Type="…">`.
    pub fn keyword(self) -> &'static str {
        match self {
            EngineSolverKind::Dense => "dense",
            EngineSolverKind::Band => "band",
            EngineSolverKind::Sparse => "sparse",
            EngineSolverKind::Iterative => "iterative",
            EngineSolverKind::IterativeGmres => "iterative_gmres",
            EngineSolverKind::BlockTridiagonal => "block_tridiagonal",
            EngineSolverKind::NearTridiagonal => "near_tridiagonal",
            EngineSolverKind::Component => "component",
        }
    }
}

/// The outcome of automatic selection.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// The solver chosen.
    pub solver: EngineSolverKind,
    /// For `Iterative` chosen by the cost model: the direct solver it falls back to.
    pub fallback: Option<EngineSolverKind>,
    /// The priority (1–9) that selected it, or 10 when the cost model departed from it.
    pub rule: u8,
    /// One line for `fhsim check` and the run statistics, e.g.
    /// "rule 2: chain of 10 blocks of size 13".
    pub reason: String,
}

/// Larger half-bandwidth of `pattern` after Reverse Cuthill–McKee.
pub fn rcm_bandwidth(pattern: &CsrPattern) -> usize {
    let perm = rcm(pattern);
    let mut new_of = vec![0; perm.len()];
    for (new, &old) in perm.iter().enumerate() {
        new_of[old] = new;
    }
    pattern.entries().map(|(i, j)| new_of[i].abs_diff(new_of[j])).max().unwrap_or(0)
}

/// The structures selected for last, with their selections: the cases of an ensemble (and
/// a run's preconditioner and solver) select for the same structure again and again, and a
/// selection is a function of the structure alone, so it is made once per structure. A few
/// are kept, the oldest dropped first.
static RECENT: std::sync::Mutex<Vec<Recent>> = std::sync::Mutex::new(Vec::new());
const RECENT_KEPT: usize = 8;

/// A structure and its selection.
type Recent = (SystemStructure, Selection);

/// The page's nine rules, then the cost model (rule 10) where rule 3, 5, 6, 8 or 9 applied.
pub fn select(structure: &SystemStructure) -> Selection {
    // A poisoned lock (a panic while it was held) only costs the reuse.
    let found = RECENT.lock().ok().and_then(|r| r.iter().find(|(s, _)| s == structure).map(|(_, sel)| sel.clone()));
    if let Some(sel) = found {
        return sel;
    }
    let sel = select_for(structure);
    if let Ok(mut recent) = RECENT.lock() {
        if !recent.iter().any(|(s, _)| s == structure) {
            if recent.len() == RECENT_KEPT {
                recent.remove(0);
            }
            recent.push((structure.clone(), sel.clone()));
        }
    }
    sel
}

fn select_for(structure: &SystemStructure) -> Selection {
    let page = page_rules(structure);
    match page.rule {
        1 | 2 | 7 => page,
        _ => weigh_costs(structure, page),
    }
}

/// Rule 10: the estimated time of a factorization and a solve under each direct solver the
/// structure allows; the page's choice stands unless another is cheaper by more than
/// [`MARGIN`]. The iterative solver (with the cheapest direct one as its fallback) is taken
/// when even that one is estimated at [`ITERATIVE_MARGIN`] times the iterative estimate.
fn weigh_costs(structure: &SystemStructure, page: Selection) -> Selection {
    let n = structure.n();
    let bw = rcm_bandwidth(&structure.pattern);
    let mut costs =
        vec![(EngineSolverKind::Dense, dense_seconds(n)), (EngineSolverKind::Band, band_seconds(n, bw, bw))];
    if structure.density() < 0.25 {
        let fill = SparseFill::nested_dissection(&structure.pattern);
        costs.push((EngineSolverKind::Sparse, SPARSE_PIVOT_RISK * fill.seconds()));
    }
    if let Ok(s) = detect_near_tridiagonal(structure) {
        costs.push((EngineSolverKind::NearTridiagonal, woodbury_seconds(s.n_blocks, s.block_size, s.rank)));
    }
    if structure.objects.len() >= 2 {
        if let Ok(c) = ComponentSolver::analyse(structure, Default::default()) {
            costs.push((EngineSolverKind::Component, c.estimated_seconds()));
        }
    }
    let estimate = |k: EngineSolverKind| costs.iter().find(|c| c.0 == k).map(|c| c.1);
    let (best, best_s) = costs.iter().copied().fold((page.solver, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b });
    let listed = costs.iter().map(|(k, s)| format!("{} {}", k.keyword(), seconds(*s))).collect::<Vec<_>>().join(", ");
    let iterative_s = iterative_seconds(structure.pattern.nnz());
    // The page's choice when it is within the margin of the cheapest direct solver.
    let (direct, direct_s) = match estimate(page.solver) {
        Some(page_s) if page_s <= MARGIN * best_s => (page.solver, page_s),
        _ => (best, best_s),
    };
    if direct_s > ITERATIVE_MARGIN * iterative_s {
        return Selection {
            solver: EngineSolverKind::Iterative,
            fallback: Some(direct),
            rule: 10,
            reason: format!(
                "rule 10: cost model: iterative ≈ {} per factorization and solve at the iteration counts of \
                 diagonally dominant values, under 1/{ITERATIVE_MARGIN} of the cheapest direct solver, {} ≈ {}, \
                 which takes over if a solve needs more than {FALLBACK_MAX_ITER} iterations; not {} ({listed})",
                seconds(iterative_s),
                direct.keyword(),
                seconds(direct_s),
                page.reason
            ),
        };
    }
    if direct == page.solver {
        return Selection { reason: format!("{}; cost model agrees ({listed})", page.reason), ..page };
    }
    Selection {
        solver: direct,
        fallback: None,
        rule: 10,
        reason: format!(
            "rule 10: cost model: {} ≈ {} per factorization and solve against {}'s ≈ {}, so not {} ({listed})",
            direct.keyword(),
            seconds(direct_s),
            page.solver.keyword(),
            estimate(page.solver).map_or_else(|| "?".into(), seconds),
            page.reason
        ),
    }
}

/// A duration for a reason line.
fn seconds(s: f64) -> String {
    match s {
        s if s >= 1.0 => format!("{s:.3} s"),
        s if s >= 1e-3 => format!("{:.3} ms", s * 1e3),
        s => format!("{:.3} µs", s * 1e6),
    }
}

/// Runs the nine rules in priority order on `structure` and returns the first that applies (rule 9,
/// `dense`, always does).
pub fn page_rules(structure: &SystemStructure) -> Selection {
    let n = structure.n();
    let pick = |solver, rule, reason: String| Selection { solver, fallback: None, rule, reason };
    if n < 30 {
        return pick(EngineSolverKind::Dense, 1, format!("rule 1: n = {n} < 30"));
    }
    if let Ok(p) = detect_block_tridiagonal(structure) {
        return pick(
            EngineSolverKind::BlockTridiagonal,
            2,
            format!("rule 2: chain of {} blocks of size {}", p.n_blocks, p.block_size),
        );
    }
    let density = structure.density();
    let single = structure.objects.len() == 1;
    let mut fell_through = String::new();
    if single && density < 0.5 {
        match detect_near_tridiagonal(structure) {
            Ok(s) => {
                return pick(
                    EngineSolverKind::NearTridiagonal,
                    3,
                    format!(
                        "rule 3: single SimObject, density {density:.3} < 0.5, near-tridiagonal with \
                         {} extra blocks of size {} (Woodbury rank {} < n/4 = {})",
                        s.extra_blocks.len(),
                        s.block_size,
                        s.rank,
                        n as f64 / 4.0
                    ),
                )
            }
            Err(StructureError::NearTridiagonalNotViable { rank, .. }) => {
                fell_through = format!(
                    "; rule 4: single SimObject, near-tridiagonal not viable (Woodbury rank {rank} \
                     not below n/4 = {})",
                    n as f64 / 4.0
                );
            }
            Err(other) => fell_through = format!("; rule 4: single SimObject, {other}"),
        }
    }
    if structure.objects.len() >= 2 && density < 0.5 {
        return pick(
            EngineSolverKind::Component,
            5,
            format!("rule 5: {} stateful SimObjects, density {density:.3} < 0.5", structure.objects.len()),
        );
    }
    if density < 0.25 {
        let bw = rcm_bandwidth(&structure.pattern);
        let quarter = n as f64 / 4.0;
        if (bw as f64) < quarter {
            return pick(
                EngineSolverKind::Band,
                6,
                format!(
                    "rule 6: density {density:.3} < 0.25, half-bandwidth {bw} after RCM < n/4 = {quarter}{fell_through}"
                ),
            );
        }
        if n >= 5000 {
            return pick(
                EngineSolverKind::Iterative,
                7,
                format!(
                    "rule 7: density {density:.4} < 0.25, n = {n} ≥ 5000 (half-bandwidth {bw} after RCM ≥ n/4){fell_through}"
                ),
            );
        }
        return pick(
            EngineSolverKind::Sparse,
            8,
            format!(
                "rule 8: density {density:.3} < 0.25, half-bandwidth {bw} after RCM ≥ n/4, n = {n} < 5000{fell_through}"
            ),
        );
    }
    pick(EngineSolverKind::Dense, 9, format!("rule 9: density {density:.3} ≥ 0.25, no structure found{fell_through}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::testing;
    use crate::linalg::ObjectRange;

    fn rule(s: &SystemStructure) -> (EngineSolverKind, u8, String) {
        let sel = select(s);
        (sel.solver, sel.rule, sel.reason)
    }

    /// The page's nine rules alone, before the cost model.
    fn page(s: &SystemStructure) -> (EngineSolverKind, u8, String) {
        let sel = page_rules(s);
        (sel.solver, sel.rule, sel.reason)
    }

    #[test]
    fn rule_1_small_systems() {
        for s in [testing::chain(4, 6, true), testing::ring(4, 6, false), testing::small_dense(29)] {
            let (k, r, reason) = rule(&s);
            assert_eq!((k, r), (EngineSolverKind::Dense, 1), "{reason}");
        }
    }

    #[test]
    fn rule_2_chains() {
        let (k, r, reason) = rule(&testing::chain(10, 13, true));
        assert_eq!((k, r), (EngineSolverKind::BlockTridiagonal, 2));
        assert_eq!(reason, "rule 2: chain of 10 blocks of size 13");
        for s in [
            testing::chain(3, 13, true),
            testing::chain(100, 6, true),
            testing::chain(1000, 13, true),
            testing::chain(50, 6, false),
            testing::chain(300, 13, false),
            testing::scrambled_chain(30, 6),
            testing::mass_spring_chain(40, false),
            testing::mass_spring_chain(40, true),
        ] {
            assert_eq!(rule(&s).0, EngineSolverKind::BlockTridiagonal);
        }
    }

    #[test]
    fn rule_3_single_object_rings_and_junctions() {
        for s in [
            testing::ring(20, 6, false),
            testing::ring(200, 6, false),
            testing::ring(12, 13, false),
            testing::t_junction(20, 6, 6, false),
            testing::t_junction(100, 30, 13, false),
            testing::psi_junction(30, 5, 13, false),
            testing::psi_junction(60, 20, 6, false),
            testing::mass_spring_ring(30, false),
        ] {
            let (k, r, reason) = rule(&s);
            assert_eq!((k, r), (EngineSolverKind::NearTridiagonal, 3), "{reason}");
        }
    }

    #[test]
    fn rules_4_and_6_single_object_mesh_falls_to_band() {
        for (rows, cols) in [(10, 10), (30, 30), (5, 40)] {
            let (k, r, reason) = page(&testing::mesh(rows, cols, 6, false));
            assert_eq!((k, r), (EngineSolverKind::Band, 6), "{rows}×{cols}: {reason}");
        }
        let (_, _, reason) = page(&testing::mesh(10, 10, 6, false));
        assert!(reason.contains("rule 4: single SimObject, near-tridiagonal not viable"), "{reason}");
        assert!(reason.contains("after RCM"), "{reason}");
        // A short ring: not viable for Woodbury, and too dense for band or sparse.
        let (k, r, reason) = page(&testing::ring(7, 6, false));
        assert_eq!((k, r), (EngineSolverKind::Dense, 9), "{reason}");
        assert!(reason.contains("rule 4"), "{reason}");
    }

    #[test]
    fn rule_5_multi_object_systems() {
        for s in [
            testing::ring(20, 6, true),
            testing::t_junction(10, 4, 13, true),
            testing::psi_junction(12, 3, 6, true),
            testing::ring(100, 13, true),
            testing::groups(&[5, 5, 5], 6),
            testing::groups(&[40, 1, 7], 13),
            testing::mesh(8, 8, 6, true),
        ] {
            let (k, r, reason) = page(&s);
            assert_eq!((k, r), (EngineSolverKind::Component, 5), "{reason}");
        }
    }

    #[test]
    fn rules_7_and_8_irregular_sparse() {
        let (k, r, reason) = page(&testing::random_sparse(6000, 1, 1));
        assert_eq!((k, r), (EngineSolverKind::Iterative, 7), "{reason}");
        assert!(reason.contains("rule 4"), "{reason}");
        let (k, r, reason) = page(&testing::random_sparse(1200, 1, 2));
        assert_eq!((k, r), (EngineSolverKind::Sparse, 8), "{reason}");
    }

    #[test]
    fn rule_9_dense_or_irregular() {
        assert_eq!(rule(&testing::small_dense(60)).1, 9);
        // Two objects of different sizes (no chain), dense: component needs density < 0.5.
        let mut s = testing::small_dense(40);
        s.objects = vec![
            ObjectRange { name: "A".into(), offset: 0, len: 15 },
            ObjectRange { name: "B".into(), offset: 15, len: 25 },
        ];
        s.couplings = vec![(0, 1)];
        let (k, r, reason) = rule(&s);
        assert_eq!((k, r), (EngineSolverKind::Dense, 9), "{reason}");
    }

    #[test]
    fn rule_10_meshes_iterate_with_a_direct_fallback() {
        for (rows, page_rule) in [(10, 6), (20, 6), (30, 6)] {
            let s = testing::mesh(rows, rows, 6, false);
            let sel = select(&s);
            assert_eq!((sel.solver, sel.rule), (EngineSolverKind::Iterative, 10), "{}", sel.reason);
            assert!(sel.fallback.is_some(), "{}", sel.reason);
            assert!(sel.reason.contains(&format!("not rule {page_rule}:")), "{}", sel.reason);
        }
        // Random sparse patterns fill in nearly completely: dense is the fallback.
        let sel = select(&testing::random_sparse(1200, 1, 2));
        assert_eq!(
            (sel.solver, sel.fallback, sel.rule),
            (EngineSolverKind::Iterative, Some(EngineSolverKind::Dense), 10)
        );
    }

    #[test]
    fn rule_10_small_chains_as_components_take_the_near_tridiagonal_solver() {
        for s in [testing::groups(&[5, 5, 5], 6), testing::groups(&[40, 1, 7], 13)] {
            let (k, r, reason) = rule(&s);
            assert_eq!((k, r), (EngineSolverKind::NearTridiagonal, 10), "{reason}");
            assert!(reason.contains("so not rule 5:"), "{reason}");
        }
    }

    #[test]
    fn the_cost_model_keeps_the_page_rule_where_it_agrees() {
        for s in [testing::ring(20, 6, true), testing::t_junction(10, 4, 13, true), testing::mesh(8, 8, 6, true)] {
            let (k, r, reason) = rule(&s);
            assert_eq!((k, r), (EngineSolverKind::Component, 5), "{reason}");
            assert!(reason.contains("; cost model agrees ("), "{reason}");
        }
        let (k, r, reason) = rule(&testing::ring(200, 6, false));
        assert_eq!((k, r), (EngineSolverKind::NearTridiagonal, 3), "{reason}");
    }
}
