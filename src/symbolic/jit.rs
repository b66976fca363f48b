//! Native code for a [`Tape`]: the same instructions translated to machine code with
//! Cranelift, so an evaluation has no dispatch, no register file in memory and no bounds
//! checks (the interpreter's costs), while computing exactly what the interpreter
//! computes: every operation is the same IEEE operation in the same order (linear forms
//! keep the interpreter's four partial sums), and what is not a single machine
//! instruction (table lookups, sin, exp, powf, min, ...) calls the same Rust functions.
//! The tests compare both evaluators for equality on every shipped model.
//!
//! The generated function has the C signature
//! `fn(t, y, modes, hints, out, tables)`; [`NativeTape::eval`] checks every slice length
//! against what the tape addresses before calling it, which is what makes the call safe.

use std::fmt;
use std::sync::Arc;

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{types, AbiParam, InstBuilder, MemFlagsData, Signature, Type, Value};
use cranelift_codegen::isa::TargetFrontendConfig;
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{default_libcall_names, Linkage, Module};

use super::graph::{eval_binary, eval_unary, Binary, Unary};
use super::tape::{Instr, Tape};
use super::MODE_DIRECT;
use crate::model::Table;

/// The generated function: `t`, the state, the contact modes, the table-segment hints,
/// the outputs, the tables.
type NativeFn = unsafe extern "C" fn(f64, *const f64, *const u8, *mut f64, *mut f64, *const Table);

/// Why a tape could not be turned into native code (the caller then keeps the
/// interpreter).
#[derive(Clone, Debug, thiserror::Error)]
pub enum JitError {
    /// Cranelift does not support this machine.
    #[error("native code generation is not supported on this machine: {0}")]
    UnsupportedHost(String),
    /// Cranelift rejected the function.
    #[error("native code generation failed: {0}")]
    Codegen(String),
}

/// The executable memory of one compiled tape, freed on drop.
struct Code {
    module: Option<JITModule>,
    func: NativeFn,
}

// SAFETY: after `finalize_definitions` the module is never used again except to free its
// memory on drop; the code it holds is immutable and reads only its arguments, so it can
// be called from any thread, concurrently.
unsafe impl Send for Code {}
// SAFETY: as above; `&Code` only gives access to the immutable function pointer.
unsafe impl Sync for Code {}

impl Drop for Code {
    fn drop(&mut self) {
        if let Some(module) = self.module.take() {
            // SAFETY: the only pointer into this memory is `self.func`, which dies with
            // `self`; `NativeTape` holds `Code` in an `Arc`, so no call is in flight.
            unsafe { module.free_memory() };
        }
    }
}

/// A tape compiled to native code. Cheap to clone (the code is shared).
#[derive(Clone)]
pub struct NativeTape {
    code: Arc<Code>,
    /// Smallest state length the code may read (largest variable index + 1).
    min_state: usize,
    /// Smallest mode slice the code may read.
    min_modes: usize,
    /// Smallest table slice the code may read.
    min_tables: usize,
    n_hints: usize,
    n_outputs: usize,
}

impl fmt::Debug for NativeTape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("NativeTape")
            .field("outputs", &self.n_outputs)
            .field("hints", &self.n_hints)
            .finish_non_exhaustive()
    }
}

extern "C" fn table_value(tables: *const Table, index: u64, pos: f64, hint: *mut f64) -> f64 {
    // SAFETY: `NativeTape::eval` checked that `index` is within the table slice and that
    // `hint` points into the hint slice.
    let (table, slot) = unsafe { (&*tables.add(index as usize), &mut *hint) };
    table.eval_in_slot(pos, slot).0
}

extern "C" fn table_slope(tables: *const Table, index: u64, pos: f64, hint: *mut f64) -> f64 {
    // SAFETY: as in `table_value`.
    let (table, slot) = unsafe { (&*tables.add(index as usize), &mut *hint) };
    table.eval_in_slot(pos, slot).1
}

extern "C" fn powi(a: f64, n: i32) -> f64 {
    a.powi(n)
}

