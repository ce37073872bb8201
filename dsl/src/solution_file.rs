//! Reading back a `solution.json` of `brace solve` (`resample`, `solve --init`,
//! `derivatives --at`): every entry is checked before any is used, and a malformed one is
//! an error that names it (the entry, the point, the index), never a panic, NaN rows or a
//! silent cold start.

use serde_json::Value;

use crate::check::ir::{Decl, Model};

/// Columns of one section: names and per-point rows.
pub type Columns = Vec<(String, Vec<Vec<f64>>)>;

/// The time series of a solution: mesh times, states per mesh point, controls per interval.
pub struct Series {
    pub times: Vec<f64>,
    pub states: Columns,
    pub controls: Columns,
}

/// `time`, `states` and `controls`, checked: at least two strictly increasing finite
/// times, each state at every mesh point and each control on every interval, of one width,
/// all finite.
pub fn series(solution: &Value) -> Result<Series, String> {
    if !solution.is_object() {
        return Err("the solution is not a JSON object".into());
    }
    let times: Vec<f64> = solution["time"]
        .as_array()
        .and_then(|ts| ts.iter().map(Value::as_f64).collect())
        .ok_or("the solution has no `time` list of numbers")?;
    if times.len() < 2 {
        return Err("the solution needs at least two mesh points".into());
    }
    check_times(&times)?;
    if let Some(n) = solution.get("intervals")
        && n.as_u64() != Some(times.len() as u64 - 1)
    {
        return Err(format!(
            "`intervals` is {n}, but `time` has {} mesh points",
            times.len()
        ));
    }
    let states = columns(&solution["states"], "states")?;
    let controls = columns(&solution["controls"], "controls")?;
    check_columns(&states, times.len(), "state", "mesh points")?;
    // A node control has a value at every mesh point, the others one per interval.
    let (nodes, steps): (Columns, Columns) = controls
        .iter()
        .cloned()
        .partition(|(_, rows)| rows.len() == times.len());
    if !steps.is_empty() || nodes.is_empty() {
        check_columns(&steps, times.len() - 1, "control", "intervals")?;
    }
    check_columns(&nodes, times.len(), "node control", "mesh points")?;
    Ok(Series {
        times,
        states,
        controls,
    })
}

/// How much of a solution must match the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Match {
    /// `--init`, `--at`: the same states, controls and vars by name and width; the series
    /// are needed (another mesh) or, when absent, `nlp.x` alone may do (a point for
    /// `brace derivatives`).
    SameModel { series_needed: bool },
    /// A solution of another case of the model (the solve chain): the entries it has are
    /// checked, the others keep their guesses.
    OtherCase,
}

/// [`series`], then the entries against `model` as `how` says; `nlp.x` and the
/// `multipliers`, where present, lists of finite numbers (the bound multipliers as long
/// as `nlp.x`).
pub fn check_for_model(solution: &Value, model: &Model, how: Match) -> Result<(), String> {
    if !solution.is_object() {
        return Err("the solution is not a JSON object".into());
    }
    let has_series = ["time", "states", "controls", "vars"]
        .iter()
        .any(|k| solution.get(k).is_some());
    let series_needed = match how {
        Match::SameModel { series_needed } => series_needed,
        Match::OtherCase => false,
    };
    if series_needed || has_series {
        let s = series(solution)?;
        let strict = how != Match::OtherCase;
        let controls: Vec<Decl> = model
            .controls
            .iter()
            .chain(&model.node_controls)
            .cloned()
            .collect();
        same_decls(&s.states, &model.states, "state", strict)?;
        same_decls(&s.controls, &controls, "control", strict)?;
        check_vars(solution, model, strict)?;
    }
    let x_len = match solution.get("nlp").map(|nlp| &nlp["x"]) {
        None => None,
        Some(x) => Some(finite_list(x, "nlp.x")?.len()),
    };
    if let Some(mult) = solution.get("multipliers") {
        finite_list(&mult["constraints"], "multipliers.constraints")?;
        for key in ["bounds_lower", "bounds_upper"] {
            let Some(list) = mult.get(key) else { continue };
            let len = finite_list(list, &format!("multipliers.{key}"))?.len();
            if let Some(n) = x_len
                && len != n
            {
                return Err(format!(
                    "`multipliers.{key}` has {len} entries, but `nlp.x` has {n}"
                ));
            }
        }
    }
    Ok(())
}

