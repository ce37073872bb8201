//! Reading a solution vector back by name and mesh point.

use super::Transcription;
use crate::check::ir::{Decl, Horizon, Model};

/// One declaration's values: `values[k][i]` is entry i at mesh point (or interval) k.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub len: usize,
    pub values: Vec<Vec<f64>>,
    /// Per entry: its label (`q.LF_HAA`, `lambda[3]`, `K[1, 2]`) and bounds.
    pub labels: Vec<String>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// A matrix with more than one row and column (gains).
    pub is_matrix: bool,
}

/// The decisions of a solution, by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Mesh times t_0..t_N.
    pub times: Vec<f64>,
    /// States at the N + 1 mesh points.
    pub states: Vec<Series>,
    /// Piecewise-constant controls on the N intervals.
    pub controls: Vec<Series>,
    /// Node controls at the N + 1 mesh points (linear in between; Hermite-Simpson's
    /// midpoint values are in the decision vector only).
    pub node_controls: Vec<Series>,
    /// Vars (one value each).
    pub vars: Vec<Series>,
}

impl Trajectory {
    /// The state, control, node control or var called `name` (names are unique).
    ///
    /// ```
    /// let src = "problem hop {\n  horizon 1\n  mesh 4\n  state x: real init 2\n  \
    ///            control u: real init 0.5\n  dynamics { der(x) == u }\n  minimize final(x)\n}";
    /// use brace_solvers::Nlp;
    /// let compiled = brace_dsl::compile(src).unwrap();
    /// let t = brace_dsl::transcribe::transcribe(&compiled.model).unwrap();
    /// let mut z = vec![0.0; t.nlp.num_variables()];
    /// t.nlp.initial_point(&mut z);
    /// let traj = t.trajectory(&compiled.model, &z);
    /// let u = traj.get("u").unwrap();
    /// assert_eq!(u.values, vec![vec![0.5]; 4]); // one value per interval
    /// assert_eq!(traj.get("x").unwrap().values.len(), 5); // one per mesh point
    /// assert!(traj.get("y").is_none());
    /// ```
    pub fn get(&self, name: &str) -> Option<&Series> {
        self.states
            .iter()
            .chain(&self.controls)
            .chain(&self.node_controls)
            .chain(&self.vars)
            .find(|s| s.name == name)
    }

    /// Both kinds of control, piecewise constant first: the `controls` of the output
    /// files, where a node control is told by its N + 1 values.
    pub fn all_controls(&self) -> Vec<Series> {
        self.controls
            .iter()
            .chain(&self.node_controls)
            .cloned()
            .collect()
    }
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
            labels: (0..len).map(|i| d.entry_label(i)).collect(),
            lower: d.lower.data.clone(),
            upper: d.upper.data.clone(),
            is_matrix: d.shape.rows > 1 && d.shape.cols > 1,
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
    /// The trajectory held in the decision vector `z` (gains as K, not radius * K).
    pub fn trajectory(&self, model: &Model, z: &[f64]) -> Trajectory {
        let l = self.layout;
        let unscaled;
        let z = if self.gains.is_empty() {
            z
        } else {
            let mut copy = z.to_vec();
            self.gains.from_nlp(model, &l, &mut copy);
            unscaled = copy;
            &unscaled
        };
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
            node_controls: series(&model.node_controls, z, (0..=n).map(|k| l.c(k))),
            vars,
        }
    }
}
