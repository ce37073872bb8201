//! The assembled NLP: compiled stage functions placed at precomputed offsets.
//!
//! Structure is computed once: every instance of a stage function knows the NLP column
//! of each of its arguments, its first constraint row, and where each of its Jacobian and
//! Hessian entries lands in the NLP's (deduplicated) triplet arrays. An evaluation gathers
//! arguments into preallocated buffers, runs the tapes and scatters the results; nothing
//! is allocated per iteration.

use std::collections::HashMap;

use brace_solvers::{EvalError, Nlp};

use super::stages::{Placement, StageFunction};
use crate::eval::{CompiledFunction, first_non_finite};

/// Marks an argument that is not a decision (the normalised time, unused blocks).
const CONSTANT: usize = usize::MAX;

/// One placement of a stage function.
struct Instance {
    /// NLP column of each argument, or [`CONSTANT`].
    cols: Vec<usize>,
    /// Value of the normalised-time argument (the last one).
    tau: f64,
    /// The mesh interval (or, for a point instance, mesh point) it is placed at: errors
    /// name it.
    k: usize,
    interval: bool,
    /// First NLP constraint row (constraints only).
    row: usize,
    /// Target in the NLP Jacobian values (or gradient index for objectives) per pattern
    /// entry, [`CONSTANT`] where the column is not a decision.
    jac_targets: Vec<usize>,
    hess_targets: Vec<usize>,
}

/// A compiled stage function with its instances and buffers.
pub(super) struct Stage {
    pub(super) label: String,
    span: Option<crate::diagnostics::Span>,
    /// Per row, where rows come from different constraints ([`StageFunction::row_spans`]).
    row_spans: Vec<crate::diagnostics::Span>,
    /// Adds into a shared row ([`StageFunction::shared_row`]) instead of owning rows.
    accumulates: bool,
    pub(super) function: CompiledFunction,
    is_objective: bool,
    instances: Vec<Instance>,
    input: Vec<f64>,
    input_lambda: Vec<f64>,
    out: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
    work: Vec<f64>,
}

impl Stage {
    fn gather(&mut self, i: usize, x: &[f64]) {
        let inst = &self.instances[i];
        for (slot, &c) in self.input.iter_mut().zip(&inst.cols) {
            *slot = if c == CONSTANT { 0.0 } else { x[c] };
        }
        if let Some(last) = self.input.last_mut() {
            *last = inst.tau;
        }
    }

    fn check(&self, what: &str, values: &[f64], i: usize) -> Result<(), EvalError> {
        match first_non_finite(values) {
            None => Ok(()),
            Some(j) => {
                let inst = &self.instances[i];
                let at = if inst.interval {
                    "interval"
                } else {
                    "mesh point"
                };
                Err(EvalError::new(format!(
                    "{what} of {} at {at} {} (entry {j}) is {}",
                    self.label, inst.k, values[j]
                )))
            }
        }
    }
}

/// The measured evaluation times of one constraint stage function.
pub struct StageTimes {
    pub label: String,
    pub span: Option<crate::diagnostics::Span>,
    /// The mesh point (or interval) of each sample.
    pub points: Vec<usize>,
    pub value_s: Vec<f64>,
    pub jacobian_s: Vec<f64>,
}

/// The worst row of one constraint of the model at a point: where a solve that did not
/// meet its constraints left them, in the model's terms.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    pub label: String,
    pub span: Option<crate::diagnostics::Span>,
    /// The mesh interval (`interval`) or mesh point of the worst instance; `None` for a
    /// row summed over the mesh.
    pub point: Option<usize>,
    pub interval: bool,
    /// The worst row of the instance, and how many rows it has.
    pub row: usize,
    pub rows: usize,
    /// `max(lower - g, g - upper)` there.
    pub amount: f64,
}

/// The transcribed problem as an [`Nlp`].
pub struct TranscribedNlp {
    pub(super) n: usize,
    pub(super) x_lower: Vec<f64>,
    pub(super) x_upper: Vec<f64>,
    pub(super) x_init: Vec<f64>,
    pub(super) g_lower: Vec<f64>,
    pub(super) g_upper: Vec<f64>,
    pub(super) variable_names: Vec<String>,
    pub(super) constraint_names: Vec<String>,
    /// Warm-start multipliers `(lambda, z_l, z_u)`, see [`super::warm`].
    pub(super) multipliers: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    stages: Vec<Stage>,
    /// The row that stages marked `shared_row` add into.
    shared_row: Option<usize>,
    jac_structure: Vec<(usize, usize)>,
    hess_structure: Vec<(usize, usize)>,
}

