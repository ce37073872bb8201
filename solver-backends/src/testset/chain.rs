//! A scalable, banded, convex NLP with a nonlinear constraint on every interval: the
//! hanging chain.
//!
//! N links of length at most L = 1.5 / N join (0, 0) to (1, 0); a unit weight (w = 1) at
//! each of the N - 1 interior nodes pulls them down (w = 1/N would leave gradients of size
//! 1/N, and Ipopt's absolute dual tolerance would then stop it 2e-5 short at N = 2000). Minimise the potential
//! energy `f = w sum_k y_k` subject to `((x_{k+1} - x_k)^2 + (y_{k+1} - y_k)^2) / L^2 <= 1`
//! (scaled by L^2 = O(1/N^2): unscaled, a violation of 1e-8 would lengthen every link by 1 %
//! at N = 2000, and Ipopt's answer sagged 1.5 % below the true optimum).
//! The problem is convex (linear objective, convex quadratic rows), every row is active at
//! the optimum, and the optimum is known: at equilibrium the horizontal tension H is the
//! same in every link and the vertical one grows by w per node, so the link angles obey
//! `tan(theta_k) = c (k - (N - 1) / 2)` with `c = w / H`, and c is the root of
//! `sum_k L cos(theta_k) = 1` (the span), found by bisection.
//!
//! Variables `[x_1 y_1 x_2 y_2 ... x_{N-1} y_{N-1}]` (n = 2N - 2), rows one per link (m = N).

use super::{Category, Expected, TestProblem, Tolerance};
use crate::nlp::{EvalError, Nlp};

/// The hanging chain with `links` links (n = 2 links - 2; 5001 links give 10,000 variables).
pub fn hanging_chain(links: usize) -> TestProblem {
    let chain = Chain::new(links.max(2));
    let (x_star, f_star) = chain.equilibrium();
    TestProblem {
        name: format!("hanging_chain_{}", chain.links),
        category: Category::Banded,
        expected: Expected::Optimum {
            objective: f_star,
            x: Some(x_star),
        },
        tolerance: Tolerance::DEFAULT,
        note: "banded, convex; every link constraint active; equilibrium known in closed form",
        nlp: Box::new(chain),
    }
}

struct Chain {
    links: usize,
    /// Maximum link length L.
    length: f64,
    /// Weight of each interior node, w.
    weight: f64,
}

const SPAN: f64 = 1.0;
const CHAIN_LENGTH: f64 = 1.5;

impl Chain {
    fn new(links: usize) -> Self {
        Self {
            links,
            length: CHAIN_LENGTH / links as f64,
            weight: 1.0,
        }
    }

    /// Node k (0..=N) of the point `x`, with the fixed ends filled in.
    fn node(&self, x: &[f64], k: usize) -> (f64, f64) {
        if k == 0 {
            (0.0, 0.0)
        } else if k == self.links {
            (SPAN, 0.0)
        } else {
            (x[2 * (k - 1)], x[2 * (k - 1) + 1])
        }
    }

    /// Link k's offset `(dx, dy)` from node k to node k + 1.
    fn link(&self, x: &[f64], k: usize) -> (f64, f64) {
        let (a, b) = (self.node(x, k), self.node(x, k + 1));
        (b.0 - a.0, b.1 - a.1)
    }

    /// Link angles for tension ratio c: `tan(theta_k) = c (k - (N - 1) / 2)`.
    fn span_for(&self, c: f64) -> f64 {
        let mid = (self.links as f64 - 1.0) / 2.0;
        (0..self.links)
            .map(|k| self.length / (1.0 + (c * (k as f64 - mid)).powi(2)).sqrt())
            .sum()
    }

