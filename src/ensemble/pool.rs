//! Cases run on threads (native targets only): each worker takes the next case, runs it,
//! times it and hands its row to the caller's thread as it finishes. A case that panics is a
//! row with the panic's message; a stop flag ends the scheduling, and the cases running then
//! finish.

use super::run::{CaseRow, Plan};
use crate::observe::Observer;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

/// Where a case's whole series goes (`--series`): an observer for case `index`, or why it
/// cannot be opened (the case is then a failed row).
pub type SeriesFor<'a> = &'a (dyn Fn(usize) -> Result<Box<dyn Observer>, String> + Sync);

/// `jobs`, or the machine's cores when not given (at least one).
pub fn jobs_or_cores(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1)
}

/// `work` on each of `indices`, on `jobs` threads taking the next index as they finish,
/// `on_result` called on this thread with each result as it comes (in the order they finish);
/// with `stop` set, no index is taken after it.
pub(crate) fn on_threads<T: Send>(
    indices: &[usize],
    jobs: usize,
    stop: Option<&AtomicBool>,
    work: impl Fn(usize) -> T + Sync,
    mut on_result: impl FnMut(T),
) {
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel();
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            let (tx, next, work) = (tx.clone(), &next, &work);
            scope.spawn(move || loop {
                if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                    break;
                }
                let Some(&index) = indices.get(next.fetch_add(1, Ordering::Relaxed)) else { break };
                if tx.send(work(index)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        for result in rx {
            on_result(result);
        }
    });
}

/// Run the cases `indices` of `plan` on `jobs` threads, calling `on_row` on this thread with
/// each row as it finishes (in the order they finish). Returns when every case taken has
/// given its row; with `stop` set, no case is taken after it.
pub fn run_cases(
    plan: &Plan,
    indices: &[usize],
    jobs: usize,
    stop: Option<&AtomicBool>,
    series: Option<SeriesFor<'_>>,
    on_row: impl FnMut(CaseRow),
) {
    let run = |index: usize| {
        let started = Instant::now();
        let row = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match series.map(|open| open(index)) {
            None => plan.run_case(index),
            Some(Ok(mut observer)) => plan.run_case_observed(index, Some(&mut *observer)),
            Some(Err(reason)) => CaseRow::failed(plan.case(index), reason),
        }));
        let mut row = row.unwrap_or_else(|p| {
            let message = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".into());
            CaseRow::panicked(plan.case(index), message)
        });
        row.wall_s = started.elapsed().as_secs_f64();
        row
    };
    on_threads(indices, jobs, stop, run, on_row);
}
