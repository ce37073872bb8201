//! `brace inspect FILE --robust`: the robust counterpart as the compiler derived it.

use std::fmt::Write as _;
use std::path::PathBuf;

use super::{SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::Compiled;
use crate::check::Override;
use crate::check::ir::{DecisionId, Model};
use crate::check::sets::UnitSet;
use crate::diagnostics::Span;
use crate::transcribe::robust::{BlockReport, FamilyKind, describe};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file.
    pub file: PathBuf,
    /// Show the robust counterpart of every robust block (the only view so far).
    #[arg(long)]
    pub robust: bool,
    /// Override a param: `--set NAME=VALUE`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<Override>,
    #[command(flatten)]
    pub transcription: super::TranscriptionArgs,
}

pub fn run(args: &Args, color: bool) -> u8 {
    if !args.robust {
        eprintln!("error: say what to inspect: `brace inspect FILE --robust`");
        return USAGE_ERROR;
    }
    let options = crate::Options {
        overrides: args.set.clone(),
        ..Default::default()
    };
    let compiled = match crate::load_file_with(&args.file, &options) {
        Ok(c) => c,
        Err(crate::Error::Io { path, message }) => {
            eprintln!("error: cannot read `{}`: {message}", path.display());
            return USAGE_ERROR;
        }
        Err(crate::Error::Invalid(report)) => {
            eprint!("{}", report.render(color));
            return USER_ERROR;
        }
    };
    eprint!("{}", compiled.render_warnings(color));
    if compiled.model.robust.is_empty() {
        eprintln!(
            "error: `{}` has no robust block (write `robust for f: ... in SET(...) {{ ... }}`)",
            args.file.display()
        );
        return USER_ERROR;
    }
    let transcription = args.transcription.options();
    match describe(&compiled.model, &transcription) {
        Ok(reports) => {
            let eps = transcription.robust_eps;
            print!("{}", render(&compiled, &reports, eps));
            SUCCESS
        }
        Err(d) => {
            eprint!(
                "{}",
                crate::diagnostics::render_all(&compiled.sources, &[*d], color)
            );
            USER_ERROR
        }
    }
}

fn name_of(model: &Model, d: DecisionId) -> &str {
    match d {
        DecisionId::Control(id) => &model.controls[id.0].name,
        DecisionId::Var(id) => &model.vars[id.0].name,
    }
}

/// The report: per block its set, radius, gains and row families per interval.
pub fn render(compiled: &Compiled, reports: &[BlockReport], eps: Option<f64>) -> String {
    let model = &compiled.model;
    let n = model.intervals;
    let mut out = String::new();
    let mut total = 0;
    for (b, (block, report)) in model.robust.iter().zip(reports).enumerate() {
        let set = &block.set;
        let e = &set.embedding;
        let _ = writeln!(
            out,
            "robust block {b} at {}: {}: vec[{}] in {} ({})",
            compiled.sources.place(block.span),
            block.disturbance,
            block.shape.len(),
            compiled.sources.excerpt(set.span),
            set.def.meaning
        );
        let unit = match set.def.unit {
            UnitSet::Ball => "the unit ball",
            UnitSet::Cube => "the unit cube",
            UnitSet::Interval => "[0, 1]",
        };
        let _ = writeln!(
            out,
            "  f = r E phi, phi in {unit}, E {} x {}",
            e.shape.rows, e.shape.cols
        );
        let radius = compiled.sources.excerpt(set.radius.span);
        if block.scaled {
            let _ = writeln!(
                out,
                "  radius `{radius}`: a decision; the NLP holds every gain times it (Kbar = r K, eq. 26-28), solutions report K"
            );
        } else {
            let _ = writeln!(out, "  radius `{radius}`: fixed");
        }
        let _ = writeln!(
            out,
            "  smoothing of norms: eps = {}",
            eps.unwrap_or(block.eps)
        );
        for rc in &block.recourse {
            let _ = writeln!(out, "  recourse {}", compiled.sources.excerpt(rc.span));
        }
        for &g in &block.gains {
            let eliminated =
                matches!(g, DecisionId::Control(id) if report.eliminated.contains(&id));
            let entries = match g {
                DecisionId::Control(id) => model.controls[id.0].shape.len(),
                DecisionId::Var(id) => model.vars[id.0].shape.len(),
            };
            let kind = match g {
                DecisionId::Control(_) => "per interval",
                DecisionId::Var(_) => "once",
            };
            let reduced = matches!(g, DecisionId::Control(id) if report.reduced.contains(&id));
            if reduced {
                let _ = writeln!(
                    out,
                    "  gain `{}`: only K E enters the rows; the NLP holds G in its first {} columns (rank(E); the others fixed) and solutions report the least-norm K = G Q (docs/robust.md, step 8)",
                    name_of(model, g),
                    report.reduced_columns.unwrap_or(e.shape.cols)
                );
            } else if eliminated {
                let _ = writeln!(
                    out,
                    "  gain `{}`: eliminated, solved from its coefficient equations ({entries} entries {kind}, fixed in the NLP)",
                    name_of(model, g)
                );
            } else {
                let _ = writeln!(
                    out,
                    "  gain `{}`: {entries} decisions {kind}{}",
                    name_of(model, g),
                    if block.scaled { ", holding r K" } else { "" }
                );
            }
        }
        if report.auxiliaries > 0 {
            let _ = writeln!(
                out,
                "  auxiliary unknowns: {} per interval (t >= abs(c), exact)",
                report.auxiliaries
            );
        }
        let _ = writeln!(
            out,
            "  rows per interval (at k = 0..{}: the state at mesh point k, the controls of interval k):",
            n.saturating_sub(1)
        );
        // One line per source and kind (unrolled loops share their source).
        let mut lines: Vec<(Option<Span>, FamilyKind, usize)> = Vec::new();
        for f in &report.families {
            let span = f.constraint.map(|c| block.constraints[c].span);
            match lines
                .iter_mut()
                .find(|(s, k, _)| *s == span && *k == f.kind)
            {
                Some(line) => line.2 += f.rows,
                None => lines.push((span, f.kind, f.rows)),
            }
        }
        for (span, kind, rows) in lines {
            let source = match span {
                Some(span) => format!(
                    "  {}  {}",
                    compiled.sources.place(span),
                    compiled.sources.excerpt(span)
                ),
                None => format!("  {}", compiled.sources.place(set.span)),
            };
            let _ = writeln!(out, "    {rows:>5}  {}{source}", kind.describe());
        }
        let rows = report.rows_per_interval * n;
        total += rows;
        let _ = writeln!(
            out,
            "  total: {} rows x {n} intervals = {rows} rows",
            report.rows_per_interval
        );
    }
    if reports.len() > 1 {
        let _ = writeln!(out, "all robust blocks: {total} rows");
    }
    out
}
