//! `brace suf`: an independent check of a robust block's robust counterpart.
//!
//! At every interval's start k = 0..N-1 (where a block's rows hold), with every nominal
//! value fixed (from a solution, or the file's initial guess), the check computes
//! - `suf_affine`: the largest radius an affine recourse `delta = D(K) f` can reject,
//!   an exact second-order cone program in `(r, Gbar = r K)` ([`socp`]);
//! - `suf_lp`: an upper estimate of the true SUF, the recourse responding to `f` in any
//!   way it can, by one LP per direction of the unit set ([`lp`], [`directions`]);
//! - the block's radius there, whatever its kind.
//!
//! It shares no code with the counterpart (`transcribe::robust`): the rows come from
//! their own traced functions, evaluated as exact affine maps with forward-mode AD
//! ([`rows`]), and the programs are solved by clarabel, not by the NLP solver. The
//! tolerances are documented in docs/robust.md, section "brace suf: the independent
//! check".

pub mod conic;
pub mod directions;
pub mod lp;
pub mod nominal;
pub mod rows;
pub mod socp;

use std::fmt;
use std::time::Instant;

use crate::check::ir::{Model, Uses};
use crate::check::sets::UnitSet;
use crate::diagnostics::Diagnostic;
use nominal::{Nominal, PointValues};
use rows::{Block, Mention, PointRows};
use socp::{CoefficientRow, Coefficients};

/// Why the check could not be made.
#[derive(Debug)]
pub enum SufError {
    /// The problem has no robust block.
    NoRobustBlock,
    /// `--block` names no block.
    NoSuchBlock { index: usize, count: usize },
    /// The model cannot be lowered (points at the source).
    Model(Box<Diagnostic>),
    /// The solution does not fit the problem.
    Solution(String),
    /// The check cannot handle this block or point.
    Unsupported(String),
    /// clarabel failed.
    Solver(String),
}

impl fmt::Display for SufError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SufError::NoRobustBlock => f.write_str(
                "the problem has no robust block: `brace suf` checks the robust counterpart of a `robust for` block",
            ),
            SufError::NoSuchBlock { index, count } => write!(
                f,
                "there is no robust block {index}: the problem has {count} (numbered from 0)"
            ),
            SufError::Model(d) => f.write_str(&d.message),
            SufError::Solution(m) => write!(f, "the solution does not fit the problem: {m}"),
            SufError::Unsupported(m) => write!(f, "cannot check this block: {m}"),
            SufError::Solver(m) => write!(f, "the conic solver failed: {m}"),
        }
    }
}

/// Settings of the check.
#[derive(Debug, Clone)]
pub struct Options {
    /// The block to check.
    pub block: usize,
    /// Sampled directions on the sphere for ball and ellipsoid sets (the ± axes, the
    /// SOCP's worst cases and a local refinement come on top).
    pub directions: usize,
    /// Skip the LP of a direction whose affine lower bound already reaches the smallest
    /// `alpha` found (it cannot lower it); `false` solves every direction's LP.
    pub prune: bool,
    /// Search the LP bound `suf_lp`; `false` solves the affine program only (the gains
    /// and `suf_affine`, e.g. to start a robust solve) and reports `suf_lp` as NaN.
    pub lp: bool,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            block: 0,
            directions: 1000,
            prune: true,
            lp: true,
        }
    }
}

/// The result at one interval.
#[derive(Debug, Clone)]
pub struct PointReport {
    pub k: usize,
    pub t: f64,
    /// The block's radius at the point; `None` when the solution lacks its decisions.
    pub radius: Option<f64>,
    pub suf_affine: f64,
    pub suf_lp: f64,
    /// Per gain of the block: K = Gbar / r at the SOCP's optimum (row-major), `None`
    /// where r is 0 or unbounded.
    pub gains: Vec<Option<Vec<f64>>>,
    /// How far the radius may exceed `suf_affine`, and `suf_affine` exceed `suf_lp`,
    /// before the check fails.
    pub tol_radius: f64,
    pub tol_lp: f64,
    /// A nominal row violated beyond the nominal tolerance (then both SUFs are 0): its
    /// description and value.
    pub nominal_violation: Option<(String, f64)>,
    /// LPs solved for `suf_lp`, and directions considered (a direction whose affine
    /// lower bound already exceeds the smallest `alpha` found needs no LP).
    pub lps: usize,
    pub directions: usize,
    /// The direction χ of the smallest `alpha(χ)`.
    pub worst_direction: Vec<f64>,
    /// clarabel reached only its reduced accuracy somewhere at this point.
    pub reduced_accuracy: bool,
}