/// Everything about the decision vector that is not a stage function.
pub(super) struct Variables {
    pub n: usize,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub init: Vec<f64>,
    pub names: Vec<String>,
}

/// Where stage arguments come from: `(x0, u, w, x1, vars)` block offsets per placement.
pub(super) struct Blocks {
    pub nx: usize,
    pub nu: usize,
    pub nw: usize,
    pub nv: usize,
    pub intervals: usize,
    pub x: Box<dyn Fn(usize) -> usize>,
    pub u: Box<dyn Fn(usize) -> usize>,
    pub w: Box<dyn Fn(usize) -> usize>,
    pub vars: usize,
}

impl Blocks {
    /// Argument columns of an interval instance (all blocks) or a point instance (`x0` and
    /// optionally `u` of the nearest interval).
    fn columns(&self, k: usize, interval: bool, control: bool) -> Vec<usize> {
        let mut cols = Vec::new();
        let block = |cols: &mut Vec<usize>, start: Option<usize>, len: usize| {
            cols.extend((0..len).map(|i| start.map_or(CONSTANT, |s| s + i)));
        };
        let n = self.intervals;
        block(&mut cols, Some((self.x)(k)), self.nx);
        let uk = k.min(n.saturating_sub(1));
        block(&mut cols, (control && n > 0).then(|| (self.u)(uk)), self.nu);
        block(&mut cols, interval.then(|| (self.w)(k)), self.nw);
        block(&mut cols, interval.then(|| (self.x)(k + 1)), self.nx);
        block(&mut cols, Some(self.vars), self.nv);
        cols.push(CONSTANT);
        cols
    }
}

impl TranscribedNlp {
    pub(super) fn assemble(
        vars: Variables,
        blocks: &Blocks,
        functions: Vec<(StageFunction, CompiledFunction)>,
    ) -> TranscribedNlp {
        let n_intervals = blocks.intervals;
        let mut g_lower = Vec::new();
        let mut g_upper = Vec::new();
        let mut constraint_names = Vec::new();
        let mut jac_index: HashMap<(usize, usize), usize> = HashMap::new();
        let mut jac_structure = Vec::new();
        let mut hess_index: HashMap<(usize, usize), usize> = HashMap::new();
        let mut hess_structure = Vec::new();
        let mut stages = Vec::new();
        let mut shared_row = None;
        for (stage, compiled) in functions {
            let is_objective = stage.bounds.is_none();
            let placements: Vec<(usize, bool, bool)> = match &stage.placement {
                Placement::Intervals => (0..n_intervals).map(|k| (k, true, true)).collect(),
                Placement::Points(ks) => ks.iter().map(|&k| (k, false, true)).collect(),
                Placement::PointsNoControl(ks) => ks.iter().map(|&k| (k, false, false)).collect(),
            };
            let m = compiled.n_outputs();
            let jp = compiled.jacobian_pattern();
            let hp = compiled.hessian_pattern();
            let mut instances = Vec::new();
            for (k, interval, control) in placements {
                let cols = blocks.columns(k, interval, control);
                let row = match (&stage.bounds, shared_row) {
                    (Some(_), Some(row)) if stage.shared_row => row,
                    (Some((lo, hi)), _) => {
                        let row = g_lower.len();
                        g_lower.extend_from_slice(lo);
                        g_upper.extend_from_slice(hi);
                        if stage.shared_row {
                            shared_row = Some(row);
                            constraint_names
                                .push(format!("{} (summed over the mesh)", stage.label));
                        } else {
                            constraint_names.extend(
                                (0..m).map(|i| format!("{} row {i} at k = {k}", stage.label)),
                            );
                        }
                        row
                    }
                    (None, _) => g_lower.len(),
                };
                let jac_targets = jp
                    .entries()
                    .map(|(r, c)| match cols[c] {
                        CONSTANT => CONSTANT,
                        col if is_objective => col,
                        col => *jac_index.entry((row + r, col)).or_insert_with(|| {
                            jac_structure.push((row + r, col));
                            jac_structure.len() - 1
                        }),
                    })
                    .collect();
                let hess_targets = hp
                    .entries()
                    .map(|(r, c)| match (cols[r], cols[c]) {
                        (CONSTANT, _) | (_, CONSTANT) => CONSTANT,
                        (a, b) => {
                            let key = (a.max(b), a.min(b));
                            *hess_index.entry(key).or_insert_with(|| {
                                hess_structure.push(key);
                                hess_structure.len() - 1
                            })
                        }
                    })
                    .collect();
                let tau = k as f64 / n_intervals.max(1) as f64;
                instances.push(Instance {
                    cols,
                    tau,
                    k,
                    interval,
                    row,
                    jac_targets,
                    hess_targets,
                });
            }
            let n_in = compiled.n_inputs();
            stages.push(Stage {
                label: stage.label,
                span: stage.span,
                row_spans: stage.row_spans,
                accumulates: stage.shared_row,
                is_objective,
                instances,
                input: vec![0.0; n_in],
                input_lambda: vec![0.0; n_in + m],
                out: vec![0.0; m],
                jac: vec![0.0; jp.nnz()],
                hess: vec![0.0; hp.nnz()],
                work: vec![0.0; compiled.work_len()],
                function: compiled,
            });
        }
        TranscribedNlp {
            n: vars.n,
            x_lower: vars.lower,
            x_upper: vars.upper,
            x_init: vars.init,
            g_lower,
            g_upper,
            variable_names: vars.names,
            constraint_names,
            multipliers: None,
            stages,
            shared_row,
            jac_structure,
            hess_structure,
        }
    }

