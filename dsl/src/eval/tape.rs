//! A flat instruction tape `(op, in0, in1, out)` over a work array, compiled from a set of
//! output nodes of a graph. Work slots are reused: a slot is freed after the last
//! instruction that reads it (liveness-based register allocation in one forward pass, as
//! node ids are a topological order).

mod native;
mod translation;

use std::fmt;
use std::sync::Arc;

use translation::NativeSlot;
pub use translation::native_enabled;

use crate::graph::op::{Arity, Op};
use crate::graph::{Graph, NodeId};

/// Instruction codes: the graph operations plus loads and stores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
enum Code {
    /// `work[out] = constants[a]`
    Const,
    /// `work[out] = inputs[a]`
    Input,
    /// `outputs[out] = work[a]`
    Store,
    Add,
    Sub,
    Mul,
    Div,
    Neg,
    Square,
    /// `work[a] * work[b] + work[c]` (a product used once, fused into its sum; rounded
    /// as two operations, exactly like the unfused pair)
    MulAdd,
    /// `work[a] * work[b] - work[c]`
    MulSub,
    /// `work[c] - work[a] * work[b]`
    NegMulAdd,
    /// `work[a]^n`, `n = b as i32`
    PowI,
    /// `work[a]^constants[b]`
    PowC,
    Pow,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    /// `atan2(work[a], work[b])`
    Atan2,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Log,
    Sqrt,
    Abs,
    Sign,
}

/// The codes in discriminant order.
const CODE_LIST: [Code; 30] = {
    use Code::*;
    [
        Const, Input, Store, Add, Sub, Mul, Div, Neg, Square, MulAdd, MulSub, NegMulAdd, PowI,
        PowC, Pow, Sin, Cos, Tan, Asin, Acos, Atan, Atan2, Sinh, Cosh, Tanh, Exp, Log, Sqrt, Abs,
        Sign,
    ]
};

/// Decoding table for the code byte of an instruction: 256 entries so that indexing by a
/// byte needs no bounds check (entries past the last code are never produced).
const CODES: [Code; 256] = {
    let mut table = [Code::Sign; 256];
    let mut k = 0;
    while k < CODE_LIST.len() {
        table[k] = CODE_LIST[k];
        k += 1;
    }
    table
};

/// The code bytes as constants, for matching in the evaluation loop.
mod byte {
    use super::Code;
    pub const CONST: u8 = Code::Const as u8;
    pub const INPUT: u8 = Code::Input as u8;
    pub const STORE: u8 = Code::Store as u8;
    pub const ADD: u8 = Code::Add as u8;
    pub const SUB: u8 = Code::Sub as u8;
    pub const MUL: u8 = Code::Mul as u8;
    pub const DIV: u8 = Code::Div as u8;
    pub const NEG: u8 = Code::Neg as u8;
    pub const SQUARE: u8 = Code::Square as u8;
    pub const MUL_ADD: u8 = Code::MulAdd as u8;
    pub const MUL_SUB: u8 = Code::MulSub as u8;
    pub const NEG_MUL_ADD: u8 = Code::NegMulAdd as u8;
    pub const POW_I: u8 = Code::PowI as u8;
    pub const POW_C: u8 = Code::PowC as u8;
    pub const POW: u8 = Code::Pow as u8;
    pub const SIN: u8 = Code::Sin as u8;
    pub const COS: u8 = Code::Cos as u8;
    pub const TAN: u8 = Code::Tan as u8;
    pub const ASIN: u8 = Code::Asin as u8;
    pub const ACOS: u8 = Code::Acos as u8;
    pub const ATAN: u8 = Code::Atan as u8;
    pub const ATAN2: u8 = Code::Atan2 as u8;
    pub const SINH: u8 = Code::Sinh as u8;
    pub const COSH: u8 = Code::Cosh as u8;
    pub const TANH: u8 = Code::Tanh as u8;
    pub const EXP: u8 = Code::Exp as u8;
    pub const LOG: u8 = Code::Log as u8;
    pub const SQRT: u8 = Code::Sqrt as u8;
    pub const ABS: u8 = Code::Abs as u8;
    pub const SIGN: u8 = Code::Sign as u8;
}

/// Largest slot or output index an instruction can hold (24 bits; the code takes 8).
const MAX_INDEX: u32 = (1 << 24) - 1;

