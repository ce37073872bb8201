//! `suf_affine`: the largest radius an affine recourse can reject at one point, as a
//! second-order cone program with exact norms.
//!
//! With the disturbance `f = r E φ` (φ in the unit set) and the recourse
//! `delta = D(K) f`, `D(K) = D0 + sum_j K_j D_j`, row i is
//! `a_i + (C_i + B_i D(K)) r E φ = a_i + v_i' φ` with
//! `v_i = r p_i + sum_j Gbar_j q_ij`, `p_i = E'(C_i + B_i D0)'`, `q_ij = E' D_j' B_i'` and
//! `Gbar = r K`: linear in the variables `(r, Gbar)`, so the program is convex.
//! For every φ of the unit set:
//! - an inequality holds iff `a_i + sigma(v_i) <= 0`: `norm(v_i)` for a ball (a
//!   second-order cone), `sum(abs(v_i))` for a cube (auxiliaries `t >= abs(v_i)`),
//!   `max(0, v_i)` for the interval (`a_i <= 0`, checked nominally, and `a_i + v_i <= 0`);
//! - an equation holds iff `v_i = 0` (its nominal part is checked apart).
//!
//! Maximise `r >= 0`.

use super::conic::{Conic, Outcome, Row};
use crate::check::sets::UnitSet;

/// The rows' coefficients in φ as linear functions of `(r, Gbar)`, for the rows that
/// depend on the disturbance or the recourse at all.
#[derive(Debug, Clone)]
pub struct Coefficients {
    pub nphi: usize,
    pub ng: usize,
    /// Per row: its index among the block's rows, `p_i` (nφ) and the nonzero `q_ij`.
    pub rows: Vec<CoefficientRow>,
}

#[derive(Debug, Clone)]
pub struct CoefficientRow {
    pub row: usize,
    pub equation: bool,
    /// The nominal value (clamped to <= 0 within the nominal tolerance).
    pub a: f64,
    pub p: Vec<f64>,
    pub q: Vec<(usize, Vec<f64>)>,
}

impl CoefficientRow {
    /// `v_i` at `(r, Gbar)`.
    pub fn value(&self, r: f64, gbar: &[f64]) -> Vec<f64> {
        let mut v: Vec<f64> = self.p.iter().map(|p| r * p).collect();
        for (j, q) in &self.q {
            for (vm, qm) in v.iter_mut().zip(q) {
                *vm += gbar[*j] * qm;
            }
        }
        v
    }

    /// Row `m` of `v_i` as (variable, coefficient) pairs: `r` is variable 0, `Gbar_j` is
    /// `1 + j`.
    fn entries(&self, m: usize, sign: f64) -> Vec<(usize, f64)> {
        let mut e = Vec::with_capacity(1 + self.q.len());
        if self.p[m] != 0.0 {
            e.push((0, sign * self.p[m]));
        }
        for (j, q) in &self.q {
            if q[m] != 0.0 {
                e.push((1 + j, sign * q[m]));
            }
        }
        e
    }
}

/// The affine optimum at one point.
#[derive(Debug, Clone)]
pub struct Affine {
    /// `suf_affine` (infinite when the program is unbounded).
    pub radius: f64,
    /// `Gbar = r K` at the optimum.
    pub gbar: Vec<f64>,
    /// `sum |z_i|` over the duals of the rows' right-hand sides: by concavity of the
    /// optimal value in them, relaxing every row by `v` raises the optimum by at most
    /// `v` times this.
    pub dual_sum: f64,
    /// The worst-case φ (unit vectors) of the active ball rows.
    pub worst: Vec<Vec<f64>>,
    /// clarabel reached only its reduced accuracy.
    pub reduced: bool,
}

/// Solves the SOCP for the unit set `unit`.
pub fn solve(coefficients: &Coefficients, unit: UnitSet) -> Result<Affine, String> {
    let (nphi, ng) = (coefficients.nphi, coefficients.ng);
    let n_aux = match unit {
        UnitSet::Cube => coefficients.rows.iter().filter(|r| !r.equation).count() * nphi,
        _ => 0,
    };
    let n = 1 + ng + n_aux;
    let mut q = vec![0.0; n];
    q[0] = -1.0;
    let mut c = Conic::new(n, q);
    // Rows whose right-hand side is a row's nominal part or a coefficient equation.
    let mut perturbed: Vec<usize> = Vec::new();
    let mut cones: Vec<(usize, usize)> = Vec::new();
    for row in coefficients.rows.iter().filter(|r| r.equation) {
        for m in 0..nphi {
            let e = row.entries(m, 1.0);
            if !e.is_empty() {
                perturbed.push(c.len());
                c.equal([(e, 0.0)]);
            }
        }
    }
    c.at_most([(vec![(0, -1.0)], 0.0)]);
    let mut aux = 1 + ng;
    for row in coefficients.rows.iter() {
        if row.equation {
            continue;
        }
        match unit {
            UnitSet::Ball => {}
            UnitSet::Cube => {
                let mut sum = Vec::with_capacity(nphi);
                for m in 0..nphi {
                    let t = aux;
                    aux += 1;
                    for sign in [1.0, -1.0] {
                        let mut e = row.entries(m, sign);
                        e.push((t, -1.0));
                        perturbed.push(c.len());
                        c.at_most([(e, 0.0)]);
                    }
                    sum.push((t, 1.0));
                }
                perturbed.push(c.len());
                c.at_most([(sum, -row.a)]);
            }
            UnitSet::Interval => {
                perturbed.push(c.len());
                c.at_most([(row.entries(0, 1.0), -row.a)]);
            }
        }
    }
    if unit == UnitSet::Ball {
        for (i, row) in coefficients.rows.iter().enumerate() {
            if row.equation {
                continue;
            }
            let mut rows: Vec<Row> = vec![(Vec::new(), -row.a)];
            rows.extend((0..nphi).map(|m| (row.entries(m, -1.0), 0.0)));
            perturbed.push(c.len());
            cones.push((i, c.len()));
            c.second_order(rows);
        }
    }
    match c.solve()? {
        Outcome::Unbounded => Ok(Affine {
            radius: f64::INFINITY,
            gbar: vec![f64::NAN; ng],
            dual_sum: 0.0,
            worst: Vec::new(),
            reduced: false,
        }),
        Outcome::Infeasible => Err(
            "the affine program is infeasible although r = 0 satisfies it (numerical trouble)"
                .into(),
        ),
        Outcome::Solved { x, z, reduced } => {
            let r = x[0].max(0.0);
            let gbar = x[1..1 + ng].to_vec();
            let dual_sum = perturbed.iter().map(|&i| z[i].abs()).sum();
            let mut worst = Vec::new();
            for &(i, _) in &cones {
                let row = &coefficients.rows[i];
                let v = row.value(r, &gbar);
                let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                let slack = -row.a - norm;
                if norm > 0.0 && slack <= 1e-6 * (1.0 + row.a.abs()) {
                    worst.push(v.iter().map(|x| x / norm).collect());
                }
            }
            Ok(Affine {
                radius: r,
                gbar,
                dual_sum,
                worst,
                reduced,
            })
        }
    }
}
