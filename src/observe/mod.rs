//! Observers: what is recorded at the output times. The only module that writes results; it
//! writes to any `io::Write` (the caller opens the files), so the library stays free of
//! file-system calls.
//!
//! An observer is called by the simulation's run loop ([`crate::simulation::Simulation::run`])
//! at output times. Output times never shape the integration: every method reaches them by
//! interpolation, so what an observer asks for cannot change the answer.

mod csv;
mod recorder;
#[cfg(not(target_arch = "wasm32"))]
mod threaded;

pub use crate::config::{format_f64, write_f64};
pub use csv::CsvObserver;
pub use recorder::Recorder;
#[cfg(not(target_arch = "wasm32"))]
pub use threaded::Threaded;

use std::io;
use thiserror::Error;

/// An observer could not write its output.
#[derive(Debug, Error)]
#[error("observer '{name}': {source}")]
pub struct ObserveError {
    /// The observer's name (a CSV observer's file).
    pub name: String,
    /// What the writer reported.
    #[source]
    pub source: io::Error,
}

/// Where one output file stands: its rows and its bytes, header included (a checkpoint
/// keeps them; a resumed run truncates the file to `bytes` and goes on from `rows`).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct OutputPosition {
    /// The observer's name (its file).
    pub name: String,
    /// Rows written after the header.
    pub rows: u64,
    /// Bytes written, header included.
    pub bytes: u64,
}

/// The model's states at one time, with their names.
#[derive(Clone, Copy, Debug)]
pub struct StateView<'a> {
    names: &'a [String],
    values: &'a [f64],
}

impl<'a> StateView<'a> {
    /// A view of `values` whose state `i` is called `names[i]`.
    pub fn new(names: &'a [String], values: &'a [f64]) -> Self {
        debug_assert_eq!(names.len(), values.len());
        StateView { names, values }
    }
    /// All states, in the model's order.
    pub fn values(&self) -> &'a [f64] {
        self.values
    }
    /// The state names (`M1.Pos[0]`, `rober.y1`), in the model's order.
    pub fn names(&self) -> &'a [String] {
        self.names
    }
    /// The index of the state called `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
    /// The value of the state called `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.index(name).map(|i| self.values[i])
    }
}

/// Something called at output times. The run loop calls [`Observer::start`] once,
/// [`Observer::observe`] at each output time, and [`Observer::finish`] once at the end, also
/// after a failed integration, so that the output up to the failure is kept.
pub trait Observer {
    /// Before the first output; `names` are all state names.
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        let _ = names;
        Ok(())
    }
    /// The states at output time `t`.
    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError>;
    /// The states at an event's time `t`: called before the event's actions, and again after
    /// them when they changed the state. Ignored unless an observer asks for event rows
    /// ([`ObserverSet::add_at_events`]).
    fn at_event(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        let _ = (t, view);
        Ok(())
    }
    /// After the last output (flush here).
    fn finish(&mut self) -> Result<(), ObserveError> {
        Ok(())
    }
    /// Hand every row so far to the writer, flush it, and push where each output file
    /// stands (a checkpoint counts them). An observer that writes no file pushes nothing.
    fn sync(&mut self, positions: &mut Vec<OutputPosition>) -> Result<(), ObserveError> {
        let _ = positions;
        Ok(())
    }
}

/// A borrowed observer is one (so that `(&mut a, &mut b)` pairs observers kept by the caller).
impl<O: Observer + ?Sized> Observer for &mut O {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        (**self).start(names)
    }
    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        (**self).observe(t, view)
    }
    fn at_event(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        (**self).at_event(t, view)
    }
    fn finish(&mut self) -> Result<(), ObserveError> {
        (**self).finish()
    }
    fn sync(&mut self, positions: &mut Vec<OutputPosition>) -> Result<(), ObserveError> {
        (**self).sync(positions)
    }
}

/// Two observers called one after the other (nest pairs for more, or use [`ObserverSet`]).
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        self.0.start(names)?;
        self.1.start(names)
    }
    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        self.0.observe(t, view)?;
        self.1.observe(t, view)
    }
    fn at_event(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        self.0.at_event(t, view)?;
        self.1.at_event(t, view)
    }
    fn finish(&mut self) -> Result<(), ObserveError> {
        // Both are finished even when the first fails: each keeps its output.
        let a = self.0.finish();
        let b = self.1.finish();
        a.and(b)
    }
    fn sync(&mut self, positions: &mut Vec<OutputPosition>) -> Result<(), ObserveError> {
        self.0.sync(positions)?;
        self.1.sync(positions)
    }
}

