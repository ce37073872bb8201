//! Where each decision lives in the NLP vector: mesh point by mesh point, so the KKT
//! matrix is banded, with the problem's vars once at the end.
//!
//! `z = [x_0, u_0, w_0, x_1, u_1, w_1, ..., x_{N-1}, u_{N-1}, w_{N-1}, x_N, vars]` where
//! `x_k` are the states at mesh point k, `u_k` the controls on interval k (the paper's
//! eq. 5: none at the last point) and `w_k` the interval's extra unknowns of implicit
//! dynamics (state slopes, the Hermite-Simpson midpoint state).

/// Sizes and offsets of the decision vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// N, the number of intervals.
    pub intervals: usize,
    pub nx: usize,
    pub nu: usize,
    /// Extra unknowns per interval.
    pub nw: usize,
    pub nv: usize,
}

impl Layout {
    fn stride(&self) -> usize {
        self.nx + self.nu + self.nw
    }

    /// Offset of the states at mesh point `k` (0..=N).
    pub fn x(&self, k: usize) -> usize {
        k * self.stride()
    }

    /// Offset of the controls on interval `k` (0..N).
    pub fn u(&self, k: usize) -> usize {
        k * self.stride() + self.nx
    }

    /// Offset of the extra unknowns of interval `k` (0..N).
    pub fn w(&self, k: usize) -> usize {
        k * self.stride() + self.nx + self.nu
    }

    /// Offset of the vars.
    pub fn vars(&self) -> usize {
        self.intervals * self.stride() + self.nx
    }

    /// Length of the decision vector.
    pub fn len(&self) -> usize {
        self.vars() + self.nv
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_tile_the_vector_without_gaps() {
        let l = Layout {
            intervals: 3,
            nx: 2,
            nu: 1,
            nw: 4,
            nv: 1,
        };
        let mut owner = vec![0u8; l.len()];
        for k in 0..=3 {
            for i in 0..2 {
                owner[l.x(k) + i] += 1;
            }
            if k < 3 {
                owner[l.u(k)] += 1;
                for i in 0..4 {
                    owner[l.w(k) + i] += 1;
                }
            }
        }
        owner[l.vars()] += 1;
        assert!(owner.iter().all(|&c| c == 1), "{owner:?}");
        assert_eq!(l.len(), 3 * 7 + 2 + 1);
    }
}
