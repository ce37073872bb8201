//! SVG plots of a trajectory: panels stacked, time on the x axis, each panel a group of
//! related entries with a legend and their finite bounds dashed. A vector sized by a robot
//! is grouped per limb and quantity (the joints of `LF_...`, the base position, ...), any
//! other vector in groups of at most three entries, a scalar alone; matrices (gains) are
//! listed below the plots, not drawn. Plain SVG text, so no plotting dependency is needed.

use std::fmt::Write as _;

use crate::transcribe::readout::Series;

const WIDTH: f64 = 720.0;
const PANEL: f64 = 120.0;
const MARGIN_LEFT: f64 = 70.0;
const MARGIN_RIGHT: f64 = 130.0;
const GAP: f64 = 34.0;
/// Entries of an unnamed vector per panel.
const GROUP: usize = 3;
/// Curve colours (matplotlib's first six).
const COLORS: [&str; 6] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
];

/// One curve: its legend entry, its points `(t, value)` and bounds; `steps` draws
/// piecewise-constant values (controls on intervals) up to `t_end`.
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub steps: Option<f64>,
    pub lower: f64,
    pub upper: f64,
}

/// Related curves drawn in one panel.
pub struct Panel {
    pub title: String,
    pub curves: Vec<Curve>,
}

/// What a plot document holds: its panels and the matrices it leaves out.
pub struct Plot {
    pub panels: Vec<Panel>,
    pub not_drawn: Vec<String>,
}

/// The group of a robot entry: the base's position, orientation and velocities, or the
/// limb a joint belongs to (the joint name's prefix up to its first `_`), and the legend
/// entry (the rest of the name).
fn robot_group(entry: &str) -> (String, String) {
    const BASE: [(&str, &str); 4] = [
        ("base_mrp_", "base orientation (MRP)"),
        ("base_v", "base velocity (world)"),
        ("base_w", "base angular velocity (base)"),
        ("base_", "base position"),
    ];
    for (prefix, title) in BASE {
        if let Some(rest) = entry.strip_prefix(prefix) {
            return (title.to_string(), rest.to_string());
        }
    }
    match entry.split_once('_') {
        Some((limb, rest)) => (limb.to_string(), rest.to_string()),
        None => (entry.to_string(), entry.to_string()),
    }
}