    /// Times every evaluation of the constraint functions and their Jacobians at `x`,
    /// `reps` times each, one instance at a time on this thread (the paper's Table III):
    /// per stage, the seconds of each (rep, instance) with the instance's mesh point.
    pub fn time_constraint_evaluations(&mut self, x: &[f64], reps: usize) -> Vec<StageTimes> {
        let mut out = Vec::new();
        for s in self.stages.iter_mut().filter(|s| !s.is_objective) {
            let mut times = StageTimes {
                label: s.label.clone(),
                span: s.span,
                points: Vec::new(),
                value_s: Vec::new(),
                jacobian_s: Vec::new(),
            };
            // Machine code made now (not meanwhile in the background: the samples would
            // mix interpreted and native runs), and one evaluation of each instance first,
            // so that caches are warm.
            s.function.value_tape().prepare_native();
            s.function.jacobian_tape().prepare_native();
            for i in 0..s.instances.len() {
                s.gather(i, x);
                s.function.value(&s.input, &mut s.out, &mut s.work);
                s.function.jacobian(&s.input, &mut s.jac, &mut s.work);
            }
            for _ in 0..reps {
                for i in 0..s.instances.len() {
                    s.gather(i, x);
                    let started = std::time::Instant::now();
                    s.function.value(&s.input, &mut s.out, &mut s.work);
                    let value = started.elapsed().as_secs_f64();
                    let started = std::time::Instant::now();
                    s.function.jacobian(&s.input, &mut s.jac, &mut s.work);
                    times.jacobian_s.push(started.elapsed().as_secs_f64());
                    times.value_s.push(value);
                    times.points.push(s.instances[i].k);
                }
            }
            out.push(times);
        }
        out
    }

    /// Per constraint of the model, its worst row at the constraint values `g` if it is
    /// off its bounds by more than `tol`; the largest first (a value that is not finite
    /// counts as infinitely far).
    pub fn violations(&self, g: &[f64], tol: f64) -> Vec<Violation> {
        let off = |row: usize| {
            let v = g.get(row).copied().unwrap_or(f64::NAN);
            let amount = (self.g_lower[row] - v).max(v - self.g_upper[row]);
            if amount.is_nan() {
                f64::INFINITY
            } else {
                amount
            }
        };
        let mut out: Vec<Violation> = Vec::new();
        for s in self.stages.iter().filter(|s| !s.is_objective) {
            let rows = if s.accumulates { 1 } else { s.out.len() };
            // the worst row of each constraint (a robust block's rows come from several),
            // keyed by the constraint's source
            let mut worst: Vec<(Option<crate::diagnostics::Span>, Violation)> = Vec::new();
            for inst in &s.instances {
                for r in 0..rows {
                    let amount = off(inst.row + r);
                    if amount <= tol {
                        continue;
                    }
                    let key = s.row_spans.get(r).copied();
                    let slot = worst.iter().position(|(k, _)| *k == key);
                    if slot.is_some_and(|i| amount <= worst[i].1.amount) {
                        continue;
                    }
                    let v = Violation {
                        label: s.label.clone(),
                        span: key.or(s.span),
                        point: (!s.accumulates).then_some(inst.k),
                        interval: inst.interval,
                        row: r,
                        rows,
                        amount,
                    };
                    match slot {
                        Some(i) => worst[i].1 = v,
                        None => worst.push((key, v)),
                    }
                }
                if s.accumulates {
                    break;
                }
            }
            out.extend(worst.into_iter().map(|(_, v)| v));
        }
        out.sort_by(|a, b| b.amount.total_cmp(&a.amount));
        out
    }

