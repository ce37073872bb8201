//! Gains the counterpart computes instead of leaving them decisions: those that coefficient
//! equations select (eliminated), and those a set sees only through `K E` (reduced).

use crate::ad::symbolic::ForwardSweep;
use crate::check::ir::{ControlId, DecisionId, Model, RobustBlock};
use crate::graph::{NodeId, Sym, with_active_graph};

/// How a gain `K` (rows x nf) that the rows see only through `K E` (E nf x nphi) is held
/// in the NLP: `K = G Q` with G its first `r` columns, r = rank(E), and Q (r x nf,
/// row-major) returned with r. Then `K E = G Q E` spans every `K E` with no entry of G
/// unseen, and K is the least-norm gain for it. With full column rank (r = nphi),
/// Q = E+ = (E'E)^-1 E' and G = K E; otherwise, from the SVD E = U S V', Q = S_r^-1 U_r'
/// and G = K U_r S_r (the pseudo-inverse's r columns that a row can see). Singular values
/// below 1e-12 of the largest (times the size) count as zero; `None` if the SVD fails.
pub(super) fn reduction(e: &crate::check::ir::Value) -> Option<(usize, Vec<f64>)> {
    let (nf, nphi) = (e.shape.rows, e.shape.cols);
    let m = nalgebra::DMatrix::from_row_slice(nf, nphi, &e.data);
    // nalgebra stores by column: the transpose's storage is the row-major order
    let row_major = |q: &nalgebra::DMatrix<f64>| q.transpose().as_slice().to_vec();
    let svd = m.clone().svd(true, false);
    let largest = svd.singular_values.iter().fold(0.0f64, |a, s| a.max(*s));
    let tiny = 1e-12 * largest * nf.max(nphi) as f64;
    let rank = svd.singular_values.iter().filter(|&&s| s > tiny).count();
    if rank == nphi {
        let inverse = (m.transpose() * &m).try_inverse()?;
        return Some((rank, row_major(&(inverse * m.transpose()))));
    }
    let u = svd.u?;
    let mut q = nalgebra::DMatrix::zeros(rank, nf);
    let mut kept = 0;
    for (c, &s) in svd.singular_values.iter().enumerate() {
        if s > tiny {
            for j in 0..nf {
                q[(kept, j)] = u[(j, c)] / s;
            }
            kept += 1;
        }
    }
    Some((rank, row_major(&q)))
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
