//! The stage functions, traced once whatever the number of mesh points.
//!
//! Every stage function has the same arguments `(x0, u, w, x1, vars, tau)`: the point
//! blocks (states and node controls) at the start and end of an interval, its controls
//! and extra unknowns, the vars, and the normalised time `tau = t / T` of its start (a
//! per-instance constant, never a decision). Point functions use `x0` only (with the
//! controls of the nearest interval); unused arguments simply have no derivative entries.
//! The step is `h = T / N` with `T` the fixed horizon or the free-time var.
//!
//! Node controls enter every collocation point with their value there: `c_k` at the
//! start, `c_{k+1}` at the end, and for Hermite-Simpson the midpoint value `c_m`, a
//! decision of its own in `w` (Betts' formulation), so that a node control is piecewise
//! linear for the trapezoidal rule and piecewise quadratic for Hermite-Simpson.

use std::ops::Range;

use super::layout::Layout;
use super::lower::{LowerResult, Lowerer, Point, Val};
use crate::check::ir::{
    Aggregate, ConstraintKind, Expr, ExprKind, Horizon, Integrator, Model, RelOp, Timing, Uses,
};
use crate::diagnostics::Diagnostic;
use crate::graph::{Function, Sym};
use crate::robot::Model as RobotModel;

/// How the dynamics enter the defects.
#[derive(Debug, Clone, PartialEq)]
pub enum Dynamics {
    /// Every equation is `der(x[..]) == f`: the slopes are `f` itself.
    Explicit,
    /// Some equation is a residual: slopes are unknowns `w` with `R(x, u, s) = 0` at each
    /// collocation point of the integrator.
    Implicit,
}

/// Which mesh points a stage function is evaluated at.
#[derive(Debug, Clone, PartialEq)]
pub enum Placement {
    /// Every interval k = 0..N (arguments `x_k, u_k, w_k, x_{k+1}`).
    Intervals,
    /// The given mesh points with states `x_k` and controls `u_min(k, N-1)`.
    Points(Vec<usize>),
    /// The given mesh points with states only.
    PointsNoControl(Vec<usize>),
}

/// The label of the dynamics' defect stage, whose span is only the first equation's.
pub const DEFECT_LABEL: &str = "defect";

/// A traced stage function with where it goes and the bounds of its rows.
pub struct StageFunction {
    pub function: Function,
    pub placement: Placement,
    /// Row bounds (per output) for a constraint; `None` for an objective term.
    pub bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// A label for constraint names.
    pub label: String,
    /// The source it was traced from (the first dynamics equation for the defect), for
    /// reports that name it; `None` for objective terms.
    pub span: Option<crate::diagnostics::Span>,
    /// Every instance of every stage function marked so adds into one shared constraint
    /// row (a first objective held within its tolerance: a sum over the mesh).
    pub shared_row: bool,
    /// The source of each row, where the rows come from different constraints (a robust
    /// block's counterpart); empty where `span` is every row's.
    pub row_spans: Vec<crate::diagnostics::Span>,
}

pub(super) fn error(span: crate::diagnostics::Span, message: impl Into<String>) -> Box<Diagnostic> {
    Box::new(Diagnostic::error(span, message))
}

/// The arguments of one traced stage, in symbols.
pub(super) struct Args<'s> {
    pub(super) x0: &'s [Sym],
    pub(super) u: &'s [Sym],
    pub(super) w: &'s [Sym],
    pub(super) x1: &'s [Sym],
    pub(super) vars: &'s [Sym],
    pub(super) tau: Sym,
}

