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

mod elimination;
mod gains;
mod probe;
mod report;

pub use gains::RobustGains;
pub use report::{BlockReport, Family, FamilyKind, describe};

use super::lower::{LowerResult, Lowerer, Point, Val, offsets_of};
use super::stages::{
    Args, Builder, Dynamics, Placement, StageFunction, broadcast, difference, error,
};
use crate::ad::symbolic::ForwardSweep;
use crate::check::ir::{
    BinOp, Constraint, ConstraintKind, ControlId, ExprKind, Integrator, Model, RelOp, RobustBlock,
    Uses,
};
use crate::check::sets::UnitSet;
use crate::graph::{NodeId, Sym, with_active_graph};
use elimination::{reduction, selections};

/// Per derived gain of a block, its control and which of its entries the NLP fixes.
pub type FixedGainEntries = Vec<(ControlId, Vec<bool>)>;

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
/// coefficient equations), or reduced (K = G Q with G in its first rank(E) columns, the
/// other columns fixed: a set of lower rank than f has entries sees only K E).
struct DerivedGain {
    control: ControlId,
    /// The values of all entries, in the NLP's units (r K when scaled).
    values: Vec<Sym>,
    /// Which entries are fixed in the NLP.
    fixed: Vec<bool>,
    /// For a reduced gain, the columns of G it keeps (the rank of E).
    reduced_to: Option<usize>,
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
    ) -> LowerResult<(StageFunction, FixedGainEntries)> {
        let block = &self.model.robust[index];
        self.check_disturbed_dynamics(block)?;
        let mut bounds = Vec::new();
        let mut eliminated = Vec::new();
        let mut row_spans = Vec::new();
        let function = self.trace(&format!("robust{index}"), |a| {
            let c = self.counterpart(block, a, aux, eliminate)?;
            // each row's own constraint (the set's rows: the block)
            row_spans = c
                .families
                .iter()
                .flat_map(|f| {
                    let span = f
                        .constraint
                        .map_or(block.span, |i| block.constraints[i].span);
                    std::iter::repeat_n(span, f.rows)
                })
                .collect();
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
                span: Some(self.model.robust[index].span),
                shared_row: false,
                row_spans,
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
        // Gains written `K * f` with a set of lower rank r than f has entries: only K E
        // enters the rows, so K = G Q (elimination.rs, `reduction`) with G held in K's
        // first r columns (the others, which no row would see, are fixed).
        let mut base = a.u.to_vec();
        let mut derived: Vec<DerivedGain> = Vec::new();
        if let Some((rank, q)) = reduction(&set.embedding)
            && rank < nf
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
                        for l in 0..rank {
                            k += a.u[start + i * nf + l] * q[l * nf + j];
                        }
                        values.push(k);
                    }
                }
                base[start..start + shape.len()].copy_from_slice(&values);
                derived.push(DerivedGain {
                    control: *id,
                    values,
                    fixed: (0..shape.len()).map(|e| e % nf >= rank).collect(),
                    reduced_to: Some(rank),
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
                        reduced_to: None,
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
        let eps = self
            .robust_eps
            .unwrap_or(block.eps)
            .max(self.robust_eps_floor);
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
                    push(a0, below, 0.0, from, FamilyKind::Undisturbed)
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

fn is_equation(c: &Constraint) -> bool {
    matches!(c.kind, ConstraintKind::Compare { op: RelOp::Eq, .. })
}
