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

use super::blocktri::detect_block_tridiagonal;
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
    /// The priority (1–9) that selected it.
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

/// Runs the nine rules in priority order on `structure` and returns the first that applies (rule 9,
/// `dense`, always does).
pub fn select(structure: &SystemStructure) -> Selection {
    let n = structure.n();
    let pick = |solver, rule, reason: String| Selection { solver, rule, reason };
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
            let (k, r, reason) = rule(&testing::mesh(rows, cols, 6, false));
            assert_eq!((k, r), (EngineSolverKind::Band, 6), "{rows}×{cols}: {reason}");
        }
        let (_, _, reason) = rule(&testing::mesh(10, 10, 6, false));
        assert!(reason.contains("rule 4: single SimObject, near-tridiagonal not viable"), "{reason}");
        assert!(reason.contains("after RCM"), "{reason}");
        // A short ring: not viable for Woodbury, and too dense for band or sparse.
        let (k, r, reason) = rule(&testing::ring(7, 6, false));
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
            let (k, r, reason) = rule(&s);
            assert_eq!((k, r), (EngineSolverKind::Component, 5), "{reason}");
        }
    }

    #[test]
    fn rules_7_and_8_irregular_sparse() {
        let (k, r, reason) = rule(&testing::random_sparse(6000, 1, 1));
        assert_eq!((k, r), (EngineSolverKind::Iterative, 7), "{reason}");
        assert!(reason.contains("rule 4"), "{reason}");
        let (k, r, reason) = rule(&testing::random_sparse(1200, 1, 2));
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
}
