//! The failure force of a plan per push direction: the push over a window is raised by
//! bisection until the run's verdict ([`super::report`]) turns from holding to failing.
//! Each probe is a whole simulation, so the figure is what the verdict measures, with the
//! same limits as every run.

use serde::Serialize;

use super::plan::Plan;
use super::report::{Limits, report};
use super::run::{Push, RunOptions, simulate};
use super::settings::ContactSettings;
use super::terrain::StationaryContact;
use crate::robot::Model;

/// The directions a sweep tries: both senses of each world axis.
pub const DIRECTIONS: [(&str, [f64; 3]); 6] = [
    ("x", [1.0, 0.0, 0.0]),
    ("-x", [-1.0, 0.0, 0.0]),
    ("y", [0.0, 1.0, 0.0]),
    ("-y", [0.0, -1.0, 0.0]),
    ("z", [0.0, 0.0, 1.0]),
    ("-z", [0.0, 0.0, -1.0]),
];

/// One direction's result: the largest force seen to hold and the smallest seen to fail
/// (`None` when even `max` holds).
#[derive(Debug, Clone, Serialize)]
pub struct DirectionResult {
    pub direction: String,
    pub holds_n: f64,
    pub fails_n: Option<f64>,
}

/// What a sweep is asked.
pub struct Sweep {
    pub start: f64,
    pub end: f64,
    /// The largest force tried (N) and the bisection's resolution (N).
    pub max: f64,
    pub resolution: f64,
}

/// Bisects the failure force along each of [`DIRECTIONS`]; `base` holds the other run
/// options (oracle, payload, rate). An error when the unpushed run already fails.
pub fn sweep(
    robot: &Model,
    contacts: &[StationaryContact],
    plan: &Plan,
    settings: &ContactSettings,
    base: &RunOptions,
    sweep: &Sweep,
    limits: &Limits,
) -> Result<Vec<DirectionResult>, String> {
    let names = robot.joint_names();
    let holds = |force: f64, direction: [f64; 3]| -> Result<bool, String> {
        let options = RunOptions {
            push: Some(Push {
                force,
                start: sweep.start,
                end: sweep.end,
                direction,
            }),
            ..base.clone()
        };
        let trace = simulate(robot, contacts, plan, settings, &options)?;
        Ok(report(&trace, &names, contacts, base.rate, limits).passed)
    };
    if !holds(0.0, [1.0, 0.0, 0.0])? {
        return Err(
            "the plan fails in simulation without a push, so it has no failure force".into(),
        );
    }
    let mut out = Vec::new();
    for (name, direction) in DIRECTIONS {
        if holds(sweep.max, direction)? {
            out.push(DirectionResult {
                direction: name.into(),
                holds_n: sweep.max,
                fails_n: None,
            });
            continue;
        }
        let (mut lo, mut hi) = (0.0, sweep.max);
        while hi - lo > sweep.resolution {
            let mid = 0.5 * (lo + hi);
            if holds(mid, direction)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        out.push(DirectionResult {
            direction: name.into(),
            holds_n: lo,
            fails_n: Some(hi),
        });
    }
    Ok(out)
}