macro_rules! unary_fns {
    ($($name:ident => $op:expr),*) => {
        $(extern "C" fn $name(a: f64) -> f64 { eval_unary($op, a) })*
    };
}
unary_fns!(sin => Unary::Sin, cos => Unary::Cos, tan => Unary::Tan, exp => Unary::Exp,
    ln => Unary::Log);

macro_rules! binary_fns {
    ($($name:ident => $op:expr),*) => {
        $(extern "C" fn $name(a: f64, b: f64) -> f64 { eval_binary($op, a, b) })*
    };
}
binary_fns!(powf => Binary::Pow, atan2 => Binary::Atan2, min => Binary::Min,
    max => Binary::Max);

/// Signatures of the Rust functions the code calls.
struct Callees {
    f_f: Signature,
    ff_f: Signature,
    fi_f: Signature,
    table: Signature,
}

impl NativeTape {
    /// Translates `tape` into native code for this machine.
    pub fn compile(tape: &Tape) -> Result<Self, JitError> {
        let mut flags = settings::builder();
        let set = |f: &mut settings::Builder, k: &str, v: &str| {
            f.set(k, v).map_err(|e| JitError::Codegen(e.to_string()))
        };
        set(&mut flags, "opt_level", "speed")?;
        set(&mut flags, "use_colocated_libcalls", "false")?;
        set(&mut flags, "is_pic", "false")?;
        let isa = cranelift_native::builder()
            .map_err(|e| JitError::UnsupportedHost(e.to_string()))?
            .finish(settings::Flags::new(flags))
            .map_err(|e| JitError::UnsupportedHost(e.to_string()))?;
        let mut module = JITModule::new(JITBuilder::with_isa(isa, default_libcall_names()));
        let ptr = module.target_config().pointer_type();

        let mut sig = module.make_signature();
        sig.params.push(AbiParam::new(types::F64));
        for _ in 0..5 {
            sig.params.push(AbiParam::new(ptr));
        }
        let sig_of = |params: &[Type]| {
            let mut s = module.make_signature();
            s.params.extend(params.iter().map(|&t| AbiParam::new(t)));
            s.returns.push(AbiParam::new(types::F64));
            s
        };
        let callees = Callees {
            f_f: sig_of(&[types::F64]),
            ff_f: sig_of(&[types::F64, types::F64]),
            fi_f: sig_of(&[types::F64, types::I32]),
            table: sig_of(&[ptr, types::I64, types::F64, ptr]),
        };
        let id = module
            .declare_function("tape", Linkage::Local, &sig)
            .map_err(|e| JitError::Codegen(e.to_string()))?;
        let mut ctx = module.make_context();
        ctx.func.signature = sig;
        let mut fctx = FunctionBuilderContext::new();
        let limits = translate(
            tape,
            &callees,
            module.target_config(),
            FunctionBuilder::new(&mut ctx.func, &mut fctx),
        );
        module
            .define_function(id, &mut ctx)
            .map_err(|e| JitError::Codegen(format!("{e:?}")))?;
        module.clear_context(&mut ctx);
        module
            .finalize_definitions()
            .map_err(|e| JitError::Codegen(e.to_string()))?;
        let raw = module.get_finalized_function(id);
        // SAFETY: `raw` is the entry of the function just defined with signature `sig`,
        // which is `NativeFn` under the host's default (C) calling convention.
        let func = unsafe { std::mem::transmute::<*const u8, NativeFn>(raw) };
        Ok(Self {
            code: Arc::new(Code {
                module: Some(module),
                func,
            }),
            min_state: limits.state,
            min_modes: limits.modes,
            min_tables: limits.tables,
            n_hints: tape.n_hints,
            n_outputs: tape.outputs.len(),
        })
    }

    /// Table-segment hint slots this tape needs (see [`NativeTape::eval`]).
    pub fn num_hints(&self) -> usize {
        self.n_hints
    }

