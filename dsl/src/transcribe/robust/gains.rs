//! How the NLP holds robust gains: scaled by a decision radius, or derived (fixed entries
//! computed from the other decisions).

use crate::check::ir::{ControlId, DecisionId, Model};
use crate::graph::Function;
use crate::transcribe::layout::Layout;
use crate::transcribe::lower::{LowerResult, offsets_of};
use crate::transcribe::stages::Builder;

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
    x.extend_from_slice(&z[l.x(k)..l.x(k) + l.point()]);
    x.extend_from_slice(&z[l.u(k)..l.u(k) + l.nu]);
    x.extend_from_slice(&z[l.w(k)..l.w(k) + l.nw]);
    x.extend_from_slice(&z[l.x(k + 1)..l.x(k + 1) + l.point()]);
    x.extend_from_slice(&z[l.vars()..l.vars() + l.nv]);
    x.push(k as f64 / l.intervals as f64);
    x
}

impl RobustGains {
    /// `derived[b]`: block b's derived gains, as its counterpart returned them.
    pub(in crate::transcribe) fn new(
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
