//! The primal-dual Newton system and its solution by the reduced (augmented) system.
//!
//! Unknowns `(dx, ds, dlambda, dz_l, dz_u)`; with `A = [J, -P]` the Jacobian of
//! `c(w) = g(x) - (b or s)` (P picks the inequality rows) and `S_l = diag(w - w_l)`,
//! `S_u = diag(w_u - w)` the slacks to the bounds, the full system is
//!
//! ```text
//! [ W + dw I   A'     -I_l   I_u ] [dw     ]   [r_w ]
//! [ A          -dc I   0      0  ] [dlambda] = [r_c ]
//! [ Z_l I_l'    0     S_l     0  ] [dz_l   ]   [r_zl]
//! [ -Z_u I_u'   0      0     S_u ] [dz_u   ]   [r_zu]
//! ```
//!
//! (W is the Hessian of the Lagrangian in x, zero in s). Eliminating the bound multipliers
//! and then the slack steps leaves the matrix factorised here, of order n + m,
//!
//! ```text
//! K = [ H + Sigma_x + dw I   J'  ]      D_eq   = -dc
//!     [ J                    D   ]      D_ineq = -1/(Sigma_s + dw) - dc
//! ```
//!
//! with `Sigma = S_l^-1 Z_l + S_u^-1 Z_u` (Waechter & Biegler 2006, eq. 13). A problem
//! with more unknowns that reduce onto these diagonals (the restoration phase's slack pairs
//! p, n, and its proximity term) adds them with [`KktSystem::set_extra_diagonal`]: the
//! same pattern, so the same symbolic analysis and the same refinement. Iterative
//! refinement measures the residual of the full system, so the step is accurate for the
//! unreduced equations even when K is badly conditioned.

use super::linear_solver::{Inertia, LinearSolverError, SymmetricLinearSolver, SymmetricPattern};
use super::primal_dual::PrimalDual;

/// Dimensions and sparsity of the Newton system; fixed for a solve.
#[derive(Debug, Clone)]
pub struct KktStructure {
    /// Number of variables x.
    pub n: usize,
    /// Number of constraint rows.
    pub m: usize,
    /// Constraint row of each slack (inequality rows), in slack order.
    pub slack_rows: Vec<usize>,
    /// Indices of w = (x, s) with a finite lower / upper bound.
    pub lower: Vec<usize>,
    pub upper: Vec<usize>,
    /// Lower-triangle Hessian entries (row >= col < n) and Jacobian entries (row < m, col < n).
    pub hessian: Vec<(usize, usize)>,
    pub jacobian: Vec<(usize, usize)>,
}

impl KktStructure {
    pub fn n_slacks(&self) -> usize {
        self.slack_rows.len()
    }

    /// A zero vector shaped like an iterate of this system.
    pub fn zeros(&self) -> PrimalDual {
        PrimalDual::zeros(
            self.n,
            self.n_slacks(),
            self.m,
            self.lower.len(),
            self.upper.len(),
        )
    }
}

/// How a solve of the full system went.
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveReport {
    /// `||r||_inf / (||x||_inf + ||b||_inf)` of the full system after refinement.
    pub residual_ratio: f64,
    /// `||r||_inf / ||b||_inf`: the residual against the right-hand side alone (a
    /// solution that grows with a regularisation does not make it small).
    pub residual_to_rhs: f64,
    /// `||dx||_inf / ||x||_inf` of the last refinement step, or of the Krylov polish's
    /// last step (0 without one): about the refinement's contraction, so the solution's
    /// relative error where it converges, and of order 1 where the factor's shift meets a
    /// null space of the matrix.
    pub last_correction: f64,
    pub refinement_steps: usize,
}

/// The Krylov polish's target: the 2-norm of the residual this far below the
/// right-hand side's.
const KRYLOV_TOL: f64 = 1e-12;

