//! FhSim XML → validated [`SimConfig`]. Builds no objects and touches no linear algebra;
//! every error carries the line and column it is about.
//!
//! Layers: `xml` (quick-xml events → a positioned element tree), `parse` (the FhSim
//! elements), `validate` (backend rules and the Jacobian/linear-solver table), `extra`
//! (`<SundialsExtra>` keys), `times` (the `TOutput` grammar), `overrides` (settings applied
//! on top of a file), `data_files` (the text of the files objects refer to), `diag` (message
//! helpers), `number` (numbers written back as text).

mod data_files;
pub(crate) mod diag;
mod events;
mod extra;
mod number;
mod observers;
mod overrides;
mod parse;
mod times;
mod types;
mod validate;
mod xml;

#[cfg(not(target_arch = "wasm32"))]
pub use data_files::load_data_files;
pub use data_files::{data_file_refs, DataFiles};
pub use number::{format_f64, write_f64};
pub use overrides::Overrides;
pub use parse::{parse_str, parse_str_with};
pub use times::{parse_time_list, parse_time_list_with_limit, MAX_TIMES};
pub use types::*;

#[cfg(test)]
mod tests;
