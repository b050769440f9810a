//! FhSim XML → validated [`SimConfig`]. Builds no objects and touches no linear algebra;
//! every error carries the line and column it is about.

mod types;

pub use types::*;
