//! Nothing allocates inside a step: a counting global allocator (per thread, so parallel
//! tests do not disturb each other) watches the objects' evaluation calls, the sparse LU's
//! refactorization and solve, and whole model evaluations and BackwardEuler_i steps.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use fhsim::integrate::{JacobianStorage, OdeSystem};
use fhsim::linalg::{
    CsrPattern, Jacobian, LinearSolver, SparseLuSolver, SparseOrdering, SparseParams, SystemStructure,
};
use fhsim::objects::cable::Cable;
use fhsim::objects::environment::Environment;
use fhsim::objects::mass::Mass;
use fhsim::objects::net_panel::NetPanel;
use fhsim::objects::rigid_body::RigidBody;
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
    let env = Environment::default().depth(30.0).current([0.5, 0.0, 0.0]);
    let mass = Mass::from_config(&object_config("Body/Mass", "M", &[("Mass", "2")]), &env).unwrap();
    let spring = Spring::from_config(&object_config(
        "Spring",
        "S",
        &[("Stiffness", "10"), ("Damping", "1"), ("RestLength", "0.5")],
    ))
    .unwrap();
    let cable = Cable::from_config(
        &object_config(
            "Cable",
            "C",
            &[
                ("Segments", "21"),
                ("Length", "21"),
                ("Diameter", "0.1"),
                ("MassPerLength", "1"),
                ("EA", "1e4"),
                ("BA", "1"),
                ("Cdn", "1.2"),
                ("Cdt", "0.4"),
                ("Can", "1"),
                ("FrictionCoefficient", "0.5"),
                ("InitialA", "0,0,30"),
                ("InitialB", "18,0,5"),
            ],
        ),
        &env,
    )
    .unwrap();
    let ring = Cable::from_config(
        &object_config(
            "Cable",
            "R",
            &[
                ("Segments", "20"),
                ("Closed", "true"),
                ("Length", "20"),
                ("Diameter", "0.1"),
                ("MassPerLength", "1"),
                ("EA", "1e4"),
            ],
        ),
        &env,
    )
    .unwrap();
    let body = RigidBody::from_config(
        &object_config(
            "Body/RigidBody",
            "B",
            &[
                ("Mass", "10"),
                ("Inertia", "1,2,3"),
                ("Volume", "0.02"),
                ("Height", "0.5"),
                ("AttachmentPoints", "1,0,0; 0,1,0"),
            ],
        ),
        &env,
    )
    .unwrap();
    let net = NetPanel::from_config(
        &object_config(
            "NetPanel",
            "N",
            &[("Rows", "6"), ("Cols", "7"), ("Spacing", "1"), ("MassPerArea", "0.3"), ("EA", "100")],
        ),
        &env,
    )
    .unwrap();
    for obj in [&mass as &dyn SimObject, &spring, &cable, &ring, &body, &net] {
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

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = allocations();
    f();
    allocations() - before
}

#[test]
fn model_evaluations_and_steps_do_not_allocate() {
    let cfg = common::parse(&common::fixture("quickstart.xml"));
    let mut sim = fhsim::simulation::Simulation::new(&cfg).unwrap();
    let n = sim.model().n_states();
    let x = sim.model().initial_state().to_vec();
    let mut dx = vec![0.0; n];
    let mut jac = JacobianStorage::new(sim.model().structure(), true);
    assert_eq!(allocations_in(|| sim.model_mut().rhs(0.0, &x, &mut dx).unwrap()), 0, "rhs allocates");
    assert_eq!(allocations_in(|| sim.model_mut().jacobian(0.0, &x, &mut jac).unwrap()), 0, "jacobian allocates");

    sim.advance_to(0.1).unwrap();
    let steps_before = sim.stats().steps;
    let a = allocations_in(|| sim.advance_to(1.0).unwrap());
    assert!(sim.stats().steps > steps_before + 50);
    assert_eq!(a, 0, "BackwardEuler_i steps allocate");
}

/// DIRK (dense and band), ARK and ERK steps after the first few: stage solves, setups,
/// error tests, interpolation at the output time.
#[test]
fn runge_kutta_steps_do_not_allocate() {
    let cases = [
        ("rk/vdp1000_dirk.xml", 700.0, 900.0),
        ("rk/brusselator1d_ark.xml", 0.5, 2.0),
        ("rk/arenstorf_erk.xml", 1.0, 5.0),
    ];
    for (file, t1, t2) in cases {
        let cfg = common::parse(&common::fixture(file));
        let mut sim = fhsim::simulation::Simulation::new(&cfg).unwrap();
        sim.advance_to(t1).unwrap();
        let steps_before = sim.stats().steps;
        let a = allocations_in(|| sim.advance_to(t2).unwrap());
        assert!(sim.stats().steps > steps_before + 10, "{file}: too few steps to tell");
        assert_eq!(a, 0, "{file}: Runge–Kutta steps allocate");
    }
}
