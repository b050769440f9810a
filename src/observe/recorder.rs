//! An observer that keeps the outputs in memory: the times, the state names and a
//! row-major state matrix.

use super::{ObserveError, Observer, StateView};

/// Records the states at every output time.
///
/// ```
/// use fhsim::observe::{Observer, Recorder, StateView};
/// let names = vec!["a".to_string(), "b".to_string()];
/// let mut rec = Recorder::new();
/// rec.start(&names).unwrap();
/// rec.observe(0.0, &StateView::new(&names, &[1.0, 2.0])).unwrap();
/// rec.observe(1.0, &StateView::new(&names, &[3.0, 4.0])).unwrap();
/// assert_eq!(rec.times(), &[0.0, 1.0]);
/// assert_eq!(rec.column("b").unwrap(), vec![2.0, 4.0]);
/// assert_eq!(rec.row(1), &[3.0, 4.0]);
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recorder {
    columns: Option<Vec<usize>>,
    names: Vec<String>,
    times: Vec<f64>,
    states: Vec<f64>,
}

impl Recorder {
    /// Records every state.
    pub fn new() -> Self {
        Recorder::default()
    }

    /// Records only the states with these indices, in this order.
    pub fn with_columns(columns: Vec<usize>) -> Self {
        Recorder { columns: Some(columns), ..Recorder::default() }
    }

    /// The output times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The names of the recorded states (the matrix's columns).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The state matrix, row-major: row k holds the recorded states at `times()[k]`.
    pub fn states(&self) -> &[f64] {
        &self.states
    }

    /// The recorded states at `times()[k]`.
    pub fn row(&self, k: usize) -> &[f64] {
        let w = self.names.len();
        &self.states[k * w..(k + 1) * w]
    }

    /// One state over time, by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.names.iter().position(|n| n == name)?;
        Some((0..self.times.len()).map(|k| self.row(k)[j]).collect())
    }

    /// The recorded times, names and row-major states.
    pub fn into_parts(self) -> (Vec<f64>, Vec<String>, Vec<f64>) {
        (self.times, self.names, self.states)
    }
}

impl Observer for Recorder {
    fn start(&mut self, names: &[String]) -> Result<(), ObserveError> {
        let columns = self.columns.get_or_insert_with(|| (0..names.len()).collect());
        self.names = columns.iter().map(|&i| names[i].clone()).collect();
        self.times.clear();
        self.states.clear();
        Ok(())
    }

    fn observe(&mut self, t: f64, view: &StateView<'_>) -> Result<(), ObserveError> {
        let x = view.values();
        self.times.push(t);
        self.states.extend(self.columns.as_deref().unwrap_or_default().iter().map(|&i| x[i]));
        Ok(())
    }
}
