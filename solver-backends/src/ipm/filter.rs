//! The filter of Waechter & Biegler (2006), section 2.3: pairs (theta, phi) of constraint
//! violation and barrier objective that trial points must not be dominated by.

/// Filter entries are stored with their margins already applied:
/// `((1 - gamma_theta) theta, phi - gamma_phi theta)`.
#[derive(Debug, Clone)]
pub struct Filter {
    entries: Vec<(f64, f64)>,
    theta_max: f64,
}

impl Filter {
    pub fn new(capacity: usize) -> Self {
        Self {
            entries: Vec::with_capacity(capacity),
            theta_max: f64::INFINITY,
        }
    }

    /// Empties the filter, keeping the upper limit `theta <= theta_max` (eq. 21).
    pub fn reset(&mut self, theta_max: f64) {
        self.entries.clear();
        self.theta_max = theta_max;
    }

    /// A trial point is acceptable if it is below theta_max and not dominated by an entry.
    pub fn accepts(&self, theta: f64, phi: f64) -> bool {
        theta < self.theta_max && self.entries.iter().all(|&(t, p)| theta < t || phi < p)
    }

    /// Adds the (margined) pair and drops entries it dominates.
    pub fn add(&mut self, theta: f64, phi: f64, gamma_theta: f64, gamma_phi: f64) {
        let t = (1.0 - gamma_theta) * theta;
        let p = phi - gamma_phi * theta;
        self.entries.retain(|&(et, ep)| !(et >= t && ep >= p));
        if self.entries.len() == self.entries.capacity() {
            // Keep the allocation fixed: drop the entry with the largest theta.
            if let Some(i) = self
                .entries
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.0.total_cmp(&b.1.0))
                .map(|(i, _)| i)
            {
                self.entries.swap_remove(i);
            }
        }
        self.entries.push((t, p));
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dominated_points_are_rejected() {
        let mut f = Filter::new(8);
        f.reset(10.0);
        assert!(f.accepts(1.0, 1.0));
        assert!(!f.accepts(11.0, -100.0));
        f.add(1.0, 1.0, 1e-5, 1e-8);
        assert!(!f.accepts(1.0, 1.0));
        assert!(f.accepts(0.5, 2.0));
        assert!(f.accepts(2.0, 0.5));
        assert!(!f.accepts(2.0, 2.0));
        f.add(0.5, 0.5, 1e-5, 1e-8);
        assert_eq!(f.len(), 1, "the new entry dominates the old one");
    }
}