/// [`SolveReport`]'s residual ratio and residual to the right-hand side (each 0 for a
/// zero residual or denominator).
fn residual_measures(residual: &PrimalDual, sol: &PrimalDual, rhs_norm: f64) -> (f64, f64) {
    let residual_norm = residual.norm_inf();
    let denom = sol.norm_inf().min(1e6 * rhs_norm) + rhs_norm;
    let ratio = if denom > 0.0 {
        residual_norm / denom
    } else {
        0.0
    };
    let to_rhs = match residual_norm {
        0.0 => 0.0,
        r => r / rhs_norm,
    };
    (ratio, to_rhs)
}

/// Settings of iterative refinement (Ipopt's defaults).
#[derive(Debug, Clone, Copy)]
pub struct RefinementSettings {
    pub min_steps: usize,
    pub max_steps: usize,
    /// Stop refining below this residual ratio.
    pub target_ratio: f64,
}

impl Default for RefinementSettings {
    fn default() -> Self {
        Self {
            min_steps: 1,
            max_steps: 10,
            target_ratio: 1e-10,
        }
    }
}

/// The Newton system of one iterate: values, factorisation and solves.
pub struct KktSystem<L: SymmetricLinearSolver> {
    pub structure: KktStructure,
    solver: L,
    pattern: SymmetricPattern,
    slot_hessian: Vec<usize>,
    slot_jacobian: Vec<usize>,
    slot_diag: Vec<usize>,
    values: Vec<f64>,
    /// Current point: Hessian and Jacobian values, slacks to bounds, bound multipliers.
    h: Vec<f64>,
    j: Vec<f64>,
    slack_l: Vec<f64>,
    slack_u: Vec<f64>,
    z_l: Vec<f64>,
    z_u: Vec<f64>,
    sigma: Vec<f64>,
    delta_w: f64,
    delta_c: f64,
    /// The factor's pivot shift ([`Self::factor_with_pivot_shift`]): where it is not 0, a
    /// refinement that stalls above its target goes on with the Krylov polish.
    pivot_shift: f64,
    /// Extra diagonals: `extra_x` added to the Hessian block, `extra_c` subtracted from
    /// the constraint block (both part of the refined system); empty when unused.
    extra_x: Vec<f64>,
    extra_c: Vec<f64>,
    pub refinement: RefinementSettings,
    /// A floor on the constraint-block shift of the *factorisation* (added to the
    /// `delta_c` asked for): keeps static-pivoting LDL^T away from zero pivots on rows
    /// whose diagonal would otherwise be zero (quasi-definiteness). It is not part of the
    /// system refined against: refinement removes it, so the step satisfies
    /// `J dx = -c` exactly. Kept in the system it would perturb each row by
    /// `static_delta_c * dlambda`, which on fine grids (violations ~ 1/N per row,
    /// multipliers ~ N) is as large as the violation itself. Refinement removes it at a
    /// rate of about `static_delta_c * ||K^-1||` per step, hence a small value (1e-12:
    /// 1e-8 left the flagship KKT matrices and the 20,000-interval double integrator,
    /// 1e-10 the 50,000-interval one, with residuals refinement could not reduce).
    pub static_delta_c: f64,
    /// Time spent in numeric factorisations and in (refined) solves, and their counts.
    pub factor_time: std::time::Duration,
    pub solve_time: std::time::Duration,
    pub factorizations: usize,
    pub solves: usize,
    /// Iterative-refinement steps over all solves (each one more triangular solve).
    pub refinement_steps: usize,
    // workspaces
    reduced: Vec<f64>,
    residual: PrimalDual,
    correction: PrimalDual,
    product: PrimalDual,
}

