//! Native code for a [`Program`](super::program::Program)'s scalar code, by Cranelift
//! (native targets only; wasm32 and hosts Cranelift does not support keep the
//! interpreter).
//!
//! The function is `fn(t, x, u, out)`: it loads the states and inputs it reads, applies the
//! operations in the scalar code's order — `+ − × ÷`, negation, `abs` and `sqrt` as the
//! IEEE instructions, integer powers as `math::powi`'s products unrolled, every other
//! function as a call to the same Rust function the
//! interpreter calls ([`Fn1::apply`], [`Fn2::apply`]) — and stores each root. No
//! instruction is fused or reassociated (Cranelift does not contract `a·b + c`), so the
//! results are the interpreter's bit for bit (`tests::compiled_code_matches_the_interpreter`
//! in `program.rs`).

use cranelift_codegen::ir::{types, AbiParam, FuncRef, InstBuilder, MemFlagsData, Signature, UserFuncName, Value};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_codegen::Context;
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{default_libcall_names, Linkage, Module};
use std::collections::HashMap;

use super::expr::{Fn1, Fn2};
use super::program::Scalar;

type Entry = extern "C" fn(f64, *const f64, *const f64, *mut f64, *mut f64);

/// Instructions per compiled function. The register allocator's time grows faster than the
/// function's size: a 12,000-state chain compiled as one function spent seconds there.
/// Values a later chunk reads pass through the caller's scratch slots.
const CHUNK: usize = 2048;

/// Compiled code and the memory that holds it.
pub struct Compiled {
    /// One function per chunk of the scalar code, run in order.
    entries: Vec<Entry>,
    /// Kept only to free the code's memory on drop.
    module: Option<JITModule>,
    /// The code reads `x[..states]` and `u[..inputs]`, writes `out[..outputs]` and uses
    /// `scratch[..slots]`.
    states: usize,
    inputs: usize,
    outputs: usize,
    slots: usize,
}

// SAFETY: after `finalize_definitions` the module's code and data are immutable; the module
// is touched again only by `Drop`, which has exclusive access. The entry points read and
// write only through the pointers they are passed.
unsafe impl Send for Compiled {}
unsafe impl Sync for Compiled {}

impl Drop for Compiled {
    fn drop(&mut self) {
        if let Some(m) = self.module.take() {
            // SAFETY: `entries` are the only pointers into the module's code, and they go
            // with `self`: nothing can call them afterwards.
            unsafe { m.free_memory() };
        }
    }
}

impl std::fmt::Debug for Compiled {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Compiled {{ states: {}, inputs: {}, outputs: {} }}", self.states, self.inputs, self.outputs)
    }
}

impl Compiled {
    /// The scratch length [`Compiled::run`] needs (0 for code in one chunk).
    pub fn scratch_len(&self) -> usize {
        self.slots
    }

    /// Runs the code; panics (rather than reading out of bounds) when a slice is shorter
    /// than the code assumes.
    #[inline]
    pub fn run(&self, t: f64, x: &[f64], u: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        assert!(x.len() >= self.states && u.len() >= self.inputs && out.len() >= self.outputs);
        assert!(scratch.len() >= self.slots);
        for entry in &self.entries {
            entry(t, x.as_ptr(), u.as_ptr(), out.as_mut_ptr(), scratch.as_mut_ptr());
        }
    }
}

macro_rules! extern_fns {
    ($($name:ident = $f:expr;)*) => {
        $(extern "C" fn $name(a: f64) -> f64 { $f.apply(a) })*
    };
}

extern_fns! {
    fhsim_sin = Fn1::Sin; fhsim_cos = Fn1::Cos; fhsim_tan = Fn1::Tan; fhsim_asin = Fn1::Asin;
    fhsim_acos = Fn1::Acos; fhsim_atan = Fn1::Atan; fhsim_sinh = Fn1::Sinh; fhsim_cosh = Fn1::Cosh;
    fhsim_tanh = Fn1::Tanh; fhsim_exp = Fn1::Exp; fhsim_ln = Fn1::Ln; fhsim_log10 = Fn1::Log10;
    fhsim_sign = Fn1::Sign; fhsim_step = Fn1::Step;
}