/// One instruction in 16 bytes: operands `a`, `b`, `c` and the destination packed with the
/// code (`out << 8 | code`), so a tape streams through the cache a fifth faster.
#[derive(Clone, Copy, Debug)]
struct Instr {
    a: u32,
    b: u32,
    c: u32,
    out_code: u32,
}

impl Instr {
    fn new(code: Code, a: u32, b: u32, c: u32, out: u32) -> Instr {
        assert!(out <= MAX_INDEX, "tape exceeds 2^24 work slots or outputs");
        Instr {
            a,
            b,
            c,
            out_code: (out << 8) | code as u32,
        }
    }

    #[inline(always)]
    fn code(self) -> Code {
        CODES[(self.out_code & 0xff) as usize]
    }

    #[inline(always)]
    fn code_byte(self) -> u8 {
        self.out_code as u8
    }

    #[inline(always)]
    fn out(self) -> u32 {
        self.out_code >> 8
    }

    /// The work slots an instruction reads.
    fn work_reads(self) -> [Option<u32>; 3] {
        match self.code() {
            Code::Const | Code::Input => [None; 3],
            Code::Store
            | Code::Neg
            | Code::Square
            | Code::PowI
            | Code::PowC
            | Code::Sin
            | Code::Cos
            | Code::Tan
            | Code::Asin
            | Code::Acos
            | Code::Atan
            | Code::Sinh
            | Code::Cosh
            | Code::Tanh
            | Code::Exp
            | Code::Log
            | Code::Sqrt
            | Code::Abs
            | Code::Sign => [Some(self.a), None, None],
            Code::Add | Code::Sub | Code::Mul | Code::Div | Code::Pow | Code::Atan2 => {
                [Some(self.a), Some(self.b), None]
            }
            Code::MulAdd | Code::MulSub | Code::NegMulAdd => {
                [Some(self.a), Some(self.b), Some(self.c)]
            }
        }
    }
}

/// Why a tape could not be compiled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CompileError {
    /// An output depends on an input node that is not among the tape's arguments.
    MissingArgument(NodeId),
    /// An argument node is not an input node of the graph, or appears twice.
    BadArgument(NodeId),
    NodeOutOfRange(NodeId),
    /// More than 2^24 outputs or live values: beyond what an instruction can address.
    TooLarge,
}

impl fmt::Display for CompileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CompileError::MissingArgument(n) => {
                write!(
                    f,
                    "an output depends on input node #{} which is not an argument",
                    n.0
                )
            }
            CompileError::BadArgument(n) => {
                write!(f, "argument node #{} is not a distinct input node", n.0)
            }
            CompileError::NodeOutOfRange(n) => write!(f, "node #{} is not in the graph", n.0),
            CompileError::TooLarge => {
                write!(f, "tape needs more than 2^24 outputs or live values")
            }
        }
    }
}

impl std::error::Error for CompileError {}

/// A compiled evaluator of some output nodes as a function of some argument nodes.
///
/// A tape of [`NATIVE_MIN_INSTRUCTIONS`] to [`NATIVE_MAX_INSTRUCTIONS`] instructions is
/// translated to machine code (Cranelift) by a background thread from its first
/// evaluation on, quickly first and then fully optimised (`tape/translation.rs`); until
/// then the tape is interpreted. All give the same results bit for bit, so a switch
/// changes only the speed (about 10x). `BRACE_JIT=0` in the environment keeps every tape
/// interpreted.
#[derive(Clone, Debug)]
pub struct Tape {
    instrs: Vec<Instr>,
    constants: Vec<f64>,
    n_inputs: usize,
    n_outputs: usize,
    work_len: usize,
    /// Shared by clones, which are the same tape.
    native: Arc<NativeSlot>,
}

/// Tapes shorter than this are always interpreted: translating them costs more than it
/// saves unless they are evaluated many thousand times.
pub const NATIVE_MIN_INSTRUCTIONS: usize = 64;

/// Tapes longer than this are always interpreted: their machine code (about 10 bytes an
/// instruction) outgrows the L2 cache and then runs hardly faster than the interpreter,
/// while translating it takes seconds (`cargo bench -p brace-dsl --bench graph`: 0.46 ns
/// an instruction at 75,000 instructions, 1.4 at 180,000, 2.0 at 520,000, the
/// interpreter's speed).
pub const NATIVE_MAX_INSTRUCTIONS: usize = 120_000;

