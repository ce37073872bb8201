//! Native code for a tape (Cranelift JIT).
//!
//! The interpreter in [`Tape::eval`] spends most of its time dispatching: every instruction
//! is an unpredictable indirect branch. Here the instructions become straight-line machine
//! code, in functions of at most [`CHUNK`] instructions, compiled in parallel (compile time
//! stays linear in the tape length). Within a function values live in registers or on the
//! stack; a value that crosses into a later function goes through its work slot. Every
//! operation is the same IEEE operation as in the interpreter (no fused multiply-add,
//! transcendentals call the same Rust functions), so native and interpreted results agree
//! bit for bit. When the code is made is decided in `translation.rs`.

use std::fmt;

use cranelift_codegen::ir::{
    AbiParam, FuncRef, InstBuilder, MemFlagsData, Signature, UserFuncName, Value, types,
};
use cranelift_codegen::isa::OwnedTargetIsa;
use cranelift_codegen::settings::{self, Configurable};
use cranelift_codegen::{Context, ir};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{Linkage, Module, default_libcall_names};
use rayon::prelude::*;

use super::{Code, Instr, Tape};

/// Instructions per generated function: long enough that few values cross functions,
/// short enough for the register allocator (2,048-65,536 run within 5 % of each other).
const CHUNK: usize = 4096;

/// `chunk(inputs, outputs, work)`.
type Entry = unsafe extern "C" fn(*const f64, *mut f64, *mut f64);

/// The machine code of one tape: its functions, called in order.
pub(super) struct NativeCode {
    chunks: Vec<NativeChunk>,
}

/// One generated function with the module that owns its memory.
struct NativeChunk {
    module: Option<JITModule>,
    entry: Entry,
}

// SAFETY: after `finalize_definitions` the module's code is immutable executable memory;
// the module itself is only touched again by `Drop`, which has exclusive access.
unsafe impl Send for NativeChunk {}
// SAFETY: as above: calling the finalized function from several threads at once only
// reads the code; each call gets its own inputs, outputs and work buffer.
unsafe impl Sync for NativeChunk {}

impl fmt::Debug for NativeCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "NativeCode({} functions)", self.chunks.len())
    }
}

impl Drop for NativeChunk {
    fn drop(&mut self) {
        if let Some(module) = self.module.take() {
            // SAFETY: the entry point dies with `self`; no call can be running, as a call
            // borrows the `Tape` that owns this code.
            unsafe { module.free_memory() };
        }
    }
}

impl NativeCode {
    /// Runs the tape's machine code.
    ///
    /// # Safety
    /// `inputs`, `outputs` and `work` must hold at least the tape's `n_inputs`,
    /// `n_outputs` and `work_len` values (the generated code indexes them unchecked).
    pub(super) unsafe fn run(&self, inputs: *const f64, outputs: *mut f64, work: *mut f64) {
        for chunk in &self.chunks {
            // SAFETY: the caller's guarantee; each chunk reads and writes only indices
            // that `Tape::validate` proved in range.
            unsafe { (chunk.entry)(inputs, outputs, work) };
        }
    }

    /// Compiles `tape` to machine code for this host, its functions in parallel (rayon).
    pub(super) fn compile(tape: &Tape, tier: Tier) -> Result<NativeCode, String> {
        let isa = host_isa(tier)?;
        let live_in = live_in_at_chunks(tape);
        let chunks = tape
            .instrs
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(k, instrs)| {
                let live_out = live_in.get(k + 1).map(Vec::as_slice);
                NativeChunk::compile(isa.clone(), tape, instrs, live_out)
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(NativeCode { chunks })
    }
}

/// How much the code generator works on a tape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Tier {
    /// Single-pass register allocation: translates about 5x faster, runs 1.7-2.6x slower
    /// than `Full` (still 4-7x faster than the interpreter).
    Quick,
    /// Backtracking register allocation with live-range splitting.
    Full,
}

