//! `brace derivatives FILE`: the transcribed NLP's point, constraint values, objective
//! gradient, Jacobian and Hessian of the Lagrangian as a stable, diffable JSON file
//! (format in docs/derivatives.md), so derivatives can be checked from outside brace.
//!
//! Exit codes: 0 written; 1 the program is wrong or cannot be evaluated at the point;
//! 2 bad arguments or a bad `--at` / `--multipliers` file; 3 the output could not be
//! written.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use brace_solvers::Nlp;
use serde_json::{Value, json};

use super::{FAILURE, SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::check::Override;
use crate::transcribe::Transcription;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file.
    pub file: PathBuf,
    /// Override a param: `--set NAME=VALUE` (VALUE in brace syntax).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<Override>,
    /// The point: `guess` (the initial guess), a derivatives file (its
    /// `variables[].name/value`) or a solution.json.
    #[arg(long, default_value = "guess", value_name = "guess|POINT.json")]
    pub at: String,
    /// Constraint multipliers of the Hessian: `ones` or a solution.json's.
    #[arg(long, default_value = "ones", value_name = "ones|SOLUTION.json")]
    pub multipliers: String,
    /// Output file (default: standard output).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: &Args, color: bool) -> u8 {
    let (compiled, mut transcription) = match super::load_and_transcribe(
        &args.file,
        &args.set,
        &crate::transcribe::Options::default(),
        color,
    ) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    let names = Names::of(&compiled, &transcription);
    let x = match point(&args.at, &compiled.model, &mut transcription, &names) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: --at {}: {e}", args.at);
            return USAGE_ERROR;
        }
    };
    // A solution given to --at or --multipliers from another model: say so (provenance).
    for (flag, choice) in [("--at", &args.at), ("--multipliers", &args.multipliers)] {
        if choice != "guess"
            && choice != "ones"
            && let Ok(v) = crate::limits::read_json(Path::new(choice))
            && let Some(w) = super::provenance::other_model(&v, &args.file, &compiled.model)
        {
            eprintln!("warning: {flag} `{choice}`: {w}");
        }
    }
    let lambda = match multipliers(&args.multipliers, transcription.nlp.num_constraints()) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: --multipliers {}: {e}", args.multipliers);
            return USAGE_ERROR;
        }
    };
    let value = match derivatives_json(&mut transcription.nlp, &names, &x, &lambda) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("error: cannot evaluate the NLP at the point: {e}");
            return USER_ERROR;
        }
    };
    let text = render(&value);
    match &args.out {
        None => print!("{text}"),
        Some(path) => {
            if let Err(e) = super::out_dir::write_whole(path, &text) {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                return FAILURE;
            }
        }
    }
    SUCCESS
}

/// Stable names of the NLP's variables and constraints.
pub struct Names {
    pub variables: Vec<String>,
    pub constraints: Vec<String>,
}

impl Names {
    /// `x[2]@3` (component 2 of x at mesh point 3; a node control `u@3` too), `T` (a var),
    /// `slope(x[0])@3` and `midpoint(x[0])@3` (interval unknowns of implicit dynamics; a
    /// node control's Hermite-Simpson midpoint value `midpoint(u)@3`); constraints
    /// `line12[1]@3` (row 1 of the constraint on source line 12 at mesh point 3) and
    /// `defect[1]@3` (row 1 of the dynamics defect of interval 3). A repeated name gets
    /// `#2`, `#3`, ... in order of the columns.
    pub fn of(compiled: &crate::Compiled, t: &Transcription) -> Names {
        let nlp = &t.nlp;
        let variables = (0..nlp.num_variables())
            .map(|i| variable_name(&nlp.variable_name(i)))
            .collect();
        let constraints = (0..nlp.num_constraints())
            .map(|j| constraint_name(compiled, &nlp.constraint_name(j)))
            .collect();
        Names {
            variables: unique(variables),
            constraints: unique(constraints),
        }
    }
}

