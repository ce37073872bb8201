//! Vector and matrix values as arrays of node ids.

use super::{Graph, NodeId};

/// A dense matrix of graph nodes, stored column-major (a vector is one column).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeMatrix {
    pub rows: usize,
    pub cols: usize,
    /// `ids[i + j * rows]` is entry `(i, j)`.
    pub ids: Vec<NodeId>,
}

impl NodeMatrix {
    /// A column vector.
    pub fn vector(ids: Vec<NodeId>) -> NodeMatrix {
        NodeMatrix {
            rows: ids.len(),
            cols: 1,
            ids,
        }
    }

    /// A `rows x cols` matrix of `fill`.
    pub fn filled(rows: usize, cols: usize, fill: NodeId) -> NodeMatrix {
        NodeMatrix {
            rows,
            cols,
            ids: vec![fill; rows * cols],
        }
    }

    pub fn get(&self, i: usize, j: usize) -> NodeId {
        assert!(i < self.rows && j < self.cols, "matrix index out of range");
        self.ids[i + j * self.rows]
    }

    pub fn set(&mut self, i: usize, j: usize, id: NodeId) {
        assert!(i < self.rows && j < self.cols, "matrix index out of range");
        self.ids[i + j * self.rows] = id;
    }

    /// `self * rhs`, skipping structural zeros.
    pub fn matmul(&self, g: &mut Graph, rhs: &NodeMatrix) -> NodeMatrix {
        assert_eq!(self.cols, rhs.rows, "matrix product of incompatible shapes");
        let mut out = NodeMatrix::filled(self.rows, rhs.cols, g.zero());
        for j in 0..rhs.cols {
            for i in 0..self.rows {
                let mut acc = g.zero();
                for k in 0..self.cols {
                    let p = g.mul(self.get(i, k), rhs.get(k, j));
                    acc = g.add(acc, p);
                }
                out.set(i, j, acc);
            }
        }
        out
    }

    pub fn transpose(&self) -> NodeMatrix {
        let mut ids = Vec::with_capacity(self.ids.len());
        for i in 0..self.rows {
            for j in 0..self.cols {
                ids.push(self.get(i, j));
            }
        }
        NodeMatrix {
            rows: self.cols,
            cols: self.rows,
            ids,
        }
    }
}
