//! Method `BDF`: CVODE's variable-order (1–5), variable-step BDF in fixed-leading-coefficient
//! Nordsieck form, reproduced from SUNDIALS 6.4.1 `cvode.c` (cvStep and helpers),
//! `cvode_nls.c` (cvNls, cvNlsLSetup, cvNlsConvTest) and `cvode_ls.c` (cvLsSetup,
//! cvLsSolve) so that users moving from CVODE get the same steps.
//!
//! The module owns the history array, the step/order control, the error test, the
//! nonlinear-system callbacks (implemented for the generic [`Newton`] and [`FixedPoint`])
//! and the Jacobian refresh policy. It holds its linear solver as `Box<dyn LinearSolver>`.
//!
//! ```text
//!  zn (Nordsieck, scaled by h = hscale):   zn[j] = h^j y^(j)(tn) / j!,  j = 0..=q
//!  ┌──────┬──────┬──────┬─────┬──────┐
//!  │ zn[0]│ zn[1]│ zn[2]│ ... │ zn[q]│ ... zn[qmax] (holds acor for a possible order raise)
//!  └──────┴──────┴──────┴─────┴──────┘     stored flat: column j at [j·n, (j+1)·n)
//! ```

mod driver;
mod nls;
mod options;
mod stability;
mod state;
mod step;
#[cfg(test)]
mod tests;

pub use crate::integrate::linsys::JacobianSource;
pub use crate::integrate::AbsTol;
pub use driver::Bdf;
pub use options::{BdfOptions, NonlinearKind};

// ---- constants of cvode.c / cvode_impl.h (SUNDIALS 6.4.1) ----
const Q_MAX: usize = 5;
const L_MAX: usize = Q_MAX + 1;
/// ETA_MIN_FX_DEFAULT / ETA_MAX_FX_DEFAULT: keep h when eta is in (0, 1.5).
const ETA_MIN_FX: f64 = 0.0;
const ETA_MAX_FX: f64 = 1.5;
const ETA_MAX_FS: f64 = 10000.0;
const ETA_MAX_ES: f64 = 10.0;
const ETA_MAX_GS: f64 = 10.0;
const ETA_MIN: f64 = 0.1;
const ETA_MIN_EF: f64 = 0.1;
const ETA_MAX_EF: f64 = 0.2;
const ETA_CF: f64 = 0.25;
const SMALL_NST: u64 = 10;
const SMALL_NEF: u32 = 2;
const MXNEF1: u32 = 3;
const LONG_WAIT: usize = 10;
const ADDON: f64 = 0.000001;
const BIAS1: f64 = 6.0;
const BIAS2: f64 = 6.0;
const BIAS3: f64 = 10.0;
/// cvode_nls.c
const CRDOWN: f64 = 0.3;
const RDIV: f64 = 2.0;
