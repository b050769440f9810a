//! Methods `DIRK`, `ARK` and `ERK`: ARKODE's table-driven Runge–Kutta integrators.

pub mod table;
#[rustfmt::skip]
mod tables;
#[cfg(test)]
mod tables_gen;

pub use table::{ArkPair, ButcherTable, DefaultsOf, TableKind};
