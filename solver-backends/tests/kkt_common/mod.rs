//! Loading the flagship's KKT data (`tests/data/kkt/`, format in its README) into the
//! structures of `brace_solvers::ipm::kkt`. Shared by the KKT tests and the benchmark.
#![allow(dead_code)]

use std::path::PathBuf;

use brace_solvers::ipm::kkt::KktStructure;
use serde_json::Value;

pub const CASES: [&str; 4] = [
    "flat_M11_G1_guess",
    "flat_M11_G3_warm",
    "flat_M41_G1_guess",
    "flat_M41_G3_warm",
];

/// The folder of the cases: `tests/data/kkt/` in the repository, or `kkt/` under
/// `BRACE_SHARED_DIR` if that is set.
pub fn kkt_dir() -> PathBuf {
    match std::env::var_os("BRACE_SHARED_DIR") {
        Some(d) => PathBuf::from(d).join("kkt"),
        None => PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/kkt")),
    }
}

/// One case: H (lower triangle), J, and the bound layout.
pub struct KktCase {
    pub name: String,
    pub n: usize,
    pub m: usize,
    pub hessian: Vec<(usize, usize)>,
    pub h: Vec<f64>,
    pub jacobian: Vec<(usize, usize)>,
    pub j: Vec<f64>,
    pub inequality_rows: Vec<usize>,
    pub has_lower: Vec<bool>,
    pub has_upper: Vec<bool>,
    /// Slack bounds of the inequality rows (`g_lower`, `g_upper` finite?).
    pub slack_lower: Vec<bool>,
    pub slack_upper: Vec<bool>,
}

/// Matrix Market coordinate file: (rows, cols, 0-based entries, values).
fn read_mtx(path: &PathBuf) -> (usize, usize, Vec<(usize, usize)>, Vec<f64>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('%') && !l.trim().is_empty());
    let header: Vec<usize> = lines
        .next()
        .expect("size line")
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    let (rows, cols, nnz) = (header[0], header[1], header[2]);
    let mut idx = Vec::with_capacity(nnz);
    let mut val = Vec::with_capacity(nnz);
    for line in lines {
        let mut t = line.split_whitespace();
        let r: usize = t.next().unwrap().parse().unwrap();
        let c: usize = t.next().unwrap().parse().unwrap();
        let v: f64 = t.next().unwrap().parse().unwrap();
        idx.push((r - 1, c - 1));
        val.push(v);
    }
    assert_eq!(idx.len(), nnz, "{}", path.display());
    (rows, cols, idx, val)
}

fn indices(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

fn finite_flags(v: &Value) -> Vec<bool> {
    v.as_array().unwrap().iter().map(|x| !x.is_null()).collect()
}

pub fn load(name: &str) -> KktCase {
    let dir = kkt_dir();
    let meta: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join(format!("{name}.json"))).expect("case json"),
    )
    .unwrap();
    let n = meta["n"].as_u64().unwrap() as usize;
    let m = meta["m"].as_u64().unwrap() as usize;
    let (hr, hc, hessian, h) = read_mtx(&dir.join(format!("{name}_H.mtx")));
    let (jr, jc, jacobian, j) = read_mtx(&dir.join(format!("{name}_J.mtx")));
    assert_eq!((hr, hc, jr, jc), (n, n, m, n));
    let inequality_rows = indices(&meta["inequality_rows"]);
    let g_lower = finite_flags(&meta["g_lower"]);
    let g_upper = finite_flags(&meta["g_upper"]);
    KktCase {
        name: name.to_string(),
        n,
        m,
        hessian,
        h,
        jacobian,
        j,
        slack_lower: inequality_rows.iter().map(|&r| g_lower[r]).collect(),
        slack_upper: inequality_rows.iter().map(|&r| g_upper[r]).collect(),
        inequality_rows,
        has_lower: finite_flags(&meta["x_lower"]),
        has_upper: finite_flags(&meta["x_upper"]),
    }
}

impl KktCase {
    /// The Newton-system structure: slacks on the inequality rows, bound lists over w = (x, s).
    pub fn structure(&self) -> KktStructure {
        let n = self.n;
        let mut lower: Vec<usize> = (0..n).filter(|&i| self.has_lower[i]).collect();
        let mut upper: Vec<usize> = (0..n).filter(|&i| self.has_upper[i]).collect();
        lower.extend(
            (0..self.inequality_rows.len())
                .filter(|&k| self.slack_lower[k])
                .map(|k| n + k),
        );
        upper.extend(
            (0..self.inequality_rows.len())
                .filter(|&k| self.slack_upper[k])
                .map(|k| n + k),
        );
        KktStructure {
            n,
            m: self.m,
            slack_rows: self.inequality_rows.clone(),
            lower,
            upper,
            hessian: self.hessian.clone(),
            jacobian: self.jacobian.clone(),
        }
    }

    /// Bound multipliers giving Sigma = `sigma` on every bounded entry of w at unit slacks
    /// (split evenly between the two bounds of a doubly bounded entry).
    pub fn multipliers_for_sigma(&self, st: &KktStructure, sigma: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let nw = st.n + st.slack_rows.len();
        let mut count = vec![0.0; nw];
        for &i in st.lower.iter().chain(&st.upper) {
            count[i] += 1.0;
        }
        let z_l = st.lower.iter().map(|&i| sigma[i] / count[i]).collect();
        let z_u = st.upper.iter().map(|&i| sigma[i] / count[i]).collect();
        (z_l, z_u)
    }
}
