//! Sparsity patterns for the sparse-solver tests beyond those of
//! [`crate::linalg::krylov::testing`] (chain, 9-point mesh, random): a ring and a
//! 5-point mesh.

use crate::linalg::CsrPattern;

/// A dense `dof × dof` coupling between nodes `a` and `b`.
fn couple(e: &mut Vec<(usize, usize)>, a: usize, b: usize, dof: usize) {
    for i in 0..dof {
        for j in 0..dof {
            e.push((a * dof + i, b * dof + j));
        }
    }
}

/// `nodes` (≥ 3) blocks of size `dof`, each coupled to its two neighbours on a ring.
pub(crate) fn ring(nodes: usize, dof: usize) -> CsrPattern {
    let mut e = Vec::new();
    for a in 0..nodes {
        let b = (a + 1) % nodes;
        couple(&mut e, a, a, dof);
        couple(&mut e, a, b, dof);
        couple(&mut e, b, a, dof);
    }
    let n = nodes * dof;
    CsrPattern::from_entries(n, n, e)
}

/// An `nx × ny` grid of nodes with `dof` fully coupled states each, 5-point stencil.
pub(crate) fn mesh_5pt(nx: usize, ny: usize, dof: usize) -> CsrPattern {
    let node = |x: usize, y: usize| x + nx * y;
    let mut e = Vec::new();
    for y in 0..ny {
        for x in 0..nx {
            couple(&mut e, node(x, y), node(x, y), dof);
            if x + 1 < nx {
                couple(&mut e, node(x, y), node(x + 1, y), dof);
                couple(&mut e, node(x + 1, y), node(x, y), dof);
            }
            if y + 1 < ny {
                couple(&mut e, node(x, y), node(x, y + 1), dof);
                couple(&mut e, node(x, y + 1), node(x, y), dof);
            }
        }
    }
    let n = nx * ny * dof;
    CsrPattern::from_entries(n, n, e)
}
