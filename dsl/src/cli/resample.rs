//! `brace resample SOLUTION.json --rate HZ`: the trajectory of a solution on a uniform
//! grid of `rate` samples per second (e.g. 400 Hz playback, as in the paper), as CSV.
//!
//! States: linear between mesh points (`--states linear`, the paper's choice) or cubic
//! Hermite (`--states hermite`) with slopes from the three-point differences of the mesh
//! values (one-sided at the ends). Controls are held constant on each interval, which is
//! exact for this transcription; node controls (a value at every mesh point) are linear
//! between mesh points.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::Value;

use super::{FAILURE, SUCCESS, USAGE_ERROR};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A solution.json written by `brace solve`.
    pub solution: PathBuf,
    /// Samples per second.
    #[arg(long)]
    pub rate: f64,
    /// How states are interpolated between mesh points.
    #[arg(long, default_value = "linear", value_parser = ["linear", "hermite"])]
    pub states: String,
    /// Output CSV (default: trajectory_<rate>hz.csv next to the solution).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// At most this many samples (rows of the CSV): 10 million, e.g. 400 Hz for 7 hours.
pub const MAX_SAMPLES: f64 = 1e7;

/// The value at `t` of mesh data `ys` at `times`, linear or cubic Hermite.
pub fn interpolate(times: &[f64], ys: &[f64], t: f64, hermite: bool) -> f64 {
    let n = times.len();
    if n == 1 {
        return ys[0];
    }
    let k = times
        .partition_point(|&tk| tk <= t)
        .saturating_sub(1)
        .min(n - 2);
    let h = times[k + 1] - times[k];
    let s = ((t - times[k]) / h).clamp(0.0, 1.0);
    if !hermite {
        return ys[k] + s * (ys[k + 1] - ys[k]);
    }
    let slope = |i: usize| {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        (ys[b] - ys[a]) / (times[b] - times[a])
    };
    let (m0, m1) = (slope(k), slope(k + 1));
    let (s2, s3) = (s * s, s * s * s);
    (2.0 * s3 - 3.0 * s2 + 1.0) * ys[k]
        + (s3 - 2.0 * s2 + s) * h * m0
        + (-2.0 * s3 + 3.0 * s2) * ys[k + 1]
        + (s3 - s2) * h * m1
}

fn resample(solution: &Value, rate: f64, hermite: bool) -> Result<String, String> {
    let crate::solution_file::Series {
        times,
        states,
        controls,
    } = crate::solution_file::series(solution)?;
    if states.is_empty() {
        return Err("the solution has no states".into());
    }
    let t_end = times[times.len() - 1];
    let count = (t_end * rate).floor() + 1.0;
    if count > MAX_SAMPLES {
        return Err(format!(
            "--rate {rate} over {t_end} s gives {count:.3e} samples, more than the limit of {MAX_SAMPLES:.0e}"
        ));
    }
    let samples = count as usize;
    let mut csv = String::from("t");
    for (name, rows) in states.iter().chain(&controls) {
        let width = rows.first().map_or(0, Vec::len);
        for i in 0..width {
            if width == 1 {
                let _ = write!(csv, ",{name}");
            } else {
                let _ = write!(csv, ",{name}[{i}]");
            }
        }
    }
    csv.push('\n');
    for j in 0..samples {
        let t = (j as f64 / rate).min(t_end);
        let _ = write!(csv, "{t}");
        for (_, rows) in &states {
            for i in 0..rows.first().map_or(0, Vec::len) {
                let ys: Vec<f64> = rows.iter().map(|r| r[i]).collect();
                let _ = write!(csv, ",{}", interpolate(&times, &ys, t, hermite));
            }
        }
        let k = times
            .partition_point(|&tk| tk <= t)
            .saturating_sub(1)
            .min(times.len() - 2);
        for (_, rows) in &controls {
            if rows.len() == times.len() {
                for i in 0..rows[0].len() {
                    let ys: Vec<f64> = rows.iter().map(|r| r[i]).collect();
                    let _ = write!(csv, ",{}", interpolate(&times, &ys, t, false));
                }
                continue;
            }
            for v in &rows[k.min(rows.len() - 1)] {
                let _ = write!(csv, ",{v}");
            }
        }
        csv.push('\n');
    }
    Ok(csv)
}

pub fn run(args: &Args) -> u8 {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        eprintln!("error: --rate must be a positive number of samples per second");
        return USAGE_ERROR;
    }
    let parsed = crate::limits::read_json(&args.solution);
    let csv = match parsed.and_then(|v| resample(&v, args.rate, args.states == "hermite")) {
        Ok(csv) => csv,
        Err(e) => {
            eprintln!("error: cannot resample `{}`: {e}", args.solution.display());
            return USAGE_ERROR;
        }
    };
    let out = args.out.clone().unwrap_or_else(|| {
        args.solution
            .with_file_name(format!("trajectory_{}hz.csv", args.rate))
    });
    let tmp = out.with_extension("tmp");
    match std::fs::write(&tmp, csv).and_then(|_| std::fs::rename(&tmp, &out)) {
        Ok(()) => {
            eprintln!("wrote {}", out.display());
            SUCCESS
        }
        Err(e) => {
            eprintln!("error: cannot write `{}`: {e}", out.display());
            FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::interpolate;

    #[test]
    fn hermite_reproduces_a_quadratic_inside_and_linear_joins_the_points() {
        let times: Vec<f64> = (0..=10).map(|k| k as f64 * 0.1).collect();
        let ys: Vec<f64> = times.iter().map(|t| t * t).collect();
        // Central differences are exact slopes of a quadratic away from the ends.
        let t = 0.537;
        assert!((interpolate(&times, &ys, t, true) - t * t).abs() < 1e-12);
        let linear = interpolate(&times, &ys, t, false);
        let expected = 0.25 + (t - 0.5) / 0.1 * (0.36 - 0.25);
        assert!((linear - expected).abs() < 1e-12);
        assert_eq!(interpolate(&times, &ys, 1.0, false), 1.0);
    }
}