/// The code generator for this machine, with the options the tapes are compiled with.
fn host_isa(tier: Tier) -> Result<OwnedTargetIsa, String> {
    let mut flags = settings::builder();
    for (name, value) in [
        // Cranelift's e-graph pass only lengthens live ranges in straight-line code that
        // is already free of common subexpressions: "none" compiles 1.5x faster and runs
        // 1.25x faster than "speed" on the flagship's tapes (BENCHMARKS.md).
        ("opt_level", "none"),
        (
            "regalloc_algorithm",
            match tier {
                Tier::Quick => "single_pass",
                Tier::Full => "backtracking",
            },
        ),
        (
            "enable_verifier",
            if cfg!(debug_assertions) {
                "true"
            } else {
                "false"
            },
        ),
        // A function's spill area can pass the stack's guard page (4,096 values take
        // 32 KiB): probe it, so that an overflow faults instead of writing past it.
        ("enable_probestack", "true"),
        ("probestack_strategy", "inline"),
        ("use_colocated_libcalls", "false"),
        ("is_pic", "false"),
    ] {
        flags.set(name, value).map_err(|e| e.to_string())?;
    }
    cranelift_native::builder()
        .map_err(|e| format!("host not supported by the code generator: {e}"))?
        .finish(settings::Flags::new(flags))
        .map_err(|e| e.to_string())
}

impl NativeChunk {
    /// Compiles `instrs`, a chunk of `tape`, into a module of its own.
    fn compile(
        isa: OwnedTargetIsa,
        tape: &Tape,
        instrs: &[Instr],
        live_out: Option<&[bool]>,
    ) -> Result<NativeChunk, String> {
        let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
        for (name, _, address) in libm() {
            builder.symbol(name, address);
        }
        let mut module = JITModule::new(builder);
        let mut ctx = module.make_context();
        let mut sig = module.make_signature();
        let ptr = module.target_config().pointer_type();
        sig.params.extend([AbiParam::new(ptr); 3]);
        let id = module
            .declare_function("chunk", Linkage::Local, &sig)
            .map_err(|e| e.to_string())?;
        ctx.func.signature = sig;
        ctx.func.name = UserFuncName::user(0, id.as_u32());
        let mut builder_ctx = FunctionBuilderContext::new();
        translate(
            &mut module,
            &mut ctx,
            &mut builder_ctx,
            tape,
            instrs,
            live_out,
        )?;
        module
            .define_function(id, &mut ctx)
            .map_err(|e| format!("{e:?}"))?;
        module.finalize_definitions().map_err(|e| e.to_string())?;
        let address = module.get_finalized_function(id);
        // SAFETY: `id` was defined with the `Entry` signature (three pointers, the host's
        // default C calling convention, no results).
        let entry = unsafe { std::mem::transmute::<*const u8, Entry>(address) };
        Ok(NativeChunk {
            module: Some(module),
            entry,
        })
    }
}

/// For each chunk `k`, which work slots hold a value at its start that is read before
/// being overwritten (its live-in set; chunk `k - 1` must store exactly these).
fn live_in_at_chunks(tape: &Tape) -> Vec<Vec<bool>> {
    let mut live = vec![false; tape.work_len];
    let chunks = tape.instrs.len().div_ceil(CHUNK);
    let mut at = vec![Vec::new(); chunks];
    for (i, ins) in tape.instrs.iter().enumerate().rev() {
        if ins.code() != Code::Store {
            live[ins.out() as usize] = false;
        }
        for r in ins.work_reads().into_iter().flatten() {
            live[r as usize] = true;
        }
        if i % CHUNK == 0 {
            at[i / CHUNK] = live.clone();
        }
    }
    at
}

