//! The nominal values where a block's rows hold on each interval k: the states of mesh
//! point k (k + 1 for backward Euler, whose dynamics hold at the interval's end) with the
//! interval's controls, from a solution file read by name, or from the file's own
//! initial guess.
//!
//! Everything but a block's gains and its radius is held fixed by the check, so a
//! solution of another problem (one without the robust block, say) is fine as long as it
//! has the entries the block's rows need; absent entries are NaN and the caller decides
//! which of them matter ([`super::required_names`]).

use brace_solvers::Nlp;
use serde_json::Value;

use crate::check::ir::{Decl, Horizon, Integrator, Model};
use crate::transcribe::Transcription;

/// The mesh point whose states a block's rows see on interval `k`: where the first
/// collocation point of the dynamics is, so that `der` there is one of their slopes.
pub fn state_point(model: &Model, k: usize) -> usize {
    match model.integrator {
        Integrator::BackwardEuler => k + 1,
        _ => k,
    }
}

/// The values the rows of a block see on interval `k`.
#[derive(Debug, Clone)]
pub struct PointValues {
    /// States at the block's mesh point ([`state_point`]), concatenated in declaration
    /// order.
    pub x: Vec<f64>,
    /// Controls of interval k (gains as K, not radius * K).
    pub u: Vec<f64>,
    pub vars: Vec<f64>,
    /// The time of the block's mesh point.
    pub t: f64,
    /// The first slope unknown of implicit dynamics on interval k, when the decision
    /// vector holds it.
    pub slopes: Option<Vec<f64>>,
}

/// Where the nominal values came from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    InitialGuess,
    /// A solution file, with its constraint violation (max norm).
    Solution {
        violation: f64,
    },
}

#[derive(Debug, Clone)]
pub struct Nominal {
    /// One per interval k = 0..N-1.
    pub points: Vec<PointValues>,
    pub source: Source,
    /// Names absent from the solution (their entries are NaN).
    pub missing: Vec<String>,
    /// Params whose value in the solution differs from the problem's (`--set`).
    pub param_mismatches: Vec<String>,
}

impl Nominal {
    /// The constraint violation the values carry (0 for the initial guess, taken as is).
    pub fn violation(&self) -> f64 {
        match self.source {
            Source::InitialGuess => 0.0,
            Source::Solution { violation } => violation,
        }
    }
}

fn concat(parts: impl Iterator<Item = Vec<f64>>) -> Vec<f64> {
    parts.flatten().collect()
}

/// The initial guess of `model` as transcribed (`nlp.initial_point`).
pub fn from_guess(model: &Model, t: &Transcription) -> Nominal {
    let mut z = vec![0.0; t.nlp.num_variables()];
    t.nlp.initial_point(&mut z);
    let traj = t.trajectory(model, &z);
    let l = t.layout;
    let vars = concat(traj.vars.iter().map(|s| s.values[0].clone()));
    let points = (0..l.intervals)
        .map(|k| PointValues {
            x: concat(
                traj.states
                    .iter()
                    .map(|s| s.values[state_point(model, k)].clone()),
            ),
            u: concat(traj.controls.iter().map(|s| s.values[k].clone())),
            vars: vars.clone(),
            t: traj.times[state_point(model, k)],
            slopes: t.implicit.then(|| z[l.w(k)..l.w(k) + l.nx].to_vec()),
        })
        .collect();
    Nominal {
        points,
        source: Source::InitialGuess,
        missing: Vec::new(),
        param_mismatches: Vec::new(),
    }
}

/// One entry of a series: a number for a scalar, a list of `len` numbers otherwise.
fn numbers(v: &Value, len: usize) -> Option<Vec<f64>> {
    match v {
        Value::Number(n) if len == 1 => Some(vec![n.as_f64()?]),
        Value::Array(xs) if xs.len() == len => xs.iter().map(Value::as_f64).collect(),
        Value::Array(xs) if len == 1 && xs.len() == 1 => Some(vec![xs[0].as_f64()?]),
        _ => None,
    }
}

