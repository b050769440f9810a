//! The expression graph of an `Equations` object: a hash-consed DAG of `f64` expressions over
//! states, input components and `t`, built through constructors that fold constants and the
//! trivial 0/1 identities, and differentiated symbolically into the same graph.
//!
//! Hash-consing makes every distinct subexpression one node, so a subexpression shared by
//! several rates (or by a rate and its derivatives) is computed once by the compiled program.
//! Every traversal is iterative: a sum of 2,000 terms is a left-leaning chain 2,000 deep.

use crate::math;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A leaf that is not a constant. Parameters are constants and never appear here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Var {
    /// The object's state `i` (each `<State>` is one component).
    State(u32),
    /// Component `i` of the object's inputs, concatenated in input-port order.
    Input(u32),
    Time,
}

/// One-argument operations. `Step` (Heaviside, 1 for x > 0) only appears in derivatives of
/// `min`/`max`; `Powi` is `x^n` for a small constant integer `n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fn1 {
    Neg,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Ln,
    Log10,
    Sqrt,
    Abs,
    Sign,
    Step,
    Powi(i32),
}

/// Two-argument operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fn2 {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Atan2,
    Min,
    Max,
}

/// The largest |n| for which `x^n` is computed by repeated multiplication (`powi`) rather
/// than `powf`; beyond it `powi` loses accuracy.
const POWI_MAX: f64 = 16.0;

impl Fn1 {
    /// The value. Shared by constant folding and the compiled program, so both agree.
    #[inline]
    pub fn apply(self, a: f64) -> f64 {
        match self {
            Fn1::Neg => -a,
            Fn1::Sin => math::sin(a),
            Fn1::Cos => math::cos(a),
            Fn1::Tan => math::tan(a),
            Fn1::Asin => math::asin(a),
            Fn1::Acos => math::acos(a),
            Fn1::Atan => math::atan(a),
            Fn1::Sinh => math::sinh(a),
            Fn1::Cosh => math::cosh(a),
            Fn1::Tanh => math::tanh(a),
            Fn1::Exp => math::exp(a),
            Fn1::Ln => math::ln(a),
            Fn1::Log10 => math::log10(a),
            Fn1::Sqrt => a.sqrt(),
            Fn1::Abs => a.abs(),
            // Unlike `f64::signum`, sign(0) = 0; NaN stays NaN.
            Fn1::Sign => {
                if a > 0.0 {
                    1.0
                } else if a < 0.0 {
                    -1.0
                } else {
                    a * 0.0
                }
            }
            Fn1::Step => {
                if a > 0.0 {
                    1.0
                } else {
                    a * 0.0 + 0.0
                }
            }
            Fn1::Powi(n) => math::powi(a, n),
        }
    }
}

impl Fn2 {
    #[inline]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Fn2::Add => a + b,
            Fn2::Sub => a - b,
            Fn2::Mul => a * b,
            Fn2::Div => a / b,
            Fn2::Pow => math::pow(a, b),
            Fn2::Atan2 => math::atan2(a, b),
            // NaN-propagating (f64::min would hide a NaN from the solver). The branch taken
            // at a tie matches the derivative rule in `Graph::binary_adjoint`.
            Fn2::Min => {
                if b < a {
                    b
                } else if a <= b {
                    a
                } else {
                    f64::NAN
                }
            }
            Fn2::Max => {
                if b > a {
                    b
                } else if a >= b {
                    a
                } else {
                    f64::NAN
                }
            }
        }
    }
}

/// Index of a node in its [`Graph`].
pub type NodeId = u32;

/// A node. A constant is keyed by its bit pattern so that nodes can be hashed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    Const(u64),
    Var(Var),
    Unary(Fn1, NodeId),
    Binary(Fn2, NodeId, NodeId),
}

/// FxHash (rustc's multiply-rotate hash) with a final mix: several times cheaper than the
/// default SipHash on the small keys here. The keys are not attacker-controlled in a way
/// that matters: a pathological input file only makes its own build slower.
#[derive(Default, Clone, Copy)]
pub struct FxHasher(u64);

