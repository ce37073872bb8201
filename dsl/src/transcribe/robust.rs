//! The robust counterpart of a robust block, derived by the compiler (docs/robust.md).
//!
//! A block's rows are lowered with the disturbance written through the set's unit
//! parameter, `f = r E φ`, and with the recourse `u += delta` substituted. Each row is
//! then affine in φ (checked by the checker, asserted here on the graph):
//! `g(φ) = a + ĉ'φ` with `a` the nominal row (φ = 0) and `ĉ = r E' c` the scaled
//! coefficients, computed as exact derivatives in φ (forward sweeps in the same graph).
//! When the radius is a decision the gains' entries hold `Kbar = r K` and the recourse is
//! lowered with `E φ` in place of `f`, so `ĉ` is linear in `Kbar` and `r`, never bilinear
//! (eq. 26-28). Then, for every φ of the unit set:
//! - an equation holds iff every coefficient vanishes (`ĉ_j = 0`) and its nominal part
//!   holds; an equation with `der` is the dynamics under the disturbance, whose nominal
//!   part must already be a dynamics row, so only its coefficients are emitted;
//! - an inequality `g <= 0` holds iff `a + sigma(ĉ) <= 0`, sigma the unit set's support
//!   function: a smoothed norm for a ball, auxiliaries `t >= abs(ĉ)` for a cube, the two
//!   end points for an interval.
//!
//! The block is one stage function on the intervals, traced once whatever the mesh: on
//! interval k its rows hold at the state of mesh point k with the interval's controls
//! (mesh point k + 1 for backward Euler, whose dynamics hold there).

use super::layout::Layout;
use super::lower::{LowerResult, Lowerer, Point, Val};
use super::stages::{
    Args, Builder, Dynamics, Placement, StageFunction, broadcast, difference, error,
};
use crate::ad::symbolic::ForwardSweep;
use crate::check::ir::{
    BinOp, Constraint, ConstraintKind, ControlId, DecisionId, ExprKind, Integrator, Model, RelOp,
    RobustBlock, Uses,
};
use crate::check::sets::UnitSet;
use crate::graph::{Function, NodeId, Sym, with_active_graph};

/// A block's counterpart at one interval: rows with their bounds, and the gains solved
/// from their coefficient equations with their entries' values (in the NLP's units: r K
/// when scaled).
struct Counterpart {
    rows: Vec<(Sym, f64, f64)>,
    /// Gains whose NLP entries are (partly) fixed and whose values are computed.
    derived: Vec<DerivedGain>,
    families: Vec<Family>,
}

/// A gain computed by the counterpart: eliminated (every entry fixed, solved from its
/// coefficient equations), or reduced (K = G E+ with G = K E in its first nphi columns,
/// the other columns fixed: a set with fewer parameters than f has entries sees only K E).
struct DerivedGain {
    control: ControlId,
    /// The values of all entries, in the NLP's units (r K when scaled).
    values: Vec<Sym>,
    /// Which entries are fixed in the NLP.
    fixed: Vec<bool>,
}

/// What a family of the counterpart's rows is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FamilyKind {
    /// The disturbance's coefficients of an equation, = 0.
    CoefficientEquations,
    /// An equation at f = 0.
    NominalEquation,
    /// `a + sqrt(norm(c)^2 + eps^2) <= 0` (ball, ellipsoid), or `a <= 0` where the row
    /// has no disturbance term.
    SmoothedNorm,
    /// `t_j >= c_j` and `t_j >= -c_j` for the cube's auxiliaries.
    AuxiliaryBounds,
    /// `a + sum(t) <= 0` (box).
    AuxiliarySum,
    /// `a <= 0` and `a + c <= 0` (segment: the push's two ends).
    EndPoints,
    /// A decision radius is >= 0 (eq. 32).
    RadiusNonnegative,
}

impl FamilyKind {
    pub fn describe(self) -> &'static str {
        match self {
            FamilyKind::CoefficientEquations => {
                "coefficient equations (the disturbance's terms vanish)"
            }
            FamilyKind::NominalEquation => "nominal equation (f = 0)",
            FamilyKind::SmoothedNorm => "a + sqrt(norm(c)^2 + eps^2) <= 0",
            FamilyKind::AuxiliaryBounds => "t >= c and t >= -c (box auxiliaries)",
            FamilyKind::AuxiliarySum => "a + sum(t) <= 0",
            FamilyKind::EndPoints => "a <= 0 and a + c <= 0 (both ends of the segment)",
            FamilyKind::RadiusNonnegative => "radius >= 0",
        }
    }
}

