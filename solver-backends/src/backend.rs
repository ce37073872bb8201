//! What the backends share: reading and validating an [`Nlp`]'s structure once (every
//! backend, ipm included, by [`ProblemShape::read`]), measuring constraint violation, and loading a system library at run
//! time with a message that names the Debian package to install.

use crate::nlp::Nlp;
use crate::solution::SolveError;

/// Dimensions, bounds, sparsity and starting point of a problem, read once and checked.
pub struct ProblemShape {
    pub n: usize,
    pub m: usize,
    pub x_l: Vec<f64>,
    pub x_u: Vec<f64>,
    pub g_l: Vec<f64>,
    pub g_u: Vec<f64>,
    pub x0: Vec<f64>,
    pub jac_structure: Vec<(usize, usize)>,
    pub hess_structure: Vec<(usize, usize)>,
}

impl ProblemShape {
    /// Reads `nlp`'s structure; inconsistent bounds, indices out of range, an upper-triangle
    /// Hessian entry or a non-finite starting point are [`SolveError::InvalidProblem`].
    pub fn read(nlp: &dyn Nlp) -> Result<Self, SolveError> {
        let (n, m) = (nlp.num_variables(), nlp.num_constraints());
        let invalid = |msg: String| Err(SolveError::InvalidProblem(msg));
        if n == 0 {
            return invalid("the problem has no variables".into());
        }
        let (mut x_l, mut x_u) = (vec![0.0; n], vec![0.0; n]);
        nlp.variable_bounds(&mut x_l, &mut x_u);
        let (mut g_l, mut g_u) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraint_bounds(&mut g_l, &mut g_u);
        let mut x0 = vec![0.0; n];
        nlp.initial_point(&mut x0);
        for j in 0..n {
            if x_l[j].is_nan() || x_u[j].is_nan() || x_l[j] > x_u[j] {
                return invalid(format!(
                    "bounds of {} are inconsistent: [{}, {}]",
                    nlp.variable_name(j),
                    x_l[j],
                    x_u[j]
                ));
            }
            if !x0[j].is_finite() {
                return invalid(format!(
                    "initial value of {} is {}",
                    nlp.variable_name(j),
                    x0[j]
                ));
            }
        }
        for i in 0..m {
            if g_l[i].is_nan() || g_u[i].is_nan() || g_l[i] > g_u[i] {
                return invalid(format!(
                    "bounds of {} are inconsistent: [{}, {}]",
                    nlp.constraint_name(i),
                    g_l[i],
                    g_u[i]
                ));
            }
        }
        let jac_structure = nlp.jacobian_structure();
        if let Some(&(r, c)) = jac_structure.iter().find(|&&(r, c)| r >= m || c >= n) {
            return invalid(format!("Jacobian entry ({r}, {c}) outside {m} x {n}"));
        }
        let hess_structure = nlp.hessian_structure();
        if let Some(&(r, c)) = hess_structure.iter().find(|&&(r, c)| r >= n || c > r) {
            return invalid(format!(
                "Hessian entry ({r}, {c}) not in the lower triangle of {n} x {n}"
            ));
        }
        Ok(Self {
            n,
            m,
            x_l,
            x_u,
            g_l,
            g_u,
            x0,
            jac_structure,
            hess_structure,
        })
    }

    /// Max-norm violation of the constraint rows (values `g`) and of the bounds at `x`.
    pub fn violation(&self, x: &[f64], g: &[f64]) -> f64 {
        let bound = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
        let rows = (0..self.m).map(|i| bound(g[i], self.g_l[i], self.g_u[i]));
        let vars = (0..self.n).map(|j| bound(x[j], self.x_l[j], self.x_u[j]));
        rows.chain(vars).fold(0.0, f64::max)
    }
}

/// Opens the first library of `names` that loads (after `env_override`, a path, if set).
/// The error names the Debian package, so a user without it knows what to install.
pub fn open_library(
    what: &str,
    env_override: &str,
    names: &[&str],
    debian_package: &str,
) -> Result<libloading::Library, SolveError> {
    let mut tried = Vec::new();
    let mut candidates: Vec<String> = Vec::new();
    if let Ok(path) = std::env::var(env_override) {
        candidates.push(path);
    }
    candidates.extend(names.iter().map(|s| s.to_string()));
    for name in &candidates {
        // SAFETY: loading runs the library's initialisers; these are the system's own
        // Ipopt/NLopt builds, whose initialisers have no preconditions.
        match unsafe { libloading::Library::new(name) } {
            Ok(lib) => return Ok(lib),
            Err(e) => tried.push(format!("{name} ({e})")),
        }
    }
    Err(SolveError::Unavailable(format!(
        "{what} is not installed: could not load {}. Install the Debian package \
         `{debian_package}` (apt-get install {debian_package}) or set {env_override} to the \
         library's path.",
        tried.join(", ")
    )))
}