impl PointReport {
    /// `suf_lp / suf_affine` (NaN when both are 0 or infinite).
    pub fn lp_ratio(&self) -> f64 {
        self.suf_lp / self.suf_affine
    }

    /// Why this point fails the check, if it does (an optimised radius above
    /// `suf_affine`, or `suf_affine` above `suf_lp`, beyond the tolerances).
    pub fn failures(&self, optimised: bool) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(r) = self.radius
            && optimised
            && r > self.suf_affine + self.tol_radius
        {
            out.push(format!(
                "k = {}: the radius {r:.9e} exceeds suf_affine {:.9e} by {:.3e} (tolerance {:.3e})",
                self.k,
                self.suf_affine,
                r - self.suf_affine,
                self.tol_radius
            ));
        }
        if self.suf_affine > self.suf_lp + self.tol_lp {
            out.push(format!(
                "k = {}: suf_affine {:.9e} exceeds suf_lp {:.9e} by {:.3e} (tolerance {:.3e})",
                self.k,
                self.suf_affine,
                self.suf_lp,
                self.suf_affine - self.suf_lp,
                self.tol_lp
            ));
        }
        out
    }
}

/// The check of one block.
#[derive(Debug, Clone)]
pub struct Report {
    pub block: usize,
    /// The set's name (`ball`, `box`, ...).
    pub set: &'static str,
    /// The radius depends on decisions (it was optimised).
    pub optimised: bool,
    /// The gains' names and shapes (rows, cols), in the order of [`PointReport::gains`].
    pub gains: Vec<(String, usize, usize)>,
    pub points: Vec<PointReport>,
    /// The constraint violation the nominal values carry.
    pub violation: f64,
    /// Whether the LP bound is exact (vertices, the segment's end) or sampled.
    pub lp_exact: bool,
    pub seconds: f64,
}

impl Report {
    pub fn failures(&self) -> Vec<String> {
        self.points
            .iter()
            .flat_map(|p| p.failures(self.optimised))
            .collect()
    }
}

fn sides(c: &crate::check::ir::Constraint) -> Vec<&crate::check::ir::Expr> {
    match &c.kind {
        crate::check::ir::ConstraintKind::Compare { lhs, rhs, .. } => vec![lhs, rhs],
        crate::check::ir::ConstraintKind::Between { lower, body, upper } => {
            vec![lower, body, upper]
        }
    }
}

/// The names of the decisions whose values block `index` needs from a solution: those
/// its rows, its recourse and (with `der`) the dynamics mention; its gains and the
/// radius's own decisions are not needed.
pub fn required_names(model: &Model, index: usize) -> Vec<String> {
    let Some(block) = model.robust.get(index) else {
        return Vec::new();
    };
    let mut found = Vec::new();
    for c in &block.constraints {
        for e in sides(c) {
            rows::mentioned(model, e, &mut found);
        }
    }
    for rc in &block.recourse {
        rows::mentioned(model, &rc.delta, &mut found);
    }
    let uses_der = block.constraints.iter().any(|c| c.uses.has(Uses::DER));
    if uses_der {
        for eq in &model.dynamics {
            rows::mentioned(model, &eq.lhs, &mut found);
            rows::mentioned(model, &eq.rhs, &mut found);
        }
    }
    let gain = |m: &Mention| {
        block.gains.iter().any(|g| match (g, m) {
            (crate::check::ir::DecisionId::Control(id), Mention::Control(c)) => id.0 == *c,
            (crate::check::ir::DecisionId::Var(id), Mention::Var(v)) => id.0 == *v,
            _ => false,
        })
    };
    let mut names: Vec<String> = found
        .iter()
        .filter(|m| !gain(m))
        .map(|m| match *m {
            Mention::State(i) => model.states[i].name.clone(),
            Mention::Control(i) => model.controls[i].name.clone(),
            Mention::Var(i) => model.vars[i].name.clone(),
        })
        .collect();
    names.sort();
    names.dedup();
    names
}

/// The tolerance of the nominal rows: `10 v + 1e-8` with `v` the constraint violation
/// the nominal values carry (the NLP holds each of these rows to `v`; the factor 10
/// covers a block's dynamics equation written at another scale than the dynamics).
pub fn nominal_tolerance(violation: f64) -> f64 {
    10.0 * violation + 1e-8
}

/// The solver's share of the tolerances: `1e-6 (1 + value)` (clarabel's gaps are 1e-10).
pub fn solver_tolerance(value: f64) -> f64 {
    if value.is_finite() {
        1e-6 * (1.0 + value.abs())
    } else {
        0.0
    }
}

