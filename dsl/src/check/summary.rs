//! Sizes of a checked model and of its transcription: what `brace check` prints.

use std::fmt;

use super::ir::Model;

/// Counts of a checked model, as the transcription will make them. Decision variables:
/// states at the N + 1 mesh points, controls on the N intervals, node controls at the
/// N + 1 points (and, for Hermite-Simpson, at each interval's midpoint), vars once, and
/// with implicit dynamics the slopes (and Hermite-Simpson midpoints) of each interval.
/// Constraints: the dynamics defects (one per state entry and interval, plus one residual
/// per slope with implicit dynamics), and each constraint row at every mesh point where it
/// holds.
/// Variable bounds are not counted as constraints. Robust blocks are counted nominally
/// (one row per constraint row and interval) until [`Summary::set_robust`] gives the
/// counterpart's own counts, which only its derivation knows (structural zeros,
/// eliminated gains).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Summary {
    pub name: String,
    pub states: usize,
    pub state_entries: usize,
    pub controls: usize,
    pub control_entries: usize,
    pub node_controls: usize,
    pub node_control_entries: usize,
    pub vars: usize,
    pub var_entries: usize,
    pub intervals: usize,
    pub integrator: &'static str,
    pub decision_variables: usize,
    pub constraints: usize,
    pub robust_blocks: usize,
    /// Variables fixed in the NLP (eliminated robust gains).
    pub fixed_variables: usize,
    /// Whether the robust blocks are counted by their counterpart.
    pub robust_exact: bool,
    /// The robust blocks' nominal rows over the mesh (replaced by `set_robust`).
    nominal_robust: usize,
    /// A lexicographic second objective, solved after the first with one more row.
    pub second_stage: bool,
}

impl Summary {
    /// The robust counterpart's counts over the whole mesh: its rows, its auxiliary
    /// unknowns and the variables it fixes (eliminated gains).
    pub fn set_robust(&mut self, rows: usize, auxiliaries: usize, fixed: usize) {
        self.constraints = self.constraints - self.nominal_robust + rows;
        self.nominal_robust = rows;
        self.decision_variables += auxiliaries;
        self.fixed_variables = fixed;
        self.robust_exact = true;
    }
}

pub fn summarize(m: &Model) -> Summary {
    let n = m.intervals;
    let entries = |ds: &[super::ir::Decl]| ds.iter().map(|d| d.shape.len()).sum::<usize>();
    let (nx, nu, np) = (entries(&m.states), entries(&m.controls), entries(&m.vars));
    let nc = entries(&m.node_controls);
    // Node controls at every point, and at every midpoint when the integrator has one.
    let node_values = nc * (n + 1)
        + if m.integrator.has_midpoint() {
            nc * n
        } else {
            0
        };
    let path: usize = m
        .constraints
        .iter()
        .map(|c| c.rows * c.point_count(n))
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
        node_controls: m.node_controls.len(),
        node_control_entries: nc,
        vars: m.vars.len(),
        var_entries: np,
        intervals: n,
        integrator: m.integrator.name(),
        decision_variables: nx * (n + 1) + (nu + nw) * n + node_values + np,
        constraints: defects * n + path + robust,
        robust_blocks: m.robust.len(),
        fixed_variables: 0,
        robust_exact: false,
        nominal_robust: robust,
        second_stage: m.objective.second.is_some(),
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
            "{}: {} ({}), {} ({}), ",
            self.name,
            count(self.states, "state"),
            count(self.state_entries, "entry"),
            count(self.controls, "control"),
            self.control_entries,
        )?;
        if self.node_controls > 0 {
            write!(
                f,
                "{} ({}), ",
                count(self.node_controls, "node control"),
                self.node_control_entries
            )?;
        }
        write!(
            f,
            "{} ({}), {} ({}); NLP: {}",
            count(self.vars, "var"),
            self.var_entries,
            count(self.intervals, "interval"),
            self.integrator,
            count(self.decision_variables, "variable"),
        )?;
        if self.fixed_variables > 0 {
            write!(
                f,
                " ({} fixed: gains the robust counterpart computes)",
                self.fixed_variables
            )?;
        }
        write!(f, ", {}", count(self.constraints, "constraint"))?;
        if self.robust_blocks > 0 {
            let blocks = count(self.robust_blocks, "robust block");
            if self.robust_exact {
                write!(f, "; {blocks} by the robust counterpart")?;
            } else {
                write!(f, " ({blocks} counted before the robust counterpart)")?;
            }
        }
        if self.second_stage {
            write!(
                f,
                "; then a second objective (1 more constraint: the first objective's bound)"
            )?;
        }
        Ok(())
    }
}