impl Tape {
    /// Compiles `outputs` as a function of `args` (input nodes, in argument order).
    pub fn compile(
        graph: &Graph,
        args: &[NodeId],
        outputs: &[NodeId],
    ) -> Result<Tape, CompileError> {
        let n = graph.len();
        if let Some(&bad) = outputs.iter().find(|o| o.index() >= n) {
            return Err(CompileError::NodeOutOfRange(bad));
        }
        const NOT_ARG: u32 = u32::MAX;
        let mut arg_position = vec![NOT_ARG; n];
        for (pos, &arg) in args.iter().enumerate() {
            let ok = arg.index() < n
                && matches!(graph.node(arg).op, Op::Input(_))
                && arg_position[arg.index()] == NOT_ARG;
            if !ok {
                return Err(CompileError::BadArgument(arg));
            }
            arg_position[arg.index()] = pos as u32;
        }
        let needed = graph.cone(outputs);
        for i in (0..n).filter(|&i| needed[i]) {
            if let Op::Input(_) = graph.nodes()[i].op
                && arg_position[i] == NOT_ARG
            {
                return Err(CompileError::MissingArgument(NodeId(i as u32)));
            }
        }
        if outputs.len() > MAX_INDEX as usize {
            return Err(CompileError::TooLarge);
        }
        let plan = plan_instructions(graph, &needed, outputs);

        // Liveness: the last instruction (by node id) that reads each node.
        const NEVER: u32 = u32::MAX;
        let mut last_use = vec![NEVER; n];
        for (i, step) in plan.iter().enumerate() {
            if let Some(step) = step {
                for r in step.reads() {
                    last_use[r.index()] = i as u32;
                }
            }
        }
        // Outputs computed by each node (a node may be several outputs).
        let mut stores: Vec<(u32, u32)> = outputs
            .iter()
            .enumerate()
            .map(|(k, o)| (o.0, k as u32))
            .collect();
        stores.sort_unstable();

        let mut instrs = Vec::new();
        let mut constants = Vec::new();
        let mut slot_of = vec![u32::MAX; n];
        let mut free: Vec<u32> = Vec::new();
        let mut work_len = 0u32;
        let mut next_store = 0;
        for (i, step) in plan.iter().enumerate() {
            let Some(step) = step else { continue };
            let [ra, rb, rc] = step.reads.map(|r| slot(&slot_of, r));
            // Free arguments read for the last time here before choosing the result slot:
            // an instruction reads its arguments before writing its result.
            for r in step.reads() {
                if last_use[r.index()] == i as u32 {
                    free.push(slot_of[r.index()]);
                }
            }
            let out = match free.pop() {
                Some(slot) => slot,
                None if work_len < MAX_INDEX => {
                    work_len += 1;
                    work_len - 1
                }
                None => return Err(CompileError::TooLarge),
            };
            slot_of[i] = out;
            let (a, b, c) = match step.code {
                Code::Const => {
                    let Op::Const(bits) = graph.nodes()[i].op else {
                        unreachable!()
                    };
                    constants.push(f64::from_bits(bits));
                    ((constants.len() - 1) as u32, 0, 0)
                }
                Code::Input => (arg_position[i], 0, 0),
                Code::PowI => (ra, step.immediate, 0),
                Code::PowC => {
                    let Op::PowC(bits) = graph.nodes()[i].op else {
                        unreachable!()
                    };
                    constants.push(f64::from_bits(bits));
                    (ra, (constants.len() - 1) as u32, 0)
                }
                _ => (ra, rb, rc),
            };
            instrs.push(Instr::new(step.code, a, b, c, out));
            while next_store < stores.len() && stores[next_store].0 == i as u32 {
                instrs.push(Instr::new(Code::Store, out, 0, 0, stores[next_store].1));
                next_store += 1;
            }
            if last_use[i] == NEVER {
                free.push(out);
            }
        }
        let tape = Tape {
            instrs,
            constants,
            n_inputs: args.len(),
            n_outputs: outputs.len(),
            work_len: work_len as usize,
            native: Arc::default(),
        };
        tape.validate();
        Ok(tape)
    }

    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }

    /// Length of the work buffer [`Tape::eval`] needs.
    pub fn work_len(&self) -> usize {
        self.work_len
    }

    /// Number of instructions (loads and stores included).
    pub fn len(&self) -> usize {
        self.instrs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.instrs.is_empty()
    }

    fn may_be_native(&self) -> bool {
        (NATIVE_MIN_INSTRUCTIONS..=NATIVE_MAX_INSTRUCTIONS).contains(&self.instrs.len())
            && native_enabled()
    }

    /// The best machine code ready; the first call queues the translation.
    fn native_code_if_ready(&self) -> Option<&native::NativeCode> {
        if !self.may_be_native() {
            return None;
        }
        self.native.ready(self)
    }

    /// Whether evaluation is native now (queueing the translation if not).
    pub(super) fn is_native_now(&self) -> bool {
        self.native_code_if_ready().is_some()
    }

    /// Whether evaluation runs machine code now (a translation has finished).
    pub fn runs_native(&self) -> bool {
        self.native.best_ready().is_some()
    }

    /// A copy without the machine code (a clone shares the original's), to be translated
    /// afresh.
    pub fn clone_untranslated(&self) -> Tape {
        Tape {
            instrs: self.instrs.clone(),
            constants: self.constants.clone(),
            native: Arc::default(),
            ..*self
        }
    }

    /// Makes the fully optimised machine code now rather than in the background (to have
    /// it in a timed loop from the start); true if evaluation is native from now on.
    pub fn prepare_native(&self) -> bool {
        self.may_be_native() && self.native.now(native::Tier::Full, self).is_some()
    }

    /// Makes only the quickly translated machine code now (which evaluation then uses
    /// until fully optimised code exists): for tests and benchmarks of that tier.
    pub fn prepare_quick_native(&self) -> bool {
        self.may_be_native() && self.native.now(native::Tier::Quick, self).is_some()
    }

    /// Evaluates the tape: `outputs[k]` receives output `k`. Allocates nothing (but the
    /// first call of a long tape queues its translation to machine code).
    ///
    /// # Panics
    /// If a slice is shorter than [`Tape::n_inputs`], [`Tape::n_outputs`] or
    /// [`Tape::work_len`] (a programmer error; checked once per call).
    pub fn eval(&self, inputs: &[f64], outputs: &mut [f64], work: &mut [f64]) {
        self.check_lengths(inputs, outputs, work);
        match self.native_code_if_ready() {
            // SAFETY: the lengths were checked above.
            Some(code) => unsafe {
                code.run(inputs.as_ptr(), outputs.as_mut_ptr(), work.as_mut_ptr())
            },
            // SAFETY: the lengths were checked above.
            None => unsafe { self.run_interpreter(inputs, outputs, work) },
        }
    }

    fn check_lengths(&self, inputs: &[f64], outputs: &[f64], work: &[f64]) {
        assert!(inputs.len() >= self.n_inputs, "tape input slice too short");
        assert!(
            outputs.len() >= self.n_outputs,
            "tape output slice too short"
        );
        assert!(work.len() >= self.work_len, "tape work buffer too short");
    }

    /// Evaluates the tape by interpreting it, never as machine code (the reference for
    /// the native code, and the baseline of benchmarks).
    ///
    /// # Panics
    /// As [`Tape::eval`].
    pub fn interpret(&self, inputs: &[f64], outputs: &mut [f64], work: &mut [f64]) {
        self.check_lengths(inputs, outputs, work);
        // SAFETY: the lengths were checked just now.
        unsafe { self.run_interpreter(inputs, outputs, work) };
    }

    /// The interpreter loop.
    ///
    /// # Safety
    /// The slices must pass [`Tape::check_lengths`] (the loop indexes them unchecked).
    unsafe fn run_interpreter(&self, inputs: &[f64], outputs: &mut [f64], work: &mut [f64]) {
        let c = self.constants.as_ptr();
        let x = inputs.as_ptr();
        let y = outputs.as_mut_ptr();
        let w = work.as_mut_ptr();
        for ins in &self.instrs {
            let (a, b, out) = (ins.a as usize, ins.b as usize, ins.out() as usize);
            // SAFETY: `Tape::validate` (run once by `compile`; fields are private and never
            // changed afterwards) proved every code byte is a `Code` and every index below
            // is within `constants`, `n_inputs`, `n_outputs` or `work_len`, and the caller
            // guarantees the slices are at least that long. `work` does not alias `inputs`
            // or `outputs` (`&mut`).
            unsafe {
                let r = |k: usize| *w.add(k);
                // Matching on the code byte itself keeps one load off the dispatch path.
                let value = match ins.code_byte() {
                    byte::CONST => *c.add(a),
                    byte::INPUT => *x.add(a),
                    byte::STORE => {
                        *y.add(out) = r(a);
                        continue;
                    }
                    byte::ADD => r(a) + r(b),
                    byte::SUB => r(a) - r(b),
                    byte::MUL => r(a) * r(b),
                    byte::DIV => r(a) / r(b),
                    byte::NEG => -r(a),
                    byte::SQUARE => r(a) * r(a),
                    byte::MUL_ADD => r(a) * r(b) + r(ins.c as usize),
                    byte::MUL_SUB => r(a) * r(b) - r(ins.c as usize),
                    byte::NEG_MUL_ADD => r(ins.c as usize) - r(a) * r(b),
                    byte::POW_I => r(a).powi(ins.b as i32),
                    byte::POW_C => r(a).powf(*c.add(b)),
                    byte::POW => r(a).powf(r(b)),
                    byte::SIN => r(a).sin(),
                    byte::COS => r(a).cos(),
                    byte::TAN => r(a).tan(),
                    byte::ASIN => r(a).asin(),
                    byte::ACOS => r(a).acos(),
                    byte::ATAN => r(a).atan(),
                    byte::ATAN2 => r(a).atan2(r(b)),
                    byte::SINH => r(a).sinh(),
                    byte::COSH => r(a).cosh(),
                    byte::TANH => r(a).tanh(),
                    byte::EXP => r(a).exp(),
                    byte::LOG => r(a).ln(),
                    byte::SQRT => r(a).sqrt(),
                    byte::ABS => r(a).abs(),
                    byte::SIGN => crate::graph::op::sign(r(a)),
                    // Every instruction is made by `Instr::new` from a `Code`.
                    _ => std::hint::unreachable_unchecked(),
                };
                *w.add(out) = value;
            }
        }
    }

    /// Checks that every index of every instruction is in range: the precondition of the
    /// unchecked indexing in [`Tape::eval`]. A failure is a compiler bug.
    fn validate(&self) {
        let work = self.work_len as u32;
        let constants = self.constants.len() as u32;
        for ins in &self.instrs {
            assert!(
                usize::from(ins.code_byte()) < CODE_LIST.len(),
                "tape compiler produced an unknown code {ins:?}"
            );
            let out = ins.out();
            let reads_ok = ins.work_reads().into_iter().flatten().all(|r| r < work);
            let ok = reads_ok
                && match ins.code() {
                    Code::Const => ins.a < constants && out < work,
                    Code::Input => (ins.a as usize) < self.n_inputs && out < work,
                    Code::Store => (out as usize) < self.n_outputs,
                    Code::PowC => ins.b < constants && out < work,
                    _ => out < work,
                };
            assert!(
                ok,
                "tape compiler produced an out-of-range instruction {ins:?}"
            );
        }
    }

    /// Evaluates the tape at `L` points at once: every instruction is decoded once and
    /// applied to `L` lanes (vectorised for the arithmetic), which amortises the dispatch
    /// that dominates scalar evaluation. Lane `l` gives bit-for-bit the result of
    /// [`Tape::eval`] on `inputs[l]`. Allocates nothing.
    ///
    /// # Panics
    /// If a slice is shorter than [`Tape::n_inputs`] or [`Tape::n_outputs`], or `work`
    /// has fewer than [`Tape::work_len`] entries.
    pub fn eval_lanes<const L: usize>(
        &self,
        inputs: [&[f64]; L],
        mut outputs: [&mut [f64]; L],
        work: &mut [[f64; L]],
    ) {
        for l in 0..L {
            assert!(
                inputs[l].len() >= self.n_inputs,
                "tape input slice too short"
            );
            assert!(
                outputs[l].len() >= self.n_outputs,
                "tape output slice too short"
            );
        }
        assert!(work.len() >= self.work_len, "tape work buffer too short");
        let c = self.constants.as_ptr();
        let xs: [*const f64; L] = std::array::from_fn(|l| inputs[l].as_ptr());
        let ys: [*mut f64; L] = std::array::from_fn(|l| outputs[l].as_mut_ptr());
        let w = work.as_mut_ptr();
        let map = |v: [f64; L], f: fn(f64) -> f64| -> [f64; L] { v.map(f) };
        for ins in &self.instrs {
            let (a, b, out) = (ins.a as usize, ins.b as usize, ins.out() as usize);
            // SAFETY: as in `Tape::eval`: `validate` proved every index in range of the
            // tape's sizes, and the slices were checked above to be at least that long.
            unsafe {
                let r = |k: usize| *w.add(k);
                let zip = |f: fn(f64, f64) -> f64| -> [f64; L] {
                    let (p, q) = (r(a), r(b));
                    std::array::from_fn(|l| f(p[l], q[l]))
                };
                let fused = |f: fn(f64, f64, f64) -> f64| -> [f64; L] {
                    let (p, q, s) = (r(a), r(b), r(ins.c as usize));
                    std::array::from_fn(|l| f(p[l], q[l], s[l]))
                };
                let value: [f64; L] = match ins.code_byte() {
                    byte::CONST => [*c.add(a); L],
                    byte::INPUT => std::array::from_fn(|l| *xs[l].add(a)),
                    byte::STORE => {
                        let v = r(a);
                        for l in 0..L {
                            *ys[l].add(out) = v[l];
                        }
                        continue;
                    }
                    byte::ADD => zip(|p, q| p + q),
                    byte::SUB => zip(|p, q| p - q),
                    byte::MUL => zip(|p, q| p * q),
                    byte::DIV => zip(|p, q| p / q),
                    byte::NEG => map(r(a), |p| -p),
                    byte::SQUARE => map(r(a), |p| p * p),
                    byte::MUL_ADD => fused(|p, q, s| p * q + s),
                    byte::MUL_SUB => fused(|p, q, s| p * q - s),
                    byte::NEG_MUL_ADD => fused(|p, q, s| s - p * q),
                    byte::POW_I => r(a).map(|p| p.powi(ins.b as i32)),
                    byte::POW_C => {
                        let e = *c.add(b);
                        r(a).map(|p| p.powf(e))
                    }
                    byte::POW => zip(f64::powf),
                    byte::SIN => map(r(a), f64::sin),
                    byte::COS => map(r(a), f64::cos),
                    byte::TAN => map(r(a), f64::tan),
                    byte::ASIN => map(r(a), f64::asin),
                    byte::ACOS => map(r(a), f64::acos),
                    byte::ATAN => map(r(a), f64::atan),
                    byte::ATAN2 => zip(f64::atan2),
                    byte::SINH => map(r(a), f64::sinh),
                    byte::COSH => map(r(a), f64::cosh),
                    byte::TANH => map(r(a), f64::tanh),
                    byte::EXP => map(r(a), f64::exp),
                    byte::LOG => map(r(a), f64::ln),
                    byte::SQRT => map(r(a), f64::sqrt),
                    byte::ABS => map(r(a), f64::abs),
                    byte::SIGN => map(r(a), crate::graph::op::sign),
                    // Every instruction is made by `Instr::new` from a `Code`.
                    _ => std::hint::unreachable_unchecked(),
                };
                *w.add(out) = value;
            }
        }
    }

    /// Convenience: evaluates into a fresh vector (allocates; for tests and tools).
    pub fn eval_to_vec(&self, inputs: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n_outputs];
        let mut work = vec![0.0; self.work_len];
        self.eval(inputs, &mut out, &mut work);
        out
    }
}

