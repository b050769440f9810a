//! The `sparse` solver's numeric phase reuses the storage sized at analysis: a counting
//! global allocator (per thread) watches refactorization and solve.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use fhsim::linalg::{
    CsrPattern, Jacobian, LinearSolver, SparseLuSolver, SparseOrdering, SparseParams, SystemStructure,
};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // try_with: the thread-local may already be gone while a thread shuts down.
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn refactorization_and_solve_do_not_allocate() {
    // 9-point mesh of 12×12 nodes with 2 coupled states each.
    let (nx, dof) = (12usize, 2usize);
    let node = |x: i64, y: i64| (x + nx as i64 * y) as usize;
    let mut e = Vec::new();
    for y in 0..nx as i64 {
        for x in 0..nx as i64 {
            for (dx, dy) in (-1..=1).flat_map(|dx| (-1..=1).map(move |dy| (dx, dy))) {
                let (x2, y2) = (x + dx, y + dy);
                if (0..nx as i64).contains(&x2) && (0..nx as i64).contains(&y2) {
                    for (i, j) in (0..dof).flat_map(|i| (0..dof).map(move |j| (i, j))) {
                        e.push((node(x, y) * dof + i, node(x2, y2) * dof + j));
                    }
                }
            }
        }
    }
    let n = nx * nx * dof;
    let pattern = CsrPattern::from_entries(n, n, e);
    // Column diagonally dominant M = I − γJ: the pivots, hence the factor structure, are
    // the same for both value sets.
    let values = |scale: f64| -> Vec<f64> {
        pattern
            .entries()
            .map(|(i, j)| if i == j { -60.0 * scale } else { ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.5 })
            .collect()
    };
    let (v1, v2) = (values(1.0), values(1.7));
    for ordering in [SparseOrdering::NestedDissection, SparseOrdering::Colamd, SparseOrdering::Natural] {
        let structure = SystemStructure::single(pattern.clone());
        let mut s = SparseLuSolver::analyse(&structure, SparseParams { ordering }).unwrap();
        let mut b = vec![1.0; n];
        // The first factorization grows faer's factor storage to its final size.
        s.factorize(0.5, &Jacobian { pattern: &pattern, values: &v1, dense: None }).unwrap();
        let before = allocations();
        s.factorize(0.3, &Jacobian { pattern: &pattern, values: &v2, dense: None }).unwrap();
        s.solve_in_place(&mut b).unwrap();
        assert_eq!(allocations() - before, 0, "{ordering:?} allocated");
    }
}