/// Emits one chunk's function into `ctx`. Slots read before being written in the chunk
/// are loaded from `work`; slots in `live_out` (none after the last chunk) are stored back.
fn translate(
    module: &mut JITModule,
    ctx: &mut Context,
    builder_ctx: &mut FunctionBuilderContext,
    tape: &Tape,
    instrs: &[Instr],
    live_out: Option<&[bool]>,
) -> Result<(), String> {
    let mut b = FunctionBuilder::new(&mut ctx.func, builder_ctx);
    let block = b.create_block();
    b.append_block_params_for_function_params(block);
    b.switch_to_block(block);
    b.seal_block(block);
    let [inputs, outputs, work] = [0, 1, 2].map(|k| b.block_params(block)[k]);
    let mem = MemFlagsData::trusted();
    let offset = |k: u32| i32::try_from(8 * u64::from(k)).expect("tape index fits i32 bytes");
    // The current value of each work slot in this function, and the slots written here.
    let mut value: Vec<Option<Value>> = vec![None; tape.work_len];
    let mut written: Vec<u32> = Vec::new();
    let mut is_written = vec![false; tape.work_len];
    let libm = libm();
    let mut callees: [Option<FuncRef>; LIBM_COUNT] = [None; LIBM_COUNT];
    for &ins in instrs {
        let mut slot = |b: &mut FunctionBuilder, k: u32| -> Value {
            *value[k as usize].get_or_insert_with(|| b.ins().load(types::F64, mem, work, offset(k)))
        };
        let mut call = |b: &mut FunctionBuilder, f: Libm, args: &[Value]| -> Value {
            let callee = *callees[f as usize].get_or_insert_with(|| {
                let (name, sig, _) = libm[f as usize];
                let signature = sig.signature(module);
                let id = module
                    .declare_function(name, Linkage::Import, &signature)
                    .expect("libm symbols are declared with one signature each");
                module.declare_func_in_func(id, b.func)
            });
            let call = b.ins().call(callee, args);
            b.inst_results(call)[0]
        };
        let (a, bb, c) = (ins.a, ins.b, ins.c);
        let result = match ins.code() {
            Code::Const => b.ins().f64const(tape.constants[a as usize]),
            Code::Input => b.ins().load(types::F64, mem, inputs, offset(a)),
            Code::Store => {
                let v = slot(&mut b, a);
                b.ins().store(mem, v, outputs, offset(ins.out()));
                continue;
            }
            Code::Add | Code::Sub | Code::Mul | Code::Div => {
                let (x, y) = (slot(&mut b, a), slot(&mut b, bb));
                match ins.code() {
                    Code::Add => b.ins().fadd(x, y),
                    Code::Sub => b.ins().fsub(x, y),
                    Code::Mul => b.ins().fmul(x, y),
                    _ => b.ins().fdiv(x, y),
                }
            }
            Code::Neg => {
                let x = slot(&mut b, a);
                b.ins().fneg(x)
            }
            Code::Square => {
                let x = slot(&mut b, a);
                b.ins().fmul(x, x)
            }
            Code::MulAdd | Code::MulSub | Code::NegMulAdd => {
                let (x, y, z) = (slot(&mut b, a), slot(&mut b, bb), slot(&mut b, c));
                let p = b.ins().fmul(x, y);
                match ins.code() {
                    Code::MulAdd => b.ins().fadd(p, z),
                    Code::MulSub => b.ins().fsub(p, z),
                    _ => b.ins().fsub(z, p),
                }
            }
            Code::PowI => {
                let x = slot(&mut b, a);
                let n = b.ins().iconst(types::I32, i64::from(bb as i32));
                call(&mut b, Libm::PowI, &[x, n])
            }
            Code::PowC => {
                let x = slot(&mut b, a);
                let e = b.ins().f64const(tape.constants[bb as usize]);
                call(&mut b, Libm::Pow, &[x, e])
            }
            Code::Pow | Code::Atan2 => {
                let (x, y) = (slot(&mut b, a), slot(&mut b, bb));
                let f = if ins.code() == Code::Pow {
                    Libm::Pow
                } else {
                    Libm::Atan2
                };
                call(&mut b, f, &[x, y])
            }
            Code::Sqrt => {
                let x = slot(&mut b, a);
                b.ins().sqrt(x)
            }
            Code::Abs => {
                let x = slot(&mut b, a);
                b.ins().fabs(x)
            }
            unary => {
                let f = match unary {
                    Code::Sin => Libm::Sin,
                    Code::Cos => Libm::Cos,
                    Code::Tan => Libm::Tan,
                    Code::Asin => Libm::Asin,
                    Code::Acos => Libm::Acos,
                    Code::Atan => Libm::Atan,
                    Code::Sinh => Libm::Sinh,
                    Code::Cosh => Libm::Cosh,
                    Code::Tanh => Libm::Tanh,
                    Code::Exp => Libm::Exp,
                    Code::Log => Libm::Log,
                    Code::Sign => Libm::Sign,
                    _ => unreachable!("every other code is matched above"),
                };
                let x = slot(&mut b, a);
                call(&mut b, f, &[x])
            }
        };
        let out = ins.out();
        value[out as usize] = Some(result);
        if !std::mem::replace(&mut is_written[out as usize], true) {
            written.push(out);
        }
    }
    if let Some(live_out) = live_out {
        for k in written.into_iter().filter(|&k| live_out[k as usize]) {
            let v = value[k as usize].expect("written slots have a value");
            b.ins().store(mem, v, work, offset(k));
        }
    }
    b.ins().return_(&[]);
    b.finalize(module.target_config());
    Ok(())
}

