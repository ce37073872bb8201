//! Where each decision lives in the NLP vector: mesh point by mesh point, so the KKT
//! matrix is banded, with the problem's vars once at the end.
//!
//! `z = [p_0, u_0, w_0, p_1, u_1, w_1, ..., p_{N-1}, u_{N-1}, w_{N-1}, p_N, vars]` where
//! the point block `p_k = [x_k, c_k]` holds the states and the node controls at mesh point
//! k, `u_k` the piecewise-constant controls on interval k (the paper's eq. 5: none at the
//! last point) and `w_k` the interval's extra unknowns (slopes of implicit dynamics, the
//! Hermite-Simpson midpoint state and node controls, robust auxiliaries).

/// Sizes and offsets of the decision vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// N, the number of intervals.
    pub intervals: usize,
    /// State entries per mesh point.
    pub nx: usize,
    /// Node-control entries per mesh point (they follow the states).
    pub nc: usize,
    pub nu: usize,
    /// Extra unknowns per interval.
    pub nw: usize,
    pub nv: usize,
}

impl Layout {
    fn stride(&self) -> usize {
        self.point() + self.nu + self.nw
    }

    /// Length of a point block: the states and node controls at one mesh point.
    pub fn point(&self) -> usize {
        self.nx + self.nc
    }

    /// Offset of the point block (states, then node controls) at mesh point `k` (0..=N).
    pub fn x(&self, k: usize) -> usize {
        k * self.stride()
    }

    /// Offset of the node controls at mesh point `k` (0..=N).
    pub fn c(&self, k: usize) -> usize {
        self.x(k) + self.nx
    }

    /// Offset of the controls on interval `k` (0..N).
    pub fn u(&self, k: usize) -> usize {
        k * self.stride() + self.point()
    }

    /// Offset of the extra unknowns of interval `k` (0..N).
    pub fn w(&self, k: usize) -> usize {
        self.u(k) + self.nu
    }

    /// Offset of the vars.
    pub fn vars(&self) -> usize {
        self.intervals * self.stride() + self.point()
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
            nc: 3,
            nu: 1,
            nw: 4,
            nv: 1,
        };
        let mut owner = vec![0u8; l.len()];
        for k in 0..=3 {
            for i in 0..2 {
                owner[l.x(k) + i] += 1;
            }
            for i in 0..3 {
                owner[l.c(k) + i] += 1;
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
        assert_eq!(l.len(), 3 * 10 + 5 + 1);
    }
}
