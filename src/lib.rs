//! fhsim: a pure-Rust time-domain simulator for marine systems — moored buoys, chains of
//! bodies, mooring cables, nets — that reads FhSim 3 input files and re-implements the
//! SUNDIALS integration layer FhSim builds on (CVODE's BDF, ARKODE's Runge–Kutta methods)
//! natively, next to the Engine's fixed-step implicit Euler and its linear solvers.
//!
//! # Start here
//!
//! - [`Simulation`] is a model with its method and timing, ready to run.
//!   [`Simulation::from_xml_file`] and [`Simulation::from_xml_str`] read an FhSim 3 input
//!   file; a [`ModelBuilder`](simulation::ModelBuilder) (objects, connections, initial
//!   conditions) and a [`SimulationBuilder`](simulation::SimulationBuilder) (method, timing)
//!   build the same thing in code. [`Simulation::run`] calls an
//!   [`Observer`](observe::Observer) at every output time; [`Simulation::advance_to`],
//!   [`Simulation::state_by_name`] and [`Simulation::stats`] step and inspect it.
//! - [`prelude`]: `use fhsim::prelude::*;` brings in the builders, the methods
//!   ([`Bdf`](simulation::Bdf), [`RungeKutta`](simulation::RungeKutta),
//!   [`BackwardEuler`](simulation::BackwardEuler)) with their linear solvers, the observers
//!   ([`Recorder`](observe::Recorder), [`CsvObserver`](observe::CsvObserver)), the objects —
//!   `Mass`, `Spring`, `Equations` and the marine ones, `RigidBody`, `Cable`, `CableNetwork`,
//!   `NetCage`, `NetPanel` and the `Environment` they live in — the
//!   [`SimObject`](objects::SimObject) trait for objects of one's own, and the error types.
//! - Then [`objects`] for each object's parameters, [`observe`] for output, [`compare`] for
//!   work-precision comparisons. The repository's `docs/` folder has the input reference, the
//!   integrators, the linear solvers and a library guide; `examples/custom_object.rs` writes a
//!   SimObject of its own, registers it for input files and runs it both ways.
//!
//! A model in code, run with CVODE's BDF:
//!
//! ```
//! use fhsim::prelude::*;
//!
//! fn main() -> Result<(), fhsim::Error> {
//!     let mut model = ModelBuilder::new();
//!     model.add(Mass::new("M").mass(10.0));
//!     model.add(Spring::new("S").stiffness(400.0).damping(20.0).rest_length(1.0));
//!     model.set_input("S.PosA", &[0.0; 3]).set_input("S.VelA", &[0.0; 3]);
//!     model.connect("M.Pos", "S.PosB").connect("M.Vel", "S.VelB").connect("S.ForceB", "M.Force");
//!     model.initial("M.Pos", &[0.0, 0.0, 1.0]);
//!     let mut sim = SimulationBuilder::new(model)
//!         .time(0.0, 10.0)
//!         .method(BdfSettings { rtol: 1e-8, atol: 1e-10, linear_solver: SundialsLinearSolver::Dense, ..BdfSettings::default() })
//!         .build()?;
//!     let mut rec = Recorder::new(); // times, names, a row-major state matrix
//!     sim.run(&mut rec)?;
//!     println!("{:?}", sim.state_by_name("M.Pos[2]"));
//! #   // Settling where the spring carries the weight: z = 1 + m g / k.
//! #   let z = sim.state_by_name("M.Pos[2]").unwrap();
//! #   assert!((z - (1.0 + 10.0 * 9.80665 / 400.0)).abs() < 1e-3);
//! #   assert_eq!(rec.times().len(), 101);
//!     Ok(())
//! }
//! ```
//!
//! An input file, here the quickstart's chain of ten masses under `BackwardEuler_i`, runs the
//! same way, at its observer's output times:
//!
//! ```
//! use fhsim::prelude::*;
//!
//! let mut sim = Simulation::from_xml_file("fixtures/quickstart.xml")?;
//! let mut rec = Recorder::new();
//! sim.run(&mut rec)?;
//! assert_eq!(rec.times().len(), 101); // TOutput="0:0.1:10.0"
//! assert_eq!(sim.stats().steps, 1000); // FixedStep="0.01"
//! # Ok::<(), fhsim::Error>(())
//! ```
//!
//! Both paths end in the same assembly, so the same model gives the same states, Jacobian
//! pattern and run bit for bit.
//!
//! Layers, lowest first: [`linalg`] (linear solvers, no ODE concepts), [`config`] (XML →
//! validated, typed configuration with positions), [`objects`] (SimObjects and the registry
//! of object libraries), [`model`] (wiring, state layout, Jacobian assembly), [`integrate`]
//! (methods, nonlinear solvers, the shared linear-system layer), [`observe`] (output),
//! [`simulation`] (building, the run loop) and [`compare`] (work-precision comparisons).
//!
//! The library reads no clock ([`compare`] takes the caller's). It spawns a thread only
//! when asked to: [`observe::Threaded`] (native targets only) runs an observer on a thread
//! of its own, as the `fhsim` binary does for each CSV file; [`Simulation::run`] and every
//! other observer run on the caller's thread. It does no file I/O but
//! [`Simulation::from_xml_file`] on native targets, so it builds for
//! `wasm32-unknown-unknown`; the `fhsim` binary does the rest.
//!
//! Test support (`testing`, `linalg::testing`, `objects::testing`, `integrate::problems`:
//! the tests' random generator, topology builders, derivative checks and the reference
//! problems as hand-written systems) is compiled only for the crate's tests and with the
//! `testing` feature, which its integration tests, benches and examples turn on; it is no
//! part of the library's API.

#![warn(missing_docs)]

pub mod checkpoint;
pub mod compare;
pub mod config;
#[cfg(not(target_arch = "wasm32"))]
pub mod ensemble;
#[cfg(feature = "testing")]
pub mod fuzz_entry;
pub mod geometry;
pub mod integrate;
pub mod linalg;
pub mod math;
pub mod model;
pub mod objects;
pub mod observe;
pub mod simulation;
#[cfg(any(test, feature = "testing"))]
pub mod testing;

pub use simulation::{Error, Simulation};

/// The public surface in one import: `use fhsim::prelude::*;`.
pub mod prelude {
    pub use crate::integrate::{FailReason, IntegrationError, IntegratorStats};
    pub use crate::objects::cable::Cable;
    pub use crate::objects::cable_network::CableNetwork;
    pub use crate::objects::environment::Environment;
    pub use crate::objects::equations::Equations;
    pub use crate::objects::mass::Mass;
    pub use crate::objects::net_cage::NetCage;
    pub use crate::objects::net_panel::NetPanel;
    pub use crate::objects::rigid_body::RigidBody;
    pub use crate::objects::spring::Spring;
    pub use crate::objects::{Analytical, Eval, Inputs, ParamError, PortSpec, Registry, Signature, SimObject};
    pub use crate::observe::{CsvObserver, Observer, ObserverSet, Recorder, StateView};
    pub use crate::simulation::{
        BackwardEulerSettings, BdfSettings, EngineSolver, InputErrors, MethodOptions, ModelBuilder, RunError, RunInfo,
        RunOutcome, RungeKuttaSettings, Simulation, SimulationBuilder, SundialsLinearSolver,
    };
    pub use crate::Error;
}
