//! A point or a step of the primal-dual iteration, in the variables of the barrier problem.
//!
//! The primal variables are `w = (x, s)`: the n free variables of the problem and one slack
//! per inequality row (`g(x) - s = 0`, `g_l <= s <= g_u`). Bound multipliers are stored
//! compressed: `z_l[k]` belongs to the k-th entry of the list of lower-bounded `w`
//! indices, `z_u[k]` likewise for upper bounds.

#[derive(Debug, Clone, PartialEq)]
pub struct PrimalDual {
    pub x: Vec<f64>,
    pub s: Vec<f64>,
    pub lambda: Vec<f64>,
    pub z_l: Vec<f64>,
    pub z_u: Vec<f64>,
}

impl PrimalDual {
    pub fn zeros(n: usize, n_slacks: usize, m: usize, n_lower: usize, n_upper: usize) -> Self {
        Self {
            x: vec![0.0; n],
            s: vec![0.0; n_slacks],
            lambda: vec![0.0; m],
            z_l: vec![0.0; n_lower],
            z_u: vec![0.0; n_upper],
        }
    }

    /// `w = (x, s)` entry `i`.
    #[inline]
    pub fn w(&self, i: usize) -> f64 {
        let n = self.x.len();
        if i < n { self.x[i] } else { self.s[i - n] }
    }

    #[inline]
    pub fn w_mut(&mut self, i: usize) -> &mut f64 {
        let n = self.x.len();
        if i < n {
            &mut self.x[i]
        } else {
            &mut self.s[i - n]
        }
    }

    fn parts(&self) -> [&Vec<f64>; 5] {
        [&self.x, &self.s, &self.lambda, &self.z_l, &self.z_u]
    }

    fn parts_mut(&mut self) -> [&mut Vec<f64>; 5] {
        [
            &mut self.x,
            &mut self.s,
            &mut self.lambda,
            &mut self.z_l,
            &mut self.z_u,
        ]
    }

    pub fn copy_from(&mut self, other: &Self) {
        for (a, b) in self.parts_mut().into_iter().zip(other.parts()) {
            a.copy_from_slice(b);
        }
    }

    pub fn fill(&mut self, value: f64) {
        for a in self.parts_mut() {
            a.fill(value);
        }
    }

    /// `self += alpha * other`.
    pub fn axpy(&mut self, alpha: f64, other: &Self) {
        for (a, b) in self.parts_mut().into_iter().zip(other.parts()) {
            for (ai, bi) in a.iter_mut().zip(b) {
                *ai += alpha * bi;
            }
        }
    }

    /// `self = a - b`.
    pub fn set_difference(&mut self, a: &Self, b: &Self) {
        for ((o, a), b) in self.parts_mut().into_iter().zip(a.parts()).zip(b.parts()) {
            for ((oi, ai), bi) in o.iter_mut().zip(a).zip(b) {
                *oi = ai - bi;
            }
        }
    }

    /// Euclidean inner product over all parts.
    pub fn dot(&self, other: &Self) -> f64 {
        self.parts()
            .into_iter()
            .zip(other.parts())
            .map(|(a, b)| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>())
            .sum()
    }

    pub fn scale(&mut self, factor: f64) {
        for a in self.parts_mut() {
            a.iter_mut().for_each(|v| *v *= factor);
        }
    }

    pub fn norm_inf(&self) -> f64 {
        self.parts()
            .into_iter()
            .flat_map(|v| v.iter())
            .fold(0.0, |acc: f64, v| acc.max(v.abs()))
    }

    /// Max-norm of the primal part `(x, s)`.
    pub fn primal_norm_inf(&self) -> f64 {
        self.x
            .iter()
            .chain(&self.s)
            .fold(0.0, |acc: f64, v| acc.max(v.abs()))
    }

    pub fn is_finite(&self) -> bool {
        self.parts()
            .into_iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
    }
}
