//! Compiled expressions: a flat register-machine program evaluating a list of graph roots.
//!
//! Instruction `k` writes scratch slot `k`; its operands are earlier slots, a state, an input
//! component, `t` or an inline constant. Running a program is one pass over the instruction
//! array with no allocation, no strings and no tree: the scratch array is sized at compile
//! time ([`Program::scratch_len`]) and provided by the caller.

use super::expr::{Fn1, Fn2, Graph, Node, NodeId, Var};

/// Where an instruction reads an operand from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Arg {
    Slot(u32),
    State(u32),
    Input(u32),
    Time,
    Const(f64),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    Unary(Fn1),
    Binary(Fn2),
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Instr {
    op: Op,
    a: Arg,
    /// Unused by unary operations.
    b: Arg,
}

/// A compiled list of expressions: `run` writes expression `k` into `out[k]`.
#[derive(Clone, Debug, Default)]
pub struct Program {
    instrs: Vec<Instr>,
    results: Vec<Arg>,
}

impl Program {
    /// Compile `roots` (in this order) from the graph. Subexpressions shared between roots
    /// are computed once.
    pub fn compile(graph: &mut Graph, roots: &[NodeId]) -> Program {
        let order = graph.postorder(roots);
        // arg_of[k]: where the value of order[k] is found.
        let mut arg_of: Vec<Arg> = Vec::with_capacity(order.len());
        let mut instrs = Vec::new();
        for id in order {
            let arg = match graph.node(id) {
                Node::Const(bits) => Arg::Const(f64::from_bits(bits)),
                Node::Var(Var::State(i)) => Arg::State(i),
                Node::Var(Var::Input(i)) => Arg::Input(i),
                Node::Var(Var::Time) => Arg::Time,
                Node::Unary(f, a) => {
                    instrs.push(Instr { op: Op::Unary(f), a: arg_of[graph.local_index(a)], b: Arg::Const(0.0) });
                    Arg::Slot(slot(instrs.len() - 1))
                }
                Node::Binary(f, a, b) => {
                    instrs.push(Instr {
                        op: Op::Binary(f),
                        a: arg_of[graph.local_index(a)],
                        b: arg_of[graph.local_index(b)],
                    });
                    Arg::Slot(slot(instrs.len() - 1))
                }
            };
            arg_of.push(arg);
        }
        let results = roots.iter().map(|&r| arg_of[graph.local_index(r)]).collect();
        Program { instrs, results }
    }

    /// The length of scratch that [`Program::run`] needs.
    pub fn scratch_len(&self) -> usize {
        self.instrs.len()
    }

    /// Evaluate every expression at `(t, x, u)` into `out`. `u` is all input components
    /// concatenated in port order; `scratch` has at least [`Program::scratch_len`] entries.
    pub fn run(&self, t: f64, x: &[f64], u: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        debug_assert!(scratch.len() >= self.instrs.len());
        debug_assert_eq!(out.len(), self.results.len());
        let scratch = &mut scratch[..self.instrs.len()];
        for k in 0..self.instrs.len() {
            let ins = self.instrs[k];
            let a = fetch(ins.a, t, x, u, scratch);
            scratch[k] = match ins.op {
                Op::Unary(f) => f.apply(a),
                Op::Binary(f) => f.apply(a, fetch(ins.b, t, x, u, scratch)),
            };
        }
        for (o, &r) in out.iter_mut().zip(&self.results) {
            *o = fetch(r, t, x, u, scratch);
        }
    }
}

fn slot(k: usize) -> u32 {
    u32::try_from(k).expect("program over 2^32 instructions")
}

#[inline(always)]
fn fetch(arg: Arg, t: f64, x: &[f64], u: &[f64], scratch: &[f64]) -> f64 {
    match arg {
        Arg::Slot(k) => scratch[k as usize],
        Arg::State(i) => x[i as usize],
        Arg::Input(i) => u[i as usize],
        Arg::Time => t,
        Arg::Const(c) => c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_subexpressions_are_computed_once() {
        let mut g = Graph::new();
        let x = g.var(Var::State(0));
        let y = g.var(Var::Input(0));
        let t = g.var(Var::Time);
        let s = g.binary(Fn2::Add, x, y); // x + u
        let e = g.unary(Fn1::Exp, s);
        let r0 = g.binary(Fn2::Mul, e, t); // exp(x+u)·t
        let r1 = g.binary(Fn2::Sub, e, s); // exp(x+u) − (x+u)
        let p = Program::compile(&mut g, &[r0, r1, x]);
        assert_eq!(p.scratch_len(), 4); // add, exp, mul, sub
        let mut scratch = vec![0.0; p.scratch_len()];
        let mut out = [0.0; 3];
        p.run(2.0, &[0.3], &[0.4], &mut scratch, &mut out);
        let s = 0.3f64 + 0.4;
        assert_eq!(out, [s.exp() * 2.0, s.exp() - s, 0.3]);
    }
}