extern "C" fn fhsim_pow(a: f64, b: f64) -> f64 {
    Fn2::Pow.apply(a, b)
}
extern "C" fn fhsim_atan2(a: f64, b: f64) -> f64 {
    Fn2::Atan2.apply(a, b)
}
extern "C" fn fhsim_min(a: f64, b: f64) -> f64 {
    Fn2::Min.apply(a, b)
}
extern "C" fn fhsim_max(a: f64, b: f64) -> f64 {
    Fn2::Max.apply(a, b)
}

/// The host function of a call, its name and its argument types after the first f64.
fn callee(op: Scalar) -> Option<(&'static str, *const u8, &'static [types::Type])> {
    const F: &[types::Type] = &[types::F64];
    const NONE: &[types::Type] = &[];
    let f1 = |f: Fn1| -> (&'static str, *const u8, &'static [types::Type]) {
        let (name, p): (&str, extern "C" fn(f64) -> f64) = match f {
            Fn1::Sin => ("fhsim_sin", fhsim_sin),
            Fn1::Cos => ("fhsim_cos", fhsim_cos),
            Fn1::Tan => ("fhsim_tan", fhsim_tan),
            Fn1::Asin => ("fhsim_asin", fhsim_asin),
            Fn1::Acos => ("fhsim_acos", fhsim_acos),
            Fn1::Atan => ("fhsim_atan", fhsim_atan),
            Fn1::Sinh => ("fhsim_sinh", fhsim_sinh),
            Fn1::Cosh => ("fhsim_cosh", fhsim_cosh),
            Fn1::Tanh => ("fhsim_tanh", fhsim_tanh),
            Fn1::Exp => ("fhsim_exp", fhsim_exp),
            Fn1::Ln => ("fhsim_ln", fhsim_ln),
            Fn1::Log10 => ("fhsim_log10", fhsim_log10),
            Fn1::Sign => ("fhsim_sign", fhsim_sign),
            Fn1::Step => ("fhsim_step", fhsim_step),
            Fn1::Neg | Fn1::Abs | Fn1::Sqrt | Fn1::Powi(_) => unreachable!("inline or powi"),
        };
        (name, p as *const u8, NONE)
    };
    match op {
        Scalar::Unary(Fn1::Neg | Fn1::Abs | Fn1::Sqrt | Fn1::Powi(_), _) => None,
        Scalar::Unary(f, _) => Some(f1(f)),
        Scalar::Binary(f, _, _) => {
            let (name, p): (&str, extern "C" fn(f64, f64) -> f64) = match f {
                Fn2::Pow => ("fhsim_pow", fhsim_pow),
                Fn2::Atan2 => ("fhsim_atan2", fhsim_atan2),
                Fn2::Min => ("fhsim_min", fhsim_min),
                Fn2::Max => ("fhsim_max", fhsim_max),
                Fn2::Add | Fn2::Sub | Fn2::Mul | Fn2::Div => unreachable!("scalar code has its own arithmetic"),
            };
            Some((name, p as *const u8, F))
        }
        _ => None,
    }
}

