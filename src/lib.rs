//! fhsim: a pure-Rust time-domain simulator for marine systems.
//!
//! Layers, lowest first: [`linalg`] (linear solvers, no ODE concepts), [`config`] (XML →
//! validated configuration), [`objects`] (SimObjects), [`model`] (wiring, state layout,
//! Jacobian assembly), [`integrate`] (methods, nonlinear solvers), [`observe`] (output).
//! The library does no file I/O, reads no clock and spawns no thread, so it builds for
//! `wasm32-unknown-unknown`; the `fhsim` binary does those.

pub mod config;
#[doc(hidden)]
pub mod fuzz_entry;
pub mod integrate;
pub mod linalg;
pub mod model;
pub mod objects;
pub mod observe;
pub mod simulation;