/// A family of rows from one constraint of a block (`None`: from the set).
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    pub constraint: Option<usize>,
    pub kind: FamilyKind,
    /// Rows per interval.
    pub rows: usize,
}

/// The counterpart of one block as `brace check` and `brace inspect --robust` report it.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockReport {
    pub rows_per_interval: usize,
    pub families: Vec<Family>,
    pub eliminated: Vec<ControlId>,
    /// Gains kept as K E (segment, an ellipsoid with fewer columns than rows).
    pub reduced: Vec<ControlId>,
    /// NLP entries per interval that derived gains fix.
    pub fixed_entries: usize,
    /// Auxiliary unknowns per interval (box sets).
    pub auxiliaries: usize,
}

fn eliminated_of(derived: &[DerivedGain]) -> Vec<ControlId> {
    derived
        .iter()
        .filter(|d| d.fixed.iter().all(|&f| f))
        .map(|d| d.control)
        .collect()
}

fn reduced_of(derived: &[DerivedGain]) -> Vec<ControlId> {
    derived
        .iter()
        .filter(|d| !d.fixed.iter().all(|&f| f))
        .map(|d| d.control)
        .collect()
}

/// `(E' E)^-1 E'` (nphi x nf, row-major) of a full-column-rank `E` (nf x nphi).
fn pseudo_inverse(e: &crate::check::ir::Value) -> Option<Vec<f64>> {
    let (nf, nphi) = (e.shape.rows, e.shape.cols);
    let m = nalgebra::DMatrix::from_row_slice(nf, nphi, &e.data);
    let inverse = (m.transpose() * &m).try_inverse()?;
    let p = inverse * m.transpose();
    Some(
        (0..nphi)
            .flat_map(|i| (0..nf).map(move |j| (i, j)))
            .map(|(i, j)| p[(i, j)])
            .collect(),
    )
}

/// The counterparts of every robust block of `model`, traced but not differentiated.
pub fn describe(model: &Model, options: &super::Options) -> LowerResult<Vec<BlockReport>> {
    let mut builder = Builder::new(model)?;
    builder.robust_eps = options.robust_eps;
    let mut reports = Vec::new();
    for (b, block) in model.robust.iter().enumerate() {
        builder.check_disturbed_dynamics(block)?;
        let mut report = None;
        builder.trace(&format!("robust{b}"), |a| {
            let c =
                builder.counterpart(block, a, builder.robust_aux[b], options.eliminate_gains)?;
            report = Some(BlockReport {
                rows_per_interval: c.rows.len(),
                families: c.families,
                eliminated: eliminated_of(&c.derived),
                reduced: reduced_of(&c.derived),
                fixed_entries: c
                    .derived
                    .iter()
                    .map(|d| d.fixed.iter().filter(|&&f| f).count())
                    .sum(),
                auxiliaries: auxiliaries(block),
            });
            Ok(c.rows.into_iter().map(|(v, _, _)| v).collect())
        })?;
        reports.extend(report);
    }
    Ok(reports)
}

/// One row of a block before the counterpart: `value <= 0`, or `value == 0`.
struct Row {
    value: Sym,
    equation: bool,
    /// The row comes from an equation with `der` (the disturbed dynamics).
    dynamics: bool,
}

/// The interval unknowns a block adds: for a cube, one auxiliary per inequality row and
/// entry of φ.
pub fn auxiliaries(block: &RobustBlock) -> usize {
    match block.set.def.unit {
        UnitSet::Cube => inequality_rows(block) * block.set.embedding.shape.cols,
        UnitSet::Ball | UnitSet::Interval => 0,
    }
}

/// One-sided inequality rows of a block (a two-sided row counts twice).
fn inequality_rows(block: &RobustBlock) -> usize {
    block
        .constraints
        .iter()
        .map(|c| match &c.kind {
            ConstraintKind::Compare { op: RelOp::Eq, .. } => 0,
            ConstraintKind::Compare { .. } => c.rows,
            ConstraintKind::Between { .. } => 2 * c.rows,
        })
        .sum()
}

