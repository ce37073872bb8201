//! Directions in the unit set's parameter φ at which the LP bound is evaluated.
//!
//! - cube (box): its 2^nφ vertices, exact (the set of disturbances a fully adaptive
//!   recourse can reject is convex, so it contains the cube iff it contains its vertices);
//! - interval (segment): its one end point φ = 1, exact;
//! - ball (ball, ellipsoid): a deterministic spread over the unit sphere (equally spaced
//!   angles for nφ = 2, a Fibonacci sphere for nφ = 3, normalised Gaussian-like points
//!   from a Halton sequence otherwise) plus the ± axes; callers add the worst cases of
//!   the SOCP's active rows and refine the best directions locally ([`tangents`]).

/// The largest nφ whose cube vertices are enumerated.
pub const MAX_VERTEX_DIMENSION: usize = 16;

/// The 2^n vertices of the cube `[-1, 1]^n`, or `None` above [`MAX_VERTEX_DIMENSION`].
pub fn vertices(n: usize) -> Option<Vec<Vec<f64>>> {
    if n > MAX_VERTEX_DIMENSION {
        return None;
    }
    Some(
        (0..1usize << n)
            .map(|bits| {
                (0..n)
                    .map(|i| if bits >> i & 1 == 1 { 1.0 } else { -1.0 })
                    .collect()
            })
            .collect(),
    )
}

fn normalised(mut v: Vec<f64>) -> Option<Vec<f64>> {
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(norm > 0.0 && norm.is_finite()) {
        return None;
    }
    for x in &mut v {
        *x /= norm;
    }
    Some(v)
}

/// The radical inverse of `i` in base `b` (the Halton sequence's coordinate).
fn radical_inverse(mut i: usize, b: usize) -> f64 {
    let (mut inv, mut f) = (0.0, 1.0 / b as f64);
    while i > 0 {
        inv += (i % b) as f64 * f;
        i /= b;
        f /= b as f64;
    }
    inv
}

fn primes(count: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(count);
    let mut c = 2;
    while out.len() < count {
        if out.iter().all(|p| c % p != 0) {
            out.push(c);
        }
        c += 1;
    }
    out
}

/// About `count` unit vectors spread over the sphere in R^n (n >= 1), then the ± axes.
pub fn sphere(n: usize, count: usize) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::new();
    match n {
        0 => return out,
        1 => {}
        2 => {
            for i in 0..count {
                let a = std::f64::consts::TAU * (i as f64 + 0.5) / count as f64;
                out.push(vec![a.cos(), a.sin()]);
            }
        }
        3 => {
            let golden_angle = std::f64::consts::PI * (3.0 - 5f64.sqrt());
            for i in 0..count {
                let z = 1.0 - (2.0 * i as f64 + 1.0) / count as f64;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let a = golden_angle * i as f64;
                out.push(vec![r * a.cos(), r * a.sin(), z]);
            }
        }
        _ => {
            // Box-Muller on Halton points: Gaussian-like, so normalised they spread evenly.
            let pairs = n.div_ceil(2);
            let bases = primes(2 * pairs);
            for i in 1..=count {
                let mut v = Vec::with_capacity(2 * pairs);
                for p in 0..pairs {
                    let u1 = radical_inverse(i, bases[2 * p]).max(1e-300);
                    let u2 = radical_inverse(i, bases[2 * p + 1]);
                    let rho = (-2.0 * u1.ln()).sqrt();
                    let a = std::f64::consts::TAU * u2;
                    v.push(rho * a.cos());
                    v.push(rho * a.sin());
                }
                v.truncate(n);
                out.extend(normalised(v));
            }
        }
    }
    for i in 0..n {
        for s in [1.0, -1.0] {
            let mut e = vec![0.0; n];
            e[i] = s;
            out.push(e);
        }
    }
    out
}

/// An orthonormal basis of the tangent space of the sphere at the unit vector `d`.
pub fn tangents(d: &[f64]) -> Vec<Vec<f64>> {
    let n = d.len();
    let mut basis: Vec<Vec<f64>> = vec![d.to_vec()];
    for i in 0..n {
        let mut e = vec![0.0; n];
        e[i] = 1.0;
        for b in &basis {
            let dot: f64 = e.iter().zip(b).map(|(x, y)| x * y).sum();
            for (x, y) in e.iter_mut().zip(b) {
                *x -= dot * y;
            }
        }
        if e.iter().map(|x| x * x).sum::<f64>() > 1e-12
            && let Some(e) = normalised(e)
        {
            basis.push(e);
        }
        if basis.len() == n {
            break;
        }
    }
    basis.remove(0);
    basis
}

/// `d + step * t`, back on the sphere.
pub fn moved(d: &[f64], t: &[f64], step: f64) -> Option<Vec<f64>> {
    normalised(d.iter().zip(t).map(|(x, y)| x + step * y).collect())
}

/// The typical angle between neighbours of [`sphere`]`(n, count)`.
pub fn spacing(n: usize, count: usize) -> f64 {
    if n <= 1 {
        return 0.0;
    }
    let c = count.max(2) as f64;
    (4.0 / c.powf(1.0 / (n as f64 - 1.0))).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertices_are_the_sign_patterns() {
        let v = vertices(3).unwrap();
        assert_eq!(v.len(), 8);
        let mut sorted = v.clone();
        sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        sorted.dedup();
        assert_eq!(sorted.len(), 8);
        assert!(v.iter().flatten().all(|x| x.abs() == 1.0));
        assert!(vertices(17).is_none());
    }

    #[test]
    fn sphere_points_are_unit_and_cover_every_orthant() {
        for n in 1..=6 {
            let pts = sphere(n, 1000);
            assert!(pts.len() >= 2 * n);
            for p in &pts {
                let norm: f64 = p.iter().map(|x| x * x).sum::<f64>().sqrt();
                assert!((norm - 1.0).abs() < 1e-12);
            }
            // Every direction has a sample within a modest angle.
            for probe in [vec![1.0; n], (0..n).map(|i| i as f64 - 1.3).collect()] {
                let probe = normalised(probe).unwrap();
                let best = pts
                    .iter()
                    .map(|p| p.iter().zip(&probe).map(|(a, b)| a * b).sum::<f64>())
                    .fold(f64::MIN, f64::max);
                assert!(best > 0.8, "n = {n}: {best}");
            }
        }
    }

    #[test]
    fn tangents_are_orthonormal_and_orthogonal_to_the_point() {
        let d = normalised(vec![0.3, -0.4, 0.5, 0.1]).unwrap();
        let t = tangents(&d);
        assert_eq!(t.len(), 3);
        for (i, a) in t.iter().enumerate() {
            let dot: f64 = a.iter().zip(&d).map(|(x, y)| x * y).sum();
            assert!(dot.abs() < 1e-12);
            for b in &t[i + 1..] {
                let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
                assert!(dot.abs() < 1e-12);
            }
        }
    }
}
