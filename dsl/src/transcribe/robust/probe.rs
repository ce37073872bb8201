//! The check that a disturbed dynamics equation restates the problem's dynamics.

use super::is_equation;
use crate::check::ir::{RobustBlock, Uses};
use crate::graph::{Function, Sym};
use crate::transcribe::lower::LowerResult;
use crate::transcribe::stages::{Builder, Dynamics};

impl Builder<'_> {
    /// An equation with `der` in a robust block is the dynamics under the disturbance:
    /// its nominal part (f = 0) must be one of the problem's dynamics rows (or hold
    /// identically given explicit dynamics), else the block states something the
    /// counterpart would silently drop. Checked numerically at a few pseudo-random points.
    pub(super) fn check_disturbed_dynamics(&self, block: &RobustBlock) -> LowerResult<()> {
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
