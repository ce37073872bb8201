//! Gains the counterpart computes instead of leaving them decisions: those that coefficient
//! equations select (eliminated), and those a set sees only through `K E` (reduced).

use crate::ad::symbolic::ForwardSweep;
use crate::check::ir::{ControlId, DecisionId, Model, RobustBlock};
use crate::graph::{NodeId, Sym, with_active_graph};

/// The Moore-Penrose pseudo-inverse `E+` (nphi x nf, row-major) of `E` (nf x nphi), by
/// the SVD, so that a rank-deficient `E` has one too: `K = G E+` then spans every `K E`
/// (`G E+ E` is `G` on the row space of `E`) and is the least-norm gain for it.
/// Singular values below 1e-12 of the largest (times the size) count as zero.
pub(super) fn pseudo_inverse(e: &crate::check::ir::Value) -> Option<Vec<f64>> {
    let (nf, nphi) = (e.shape.rows, e.shape.cols);
    let m = nalgebra::DMatrix::from_row_slice(nf, nphi, &e.data);
    let svd = m.svd(true, true);
    let largest = svd.singular_values.iter().fold(0.0f64, |a, s| a.max(*s));
    let p = svd
        .pseudo_inverse((1e-12 * largest * nf.max(nphi) as f64).max(f64::MIN_POSITIVE))
        .ok()?;
    Some(
        (0..nphi)
            .flat_map(|i| (0..nf).map(move |j| (i, j)))
            .map(|(i, j)| p[(i, j)])
            .collect(),
    )
}

/// The control gains of `block` that its coefficient equations determine explicitly: each
/// entry of the gain enters exactly one equation, with a constant non-zero coefficient,
/// and no two entries (of any chosen gain) share an equation. Then the equation
/// `alpha g + rest = 0` gives `g = -rest / alpha` (the paper's eq. 29 for K_tau, found
/// here from the model text). Per chosen gain: each entry's equation index and alpha.
pub(super) fn selections(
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