/// A closure `FnMut(t, view)` is an observer.
pub struct FnObserver<F>(pub F);

impl<F: FnMut(f64, &StateView<'_>)> Observer for FnObserver<F> {
    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        (self.0)(t, view);
        Ok(())
    }
}

struct Scheduled<'a> {
    observer: Box<dyn Observer + 'a>,
    times: Vec<f64>,
    next: usize,
    /// Also a row at each event (`<Observer AtEvents="true">`).
    at_events: bool,
    /// The time of the last event row: an output at that time would repeat it.
    event_row_at: Option<f64>,
}

/// Observers each with its own output times (FhSim's `<Observer TOutput>`). The set is
/// itself an observer: it hands each output to the observers whose time it is, and
/// [`ObserverSet::timeline`] gives the union of the times for the run loop.
#[derive(Default)]
pub struct ObserverSet<'a> {
    items: Vec<Scheduled<'a>>,
}

/// Two output times closer than this (relative) are the same time.
const SAME_TIME: f64 = 1e-12;

fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_TIME * a.abs().max(b.abs()).max(1.0)
}

/// The union of several sorted time lists, sorted, with coinciding times merged.
pub fn merge_times<'t>(lists: impl IntoIterator<Item = &'t [f64]>) -> Vec<f64> {
    let mut all: Vec<f64> = lists.into_iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    all.dedup_by(|a, b| same_time(*a, *b));
    all
}

impl<'a> ObserverSet<'a> {
    /// An empty set.
    pub fn new() -> Self {
        ObserverSet { items: Vec::new() }
    }

    /// Add an observer with its sorted output times.
    pub fn add(&mut self, observer: impl Observer + 'a, times: Vec<f64>) {
        self.items.push(Scheduled {
            observer: Box::new(observer),
            times,
            next: 0,
            at_events: false,
            event_row_at: None,
        });
    }

    /// Add an observer with its sorted output times that also writes a row at each event
    /// (`<Observer AtEvents="true">`): [`Observer::at_event`] reaches it as an output.
    pub fn add_at_events(&mut self, observer: impl Observer + 'a, times: Vec<f64>) {
        self.items.push(Scheduled {
            observer: Box::new(observer),
            times,
            next: 0,
            at_events: true,
            event_row_at: None,
        });
    }

    /// Whether the set has no observer.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The union of all output times, sorted, with coinciding times merged.
    pub fn timeline(&self) -> Vec<f64> {
        merge_times(self.items.iter().map(|s| s.times.as_slice()))
    }
}

impl Observer for ObserverSet<'_> {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        self.items.iter_mut().try_for_each(|s| s.observer.start(names))
    }

    /// Give (t, x) to every observer whose next time is t.
    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        for s in &mut self.items {
            while s.next < s.times.len() && s.times[s.next] < t && !same_time(s.times[s.next], t) {
                s.next += 1;
            }
            // An event at an output time has given this observer its row there already
            // (the state after the event's actions, which the output would repeat).
            let repeat = s.event_row_at.is_some_and(|e| same_time(e, t));
            while s.next < s.times.len() && same_time(s.times[s.next], t) {
                if !repeat {
                    s.observer.observe(t, view)?;
                }
                s.next += 1;
            }
        }
        Ok(())
    }

    fn at_event(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        self.items.iter_mut().filter(|s| s.at_events).try_for_each(|s| {
            s.event_row_at = Some(t);
            s.observer.observe(t, view)
        })
    }

    fn sync(&mut self, positions: &mut Vec<OutputPosition>) -> Result<(), ObserveError> {
        self.items.iter_mut().try_for_each(|s| s.observer.sync(positions))
    }

    fn finish(&mut self) -> Result<(), ObserveError> {
        let mut first = Ok(());
        for s in &mut self.items {
            let r = s.observer.finish();
            if first.is_ok() {
                first = r;
            }
        }
        first
    }
}