fn slot(slot_of: &[u32], arg: NodeId) -> u32 {
    if arg == NodeId::NONE {
        0
    } else {
        slot_of[arg.index()]
    }
}

/// What one needed node compiles to: an instruction code, the nodes it reads (up to
/// three, [`NodeId::NONE`]-padded) and an immediate (the integer power).
#[derive(Clone, Copy)]
struct Step {
    code: Code,
    reads: [NodeId; 3],
    immediate: u32,
}

impl Step {
    /// The distinct nodes read.
    fn reads(&self) -> impl Iterator<Item = NodeId> + '_ {
        let r = self.reads;
        (0..3)
            .filter(move |&k| r[k] != NodeId::NONE && !r[..k].contains(&r[k]))
            .map(move |k| r[k])
    }
}

/// One step per needed node, `None` for nodes not needed or fused into their only user.
/// A product used exactly once (and not an output) is fused into the sum or difference
/// that uses it; this halves the instructions of adjoint accumulation `adj += bar * d`.
fn plan_instructions(graph: &Graph, needed: &[bool], outputs: &[NodeId]) -> Vec<Option<Step>> {
    let n = graph.len();
    let nodes = graph.nodes();
    let mut uses = vec![0u32; n];
    for i in (0..n).filter(|&i| needed[i]) {
        let node = nodes[i];
        match node.op.arity() {
            Arity::Leaf => {}
            Arity::Unary => uses[node.a.index()] += 1,
            Arity::Binary => {
                uses[node.a.index()] += 1;
                uses[node.b.index()] += 1;
            }
        }
    }
    for o in outputs {
        uses[o.index()] += 1;
    }
    let fusable = |id: NodeId| nodes[id.index()].op == Op::Mul && uses[id.index()] == 1;
    let none = NodeId::NONE;
    let mut plan: Vec<Option<Step>> = vec![None; n];
    for i in (0..n).filter(|&i| needed[i]) {
        let node = nodes[i];
        let unary = |code| Step {
            code,
            reads: [node.a, none, none],
            immediate: 0,
        };
        let binary = |code| Step {
            code,
            reads: [node.a, node.b, none],
            immediate: 0,
        };
        let fused = |code, product: NodeId, other: NodeId| {
            let p = nodes[product.index()];
            Step {
                code,
                reads: [p.a, p.b, other],
                immediate: 0,
            }
        };
        let fused_product = match node.op {
            Op::Add | Op::Sub if fusable(node.a) && !(node.op == Op::Sub && fusable(node.b)) => {
                Some(node.a)
            }
            Op::Add | Op::Sub if fusable(node.b) => Some(node.b),
            _ => None,
        };
        let step = match node.op {
            Op::Const(_) => Step {
                code: Code::Const,
                reads: [none; 3],
                immediate: 0,
            },
            Op::Input(_) => Step {
                code: Code::Input,
                reads: [none; 3],
                immediate: 0,
            },
            Op::Add if fused_product == Some(node.a) => fused(Code::MulAdd, node.a, node.b),
            Op::Add if fused_product == Some(node.b) => fused(Code::MulAdd, node.b, node.a),
            Op::Sub if fused_product == Some(node.b) => fused(Code::NegMulAdd, node.b, node.a),
            Op::Sub if fused_product == Some(node.a) => fused(Code::MulSub, node.a, node.b),
            Op::Add => binary(Code::Add),
            Op::Sub => binary(Code::Sub),
            Op::Mul => binary(Code::Mul),
            Op::Div => binary(Code::Div),
            Op::Pow => binary(Code::Pow),
            Op::Neg => unary(Code::Neg),
            Op::PowI(2) => unary(Code::Square),
            Op::PowI(k) => Step {
                immediate: k as u32,
                ..unary(Code::PowI)
            },
            Op::PowC(_) => unary(Code::PowC),
            Op::Sin => unary(Code::Sin),
            Op::Cos => unary(Code::Cos),
            Op::Tan => unary(Code::Tan),
            Op::Asin => unary(Code::Asin),
            Op::Acos => unary(Code::Acos),
            Op::Atan => unary(Code::Atan),
            Op::Atan2 => binary(Code::Atan2),
            Op::Sinh => unary(Code::Sinh),
            Op::Cosh => unary(Code::Cosh),
            Op::Tanh => unary(Code::Tanh),
            Op::Exp => unary(Code::Exp),
            Op::Log => unary(Code::Log),
            Op::Sqrt => unary(Code::Sqrt),
            Op::Abs => unary(Code::Abs),
            Op::Sign => unary(Code::Sign),
        };
        if let Some(product) = fused_product {
            // The product is computed inside this instruction instead.
            plan[product.index()] = None;
        }
        plan[i] = Some(step);
    }
    plan
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn code_table_matches_discriminants() {
        for (k, code) in CODE_LIST.iter().enumerate() {
            assert_eq!(*code as usize, k);
            assert_eq!(CODES[k], *code);
        }
        assert_eq!(Code::Sign as usize, CODE_LIST.len() - 1);
        let ins = Instr::new(Code::NegMulAdd, 1, 2, 3, MAX_INDEX);
        assert_eq!((ins.code(), ins.out()), (Code::NegMulAdd, MAX_INDEX));
        assert_eq!(std::mem::size_of::<Instr>(), 16);
    }
}
