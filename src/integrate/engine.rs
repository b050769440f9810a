//! The run loop: from the start time to the end time through every output time, handing
//! states to the observers. It owns nothing method-specific: any [`Integrator`] runs here.

use super::{IntegrationError, Integrator, IntegratorStats, OdeSystem};
use crate::observe::{ObserveError, ObserverSet};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Integration(#[from] IntegrationError),
    #[error(transparent)]
    Observer(#[from] ObserveError),
}

/// The end of a successful run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    pub t_final: f64,
    pub final_state: Vec<f64>,
    pub stats: IntegratorStats,
}

/// Integrate from `t0` (state `x0`) to `t_end`, calling the observers at their times.
/// `progress(t)` is called after each output time. After a failure the observers are still
/// finished (flushed), so the output up to the failure is kept.
pub fn run(
    sys: &mut dyn OdeSystem,
    integrator: &mut dyn Integrator,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    observers: &mut ObserverSet<'_>,
    progress: &mut dyn FnMut(f64),
) -> Result<RunOutcome, RunError> {
    let mut y = x0.to_vec();
    observers.start()?;
    let mut times: Vec<f64> = observers.timeline().into_iter().filter(|&t| t >= t0 && t <= t_end).collect();
    if times.last().is_none_or(|&t| t < t_end) {
        times.push(t_end);
    }
    let result = (|| -> Result<(), RunError> {
        for &t in &times {
            if t > t0 {
                integrator.advance(sys, t, &mut y)?;
            }
            observers.output(t, &y)?;
            progress(t);
        }
        Ok(())
    })();
    let finished = observers.finish();
    result?;
    finished?;
    Ok(RunOutcome { t_final: integrator.t(), final_state: y, stats: integrator.stats() })
}
