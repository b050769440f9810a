//! Ensembles: one model file run over a grid or a sample of parameter values, each run
//! reduced to the statistics of chosen outputs while it runs (`fhsim ensemble`).
//!
//! The cases file names what varies (object parameters `Obj.Param` or `Obj.Child.Param`,
//! and the integrator settings of `fhsim compare`'s setups), how the values combine, which
//! outputs are reduced, to which statistics and after which time:
//!
//! ```json
//! {"vary": {"Sea.Waves.Seed": {"from": 1, "to": 10},
//!           "Buoy.Mass": [4000, 5000]},
//!  "combine": "grid",
//!  "outputs": ["Line.ForceB"],
//!  "statistics": ["max", "min", "mean", "std", "p50", "p99", "t_max"],
//!  "after": 100.0}
//! ```
//!
//! Each case is the model file with its values applied through [`crate::config::Overrides`],
//! read by the same path as `fhsim run`; [`Plan::new`] builds every case once before any
//! runs, so that every error a run would give is given for its case first. The builds of a
//! plan share what the varied values leave alone (a line's relaxed shape, through
//! [`crate::model::InitialStateCache`]), bit for bit what each would compute. Native targets
//! only (the cases run on threads, their data files are read from disk).

mod cases;
pub mod gumbel;
pub mod pool;
mod run;
pub mod stats;

pub use cases::{parse_overrides, CaseValue, Cases, CasesError, Combine, Target, Vary};
pub use gumbel::Gumbel;
pub use run::{merge_rows, model_config, shard_of, Case, CaseRow, Plan, PlanError};
pub use stats::{Reducer, Statistic};

/// The most cases a cases file may give.
pub fn cases_limit() -> usize {
    cases::MAX_CASES
}