impl<L: SymmetricLinearSolver> KktSystem<L> {
    /// Builds the pattern of K and runs the symbolic analysis once.
    pub fn new(structure: KktStructure, mut solver: L) -> Result<Self, LinearSolverError> {
        let (n, m) = (structure.n, structure.m);
        let mut entries =
            Vec::with_capacity(structure.hessian.len() + structure.jacobian.len() + n + m);
        for &(r, c) in &structure.hessian {
            entries.push(if r >= c { (r, c) } else { (c, r) });
        }
        for &(r, c) in &structure.jacobian {
            entries.push((n + r, c));
        }
        for i in 0..n + m {
            entries.push((i, i));
        }
        let (pattern, slots) = SymmetricPattern::from_entries(n + m, &entries);
        let nh = structure.hessian.len();
        let nj = structure.jacobian.len();
        let slot_hessian = slots[..nh].to_vec();
        let slot_jacobian = slots[nh..nh + nj].to_vec();
        let slot_diag = slots[nh + nj..].to_vec();
        solver.analyse(&pattern)?;
        let nw = n + structure.n_slacks();
        let zeros = structure.zeros();
        Ok(Self {
            values: vec![0.0; pattern.nnz()],
            h: vec![0.0; nh],
            j: vec![0.0; nj],
            slack_l: vec![1.0; structure.lower.len()],
            slack_u: vec![1.0; structure.upper.len()],
            z_l: vec![0.0; structure.lower.len()],
            z_u: vec![0.0; structure.upper.len()],
            sigma: vec![0.0; nw],
            delta_w: 0.0,
            delta_c: 0.0,
            pivot_shift: 0.0,
            // reserved: setting them in the iteration does not allocate
            extra_x: Vec::with_capacity(n),
            extra_c: Vec::with_capacity(m),
            refinement: RefinementSettings::default(),
            static_delta_c: 1e-12,
            factor_time: std::time::Duration::ZERO,
            solve_time: std::time::Duration::ZERO,
            factorizations: 0,
            solves: 0,
            refinement_steps: 0,
            reduced: vec![0.0; n + m],
            residual: zeros.clone(),
            correction: zeros.clone(),
            product: zeros,
            structure,
            solver,
            pattern,
            slot_hessian,
            slot_jacobian,
            slot_diag,
        })
    }

    pub fn linear_solver(&self) -> &L {
        &self.solver
    }

    pub fn pattern(&self) -> &SymmetricPattern {
        &self.pattern
    }

    /// Sets the point: Hessian and Jacobian values, slacks to the bounds (`w - w_l` and
    /// `w_u - w`, positive) and the bound multipliers.
    pub fn set_point(
        &mut self,
        h: &[f64],
        j: &[f64],
        slack_l: &[f64],
        slack_u: &[f64],
        z_l: &[f64],
        z_u: &[f64],
    ) {
        self.h.copy_from_slice(h);
        self.j.copy_from_slice(j);
        self.slack_l.copy_from_slice(slack_l);
        self.slack_u.copy_from_slice(slack_u);
        self.z_l.copy_from_slice(z_l);
        self.z_u.copy_from_slice(z_u);
        self.sigma.fill(0.0);
        for (k, &i) in self.structure.lower.iter().enumerate() {
            self.sigma[i] += z_l[k] / slack_l[k];
        }
        for (k, &i) in self.structure.upper.iter().enumerate() {
            self.sigma[i] += z_u[k] / slack_u[k];
        }
    }

    /// Adds `d_x` (length n) to the Hessian block's diagonal and `-d_c` (length m) to the
    /// constraint block's, in the factorisation and in the system refined against, until
    /// [`Self::clear_extra_diagonal`].
    pub fn set_extra_diagonal(&mut self, d_x: &[f64], d_c: &[f64]) {
        self.extra_x.clear();
        self.extra_x.extend_from_slice(d_x);
        self.extra_c.clear();
        self.extra_c.extend_from_slice(d_c);
    }

    pub fn clear_extra_diagonal(&mut self) {
        self.extra_x.clear();
        self.extra_c.clear();
    }

    /// Numeric factorisation of K with shifts `dw` (primal) and `dc` (dual); the factor
    /// also carries `static_delta_c`, which the refined solves then remove.
    pub fn factor(&mut self, delta_w: f64, delta_c: f64) -> Result<Inertia, LinearSolverError> {
        self.factor_with_pivot_shift(delta_w, delta_c, 0.0)
    }