/// Compiles `code` with `results` (`out[k] = slot s`); `None` when the host has no
/// Cranelift backend or the code does not fit its addressing (offsets over 2 GiB).
pub fn compile(code: &[Scalar], results: &[(u32, u32)]) -> Option<Compiled> {
    let mut states = 0usize;
    let mut inputs = 0usize;
    for op in code {
        match *op {
            Scalar::State(i) => states = states.max(i as usize + 1),
            Scalar::Input(i) => inputs = inputs.max(i as usize + 1),
            _ => {}
        }
    }
    let outputs = results.iter().map(|&(k, _)| k as usize + 1).max().unwrap_or(0);
    offset(u32::try_from(states.max(inputs).max(outputs).max(code.len())).ok()?)?;

    let mut flags = settings::builder();
    flags.set("opt_level", "speed").ok()?;
    // The code is built from a checked program; verifying Cranelift's IR again per model
    // only costs setup time.
    flags.set("enable_verifier", "false").ok()?;
    let isa = cranelift_native::builder().ok()?.finish(settings::Flags::new(flags)).ok()?;
    let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
    let mut used: Vec<(&'static str, *const u8, &'static [types::Type])> = Vec::new();
    for &op in code {
        if let Some(c) = callee(op) {
            if !used.iter().any(|u| u.0 == c.0) {
                builder.symbol(c.0, c.1);
                used.push(c);
            }
        }
    }
    let mut module = JITModule::new(builder);
    let ptr = module.target_config().pointer_type();
    let call_conv = module.isa().default_call_conv();
    let mut sig = Signature::new(call_conv);
    sig.params.push(AbiParam::new(types::F64));
    sig.params.extend([AbiParam::new(ptr); 4]);
    let mut imports = HashMap::new();
    for &(name, _, extra) in &used {
        let mut s = Signature::new(call_conv);
        s.params.push(AbiParam::new(types::F64));
        s.params.extend(extra.iter().map(|&t| AbiParam::new(t)));
        s.returns.push(AbiParam::new(types::F64));
        imports.insert(name, module.declare_function(name, Linkage::Import, &s).ok()?);
    }
    // The last chunk that reads each slot: a slot read past its own chunk is stored.
    let mut last_use = vec![0usize; code.len()];
    for (k, op) in code.iter().enumerate() {
        for a in operands(*op) {
            last_use[a as usize] = last_use[a as usize].max(k / CHUNK);
        }
    }
    let mut by_slot: HashMap<u32, Vec<u32>> = HashMap::new();
    for &(k, s) in results {
        by_slot.entry(s).or_default().push(k);
    }
    let chunks = code.len().div_ceil(CHUNK).max(1);
    let mut ids = Vec::with_capacity(chunks);
    for c in 0..chunks {
        let id = module.declare_function(&format!("fhsim_equations_{c}"), Linkage::Local, &sig).ok()?;
        let range = c * CHUNK..((c + 1) * CHUNK).min(code.len());
        let mut ctx = Context::new();
        ctx.func =
            cranelift_codegen::ir::Function::with_name_signature(UserFuncName::user(0, id.as_u32()), sig.clone());
        let mut fctx = FunctionBuilderContext::new();
        let mut b = FunctionBuilder::new(&mut ctx.func, &mut fctx);
        let mut refs: HashMap<&str, FuncRef> = HashMap::new();
        for (&name, &fid) in &imports {
            refs.insert(name, module.declare_func_in_func(fid, b.func));
        }
        let chunk = Chunk { code, range, last_use: &last_use, by_slot: &by_slot, refs: &refs, index: c };
        chunk.emit(&mut b)?;
        b.finalize(module.target_config());
        module.define_function(id, &mut ctx).ok()?;
        module.clear_context(&mut ctx);
        ids.push(id);
    }
    module.finalize_definitions().ok()?;
    let entries = ids
        .iter()
        .map(|&id| {
            let code_ptr = module.get_finalized_function(id);
            // SAFETY: the function was declared with this signature (f64 and four pointers,
            // the host's C calling convention) and stays valid as long as `module`, which
            // `Compiled` owns and frees only on drop.
            unsafe { std::mem::transmute::<*const u8, Entry>(code_ptr) }
        })
        .collect();
    let slots = if chunks > 1 { code.len() } else { 0 };
    Some(Compiled { entries, module: Some(module), states, inputs, outputs, slots })
}

/// The slots an instruction reads.
fn operands(op: Scalar) -> impl Iterator<Item = u32> {
    let (a, b) = match op {
        Scalar::State(_) | Scalar::Input(_) | Scalar::Time | Scalar::Const(_) => (None, None),
        Scalar::Neg(a) | Scalar::Unary(_, a) => (Some(a), None),
        Scalar::Add(a, c) | Scalar::Sub(a, c) | Scalar::Mul(a, c) | Scalar::Div(a, c) | Scalar::Binary(_, a, c) => {
            (Some(a), Some(c))
        }
    };
    a.into_iter().chain(b)
}