/// Each var of `model` in `vars` with its width, finite; none more (when `strict`; else
/// those present).
fn check_vars(solution: &Value, model: &Model, strict: bool) -> Result<(), String> {
    let vars = solution.get("vars").unwrap_or(&Value::Null);
    for d in &model.vars {
        let Some(v) = vars.get(&d.name) else {
            if !strict {
                continue;
            }
            return Err(format!("the solution has no value for var `{}`", d.name));
        };
        let xs = numbers(v).filter(|xs| xs.len() == d.shape.len());
        match xs {
            Some(xs) if xs.iter().all(|x| x.is_finite()) => {}
            _ => {
                return Err(format!(
                    "`vars.{}` is not {} finite number(s)",
                    d.name,
                    d.shape.len()
                ));
            }
        }
    }
    if let Some(map) = vars.as_object()
        && strict
        && let Some(extra) = map
            .keys()
            .find(|k| !model.vars.iter().any(|d| &d.name == *k))
    {
        return Err(format!(
            "the solution has var `{extra}`, which `{}` does not declare",
            model.name
        ));
    }
    Ok(())
}

/// The file's series are the model's declarations: each one present with its width, none
/// more (when `strict`; else those present have their width).
fn same_decls(columns: &Columns, decls: &[Decl], what: &str, strict: bool) -> Result<(), String> {
    for d in decls {
        let Some((_, rows)) = columns.iter().find(|(name, _)| *name == d.name) else {
            if !strict {
                continue;
            }
            return Err(format!(
                "the solution has no values for {what} `{}`",
                d.name
            ));
        };
        let width = rows.first().map_or(0, Vec::len);
        if width != d.shape.len() {
            return Err(format!(
                "{what} `{}` has {width} entries per point in the solution, but is {} here",
                d.name, d.shape
            ));
        }
    }
    if !strict {
        return Ok(());
    }
    if let Some((extra, _)) = columns
        .iter()
        .find(|(name, _)| !decls.iter().any(|d| d.name == *name))
    {
        return Err(format!(
            "the solution has {what} `{extra}`, which this problem does not declare"
        ));
    }
    Ok(())
}

fn numbers(v: &Value) -> Option<Vec<f64>> {
    match v {
        Value::Number(n) => Some(vec![n.as_f64()?]),
        Value::Array(xs) => xs.iter().map(Value::as_f64).collect(),
        _ => None,
    }
}

/// A list of finite numbers, or an error naming `what` and the first bad index.
fn finite_list(v: &Value, what: &str) -> Result<Vec<f64>, String> {
    let list = v
        .as_array()
        .ok_or_else(|| format!("`{what}` is not a list of numbers"))?;
    list.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{what}` entry {i} is {x}, not a finite number"))
        })
        .collect()
}

/// Every series has `points` rows of one width, all finite; `what` names the section and
/// `per` its points in messages.
fn check_columns(columns: &Columns, points: usize, what: &str, per: &str) -> Result<(), String> {
    for (name, rows) in columns {
        if rows.len() != points {
            return Err(format!(
                "{what} `{name}` has {} values, but the solution has {points} {per}",
                rows.len()
            ));
        }
        let width = rows[0].len();
        if width == 0 {
            return Err(format!("{what} `{name}` has empty entries"));
        }
        for (k, row) in rows.iter().enumerate() {
            if row.len() != width {
                return Err(format!(
                    "{what} `{name}` has {} entries at point {k} but {width} at point 0",
                    row.len()
                ));
            }
            if let Some(i) = row.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "{what} `{name}` entry {i} at point {k} is not finite"
                ));
            }
        }
    }
    Ok(())
}

/// Mesh times: finite and strictly increasing.
fn check_times(times: &[f64]) -> Result<(), String> {
    if let Some(k) = times.iter().position(|t| !t.is_finite()) {
        return Err(format!("`time` entry {k} is not finite"));
    }
    if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!(
            "`time` must increase strictly, but entry {} ({}) follows {} ({})",
            k + 1,
            times[k + 1],
            k,
            times[k]
        ));
    }
    Ok(())
}

/// One section (`states` or `controls`): per name, the rows of numbers.
fn columns(section: &Value, what: &str) -> Result<Columns, String> {
    let map = section
        .as_object()
        .ok_or_else(|| format!("the solution has no `{what}` object"))?;
    let mut out = Vec::new();
    for (name, series) in map {
        let points = series
            .as_array()
            .ok_or_else(|| format!("`{what}.{name}` is not a list"))?;
        let rows = points
            .iter()
            .enumerate()
            .map(|(k, p)| {
                numbers(p).ok_or_else(|| {
                    format!("`{what}.{name}` at point {k} is {p}, not a number or list of numbers")
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        out.push((name.clone(), rows));
    }
    Ok(out)
}