fn variable_name(raw: &str) -> String {
    if let Some((entry, k)) = raw.rsplit_once(" at k = ") {
        return format!("{entry}@{k}");
    }
    for kind in ["slope", "midpoint"] {
        if let Some(rest) = raw.strip_prefix(&format!("{kind} of "))
            && let Some((entry, k)) = rest.rsplit_once(" on interval ")
        {
            return format!("{kind}({entry})@{k}");
        }
    }
    raw.to_string()
}

fn constraint_name(compiled: &crate::Compiled, raw: &str) -> String {
    let Some((stage, rest)) = raw.split_once(" row ") else {
        return raw.to_string();
    };
    let Some((row, k)) = rest.rsplit_once(" at k = ") else {
        return raw.to_string();
    };
    let label = stage
        .strip_prefix("constraint ")
        .and_then(|s| s.split_once(' '))
        .and_then(|(i, _)| i.parse::<usize>().ok())
        .and_then(|i| compiled.model.constraints.get(i))
        .map(|c| format!("line{}", compiled.sources.line_col(c.span).0))
        .unwrap_or_else(|| stage.replace(' ', "_"));
    format!("{label}[{row}]@{k}")
}

fn unique(names: Vec<String>) -> Vec<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    names
        .into_iter()
        .map(|n| {
            let count = seen.entry(n.clone()).or_insert(0);
            *count += 1;
            if *count == 1 {
                n
            } else {
                format!("{n}#{count}")
            }
        })
        .collect()
}

/// The point `--at` names.
fn point(
    at: &str,
    model: &crate::Model,
    t: &mut Transcription,
    names: &Names,
) -> Result<Vec<f64>, String> {
    let n = t.nlp.num_variables();
    if at != "guess" {
        let v = crate::limits::read_json(Path::new(at))?;
        if let Some(vars) = v.get("variables") {
            return named_point(vars, names);
        }
        if v.get("nlp").is_none() {
            return Err(
                "neither a derivatives file (`variables`) nor a solution file (`nlp`)".into(),
            );
        }
        t.warm_start(model, &v)?;
    }
    let mut x = vec![0.0; n];
    t.nlp.initial_point(&mut x);
    Ok(x)
}

/// `variables[].name/value` matched by name: every variable exactly once.
fn named_point(vars: &Value, names: &Names) -> Result<Vec<f64>, String> {
    let column: HashMap<&str, usize> = names
        .variables
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i))
        .collect();
    let mut x = vec![None; names.variables.len()];
    let list = vars.as_array().ok_or("`variables` is not a list")?;
    for entry in list {
        let name = entry["name"]
            .as_str()
            .ok_or("a variable without a string `name`")?;
        let value = entry["value"]
            .as_f64()
            .ok_or_else(|| format!("variable `{name}` has no numeric `value`"))?;
        let &i = column
            .get(name)
            .ok_or_else(|| format!("unknown variable `{name}`"))?;
        if x[i].replace(value).is_some() {
            return Err(format!("variable `{name}` is given twice"));
        }
    }
    x.iter()
        .zip(&names.variables)
        .map(|(v, name)| v.ok_or_else(|| format!("variable `{name}` is missing")))
        .collect()
}

fn multipliers(choice: &str, m: usize) -> Result<Vec<f64>, String> {
    if choice == "ones" {
        return Ok(vec![1.0; m]);
    }
    let v = crate::limits::read_json(Path::new(choice))?;
    let list = v["multipliers"]["constraints"]
        .as_array()
        .ok_or("no `multipliers.constraints` list")?;
    if list.len() != m {
        return Err(format!(
            "`multipliers.constraints` has {} entries for {m} constraints",
            list.len()
        ));
    }
    list.iter()
        .enumerate()
        .map(|(i, l)| {
            l.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                format!("`multipliers.constraints` entry {i} is {l}, not a finite number")
            })
        })
        .collect()
}

/// An infinite bound is `null` (JSON has no infinity).
fn bound(b: f64) -> Value {
    if b.is_finite() { json!(b) } else { Value::Null }
}

fn finite(what: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{what} is {v}"))
    }
}

