//! Sizes of a checked model and of its transcription: what `brace check` prints.

use std::fmt;

use super::ir::{Model, Timing, Uses};

/// Counts of a checked model. Decision variables: states at the N + 1 mesh points,
/// controls on the N intervals, vars once. Constraints: the dynamics defects (one per
/// state entry and interval), and each constraint row at every mesh point where it holds.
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
        decision_variables: nx * (n + 1) + nu * n + np,
        constraints: nx * n + path + robust,
        robust_blocks: m.robust.len(),
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} states ({} entries), {} controls ({}), {} vars ({}), {} intervals ({}); \
             NLP: {} variables, {} constraints",
            self.name,
            self.states,
            self.state_entries,
            self.controls,
            self.control_entries,
            self.vars,
            self.var_entries,
            self.intervals,
            self.integrator,
            self.decision_variables,
            self.constraints
        )?;
        if self.robust_blocks > 0 {
            write!(
                f,
                " ({} robust blocks counted before the counterpart)",
                self.robust_blocks
            )?;
        }
        Ok(())
    }
}
