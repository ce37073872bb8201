//! A small front end to clarabel: rows `A x + s = b` grouped by cone, one solve.
//!
//! Rows are added with their cone: `equal` (s = 0, i.e. `A x = b`), `at_most`
//! (s >= 0, i.e. `A x <= b`) and `second_order` (`b - A x` in the second-order cone
//! `{(t, v) : t >= norm(v)}`). The objective is `min q'x` (no quadratic term).

use std::panic::{AssertUnwindSafe, catch_unwind};

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// One row of `A`: (column, value) pairs (repeated columns add up), and `b`.
pub type Row = (Vec<(usize, f64)>, f64);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cone {
    Zero,
    Nonnegative,
    SecondOrder(usize),
}

/// A conic program under construction.
pub struct Conic {
    n: usize,
    q: Vec<f64>,
    rows: Vec<Row>,
    cones: Vec<Cone>,
}

/// How a solve ended.
#[derive(Debug, Clone)]
pub enum Outcome {
    /// Optimal `x` and the cone duals `z` (one per row, in the order rows were added);
    /// `reduced` when clarabel reached only its reduced accuracy.
    Solved {
        x: Vec<f64>,
        z: Vec<f64>,
        reduced: bool,
    },
    /// The objective is unbounded below (a certificate of dual infeasibility).
    Unbounded,
    /// No point satisfies the rows.
    Infeasible,
}

impl Conic {
    pub fn new(n: usize, q: Vec<f64>) -> Conic {
        debug_assert_eq!(q.len(), n);
        Conic {
            n,
            q,
            rows: Vec::new(),
            cones: Vec::new(),
        }
    }

    /// Number of rows so far (the index the next row gets in the duals).
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    fn push(&mut self, cone: Cone, rows: impl IntoIterator<Item = Row>) {
        for r in rows {
            self.rows.push(r);
            if !matches!(cone, Cone::SecondOrder(_)) {
                self.cones.push(cone);
            }
        }
        if let Cone::SecondOrder(d) = cone {
            self.cones.push(Cone::SecondOrder(d));
        }
    }

    /// `A x = b`, row by row.
    pub fn equal(&mut self, rows: impl IntoIterator<Item = Row>) {
        self.push(Cone::Zero, rows);
    }

    /// `A x <= b`, row by row.
    pub fn at_most(&mut self, rows: impl IntoIterator<Item = Row>) {
        self.push(Cone::Nonnegative, rows);
    }

    /// `b - A x` in the second-order cone: the first row is the bound `t`, the others
    /// the vector whose norm it bounds.
    pub fn second_order(&mut self, rows: Vec<Row>) {
        let d = rows.len();
        self.push(Cone::SecondOrder(d), rows);
    }

    /// Solves with clarabel (quiet, tight tolerances). An error is a solver failure
    /// (iteration limit, numerical trouble, or a panic inside clarabel).
    pub fn solve(&self) -> Result<Outcome, String> {
        let m = self.rows.len();
        let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::with_capacity(m);
        for (i, (entries, bi)) in self.rows.iter().enumerate() {
            for &(j, v) in entries {
                if v != 0.0 {
                    ii.push(i);
                    jj.push(j);
                    vv.push(v);
                }
            }
            b.push(*bi);
        }
        // Consecutive rows of one linear cone go into one cone of their count.
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        let mut i = 0;
        let mut ci = 0;
        while ci < self.cones.len() {
            match self.cones[ci] {
                Cone::SecondOrder(d) => {
                    cones.push(SupportedConeT::SecondOrderConeT(d));
                    i += d;
                    ci += 1;
                }
                linear => {
                    let mut count = 0;
                    while ci < self.cones.len() && self.cones[ci] == linear {
                        count += 1;
                        ci += 1;
                    }
                    cones.push(match linear {
                        Cone::Zero => SupportedConeT::ZeroConeT(count),
                        _ => SupportedConeT::NonnegativeConeT(count),
                    });
                    i += count;
                }
            }
        }
        debug_assert_eq!(i, m);
        // clarabel sometimes stalls at its reduced accuracy on these programs (many
        // equations, a large optimal face); a larger static regularisation of the KKT
        // system (which iterative refinement corrects) usually gets it to full accuracy.
        let a = CscMatrix::new_from_triplets(m, self.n, ii, jj, vv);
        let mut fallback = None;
        let mut failure = None;
        for regularisation in [1e-8, 1e-7, 1e-6] {
            match self.solve_once(&a, &b, &cones, regularisation) {
                Ok(Outcome::Solved {
                    reduced: true,
                    x,
                    z,
                }) => {
                    fallback.get_or_insert(Outcome::Solved {
                        x,
                        z,
                        reduced: true,
                    });
                }
                Ok(outcome) => return Ok(outcome),
                Err(e) => failure = Some(e),
            }
        }
        match (fallback, failure) {
            (Some(outcome), _) => Ok(outcome),
            (None, Some(e)) => Err(e),
            (None, None) => Err("clarabel gave no result".into()),
        }
    }

