//! `brace resample SOLUTION.json --rate HZ`: the trajectory of a solution on a uniform
//! grid of `rate` samples per second (e.g. 400 Hz playback, as in the paper), as CSV or as
//! a solution file on the sample mesh (`--format json`).
//!
//! States: linear between mesh points (`--states linear`, the paper's choice) or cubic
//! Hermite (`--states hermite`) with slopes from the three-point differences of the mesh
//! values (one-sided at the ends). Controls are held constant on each interval, which is
//! exact for this transcription; node controls (a value at every mesh point) are linear
//! between mesh points.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::Value;

use crate::solution_file::Columns;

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
    /// `csv`: one row per sample; `json`: a solution file of the same model on the
    /// sample mesh, which `brace suf --solution` and the other commands read.
    #[arg(long, default_value = "csv", value_parser = ["csv", "json"])]
    pub format: String,
    /// Output file (default: trajectory_<rate>hz.csv or .json next to the solution).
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

/// A solution's series on the uniform grid: sample times, each state's rows at the
/// samples, each control's rows on the intervals between samples (held from the interval
/// of the original mesh the sample starts in), or at the samples for node controls.
pub struct Resampled {
    /// The solution's horizon (the last sample is earlier when the rate does not divide
    /// it).
    pub horizon: f64,
    pub times: Vec<f64>,
    pub states: Columns,
    pub controls: Columns,
}

/// Samples `solution` at `rate` per second from 0 to its horizon.
pub fn resample(solution: &Value, rate: f64, hermite: bool) -> Result<Resampled, String> {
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
    let samples: Vec<f64> = (0..count as usize)
        .map(|j| (j as f64 / rate).min(t_end))
        .collect();
    let column = |rows: &[Vec<f64>], at: &[f64], hermite: bool| -> Vec<Vec<f64>> {
        let width = rows.first().map_or(0, Vec::len);
        let entries: Vec<Vec<f64>> = (0..width)
            .map(|i| rows.iter().map(|r| r[i]).collect())
            .collect();
        at.iter()
            .map(|&t| {
                entries
                    .iter()
                    .map(|ys| interpolate(&times, ys, t, hermite))
                    .collect()
            })
            .collect()
    };
    let held = |rows: &[Vec<f64>], at: &[f64]| -> Vec<Vec<f64>> {
        at.iter()
            .map(|&t| {
                let k = times
                    .partition_point(|&tk| tk <= t)
                    .saturating_sub(1)
                    .min(rows.len() - 1);
                rows[k].clone()
            })
            .collect()
    };
    let interval_starts = &samples[..samples.len().saturating_sub(1).max(1)];
    Ok(Resampled {
        states: states
            .iter()
            .map(|(name, rows)| (name.clone(), column(rows, &samples, hermite)))
            .collect(),
        controls: controls
            .iter()
            .map(|(name, rows)| {
                let values = if rows.len() == times.len() {
                    column(rows, &samples, false)
                } else {
                    held(rows, interval_starts)
                };
                (name.clone(), values)
            })
            .collect(),
        times: samples,
        horizon: t_end,
    })
}

/// One row per sample: the time, the states, then the controls (a step control's value
/// on the interval the sample starts; the last sample repeats the last interval's).
fn csv(r: &Resampled) -> String {
    let mut csv = String::from("t");
    for (name, rows) in r.states.iter().chain(&r.controls) {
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
    for (j, t) in r.times.iter().enumerate() {
        let _ = write!(csv, "{t}");
        for (_, rows) in r.states.iter().chain(&r.controls) {
            for v in &rows[j.min(rows.len() - 1)] {
                let _ = write!(csv, ",{v}");
            }
        }
        csv.push('\n');
    }
    csv
}

/// The resampled trajectory as a solution file that the commands reading solutions take
/// (`suf --solution`, `solve --init`, `view`): `intervals` is the number of sample
/// intervals, so it is the solution of the same model on that mesh (`--set` its mesh
/// param to it). The NLP vector and multipliers of the original mesh are left out; the
/// rest is kept, with `resampled` saying where it came from.
pub fn solution(original: &Value, r: &Resampled, rate: f64, states: &str) -> Result<Value, String> {
    let intervals = r.times.len() - 1;
    let t_end = r.horizon;
    if intervals == 0 || ((intervals as f64) - t_end * rate).abs() > 1e-9 * (t_end * rate).max(1.0)
    {
        return Err(format!(
            "--rate {rate} does not divide the horizon {t_end} s into whole intervals, which a \
             solution file needs (the CSV output has no such limit)"
        ));
    }
    let section = |columns: &Columns| -> Value {
        Value::Object(
            columns
                .iter()
                .map(|(name, rows)| (name.clone(), serde_json::json!(rows)))
                .collect(),
        )
    };
    let mut out = original.clone();
    if let Some(map) = out.as_object_mut() {
        for key in ["nlp", "multipliers", "base_quaternion_xyzw"] {
            map.remove(key);
        }
    }
    out["intervals"] = serde_json::json!(intervals);
    out["time"] = serde_json::json!(r.times);
    out["states"] = section(&r.states);
    out["controls"] = section(&r.controls);
    out["resampled"] = serde_json::json!({
        "rate_hz": rate,
        "states": states,
        "from_intervals": original["intervals"],
    });
    Ok(out)
}

pub fn run(args: &Args) -> u8 {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        eprintln!("error: --rate must be a positive number of samples per second");
        return USAGE_ERROR;
    }
    let json = args.format == "json";
    let text = crate::limits::read_json(&args.solution).and_then(|v| {
        let r = resample(&v, args.rate, args.states == "hermite")?;
        if json {
            let s = solution(&v, &r, args.rate, &args.states)?;
            serde_json::to_string(&s).map_err(|e| e.to_string())
        } else {
            Ok(csv(&r))
        }
    });
    let text = match text {
        Ok(text) => text,
        Err(e) => {
            eprintln!("error: cannot resample `{}`: {e}", args.solution.display());
            return USAGE_ERROR;
        }
    };
    let out = args.out.clone().unwrap_or_else(|| {
        let ext = if json { "json" } else { "csv" };
        args.solution
            .with_file_name(format!("trajectory_{}hz.{ext}", args.rate))
    });
    match super::out_dir::write_whole(&out, &text) {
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
