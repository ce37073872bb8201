//! One tape at many points in parallel (rayon), each point writing its outputs into a
//! shared output array at a precomputed offset (e.g. the rows of one mesh interval in the
//! NLP's constraint vector, or its block of Jacobian values).

use std::fmt;

use rayon::prelude::*;

use super::Tape;

/// A batch layout that does not fit the tape or the arrays.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BatchError {
    InputLength {
        expected: usize,
        got: usize,
    },
    /// Output blocks must be in increasing order and must not overlap.
    OverlappingOutputs {
        point: usize,
    },
    OutputTooShort {
        needed: usize,
        got: usize,
    },
}

impl fmt::Display for BatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BatchError::InputLength { expected, got } => {
                write!(f, "batch inputs have {got} values, expected {expected}")
            }
            BatchError::OverlappingOutputs { point } => write!(
                f,
                "output block of point {point} overlaps the previous one or is out of order"
            ),
            BatchError::OutputTooShort { needed, got } => {
                write!(
                    f,
                    "output array has {got} values, the layout needs {needed}"
                )
            }
        }
    }
}

impl std::error::Error for BatchError {}

impl Tape {
    /// Evaluates the tape at `output_offsets.len()` points: point `k` reads
    /// `inputs[k * n_inputs..(k + 1) * n_inputs]` and writes its `n_outputs` values to
    /// `outputs[output_offsets[k]..]`. Offsets must be increasing and non-overlapping;
    /// values of `outputs` outside the blocks are left untouched. Points are evaluated in
    /// parallel (rayon), one at a time as machine code once the tape has some, else four
    /// at a time by the interpreter ([`Tape::eval_lanes`]); work buffers are
    /// allocated once per rayon task, not per point.
    pub fn eval_points(
        &self,
        inputs: &[f64],
        outputs: &mut [f64],
        output_offsets: &[usize],
    ) -> Result<(), BatchError> {
        let n_in = self.n_inputs();
        let points = output_offsets.len();
        if inputs.len() != points * n_in {
            return Err(BatchError::InputLength {
                expected: points * n_in,
                got: inputs.len(),
            });
        }
        self.eval_points_with(
            |k, x| x.copy_from_slice(&inputs[k * n_in..(k + 1) * n_in]),
            outputs,
            output_offsets,
        )
    }

    /// Like [`Tape::eval_points`], but point `k`'s inputs are written by
    /// `gather(k, buffer)` into a per-task buffer of `n_inputs` values (e.g. copied from
    /// the slices of an NLP's variable vector that mesh point `k` uses), so no batch input
    /// array is needed.
    pub fn eval_points_with(
        &self,
        gather: impl Fn(usize, &mut [f64]) + Sync,
        outputs: &mut [f64],
        output_offsets: &[usize],
    ) -> Result<(), BatchError> {
        let mut blocks = split_blocks(outputs, output_offsets, self.n_outputs())?;
        let n_in = self.n_inputs();
        // Machine code runs point by point; the interpreter takes points in groups of
        // `LANES` through the lane evaluator, a last partial group point by point.
        let native = self.is_native_now();
        blocks.par_chunks_mut(LANES).enumerate().for_each_init(
            || {
                let lanes_work = vec![[0.0; LANES]; self.work_len()];
                (
                    vec![0.0; LANES * n_in],
                    lanes_work,
                    vec![0.0; self.work_len()],
                )
            },
            |(x, lanes_work, work), (group, chunk)| {
                let first = group * LANES;
                for (l, xl) in x.chunks_mut(n_in.max(1)).take(chunk.len()).enumerate() {
                    gather(first + l, &mut xl[..n_in]);
                }
                if let ([b0, b1, b2, b3], false) = (&mut *chunk, native) {
                    let xs: [&[f64]; LANES] = std::array::from_fn(|l| &x[l * n_in..(l + 1) * n_in]);
                    self.eval_lanes(xs, [&mut **b0, &mut **b1, &mut **b2, &mut **b3], lanes_work);
                } else {
                    for (l, block) in chunk.iter_mut().enumerate() {
                        self.eval(&x[l * n_in..(l + 1) * n_in], block, work);
                    }
                }
            },
        );
        Ok(())
    }
}

/// Points evaluated together by [`Tape::eval_lanes`] in batch evaluation.
const LANES: usize = 4;

/// Splits `outputs` into disjoint blocks of `n_out` values at increasing `offsets`.
fn split_blocks<'a>(
    outputs: &'a mut [f64],
    offsets: &[usize],
    n_out: usize,
) -> Result<Vec<&'a mut [f64]>, BatchError> {
    let mut blocks: Vec<&mut [f64]> = Vec::with_capacity(offsets.len());
    let mut rest = outputs;
    let mut consumed = 0;
    for (k, &offset) in offsets.iter().enumerate() {
        if offset < consumed {
            return Err(BatchError::OverlappingOutputs { point: k });
        }
        let needed = offset + n_out;
        if needed > consumed + rest.len() {
            return Err(BatchError::OutputTooShort {
                needed,
                got: consumed + rest.len(),
            });
        }
        let (_, tail) = std::mem::take(&mut rest).split_at_mut(offset - consumed);
        let (block, tail) = tail.split_at_mut(n_out);
        blocks.push(block);
        rest = tail;
        consumed = needed;
    }
    Ok(blocks)
}
