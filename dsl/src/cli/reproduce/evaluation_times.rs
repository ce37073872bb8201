//! Table III: the time to evaluate each family of the flagship's constraints and their
//! Jacobians, over every mesh point of the family, on one thread.
//!
//! A family is a group of the model's constraints named as the paper's table does; which
//! constraint belongs where is decided by the source text it was written as ([`FAMILIES`]),
//! so the table follows the model file. A sample is the family at one mesh point (all its
//! constraint functions there) in one repetition; the report gives their mean and standard
//! deviation in microseconds.

use std::collections::BTreeMap;

use serde_json::{Value, json};

use super::study::{Scenario, compile, stats};

/// The paper's Table III (Ferrolho et al. 2020, Julia + Knitro, i7-6700K): family,
/// function and Jacobian mean and deviation in microseconds.
pub const PAPER: [(&str, [f64; 4]); 4] = [
    ("Gripper Task", [9.15, 25.18, 14.93, 2.47]),
    ("Stationary Feet", [18.29, 2.07, 57.67, 225.53]),
    ("System Dynamics", [55.07, 169.64, 3801.85, 1353.08]),
    ("SUF Constraints", [73.76, 239.97, 1396.90, 989.31]),
];

/// A constraint's family: the first whose text appears in the constraint's source (the
/// defect is the dynamics and a robust block the SUF constraints, by their kind).
const FAMILIES: [(&str, &str); 4] = [
    ("j2s6s200_end_effector", "Gripper Task"),
    (".position(q, foot)", "Stationary Feet"),
    ("friction_pyramid_on", "Friction Pyramids"),
    ("v == 0", "Rest at Start and End"),
];

fn family(label: &str, text: &str) -> String {
    if label == crate::transcribe::stages::DEFECT_LABEL {
        return "System Dynamics".into();
    }
    if label.starts_with("robust block") {
        return "SUF Constraints".into();
    }
    FAMILIES
        .iter()
        .find(|(needle, _)| text.contains(needle))
        .map_or_else(|| format!("other: {label}"), |(_, f)| f.to_string())
}

/// Times the G3 NLP of `s` at `solution` (its decision vector, or the initial guess when
/// there is none), `reps` times; one record per family.
pub fn table(s: &Scenario, solution: Option<&Value>, reps: usize) -> Result<Vec<Value>, String> {
    let compiled = compile(s, "G3")?;
    let mut t = crate::transcribe::transcribe(&compiled.model).map_err(|d| d.message.clone())?;
    let n = brace_solvers::Nlp::num_variables(&t.nlp);
    let mut x = vec![0.0; n];
    brace_solvers::Nlp::initial_point(&t.nlp, &mut x);
    let from_solution = solution
        .and_then(|v| v["nlp"]["x"].as_array())
        .map(|a| a.iter().filter_map(Value::as_f64).collect::<Vec<_>>())
        .filter(|z| z.len() == n);
    let at = if let Some(z) = from_solution {
        x = z;
        "the G3 solution"
    } else {
        "the initial guess"
    };
    let stages = t.nlp.time_constraint_evaluations(&x, reps);
    // family -> (rep, point) -> (function s, Jacobian s)
    type SecondsByPoint = BTreeMap<(usize, usize), (f64, f64)>;
    let mut samples: BTreeMap<String, SecondsByPoint> = BTreeMap::new();
    let mut sources: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for st in &stages {
        let text = st
            .span
            .and_then(|sp| {
                let file = compiled.sources.get(sp.file)?;
                file.text.get(sp.range())
            })
            .unwrap_or("");
        let name = family(&st.label, text);
        let line = st.span.map(|sp| compiled.sources.line_col(sp).0);
        let source = match line {
            Some(l) => format!("line {l}"),
            None => st.label.clone(),
        };
        let listed = sources.entry(name.clone()).or_default();
        if !listed.contains(&source) {
            listed.push(source);
        }
        let per_rep = st.points.len() / reps.max(1);
        for (i, (&k, (&f, &j))) in st
            .points
            .iter()
            .zip(st.value_s.iter().zip(&st.jacobian_s))
            .enumerate()
        {
            let rep = i / per_rep.max(1);
            let e = samples
                .entry(name.clone())
                .or_default()
                .entry((rep, k))
                .or_default();
            e.0 += f;
            e.1 += j;
        }
    }
    Ok(samples
        .into_iter()
        .map(|(name, points)| {
            let micro = |pick: fn(&(f64, f64)) -> f64| -> Vec<f64> {
                points.values().map(|p| pick(p) * 1e6).collect()
            };
            let (f_mean, f_std, _, _) = stats(&micro(|p| p.0));
            let (j_mean, j_std, _, _) = stats(&micro(|p| p.1));
            let paper = PAPER.iter().find(|(f, _)| *f == name).map(|(_, v)| v);
            json!({
                "family": name,
                "mesh_points": s.intervals + 1,
                "at": at,
                "reps": reps,
                "samples": points.len(),
                "constraints": sources.get(&name),
                "function_us_mean": f_mean,
                "function_us_std": f_std,
                "jacobian_us_mean": j_mean,
                "jacobian_us_std": j_std,
                "paper": paper.map(|v| json!({
                    "function_us_mean": v[0], "function_us_std": v[1],
                    "jacobian_us_mean": v[2], "jacobian_us_std": v[3],
                })),
            })
        })
        .collect())
}