    /// The equilibrium: bisection for c on the span, then the nodes link by link.
    fn equilibrium(&self) -> (Vec<f64>, f64) {
        let (mut lo, mut hi) = (0.0, 1.0);
        while self.span_for(hi) > SPAN {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.span_for(mid) > SPAN {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let c = 0.5 * (lo + hi);
        let mid = (self.links as f64 - 1.0) / 2.0;
        let mut x = vec![0.0; 2 * (self.links - 1)];
        let (mut px, mut py, mut energy) = (0.0, 0.0, 0.0);
        for k in 0..self.links - 1 {
            let t = c * (k as f64 - mid);
            let cos = 1.0 / (1.0 + t * t).sqrt();
            px += self.length * cos;
            py += self.length * t * cos;
            x[2 * k] = px;
            x[2 * k + 1] = py;
            energy += self.weight * py;
        }
        (x, energy)
    }
}

impl Nlp for Chain {
    fn num_variables(&self) -> usize {
        2 * (self.links - 1)
    }
    fn num_constraints(&self) -> usize {
        self.links
    }
    fn variable_bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        x_l.fill(f64::NEG_INFINITY);
        x_u.fill(f64::INFINITY);
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        g_l.fill(f64::NEG_INFINITY);
        g_u.fill(1.0);
    }
    /// A shallow parabola, strictly feasible (links of length <= 1.12 / N < L).
    fn initial_point(&self, x: &mut [f64]) {
        for k in 1..self.links {
            let t = k as f64 / self.links as f64;
            x[2 * (k - 1)] = t * SPAN;
            x[2 * (k - 1) + 1] = -0.5 * t * (1.0 - t);
        }
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let f = self.weight * x.iter().skip(1).step_by(2).sum::<f64>();
        if f.is_finite() {
            Ok(f)
        } else {
            Err(EvalError::new("objective is not finite"))
        }
    }
    fn gradient(&mut self, _x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        for (j, g) in grad.iter_mut().enumerate() {
            *g = if j % 2 == 1 { self.weight } else { 0.0 };
        }
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        for (k, gk) in g.iter_mut().enumerate() {
            let (dx, dy) = self.link(x, k);
            *gk = (dx * dx + dy * dy) / self.length.powi(2);
        }
        Ok(())
    }
    /// Link k depends on node k (if interior) and node k + 1 (if interior).
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = Vec::with_capacity(4 * self.links);
        for k in 0..self.links {
            if k >= 1 {
                s.extend([(k, 2 * (k - 1)), (k, 2 * (k - 1) + 1)]);
            }
            if k + 1 < self.links {
                s.extend([(k, 2 * k), (k, 2 * k + 1)]);
            }
        }
        s
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        let scale = 2.0 / self.length.powi(2);
        let mut i = 0;
        for k in 0..self.links {
            let (dx, dy) = self.link(x, k);
            if k >= 1 {
                values[i] = -scale * dx;
                values[i + 1] = -scale * dy;
                i += 2;
            }
            if k + 1 < self.links {
                values[i] = scale * dx;
                values[i + 1] = scale * dy;
                i += 2;
            }
        }
        Ok(())
    }
    /// Node j's diagonal (x and y) and the coupling of node j + 1 with node j.
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = Vec::with_capacity(4 * self.links);
        for j in 1..self.links {
            let (xj, yj) = (2 * (j - 1), 2 * (j - 1) + 1);
            s.extend([(xj, xj), (yj, yj)]);
            if j + 1 < self.links {
                s.extend([(xj + 2, xj), (yj + 2, yj)]);
            }
        }
        s
    }
    fn hessian_values(
        &mut self,
        _x: &[f64],
        _sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let scale = 2.0 / self.length.powi(2);
        let mut i = 0;
        for j in 1..self.links {
            // Node j is the far end of link j - 1 and the near end of link j.
            let diagonal = scale * (lambda[j - 1] + lambda[j]);
            values[i] = diagonal;
            values[i + 1] = diagonal;
            i += 2;
            if j + 1 < self.links {
                values[i] = -scale * lambda[j];
                values[i + 1] = -scale * lambda[j];
                i += 2;
            }
        }
        Ok(())
    }
}
