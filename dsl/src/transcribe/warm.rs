//! Warm starts from a previous solution (`solution.json` of `brace solve`).
//!
//! The same mesh (and the same NLP size): the previous decision vector and multipliers
//! are taken whole. Another number of intervals: states are interpolated linearly in
//! normalised time `t / T`, controls are sampled (piecewise constant), node controls
//! interpolated like states, vars copied; the interval unknowns of implicit dynamics and
//! the node controls' midpoints are rebuilt from the mesh points, and the solver starts
//! its multipliers afresh.

use serde_json::Value;

use super::Transcription;
use crate::check::ir::{Decl, Model};

fn number_list(v: &Value, len: usize) -> Option<Vec<f64>> {
    match v {
        Value::Number(n) if len == 1 => Some(vec![n.as_f64()?]),
        Value::Array(xs) if xs.len() == len => xs.iter().map(Value::as_f64).collect(),
        _ => None,
    }
}

/// `series[name]` as one row per mesh point (or interval), each of `d.shape.len()` numbers.
fn rows(section: &Value, d: &Decl) -> Result<Vec<Vec<f64>>, String> {
    let items = section
        .get(&d.name)
        .and_then(Value::as_array)
        .ok_or_else(|| format!("the initial solution has no values for `{}`", d.name))?;
    items
        .iter()
        .map(|v| {
            number_list(v, d.shape.len()).ok_or_else(|| {
                format!(
                    "`{}` in the initial solution is not {} numbers per point",
                    d.name,
                    d.shape.len()
                )
            })
        })
        .collect()
}

/// The linear interpolation of mesh-point rows `old` (at least two) at `k / n` of the horizon.
fn interpolate(old: &[Vec<f64>], k: usize, n: usize) -> Vec<f64> {
    let s = k as f64 / n as f64 * (old.len() - 1) as f64;
    let i = (s.floor() as usize).min(old.len() - 2);
    let w = s - i as f64;
    old[i]
        .iter()
        .zip(&old[i + 1])
        .map(|(a, b)| a + w * (b - a))
        .collect()
}

/// The row of interval rows `old` (at least one) that holds at `k / n` of the horizon,
/// sampled at the middle of interval `k` (`mid`) or at mesh point `k`.
fn sample(old: &[Vec<f64>], k: usize, n: usize, mid: bool) -> &[f64] {
    let at = (k as f64 + if mid { 0.5 } else { 0.0 }) / n as f64;
    &old[((at * old.len() as f64) as usize).min(old.len() - 1)]
}

impl Transcription {
    /// Takes the initial point (and, on the same mesh, the multipliers) from `solution`.
    pub fn warm_start(&mut self, model: &Model, solution: &Value) -> Result<(), String> {
        self.start_from(model, solution, false)
    }

    /// Takes the decisions that `solution` (of another case of the model) names from it;
    /// the others keep their initial guesses, and the solver starts its multipliers
    /// afresh (the constraints may differ).
    pub fn start_from_case(&mut self, model: &Model, solution: &Value) -> Result<(), String> {
        self.start_from(model, solution, true)
    }