    /// [`Self::factor`] with `pivot_shift` more on the primal diagonal of the factor only:
    /// like `static_delta_c`, the refined solves remove it, so the step solves the system
    /// with shifts `dw` and `dc`. It lets static-pivoting LDL^T through a zero Hessian
    /// diagonal of a regular matrix (a variable that enters only linearly, eliminated
    /// before its constraint rows), which it would otherwise report singular.
    pub fn factor_with_pivot_shift(
        &mut self,
        delta_w: f64,
        delta_c: f64,
        pivot_shift: f64,
    ) -> Result<Inertia, LinearSolverError> {
        let n = self.structure.n;
        self.delta_w = delta_w;
        self.delta_c = delta_c;
        self.pivot_shift = pivot_shift;
        let factor_delta_c = delta_c + self.static_delta_c;
        self.values.fill(0.0);
        for (k, &slot) in self.slot_hessian.iter().enumerate() {
            self.values[slot] += self.h[k];
        }
        for (k, &slot) in self.slot_jacobian.iter().enumerate() {
            self.values[slot] += self.j[k];
        }
        for i in 0..n {
            self.values[self.slot_diag[i]] += self.sigma[i] + delta_w + pivot_shift;
        }
        for r in 0..self.structure.m {
            self.values[self.slot_diag[n + r]] -= factor_delta_c;
        }
        for (i, &d) in self.extra_x.iter().enumerate() {
            self.values[self.slot_diag[i]] += d;
        }
        for (r, &d) in self.extra_c.iter().enumerate() {
            self.values[self.slot_diag[n + r]] -= d;
        }
        for (k, &r) in self.structure.slack_rows.iter().enumerate() {
            self.values[self.slot_diag[n + r]] -= 1.0 / (self.sigma[n + k] + delta_w);
        }
        let start = std::time::Instant::now();
        let result = self.solver.factor(&self.values);
        self.factor_time += start.elapsed();
        self.factorizations += 1;
        result
    }

    /// Solves the full system for `rhs` into `sol`, refining against the full residual.
    pub fn solve(
        &mut self,
        rhs: &PrimalDual,
        sol: &mut PrimalDual,
    ) -> Result<SolveReport, LinearSolverError> {
        let mut residual = std::mem::replace(&mut self.residual, PrimalDual::zeros(0, 0, 0, 0, 0));
        let mut correction =
            std::mem::replace(&mut self.correction, PrimalDual::zeros(0, 0, 0, 0, 0));
        let start = std::time::Instant::now();
        let result = self.solve_refined(rhs, sol, &mut residual, &mut correction);
        self.solve_time += start.elapsed();
        self.solves += 1;
        if let Ok(report) = &result {
            self.refinement_steps += report.refinement_steps;
        }
        self.residual = residual;
        self.correction = correction;
        result
    }