    /// Evaluates every expression, exactly as [`Tape::eval`] does, into `out`; `hints`
    /// (at least [`NativeTape::num_hints`] long, any initial values) keeps each table
    /// lookup's last segment between calls.
    ///
    /// # Panics
    /// If a slice is shorter than the tape addresses (as the interpreter would).
    pub fn eval(
        &self,
        t: f64,
        y: &[f64],
        modes: &[u8],
        tables: &[Table],
        hints: &mut [f64],
        out: &mut [f64],
    ) {
        assert!(
            y.len() >= self.min_state
                && modes.len() >= self.min_modes
                && tables.len() >= self.min_tables
                && hints.len() >= self.n_hints
                && out.len() >= self.n_outputs,
            "native tape called with too short a slice"
        );
        // SAFETY: the code reads y[..min_state], modes[..min_modes], tables[..min_tables],
        // reads and writes hints[..n_hints], writes out[..n_outputs], all checked above,
        // and calls only the functions of this module.
        unsafe {
            (self.code.func)(
                t,
                y.as_ptr(),
                modes.as_ptr(),
                hints.as_mut_ptr(),
                out.as_mut_ptr(),
                tables.as_ptr(),
            )
        }
    }
}

/// What the generated code addresses: lengths the caller's slices must have.
struct Limits {
    state: usize,
    modes: usize,
    tables: usize,
}

