//! What the anymal_kinova benches share: the robot folder, the timer and the Pinocchio
//! reference figures.
#![allow(dead_code)] // each bench uses its own part

use std::path::PathBuf;
use std::time::Instant;

/// The robot's URDF: `anymal_kinova.urdf` in `BRACE_ANYMAL_DIR` if set, else the
/// std-lib's copy (`std-lib/robots/anymal_kinova/`).
pub fn urdf() -> PathBuf {
    match std::env::var_os("BRACE_ANYMAL_DIR") {
        Some(p) => PathBuf::from(p).join("anymal_kinova.urdf"),
        None => PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../std-lib/robots/anymal_kinova/anymal_kinova.urdf"
        )),
    }
}

/// PINOCCHIO_TIMINGS.md, from `BRACE_ANYMAL_DIR` if set, else from
/// `tests/data/anymal_kinova/` (empty if missing: the comparisons are then left out).
pub fn pinocchio_table() -> String {
    let path = match std::env::var_os("BRACE_ANYMAL_DIR") {
        Some(p) => PathBuf::from(p).join("PINOCCHIO_TIMINGS.md"),
        None => PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/data/anymal_kinova/PINOCCHIO_TIMINGS.md"
        )),
    };
    std::fs::read_to_string(path).unwrap_or_default()
}

/// Best-of-30 mean microseconds per call of `f` over batches of `calls` calls.
pub fn time_us(calls: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..calls / 10 {
        f();
    }
    (0..30)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..calls {
                f();
            }
            start.elapsed().as_secs_f64() * 1e6 / calls as f64
        })
        .fold(f64::INFINITY, f64::min)
}

/// The C++ column of PINOCCHIO_TIMINGS.md for the row starting with `call`, as (lo, hi).
pub fn pinocchio_us(table: &str, call: &str) -> Option<(f64, f64)> {
    let line = table
        .lines()
        .find(|l| l.trim_start().starts_with(&format!("| {call} |")))?;
    let cells: Vec<&str> = line.split('|').map(str::trim).collect();
    let nums: Vec<f64> = cells
        .get(3)?
        .split('-')
        .filter_map(|x| x.trim().parse().ok())
        .collect();
    match nums.as_slice() {
        [x] => Some((*x, *x)),
        [lo, hi] => Some((*lo, *hi)),
        _ => None,
    }
}

/// Milliseconds of one run of `f`, with its result.
pub fn time_once<R>(f: impl FnOnce() -> R) -> (R, f64) {
    let start = Instant::now();
    let r = f();
    (r, start.elapsed().as_secs_f64() * 1e3)
}
