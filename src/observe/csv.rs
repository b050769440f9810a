//! CSV output: `Time,` then one column per observed state; numbers printed with the
//! shortest representation that reads back to the same f64.
//!
//! Each row is formatted whole and handed to the writer in one `write_all`. Over a
//! `BufWriter` that keeps rows whole in the file, whatever their width: the buffer is
//! flushed before a row that does not fit in it, and a row wider than the buffer goes to
//! the operating system in one write of its own. So a killed run's file is a prefix of
//! whole rows.

use super::{ObserveError, Observer, OutputPosition, StateView};
use crate::config::write_f64;
use std::io::Write;

/// Writes `Time,` and the chosen states' names, then one line per output time.
pub struct CsvObserver<W: Write> {
    name: String,
    out: W,
    columns: Option<Vec<usize>>,
    line: String,
    /// Rows and bytes written (with those of the file it resumes).
    rows: u64,
    bytes: u64,
    /// The file holds its header already (a resumed run).
    resumed: bool,
}

impl<W: Write> CsvObserver<W> {
    /// `name` names the observer in errors (the file it writes); `columns` are the state
    /// indices written, in this order (`None`: all states).
    pub fn new(name: impl Into<String>, out: W, columns: Option<Vec<usize>>) -> Self {
        CsvObserver { name: name.into(), out, columns, line: String::new(), rows: 0, bytes: 0, resumed: false }
    }

    /// An observer that appends to a file truncated to `at` (a resumed run): no header,
    /// and its position counts on from `at`.
    pub fn resuming(name: impl Into<String>, out: W, columns: Option<Vec<usize>>, at: &OutputPosition) -> Self {
        let mut o = CsvObserver::new(name, out, columns);
        (o.rows, o.bytes, o.resumed) = (at.rows, at.bytes, true);
        o
    }

    fn err(&self, e: std::io::Error) -> ObserveError {
        ObserveError { name: self.name.clone(), source: e }
    }

    /// The writer back, after [`Observer::finish`].
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write> Observer for CsvObserver<W> {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        let columns = self.columns.get_or_insert_with(|| (0..names.len()).collect());
        if self.resumed {
            return Ok(());
        }
        let mut line = String::from("Time");
        for &i in columns.iter() {
            line.push(',');
            line.push_str(&names[i]);
        }
        line.push('\n');
        self.out.write_all(line.as_bytes()).map_err(|e| self.err(e))?;
        self.bytes += line.len() as u64;
        Ok(())
    }

    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        let x = view.values();
        self.line.clear();
        write_f64(&mut self.line, t);
        for &i in self.columns.as_deref().unwrap_or_default() {
            self.line.push(',');
            write_f64(&mut self.line, x[i]);
        }
        self.line.push('\n');
        let r = self.out.write_all(self.line.as_bytes());
        r.map_err(|e| self.err(e))?;
        self.rows += 1;
        self.bytes += self.line.len() as u64;
        Ok(())
    }

    fn finish(&mut self) -> Result<(), ObserveError> {
        let r = self.out.flush();
        r.map_err(|e| self.err(e))
    }

    fn sync(&mut self, positions: &mut Vec<OutputPosition>) -> Result<(), ObserveError> {
        let r = self.out.flush();
        r.map_err(|e| self.err(e))?;
        positions.push(OutputPosition { name: self.name.clone(), rows: self.rows, bytes: self.bytes });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_header_and_rows() {
        let names = vec!["M.Pos[0]".to_string(), "M.Pos[1]".to_string()];
        let mut buf = Vec::new();
        {
            let mut o = CsvObserver::new("csv", &mut buf, Some(vec![1]));
            o.start(&names).unwrap();
            o.observe(0.5, &StateView::new(&names, &[1.0, 2.0])).unwrap();
            o.finish().unwrap();
        }
        assert_eq!(String::from_utf8(buf).unwrap(), "Time,M.Pos[1]\n0.5,2\n");
    }
}
