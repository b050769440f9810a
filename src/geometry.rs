//! What a model looks like: each object that has a shape describes it once, here in the
//! library, so that every front end (the browser page, a VTK writer, Python) draws the same
//! thing. A shape names where each of its positions comes from — a state, an output port of
//! another object (through the wiring), or a fixed value — so that drawing a recorded frame is
//! indexing into the recorded values.
//!
//! An object describes its shape in its own terms ([`ObjectShape`], from
//! [`crate::objects::SimObject::shape`]): its own states, its own input ports, fixed values.
//! [`crate::Simulation::geometry`] resolves those into columns of the view the observers see
//! (the states, then the observed outputs, which it extends by the ports a shape reads), and
//! adds the seabed and the sea.
//!
//! Coordinates are the model's: x north, y east, z down (NED), the still-water surface at
//! z = 0 and the seabed at z = `Depth`.

use serde::Serialize;

/// Where one coordinate comes from, in the object's own terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Local {
    /// The object's state at this index (of its own state slice).
    State(usize),
    /// Component `component` of the object's input port `port`.
    Input {
        /// The input port's index.
        port: usize,
        /// The component.
        component: usize,
    },
    /// A value that does not change.
    Fixed(f64),
}

/// One bar of a mesh: two nodes, its unstretched length and axial stiffness, from which a
/// front end colours it by tension, EA (|Δx| / L − 1) when stretched.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bar {
    /// The first node (index into the mesh's nodes).
    pub a: u32,
    /// The second node.
    pub b: u32,
    /// The unstretched length, m.
    pub rest_length: f64,
    /// The axial stiffness EA, N.
    pub ea: f64,
}

/// What kind of thing a mesh is, for how it is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshKind {
    /// A line or a network of lines: polylines through the nodes, the end points on their
    /// ports.
    Line,
    /// A net: its mesh of nodes and bars.
    Net,
}

/// The solid a body is drawn as, in its body frame (centred at `centre`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Solid {
    /// An upright cylinder (its axis the body's z) of this radius and height.
    Cylinder {
        /// m.
        radius: f64,
        /// m.
        height: f64,
    },
    /// A box of these side lengths along the body's axes.
    Box {
        /// m.
        size: [f64; 3],
    },
    /// A sphere.
    Sphere {
        /// m.
        radius: f64,
    },
}

/// A shape, its positions given as `C`: [`Local`] as an object describes itself
/// ([`ObjectShape`]), [`Coord`] once resolved into the recorded columns.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Shape<C> {
    /// Nodes joined by bars (a line, a network of lines, a net).
    Mesh {
        /// How it is drawn.
        kind: MeshKind,
        /// The node positions.
        nodes: Vec<[C; 3]>,
        /// The bars.
        bars: Vec<Bar>,
    },
    /// A rigid body.
    Body {
        /// The body's position (its origin).
        position: [C; 3],
        /// Its orientation, a unit quaternion (w, x, y, z) from the body frame to the model's.
        orientation: [C; 4],
        /// The solid.
        solid: Solid,
        /// The solid's centre in the body frame, m.
        centre: [f64; 3],
    },
    /// A point (a mass, a probe) drawn as a small sphere.
    Point {
        /// Where.
        position: [C; 3],
        /// The sphere's radius, m.
        radius: f64,
    },
}

/// An object's shape in its own terms.
pub type ObjectShape = Shape<Local>;

impl<C> Shape<C> {
    /// The same shape with every coordinate mapped by `f`.
    pub fn map<D>(self, mut f: impl FnMut(C) -> D) -> Shape<D> {
        let mut point = |p: [C; 3]| p.map(&mut f);
        match self {
            Shape::Mesh { kind, nodes, bars } => {
                Shape::Mesh { kind, nodes: nodes.into_iter().map(point).collect(), bars }
            }
            Shape::Body { position, orientation, solid, centre } => {
                let position = point(position);
                Shape::Body { position, orientation: orientation.map(f), solid, centre }
            }
            Shape::Point { position, radius } => Shape::Point { position: point(position), radius },
        }
    }

    /// Every position the shape draws (the mesh's nodes, the body's origin, the point).
    pub fn positions(&self) -> Vec<&[C; 3]> {
        match self {
            Shape::Mesh { nodes, .. } => nodes.iter().collect(),
            Shape::Body { position, .. } | Shape::Point { position, .. } => vec![position],
        }
    }
}

/// Where one coordinate of a drawn position comes from at each recorded frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Coord {
    /// The column of the recorded values (the view: the states, then the observed outputs).
    Column(usize),
    /// A fixed value, as `{"value": x}`.
    Value {
        /// The value.
        value: f64,
    },
}

impl Coord {
    /// The coordinate in a recorded row.
    pub fn at(&self, row: &[f64]) -> f64 {
        match *self {
            Coord::Column(k) => row[k],
            Coord::Value { value } => value,
        }
    }
}

/// An object's shape, resolved into the recorded columns.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DrawnShape {
    /// The object.
    pub object: String,
    /// Its shape.
    #[serde(flatten)]
    pub shape: Shape<Coord>,
}

/// The sea surface: the elevation on a grid around the model, at each recorded frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SurfaceGrid {
    /// The grid's x coordinates (north), m.
    pub x: Vec<f64>,
    /// Its y coordinates (east), m.
    pub y: Vec<f64>,
}

/// The model's geometry: the shapes, the seabed and the sea surface's grid.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Geometry {
    /// Every object's shape, in object order.
    pub shapes: Vec<DrawnShape>,
    /// The seabed's depth (z of the plane), m, if there is one.
    pub seabed: Option<f64>,
    /// The grid the sea surface is drawn on, when the model has waves (its elevation at a
    /// time from [`crate::Simulation::sea_elevation`]); in calm water the surface is z = 0.
    pub surface: Option<SurfaceGrid>,
    /// The smallest box that holds every position at the start, `[min, max]`.
    pub bounds: [[f64; 3]; 2],
}

impl Geometry {
    /// The positions of `shape` in a recorded row.
    pub fn positions_at(shape: &Shape<Coord>, row: &[f64]) -> Vec<[f64; 3]> {
        shape.positions().into_iter().map(|p| p.map(|c| c.at(row))).collect()
    }
}
