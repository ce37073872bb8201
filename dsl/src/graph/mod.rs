//! The scalar expression graph: a hash-consed DAG of operations.