/// `FILE:LINE: constraint C of the block, entry E, side` for messages.
fn describe_row(block: &Block, i: usize, sources: &crate::diagnostics::SourceMap) -> String {
    let info = &block.rows[i];
    let (line, _) = sources.line_col(info.span);
    let file = sources
        .get(info.span.file)
        .map_or("<input>", |f| f.name.as_str());
    let side = match info.side {
        rows::Side::Equation => "equation",
        rows::Side::AtMost => "inequality",
        rows::Side::Lower => "lower side",
        rows::Side::Upper => "upper side",
    };
    format!(
        "{file}:{line}: constraint {} of the block, entry {}, {side}",
        info.constraint, info.entry
    )
}

/// Checks block `options.block` of `model` at the nominal values.
pub fn check(
    model: &Model,
    nominal: &Nominal,
    sources: &crate::diagnostics::SourceMap,
    options: &Options,
) -> Result<Report, SufError> {
    let started = Instant::now();
    if model.robust.is_empty() {
        return Err(SufError::NoRobustBlock);
    }
    let Some(robust) = model.robust.get(options.block) else {
        return Err(SufError::NoSuchBlock {
            index: options.block,
            count: model.robust.len(),
        });
    };
    let block = Block::new(model, options.block)?;
    let unit = robust.set.def.unit;
    let nphi = robust.set.embedding.shape.cols;
    let lp_exact = match unit {
        UnitSet::Cube => {
            if nphi > directions::MAX_VERTEX_DIMENSION {
                return Err(SufError::Unsupported(format!(
                    "a box of {nphi} entries has 2^{nphi} vertices; the LP bound enumerates them and stops at {} entries",
                    directions::MAX_VERTEX_DIMENSION
                )));
            }
            true
        }
        UnitSet::Interval => true,
        UnitSet::Ball => nphi <= 1,
    };
    let mut points = Vec::with_capacity(nominal.points.len());
    for (k, p) in nominal.points.iter().enumerate() {
        points.push(check_point(&block, nominal, sources, options, k, p)?);
    }
    Ok(Report {
        block: options.block,
        set: robust.set.def.name,
        optimised: robust.scaled,
        gains: block
            .gains
            .iter()
            .map(|g| (g.name.clone(), g.shape.rows, g.shape.cols))
            .collect(),
        points,
        violation: nominal.violation(),
        lp_exact,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Entry-wise product `E' v` for `v` of nf entries (E is nf x nφ, row-major).
fn through_embedding(e: &crate::check::ir::Value, v: &[f64]) -> Vec<f64> {
    let nphi = e.shape.cols;
    (0..nphi)
        .map(|m| {
            v.iter()
                .enumerate()
                .map(|(l, x)| x * e.data[l * nphi + m])
                .sum()
        })
        .collect()
}

/// The check at interval `k`, whose nominal values are `p`.
fn check_point(
    block: &Block,
    nominal: &Nominal,
    sources: &crate::diagnostics::SourceMap,
    options: &Options,
    k: usize,
    p: &PointValues,
) -> Result<PointReport, SufError> {
    let robust = block.block;
    let e = &robust.set.embedding;
    let unit = robust.set.def.unit;
    let nphi = e.shape.cols;
    let pr: PointRows = block.evaluate(p)?;
    let violation = nominal.violation();
    let tol_nominal = nominal_tolerance(violation);
    let not_finite = |what: String| {
        let missing = if nominal.missing.is_empty() {
            String::new()
        } else {
            format!(
                " (the solution has no values for {})",
                nominal
                    .missing
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        SufError::Solution(format!("{what} is not a finite number at k = {k}{missing}"))
    };
    let ng = block.gain_entries.len();
    let mut coefficient_rows = Vec::new();
    let mut free_rows = Vec::new();
    let mut nominal_violation: Option<(String, f64)> = None;
    for i in 0..pr.a.len() {
        let equation = block.rows[i].is_equation();
        let a = pr.a[i];
        if a == f64::NEG_INFINITY && !equation {
            continue; // an infinite bound: holds whatever the disturbance
        }
        let finite = pr.b[i].iter().chain(&pr.c[i]).all(|v| v.is_finite());
        if a.is_nan() || !finite || (equation && a.is_infinite()) {
            return Err(not_finite(describe_row(block, i, sources)));
        }
        let excess = if equation { a.abs() } else { a };
        if excess > tol_nominal && nominal_violation.as_ref().is_none_or(|(_, v)| excess > *v) {
            nominal_violation = Some((describe_row(block, i, sources), excess));
        }
        let a_clamped = if equation { 0.0 } else { a.min(0.0) };
        // p_i = E'(C_i + B_i D0)', q_ij = E' (B_i D_j)'.
        let mut through = pr.c[i].clone();
        for (d, &bd) in pr.b[i].iter().enumerate() {
            if bd != 0.0 {
                for (l, t) in through.iter_mut().enumerate() {
                    *t += bd * pr.d0[d][l];
                }
            }
        }
        let p_i = through_embedding(e, &through);
        let mut q_i = Vec::new();
        for j in 0..ng {
            let mut bd = vec![0.0; block.nf];
            let mut any = false;
            for (d, &b) in pr.b[i].iter().enumerate() {
                if b != 0.0 {
                    for (l, t) in bd.iter_mut().enumerate() {
                        let v = b * pr.dj[j][d][l];
                        if v != 0.0 {
                            any = true;
                        }
                        *t += v;
                    }
                }
            }
            if any {
                let q = through_embedding(e, &bd);
                if q.iter().any(|v| *v != 0.0) {
                    q_i.push((j, q));
                }
            }
        }
        let depends = p_i.iter().any(|v| *v != 0.0) || !q_i.is_empty();
        let g_i = through_embedding(e, &pr.c[i]);
        let touches = depends || pr.b[i].iter().any(|v| *v != 0.0);
        if touches {
            free_rows.push((equation, a_clamped, g_i, pr.b[i].clone()));
        }
        if depends {
            coefficient_rows.push(CoefficientRow {
                row: i,
                equation,
                a: a_clamped,
                p: p_i,
                q: q_i,
            });
        }
    }
    let radius = pr.radius.is_finite().then_some(pr.radius);
    let nothing = |nominal_violation| PointReport {
        k,
        t: p.t,
        radius,
        suf_affine: 0.0,
        suf_lp: 0.0,
        gains: block.gains.iter().map(|_| None).collect(),
        tol_radius: solver_tolerance(0.0),
        tol_lp: solver_tolerance(0.0),
        nominal_violation,
        lps: 0,
        directions: 0,
        worst_direction: Vec::new(),
        reduced_accuracy: false,
    };
    if nominal_violation.is_some() {
        return Ok(nothing(nominal_violation));
    }
    let coefficients = Coefficients {
        nphi,
        ng,
        rows: coefficient_rows,
    };
    let affine = socp::solve(&coefficients, unit)
        .map_err(|m| SufError::Solver(format!("k = {k}, the affine program: {m}")))?;
    let reduced = affine.reduced;
    // The LP: delta free when the gains span every matrix, else the recourse's structure.
    let full = spans_every_matrix(&pr, block.nd, block.nf);
    let lp = if full {
        lp::Lp::Free {
            rows: free_rows,
            nd: block.nd,
        }
    } else {
        lp::Lp::Structured(&coefficients)
    };
    let search = if affine.radius.is_infinite() || !options.lp {
        // suf_lp >= suf_affine: nothing to search.
        lp::Search::unbounded()
    } else {
        let k_affine: Vec<f64> = affine
            .gbar
            .iter()
            .map(|g| {
                if affine.radius > 0.0 {
                    g / affine.radius
                } else {
                    0.0
                }
            })
            .collect();
        let bounds = if options.prune && affine.radius > 0.0 {
            affine_bound_rows(&pr, block, e, &k_affine)
        } else {
            None
        };
        let mut search = lp::Search::new(&lp, bounds);
        lp_directions(&mut search, unit, nphi, options.directions, &affine.worst)
            .map_err(|m| SufError::Solver(format!("k = {k}, {m}")))?;
        search
    };
    let (suf_lp, worst_direction) = match options.lp {
        true => search.best(),
        false => (f64::NAN, Vec::new()),
    };
    let r = affine.radius;
    let gains = block
        .gains
        .iter()
        .map(|g| {
            (r > 0.0 && r.is_finite()).then(|| {
                (0..g.shape.len())
                    .map(|i| affine.gbar[g.first + i] / r)
                    .collect()
            })
        })
        .collect();
    Ok(PointReport {
        k,
        t: p.t,
        radius,
        suf_affine: r,
        suf_lp,
        gains,
        tol_radius: solver_tolerance(r) + violation * affine.dual_sum,
        tol_lp: solver_tolerance(suf_lp.min(r.max(0.0))),
        nominal_violation: None,
        lps: search.lps,
        directions: search.considered,
        worst_direction,
        reduced_accuracy: reduced,
    })
}

/// The affine policy of gains `k` along each inequality row: `(-a_i, E'(C_i + B_i D(K))')`
/// from the rows themselves, or `None` when K misses an equation (its coefficient
/// vector is not 0 to 1e-8 of its terms' size), so it is no recourse to bound with.
fn affine_bound_rows(
    pr: &PointRows,
    block: &Block,
    e: &crate::check::ir::Value,
    k: &[f64],
) -> Option<Vec<(f64, Vec<f64>)>> {
    let (nd, nf) = (block.nd, block.nf);
    // D(K) = D0 + sum_j K_j D_j.
    let mut d = pr.d0.clone();
    for (j, &kj) in k.iter().enumerate() {
        if kj != 0.0 {
            for (row, dj) in d.iter_mut().zip(&pr.dj[j]) {
                for (x, y) in row.iter_mut().zip(dj) {
                    *x += kj * y;
                }
            }
        }
    }
    let mut out = Vec::new();
    for i in 0..pr.a.len() {
        let a = pr.a[i];
        let equation = block.rows[i].is_equation();
        if !equation && a == f64::NEG_INFINITY {
            continue;
        }
        let mut total = pr.c[i].clone();
        let mut size: Vec<f64> = pr.c[i].iter().map(|x| x.abs()).collect();
        for (m, &b) in pr.b[i].iter().enumerate().take(nd) {
            if b != 0.0 {
                for l in 0..nf {
                    total[l] += b * d[m][l];
                    size[l] += (b * d[m][l]).abs();
                }
            }
        }
        let w = through_embedding(e, &total);
        if equation {
            let scale = through_embedding(e, &size)
                .iter()
                .fold(1.0f64, |m, x| m.max(x.abs()));
            if w.iter().any(|x| x.abs() > 1e-8 * scale) {
                return None;
            }
        } else {
            out.push((-a.min(0.0), w));
        }
    }
    Some(out)
}

/// Runs the LP bound's directions through `search`: the cube's vertices, the interval's
/// end, or for a ball the sphere's samples, the ± axes and the SOCP's worst cases, best
/// first by their affine lower bound, then a pattern search around the best three.
fn lp_directions(
    search: &mut lp::Search,
    unit: UnitSet,
    nphi: usize,
    count: usize,
    worst: &[Vec<f64>],
) -> Result<(), String> {
    let candidates = match unit {
        UnitSet::Cube => directions::vertices(nphi).unwrap_or_default(),
        UnitSet::Interval => vec![vec![1.0; nphi]],
        UnitSet::Ball => {
            let mut c = directions::sphere(nphi, count);
            c.extend(worst.iter().cloned());
            c
        }
    };
    let mut ordered: Vec<(f64, Vec<f64>)> = candidates
        .into_iter()
        .map(|chi| (search.lower_bound(&chi), chi))
        .collect();
    ordered.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut evaluated: Vec<(f64, Vec<f64>)> = Vec::new();
    for (_, chi) in ordered {
        if let Some(v) = search.try_direction(&chi)? {
            evaluated.push((v, chi));
        }
    }
    if unit != UnitSet::Ball || nphi < 2 {
        return Ok(());
    }
    evaluated.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (mut value, mut chi) in evaluated.into_iter().take(3) {
        if !value.is_finite() {
            continue;
        }
        let mut step = directions::spacing(nphi, count);
        while step > 1e-7 {
            let mut improved = false;
            for t in directions::tangents(&chi) {
                for s in [step, -step] {
                    let Some(c) = directions::moved(&chi, &t, s) else {
                        continue;
                    };
                    if let Some(v) = search.try_direction(&c)?
                        && v < value
                    {
                        value = v;
                        chi = c;
                        improved = true;
                    }
                }
            }
            if !improved {
                step *= 0.5;
            }
        }
    }
    Ok(())
}

/// Whether the gains' matrices `D_j` (nd x nf) span every nd x nf matrix, so that any
/// delta is `D(K) f` for some K when f is not 0.
fn spans_every_matrix(pr: &PointRows, nd: usize, nf: usize) -> bool {
    let dim = nd * nf;
    if dim == 0 {
        return true;
    }
    if pr.dj.len() < dim {
        return false;
    }
    let m = nalgebra::DMatrix::from_fn(dim, pr.dj.len(), |r, j| pr.dj[j][r / nf][r % nf]);
    let sv = m.singular_values();
    let largest = sv.iter().fold(0.0f64, |a, &b| a.max(b));
    let rank = sv.iter().filter(|&&s| s > 1e-10 * largest).count();
    largest > 0.0 && rank == dim
}
