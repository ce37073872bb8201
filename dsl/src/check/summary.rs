//! Sizes of a checked model and of its transcription: what `brace check` prints.

use std::fmt;

use super::ir::{Model, Timing, Uses};

/// Counts of a checked model, as the transcription will make them. Decision variables:
/// states at the N + 1 mesh points, controls on the N intervals, vars once, and with
/// implicit dynamics the slopes (and Hermite-Simpson midpoints) of each interval.
/// Constraints: the dynamics defects (one per state entry and interval, plus one residual
/// per slope with implicit dynamics), and each constraint row at every mesh point where it
/// holds.
/// Variable bounds are not counted as constraints. Robust blocks are counted nominally
/// (one row per constraint row and interval), before the robust counterpart.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Summary {
    pub name: String,
    pub states: usize,
    pub state_entries: usize,
    pub controls: usize,
    pub control_entries: usize,
    pub vars: usize,
    pub var_entries: usize,
    pub intervals: usize,
    pub integrator: &'static str,
    pub decision_variables: usize,
    pub constraints: usize,
    pub robust_blocks: usize,
}

pub fn summarize(m: &Model) -> Summary {
    let n = m.intervals;
    let entries = |ds: &[super::ir::Decl]| ds.iter().map(|d| d.shape.len()).sum::<usize>();
    let (nx, nu, np) = (entries(&m.states), entries(&m.controls), entries(&m.vars));
    let points = |timing: Timing, uses: Uses| match timing {
        Timing::Start | Timing::End | Timing::At(_) => 1,
        Timing::Always if uses.has(Uses::CONTROL) => n,
        Timing::Always if uses.has(Uses::STATE) || uses.has(Uses::TIME) => n + 1,
        // A condition on vars alone is imposed once.
        Timing::Always => 1,
    };
    let path: usize = m
        .constraints
        .iter()
        .map(|c| c.rows * points(c.timing, c.uses))
        .sum();
    let robust: usize = m
        .robust
        .iter()
        .flat_map(|b| b.constraints.iter())
        .map(|c| c.rows * n)
        .sum();
    // Per interval: the implicit unknowns, and the defect rows (each unknown vector has
    // its residual or midpoint equation, plus the step equation).
    let (nw, defects) = if m.has_implicit_dynamics() {
        let k = m.integrator.implicit_unknowns();
        (k * nx, (k + 1) * nx)
    } else {
        (0, nx)
    };
    Summary {
        name: m.name.clone(),
        states: m.states.len(),
        state_entries: nx,
        controls: m.controls.len(),
        control_entries: nu,
        vars: m.vars.len(),
        var_entries: np,
        intervals: n,
        integrator: m.integrator.name(),
        decision_variables: nx * (n + 1) + (nu + nw) * n + np,
        constraints: defects * n + path + robust,
        robust_blocks: m.robust.len(),
    }
}

/// `1 state`, `2 states`.
fn count(n: usize, word: &str) -> String {
    match (n, word) {
        (1, _) => format!("1 {word}"),
        (_, "entry") => format!("{n} entries"),
        _ => format!("{n} {word}s"),
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} ({}), {} ({}), {} ({}), {} ({}); NLP: {}, {}",
            self.name,
            count(self.states, "state"),
            count(self.state_entries, "entry"),
            count(self.controls, "control"),
            self.control_entries,
            count(self.vars, "var"),
            self.var_entries,
            count(self.intervals, "interval"),
            self.integrator,
            count(self.decision_variables, "variable"),
            count(self.constraints, "constraint"),
        )?;
        if self.robust_blocks > 0 {
            write!(
                f,
                " ({} counted before the robust counterpart)",
                count(self.robust_blocks, "robust block")
            )?;
        }
        Ok(())
    }
}