/// `f64::INFINITY` becomes `big` (and -inf `-big`) for C libraries with a finite infinity.
pub fn finite_infinity(v: f64, big: f64) -> f64 {
    v.clamp(-big, big)
}

/// Least-squares Lagrange multipliers at `x` for a solver that returns none (NLopt):
/// the `lambda`, `z_l`, `z_u` minimising `|grad f + J' lambda - z_l + z_u|` over the rows and
/// bounds active within `tol` (the others are zero). Signs are not enforced, so a wrong
/// sign shows a point that is not a KKT point. Dense normal equations: small problems only.
pub fn least_squares_multipliers(
    shape: &ProblemShape,
    x: &[f64],
    g: &[f64],
    grad: &[f64],
    jac_values: &[f64],
    tol: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (n, m) = (shape.n, shape.m);
    let near = |v: f64, b: f64| b.is_finite() && (v - b).abs() <= tol * (1.0 + b.abs());
    // Columns of A: active constraint gradients, then +-unit vectors of active bounds.
    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut owners: Vec<(char, usize)> = Vec::new();
    let mut rows_dense = vec![vec![0.0; n]; m];
    for (&(i, j), v) in shape.jac_structure.iter().zip(jac_values) {
        rows_dense[i][j] += v;
    }
    for i in 0..m {
        if near(g[i], shape.g_l[i]) || near(g[i], shape.g_u[i]) {
            columns.push(rows_dense[i].clone());
            owners.push(('g', i));
        }
    }
    for j in 0..n {
        for (kind, bound, sign) in [('l', shape.x_l[j], -1.0), ('u', shape.x_u[j], 1.0)] {
            if near(x[j], bound) {
                let mut e = vec![0.0; n];
                e[j] = sign;
                columns.push(e);
                owners.push((kind, j));
            }
        }
    }
    let k = columns.len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
    // (A'A + eps I) mu = -A' grad, by Cholesky; eps keeps dependent columns solvable.
    let mut normal = vec![0.0; k * k];
    let mut rhs: Vec<f64> = columns.iter().map(|c| -dot(c, grad)).collect();
    for a in 0..k {
        for b in 0..=a {
            normal[a * k + b] = dot(&columns[a], &columns[b]);
        }
        normal[a * k + a] += 1e-12 * (1.0 + normal[a * k + a]);
    }
    for a in 0..k {
        for b in 0..a {
            normal[a * k + a] -= normal[a * k + b] * normal[a * k + b];
        }
        let pivot = normal[a * k + a].max(1e-300).sqrt();
        normal[a * k + a] = pivot;
        for r in a + 1..k {
            let mut v = normal[r * k + a];
            for b in 0..a {
                v -= normal[r * k + b] * normal[a * k + b];
            }
            normal[r * k + a] = v / pivot;
        }
    }
    for a in 0..k {
        rhs[a] =
            (rhs[a] - (0..a).map(|b| normal[a * k + b] * rhs[b]).sum::<f64>()) / normal[a * k + a];
    }
    for a in (0..k).rev() {
        rhs[a] = (rhs[a] - (a + 1..k).map(|b| normal[b * k + a] * rhs[b]).sum::<f64>())
            / normal[a * k + a];
    }
    let (mut lambda, mut z_l, mut z_u) = (vec![0.0; m], vec![0.0; n], vec![0.0; n]);
    for (&(kind, idx), mu) in owners.iter().zip(&rhs) {
        match kind {
            'g' => lambda[idx] = *mu,
            'l' => z_l[idx] = *mu,
            _ => z_u[idx] = *mu,
        }
    }
    (lambda, z_l, z_u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_library_names_the_package_to_install() {
        let err = open_library(
            "Thing",
            "BRACE_TEST_UNSET_VAR",
            &["libno_such_lib_xyz.so"],
            "thing-dev",
        )
        .unwrap_err();
        let SolveError::Unavailable(message) = err else {
            panic!("{err:?}")
        };
        assert!(message.contains("apt-get install thing-dev"), "{message}");
        assert!(message.contains("libno_such_lib_xyz.so"), "{message}");
    }
}