/// One chunk of the scalar code, to be emitted as one function.
struct Chunk<'a> {
    code: &'a [Scalar],
    range: std::ops::Range<usize>,
    last_use: &'a [usize],
    /// The `out` indices each slot is the result of.
    by_slot: &'a HashMap<u32, Vec<u32>>,
    refs: &'a HashMap<&'a str, FuncRef>,
    index: usize,
}

impl Chunk<'_> {
    fn emit(&self, b: &mut FunctionBuilder<'_>) -> Option<()> {
        let block = b.create_block();
        b.append_block_params_for_function_params(block);
        b.switch_to_block(block);
        b.seal_block(block);
        let p = b.block_params(block).to_vec();
        let (t, x, u, out, slots) = (p[0], p[1], p[2], p[3], p[4]);
        let mem = MemFlagsData::trusted();
        let mut v: HashMap<u32, Value> = HashMap::with_capacity(self.range.len());
        let start = self.range.start as u32;
        for k in self.range.clone() {
            let op = self.code[k];
            // A slot of an earlier chunk is read back from scratch, once per chunk.
            for a in operands(op) {
                if a < start && !v.contains_key(&a) {
                    let loaded = b.ins().load(types::F64, mem, slots, offset(a)?);
                    v.insert(a, loaded);
                }
            }
            let s = |k: u32| v[&k];
            let value = match op {
                Scalar::State(i) => b.ins().load(types::F64, mem, x, offset(i)?),
                Scalar::Input(i) => b.ins().load(types::F64, mem, u, offset(i)?),
                Scalar::Time => t,
                Scalar::Const(c) => b.ins().f64const(c),
                Scalar::Add(a, c) => b.ins().fadd(s(a), s(c)),
                Scalar::Sub(a, c) => b.ins().fsub(s(a), s(c)),
                Scalar::Mul(a, c) => b.ins().fmul(s(a), s(c)),
                Scalar::Div(a, c) => b.ins().fdiv(s(a), s(c)),
                Scalar::Neg(a) | Scalar::Unary(Fn1::Neg, a) => b.ins().fneg(s(a)),
                Scalar::Unary(Fn1::Abs, a) => b.ins().fabs(s(a)),
                Scalar::Unary(Fn1::Sqrt, a) => b.ins().sqrt(s(a)),
                // `math::powi`'s square-and-multiply, unrolled: the same products in the
                // same order (its first product 1·base is exact, so it starts at base).
                Scalar::Unary(Fn1::Powi(n), a) => {
                    let (mut base, mut e, mut r) = (s(a), n.unsigned_abs(), None::<Value>);
                    loop {
                        if e & 1 == 1 {
                            r = Some(match r {
                                None => base,
                                Some(r) => b.ins().fmul(r, base),
                            });
                        }
                        e >>= 1;
                        if e == 0 {
                            break;
                        }
                        base = b.ins().fmul(base, base);
                    }
                    let r = r.unwrap_or_else(|| b.ins().f64const(1.0));
                    if n < 0 {
                        let one = b.ins().f64const(1.0);
                        b.ins().fdiv(one, r)
                    } else {
                        r
                    }
                }
                Scalar::Unary(_, a) => {
                    let call = b.ins().call(self.refs[callee(op)?.0], &[s(a)]);
                    b.inst_results(call)[0]
                }
                Scalar::Binary(_, a, c) => {
                    let call = b.ins().call(self.refs[callee(op)?.0], &[s(a), s(c)]);
                    b.inst_results(call)[0]
                }
            };
            let slot = k as u32;
            v.insert(slot, value);
            if self.last_use[k] > self.index {
                b.ins().store(mem, value, slots, offset(slot)?);
            }
            for &o in self.by_slot.get(&slot).into_iter().flatten() {
                b.ins().store(mem, value, out, offset(o)?);
            }
        }
        b.ins().return_(&[]);
        Some(())
    }
}

/// The byte offset of element `i` of an f64 array, when it fits Cranelift's 32-bit offsets.
fn offset(i: u32) -> Option<i32> {
    i32::try_from(u64::from(i) * 8).ok()
}