    fn solve_refined(
        &mut self,
        rhs: &PrimalDual,
        sol: &mut PrimalDual,
        residual: &mut PrimalDual,
        correction: &mut PrimalDual,
    ) -> Result<SolveReport, LinearSolverError> {
        let rhs_norm = rhs.norm_inf();
        self.solve_reduced(rhs, sol)?;
        let mut report = SolveReport::default();
        let mut previous = f64::INFINITY;
        loop {
            self.full_residual(rhs, sol, residual);
            let (ratio, to_rhs) = residual_measures(residual, sol, rhs_norm);
            report.residual_ratio = ratio;
            report.residual_to_rhs = to_rhs;
            if !ratio.is_finite() {
                return Err(LinearSolverError::Singular);
            }
            let done = report.refinement_steps >= self.refinement.min_steps
                && (ratio <= self.refinement.target_ratio || ratio > 0.9 * previous);
            if done || report.refinement_steps >= self.refinement.max_steps {
                break;
            }
            previous = ratio;
            self.solve_reduced(residual, correction)?;
            sol.axpy(1.0, correction);
            report.last_correction = correction.norm_inf() / sol.norm_inf();
            report.refinement_steps += 1;
        }
        // Refinement with a pivot-shifted factor that stalled above its target: the
        // Krylov polish (krylov.rs), kept if it lowers the residual.
        if self.pivot_shift > 0.0 && report.residual_ratio > self.refinement.target_ratio {
            correction.copy_from(sol);
            let (steps, last) = super::krylov::polish(self, rhs, sol, KRYLOV_TOL)?;
            report.refinement_steps += steps;
            self.full_residual(rhs, sol, residual);
            let (ratio, to_rhs) = residual_measures(residual, sol, rhs_norm);
            if ratio < report.residual_ratio {
                report.last_correction = last / sol.norm_inf();
                report.residual_ratio = ratio;
                report.residual_to_rhs = to_rhs;
            } else {
                sol.copy_from(correction);
            }
        }
        Ok(report)
    }

    /// `residual = rhs - K_full * sol`.
    fn full_residual(&mut self, rhs: &PrimalDual, sol: &PrimalDual, residual: &mut PrimalDual) {
        let mut product = std::mem::replace(&mut self.product, PrimalDual::zeros(0, 0, 0, 0, 0));
        self.multiply_full(sol, &mut product);
        residual.set_difference(rhs, &product);
        self.product = product;
    }

    /// `out = K_full * v`, the unreduced matrix at the current point and shifts.
    pub fn multiply_full(&self, v: &PrimalDual, out: &mut PrimalDual) {
        let st = &self.structure;
        let n = st.n;
        let (dw, dc) = (self.delta_w, self.delta_c);
        for i in 0..n {
            out.x[i] = dw * v.x[i];
        }
        for (k, &(r, c)) in st.hessian.iter().enumerate() {
            let h = self.h[k];
            out.x[r] += h * v.x[c];
            if r != c {
                out.x[c] += h * v.x[r];
            }
        }
        for r in 0..st.m {
            out.lambda[r] = -dc * v.lambda[r];
        }
        for (i, &d) in self.extra_x.iter().enumerate() {
            out.x[i] += d * v.x[i];
        }
        for (r, &d) in self.extra_c.iter().enumerate() {
            out.lambda[r] -= d * v.lambda[r];
        }
        for (k, &(r, c)) in st.jacobian.iter().enumerate() {
            out.x[c] += self.j[k] * v.lambda[r];
            out.lambda[r] += self.j[k] * v.x[c];
        }
        for (k, &r) in st.slack_rows.iter().enumerate() {
            out.s[k] = dw * v.s[k] - v.lambda[r];
            out.lambda[r] -= v.s[k];
        }
        for (k, &i) in st.lower.iter().enumerate() {
            *out.w_mut(i) -= v.z_l[k];
            out.z_l[k] = self.z_l[k] * v.w(i) + self.slack_l[k] * v.z_l[k];
        }
        for (k, &i) in st.upper.iter().enumerate() {
            *out.w_mut(i) += v.z_u[k];
            out.z_u[k] = -self.z_u[k] * v.w(i) + self.slack_u[k] * v.z_u[k];
        }
    }