impl Hasher for FxHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.write_u64(u64::from(i));
    }
    #[inline]
    fn write_u8(&mut self, i: u8) {
        self.write_u64(u64::from(i));
    }
    #[inline]
    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
    #[inline]
    fn write_isize(&mut self, i: isize) {
        self.write_u64(i as u64);
    }
    /// Finished with MurmurHash3's `fmix64`: the multiply leaves the low bits (which pick
    /// the bucket) weakly mixed, and node ids differ mostly in their middle bits.
    #[inline]
    fn finish(&self) -> u64 {
        let mut h = self.0;
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        h ^ (h >> 33)
    }
}

pub type FxBuildHasher = BuildHasherDefault<FxHasher>;

/// The graph: nodes, their hash-consing index, and per-node marks that let a traversal
/// number the nodes it visits without a hash set (valid where `mark == epoch`).
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, NodeId, FxBuildHasher>,
    mark: Vec<u32>,
    local: Vec<u32>,
    epoch: u32,
}

/// What one root expression depends on, and its derivative with respect to each of those.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The states and input components that occur in the (simplified) expression, sorted.
    /// `t` is not listed.
    pub deps: Vec<Var>,
    /// `derivatives[k]` = ∂root/∂deps[k].
    pub derivatives: Vec<NodeId>,
}

impl Graph {
    /// A graph holding the constants 0 (node 0) and 1 (node 1), which
    /// [`Graph::constant`] returns without hashing.
    pub fn new() -> Self {
        let mut g =
            Graph { nodes: Vec::new(), index: HashMap::default(), mark: Vec::new(), local: Vec::new(), epoch: 0 };
        g.intern(Node::Const(0f64.to_bits()));
        g.intern(Node::Const(1f64.to_bits()));
        g
    }

    pub fn node(&self, id: NodeId) -> Node {
        self.nodes[id as usize]
    }