/// The rows of one constraint at one point, one-sided.
fn rows_of(c: &Constraint, lower: &mut Lowerer) -> LowerResult<Vec<Row>> {
    let dynamics = c.uses.has(Uses::DER);
    let row = |value, equation| Row {
        value,
        equation,
        dynamics,
    };
    Ok(match &c.kind {
        ConstraintKind::Compare { lhs, op, rhs } => {
            let d = broadcast(&difference(&lower.lower(lhs)?, &lower.lower(rhs)?), c.rows);
            match op {
                RelOp::Eq => d.into_iter().map(|x| row(x, true)).collect(),
                RelOp::Le => d.into_iter().map(|x| row(x, false)).collect(),
                RelOp::Ge => d.into_iter().map(|x| row(-x, false)).collect(),
            }
        }
        ConstraintKind::Between {
            lower: lo,
            body,
            upper: hi,
        } => {
            let b = lower.lower(body)?;
            let below = broadcast(&difference(&lower.lower(lo)?, &b), c.rows);
            let above = broadcast(&difference(&b, &lower.lower(hi)?), c.rows);
            below
                .into_iter()
                .chain(above)
                .map(|x| row(x, false))
                .collect()
        }
    })
}

/// `d rows[i] / d wrt[j]` as nodes of the active trace, `[i][j]`, with whether each is
/// structurally zero; an error names the first row that still depends on `wrt` (not
/// affine).
fn coefficients(rows: &[Sym], wrt: &[Sym]) -> Result<Vec<Vec<Option<Sym>>>, usize> {
    let row_nodes: Vec<NodeId> = rows.iter().map(|s| s.node()).collect();
    let wrt_nodes: Vec<NodeId> = wrt.iter().map(|s| s.node()).collect();
    let (columns, dependent) = with_active_graph(|g| {
        let mut sweep = ForwardSweep::new(g, &row_nodes);
        let columns: Vec<Vec<NodeId>> = wrt_nodes
            .iter()
            .map(|&w| sweep.directional(g, w, 0))
            .collect();
        let mut dependent = None;
        'rows: for i in 0..row_nodes.len() {
            let coefficient_nodes: Vec<NodeId> = columns.iter().map(|c| c[i]).collect();
            let cone = g.cone(&coefficient_nodes);
            for w in &wrt_nodes {
                if cone[w.index()] {
                    dependent = Some(i);
                    break 'rows;
                }
            }
        }
        let zero: Vec<Vec<bool>> = columns
            .iter()
            .map(|c| {
                c.iter()
                    .map(|&n| g.constant_value(n) == Some(0.0))
                    .collect()
            })
            .collect();
        ((columns, zero), dependent)
    });
    if let Some(i) = dependent {
        return Err(i);
    }
    let (columns, zero) = columns;
    Ok((0..rows.len())
        .map(|i| {
            (0..wrt.len())
                .map(|j| (!zero[j][i]).then(|| Sym::from_node(columns[j][i])))
                .collect()
        })
        .collect())
}

/// The control gains of `block` that its coefficient equations determine explicitly: each
/// entry of the gain enters exactly one equation, with a constant non-zero coefficient,
/// and no two entries (of any chosen gain) share an equation. Then the equation
/// `alpha g + rest = 0` gives `g = -rest / alpha` (the paper's eq. 29 for K_tau, found
/// here from the model text). Per chosen gain: each entry's equation index and alpha.
fn selections(
    model: &Model,
    block: &RobustBlock,
    u: &[Sym],
    skip: &[ControlId],
    control_offsets: &[usize],
    equations: &[Sym],
) -> Vec<(ControlId, Vec<(usize, f64)>)> {
    let equation_nodes: Vec<NodeId> = equations.iter().map(|s| s.node()).collect();
    with_active_graph(|g| {
        let mut sweep = ForwardSweep::new(g, &equation_nodes);
        let mut used = vec![false; equations.len()];
        let mut chosen = Vec::new();
        'gains: for gain in &block.gains {
            let DecisionId::Control(id) = *gain else {
                continue;
            };
            if skip.contains(&id) {
                continue;
            }
            let start = control_offsets[id.0];
            let mut entries = Vec::new();
            let mut taken = used.clone();
            for k in 0..model.controls[id.0].shape.len() {
                let column = sweep.directional(g, u[start + k].node(), 0);
                let mut hit = None;
                for (e, &d) in column.iter().enumerate() {
                    match g.constant_value(d) {
                        Some(0.0) => {}
                        Some(alpha) if hit.is_none() && !taken[e] => hit = Some((e, alpha)),
                        _ => continue 'gains,
                    }
                }
                let Some((e, alpha)) = hit else {
                    continue 'gains;
                };
                taken[e] = true;
                entries.push((e, alpha));
            }
            used = taken;
            chosen.push((id, entries));
        }
        chosen
    })
}

fn offsets_of(decls: &[crate::check::ir::Decl]) -> Vec<usize> {
    let mut acc = 0;
    decls
        .iter()
        .map(|d| {
            let o = acc;
            acc += d.shape.len();
            o
        })
        .collect()
}