pub struct Builder<'m> {
    pub model: &'m Model,
    /// The loaded rigid-body models of `model.robots`.
    pub robots: Vec<RobotModel>,
    pub layout: Layout,
    pub dynamics: Dynamics,
    /// Entries of `w` that are slopes and midpoints of implicit dynamics (they come first).
    pub slopes: usize,
    /// Where the Hermite-Simpson midpoint values of the node controls start in `w` (after
    /// the slopes; `layout.nc` entries, none for the other integrators).
    pub node_midpoints: usize,
    /// Where each robust block's auxiliaries start in `w`.
    pub robust_aux: Vec<usize>,
    /// Overrides the robust blocks' norm smoothing.
    pub robust_eps: Option<f64>,
    /// The least norm smoothing of any robust block (0: none).
    pub robust_eps_floor: f64,
}

impl<'m> Builder<'m> {
    pub fn new(model: &'m Model) -> LowerResult<Builder<'m>> {
        let nx = model.states.iter().map(|d| d.shape.len()).sum();
        let nu = model.controls.iter().map(|d| d.shape.len()).sum();
        let nc: usize = model.node_controls.iter().map(|d| d.shape.len()).sum();
        let nv = model.vars.iter().map(|d| d.shape.len()).sum();
        let dynamics = if model.has_implicit_dynamics() {
            Dynamics::Implicit
        } else {
            Dynamics::Explicit
        };
        let slopes = if dynamics == Dynamics::Implicit {
            model.integrator.implicit_unknowns() * nx
        } else {
            0
        };
        // The node controls' midpoints follow the slopes in `w`, the robust blocks'
        // auxiliaries follow them.
        let node_midpoints = slopes;
        let mut nw = slopes
            + if model.integrator.has_midpoint() {
                nc
            } else {
                0
            };
        let mut robust_aux = Vec::with_capacity(model.robust.len());
        for block in &model.robust {
            robust_aux.push(nw);
            nw += super::robust::auxiliaries(block);
        }
        let mut robots = Vec::with_capacity(model.robots.len());
        for r in &model.robots {
            let loaded = r
                .source
                .load(r.base)
                .map_err(|e| error(r.span, format!("cannot load robot `{}`: {e}", r.name)))?;
            robots.push(loaded);
        }
        Ok(Builder {
            robots,
            layout: Layout {
                intervals: model.intervals,
                nx,
                nc,
                nu,
                nw,
                nv,
            },
            model,
            dynamics,
            slopes,
            node_midpoints,
            robust_aux,
            robust_eps: None,
            robust_eps_floor: 0.0,
        })
    }

    pub(super) fn trace(
        &self,
        name: &str,
        body: impl FnOnce(&Args) -> LowerResult<Vec<Sym>>,
    ) -> LowerResult<Function> {
        let l = self.layout;
        let mut failure = None;
        let f = Function::trace(
            name,
            &[
                ("x0", l.point()),
                ("u", l.nu),
                ("w", l.nw),
                ("x1", l.point()),
                ("vars", l.nv),
                ("tau", 1),
            ],
            |a| {
                let args = Args {
                    x0: &a[0],
                    u: &a[1],
                    w: &a[2],
                    x1: &a[3],
                    vars: &a[4],
                    tau: a[5][0],
                };
                match body(&args) {
                    Ok(out) => out,
                    Err(e) => {
                        failure = Some(e);
                        Vec::new()
                    }
                }
            },
        );
        if let Some(e) = failure {
            return Err(e);
        }
        f.map_err(|e| {
            error(
                self.model.span,
                format!("internal error tracing `{name}`: {e}"),
            )
        })
    }

    /// The horizon T and the step h = T / N.
    pub(super) fn horizon(&self, vars: &[Sym]) -> (Sym, Sym) {
        let t_final = match self.model.horizon {
            Horizon::Fixed(t) => Sym::constant(t),
            Horizon::Free(id) => {
                let offset: usize = self.model.vars[..id.0].iter().map(|d| d.shape.len()).sum();
                vars[offset]
            }
        };
        (t_final, t_final * (1.0 / self.model.intervals as f64))
    }

    fn lowerer<'a>(
        &'a self,
        x: &'a [Sym],
        u: Option<&'a [Sym]>,
        vars: &'a [Sym],
        t: Sym,
        der: Option<&'a [Sym]>,
    ) -> Lowerer<'a> {
        Lowerer::new(
            self.model,
            Point {
                x,
                u,
                vars,
                t,
                der,
                disturbance: None,
                robots: &self.robots,
            },
        )
    }

    /// Explicit dynamics `f(x, u, t)`, every state entry defined exactly once.
    pub(super) fn rhs(&self, x: &[Sym], u: &[Sym], vars: &[Sym], t: Sym) -> LowerResult<Vec<Sym>> {
        let mut f: Vec<Option<Sym>> = vec![None; self.layout.nx];
        let mut lower = self.lowerer(x, Some(u), vars, t, None);
        for eq in &self.model.dynamics {
            let Some((id, rows)) = eq.explicit() else {
                unreachable!("explicit dynamics checked in Builder::new")
            };
            let offset: usize = self.model.states[..id.0]
                .iter()
                .map(|d| d.shape.len())
                .sum();
            let value = lower.lower(&eq.rhs)?;
            for (i, r) in rows.clone().enumerate() {
                let entry = if value.data.len() == 1 {
                    value.data[0]
                } else {
                    value.data[i]
                };
                if f[offset + r].replace(entry).is_some() {
                    return Err(error(
                        eq.span,
                        format!(
                            "`der({}[{r}])` is defined twice",
                            self.model.states[id.0].name
                        ),
                    ));
                }
            }
        }
        f.into_iter()
            .enumerate()
            .map(|(i, v)| {
                v.ok_or_else(|| {
                    error(
                        self.model.span,
                        format!(
                            "state entry {} has no dynamics equation",
                            self.state_entry(i)
                        ),
                    )
                })
            })
            .collect()
    }

    /// Residuals `lhs - rhs` of every dynamics equation with `der(x) = s`.
    pub(super) fn residual(
        &self,
        x: &[Sym],
        u: &[Sym],
        vars: &[Sym],
        t: Sym,
        s: &[Sym],
    ) -> LowerResult<Vec<Sym>> {
        let mut lower = self.lowerer(x, Some(u), vars, t, Some(s));
        let mut rows = Vec::with_capacity(self.layout.nx);
        for eq in &self.model.dynamics {
            let (l, r) = (lower.lower(&eq.lhs)?, lower.lower(&eq.rhs)?);
            rows.extend(difference(&l, &r));
        }
        if rows.len() != self.layout.nx {
            return Err(error(
                self.model.span,
                format!(
                    "the dynamics have {} equation rows for {} state entries",
                    rows.len(),
                    self.layout.nx
                ),
            ));
        }
        Ok(rows)
    }

    /// Name of the i-th entry of the concatenated state.
    pub fn state_entry(&self, mut i: usize) -> String {
        for d in &self.model.states {
            if i < d.shape.len() {
                return if d.shape.len() == 1 {
                    d.name.clone()
                } else {
                    format!("{}[{i}]", d.name)
                };
            }
            i -= d.shape.len();
        }
        format!("state {i}")
    }

    /// The dynamics defect of one interval (the paper's eq. 14 for explicit Euler).
    pub fn defect(&self) -> LowerResult<StageFunction> {
        let nx = self.layout.nx;
        let integrator = self.model.integrator;
        let function = self.trace("defect", |a| {
            let (t_final, h) = self.horizon(a.vars);
            let t0 = a.tau * t_final;
            let t1 = t0 + h;
            let tm = t0 + h * 0.5;
            let step = |x1: Sym, x0: Sym, slope: Sym| x1 - x0 - h * slope;
            let mut out = Vec::new();
            match self.dynamics {
                Dynamics::Explicit => match integrator {
                    Integrator::Euler => {
                        let f0 = self.rhs(a.x0, a.u, a.vars, t0)?;
                        out.extend((0..nx).map(|i| step(a.x1[i], a.x0[i], f0[i])));
                    }
                    Integrator::BackwardEuler => {
                        let f1 = self.rhs(a.x1, a.u, a.vars, t1)?;
                        out.extend((0..nx).map(|i| step(a.x1[i], a.x0[i], f1[i])));
                    }
                    Integrator::Trapezoidal => {
                        let f0 = self.rhs(a.x0, a.u, a.vars, t0)?;
                        let f1 = self.rhs(a.x1, a.u, a.vars, t1)?;
                        out.extend((0..nx).map(|i| step(a.x1[i], a.x0[i], (f0[i] + f1[i]) * 0.5)));
                    }
                    Integrator::HermiteSimpson => {
                        let f0 = self.rhs(a.x0, a.u, a.vars, t0)?;
                        let f1 = self.rhs(a.x1, a.u, a.vars, t1)?;
                        let xm: Vec<Sym> = (0..nx)
                            .map(|i| (a.x0[i] + a.x1[i]) * 0.5 + h * 0.125 * (f0[i] - f1[i]))
                            .collect();
                        let fm = self.rhs(&self.with_nodes(xm, a), a.u, a.vars, tm)?;
                        out.extend((0..nx).map(|i| {
                            step(
                                a.x1[i],
                                a.x0[i],
                                (f0[i] + fm[i] * 4.0 + f1[i]) * (1.0 / 6.0),
                            )
                        }));
                    }
                },
                Dynamics::Implicit => {
                    let s = |j: usize| &a.w[j * nx..(j + 1) * nx];
                    match integrator {
                        Integrator::Euler | Integrator::BackwardEuler => {
                            let (x, t) = if integrator == Integrator::Euler {
                                (a.x0, t0)
                            } else {
                                (a.x1, t1)
                            };
                            out.extend(self.residual(x, a.u, a.vars, t, s(0))?);
                            out.extend((0..nx).map(|i| step(a.x1[i], a.x0[i], s(0)[i])));
                        }
                        Integrator::Trapezoidal => {
                            out.extend(self.residual(a.x0, a.u, a.vars, t0, s(0))?);
                            out.extend(self.residual(a.x1, a.u, a.vars, t1, s(1))?);
                            out.extend(
                                (0..nx).map(|i| step(a.x1[i], a.x0[i], (s(0)[i] + s(1)[i]) * 0.5)),
                            );
                        }
                        Integrator::HermiteSimpson => {
                            let (sa, sm, sb, xm) = (s(0), s(1), s(2), s(3));
                            let pm = self.with_nodes(xm.to_vec(), a);
                            out.extend(self.residual(a.x0, a.u, a.vars, t0, sa)?);
                            out.extend(self.residual(&pm, a.u, a.vars, tm, sm)?);
                            out.extend(self.residual(a.x1, a.u, a.vars, t1, sb)?);
                            out.extend((0..nx).map(|i| {
                                xm[i] - (a.x0[i] + a.x1[i]) * 0.5 - h * 0.125 * (sa[i] - sb[i])
                            }));
                            out.extend((0..nx).map(|i| {
                                step(
                                    a.x1[i],
                                    a.x0[i],
                                    (sa[i] + sm[i] * 4.0 + sb[i]) * (1.0 / 6.0),
                                )
                            }));
                        }
                    }
                }
            }
            Ok(out)
        })?;
        let m = function.n_outputs();
        Ok(StageFunction {
            function,
            placement: Placement::Intervals,
            bounds: Some((vec![0.0; m], vec![0.0; m])),
            label: DEFECT_LABEL.into(),
            span: self.model.dynamics.first().map(|eq| eq.span),
            shared_row: false,
            row_spans: Vec::new(),
        })
    }

    /// One constraint of the model as a stage function.
    pub fn constraint(&self, index: usize) -> LowerResult<StageFunction> {
        let c = &self.model.constraints[index];
        let n = self.model.intervals;
        if c.uses.has(Uses::DER) {
            return Err(error(
                c.span,
                "constraints on `der` cannot be transcribed yet",
            ));
        }
        let uses_control = c.uses.has(Uses::CONTROL);
        let points = c.points(n);
        let placement = if uses_control {
            Placement::Points(points)
        } else {
            Placement::PointsNoControl(points)
        };
        let mut lower_bounds = Vec::new();
        let mut upper_bounds = Vec::new();
        let rows = c.rows;
        let function = self.trace(&format!("constraint{index}"), |a| {
            let (t_final, _) = self.horizon(a.vars);
            let t = a.tau * t_final;
            let mut lower = self.lowerer(a.x0, Some(a.u), a.vars, t, None);
            let mut out = Vec::new();
            let mut push = |vals: Vec<Sym>, lo: Vec<f64>, hi: Vec<f64>| {
                out.extend(vals);
                lower_bounds.extend(lo);
                upper_bounds.extend(hi);
            };
            let constant = |e: &Expr| e.as_const().map(|v| broadcast(&v.data, rows));
            match &c.kind {
                ConstraintKind::Compare { lhs, op, rhs } => {
                    let (body, bound, op) = match (constant(rhs), constant(lhs)) {
                        (Some(b), _) => (lower.lower(lhs)?.data, b, *op),
                        (None, Some(b)) => (lower.lower(rhs)?.data, b, flip(*op)),
                        (None, None) => {
                            let (l, r) = (lower.lower(lhs)?, lower.lower(rhs)?);
                            (difference(&l, &r), vec![0.0; rows], *op)
                        }
                    };
                    let body = broadcast(&body, rows);
                    let inf = vec![f64::INFINITY; rows];
                    let (lo, hi) = match op {
                        RelOp::Eq => (bound.clone(), bound),
                        RelOp::Le => (inf.iter().map(|x| -x).collect(), bound),
                        RelOp::Ge => (bound, inf),
                    };
                    push(body, lo, hi);
                }
                ConstraintKind::Between {
                    lower: lo,
                    body,
                    upper: hi,
                } => {
                    let b = broadcast(&lower.lower(body)?.data, rows);
                    match (constant(lo), constant(hi)) {
                        (Some(l), Some(u)) => push(b, l, u),
                        _ => {
                            let l = broadcast(&lower.lower(lo)?.data, rows);
                            let u = broadcast(&lower.lower(hi)?.data, rows);
                            let inf = vec![f64::INFINITY; rows];
                            let zero = vec![0.0; rows];
                            push(
                                (0..rows).map(|i| b[i] - l[i]).collect(),
                                zero.clone(),
                                inf.clone(),
                            );
                            push((0..rows).map(|i| u[i] - b[i]).collect(), zero, inf);
                        }
                    }
                }
            }
            Ok(out)
        })?;
        Ok(StageFunction {
            function,
            placement,
            bounds: Some((lower_bounds, upper_bounds)),
            label: format!(
                "constraint {index} ({})",
                match c.timing {
                    Timing::Start => "at start".to_string(),
                    Timing::End => "at end".to_string(),
                    Timing::At(k) => format!("at mesh point {k}"),
                    Timing::Always => "always".to_string(),
                }
            ),
            span: Some(c.span),
            shared_row: false,
            row_spans: Vec::new(),
        })
    }

    /// The objective as stage functions: interval terms (`sum`, `integral`) and point
    /// terms (`final`, vars), signs already those of a minimisation.
    pub fn objective(&self) -> LowerResult<Vec<StageFunction>> {
        match &self.model.objective.expr {
            Some(expr) => self.objective_terms(self.model.objective.sense, expr),
            None => Ok(Vec::new()),
        }
    }

    /// The stage functions of objective `expr` of `sense`, in the signs of a
    /// minimisation.
    pub fn objective_terms(
        &self,
        sense: crate::check::ir::Sense,
        expr: &Expr,
    ) -> LowerResult<Vec<StageFunction>> {
        let sign = sense.sign();
        let mut terms = Vec::new();
        split_terms(expr, sign, &mut terms)?;
        let interval: Vec<_> = terms
            .iter()
            .filter(|(_, e)| {
                matches!(
                    e.kind,
                    ExprKind::Aggregate(Aggregate::MeshSum | Aggregate::Integral, _)
                )
            })
            .collect();
        let point: Vec<_> = terms
            .iter()
            .filter(|(_, e)| {
                !matches!(
                    e.kind,
                    ExprKind::Aggregate(Aggregate::MeshSum | Aggregate::Integral, _)
                )
            })
            .collect();
        let mut stages = Vec::new();
        if !interval.is_empty() {
            let function = self.trace("objective_intervals", |a| {
                let mut total = Sym::constant(0.0);
                for (scale, e) in &interval {
                    let ExprKind::Aggregate(kind, body) = &e.kind else {
                        unreachable!()
                    };
                    let value = match kind {
                        Aggregate::MeshSum => {
                            let (t_final, _) = self.horizon(a.vars);
                            self.scalar_at(body, a.x0, a.u, a.vars, a.tau * t_final)?
                        }
                        _ => self.quadrature(body, a)?,
                    };
                    total += value * *scale;
                }
                Ok(vec![total])
            })?;
            stages.push(StageFunction {
                function,
                placement: Placement::Intervals,
                bounds: None,
                label: "the objective's interval terms".into(),
                span: None,
                shared_row: false,
                row_spans: Vec::new(),
            });
        }
        if !point.is_empty() {
            let n = self.model.intervals;
            let function = self.trace("objective_final", |a| {
                let (t_final, _) = self.horizon(a.vars);
                let mut total = Sym::constant(0.0);
                for (scale, e) in &point {
                    let body = match &e.kind {
                        ExprKind::Aggregate(Aggregate::Final, body) => body,
                        _ => *e,
                    };
                    total += self.scalar_at(body, a.x0, a.u, a.vars, t_final)? * *scale;
                }
                Ok(vec![total])
            })?;
            stages.push(StageFunction {
                function,
                placement: Placement::Points(vec![n]),
                bounds: None,
                label: "the objective's final terms".into(),
                span: None,
                shared_row: false,
                row_spans: Vec::new(),
            });
        }
        Ok(stages)
    }

    fn scalar_at(&self, e: &Expr, x: &[Sym], u: &[Sym], vars: &[Sym], t: Sym) -> LowerResult<Sym> {
        let v = self.lowerer(x, Some(u), vars, t, None).lower(e)?;
        match v.data.as_slice() {
            [s] => Ok(*s),
            _ => Err(error(
                e.span,
                format!("an objective term must be real, not {}", v.shape),
            )),
        }
    }

    /// `integral(e)` over one interval with the integrator's quadrature.
    fn quadrature(&self, e: &Expr, a: &Args) -> LowerResult<Sym> {
        let (t_final, h) = self.horizon(a.vars);
        let t0 = a.tau * t_final;
        let at = |x: &[Sym], t: Sym| self.scalar_at(e, x, a.u, a.vars, t);
        Ok(match self.model.integrator {
            Integrator::Euler => h * at(a.x0, t0)?,
            Integrator::BackwardEuler => h * at(a.x1, t0 + h)?,
            Integrator::Trapezoidal => h * 0.5 * (at(a.x0, t0)? + at(a.x1, t0 + h)?),
            Integrator::HermiteSimpson => {
                let xm = self.midpoint(a)?;
                h * (1.0 / 6.0) * (at(a.x0, t0)? + at(&xm, t0 + h * 0.5)? * 4.0 + at(a.x1, t0 + h)?)
            }
        })
    }

    /// The Hermite-Simpson midpoint of an interval as a point block: the midpoint state
    /// and the node controls' midpoint values.
    fn midpoint(&self, a: &Args) -> LowerResult<Vec<Sym>> {
        let nx = self.layout.nx;
        let xm = match self.dynamics {
            Dynamics::Implicit => a.w[3 * nx..4 * nx].to_vec(),
            Dynamics::Explicit => {
                let (t_final, h) = self.horizon(a.vars);
                let t0 = a.tau * t_final;
                let f0 = self.rhs(a.x0, a.u, a.vars, t0)?;
                let f1 = self.rhs(a.x1, a.u, a.vars, t0 + h)?;
                (0..nx)
                    .map(|i| (a.x0[i] + a.x1[i]) * 0.5 + h * 0.125 * (f0[i] - f1[i]))
                    .collect()
            }
        };
        Ok(self.with_nodes(xm, a))
    }

    /// The point block of an interval's midpoint: the states `xm` followed by the node
    /// controls' midpoint values in `w` (empty without node controls).
    fn with_nodes(&self, mut xm: Vec<Sym>, a: &Args) -> Vec<Sym> {
        let nc = self.layout.nc;
        if nc > 0 {
            xm.extend_from_slice(&a.w[self.node_midpoints..self.node_midpoints + nc]);
        }
        xm
    }

    /// Ranges of the per-interval slopes and midpoint in `w` (implicit dynamics).
    pub fn w_blocks(&self) -> Vec<Range<usize>> {
        let nx = self.layout.nx;
        (0..self.slopes / nx.max(1))
            .map(|j| j * nx..(j + 1) * nx)
            .collect()
    }
}