    /// One solve through the reduced system (no refinement).
    pub(super) fn solve_reduced(
        &mut self,
        r: &PrimalDual,
        d: &mut PrimalDual,
    ) -> Result<(), LinearSolverError> {
        let st = &self.structure;
        let n = st.n;
        let dw = self.delta_w;
        // r_hat_w = r_w + S_l^-1 r_zl - S_u^-1 r_zu, kept in d.x / d.s for now.
        d.x.copy_from_slice(&r.x);
        d.s.copy_from_slice(&r.s);
        for (k, &i) in st.lower.iter().enumerate() {
            *d.w_mut(i) += r.z_l[k] / self.slack_l[k];
        }
        for (k, &i) in st.upper.iter().enumerate() {
            *d.w_mut(i) -= r.z_u[k] / self.slack_u[k];
        }
        self.reduced[..n].copy_from_slice(&d.x);
        self.reduced[n..].copy_from_slice(&r.lambda);
        for (k, &row) in st.slack_rows.iter().enumerate() {
            self.reduced[n + row] += d.s[k] / (self.sigma[n + k] + dw);
        }
        self.solver.solve(&mut self.reduced)?;
        d.x.copy_from_slice(&self.reduced[..n]);
        d.lambda.copy_from_slice(&self.reduced[n..]);
        for (k, &row) in st.slack_rows.iter().enumerate() {
            d.s[k] = (d.s[k] + d.lambda[row]) / (self.sigma[n + k] + dw);
        }
        for (k, &i) in st.lower.iter().enumerate() {
            d.z_l[k] = (r.z_l[k] - self.z_l[k] * d.w(i)) / self.slack_l[k];
        }
        for (k, &i) in st.upper.iter().enumerate() {
            d.z_u[k] = (r.z_u[k] + self.z_u[k] * d.w(i)) / self.slack_u[k];
        }
        Ok(())
    }
}

/// Two variables with diagonal Hessian entries and one equality row with entries in
/// `columns`, no bounds: the small systems of the unit tests.
#[cfg(test)]
pub(super) fn two_variable_system(columns: &[usize]) -> KktSystem<super::faer_ldl::FaerLdl> {
    let structure = KktStructure {
        n: 2,
        m: 1,
        slack_rows: vec![],
        lower: vec![],
        upper: vec![],
        hessian: vec![(0, 0), (1, 1)],
        jacobian: columns.iter().map(|&c| (0, c)).collect(),
    };
    KktSystem::new(structure, super::faer_ldl::FaerLdl::default()).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The extra diagonals are part of the factorised and of the refined system: with
    /// `n = 2`, `m = 1` (one equality row, no bounds) the solve matches the 3 x 3 system
    /// `[[h0 + e0, 0, j0], [0, h1 + e1, j1], [j0, j1, -c]]` solved by hand (Cramer).
    #[test]
    fn extra_diagonals_enter_the_solved_system() {
        let mut kkt = two_variable_system(&[0, 1]);
        let (h, j) = ([2.0, 0.5], [1.0, -3.0]);
        let (e, c) = ([0.25, 4.0], 0.7);
        kkt.set_point(&h, &j, &[], &[], &[], &[]);
        kkt.set_extra_diagonal(&e, &[c]);
        kkt.factor(0.0, 0.0).unwrap();
        let mut rhs = PrimalDual::zeros(2, 0, 1, 0, 0);
        rhs.x.copy_from_slice(&[1.0, -2.0]);
        rhs.lambda[0] = 0.5;
        let mut sol = rhs.clone();
        kkt.solve(&rhs, &mut sol).unwrap();
        let a = [
            [h[0] + e[0], 0.0, j[0]],
            [0.0, h[1] + e[1], j[1]],
            [j[0], j[1], -c],
        ];
        let b = [1.0, -2.0, 0.5];
        let det = |m: [[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d = det(a);
        let got = [sol.x[0], sol.x[1], sol.lambda[0]];
        for (k, g) in got.iter().enumerate() {
            let mut ak = a;
            for (row, bi) in ak.iter_mut().zip(b) {
                row[k] = bi;
            }
            let want = det(ak) / d;
            assert!(
                (g - want).abs() < 1e-12 * want.abs().max(1.0),
                "{k}: {g} vs {want}"
            );
        }
        // cleared, the system is the plain one again
        kkt.clear_extra_diagonal();
        kkt.factor(0.0, 0.0).unwrap();
        kkt.solve(&rhs, &mut sol).unwrap();
        assert!((sol.x[0] - got[0]).abs() > 1e-3);
    }
}