impl Builder<'_> {
    /// The nominal slopes `der(x)` at the block's point: the explicit right-hand side, or
    /// the first slope unknown of implicit dynamics; `None` when the block has no `der`.
    fn robust_slopes(
        &self,
        block: &RobustBlock,
        a: &Args,
        t: Sym,
    ) -> LowerResult<Option<Vec<Sym>>> {
        if !block.constraints.iter().any(|c| c.uses.has(Uses::DER)) {
            return Ok(None);
        }
        let (x, _) = self.robust_point(a);
        match self.dynamics {
            Dynamics::Explicit => Ok(Some(self.rhs(x, a.u, a.vars, t)?)),
            Dynamics::Implicit => Ok(Some(a.w[..self.layout.nx].to_vec())),
        }
    }

    /// Where a block's rows hold on an interval: where its first collocation point is,
    /// so that `der` there is a slope of the dynamics. The state at the interval's start
    /// and its time, except for backward Euler, whose dynamics hold at the end.
    fn robust_point<'a>(&self, a: &Args<'a>) -> (&'a [Sym], Sym) {
        let (t_final, h) = self.horizon(a.vars);
        let t0 = a.tau * t_final;
        match self.model.integrator {
            Integrator::BackwardEuler => (a.x1, t0 + h),
            _ => (a.x0, t0),
        }
    }

    fn point_lowerer<'a>(
        &'a self,
        x: &'a [Sym],
        u: &'a [Sym],
        vars: &'a [Sym],
        t: Sym,
        der: Option<&'a [Sym]>,
        disturbance: Option<&'a [Sym]>,
    ) -> Lowerer<'a> {
        Lowerer::new(
            self.model,
            Point {
                x,
                u: Some(u),
                vars,
                t,
                der,
                disturbance,
                robots: &self.robots,
            },
        )
    }

    /// The rows of a block at the interval's point, with the disturbance `f` and the
    /// controls `u` given.
    #[allow(clippy::too_many_arguments)]
    fn block_rows(
        &self,
        block: &RobustBlock,
        a: &Args,
        u: &[Sym],
        t: Sym,
        der: Option<&[Sym]>,
        f: &[Sym],
    ) -> LowerResult<Vec<(usize, Row)>> {
        let (x, _) = self.robust_point(a);
        let mut lower = self.point_lowerer(x, u, a.vars, t, der, Some(f));
        let mut rows = Vec::new();
        for (i, c) in block.constraints.iter().enumerate() {
            rows.extend(rows_of(c, &mut lower)?.into_iter().map(|r| (i, r)));
        }
        Ok(rows)
    }

    /// The counterpart of robust block `index` (its cube auxiliaries start at `aux` in
    /// `w`), and its derived gains: each control with the entries fixed in the NLP.
    pub fn robust(
        &self,
        index: usize,
        aux: usize,
        eliminate: bool,
    ) -> LowerResult<(StageFunction, Vec<(ControlId, Vec<bool>)>)> {
        let block = &self.model.robust[index];
        self.check_disturbed_dynamics(block)?;
        let mut bounds = Vec::new();
        let mut eliminated = Vec::new();
        let function = self.trace(&format!("robust{index}"), |a| {
            let c = self.counterpart(block, a, aux, eliminate)?;
            eliminated = c
                .derived
                .iter()
                .map(|d| (d.control, d.fixed.clone()))
                .collect();
            bounds = c.rows.iter().map(|&(_, lo, hi)| (lo, hi)).collect();
            Ok(c.rows.into_iter().map(|(v, _, _)| v).collect())
        })?;
        let (lo, hi) = bounds.into_iter().unzip();
        Ok((
            StageFunction {
                function,
                placement: Placement::Intervals,
                bounds: Some((lo, hi)),
                label: format!("robust block {index}"),
            },
            eliminated,
        ))
    }

    /// The counterpart's rows at one interval, in symbols of the active trace.
    fn counterpart(
        &self,
        block: &RobustBlock,
        a: &Args,
        aux: usize,
        eliminate: bool,
    ) -> LowerResult<Counterpart> {
        let set = &block.set;
        let (nf, nphi) = (set.embedding.shape.rows, set.embedding.shape.cols);
        let control_offsets = offsets_of(&self.model.controls);
        let (x, t) = self.robust_point(a);
        let der = self.robust_slopes(block, a, t)?;
        let der = der.as_deref();
        let radius = self
            .point_lowerer(x, a.u, a.vars, t, None, None)
            .lower(&set.radius)?
            .data[0];
        let phi = Sym::inputs(nphi);
        let unit_f: Vec<Sym> = (0..nf)
            .map(|i| {
                let mut s = Sym::constant(0.0);
                for (j, &p) in phi.iter().enumerate() {
                    s += p * set.embedding.data[i * nphi + j];
                }
                s
            })
            .collect();
        let f: Vec<Sym> = unit_f.iter().map(|&x| x * radius).collect();
        // Scaled gains hold r K, so the recourse sees the unit disturbance.
        let recourse_f = if block.scaled { &unit_f } else { &f };
        // The rows' coefficients in φ with the controls (gains among them) `u`.
        let coefficients_with = |u: &[Sym]| -> LowerResult<Vec<Vec<Option<Sym>>>> {
            let mut u_plus = u.to_vec();
            let mut lower = self.point_lowerer(x, u, a.vars, t, der, Some(recourse_f));
            for rc in &block.recourse {
                let delta: Val = lower.lower(&rc.delta)?;
                let start = control_offsets[rc.target.0];
                for (i, d) in delta.data.iter().enumerate() {
                    u_plus[start + i] += *d;
                }
            }
            let disturbed = self.block_rows(block, a, &u_plus, t, der, &f)?;
            let values: Vec<Sym> = disturbed.iter().map(|(_, r)| r.value).collect();
            coefficients(&values, &phi).map_err(|i| {
                error(
                    block.constraints[disturbed[i].0].span,
                    format!(
                        "this row is not affine in the disturbance `{}` after the recourse",
                        block.disturbance
                    ),
                )
            })
        };
        // Gains written `K * f` with a set of fewer parameters than f has entries: only
        // K E enters the rows, so K = G E+ with G = K E held in K's first nphi columns
        // (the others, which no row would see, are fixed).
        let mut base = a.u.to_vec();
        let mut derived: Vec<DerivedGain> = Vec::new();
        if nphi < nf
            && let Some(pinv) = pseudo_inverse(&set.embedding)
        {
            for rc in &block.recourse {
                let ExprKind::Binary(BinOp::Mul, g, d) = &rc.delta.kind else {
                    continue;
                };
                let (ExprKind::Control(id), ExprKind::Disturbance) = (&g.kind, &d.kind) else {
                    continue;
                };
                let shape = self.model.controls[id.0].shape;
                if shape.cols != nf || derived.iter().any(|d| d.control == *id) {
                    continue;
                }
                let start = control_offsets[id.0];
                let mut values = Vec::with_capacity(shape.len());
                for i in 0..shape.rows {
                    for j in 0..nf {
                        let mut k = Sym::constant(0.0);
                        for l in 0..nphi {
                            k += a.u[start + i * nf + l] * pinv[l * nf + j];
                        }
                        values.push(k);
                    }
                }
                base[start..start + shape.len()].copy_from_slice(&values);
                derived.push(DerivedGain {
                    control: *id,
                    values,
                    fixed: (0..shape.len()).map(|e| e % nf >= nphi).collect(),
                });
            }
        }
        let zeros = vec![Sym::constant(0.0); nf];
        let nominal = self.block_rows(block, a, &base, t, der, &zeros)?;
        let mut coefficients = coefficients_with(&base)?;
        // Coefficient equations (row, j) and which of them a gain's elimination uses.
        let equations: Vec<(usize, usize)> = nominal
            .iter()
            .enumerate()
            .filter(|(_, (_, r))| r.equation)
            .flat_map(|(i, _)| (0..nphi).map(move |j| (i, j)))
            .filter(|&(i, j)| coefficients[i][j].is_some())
            .collect();
        let mut dropped = vec![false; equations.len()];
        if eliminate {
            let equation_values: Vec<Sym> = equations
                .iter()
                .map(|&(i, j)| coefficients[i][j].unwrap_or_else(|| Sym::constant(0.0)))
                .collect();
            let reduced: Vec<ControlId> = derived.iter().map(|d| d.control).collect();
            let chosen = selections(
                self.model,
                block,
                a.u,
                &reduced,
                &control_offsets,
                &equation_values,
            );
            if !chosen.is_empty() {
                let mut without = base.clone();
                for (id, entries) in &chosen {
                    let start = control_offsets[id.0];
                    for k in 0..entries.len() {
                        without[start + k] = Sym::constant(0.0);
                    }
                }
                let rest = coefficients_with(&without)?;
                let mut solved = base.clone();
                for (id, entries) in &chosen {
                    let start = control_offsets[id.0];
                    let mut values = Vec::with_capacity(entries.len());
                    for (k, &(e, alpha)) in entries.iter().enumerate() {
                        let (i, j) = equations[e];
                        let r = rest[i][j].unwrap_or_else(|| Sym::constant(0.0));
                        let g = r * (-1.0 / alpha);
                        solved[start + k] = g;
                        values.push(g);
                        dropped[e] = true;
                    }
                    derived.push(DerivedGain {
                        control: *id,
                        fixed: vec![true; values.len()],
                        values,
                    });
                }
                coefficients = coefficients_with(&solved)?;
            }
        }
        let mut rows = Vec::new();
        let mut families: Vec<Family> = Vec::new();
        let mut push = |v: Sym, lo: f64, hi: f64, constraint: Option<usize>, kind: FamilyKind| {
            rows.push((v, lo, hi));
            match families.last_mut() {
                Some(f) if f.constraint == constraint && f.kind == kind => f.rows += 1,
                _ => families.push(Family {
                    constraint,
                    kind,
                    rows: 1,
                }),
            }
        };
        let mut next_aux = aux;
        let dropped: Vec<(usize, usize)> = equations
            .iter()
            .zip(&dropped)
            .filter(|(_, d)| **d)
            .map(|(e, _)| *e)
            .collect();
        let eps = self.robust_eps.unwrap_or(block.eps);
        for (i, ((owner, row), c)) in nominal.iter().zip(&coefficients).enumerate() {
            let (a0, from) = (row.value, Some(*owner));
            if row.equation {
                for (j, cj) in c.iter().enumerate() {
                    if let Some(cj) = cj
                        && !dropped.contains(&(i, j))
                    {
                        push(*cj, 0.0, 0.0, from, FamilyKind::CoefficientEquations);
                    }
                }
                if !row.dynamics {
                    push(a0, 0.0, 0.0, from, FamilyKind::NominalEquation);
                }
                continue;
            }
            let nonzero: Vec<Sym> = c.iter().flatten().copied().collect();
            let below = f64::NEG_INFINITY;
            match set.def.unit {
                UnitSet::Ball if nonzero.is_empty() => {
                    push(a0, below, 0.0, from, FamilyKind::SmoothedNorm)
                }
                UnitSet::Ball => push(
                    a0 + Sym::smooth_norm(&nonzero, eps),
                    below,
                    0.0,
                    from,
                    FamilyKind::SmoothedNorm,
                ),
                UnitSet::Cube => {
                    let mut total = a0;
                    for cj in c {
                        let tj = a.w[next_aux];
                        next_aux += 1;
                        let cj = cj.unwrap_or_else(|| Sym::constant(0.0));
                        push(
                            tj - cj,
                            0.0,
                            f64::INFINITY,
                            from,
                            FamilyKind::AuxiliaryBounds,
                        );
                        push(
                            tj + cj,
                            0.0,
                            f64::INFINITY,
                            from,
                            FamilyKind::AuxiliaryBounds,
                        );
                        total += tj;
                    }
                    push(total, below, 0.0, from, FamilyKind::AuxiliarySum);
                }
                UnitSet::Interval => {
                    push(a0, below, 0.0, from, FamilyKind::EndPoints);
                    if let Some(&c0) = nonzero.first() {
                        push(a0 + c0, below, 0.0, from, FamilyKind::EndPoints);
                    }
                }
            }
        }
        if block.scaled && !radius_is_nonnegative(self.model, block) {
            push(
                radius,
                0.0,
                f64::INFINITY,
                None,
                FamilyKind::RadiusNonnegative,
            );
        }
        Ok(Counterpart {
            rows,
            derived,
            families,
        })
    }

    /// An equation with `der` in a robust block is the dynamics under the disturbance:
    /// its nominal part (f = 0) must be one of the problem's dynamics rows (or hold
    /// identically given explicit dynamics), else the block states something the
    /// counterpart would silently drop. Checked numerically at a few pseudo-random points.
    fn check_disturbed_dynamics(&self, block: &RobustBlock) -> LowerResult<()> {
        if !block
            .constraints
            .iter()
            .any(|c| c.uses.has(Uses::DER) && is_equation(c))
        {
            return Ok(());
        }
        let mut owners = Vec::new();
        let mut n_rows = 0;
        let probe = self.trace("robust_dynamics_probe", |a| {
            let (x, t) = self.robust_point(a);
            let der = self.robust_slopes(block, a, t)?;
            let zeros = vec![Sym::constant(0.0); block.shape.len()];
            let rows = self.block_rows(block, a, a.u, t, der.as_deref(), &zeros)?;
            let mut out = Vec::new();
            for (c, row) in rows.into_iter().filter(|(_, r)| r.dynamics && r.equation) {
                owners.push(c);
                out.push(row.value);
            }
            n_rows = out.len();
            if self.dynamics == Dynamics::Implicit {
                let s = &a.w[..self.layout.nx];
                out.extend(self.residual(x, a.u, a.vars, t, s)?);
            }
            Ok(out)
        })?;
        let samples: Vec<Vec<f64>> = (0..3).map(|s| probe_point(&probe, s)).collect();
        let values: Vec<Vec<f64>> = samples.iter().map(|x| probe.eval(x)).collect();
        for i in 0..n_rows {
            let matches = |j: Option<usize>| {
                let mut ratio = None;
                values.iter().all(|v| {
                    let d = v[i];
                    let Some(j) = j else {
                        return d.abs() <= 1e-7 * (1.0 + d.abs());
                    };
                    let r = v[n_rows + j];
                    let sigma = *ratio.get_or_insert(if r.abs() > 1e-9 { d / r } else { 1.0 });
                    (d - sigma * r).abs() <= 1e-7 * (1.0 + d.abs() + r.abs())
                })
            };
            let residuals = values[0].len() - n_rows;
            let found = matches(None) || (0..residuals).any(|j| matches(Some(j)));
            if !found {
                let c = &block.constraints[owners[i]];
                return Err(Box::new(
                    crate::diagnostics::Diagnostic::error(
                        c.span,
                        "the nominal part of this equation (the disturbance set to 0) is not one of the problem's dynamics equations",
                    )
                    .with_label("a disturbed dynamics equation")
                    .with_note("an equation with `der` in a robust block restates the dynamics with the disturbance added; only its coefficient equations are emitted")
                    .with_help("write the same equation as in `dynamics`, plus the disturbance's terms"),
                ));
            }
        }
        Ok(())
    }
}

