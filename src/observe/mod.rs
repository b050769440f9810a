//! Observers: what is recorded at the output times. The only module that writes results;
//! it writes to any `io::Write` (the CLI opens the files), so the library stays free of
//! file-system calls.

mod csv;

pub use csv::{format_f64, CsvObserver};

use std::io;
use thiserror::Error;

#[derive(Debug, Error)]
#[error("observer '{name}': {source}")]
pub struct ObserveError {
    pub name: String,
    #[source]
    pub source: io::Error,
}

/// Hooks called by the engine. `on_output` is called at each of the observer's own times.
pub trait Observer {
    fn name(&self) -> &str;
    fn on_start(&mut self) -> Result<(), ObserveError> {
        Ok(())
    }
    fn on_output(&mut self, t: f64, x: &[f64]) -> Result<(), ObserveError>;
    /// Called once at the end, also after a failed integration (so the output so far is kept).
    fn on_finish(&mut self) -> Result<(), ObserveError> {
        Ok(())
    }
}

struct Scheduled<'a> {
    observer: Box<dyn Observer + 'a>,
    times: Vec<f64>,
    next: usize,
}

/// Observers with their output times.
#[derive(Default)]
pub struct ObserverSet<'a> {
    items: Vec<Scheduled<'a>>,
}

/// Two output times closer than this (relative) are the same time.
const SAME_TIME: f64 = 1e-12;

fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_TIME * a.abs().max(b.abs()).max(1.0)
}

impl<'a> ObserverSet<'a> {
    pub fn new() -> Self {
        ObserverSet { items: Vec::new() }
    }

    /// Add an observer with its sorted output times.
    pub fn add(&mut self, observer: Box<dyn Observer + 'a>, times: Vec<f64>) {
        self.items.push(Scheduled { observer, times, next: 0 });
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The union of all output times, sorted, with coinciding times merged.
    pub fn timeline(&self) -> Vec<f64> {
        let mut all: Vec<f64> = self.items.iter().flat_map(|s| s.times.iter().copied()).collect();
        all.sort_by(f64::total_cmp);
        all.dedup_by(|a, b| same_time(*a, *b));
        all
    }

    pub fn start(&mut self) -> Result<(), ObserveError> {
        self.items.iter_mut().try_for_each(|s| s.observer.on_start())
    }

    /// Give (t, x) to every observer whose next time is t.
    pub fn output(&mut self, t: f64, x: &[f64]) -> Result<(), ObserveError> {
        for s in &mut self.items {
            while s.next < s.times.len() && same_time(s.times[s.next], t) {
                s.observer.on_output(t, x)?;
                s.next += 1;
            }
        }
        Ok(())
    }

    pub fn finish(&mut self) -> Result<(), ObserveError> {
        self.items.iter_mut().try_for_each(|s| s.observer.on_finish())
    }
}
