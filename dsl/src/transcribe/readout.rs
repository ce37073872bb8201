//! Reading a solution vector back by name and mesh point.

use super::Transcription;
use crate::check::ir::{Decl, Horizon, Model};

/// One declaration's values: `values[k][i]` is entry i at mesh point (or interval) k.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub len: usize,
    pub values: Vec<Vec<f64>>,
}

/// The decisions of a solution, by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Mesh times t_0..t_N.
    pub times: Vec<f64>,
    /// States at the N + 1 mesh points.
    pub states: Vec<Series>,
    /// Controls on the N intervals.
    pub controls: Vec<Series>,
    /// Vars (one value each).
    pub vars: Vec<Series>,
}

fn series(decls: &[Decl], z: &[f64], offsets: impl Iterator<Item = usize>) -> Vec<Series> {
    let starts: Vec<usize> = offsets.collect();
    let mut out = Vec::new();
    let mut within = 0;
    for d in decls {
        let len = d.shape.len();
        out.push(Series {
            name: d.name.clone(),
            len,
            values: starts
                .iter()
                .map(|&s| z[s + within..s + within + len].to_vec())
                .collect(),
        });
        within += len;
    }
    out
}

impl Transcription {
    /// The trajectory held in the decision vector `z`.
    pub fn trajectory(&self, model: &Model, z: &[f64]) -> Trajectory {
        let l = self.layout;
        let vars = series(&model.vars, z, std::iter::once(l.vars()));
        let horizon = match model.horizon {
            Horizon::Fixed(t) => t,
            Horizon::Free(id) => vars[id.0].values[0][0],
        };
        let n = l.intervals;
        Trajectory {
            times: (0..=n).map(|k| horizon * k as f64 / n as f64).collect(),
            states: series(&model.states, z, (0..=n).map(|k| l.x(k))),
            controls: series(&model.controls, z, (0..n).map(|k| l.u(k))),
            vars,
        }
    }
}