/// Emits the function body: loads the variables, one SSA value per register, the
/// instructions in tape order, stores the outputs.
fn translate(
    tape: &Tape,
    callees: &Callees,
    config: TargetFrontendConfig,
    mut b: FunctionBuilder<'_>,
) -> Limits {
    let ptr = config.pointer_type();
    let block = b.create_block();
    b.append_block_params_for_function_params(block);
    b.switch_to_block(block);
    b.seal_block(block);
    let p = b.block_params(block).to_vec();
    let (t, y, modes, hints, out, tables) = (p[0], p[1], p[2], p[3], p[4], p[5]);
    let mem = MemFlagsData::trusted();
    let f_f = b.import_signature(callees.f_f.clone());
    let ff_f = b.import_signature(callees.ff_f.clone());
    let fi_f = b.import_signature(callees.fi_f.clone());
    let table_sig = b.import_signature(callees.table.clone());
    let mut limits = Limits {
        state: 0,
        modes: 0,
        tables: 0,
    };

    // Constants and state variables are materialised just before their first use and
    // every output is stored as soon as it is computed, so that no value is live for
    // longer than it needs to be: in a large model, values held across the whole
    // function (and so across every call, which clobbers every float register) made
    // register allocation grow faster than the tape.
    let mut regs: Vec<Option<Value>> = vec![None; tape.n_regs];
    let (mut source, outputs_of) = sources_and_outputs(tape);
    limits.state = tape
        .vars
        .iter()
        .map(|&(_, i)| i as usize + 1)
        .max()
        .unwrap_or(0);
    let is_input: Vec<bool> = source.iter().map(Option::is_some).collect();
    let mut materialise = |b: &mut FunctionBuilder<'_>, regs: &mut [Option<Value>], r: u32| {
        if regs[r as usize].is_none() {
            regs[r as usize] = Some(match source[r as usize].take() {
                Some(Source::Const(c)) => b.ins().f64const(c),
                Some(Source::Var(i)) => b.ins().load(types::F64, mem, y, 8 * i as i32),
                None => unreachable!("registers are defined before use"),
            });
        }
    };
    let reg = |regs: &[Option<Value>], r: u32| {
        regs[r as usize].expect("registers are defined before use")
    };
    for ins in &tape.instrs {
        ins.operands(&tape.terms, |r| materialise(&mut b, &mut regs, r));
        let (dst, v) = match *ins {
            Instr::Time { dst } => (dst, t),
            Instr::Unary { op, dst, a } => (dst, unary(&mut b, op, reg(&regs, a), ptr, f_f)),
            Instr::Add { dst, a, b: c } => (dst, b.ins().fadd(reg(&regs, a), reg(&regs, c))),
            Instr::Sub { dst, a, b: c } => (dst, b.ins().fsub(reg(&regs, a), reg(&regs, c))),
            Instr::Mul { dst, a, b: c } => (dst, b.ins().fmul(reg(&regs, a), reg(&regs, c))),
            Instr::Div { dst, a, b: c } => (dst, b.ins().fdiv(reg(&regs, a), reg(&regs, c))),
            Instr::Binary { op, dst, a, b: c } => {
                let f: extern "C" fn(f64, f64) -> f64 = match op {
                    Binary::Pow => powf,
                    Binary::Atan2 => atan2,
                    Binary::Min => min,
                    Binary::Max => max,
                    Binary::Add | Binary::Sub | Binary::Mul | Binary::Div => {
                        unreachable!("arithmetic has its own instructions")
                    }
                };
                let callee = b.ins().iconst(ptr, f as usize as i64);
                let args = [reg(&regs, a), reg(&regs, c)];
                let call = b.ins().call_indirect(ff_f, callee, &args);
                (dst, b.inst_results(call)[0])
            }
            Instr::Powi { dst, a, n } => {
                let a = reg(&regs, a);
                if n == 2 {
                    // powi(a, 2) is exactly a * a.
                    (dst, b.ins().fmul(a, a))
                } else {
                    let callee = b.ins().iconst(ptr, powi as *const () as usize as i64);
                    let n = b.ins().iconst(types::I32, i64::from(n));
                    let call = b.ins().call_indirect(fi_f, callee, &[a, n]);
                    (dst, b.inst_results(call)[0])
                }
            }
            Instr::Lin {
                dst,
                c0,
                start,
                len,
            } => {
                let terms = &tape.terms[start as usize..(start + len) as usize];
                (dst, linear_form(&mut b, &regs, c0, terms))
            }
            Instr::Table {
                dst,
                table,
                a,
                hint,
            }
            | Instr::TableSlope {
                dst,
                table,
                a,
                hint,
            } => {
                limits.tables = limits.tables.max(table as usize + 1);
                let f: extern "C" fn(*const Table, u64, f64, *mut f64) -> f64 =
                    if matches!(ins, Instr::Table { .. }) {
                        table_value
                    } else {
                        table_slope
                    };
                let slot = 8 * (hint as usize - tape.n_regs) as i64;
                let hint_ptr = b.ins().iadd_imm_s(hints, slot);
                let index = b.ins().iconst(types::I64, i64::from(table));
                let callee = b.ins().iconst(ptr, f as usize as i64);
                let args = [tables, index, reg(&regs, a), hint_ptr];
                let call = b.ins().call_indirect(table_sig, callee, &args);
                (dst, b.inst_results(call)[0])
            }
            Instr::Switch {
                dst,
                mode,
                guard,
                on,
                off,
            } => {
                limits.modes = limits.modes.max(mode as usize + 1);
                let (g, on, off) = (reg(&regs, guard), reg(&regs, on), reg(&regs, off));
                (dst, switch(&mut b, modes, mode, g, on, off))
            }
        };
        regs[dst as usize] = Some(v);
        for &k in &outputs_of[dst as usize] {
            b.ins().store(mem, v, out, 8 * k as i32);
        }
    }
    // Outputs that are constants or state variables (no instruction computes them).
    for (k, &r) in tape.outputs.iter().enumerate() {
        if is_input[r as usize] {
            materialise(&mut b, &mut regs, r);
            b.ins().store(mem, reg(&regs, r), out, 8 * k as i32);
        }
    }
    b.ins().return_(&[]);
    b.finalize(config);
    limits
}

/// Where each register that no instruction computes gets its value, and the outputs
/// each register is stored to.
fn sources_and_outputs(tape: &Tape) -> (Vec<Option<Source>>, Vec<Vec<usize>>) {
    let mut source: Vec<Option<Source>> = vec![None; tape.n_regs];
    for &(r, c) in &tape.constants {
        source[r as usize] = Some(Source::Const(c));
    }
    for &(r, i) in &tape.vars {
        source[r as usize] = Some(Source::Var(i));
    }
    let mut outputs_of: Vec<Vec<usize>> = vec![Vec::new(); tape.n_regs];
    for (k, &r) in tape.outputs.iter().enumerate() {
        outputs_of[r as usize].push(k);
    }
    (source, outputs_of)
}

