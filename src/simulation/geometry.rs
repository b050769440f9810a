//! [`Simulation::geometry`]: the objects' shapes resolved into the recorded columns, with the
//! seabed and the sea surface's grid.

use super::Simulation;
use crate::geometry::{Coord, DrawnShape, Geometry, Local, SurfaceGrid};
use crate::model::wiring::InputSource;

/// Points per side of the sea surface's grid.
const SURFACE_POINTS: usize = 33;

impl Simulation {
    /// What the model looks like: every object's shape, its positions as columns of the
    /// values the observers see (the states, then the observed outputs), the seabed and, with
    /// waves, the grid the sea surface is drawn on ([`Simulation::sea_elevation`] gives its
    /// elevation). The output ports the shapes read (a line's ends on a body's points) are
    /// added to the observed outputs, at the end of the view: call it before the run, and a
    /// [`crate::observe::Recorder`] then records every column a frame needs. A position
    /// summed from several output ports is not drawn (its coordinates are NaN).
    pub fn geometry(&mut self) -> Geometry {
        let mut shapes = Vec::new();
        for o in 0..self.model.objects().len() {
            let Some(shape) = self.model.objects()[o].shape() else { continue };
            let object = self.model.objects()[o].name().to_string();
            let first_state = self.model.object_states(o).start;
            let shape = shape.map(|l| self.coord(o, first_state, l));
            shapes.push(DrawnShape { object, shape });
        }
        self.evaluate_observed();
        // The view at the current time (the state alone when no output is observed).
        let row = if self.observed.ports.is_empty() { &self.x } else { &self.observed.values };
        let mut bounds = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
        for p in shapes.iter().flat_map(|s| Geometry::positions_at(&s.shape, row)) {
            for k in 0..3 {
                if p[k].is_finite() {
                    bounds[0][k] = bounds[0][k].min(p[k]);
                    bounds[1][k] = bounds[1][k].max(p[k]);
                }
            }
        }
        if bounds[0][0] > bounds[1][0] {
            bounds = [[0.0; 3]; 2];
        }
        let env = super::build::environment(&self.config).ok();
        let seabed = env.as_ref().and_then(|e| e.depth);
        let surface = env.as_ref().and_then(|e| e.sea()).map(|_| surface_grid(&bounds));
        self.environment = env;
        Geometry { shapes, seabed, surface, bounds }
    }

    /// The sea's elevation η (m, positive up: the surface is at z = −η) at (x, y) and time
    /// `t`, ramp included; 0 in calm water or before [`Simulation::geometry`] has read the
    /// water.
    pub fn sea_elevation(&self, t: f64, x: f64, y: f64) -> f64 {
        match self.environment.as_ref().and_then(|e| e.sea()) {
            Some(sea) => sea.kinematics([x, y, 0.0], t).elevation,
            None => 0.0,
        }
    }

    /// The names of the columns the observers see (and a [`crate::observe::Recorder`]
    /// records): the states, then the observed outputs, those the geometry added included.
    pub fn column_names(&self) -> &[String] {
        if self.observed.ports.is_empty() {
            self.model.state_names()
        } else {
            &self.observed.names
        }
    }

    /// The elevation η on `grid` at time `t`, row by row: `η[j * x.len() + i]` at
    /// (`x[i]`, `y[j]`).
    pub fn sea_surface(&self, t: f64, grid: &SurfaceGrid) -> Vec<f64> {
        grid.y.iter().flat_map(|&y| grid.x.iter().map(move |&x| self.sea_elevation(t, x, y))).collect()
    }

    /// One coordinate of object `o` (whose states start at `first_state`) as a column of the
    /// view, observing the output port an input reads when it is not observed yet.
    fn coord(&mut self, o: usize, first_state: usize, local: Local) -> Coord {
        match local {
            Local::State(k) => Coord::Column(first_state + k),
            Local::Fixed(value) => Coord::Value { value },
            Local::Input { port, component } => match self.model.input_source(o, port) {
                InputSource::Constant(v) => Coord::Value { value: v.get(component).copied().unwrap_or(f64::NAN) },
                InputSource::Sum(terms) => match terms.as_slice() {
                    [] => Coord::Value { value: 0.0 },
                    [source] => Coord::Column(self.observe_port(*source) + component),
                    _ => Coord::Value { value: f64::NAN },
                },
            },
        }
    }

    /// The first column of output port `(object, port)` in the view, added to the observed
    /// outputs when it is not there.
    fn observe_port(&mut self, port: (usize, usize)) -> usize {
        let width = |&(o, p): &(usize, usize)| self.model.objects()[o].outputs()[p].width;
        let mut at = self.model.n_states();
        for q in &self.observed.ports {
            if *q == port {
                return at;
            }
            at += width(q);
        }
        let (obj, spec) = (&self.model.objects()[port.0], &self.model.objects()[port.0].outputs()[port.1]);
        let names: Vec<String> = (0..spec.width).map(|k| format!("{}.{}[{k}]", obj.name(), spec.name)).collect();
        self.observed.ports.push(port);
        self.observed.names.extend(names);
        self.observed.values.resize(self.observed.names.len(), 0.0);
        at
    }
}

/// A square-celled grid over the model's horizontal extent and a margin of a fifth of it
/// (at least 20 m) on every side.
fn surface_grid(bounds: &[[f64; 3]; 2]) -> SurfaceGrid {
    let span = (bounds[1][0] - bounds[0][0]).max(bounds[1][1] - bounds[0][1]);
    let margin = (0.2 * span).max(20.0);
    let axis = |k: usize| -> Vec<f64> {
        let (lo, hi) = (bounds[0][k] - margin, bounds[1][k] + margin);
        (0..SURFACE_POINTS).map(|i| lo + (hi - lo) * i as f64 / (SURFACE_POINTS - 1) as f64).collect()
    };
    SurfaceGrid { x: axis(0), y: axis(1) }
}