    fn solve_once(
        &self,
        a: &CscMatrix<f64>,
        b: &[f64],
        cones: &[SupportedConeT<f64>],
        regularisation: f64,
    ) -> Result<Outcome, String> {
        let n = self.n;
        let run = || {
            let p = CscMatrix::<f64>::zeros((n, n));
            let settings = DefaultSettings::<f64> {
                verbose: false,
                max_iter: 400,
                tol_gap_abs: 1e-10,
                tol_gap_rel: 1e-10,
                tol_feas: 1e-10,
                tol_infeas_abs: 1e-10,
                tol_infeas_rel: 1e-10,
                static_regularization_constant: regularisation,
                ..DefaultSettings::default()
            };
            let mut solver = DefaultSolver::new(&p, &self.q, a, b, cones, settings)
                .map_err(|e| format!("clarabel refused the problem: {e}"))?;
            solver.solve();
            let s = &solver.solution;
            Ok(match s.status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => Outcome::Solved {
                    x: s.x.clone(),
                    z: s.z.clone(),
                    reduced: s.status == SolverStatus::AlmostSolved,
                },
                SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                    Outcome::Unbounded
                }
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    Outcome::Infeasible
                }
                other => return Err(format!("clarabel stopped: {other:?}")),
            })
        };
        match catch_unwind(AssertUnwindSafe(run)) {
            Ok(result) => result,
            Err(_) => Err("clarabel panicked".into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_order_cone_program_and_its_duals() {
        // max r s.t. norm([r, r]) <= 2  ->  r = sqrt(2), and d r / d 2 = 1 / sqrt(2).
        let mut c = Conic::new(1, vec![-1.0]);
        c.second_order(vec![
            (vec![], 2.0),
            (vec![(0, -1.0)], 0.0),
            (vec![(0, -1.0)], 0.0),
        ]);
        let Outcome::Solved { x, z, .. } = c.solve().unwrap() else {
            panic!("not solved")
        };
        assert!((x[0] - 2f64.sqrt()).abs() < 1e-8, "{x:?}");
        assert!((z[0] - 0.5f64.sqrt()).abs() < 1e-6, "{z:?}");
    }

    #[test]
    fn unbounded_and_infeasible_programs_are_told_apart() {
        let mut c = Conic::new(1, vec![-1.0]);
        c.at_most([(vec![(0, -1.0)], 0.0)]);
        assert!(matches!(c.solve().unwrap(), Outcome::Unbounded));
        let mut c = Conic::new(1, vec![1.0]);
        c.at_most([(vec![(0, 1.0)], -1.0), (vec![(0, -1.0)], -1.0)]);
        assert!(matches!(c.solve().unwrap(), Outcome::Infeasible));
        let mut c = Conic::new(2, vec![1.0, 1.0]);
        c.equal([(vec![(0, 1.0), (1, 1.0)], 3.0)]);
        c.at_most([(vec![(0, -1.0)], 0.0), (vec![(1, -1.0)], -1.0)]);
        let Outcome::Solved { x, .. } = c.solve().unwrap() else {
            panic!()
        };
        assert!(
            (x[0] + x[1] - 3.0).abs() < 1e-8 && x[1] >= 1.0 - 1e-8,
            "{x:?}"
        );
    }
}