/// Where a register that no instruction computes gets its value.
#[derive(Clone, Copy)]
enum Source {
    Const(f64),
    Var(u32),
}

/// A unary operation: inline where Cranelift has the instruction, else a call to the
/// same Rust function the interpreter uses (bit-identical results).
fn unary(
    b: &mut FunctionBuilder<'_>,
    op: Unary,
    a: Value,
    ptr: Type,
    f_f: cranelift_codegen::ir::SigRef,
) -> Value {
    match op {
        Unary::Neg => b.ins().fneg(a),
        Unary::Sqrt => b.ins().sqrt(a),
        Unary::Abs => b.ins().fabs(a),
        Unary::Sign => {
            let zero = b.ins().f64const(0.0);
            let one = b.ins().f64const(1.0);
            let minus = b.ins().f64const(-1.0);
            let pos = b.ins().fcmp(FloatCC::GreaterThan, a, zero);
            let neg = b.ins().fcmp(FloatCC::LessThan, a, zero);
            let low = b.ins().select(neg, minus, zero);
            b.ins().select(pos, one, low)
        }
        Unary::Sin | Unary::Cos | Unary::Tan | Unary::Exp | Unary::Log => {
            let f: extern "C" fn(f64) -> f64 = match op {
                Unary::Sin => sin,
                Unary::Cos => cos,
                Unary::Tan => tan,
                Unary::Exp => exp,
                _ => ln,
            };
            let callee = b.ins().iconst(ptr, f as usize as i64);
            let call = b.ins().call_indirect(f_f, callee, &[a]);
            b.inst_results(call)[0]
        }
    }
}

/// A contact switch: `on` when the mode is latched on (1), or when it is released
/// (MODE_DIRECT) and the guard is positive; else `off`.
fn switch(
    b: &mut FunctionBuilder<'_>,
    modes: Value,
    mode: u32,
    guard: Value,
    on: Value,
    off: Value,
) -> Value {
    let mem = MemFlagsData::trusted();
    let m = b.ins().uload8(types::I32, mem, modes, mode as i32);
    let direct = b.ins().icmp_imm_s(IntCC::Equal, m, i64::from(MODE_DIRECT));
    let latched = b.ins().icmp_imm_s(IntCC::Equal, m, 1);
    let zero = b.ins().f64const(0.0);
    let open = b.ins().fcmp(FloatCC::GreaterThan, guard, zero);
    let take_on = b.ins().select(direct, open, latched);
    b.ins().select(take_on, on, off)
}