fn is_equation(c: &Constraint) -> bool {
    matches!(c.kind, ConstraintKind::Compare { op: RelOp::Eq, .. })
}

/// Whether the radius is a single decision whose bounds already keep it >= 0.
fn radius_is_nonnegative(model: &Model, block: &RobustBlock) -> bool {
    let decl = match block.set.radius.kind {
        ExprKind::Control(id) => &model.controls[id.0],
        ExprKind::Var(id) => &model.vars[id.0],
        _ => return false,
    };
    decl.lower.data.iter().all(|&l| l >= 0.0)
}

/// A deterministic point in [0.1, 0.9]^n for sample `s` (a low-discrepancy sequence).
fn probe_point(f: &Function, s: usize) -> Vec<f64> {
    let golden = 0.618_033_988_749_895;
    (0..f.n_inputs())
        .map(|i| {
            let x = ((i as f64 + 1.0) * golden * (s as f64 + 1.7)).fract();
            0.1 + 0.8 * x
        })
        .collect()
}

/// How the NLP holds the gains of robust blocks, to read them back as K and to turn
/// guesses of K into NLP entries: a decision radius scales them (`r K`), and a derived
/// gain (eliminated or reduced) has fixed entries and is computed from the decisions.
pub struct RobustGains {
    blocks: Vec<BlockGains>,
}

