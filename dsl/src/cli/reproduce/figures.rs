//! The study's SVG figures: Fig. 3 (SUF over time per scenario), Fig. 4 (the ramp sweep),
//! Fig. 7 (the SUF of resampled plans) and the conservatism of the affine policy.

use serde_json::Value;

use super::sampling::Sampled;
use super::study::{Run, Scenario, stats};
use crate::cli::plot::{Curve, Panel, Plot, svg};

/// The SUF ceiling that joint 5's torque limit sets: 20 N m over the 0.26375 m lever from
/// its axis to the gripper, whatever the posture (the model's specification, section 5).
pub const CEILING: f64 = 20.0 / 0.26375;

fn curve(label: impl Into<String>, points: Vec<(f64, f64)>, steps: Option<f64>) -> Curve {
    Curve {
        label: label.into(),
        points,
        steps,
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
    }
}

/// Mesh times of a solution.
fn times(solution: &Value) -> Vec<f64> {
    solution["time"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}

/// `(file name, SVG)` of a one-panel figure.
fn one_panel(file: String, title: &str, panel: Panel) -> (String, String) {
    let plot = Plot {
        panels: vec![panel],
        not_drawn: Vec::new(),
    };
    (file, svg(title, &plot))
}

/// Fig. 3 for one scenario: the SUF over time of G1, G2 and G3, and the ceiling.
pub fn fig3(s: &Scenario, runs: &[(&str, Run)]) -> (String, String) {
    let mut curves = Vec::new();
    let mut t_end = 1.0;
    for (objective, r) in runs {
        let Some(sol) = &r.solution else { continue };
        let ts = times(sol);
        t_end = ts.last().copied().unwrap_or(1.0);
        let points = ts.iter().copied().zip(r.suf.iter().copied()).collect();
        curves.push(curve(*objective, points, Some(t_end)));
    }
    curves.push(curve(
        "ceiling",
        vec![(0.0, CEILING), (t_end, CEILING)],
        None,
    ));
    let panel = Panel {
        title: format!("SUF at the gripper (N), {}", s.label()),
        curves,
    };
    one_panel(
        format!("fig3_{}.svg", s.file_stem()),
        "Fig. 3: SUF over time",
        panel,
    )
}

/// Fig. 4: the mean and the standard deviation of the SUF over the ramp's inclines, per
/// objective (`sweep`: incline, objective, SUF per interval).
pub fn fig4(sweep: &[(f64, String, Vec<f64>)]) -> (String, String) {
    let mut means = Vec::new();
    let mut stds = Vec::new();
    for objective in ["G1", "G2", "G3"] {
        let (mut m, mut d) = (Vec::new(), Vec::new());
        for (incline, _, suf) in sweep.iter().filter(|(_, o, _)| o == objective) {
            let (mean, std, _, _) = stats(suf);
            m.push((*incline, mean));
            d.push((*incline, std));
        }
        means.push(curve(objective, m, None));
        stds.push(curve(objective, d, None));
    }
    let plot = Plot {
        panels: vec![
            Panel {
                title: "mean SUF over the motion (N) against the ramp's incline (deg)".into(),
                curves: means,
            },
            Panel {
                title:
                    "standard deviation of the SUF over the motion (N) against the incline (deg)"
                        .into(),
                curves: stds,
            },
        ],
        not_drawn: Vec::new(),
    };
    (
        "fig4_ramp_sweep.svg".into(),
        svg("Fig. 4: SUF on the ramp, M = 11", &plot),
    )
}

/// The conservatism of the affine policy: `suf_lp / suf_affine` over time for each
/// objective's solution (1 where the affine recourse is as good as any the LP finds).
pub fn conservatism(s: &Scenario, runs: &[(&str, Run)]) -> (String, String) {
    let mut curves = Vec::new();
    for (objective, r) in runs {
        let Some(sol) = &r.solution else { continue };
        let ts = times(sol);
        let t_end = ts.last().copied().unwrap_or(1.0);
        let points = ts
            .iter()
            .zip(r.suf_affine.iter().zip(&r.suf_lp))
            .map(|(&t, (&a, &l))| (t, l / a))
            .filter(|(_, ratio)| ratio.is_finite())
            .collect();
        curves.push(curve(*objective, points, Some(t_end)));
    }
    let panel = Panel {
        title: format!("suf_lp / suf_affine, {}", s.label()),
        curves,
    };
    one_panel(
        format!("conservatism_{}.svg", s.file_stem()),
        "The conservatism of the affine recourse",
        panel,
    )
}

/// Fig. 7: the SUF of the plan sampled at each rate, and at the reference rate.
pub fn fig7(s: &Scenario, reference: &Sampled, rates: &[Sampled]) -> (String, String) {
    let t_end = reference.times.last().copied().unwrap_or(1.0) + 1.0 / reference.rate;
    let mut curves: Vec<Curve> = rates
        .iter()
        .chain([reference])
        .map(|r| {
            let points = r.times.iter().copied().zip(r.suf.iter().copied()).collect();
            let label = if r.rmse > 0.0 {
                format!("{} Hz (RMSE {:.2} N)", r.rate, r.rmse)
            } else {
                format!("{} Hz", r.rate)
            };
            curve(label, points, None)
        })
        .collect();
    curves.push(curve(
        "ceiling",
        vec![(0.0, CEILING), (t_end, CEILING)],
        None,
    ));
    let panel = Panel {
        title: format!(
            "SUF (N) of the G3 plan ({}) sampled at each rate",
            s.label()
        ),
        curves,
    };
    one_panel(
        format!("fig7_{}.svg", s.file_stem()),
        "Fig. 7: the SUF of a resampled plan",
        panel,
    )
}

/// The motion of each solution over time: the norm of v (base and joint rates) per mesh
/// point, and the SUF's objective beside it, for plain and calm G3 (and G1, G2).
pub fn motion(s: &Scenario, runs: &[(&str, Run)]) -> (String, String) {
    let mut curves = Vec::new();
    for (objective, r) in runs {
        let Some(sol) = &r.solution else { continue };
        let ts = times(sol);
        let norms = super::study::speeds_squared(sol).into_iter().map(f64::sqrt);
        let points = ts.iter().copied().zip(norms).collect();
        curves.push(curve(*objective, points, None));
    }
    let panel = Panel {
        title: format!("norm of v (base and joint rates), {}", s.label()),
        curves,
    };
    one_panel(
        format!("motion_{}.svg", s.file_stem()),
        "The motion of each objective's solution",
        panel,
    )
}
