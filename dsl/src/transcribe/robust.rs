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
//! The block is one stage function on the intervals (states at the mesh point, the
//! interval's controls), traced once whatever the mesh.

use super::layout::Layout;
use super::lower::{LowerResult, Lowerer, Point, Val};
use super::stages::{
    Args, Builder, Dynamics, Placement, StageFunction, broadcast, difference, error,
};
use crate::ad::symbolic::ForwardSweep;
use crate::check::ir::{
    Constraint, ConstraintKind, DecisionId, ExprKind, Integrator, Model, RelOp, RobustBlock, Uses,
};
use crate::check::sets::UnitSet;
use crate::graph::{Function, NodeId, Sym, with_active_graph};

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
        let Some(c) = block.constraints.iter().find(|c| c.uses.has(Uses::DER)) else {
            return Ok(None);
        };
        match self.dynamics {
            Dynamics::Explicit => Ok(Some(self.rhs(a.x0, a.u, a.vars, t)?)),
            Dynamics::Implicit if self.model.integrator == Integrator::BackwardEuler => Err(error(
                c.span,
                "with `backward_euler` the dynamics hold at the end of each interval, but a robust \
                 block holds at its start: `der` inside a robust block needs euler, trapezoidal or \
                 hermite_simpson",
            )),
            Dynamics::Implicit => Ok(Some(a.w[..self.layout.nx].to_vec())),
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
        let mut lower = self.point_lowerer(a.x0, u, a.vars, t, der, Some(f));
        let mut rows = Vec::new();
        for (i, c) in block.constraints.iter().enumerate() {
            rows.extend(rows_of(c, &mut lower)?.into_iter().map(|r| (i, r)));
        }
        Ok(rows)
    }

    /// The counterpart of robust block `index`; its cube auxiliaries start at `aux` in `w`.
    pub fn robust(&self, index: usize, aux: usize) -> LowerResult<StageFunction> {
        let block = &self.model.robust[index];
        self.check_disturbed_dynamics(block)?;
        let set = &block.set;
        let (nf, nphi) = (set.embedding.shape.rows, set.embedding.shape.cols);
        let control_offsets = offsets_of(&self.model.controls);
        let mut lower_bounds = Vec::new();
        let mut upper_bounds = Vec::new();
        let function = self.trace(&format!("robust{index}"), |a| {
            let (t_final, _) = self.horizon(a.vars);
            let t = a.tau * t_final;
            let der = self.robust_slopes(block, a, t)?;
            let der = der.as_deref();
            let radius = self
                .point_lowerer(a.x0, a.u, a.vars, t, None, None)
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
            let mut u_plus = a.u.to_vec();
            {
                let mut lower = self.point_lowerer(a.x0, a.u, a.vars, t, der, Some(recourse_f));
                for rc in &block.recourse {
                    let delta: Val = lower.lower(&rc.delta)?;
                    let start = control_offsets[rc.target.0];
                    for (i, d) in delta.data.iter().enumerate() {
                        u_plus[start + i] += *d;
                    }
                }
            }
            let disturbed = self.block_rows(block, a, &u_plus, t, der, &f)?;
            let zeros = vec![Sym::constant(0.0); nf];
            let nominal = self.block_rows(block, a, a.u, t, der, &zeros)?;
            let values: Vec<Sym> = disturbed.iter().map(|(_, r)| r.value).collect();
            let coefficients = coefficients(&values, &phi).map_err(|i| {
                error(
                    block.constraints[disturbed[i].0].span,
                    format!(
                        "this row is not affine in the disturbance `{}` after the recourse",
                        block.disturbance
                    ),
                )
            })?;
            let mut out = Vec::new();
            let mut push = |v: Sym, lo: f64, hi: f64| {
                out.push(v);
                lower_bounds.push(lo);
                upper_bounds.push(hi);
            };
            let mut next_aux = aux;
            for ((_, row), c) in nominal.iter().zip(&coefficients) {
                let nonzero: Vec<Sym> = c.iter().flatten().copied().collect();
                let a0 = row.value;
                if row.equation {
                    for &cj in &nonzero {
                        push(cj, 0.0, 0.0);
                    }
                    if !row.dynamics {
                        push(a0, 0.0, 0.0);
                    }
                    continue;
                }
                match set.def.unit {
                    UnitSet::Ball if nonzero.is_empty() => push(a0, f64::NEG_INFINITY, 0.0),
                    UnitSet::Ball => push(
                        a0 + Sym::smooth_norm(&nonzero, block.eps),
                        f64::NEG_INFINITY,
                        0.0,
                    ),
                    UnitSet::Cube => {
                        let mut total = a0;
                        for cj in c {
                            let tj = a.w[next_aux];
                            next_aux += 1;
                            let cj = cj.unwrap_or_else(|| Sym::constant(0.0));
                            push(tj - cj, 0.0, f64::INFINITY);
                            push(tj + cj, 0.0, f64::INFINITY);
                            total += tj;
                        }
                        push(total, f64::NEG_INFINITY, 0.0);
                    }
                    UnitSet::Interval => {
                        push(a0, f64::NEG_INFINITY, 0.0);
                        if let Some(&c0) = nonzero.first() {
                            push(a0 + c0, f64::NEG_INFINITY, 0.0);
                        }
                    }
                }
            }
            if block.scaled && !radius_is_nonnegative(self.model, block) {
                push(radius, 0.0, f64::INFINITY);
            }
            Ok(out)
        })?;
        Ok(StageFunction {
            function,
            placement: Placement::Intervals,
            bounds: Some((lower_bounds, upper_bounds)),
            label: format!("robust block {index}"),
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
            let (t_final, _) = self.horizon(a.vars);
            let t = a.tau * t_final;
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
                out.extend(self.residual(a.x0, a.u, a.vars, t, s)?);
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

/// The gains of blocks with a decision radius live in the NLP as `r K`: this turns
/// guesses of K into NLP entries and NLP entries back into K, interval by interval, with
/// the radius evaluated at the same point.
pub struct GainScaling {
    /// Per scaled block: the radius as a stage function, and the gains.
    blocks: Vec<(Function, Vec<DecisionId>)>,
}

impl GainScaling {
    pub(super) fn new(builder: &Builder) -> LowerResult<GainScaling> {
        let mut blocks = Vec::new();
        for (b, block) in builder.model.robust.iter().enumerate() {
            if !block.scaled {
                continue;
            }
            let radius = builder.trace(&format!("radius{b}"), |a| {
                let (t_final, _) = builder.horizon(a.vars);
                let t = a.tau * t_final;
                let r = builder
                    .point_lowerer(a.x0, a.u, a.vars, t, None, None)
                    .lower(&block.set.radius)?;
                Ok(r.data)
            })?;
            blocks.push((radius, block.gains.clone()));
        }
        Ok(GainScaling { blocks })
    }

    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }

    /// The radius of a scaled block on interval `k` of `z`.
    fn radius(radius: &Function, l: &Layout, z: &[f64], k: usize) -> f64 {
        let n = l.intervals;
        let mut x = Vec::with_capacity(radius.n_inputs());
        x.extend_from_slice(&z[l.x(k)..l.x(k) + l.nx]);
        x.extend_from_slice(&z[l.u(k)..l.u(k) + l.nu]);
        x.extend_from_slice(&z[l.w(k)..l.w(k) + l.nw]);
        x.extend_from_slice(&z[l.x(k + 1)..l.x(k + 1) + l.nx]);
        x.extend_from_slice(&z[l.vars()..l.vars() + l.nv]);
        x.push(k as f64 / n as f64);
        radius.eval(&x)[0]
    }

    /// Multiplies (`to_nlp`) or divides the gains' entries of `z` by the radius. A gain
    /// whose radius is 0 reads as 0 (K is undefined there; `r K = 0` is what the rows
    /// hold).
    pub fn apply(&self, model: &Model, l: &Layout, z: &mut [f64], to_nlp: bool) {
        let control_offsets = offsets_of(&model.controls);
        let var_offsets = offsets_of(&model.vars);
        for (radius, gains) in &self.blocks {
            let r: Vec<f64> = (0..l.intervals)
                .map(|k| Self::radius(radius, l, z, k))
                .collect();
            let factor = |r: f64| {
                if to_nlp {
                    r
                } else if r.abs() > 0.0 {
                    1.0 / r
                } else {
                    0.0
                }
            };
            for g in gains {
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
}