struct BlockGains {
    /// The radius as a stage function, when it scales the gains.
    radius: Option<Function>,
    gains: Vec<DecisionId>,
    /// The derived gains with their fixed entries, and a stage function of all their
    /// entries (NLP units), in that order.
    derived: Vec<(ControlId, Vec<bool>)>,
    values: Option<Function>,
}

/// A stage function's arguments on interval `k` of `z`.
fn interval_args(f: &Function, l: &Layout, z: &[f64], k: usize) -> Vec<f64> {
    let mut x = Vec::with_capacity(f.n_inputs());
    x.extend_from_slice(&z[l.x(k)..l.x(k) + l.nx]);
    x.extend_from_slice(&z[l.u(k)..l.u(k) + l.nu]);
    x.extend_from_slice(&z[l.w(k)..l.w(k) + l.nw]);
    x.extend_from_slice(&z[l.x(k + 1)..l.x(k + 1) + l.nx]);
    x.extend_from_slice(&z[l.vars()..l.vars() + l.nv]);
    x.push(k as f64 / l.intervals as f64);
    x
}

impl RobustGains {
    /// `derived[b]`: block b's derived gains, as its counterpart returned them.
    pub(super) fn new(
        builder: &Builder,
        derived: &[Vec<(ControlId, Vec<bool>)>],
        eliminate: bool,
    ) -> LowerResult<RobustGains> {
        let mut blocks = Vec::new();
        for (b, block) in builder.model.robust.iter().enumerate() {
            let radius = if block.scaled {
                Some(builder.trace(&format!("radius{b}"), |a| {
                    let (x, t) = builder.robust_point(a);
                    let r = builder
                        .point_lowerer(x, a.u, a.vars, t, None, None)
                        .lower(&block.set.radius)?;
                    Ok(r.data)
                })?)
            } else {
                None
            };
            let values = if derived[b].is_empty() {
                None
            } else {
                Some(builder.trace(&format!("gains{b}"), |a| {
                    let c = builder.counterpart(block, a, builder.robust_aux[b], eliminate)?;
                    Ok(c.derived.into_iter().flat_map(|d| d.values).collect())
                })?)
            };
            blocks.push(BlockGains {
                radius,
                gains: block.gains.clone(),
                derived: derived[b].clone(),
                values,
            });
        }
        Ok(RobustGains { blocks })
    }

