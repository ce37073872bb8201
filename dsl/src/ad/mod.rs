//! Sparse automatic differentiation of expression graphs: Jacobian and Hessian patterns and values.