/// Functions the generated code calls, in [`libm`] order.
#[derive(Clone, Copy)]
enum Libm {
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
    Log,
    Sign,
    Pow,
    Atan2,
    PowI,
}

/// Argument types of a called function (the result is one `f64`).
#[derive(Clone, Copy)]
enum Args {
    F64,
    F64F64,
    F64I32,
}

impl Args {
    fn signature(self, module: &JITModule) -> Signature {
        let mut sig = module.make_signature();
        let params: &[ir::Type] = match self {
            Args::F64 => &[types::F64],
            Args::F64F64 => &[types::F64, types::F64],
            Args::F64I32 => &[types::F64, types::I32],
        };
        sig.params.extend(params.iter().map(|&t| AbiParam::new(t)));
        sig.returns.push(AbiParam::new(types::F64));
        sig
    }
}

const LIBM_COUNT: usize = 15;

/// Symbol, arguments and address of each [`Libm`] function: the same Rust functions the
/// interpreter calls, so results match it bit for bit.
fn libm() -> [(&'static str, Args, *const u8); LIBM_COUNT] {
    [
        ("brace_sin", Args::F64, sin as *const u8),
        ("brace_cos", Args::F64, cos as *const u8),
        ("brace_tan", Args::F64, tan as *const u8),
        ("brace_asin", Args::F64, asin as *const u8),
        ("brace_acos", Args::F64, acos as *const u8),
        ("brace_atan", Args::F64, atan as *const u8),
        ("brace_sinh", Args::F64, sinh as *const u8),
        ("brace_cosh", Args::F64, cosh as *const u8),
        ("brace_tanh", Args::F64, tanh as *const u8),
        ("brace_exp", Args::F64, exp as *const u8),
        ("brace_log", Args::F64, log as *const u8),
        ("brace_sign", Args::F64, sign as *const u8),
        ("brace_pow", Args::F64F64, pow as *const u8),
        ("brace_atan2", Args::F64F64, atan2 as *const u8),
        ("brace_powi", Args::F64I32, powi as *const u8),
    ]
}

extern "C" fn sin(x: f64) -> f64 {
    x.sin()
}
extern "C" fn cos(x: f64) -> f64 {
    x.cos()
}
extern "C" fn tan(x: f64) -> f64 {
    x.tan()
}
extern "C" fn asin(x: f64) -> f64 {
    x.asin()
}
extern "C" fn acos(x: f64) -> f64 {
    x.acos()
}
extern "C" fn atan(x: f64) -> f64 {
    x.atan()
}
extern "C" fn sinh(x: f64) -> f64 {
    x.sinh()
}
extern "C" fn cosh(x: f64) -> f64 {
    x.cosh()
}
extern "C" fn tanh(x: f64) -> f64 {
    x.tanh()
}
extern "C" fn exp(x: f64) -> f64 {
    x.exp()
}
extern "C" fn log(x: f64) -> f64 {
    x.ln()
}
extern "C" fn sign(x: f64) -> f64 {
    crate::graph::op::sign(x)
}
extern "C" fn pow(x: f64, y: f64) -> f64 {
    x.powf(y)
}
extern "C" fn atan2(y: f64, x: f64) -> f64 {
    y.atan2(x)
}
extern "C" fn powi(x: f64, n: i32) -> f64 {
    x.powi(n)
}
