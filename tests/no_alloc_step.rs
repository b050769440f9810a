//! Nothing allocates inside a step: a counting global allocator around model evaluations
//! and BackwardEuler_i steps (after the first step has sized everything).

mod common;

use fhsim::integrate::{JacobianStorage, OdeSystem};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(f: impl FnOnce()) -> u64 {
    let before = ALLOCS.with(|c| c.get());
    f();
    ALLOCS.with(|c| c.get()) - before
}

#[test]
fn model_evaluations_and_steps_do_not_allocate() {
    let cfg = common::parse(&common::fixture("quickstart.xml"));
    let mut sim = fhsim::simulation::Simulation::new(&cfg).unwrap();
    let n = sim.model.n_states();
    let x = sim.model.initial_state().to_vec();
    let mut dx = vec![0.0; n];
    let mut jac = JacobianStorage::new(sim.model.structure(), true);
    assert_eq!(allocations(|| sim.model.rhs(0.0, &x, &mut dx).unwrap()), 0, "rhs allocates");
    assert_eq!(allocations(|| sim.model.jacobian(0.0, &x, &mut jac).unwrap()), 0, "jacobian allocates");

    let mut y = vec![0.0; n];
    sim.integrator.advance(&mut sim.model, 0.1, &mut y).unwrap();
    let steps_before = sim.integrator.stats().steps;
    let a = allocations(|| sim.integrator.advance(&mut sim.model, 1.0, &mut y).unwrap());
    assert!(sim.integrator.stats().steps > steps_before + 50);
    assert_eq!(a, 0, "BackwardEuler_i steps allocate");
}