    fn intern(&mut self, node: Node) -> NodeId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = NodeId::try_from(self.nodes.len()).expect("expression graph over 2^32 nodes");
        self.nodes.push(node);
        self.index.insert(node, id);
        id
    }

    pub fn constant(&mut self, v: f64) -> NodeId {
        const ZERO: u64 = 0f64.to_bits();
        const ONE: u64 = 1f64.to_bits();
        match v.to_bits() {
            ZERO => 0,
            ONE => 1,
            bits => self.intern(Node::Const(bits)),
        }
    }

    pub fn var(&mut self, v: Var) -> NodeId {
        self.intern(Node::Var(v))
    }

    /// The value of a constant node.
    pub fn as_const(&self, id: NodeId) -> Option<f64> {
        match self.node(id) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    pub fn unary(&mut self, f: Fn1, a: NodeId) -> NodeId {
        if let Some(c) = self.as_const(a) {
            return self.constant(f.apply(c));
        }
        match (f, self.node(a)) {
            (Fn1::Neg, Node::Unary(Fn1::Neg, inner)) => inner,
            (Fn1::Powi(0), _) => self.constant(1.0),
            (Fn1::Powi(1), _) => a,
            _ => self.intern(Node::Unary(f, a)),
        }
    }

    /// A binary node, folded. `0·x → 0` and `0/x → 0` hold for finite `x` only: an
    /// expression that multiplies by a zero parameter loses that term (and its sparsity).
    pub fn binary(&mut self, f: Fn2, a: NodeId, b: NodeId) -> NodeId {
        let (ca, cb) = (self.as_const(a), self.as_const(b));
        if let (Some(x), Some(y)) = (ca, cb) {
            return self.constant(f.apply(x, y));
        }
        let neg_of = |g: &Graph, id: NodeId| match g.node(id) {
            Node::Unary(Fn1::Neg, inner) => Some(inner),
            _ => None,
        };
        match f {
            Fn2::Add => {
                if ca == Some(0.0) {
                    return b;
                }
                if cb == Some(0.0) {
                    return a;
                }
                if let Some(nb) = neg_of(self, b) {
                    return self.binary(Fn2::Sub, a, nb);
                }
                if let Some(na) = neg_of(self, a) {
                    return self.binary(Fn2::Sub, b, na);
                }
            }
            Fn2::Sub => {
                if cb == Some(0.0) {
                    return a;
                }
                if ca == Some(0.0) {
                    return self.unary(Fn1::Neg, b);
                }
                if let Some(nb) = neg_of(self, b) {
                    return self.binary(Fn2::Add, a, nb);
                }
            }
            Fn2::Mul => {
                if ca == Some(0.0) || cb == Some(0.0) {
                    return self.constant(0.0);
                }
                if ca == Some(1.0) {
                    return b;
                }
                if cb == Some(1.0) {
                    return a;
                }
                if ca == Some(-1.0) {
                    return self.unary(Fn1::Neg, b);
                }
                if cb == Some(-1.0) {
                    return self.unary(Fn1::Neg, a);
                }
            }
            Fn2::Div => {
                if ca == Some(0.0) {
                    return self.constant(0.0);
                }
                if cb == Some(1.0) {
                    return a;
                }
                if cb == Some(-1.0) {
                    return self.unary(Fn1::Neg, a);
                }
            }
            Fn2::Pow => {
                if let Some(e) = cb {
                    if e == 0.0 {
                        return self.constant(1.0);
                    }
                    if e == 1.0 {
                        return a;
                    }
                    if e.fract() == 0.0 && e.abs() <= POWI_MAX {
                        return self.unary(Fn1::Powi(e as i32), a);
                    }
                }
                if ca == Some(1.0) {
                    return self.constant(1.0);
                }
            }
            Fn2::Atan2 | Fn2::Min | Fn2::Max => {}
        }
        self.intern(Node::Binary(f, a, b))
    }

    fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Fn2::Add, a, b)
    }
    fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Fn2::Sub, a, b)
    }
    fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Fn2::Mul, a, b)
    }
    fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Fn2::Div, a, b)
    }

    /// The nodes reachable from `roots`, children before parents. Until the next traversal,
    /// [`Graph::local_index`] gives each visited node's position in the returned order.
    pub fn postorder(&mut self, roots: &[NodeId]) -> Vec<NodeId> {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.mark.fill(0);
            self.epoch = 1;
        }
        self.mark.resize(self.nodes.len(), 0);
        self.local.resize(self.nodes.len(), 0);
        let epoch = self.epoch;
        let mut order = Vec::new();
        let mut stack: Vec<(NodeId, bool)> = Vec::new();
        for &r in roots {
            stack.push((r, false));
            while let Some((id, expanded)) = stack.pop() {
                let i = id as usize;
                if expanded {
                    self.local[i] = order.len() as u32;
                    order.push(id);
                    continue;
                }
                if self.mark[i] == epoch {
                    continue;
                }
                self.mark[i] = epoch;
                stack.push((id, true));
                match self.nodes[i] {
                    Node::Unary(_, a) => stack.push((a, false)),
                    Node::Binary(_, a, b) => {
                        stack.push((b, false));
                        stack.push((a, false));
                    }
                    Node::Const(_) | Node::Var(_) => {}
                }
            }
        }
        order
    }

    /// The position of `id` in the order returned by the last [`Graph::postorder`] (which
    /// must have visited it).
    pub fn local_index(&self, id: NodeId) -> usize {
        debug_assert_eq!(self.mark[id as usize], self.epoch);
        self.local[id as usize] as usize
    }

    /// The dependencies of `root` and its derivative with respect to each, by one symbolic
    /// reverse (adjoint) sweep over the root's subgraph: the cost is linear in its size
    /// however many variables it depends on (a sum of 2,000 states has 2,000 derivatives).
    pub fn analyse(&mut self, root: NodeId) -> Analysis {
        let order = self.postorder(&[root]);
        // Whether a node depends on any state or input: only those receive adjoints.
        let mut varying = vec![false; order.len()];
        for (k, &id) in order.iter().enumerate() {
            varying[k] = match self.node(id) {
                Node::Var(Var::State(_) | Var::Input(_)) => true,
                Node::Const(_) | Node::Var(Var::Time) => false,
                Node::Unary(_, a) => varying[self.local_index(a)],
                Node::Binary(_, a, b) => varying[self.local_index(a)] || varying[self.local_index(b)],
            };
        }
        // adjoint[k] = ∂root/∂order[k], accumulated over the parents.
        let mut adjoint: Vec<Option<NodeId>> = vec![None; order.len()];
        if varying[order.len() - 1] {
            adjoint[order.len() - 1] = Some(self.constant(1.0));
        }
        let mut deps = Vec::new();
        // Reverse postorder: every parent is done before its children.
        for (k, &id) in order.iter().enumerate().rev() {
            let Some(adj) = adjoint[k] else { continue };
            match self.node(id) {
                Node::Var(v) => deps.push((v, adj)),
                Node::Const(_) => {}
                Node::Unary(f, a) => {
                    let c = self.unary_adjoint(id, f, a, adj);
                    self.accumulate(&mut adjoint, a, c);
                }
                Node::Binary(f, a, b) => {
                    for (child, wrt_b) in [(a, false), (b, true)] {
                        if varying[self.local_index(child)] {
                            let c = self.binary_adjoint(id, f, (a, b), adj, wrt_b);
                            self.accumulate(&mut adjoint, child, c);
                        }
                    }
                }
            }
        }
        deps.sort_unstable_by_key(|&(v, _)| v);
        Analysis { deps: deps.iter().map(|&(v, _)| v).collect(), derivatives: deps.iter().map(|&(_, d)| d).collect() }
    }

    fn accumulate(&mut self, adjoint: &mut [Option<NodeId>], child: NodeId, contribution: NodeId) {
        let k = self.local_index(child);
        adjoint[k] = Some(match adjoint[k] {
            Some(prev) => self.add(prev, contribution),
            None => contribution,
        });
    }

    /// `adj · f'(a)` for the node `id = f(a)` (`id` stands for f(a) where that is cheaper).
    fn unary_adjoint(&mut self, id: NodeId, f: Fn1, a: NodeId, adj: NodeId) -> NodeId {
        let one = self.constant(1.0);
        let slope = match f {
            Fn1::Neg => return self.unary(Fn1::Neg, adj),
            Fn1::Sin => self.unary(Fn1::Cos, a),
            Fn1::Cos => {
                let s = self.unary(Fn1::Sin, a);
                self.unary(Fn1::Neg, s)
            }
            // tan' = 1 + tan²
            Fn1::Tan => {
                let t2 = self.mul(id, id);
                self.add(one, t2)
            }
            // asin' = 1/√(1 − a²), acos' = −asin'
            Fn1::Asin | Fn1::Acos => {
                let a2 = self.mul(a, a);
                let r = self.sub(one, a2);
                let r = self.unary(Fn1::Sqrt, r);
                let q = self.div(adj, r);
                return if f == Fn1::Acos { self.unary(Fn1::Neg, q) } else { q };
            }
            // atan' = 1/(1 + a²)
            Fn1::Atan => {
                let a2 = self.mul(a, a);
                let r = self.add(one, a2);
                return self.div(adj, r);
            }
            Fn1::Sinh => self.unary(Fn1::Cosh, a),
            Fn1::Cosh => self.unary(Fn1::Sinh, a),
            // tanh' = 1 − tanh²
            Fn1::Tanh => {
                let t2 = self.mul(id, id);
                self.sub(one, t2)
            }
            Fn1::Exp => id,
            Fn1::Ln => return self.div(adj, a),
            Fn1::Log10 => {
                let ln10 = self.constant(std::f64::consts::LN_10);
                let r = self.mul(a, ln10);
                return self.div(adj, r);
            }
            // √' = 1/(2√a)
            Fn1::Sqrt => {
                let two = self.constant(2.0);
                let r = self.mul(two, id);
                return self.div(adj, r);
            }
            Fn1::Abs => self.unary(Fn1::Sign, a),
            // Piecewise constant: derivative 0 wherever it exists.
            Fn1::Sign | Fn1::Step => return self.constant(0.0),
            Fn1::Powi(n) => {
                let k = self.constant(f64::from(n));
                let p = self.unary(Fn1::Powi(n - 1), a);
                self.mul(k, p)
            }
        };
        self.mul(adj, slope)
    }

    /// `adj · ∂f/∂a` (`wrt_b` false) or `adj · ∂f/∂b` (true) for the node `id = f(a, b)`.
    /// Computed one side at a time, so that a side that does not vary creates no nodes;
    /// the parts both sides share are one node by hash-consing.
    fn binary_adjoint(&mut self, id: NodeId, f: Fn2, (a, b): (NodeId, NodeId), adj: NodeId, wrt_b: bool) -> NodeId {
        match (f, wrt_b) {
            (Fn2::Add, _) | (Fn2::Sub, false) => adj,
            (Fn2::Sub, true) => self.unary(Fn1::Neg, adj),
            (Fn2::Mul, false) => self.mul(adj, b),
            (Fn2::Mul, true) => self.mul(adj, a),
            // ∂(a/b)/∂a = 1/b, ∂(a/b)/∂b = −(a/b)/b
            (Fn2::Div, false) => self.div(adj, b),
            (Fn2::Div, true) => {
                let r = self.mul(adj, id);
                let r = self.div(r, b);
                self.unary(Fn1::Neg, r)
            }
            // ∂(a^b)/∂a = b·a^(b−1) (folds to n·a^(n−1) for a constant b)
            (Fn2::Pow, false) => {
                let one = self.constant(1.0);
                let e = self.sub(b, one);
                let p = self.binary(Fn2::Pow, a, e);
                let s = self.mul(b, p);
                self.mul(adj, s)
            }
            // ∂(a^b)/∂b = a^b·ln a
            (Fn2::Pow, true) => {
                let ln_a = self.unary(Fn1::Ln, a);
                let s = self.mul(id, ln_a);
                self.mul(adj, s)
            }
            // ∂atan2(a, b)/∂a = b/(a² + b²), ∂/∂b = −a/(a² + b²)
            (Fn2::Atan2, _) => {
                let a2 = self.mul(a, a);
                let b2 = self.mul(b, b);
                let den = self.add(a2, b2);
                let q = self.div(adj, den);
                if wrt_b {
                    let r = self.mul(q, a);
                    self.unary(Fn1::Neg, r)
                } else {
                    self.mul(q, b)
                }
            }
            // min = b where b < a, else a: ∂/∂b = H(a − b), ∂/∂a = 1 − H(a − b).
            // max = b where b > a, else a: ∂/∂b = H(b − a), ∂/∂a = 1 − H(b − a).
            (Fn2::Min | Fn2::Max, _) => {
                let arg = if f == Fn2::Min { self.sub(a, b) } else { self.sub(b, a) };
                let h = self.unary(Fn1::Step, arg);
                if wrt_b {
                    self.mul(adj, h)
                } else {
                    let one = self.constant(1.0);
                    let rest = self.sub(one, h);
                    self.mul(adj, rest)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folding_removes_trivial_terms_and_shares_nodes() {
        let mut g = Graph::new();
        let x = g.var(Var::State(0));
        let zero = g.constant(0.0);
        let one = g.constant(1.0);
        let p = g.binary(Fn2::Mul, x, one);
        assert_eq!(p, x);
        let s = g.binary(Fn2::Add, zero, x);
        assert_eq!(s, x);
        let m = g.binary(Fn2::Mul, zero, x);
        assert_eq!(g.as_const(m), Some(0.0));
        let two = g.constant(2.0);
        let three = g.constant(3.0);
        let c = g.binary(Fn2::Pow, two, three);
        assert_eq!(g.as_const(c), Some(8.0));
        let sq = g.binary(Fn2::Pow, x, two);
        assert_eq!(g.node(sq), Node::Unary(Fn1::Powi(2), x));
        let n = g.unary(Fn1::Neg, x);
        let nn = g.unary(Fn1::Neg, n);
        assert_eq!(nn, x);
        let y = g.var(Var::State(1));
        let a1 = g.binary(Fn2::Add, x, y);
        let a2 = g.binary(Fn2::Add, x, y);
        assert_eq!(a1, a2);
    }

    #[test]
    fn sign_step_min_max_conventions() {
        assert_eq!(Fn1::Sign.apply(0.0), 0.0);
        assert_eq!(Fn1::Sign.apply(-2.0), -1.0);
        assert!(Fn1::Sign.apply(f64::NAN).is_nan());
        assert_eq!(Fn1::Step.apply(0.0), 0.0);
        assert_eq!(Fn1::Step.apply(1e-300), 1.0);
        assert!(Fn2::Min.apply(f64::NAN, 1.0).is_nan());
        assert!(Fn2::Max.apply(1.0, f64::NAN).is_nan());
        assert_eq!(Fn2::Min.apply(3.0, -1.0), -1.0);
        assert_eq!(Fn2::Max.apply(3.0, -1.0), 3.0);
    }

    #[test]
    fn deep_chain_is_analysed_without_recursion() {
        // x0 + x1 + … + x4999: a chain 5,000 deep.
        let mut g = Graph::new();
        let mut s = g.var(Var::State(0));
        for i in 1..5000 {
            let v = g.var(Var::State(i));
            s = g.binary(Fn2::Add, s, v);
        }
        let a = g.analyse(s);
        assert_eq!(a.deps.len(), 5000);
        assert!(a.derivatives.iter().all(|&d| g.as_const(d) == Some(1.0)));
    }
}