    /// The row of a first objective held in a lexicographic second stage.
    pub fn shared_row(&self) -> Option<usize> {
        self.shared_row
    }

    /// The compiled stage functions (name, inputs, outputs, instances).
    pub fn stage_summary(&self) -> Vec<(String, usize, usize, usize)> {
        self.stages
            .iter()
            .map(|s| {
                (
                    s.label.clone(),
                    s.function.n_inputs(),
                    s.function.n_outputs(),
                    s.instances.len(),
                )
            })
            .collect()
    }
}

impl Nlp for TranscribedNlp {
    fn num_variables(&self) -> usize {
        self.n
    }

    fn num_constraints(&self) -> usize {
        self.g_lower.len()
    }

    fn variable_bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        x_l.copy_from_slice(&self.x_lower);
        x_u.copy_from_slice(&self.x_upper);
    }

    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        g_l.copy_from_slice(&self.g_lower);
        g_u.copy_from_slice(&self.g_upper);
    }

    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x_init);
    }

    fn initial_multipliers(&self, lambda: &mut [f64], z_l: &mut [f64], z_u: &mut [f64]) -> bool {
        match &self.multipliers {
            Some((l, zl, zu)) => {
                lambda.copy_from_slice(l);
                z_l.copy_from_slice(zl);
                z_u.copy_from_slice(zu);
                true
            }
            None => false,
        }
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let mut total = 0.0;
        for s in self.stages.iter_mut().filter(|s| s.is_objective) {
            for i in 0..s.instances.len() {
                s.gather(i, x);
                s.function.value(&s.input, &mut s.out, &mut s.work);
                s.check("the value", &s.out, i)?;
                total += s.out[0];
            }
        }
        Ok(total)
    }

    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        grad.fill(0.0);
        for s in self.stages.iter_mut().filter(|s| s.is_objective) {
            for i in 0..s.instances.len() {
                s.gather(i, x);
                s.function.jacobian(&s.input, &mut s.jac, &mut s.work);
                s.check("the gradient", &s.jac, i)?;
                for (&t, &v) in s.instances[i].jac_targets.iter().zip(&s.jac) {
                    if t != CONSTANT {
                        grad[t] += v;
                    }
                }
            }
        }
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        if let Some(row) = self.shared_row {
            g[row] = 0.0;
        }
        for s in self.stages.iter_mut().filter(|s| !s.is_objective) {
            for i in 0..s.instances.len() {
                s.gather(i, x);
                s.function.value(&s.input, &mut s.out, &mut s.work);
                s.check("a constraint", &s.out, i)?;
                let row = s.instances[i].row;
                if s.accumulates {
                    g[row] += s.out[0];
                } else {
                    g[row..row + s.out.len()].copy_from_slice(&s.out);
                }
            }
        }
        Ok(())
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.jac_structure.clone()
    }

    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        values.fill(0.0);
        for s in self.stages.iter_mut().filter(|s| !s.is_objective) {
            for i in 0..s.instances.len() {
                s.gather(i, x);
                s.function.jacobian(&s.input, &mut s.jac, &mut s.work);
                s.check("the Jacobian", &s.jac, i)?;
                for (&t, &v) in s.instances[i].jac_targets.iter().zip(&s.jac) {
                    if t != CONSTANT {
                        values[t] += v;
                    }
                }
            }
        }
        Ok(())
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.hess_structure.clone()
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        values.fill(0.0);
        for s in self.stages.iter_mut() {
            let n_in = s.input.len();
            for i in 0..s.instances.len() {
                s.gather(i, x);
                s.input_lambda[..n_in].copy_from_slice(&s.input);
                if s.is_objective {
                    s.input_lambda[n_in] = sigma;
                } else {
                    let row = s.instances[i].row;
                    let m = s.out.len();
                    s.input_lambda[n_in..].copy_from_slice(&lambda[row..row + m]);
                }
                s.function
                    .hessian(&s.input_lambda, &mut s.hess, &mut s.work);
                s.check("the Hessian", &s.hess, i)?;
                for (&t, &v) in s.instances[i].hess_targets.iter().zip(&s.hess) {
                    if t != CONSTANT {
                        values[t] += v;
                    }
                }
            }
        }
        Ok(())
    }

    fn variable_name(&self, i: usize) -> String {
        self.variable_names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("x[{i}]"))
    }

    fn constraint_name(&self, j: usize) -> String {
        self.constraint_names
            .get(j)
            .cloned()
            .unwrap_or_else(|| format!("g[{j}]"))
    }
}
