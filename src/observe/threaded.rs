//! An observer on a thread of its own (native targets only: wasm32 has no threads).
//!
//! The run loop hands each output over as a copy of the states and goes on integrating
//! while the observer formats and writes it. On the 1,000-state Brusselator writing every
//! state at 101 output times, formatting the 101,000 numbers takes about 4.9 ms against
//! 8.2 ms of integration (shortest round-trip text is about 21 ns a number here); on a
//! second core that work overlaps the integration instead of adding to it.
//!
//! The rows go round a fixed pool of [`POOL`] buffers, allocated at `start`, so nothing
//! allocates per row; when the observer falls a whole pool behind, `observe` waits for it.
//! The inner observer's first error ends its thread and is returned by the next call (one
//! output later than a direct observer would report it); `finish` waits for every row to
//! be written and flushed, so a failed run keeps its output up to the failure as before.

use super::{ObserveError, Observer, OutputPosition, StateView};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

/// Rows in flight between the run loop and the observer's thread.
pub const POOL: usize = 8;

enum Row {
    At(f64, Vec<f64>),
    /// Every row before has been written: sync the inner observer and send back where it stands.
    Sync(SyncSender<Result<Vec<OutputPosition>, ObserveError>>),
    Finish,
}

struct Running<O> {
    rows: SyncSender<Row>,
    free: Receiver<Vec<f64>>,
    thread: JoinHandle<Result<O, ObserveError>>,
}

/// `inner` run on its own thread (see the module documentation).
pub struct Threaded<O: Observer + Send + 'static> {
    name: String,
    idle: Option<O>,
    running: Option<Running<O>>,
}

impl<O: Observer + Send + 'static> Threaded<O> {
    /// `name` names the observer in the error of a panicked thread.
    pub fn new(name: impl Into<String>, inner: O) -> Self {
        Threaded { name: name.into(), idle: Some(inner), running: None }
    }

    /// The observer back, after [`Observer::finish`] (`None` if it failed or never started).
    pub fn into_inner(self) -> Option<O> {
        self.idle
    }

    /// Waits for the thread and returns its result: the observer's error, if it stopped.
    fn join(&mut self) -> Result<(), ObserveError> {
        let Some(running) = self.running.take() else { return Ok(()) };
        drop(running.rows);
        match running.thread.join() {
            Ok(Ok(inner)) => {
                self.idle = Some(inner);
                Ok(())
            }
            Ok(Err(e)) => Err(e),
            Err(_) => Err(ObserveError {
                name: self.name.clone(),
                source: std::io::Error::other("the observer's thread panicked"),
            }),
        }
    }
}

fn serve<O: Observer>(
    mut inner: O,
    names: Vec<String>,
    rows: Receiver<Row>,
    free: SyncSender<Vec<f64>>,
) -> Result<O, ObserveError> {
    inner.start(&names)?;
    loop {
        match rows.recv() {
            Ok(Row::At(t, values)) => {
                inner.observe(t, &StateView::new(&names, &values))?;
                // The run loop may have stopped waiting for buffers; nothing to return them to.
                let _ = free.send(values);
            }
            Ok(Row::Sync(reply)) => {
                let mut positions = Vec::new();
                let r = inner.sync(&mut positions);
                let failed = r.as_ref().err().map(|e| ObserveError {
                    name: e.name.clone(),
                    source: std::io::Error::new(e.source.kind(), e.source.to_string()),
                });
                let _ = reply.send(r.map(|()| positions));
                if let Some(e) = failed {
                    return Err(e);
                }
            }
            Ok(Row::Finish) | Err(_) => break,
        }
    }
    inner.finish()?;
    Ok(inner)
}

impl<O: Observer + Send + 'static> Observer for Threaded<O> {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        self.join()?;
        let Some(inner) = self.idle.take() else { return Ok(()) };
        let (rows, rows_rx) = sync_channel(POOL);
        let (free_tx, free) = sync_channel(POOL);
        for _ in 0..POOL {
            free_tx.send(vec![0.0; names.len()]).expect("the pool fits its channel");
        }
        let names = names.to_vec();
        let thread = std::thread::spawn(move || serve(inner, names, rows_rx, free_tx));
        self.running = Some(Running { rows, free, thread });
        Ok(())
    }

    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        let Some(running) = &self.running else { return Ok(()) };
        // Only a stopped thread closes the pool: its result says why.
        let Ok(mut values) = running.free.recv() else { return self.join() };
        values.copy_from_slice(view.values());
        if running.rows.send(Row::At(t, values)).is_err() {
            return self.join();
        }
        Ok(())
    }

    fn sync(&mut self, positions: &mut Vec<OutputPosition>) -> Result<(), ObserveError> {
        let Some(running) = &self.running else { return Ok(()) };
        let (reply, answer) = sync_channel(1);
        if running.rows.send(Row::Sync(reply)).is_err() {
            return self.join();
        }
        match answer.recv() {
            Ok(Ok(mut p)) => {
                positions.append(&mut p);
                Ok(())
            }
            Ok(Err(e)) => Err(e),
            Err(_) => self.join(),
        }
    }

    fn finish(&mut self) -> Result<(), ObserveError> {
        if let Some(running) = &self.running {
            // A stopped thread has dropped the receiver; join reports its error.
            let _ = running.rows.send(Row::Finish);
        }
        self.join()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observe::CsvObserver;
    use std::io::{self, Write};

    fn rows(n: usize) -> Vec<(f64, Vec<f64>)> {
        (0..n).map(|k| (k as f64 * 0.1, vec![k as f64, 1.0 / (k as f64 + 3.0)])).collect()
    }

    fn names() -> Vec<String> {
        vec!["a".into(), "b".into()]
    }

    /// Writes the same text as the observer it wraps, for more rows than the pool holds.
    #[test]
    fn writes_what_the_direct_observer_writes() {
        let mut direct = CsvObserver::new("csv", Vec::new(), None);
        let mut threaded = Threaded::new("csv", CsvObserver::new("csv", Vec::new(), None));
        let names = names();
        for o in [&mut direct as &mut dyn Observer, &mut threaded] {
            o.start(&names).unwrap();
            for (t, x) in rows(5 * POOL) {
                o.observe(t, &StateView::new(&names, &x)).unwrap();
            }
            o.finish().unwrap();
        }
        let threaded = threaded.into_inner().unwrap().into_inner();
        assert_eq!(String::from_utf8(threaded).unwrap(), String::from_utf8(direct.into_inner()).unwrap());
    }

    /// A writer that fails after `ok` writes.
    struct Failing {
        ok: usize,
    }

    impl Write for Failing {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.ok == 0 {
                return Err(io::Error::other("disk full"));
            }
            self.ok -= 1;
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn the_inner_error_comes_back() {
        let mut o = Threaded::new("out.csv", CsvObserver::new("out.csv", Failing { ok: 3 }, None));
        let names = names();
        o.start(&names).unwrap();
        let mut first_error = None;
        for (t, x) in rows(10 * POOL) {
            if let Err(e) = o.observe(t, &StateView::new(&names, &x)) {
                first_error = Some(e);
                break;
            }
        }
        let e = first_error.or_else(|| o.finish().err()).expect("the write error is reported");
        assert_eq!(e.name, "out.csv");
        assert!(e.to_string().contains("disk full"), "{e}");
    }
}