/// The panels of `series` at `times` (states and node controls: straight lines between
/// mesh points; piecewise-constant controls: steps).
pub fn plot(series: &[Series], times: &[f64], piecewise_constant: bool) -> Plot {
    let mut out = Plot {
        panels: Vec::new(),
        not_drawn: Vec::new(),
    };
    for s in series {
        if s.is_matrix {
            out.not_drawn.push(s.name.clone());
            continue;
        }
        let curve = |i: usize, label: String| Curve {
            label,
            points: s
                .values
                .iter()
                .zip(times)
                .map(|(v, &t)| (t, v[i]))
                .collect(),
            steps: piecewise_constant.then(|| times.last().copied().unwrap_or(0.0)),
            lower: s.lower[i],
            upper: s.upper[i],
        };
        let named = s
            .labels
            .iter()
            .all(|l| l.starts_with(&format!("{}.", s.name)));
        if named && s.len > 1 {
            // Consecutive entries of one group share a panel.
            for i in 0..s.len {
                let entry = &s.labels[i][s.name.len() + 1..];
                let (group, legend) = robot_group(entry);
                let title = format!("{}: {group}", s.name);
                match out.panels.last_mut() {
                    Some(p) if p.title == title => p.curves.push(curve(i, legend)),
                    _ => out.panels.push(Panel {
                        title,
                        curves: vec![curve(i, legend)],
                    }),
                }
            }
        } else {
            for start in (0..s.len).step_by(GROUP) {
                let end = (start + GROUP).min(s.len);
                let title = if s.len == 1 {
                    s.name.clone()
                } else {
                    format!("{}[{start}..{end}]", s.name)
                };
                out.panels.push(Panel {
                    title,
                    curves: (start..end)
                        .map(|i| curve(i, s.labels[i].clone()))
                        .collect(),
                });
            }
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

/// XML text: `&`, `<` and `>` escaped.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The SVG document of `plot` (an empty plot says so).
pub fn svg(title: &str, plot: &Plot) -> String {
    let panels = &plot.panels;
    let footer = if plot.not_drawn.is_empty() { 0.0 } else { 24.0 };
    let height = GAP + panels.len().max(1) as f64 * (PANEL + GAP) + footer;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(
        s,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{}" y="18" font-size="13">{}</text>"#,
        MARGIN_LEFT,
        escape(title)
    );
    if panels.is_empty() {
        let _ = writeln!(s, r#"<text x="{MARGIN_LEFT}" y="60">(none)</text>"#);
    }
    let plot_w = WIDTH - MARGIN_LEFT - MARGIN_RIGHT;
    for (p, panel) in panels.iter().enumerate() {
        let top = GAP + p as f64 * (PANEL + GAP);
        let curves = &panel.curves;
        let t_min = curves
            .iter()
            .filter_map(|c| c.points.first().map(|q| q.0))
            .fold(f64::INFINITY, f64::min);
        let t_max = curves
            .iter()
            .map(|c| {
                c.steps
                    .unwrap_or_else(|| c.points.last().map_or(1.0, |q| q.0))
            })
            .fold(f64::NEG_INFINITY, f64::max);
        let (t_min, t_max) = if t_min.is_finite() && t_max > t_min {
            (t_min, t_max)
        } else {
            (0.0, 1.0)
        };
        // The range of the values and of the finite bounds they come near (a bound far
        // outside the values would squash the curves: it is drawn only when within the
        // values' range widened by half on each side).
        let (mut lo, mut hi) = curves
            .iter()
            .flat_map(|c| c.points.iter().map(|q| q.1))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        if hi - lo < 1e-12 {
            (lo, hi) = (lo - 0.5, hi + 0.5);
        }
        let reach = 0.5 * (hi - lo);
        let (near_lo, near_hi) = (lo - reach, hi + reach);
        let near = |b: f64| b.is_finite() && b >= near_lo && b <= near_hi;
        for c in curves {
            for b in [c.lower, c.upper] {
                if near(b) {
                    lo = lo.min(b);
                    hi = hi.max(b);
                }
            }
        }
        let x = |t: f64| MARGIN_LEFT + (t - t_min) / (t_max - t_min) * plot_w;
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
            r#"<text x="{}" y="{}" font-weight="bold">{}</text><text x="{}" y="{}" text-anchor="end">t = {}</text>"#,
            MARGIN_LEFT + 4.0,
            top - 5.0,
            escape(&panel.title),
            WIDTH - MARGIN_RIGHT,
            top + PANEL + 12.0,
            fmt(t_max)
        );
        for (i, c) in curves.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            for b in [c.lower, c.upper] {
                if near(b) {
                    let _ = writeln!(
                        s,
                        r#"<line x1="{MARGIN_LEFT}" x2="{:.2}" y1="{:.2}" y2="{:.2}" stroke="{color}" stroke-dasharray="4 3" stroke-width="0.8"/>"#,
                        MARGIN_LEFT + plot_w,
                        y(b),
                        y(b)
                    );
                }
            }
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
                r#"<polyline fill="none" stroke="{color}" stroke-width="1.5" points="{}"/>"#,
                path.trim_end()
            );
            let _ = writeln!(
                s,
                r#"<text x="{:.2}" y="{:.2}" fill="{color}">{}</text>"#,
                MARGIN_LEFT + plot_w + 8.0,
                top + 12.0 + 13.0 * i as f64,
                escape(&c.label)
            );
        }
    }
    if !plot.not_drawn.is_empty() {
        let _ = writeln!(
            s,
            r#"<text x="{MARGIN_LEFT}" y="{:.2}">not drawn (matrices; in solution.json and trajectory.csv): {}</text>"#,
            height - 10.0,
            escape(&plot.not_drawn.join(", "))
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(label: &str, points: Vec<(f64, f64)>, steps: Option<f64>) -> Plot {
        Plot {
            panels: vec![Panel {
                title: label.into(),
                curves: vec![Curve {
                    label: label.into(),
                    points,
                    steps,
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                }],
            }],
            not_drawn: Vec::new(),
        }
    }

    #[test]
    fn a_ramp_spans_its_panel() {
        let doc = svg("states", &one("x", vec![(0.0, 0.0), (1.0, 2.0)], None));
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
        let doc = svg(
            "controls",
            &one("u", vec![(0.0, 1.0), (0.5, -1.0)], Some(1.0)),
        );
        let line = doc.lines().find(|l| l.starts_with("<polyline")).unwrap();
        assert_eq!(line.matches(',').count(), 4, "{line}");
    }

    fn series(name: &str, labels: &[&str], bound: f64) -> Series {
        Series {
            name: name.into(),
            len: labels.len(),
            values: vec![vec![0.5; labels.len()], vec![-0.5; labels.len()]],
            labels: labels.iter().map(|l| l.to_string()).collect(),
            lower: vec![-bound; labels.len()],
            upper: vec![bound; labels.len()],
            is_matrix: false,
        }
    }

    #[test]
    fn robot_vectors_are_grouped_per_limb_and_others_by_three() {
        let q = series(
            "q",
            &[
                "q.base_x",
                "q.base_y",
                "q.base_mrp_x",
                "q.LF_HAA",
                "q.LF_HFE",
                "q.RH_KFE",
            ],
            1.0,
        );
        let lambda = series(
            "lambda",
            &["lambda[0]", "lambda[1]", "lambda[2]", "lambda[3]"],
            1.0,
        );
        let plot = plot(&[q, lambda], &[0.0, 1.0], false);
        let titles: Vec<&str> = plot.panels.iter().map(|p| p.title.as_str()).collect();
        assert_eq!(
            titles,
            [
                "q: base position",
                "q: base orientation (MRP)",
                "q: LF",
                "q: RH",
                "lambda[0..3]",
                "lambda[3..4]"
            ]
        );
        let legends: Vec<&str> = plot.panels[2]
            .curves
            .iter()
            .map(|c| c.label.as_str())
            .collect();
        assert_eq!(legends, ["HAA", "HFE"]);
    }

    #[test]
    fn near_bounds_are_dashed_and_far_ones_left_out() {
        let near = plot(&[series("v", &["v[0]"], 1.0)], &[0.0, 1.0], false);
        let doc = svg("states", &near);
        assert_eq!(doc.matches("stroke-dasharray").count(), 2, "{doc}");
        let far = plot(&[series("v", &["v[0]"], 100.0)], &[0.0, 1.0], false);
        assert_eq!(svg("states", &far).matches("stroke-dasharray").count(), 0);
    }
}