/// c0 + sum c_k r_k with the interpreter's association: four partial sums
/// (term k into sum k mod 4, the first starting at c0), combined as (s0 + s1) + (s2 + s3).
/// Exact zeros are skipped and coefficients of +-1 need no multiplication, which changes
/// no result (x + 0 = x, 1 x = x, a + (-1) x = a - x).
fn linear_form(
    b: &mut FunctionBuilder<'_>,
    regs: &[Option<Value>],
    c0: f64,
    terms: &[(f64, u32)],
) -> Value {
    let mut acc: [Option<Value>; 4] = [None; 4];
    if c0 != 0.0 {
        acc[0] = Some(b.ins().f64const(c0));
    }
    for (k, &(c, r)) in terms.iter().enumerate() {
        let x = regs[r as usize].expect("registers are defined before use");
        let slot = &mut acc[k % 4];
        *slot = Some(match (*slot, c) {
            (None, 1.0) => x,
            (None, -1.0) => b.ins().fneg(x),
            (Some(s), 1.0) => b.ins().fadd(s, x),
            (Some(s), -1.0) => b.ins().fsub(s, x),
            (s, c) => {
                let cv = b.ins().f64const(c);
                let p = b.ins().fmul(cv, x);
                match s {
                    Some(s) => b.ins().fadd(s, p),
                    None => p,
                }
            }
        });
    }
    let mut add = |x: Option<Value>, y: Option<Value>| match (x, y) {
        (Some(x), Some(y)) => Some(b.ins().fadd(x, y)),
        (x, None) => x,
        (None, y) => y,
    };
    let left = add(acc[0], acc[1]);
    let right = add(acc[2], acc[3]);
    match add(left, right) {
        Some(v) => v,
        None => b.ins().f64const(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::{Graph, NodeId};

    /// Every instruction kind, compiled both ways, gives identical results.
    #[test]
    fn native_code_equals_the_interpreter_for_every_instruction() {
        let mut g = Graph::new();
        let (x, y, z) = (g.var(0), g.var(1), g.var(2));
        let t = g.time();
        let mut roots = Vec::new();
        for op in [Unary::Neg, Unary::Sqrt, Unary::Sin, Unary::Cos, Unary::Tan] {
            roots.push(g.unary(op, x));
        }
        for op in [Unary::Exp, Unary::Log, Unary::Abs, Unary::Sign] {
            roots.push(g.unary(op, y));
        }
        for op in [Binary::Pow, Binary::Atan2, Binary::Min, Binary::Max] {
            roots.push(g.binary(op, x, y));
        }
        let (sum, diff, prod, quot) = (g.add(x, z), g.sub(y, t), g.mul(x, y), g.div(z, y));
        roots.extend([sum, diff, prod, quot]);
        for n in [2, 3, -1, -4] {
            roots.push(g.powi(z, n));
        }
        // A linear form longer than four terms, with +-1 and general coefficients.
        let terms: Vec<NodeId> = [(1.0, x), (-1.0, y), (0.25, z), (3.0, t), (-2.5, x)]
            .iter()
            .map(|&(c, v)| g.scale(c, v))
            .collect();
        let lin = g.sum(&terms);
        let c = g.constant(0.5);
        let lin = g.add(lin, c);
        roots.push(lin);
        let (k, dk) = (g.table(0, t), g.table_slope(0, t));
        let mesh = g.mul(k, x);
        roots.extend([mesh, dk]);
        roots.push(g.switch(0, x, sum, prod));
        let tape = Tape::compile(&g, &roots);
        let native = NativeTape::compile(&tape).expect("the host is supported");
        let table = Table::new(1.0, vec![0.0, 0.4, 0.4, 1.0], vec![2.0, 3.0, 1.0, 1.5]).unwrap();
        let tables = [table];
        let mut regs = tape.registers();
        let mut hints = vec![0.0; native.num_hints()];
        let (mut a, mut b) = (vec![0.0; roots.len()], vec![0.0; roots.len()]);
        for k in 0..300 {
            let s = k as f64;
            let state = [
                (0.37 * s).sin() * 3.0,
                0.1 + (0.11 * s).cos().abs() * 5.0,
                (0.7 * s).cos(),
            ];
            let time = 0.013 * s;
            let modes = [[0, 1, MODE_DIRECT][k % 3]];
            tape.eval(time, &state, &modes, &tables, &mut regs, &mut a);
            native.eval(time, &state, &modes, &tables, &mut hints, &mut b);
            for (i, (p, q)) in a.iter().zip(&b).enumerate() {
                assert!(
                    p == q || p.is_nan() && q.is_nan(),
                    "expression {i} at step {k}: {p} vs {q}"
                );
            }
        }
    }

    #[test]
    #[should_panic(expected = "too short")]
    fn a_short_state_is_refused_before_the_call() {
        let mut g = Graph::new();
        let x = g.var(3);
        let tape = Tape::compile(&g, &[x]);
        let native = NativeTape::compile(&tape).unwrap();
        native.eval(0.0, &[1.0, 2.0], &[], &[], &mut [], &mut [0.0]);
    }
}