/// `section[d.name]` with `points` entries of `d.shape.len()` numbers, `None` when absent.
fn series(
    section: &Value,
    what: &str,
    d: &Decl,
    points: usize,
) -> Result<Option<Vec<Vec<f64>>>, String> {
    let Some(v) = section.get(&d.name) else {
        return Ok(None);
    };
    let items = v
        .as_array()
        .ok_or_else(|| format!("`{what}.{}` in the solution is not a list", d.name))?;
    if items.len() != points {
        return Err(format!(
            "`{what}.{}` in the solution has {} entries, the problem needs {points}",
            d.name,
            items.len()
        ));
    }
    items
        .iter()
        .enumerate()
        .map(|(k, v)| {
            numbers(v, d.shape.len()).ok_or_else(|| {
                format!(
                    "`{what}.{}[{k}]` in the solution is not {} number{} (`{}` is {})",
                    d.name,
                    d.shape.len(),
                    if d.shape.len() == 1 { "" } else { "s" },
                    d.name,
                    d.shape
                )
            })
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// The nominal values of `solution` (a `solution.json` of `brace solve`), matched to
/// `model` by name. Entries named in `required` must be present; others may be absent.
pub fn from_solution(
    model: &Model,
    t: &Transcription,
    solution: &Value,
    required: &[String],
) -> Result<Nominal, String> {
    if !solution.is_object() {
        return Err("the solution is not a JSON object".into());
    }
    let n = model.intervals;
    match solution.get("intervals").and_then(Value::as_u64) {
        Some(m) if m as usize == n => {}
        Some(m) => {
            return Err(format!(
                "the solution has {m} intervals, the problem {n}: check the solution of the same mesh"
            ));
        }
        None => return Err("the solution has no `intervals`".into()),
    }
    let mut missing = Vec::new();
    let absent = |d: &Decl, missing: &mut Vec<String>| -> Result<(), String> {
        if required.contains(&d.name) {
            Err(format!(
                "the solution has no values for `{}`, which the robust block needs",
                d.name
            ))
        } else {
            missing.push(d.name.clone());
            Ok(())
        }
    };
    let nan_rows = |d: &Decl, points: usize| vec![vec![f64::NAN; d.shape.len()]; points];
    let mut states = Vec::new();
    for d in &model.states {
        let rows = match series(&solution["states"], "states", d, n + 1)? {
            Some(rows) => rows,
            None => {
                absent(d, &mut missing)?;
                nan_rows(d, n + 1)
            }
        };
        states.push(rows);
    }
    let mut controls = Vec::new();
    for d in &model.controls {
        let rows = match series(&solution["controls"], "controls", d, n)? {
            Some(rows) => rows,
            None => {
                absent(d, &mut missing)?;
                nan_rows(d, n)
            }
        };
        controls.push(rows);
    }
    let mut vars = Vec::new();
    for d in &model.vars {
        match solution["vars"].get(&d.name) {
            Some(v) => vars.extend(numbers(v, d.shape.len()).ok_or_else(|| {
                format!(
                    "`vars.{}` in the solution is not {} number(s) (`{}` is {})",
                    d.name,
                    d.shape.len(),
                    d.name,
                    d.shape
                )
            })?),
            None => {
                absent(d, &mut missing)?;
                vars.extend(vec![f64::NAN; d.shape.len()]);
            }
        }
    }
    let horizon = match model.horizon {
        Horizon::Fixed(h) => h,
        Horizon::Free(id) => {
            let offset: usize = model.vars[..id.0].iter().map(|d| d.shape.len()).sum();
            vars[offset]
        }
    };
    let violation = match solution.get("constraint_violation") {
        Some(Value::Number(v)) => v.as_f64().unwrap_or(f64::NAN),
        // serde_json writes a NaN as null: a solution that could not be evaluated.
        _ => f64::NAN,
    };
    if !(violation >= 0.0 && violation.is_finite()) {
        return Err(
            "the solution's `constraint_violation` is missing or not a finite number".into(),
        );
    }
    let x_of = |k: usize| concat(states.iter().map(|s| s[k].clone()));
    let slopes = if t.implicit {
        nlp_slopes(t, solution, &x_of)
    } else {
        None
    };
    let points = (0..n)
        .map(|k| PointValues {
            x: x_of(state_point(model, k)),
            u: concat(controls.iter().map(|c| c[k].clone())),
            vars: vars.clone(),
            // As the transcription computes it: tau T, plus h for backward Euler.
            t: (k as f64 / n as f64) * horizon
                + if state_point(model, k) > k {
                    horizon * (1.0 / n as f64)
                } else {
                    0.0
                },
            slopes: slopes.as_ref().map(|s| s[k].clone()),
        })
        .collect();
    let mut param_mismatches = Vec::new();
    for (name, value) in &model.params {
        let Some(theirs) = solution["parameters"].get(name) else {
            continue;
        };
        let same = numbers(theirs, value.data.len()).is_some_and(|v| {
            v.iter()
                .zip(&value.data)
                .all(|(a, b)| a == b || (a - b).abs() <= 1e-12 * (1.0 + b.abs()))
        });
        if !same {
            param_mismatches.push(format!(
                "the solution has `{name}` = {theirs}, the problem {value} (use --set to check the solution's)"
            ));
        }
    }
    Ok(Nominal {
        points,
        source: Source::Solution { violation },
        missing,
        param_mismatches,
    })
}

/// The first slope unknown of every interval from the solution's decision vector, when
/// that vector has this transcription's layout (its length, and the named states where
/// the layout puts them); `None` otherwise (then the caller solves the dynamics for them).
fn nlp_slopes(
    t: &Transcription,
    solution: &Value,
    x_of: &dyn Fn(usize) -> Vec<f64>,
) -> Option<Vec<Vec<f64>>> {
    let l = t.layout;
    let z = numbers(&solution["nlp"]["x"], l.len())?;
    if z.len() < 2 {
        return None;
    }
    for k in 0..=l.intervals {
        let named = x_of(k);
        let here = &z[l.x(k)..l.x(k) + l.nx];
        let same = named
            .iter()
            .zip(here)
            .all(|(a, b)| a == b || (a - b).abs() <= 1e-12 * (1.0 + a.abs()));
        if !same {
            return None;
        }
    }
    Some(
        (0..l.intervals)
            .map(|k| z[l.w(k)..l.w(k) + l.nx].to_vec())
            .collect(),
    )
}