    fn start_from(
        &mut self,
        model: &Model,
        solution: &Value,
        other_case: bool,
    ) -> Result<(), String> {
        let l = self.layout;
        let n = l.intervals;
        let nlp = &mut self.nlp;
        let same_nlp = solution["intervals"].as_u64() == Some(n as u64)
            && solution["nlp"]["x"].as_array().map(Vec::len) == Some(nlp.n);
        let how = if other_case {
            crate::solution_file::Match::OtherCase
        } else {
            crate::solution_file::Match::SameModel {
                series_needed: !same_nlp,
            }
        };
        crate::solution_file::check_for_model(solution, model, how)?;
        let same_mesh = solution["intervals"].as_u64() == Some(n as u64)
            && solution["integrator"].as_str() == Some(model.integrator.name());
        if let Some(given) = solution["nlp"]["x"].as_array().map(Vec::len)
            && same_mesh
            && !other_case
            && given != nlp.n
        {
            return Err(format!(
                "`nlp.x` has {given} entries, but on the same mesh and integrator this problem \
                 has {} variables (remove `nlp` from the file to start from its states)",
                nlp.n
            ));
        }
        // Decisions missing from another case's solution keep their guesses (`None`).
        let known =
            |section: &str, d: &Decl| !other_case || solution[section].get(&d.name).is_some();
        let previous = |section: &str, d: &Decl| -> Result<Option<Vec<Vec<f64>>>, String> {
            match known(section, d) {
                true => rows(&solution[section], d).map(Some),
                false => Ok(None),
            }
        };
        if same_nlp && !other_case {
            let x = number_list(&solution["nlp"]["x"], nlp.n)
                .ok_or("`nlp.x` is not a list of numbers")?;
            nlp.x_init = x;
            let m = nlp.g_lower.len();
            let mult = &solution["multipliers"];
            if let (Some(lambda), Some(zl), Some(zu)) = (
                number_list(&mult["constraints"], m),
                number_list(&mult["bounds_lower"], nlp.n),
                number_list(&mult["bounds_upper"], nlp.n),
            ) {
                nlp.multipliers = Some((lambda, zl, zu));
            } else if let Some(given) = mult["constraints"].as_array().map(Vec::len)
                && given != m
            {
                // The same variables but other constraints: not this problem's duals.
                return Err(format!(
                    "`multipliers.constraints` has {given} entries, but the problem has {m} constraints"
                ));
            }
            return Ok(());
        }
        // In the model's units (K, not radius * K), as the solution holds them.
        let mut x = nlp.x_init.clone();
        self.gains.from_nlp(model, &l, &mut x);
        let mut offset = 0;
        for d in &model.states {
            let Some(old) = previous("states", d)? else {
                offset += d.shape.len();
                continue;
            };
            if old.len() < 2 {
                return Err(format!("`{}` needs at least two mesh points", d.name));
            }
            for k in 0..=n {
                let row = interpolate(&old, k, n);
                x[l.x(k) + offset..l.x(k) + offset + d.shape.len()].copy_from_slice(&row);
            }
            offset += d.shape.len();
        }
        // Node controls: mesh-point values interpolated; from a solution where the control
        // was piecewise constant (one row per interval), sampled.
        let old_intervals = solution["intervals"].as_u64().map(|m| m as usize);
        let mut offset = 0;
        for d in &model.node_controls {
            let Some(old) = previous("controls", d)? else {
                offset += d.shape.len();
                continue;
            };
            if old.is_empty() {
                return Err(format!(
                    "`{}` has no values in the initial solution",
                    d.name
                ));
            }
            let at_nodes = old.len() >= 2 && old_intervals != Some(old.len());
            for k in 0..=n {
                let row = if at_nodes {
                    interpolate(&old, k, n)
                } else {
                    sample(&old, k, n, false).to_vec()
                };
                x[l.c(k) + offset..l.c(k) + offset + d.shape.len()].copy_from_slice(&row);
            }
            offset += d.shape.len();
        }
        let mut offset = 0;
        for d in &model.controls {
            let Some(old) = previous("controls", d)? else {
                offset += d.shape.len();
                continue;
            };
            if old.is_empty() {
                return Err(format!(
                    "`{}` has no intervals in the initial solution",
                    d.name
                ));
            }
            for k in 0..n {
                let row = sample(&old, k, n, true);
                x[l.u(k) + offset..l.u(k) + offset + d.shape.len()].copy_from_slice(row);
            }
            offset += d.shape.len();
        }
        let mut offset = 0;
        for d in &model.vars {
            if !known("vars", d) {
                offset += d.shape.len();
                continue;
            }
            let v = number_list(&solution["vars"][&d.name], d.shape.len())
                .ok_or_else(|| format!("the initial solution has no value for `{}`", d.name))?;
            x[l.vars() + offset..l.vars() + offset + d.shape.len()].copy_from_slice(&v);
            offset += d.shape.len();
        }
        // Interval unknowns: slopes from the state differences, the midpoint as the average.
        let times = self.trajectory(model, &x).times;
        let h = times[1] - times[0];
        let nx = l.nx;
        for k in 0..n {
            for j in 0..self.slopes / nx.max(1) {
                for i in 0..nx {
                    let (a, b) = (x[l.x(k) + i], x[l.x(k + 1) + i]);
                    x[l.w(k) + j * nx + i] = if j == 3 { 0.5 * (a + b) } else { (b - a) / h };
                }
            }
        }
        if model.integrator.has_midpoint() {
            for k in 0..n {
                for i in 0..l.nc {
                    let (a, b) = (x[l.c(k) + i], x[l.c(k + 1) + i]);
                    x[l.w(k) + self.node_midpoints + i] = 0.5 * (a + b);
                }
            }
        }
        self.gains.to_nlp(model, &l, &mut x);
        let nlp = &mut self.nlp;
        for (i, v) in x.iter_mut().enumerate() {
            *v = v.clamp(nlp.x_lower[i], nlp.x_upper[i]);
        }
        nlp.x_init = x;
        nlp.multipliers = None;
        Ok(())
    }
}
