//! Fig. 7 of the paper's section VII: how the SUF of a plan depends on the rate at which
//! it is sampled for playback. The finest G3 trajectory is resampled at each rate (states
//! linear between mesh points, controls held, as `brace resample --format json`); the SUF
//! of each resampled trajectory by `brace suf` (the affine SUF, one SOCP per sample) is
//! interpolated linearly to the 400 Hz grid and compared with the SUF of the 400 Hz samples
//! themselves (the paper: about 0.5 N RMSE at 100 Hz).

use serde_json::{Value, json};

use super::study::{Read, Scenario, suf_of};
use crate::cli::resample::{interpolate, resample, solution};

/// The rates compared, and the reference rate of the playback.
pub const RATES: [f64; 5] = [10.0, 25.0, 50.0, 100.0, 200.0];
pub const REFERENCE: f64 = 400.0;

/// One rate's SUF over time and its RMSE against the reference.
pub struct Sampled {
    pub rate: f64,
    pub times: Vec<f64>,
    pub suf: Vec<f64>,
    pub rmse: f64,
}

/// The SUF per sample interval of `g3` (a solution of scenario `s`) resampled at `rate`:
/// the sample times and the affine SUF.
fn suf_at(s: &Scenario, g3: &Value, rate: f64) -> Result<(Vec<f64>, Vec<f64>), String> {
    let r = resample(g3, rate, false)?;
    let file = solution(g3, &r, rate, "linear")?;
    let intervals = r.times.len() - 1;
    let check = suf_of(
        &s.with_intervals(intervals),
        &file,
        Read::Trajectory,
        0,
        false,
    )?;
    if let Some(f) = check.failures.first() {
        return Err(format!("the SUF check at {rate} Hz: {f}"));
    }
    Ok((r.times[..intervals].to_vec(), check.affine))
}

/// Fig. 7's data: the reference and each rate in [`RATES`].
pub fn study(s: &Scenario, g3: &Value) -> Result<(Sampled, Vec<Sampled>), String> {
    let (ref_times, ref_suf) = suf_at(s, g3, REFERENCE)?;
    let mut out = Vec::new();
    for rate in RATES {
        let (times, suf) = suf_at(s, g3, rate)?;
        let squares: f64 = ref_times
            .iter()
            .zip(&ref_suf)
            .map(|(&t, &reference)| (interpolate(&times, &suf, t, false) - reference).powi(2))
            .sum();
        out.push(Sampled {
            rate,
            rmse: (squares / ref_times.len() as f64).sqrt(),
            times,
            suf,
        });
    }
    let reference = Sampled {
        rate: REFERENCE,
        rmse: 0.0,
        times: ref_times,
        suf: ref_suf,
    };
    Ok((reference, out))
}

pub fn record(s: &Scenario, reference: &Sampled, rates: &[Sampled]) -> Value {
    json!({
        "scenario": s.scenario,
        "incline_deg": s.incline_deg,
        "mesh_points": s.intervals + 1,
        "reference_rate_hz": reference.rate,
        "rates": rates.iter().map(|r| json!({
            "rate_hz": r.rate,
            "rmse_n": r.rmse,
            "suf_mean": r.suf.iter().sum::<f64>() / r.suf.len().max(1) as f64,
        })).collect::<Vec<_>>(),
    })
}