    pub fn is_empty(&self) -> bool {
        self.blocks
            .iter()
            .all(|b| b.radius.is_none() && b.derived.is_empty())
    }

    /// The fixed entries of derived gains: `(control, entry)`, the same on every interval.
    pub fn fixed(&self) -> impl Iterator<Item = (ControlId, usize)> + '_ {
        self.blocks.iter().flat_map(|b| {
            b.derived.iter().flat_map(|(id, fixed)| {
                fixed
                    .iter()
                    .enumerate()
                    .filter(|(_, f)| **f)
                    .map(move |(e, _)| (*id, e))
            })
        })
    }

    /// Guesses of K to NLP entries: scaled by the radius where it is a decision; a
    /// reduced gain's free entries get K E, and fixed entries 0.
    pub fn to_nlp(&self, model: &Model, l: &Layout, z: &mut [f64]) {
        let offsets = offsets_of(&model.controls);
        for b in &self.blocks {
            self.scale(b, model, l, z, true);
            for (id, fixed) in &b.derived {
                let block = model
                    .robust
                    .iter()
                    .find(|r| r.gains.contains(&DecisionId::Control(*id)));
                let e = block.map(|r| &r.set.embedding);
                for k in 0..l.intervals {
                    let start = l.u(k) + offsets[id.0];
                    let guess = z[start..start + fixed.len()].to_vec();
                    for (entry, &f) in fixed.iter().enumerate() {
                        z[start + entry] = match (f, e) {
                            (true, _) | (false, None) => 0.0,
                            // A reduced gain: entry (i, l) of G = K E.
                            (false, Some(e)) => {
                                let (nf, nphi) = (e.shape.rows, e.shape.cols);
                                let (i, col) = (entry / nf, entry % nf);
                                (0..nf)
                                    .map(|j| guess[i * nf + j] * e.data[j * nphi + col])
                                    .sum()
                            }
                        };
                    }
                }
            }
        }
    }

    /// NLP entries to K: derived gains computed from the decisions, then divided by the
    /// radius where it is a decision (a gain whose radius is 0 reads 0: K is undefined
    /// there, and r K = 0 is what the rows hold).
    pub fn from_nlp(&self, model: &Model, l: &Layout, z: &mut [f64]) {
        let offsets = offsets_of(&model.controls);
        for b in &self.blocks {
            if let Some(values) = &b.values {
                for k in 0..l.intervals {
                    let computed = values.eval(&interval_args(values, l, z, k));
                    let mut next = computed.into_iter();
                    for (id, fixed) in &b.derived {
                        let start = l.u(k) + offsets[id.0];
                        for v in &mut z[start..start + fixed.len()] {
                            *v = next.next().unwrap_or(0.0);
                        }
                    }
                }
            }
            self.scale(b, model, l, z, false);
        }
    }

    fn scale(&self, b: &BlockGains, model: &Model, l: &Layout, z: &mut [f64], to_nlp: bool) {
        let Some(radius) = &b.radius else { return };
        let control_offsets = offsets_of(&model.controls);
        let var_offsets = offsets_of(&model.vars);
        let r: Vec<f64> = (0..l.intervals)
            .map(|k| radius.eval(&interval_args(radius, l, z, k))[0])
            .collect();
        let factor = |r: f64| {
            if to_nlp {
                r
            } else if r != 0.0 {
                1.0 / r
            } else {
                0.0
            }
        };
        for g in &b.gains {
            match *g {
                DecisionId::Control(id) => {
                    for (k, &rk) in r.iter().enumerate() {
                        let start = l.u(k) + control_offsets[id.0];
                        for v in &mut z[start..start + model.controls[id.0].shape.len()] {
                            *v *= factor(rk);
                        }
                    }
                }
                DecisionId::Var(id) => {
                    let start = l.vars() + var_offsets[id.0];
                    for v in &mut z[start..start + model.vars[id.0].shape.len()] {
                        *v *= factor(r[0]);
                    }
                }
            }
        }
    }
}
