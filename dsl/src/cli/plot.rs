//! SVG plots of a trajectory: one panel per scalar entry, stacked, time on the x axis.
//! Plain SVG text (polylines and labels), so no plotting dependency is needed.

use std::fmt::Write as _;

use crate::transcribe::readout::Series;

const WIDTH: f64 = 640.0;
const PANEL: f64 = 120.0;
const MARGIN_LEFT: f64 = 70.0;
const MARGIN_RIGHT: f64 = 20.0;
const GAP: f64 = 30.0;

/// One curve: a label and its points `(t, value)`; `steps` draws piecewise-constant values
/// (controls on intervals) up to `t_end`.
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub steps: Option<f64>,
}

/// Curves of every entry of `series` at `times` (states, node controls: straight lines
/// between mesh points) or on the intervals (piecewise-constant controls: steps).
pub fn curves(series: &[Series], times: &[f64], piecewise_constant: bool) -> Vec<Curve> {
    let mut out = Vec::new();
    for s in series {
        for i in 0..s.len {
            let label = if s.len == 1 {
                s.name.clone()
            } else {
                format!("{}[{i}]", s.name)
            };
            out.push(Curve {
                label,
                points: s
                    .values
                    .iter()
                    .zip(times)
                    .map(|(v, &t)| (t, v[i]))
                    .collect(),
                steps: piecewise_constant.then(|| times.last().copied().unwrap_or(0.0)),
            });
        }
    }
    out
}

fn fmt(x: f64) -> String {
    if x == 0.0 || (1e-3..1e4).contains(&x.abs()) {
        format!("{:.4}", x)
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{x:.2e}")
    }
}

/// The SVG document of `curves` (an empty plot says so).
pub fn svg(title: &str, curves: &[Curve]) -> String {
    let height = GAP + curves.len().max(1) as f64 * (PANEL + GAP);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(
        s,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{}" y="18" font-size="13">{title}</text>"#,
        MARGIN_LEFT
    );
    if curves.is_empty() {
        let _ = writeln!(s, r#"<text x="{MARGIN_LEFT}" y="60">(none)</text>"#);
    }
    let plot_w = WIDTH - MARGIN_LEFT - MARGIN_RIGHT;
    for (p, c) in curves.iter().enumerate() {
        let top = GAP + p as f64 * (PANEL + GAP);
        let t_max = c
            .steps
            .unwrap_or_else(|| c.points.last().map_or(1.0, |q| q.0));
        let t_min = c.points.first().map_or(0.0, |q| q.0);
        let (mut lo, mut hi) = c
            .points
            .iter()
            .filter(|q| q.1.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                (a.min(q.1), b.max(q.1))
            });
        if !lo.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        if hi - lo < 1e-12 {
            (lo, hi) = (lo - 0.5, hi + 0.5);
        }
        let x = |t: f64| MARGIN_LEFT + (t - t_min) / (t_max - t_min).max(1e-300) * plot_w;
        let y = |v: f64| top + PANEL - (v - lo) / (hi - lo) * PANEL;
        let _ = writeln!(
            s,
            r##"<rect x="{MARGIN_LEFT}" y="{top}" width="{plot_w}" height="{PANEL}" fill="none" stroke="#999"/>"##
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{}</text><text x="{}" y="{}" text-anchor="end">{}</text>"#,
            MARGIN_LEFT - 4.0,
            top + 10.0,
            fmt(hi),
            MARGIN_LEFT - 4.0,
            top + PANEL,
            fmt(lo)
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}">{}</text><text x="{}" y="{}" text-anchor="end">t = {}</text>"#,
            MARGIN_LEFT + 4.0,
            top - 4.0,
            c.label,
            WIDTH - MARGIN_RIGHT,
            top + PANEL + 12.0,
            fmt(t_max)
        );
        let mut path = String::new();
        for (k, &(t, v)) in c.points.iter().enumerate() {
            let _ = write!(path, "{:.2},{:.2} ", x(t), y(v));
            if let Some(end) = c.steps {
                let next = c.points.get(k + 1).map_or(end, |q| q.0);
                let _ = write!(path, "{:.2},{:.2} ", x(next), y(v));
            }
        }
        let _ = writeln!(
            s,
            r##"<polyline fill="none" stroke="#1f77b4" stroke-width="1.5" points="{}"/>"##,
            path.trim_end()
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ramp_spans_its_panel() {
        let c = Curve {
            label: "x".into(),
            points: vec![(0.0, 0.0), (1.0, 2.0)],
            steps: None,
        };
        let doc = svg("states", &[c]);
        // The first point at the panel's bottom left, the last at its top right.
        let bottom = GAP + PANEL;
        assert!(
            doc.contains(&format!(
                "points=\"{MARGIN_LEFT:.2},{bottom:.2} {:.2},{GAP:.2}\"",
                WIDTH - MARGIN_RIGHT
            )),
            "{doc}"
        );
        assert!(doc.starts_with("<svg") && doc.trim_end().ends_with("</svg>"));
    }

    #[test]
    fn controls_are_drawn_as_steps() {
        let c = Curve {
            label: "u".into(),
            points: vec![(0.0, 1.0), (0.5, -1.0)],
            steps: Some(1.0),
        };
        let doc = svg("controls", &[c]);
        let line = doc.lines().find(|l| l.starts_with("<polyline")).unwrap();
        assert_eq!(line.matches(',').count(), 4, "{line}");
    }
}