/// Summed (duplicates add up, as the `Nlp` contract says) and sorted triplets.
fn triplets(
    what: &str,
    structure: &[(usize, usize)],
    values: &[f64],
) -> Result<Vec<Value>, String> {
    let mut sum: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    for (&rc, &v) in structure.iter().zip(values) {
        *sum.entry(rc).or_insert(0.0) += v;
    }
    sum.into_iter()
        .map(|((r, c), v)| Ok(json!([r, c, finite(&format!("{what}[{r}, {c}]"), v)?])))
        .collect()
}

/// The derivatives file at `x` with constraint multipliers `lambda` (objective factor 1).
pub fn derivatives_json(
    nlp: &mut dyn Nlp,
    names: &Names,
    x: &[f64],
    lambda: &[f64],
) -> Result<Value, String> {
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    for (v, name) in x.iter().zip(&names.variables) {
        finite(&format!("variable `{name}`"), *v)?;
    }
    let (mut x_l, mut x_u) = (vec![0.0; n], vec![0.0; n]);
    nlp.variable_bounds(&mut x_l, &mut x_u);
    let (mut g_l, mut g_u) = (vec![0.0; m], vec![0.0; m]);
    nlp.constraint_bounds(&mut g_l, &mut g_u);
    let f = finite("the objective", nlp.objective(x).map_err(|e| e.message)?)?;
    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad).map_err(|e| e.message)?;
    let mut g = vec![0.0; m];
    nlp.constraints(x, &mut g).map_err(|e| e.message)?;
    let js = nlp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(x, &mut jv).map_err(|e| e.message)?;
    let hs = nlp.hessian_structure();
    let mut hv = vec![0.0; hs.len()];
    nlp.hessian_values(x, 1.0, lambda, &mut hv)
        .map_err(|e| e.message)?;
    let variables: Vec<Value> = (0..n)
        .map(|i| json!({"name": names.variables[i], "value": x[i], "lower": bound(x_l[i]), "upper": bound(x_u[i])}))
        .collect();
    let mut constraints = Vec::with_capacity(m);
    for j in 0..m {
        let name = &names.constraints[j];
        let value = finite(&format!("constraint `{name}`"), g[j])?;
        constraints.push(
            json!({"name": name, "value": value, "lower": bound(g_l[j]), "upper": bound(g_u[j])}),
        );
    }
    let mut gradient = Vec::new();
    for (i, &v) in grad.iter().enumerate() {
        if finite(&format!("the gradient at `{}`", names.variables[i]), v)? != 0.0 {
            gradient.push(json!([i, v]));
        }
    }
    Ok(json!({
        "variables": variables,
        "constraints": constraints,
        "objective": {"value": f, "gradient": gradient},
        "jacobian": triplets("the Jacobian", &js, &jv)?,
        "hessian": triplets("the Hessian", &hs, &hv)?,
    }))
}

/// One list entry a line, keys in the documented order: small diffs for small changes.
pub fn render(file: &Value) -> String {
    let line = |v: &Value| v.to_string();
    let list = |out: &mut String, indent: &str, items: &Value| {
        let items = items.as_array().map(Vec::as_slice).unwrap_or(&[]);
        if items.is_empty() {
            out.push_str("[]");
            return;
        }
        out.push_str("[\n");
        for (i, item) in items.iter().enumerate() {
            out.push_str(indent);
            out.push_str("  ");
            out.push_str(&line(item));
            out.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
        }
        out.push_str(indent);
        out.push(']');
    };
    let mut out = String::from("{\n  \"variables\": ");
    list(&mut out, "  ", &file["variables"]);
    out.push_str(",\n  \"constraints\": ");
    list(&mut out, "  ", &file["constraints"]);
    out.push_str(",\n  \"objective\": {\n    \"value\": ");
    out.push_str(&line(&file["objective"]["value"]));
    out.push_str(",\n    \"gradient\": ");
    list(&mut out, "    ", &file["objective"]["gradient"]);
    out.push_str("\n  },\n  \"jacobian\": ");
    list(&mut out, "  ", &file["jacobian"]);
    out.push_str(",\n  \"hessian\": ");
    list(&mut out, "  ", &file["hessian"]);
    out.push_str("\n}\n");
    out
}