/// `l - r` entry-wise, a scalar side broadcast.
pub(super) fn difference(l: &Val, r: &Val) -> Vec<Sym> {
    let n = l.data.len().max(r.data.len());
    let at = |v: &Val, i: usize| {
        if v.data.len() == 1 {
            v.data[0]
        } else {
            v.data[i]
        }
    };
    (0..n).map(|i| at(l, i) - at(r, i)).collect()
}

pub(super) fn broadcast<T: Copy>(v: &[T], rows: usize) -> Vec<T> {
    if v.len() == 1 && rows != 1 {
        vec![v[0]; rows]
    } else {
        v.to_vec()
    }
}

fn flip(op: RelOp) -> RelOp {
    match op {
        RelOp::Eq => RelOp::Eq,
        RelOp::Le => RelOp::Ge,
        RelOp::Ge => RelOp::Le,
    }
}

/// Splits the objective into `scale * term` where a term is an aggregate or free of them.
fn split_terms<'e>(e: &'e Expr, scale: f64, out: &mut Vec<(f64, &'e Expr)>) -> LowerResult<()> {
    use crate::check::ir::BinOp;
    if !e.uses.has(Uses::AGGREGATE) || matches!(e.kind, ExprKind::Aggregate(..)) {
        out.push((scale, e));
        return Ok(());
    }
    let constant = |e: &Expr| e.as_const().and_then(|v| v.as_scalar());
    match &e.kind {
        ExprKind::Neg(a) => split_terms(a, -scale, out),
        ExprKind::Binary(BinOp::Add, a, b) => {
            split_terms(a, scale, out)?;
            split_terms(b, scale, out)
        }
        ExprKind::Binary(BinOp::Sub, a, b) => {
            split_terms(a, scale, out)?;
            split_terms(b, -scale, out)
        }
        ExprKind::Binary(BinOp::Mul | BinOp::ElemMul, a, b) if constant(a).is_some() => {
            split_terms(b, scale * constant(a).unwrap_or(1.0), out)
        }
        ExprKind::Binary(BinOp::Mul | BinOp::ElemMul, a, b) if constant(b).is_some() => {
            split_terms(a, scale * constant(b).unwrap_or(1.0), out)
        }
        ExprKind::Binary(BinOp::Div | BinOp::ElemDiv, a, b) if constant(b).is_some() => {
            split_terms(a, scale / constant(b).unwrap_or(1.0), out)
        }
        _ => Err(Box::new(
            Diagnostic::error(e.span, "this objective cannot be split into terms")
                .with_label("an aggregate inside a nonlinear expression")
                .with_note("write the objective as a sum of constant multiples of `sum(..)`, `integral(..)`, `final(..)` and var terms"),
        )),
    }
}
