//! Sparsity patterns: shared, immutable structure apart from values.

/// The positions of the structurally non-zero entries of an `nrows x ncols` matrix,
/// sorted by row, then column (triplet order; values arrays follow the same order).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SparsityPattern {
    nrows: usize,
    ncols: usize,
    rows: Vec<u32>,
    cols: Vec<u32>,
}

impl SparsityPattern {
    /// A pattern from entries in any order; duplicates are merged.
    pub fn from_entries(nrows: usize, ncols: usize, mut entries: Vec<(u32, u32)>) -> Self {
        entries.sort_unstable();
        entries.dedup();
        assert!(
            entries
                .iter()
                .all(|&(r, c)| (r as usize) < nrows && (c as usize) < ncols),
            "sparsity entry out of range"
        );
        let (rows, cols) = entries.into_iter().unzip();
        SparsityPattern {
            nrows,
            ncols,
            rows,
            cols,
        }
    }

    pub fn nrows(&self) -> usize {
        self.nrows
    }
    pub fn ncols(&self) -> usize {
        self.ncols
    }
    pub fn nnz(&self) -> usize {
        self.rows.len()
    }
    pub fn rows(&self) -> &[u32] {
        &self.rows
    }
    pub fn cols(&self) -> &[u32] {
        &self.cols
    }

    /// `(row, col)` of every entry, in order.
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.rows
            .iter()
            .zip(&self.cols)
            .map(|(&r, &c)| (r as usize, c as usize))
    }

    /// The position of entry `(row, col)` in the values array, if structurally non-zero.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let key = (row as u32, col as u32);
        let (mut lo, mut hi) = (0, self.rows.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            match (self.rows[mid], self.cols[mid]).cmp(&key) {
                std::cmp::Ordering::Less => lo = mid + 1,
                std::cmp::Ordering::Greater => hi = mid,
                std::cmp::Ordering::Equal => return Some(mid),
            }
        }
        None
    }

    /// Compressed-row offsets: the entries of row `r` are `row_offsets[r]..row_offsets[r + 1]`
    /// (length `nrows + 1`).
    pub fn row_offsets(&self) -> Vec<usize> {
        let mut offsets = vec![0; self.nrows + 1];
        for &r in &self.rows {
            offsets[r as usize + 1] += 1;
        }
        for r in 0..self.nrows {
            offsets[r + 1] += offsets[r];
        }
        offsets
    }

    /// The dense matrix (rows of columns) with `values` at the pattern's entries.
    pub fn to_dense(&self, values: &[f64]) -> Vec<Vec<f64>> {
        assert_eq!(values.len(), self.nnz(), "one value per pattern entry");
        let mut dense = vec![vec![0.0; self.ncols]; self.nrows];
        for ((r, c), &v) in self.entries().zip(values) {
            dense[r][c] = v;
        }
        dense
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_are_sorted_deduplicated_and_indexed() {
        let p = SparsityPattern::from_entries(3, 3, vec![(2, 0), (0, 1), (2, 0), (0, 0), (2, 2)]);
        assert_eq!(
            p.entries().collect::<Vec<_>>(),
            [(0, 0), (0, 1), (2, 0), (2, 2)]
        );
        assert_eq!(p.row_offsets(), [0, 2, 2, 4]);
        assert_eq!(p.position(2, 0), Some(2));
        assert_eq!(p.position(1, 1), None);
        let dense = p.to_dense(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(dense, [[1.0, 2.0, 0.0], [0.0, 0.0, 0.0], [3.0, 0.0, 4.0]]);
    }
}
