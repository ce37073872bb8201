//! `suf_lp`: an upper estimate of the true SUF, where the recourse may respond to the
//! disturbance in any way it can, one direction of the unit set at a time.
//!
//! For a direction χ: `alpha(χ) = max alpha >= 0` such that some recourse rejects
//! `f = alpha E χ`: `a_i + B_i delta + alpha C_i E χ <= 0` for the inequalities (`= 0`
//! for the equations). The disturbances a recourse can reject form a convex set that
//! holds 0, so the true SUF is the minimum of `alpha(χ)` over the unit set's boundary,
//! and a sampled minimum can only over-estimate it. The affine policy is one recourse,
//! so `suf_affine <= alpha(χ)` for every χ.
//!
//! Which recourse: when the gains' matrices `D_j` span every nd x nf matrix (a full gain
//! `u += K * f`), any delta is `D(K) f` for some K, and delta is free. Otherwise the
//! recourse's structure is kept: `delta = D0 f + sum_j gamma_j D_j f` with per-direction
//! gains gamma, i.e. `a_i + alpha p_i'χ + sum_j eta_j q_ij'χ` with `eta = alpha gamma`.

use super::conic::{Conic, Outcome};
use super::socp::Coefficients;

/// One row of a direction's LP: equation, nominal part, (variable, coefficient) pairs.
type LpRow = (bool, f64, Vec<(usize, f64)>);

/// The data of the per-direction LPs at one point.
pub enum Lp<'c> {
    /// delta free: per row (equation, a, `E' C_i'` in φ, `B_i`).
    Free {
        rows: Vec<(bool, f64, Vec<f64>, Vec<f64>)>,
        nd: usize,
    },
    /// The recourse's own structure (the SOCP's coefficients).
    Structured(&'c Coefficients),
}

impl Lp<'_> {
    /// `alpha(χ)`: infinite when no row limits it.
    pub fn alpha(&self, chi: &[f64]) -> Result<f64, String> {
        let dot = |a: &[f64]| a.iter().zip(chi).map(|(x, y)| x * y).sum::<f64>();
        let (n, rows): (usize, Vec<LpRow>) = match self {
            Lp::Free { rows, nd } => (
                1 + nd,
                rows.iter()
                    .map(|(eq, a, g, b)| {
                        let mut e = vec![(0, dot(g))];
                        e.extend(
                            b.iter()
                                .enumerate()
                                .filter(|(_, v)| **v != 0.0)
                                .map(|(j, v)| (1 + j, *v)),
                        );
                        (*eq, *a, e)
                    })
                    .collect(),
            ),
            Lp::Structured(c) => (
                1 + c.ng,
                c.rows
                    .iter()
                    .map(|r| {
                        let mut e = vec![(0, dot(&r.p))];
                        e.extend(r.q.iter().map(|(j, q)| (1 + j, dot(q))));
                        (r.equation, r.a, e)
                    })
                    .collect(),
            ),
        };
        let mut q = vec![0.0; n];
        q[0] = -1.0;
        let mut c = Conic::new(n, q);
        let mut inequalities = Vec::new();
        for (equation, a, e) in rows {
            let e: Vec<(usize, f64)> = e.into_iter().filter(|(_, v)| *v != 0.0).collect();
            if e.is_empty() {
                // Holds at every alpha (its nominal part was checked).
                continue;
            }
            if equation {
                c.equal([(e, -a)]);
            } else {
                inequalities.push((e, -a));
            }
        }
        inequalities.push((vec![(0, -1.0)], 0.0));
        c.at_most(inequalities);
        match c.solve()? {
            Outcome::Solved { x, .. } => Ok(x[0].max(0.0)),
            Outcome::Unbounded => Ok(f64::INFINITY),
            Outcome::Infeasible => Err(
                "a direction's LP is infeasible although alpha = 0 satisfies it (numerical trouble)"
                    .into(),
            ),
        }
    }
}

/// The minimum of `alpha(χ)` over the directions tried, skipping the LP of a direction
/// whose affine lower bound already reaches the minimum found: gains K that satisfy the
/// equations are one recourse, so `alpha(χ) >= min over rows of -a_i / (w_i'χ)` (rows
/// with `w_i'χ > 0`, `w_i = E'(C_i + B_i D(K))'`), and such a direction cannot lower the
/// minimum. The bound is computed from the rows themselves, not from the SOCP's
/// coefficients, so a wrong SOCP cannot hide a direction.
pub struct Search<'a> {
    lp: Option<&'a Lp<'a>>,
    /// Per inequality row: `-a_i` and `w_i(K)`; `None` when K is unknown (radius 0).
    bound_rows: Option<Vec<(f64, Vec<f64>)>>,
    best: (f64, Vec<f64>),
    pub lps: usize,
    pub considered: usize,
}

impl<'a> Search<'a> {
    /// `bound_rows`: per inequality row, `-a_i` and `w_i = E'(C_i + B_i D(K))'` for
    /// gains K that satisfy every equation (then the affine policy is one recourse);
    /// `None` for no pruning.
    pub fn new(lp: &'a Lp<'a>, bound_rows: Option<Vec<(f64, Vec<f64>)>>) -> Search<'a> {
        Search {
            lp: Some(lp),
            bound_rows,
            best: (f64::INFINITY, Vec::new()),
            lps: 0,
            considered: 0,
        }
    }

    /// A search that found `alpha = inf` (the affine program is unbounded).
    pub fn unbounded() -> Search<'static> {
        Search {
            lp: None,
            bound_rows: None,
            best: (f64::INFINITY, Vec::new()),
            lps: 0,
            considered: 0,
        }
    }

    /// The affine policy's `alpha` along `chi`, a lower bound of `alpha(chi)`.
    pub fn lower_bound(&self, chi: &[f64]) -> f64 {
        let Some(rows) = &self.bound_rows else {
            return 0.0;
        };
        let mut bound = f64::INFINITY;
        for (minus_a, w) in rows {
            let s: f64 = w.iter().zip(chi).map(|(x, y)| x * y).sum();
            if s > 0.0 {
                bound = bound.min(minus_a.max(0.0) / s);
            }
        }
        bound
    }

    /// `alpha(chi)` when it may lower the minimum (then the minimum is updated), `None`
    /// when its lower bound already reaches it.
    pub fn try_direction(&mut self, chi: &[f64]) -> Result<Option<f64>, String> {
        let Some(lp) = self.lp else {
            return Ok(None);
        };
        self.considered += 1;
        if !self.best.1.is_empty() && self.lower_bound(chi) >= self.best.0 {
            return Ok(None);
        }
        self.lps += 1;
        let v = lp.alpha(chi)?;
        if v < self.best.0 || self.best.1.is_empty() {
            self.best = (v, chi.to_vec());
        }
        Ok(Some(v))
    }

    /// The minimum found and its direction.
    pub fn best(&self) -> (f64, Vec<f64>) {
        self.best.clone()
    }
}
