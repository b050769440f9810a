//! The built-in objects' ode, output and derivative calls do not allocate: a counting global
//! allocator (per thread, so parallel tests do not disturb each other) watches them.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use fhsim::objects::cable::Cable;
use fhsim::objects::mass::Mass;
use fhsim::objects::net_panel::NetPanel;
use fhsim::objects::spring::Spring;
use fhsim::objects::testing::{object_config, port_offsets, TestRng};
use fhsim::objects::{Eval, Inputs, SimObject};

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

/// Every evaluation call of `obj` at a random state, with all buffers sized beforehand.
fn assert_no_allocation(obj: &dyn SimObject) {
    let mut rng = TestRng::new(11);
    let n = obj.n_states();
    let offsets = port_offsets(obj);
    let x = rng.vec(n, -1.0, 1.0);
    let u = rng.vec(*offsets.last().unwrap(), -1.0, 1.0);
    let n_in = obj.inputs().len();
    let n_out = obj.outputs().len();
    let mut dxdt = vec![0.0; n];
    let mut jx = vec![0.0; obj.jac_x_pattern().unwrap().nnz()];
    let mut ju: Vec<Vec<f64>> = (0..n_in).map(|i| vec![0.0; obj.jac_u_pattern(i).unwrap().nnz()]).collect();
    let mut y: Vec<Vec<f64>> = obj.outputs().iter().map(|p| vec![0.0; p.width]).collect();
    let mut yx: Vec<Vec<f64>> = (0..n_out).map(|o| vec![0.0; obj.out_jac_x_pattern(o).unwrap().nnz()]).collect();
    let mut yu: Vec<Vec<f64>> =
        (0..n_out * n_in).map(|k| vec![0.0; obj.out_jac_u_pattern(k / n_in, k % n_in).unwrap().nnz()]).collect();

    let before = allocations();
    let e = Eval { t: 0.5, x: &x, u: Inputs::new(&u, &offsets) };
    obj.ode(&e, &mut dxdt);
    obj.jac_x(&e, &mut jx);
    for (i, v) in ju.iter_mut().enumerate() {
        obj.jac_u(i, &e, v);
    }
    for o in 0..n_out {
        obj.output(o, &e, &mut y[o]);
        obj.out_jac_x(o, &e, &mut yx[o]);
        for i in 0..n_in {
            obj.out_jac_u(o, i, &e, &mut yu[o * n_in + i]);
        }
    }
    assert_eq!(allocations() - before, 0, "{} allocated", obj.name());
}

#[test]
fn evaluation_calls_do_not_allocate() {
    let mass = Mass::build(&object_config("Body/Mass", "M", &[("Mass", "2")])).unwrap();
    let spring =
        Spring::build(&object_config("Spring", "S", &[("Stiffness", "10"), ("Damping", "1"), ("RestLength", "0.5")]))
            .unwrap();
    let cable = Cable::build(&object_config(
        "Cable",
        "C",
        &[("Nodes", "20"), ("Stiffness", "100"), ("Damping", "1"), ("Length", "21"), ("NodeMass", "1")],
    ))
    .unwrap();
    let ring = Cable::build(&object_config(
        "Cable",
        "R",
        &[("Nodes", "20"), ("Closed", "true"), ("Stiffness", "100"), ("SegmentLength", "1"), ("NodeMass", "1")],
    ))
    .unwrap();
    let net = NetPanel::build(&object_config(
        "NetPanel",
        "N",
        &[("Rows", "6"), ("Cols", "7"), ("Stiffness", "100"), ("Damping", "1"), ("Spacing", "1"), ("NodeMass", "1")],
    ))
    .unwrap();
    for obj in [&mass as &dyn SimObject, &spring, &cable, &ring, &net] {
        assert_no_allocation(obj);
    }
}

/// The counter itself works (the test above cannot pass vacuously).
#[test]
fn counter_sees_an_allocation() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert!(allocations() > before && v.len() == 64);
}
