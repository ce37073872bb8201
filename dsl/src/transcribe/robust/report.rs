//! What `brace check` and `brace inspect --robust` say of a counterpart: its row families.

use super::{DerivedGain, auxiliaries};
use crate::check::ir::{ControlId, Model};
use crate::transcribe::lower::LowerResult;
use crate::transcribe::stages::Builder;

/// What a family of the counterpart's rows is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FamilyKind {
    /// The disturbance's coefficients of an equation, = 0.
    CoefficientEquations,
    /// An equation at f = 0.
    NominalEquation,
    /// `a + sqrt(norm(c)^2 + eps^2) <= 0` (ball, ellipsoid).
    SmoothedNorm,
    /// `a <= 0`: a ball's row the push does not reach (its coefficients vanish, e.g. at a
    /// radius of 0), which carries no smoothing.
    Undisturbed,
    /// `t_j >= c_j` and `t_j >= -c_j` for the cube's auxiliaries.
    AuxiliaryBounds,
    /// `a + sum(t) <= 0` (box).
    AuxiliarySum,
    /// `a <= 0` and `a + c <= 0` (segment: the push's two ends).
    EndPoints,
    /// A decision radius is >= 0 (eq. 32).
    RadiusNonnegative,
}

impl FamilyKind {
    pub fn describe(self) -> &'static str {
        match self {
            FamilyKind::CoefficientEquations => {
                "coefficient equations (the disturbance's terms vanish)"
            }
            FamilyKind::NominalEquation => "nominal equation (f = 0)",
            FamilyKind::SmoothedNorm => "a + sqrt(norm(c)^2 + eps^2) <= 0",
            FamilyKind::Undisturbed => "a <= 0 (the push does not reach this row)",
            FamilyKind::AuxiliaryBounds => "t >= c and t >= -c (box auxiliaries)",
            FamilyKind::AuxiliarySum => "a + sum(t) <= 0",
            FamilyKind::EndPoints => "a <= 0 and a + c <= 0 (both ends of the segment)",
            FamilyKind::RadiusNonnegative => "radius >= 0",
        }
    }
}

/// A family of rows from one constraint of a block (`None`: from the set).
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    pub constraint: Option<usize>,
    pub kind: FamilyKind,
    /// Rows per interval.
    pub rows: usize,
}

/// The counterpart of one block as `brace check` and `brace inspect --robust` report it.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockReport {
    pub rows_per_interval: usize,
    pub families: Vec<Family>,
    pub eliminated: Vec<ControlId>,
    /// Gains kept as G = K E or K U_r S_r (segment, an ellipsoid of lower rank than f
    /// has entries), and how many columns of G they keep (the rank of E).
    pub reduced: Vec<ControlId>,
    pub reduced_columns: Option<usize>,
    /// NLP entries per interval that derived gains fix.
    pub fixed_entries: usize,
    /// Auxiliary unknowns per interval (box sets).
    pub auxiliaries: usize,
}

/// The counterparts of every robust block of `model`, traced but not differentiated.
pub fn describe(
    model: &Model,
    options: &crate::transcribe::Options,
) -> LowerResult<Vec<BlockReport>> {
    let mut builder = Builder::new(model)?;
    builder.robust_eps = options.robust_eps;
    builder.robust_eps_floor = options.robust_eps_floor.unwrap_or(0.0);
    let mut reports = Vec::new();
    for (b, block) in model.robust.iter().enumerate() {
        builder.check_disturbed_dynamics(block)?;
        let mut report = None;
        builder.trace(&format!("robust{b}"), |a| {
            let c =
                builder.counterpart(block, a, builder.robust_aux[b], options.eliminate_gains)?;
            report = Some(BlockReport {
                rows_per_interval: c.rows.len(),
                families: c.families,
                eliminated: eliminated_of(&c.derived),
                reduced: reduced_of(&c.derived),
                reduced_columns: c.derived.iter().find_map(|d| d.reduced_to),
                fixed_entries: c
                    .derived
                    .iter()
                    .map(|d| d.fixed.iter().filter(|&&f| f).count())
                    .sum(),
                auxiliaries: auxiliaries(block),
            });
            Ok(c.rows.into_iter().map(|(v, _, _)| v).collect())
        })?;
        reports.extend(report);
    }
    Ok(reports)
}

fn eliminated_of(derived: &[DerivedGain]) -> Vec<ControlId> {
    derived
        .iter()
        .filter(|d| d.reduced_to.is_none())
        .map(|d| d.control)
        .collect()
}

fn reduced_of(derived: &[DerivedGain]) -> Vec<ControlId> {
    derived
        .iter()
        .filter(|d| d.reduced_to.is_some())
        .map(|d| d.control)
        .collect()
}
