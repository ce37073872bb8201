//! Shape rules of the operators and built-ins and their values, side by side so that
//! folding and checking can never disagree. The values are generic over the scalar:
//! folding runs them on `f64` and lowering on traced `Sym`, so both do the same
//! arithmetic and everything that checks can be transcribed.

use super::ir::{BinOp, Builtin, MAX_SOLVE_SIZE, Shape, Unary, Value};
use crate::scalar::{Scalar, linalg};

/// The result shape of `a op b`, or what is wrong (naming both shapes) and a hint.
pub fn binary_shape(op: BinOp, a: Shape, b: Shape) -> Result<Shape, (String, Option<String>)> {
    let same_or_scalar = |verb: &str| {
        if a == b || b.is_scalar() {
            Ok(a)
        } else if a.is_scalar() {
            Ok(b)
        } else {
            Err((format!("cannot {verb} {a} and {b}"), None))
        }
    };
    match op {
        BinOp::Add => same_or_scalar("add"),
        BinOp::Sub => same_or_scalar("subtract"),
        BinOp::ElemMul => same_or_scalar("multiply element-wise"),
        BinOp::ElemDiv => same_or_scalar("divide element-wise"),
        BinOp::Mul => {
            if a.is_scalar() {
                Ok(b)
            } else if b.is_scalar() {
                Ok(a)
            } else if a.cols == b.rows {
                Ok(Shape::mat(a.rows, b.cols))
            } else {
                let hint = if a == b {
                    Some("for the element-wise product write `.*`; for the inner product `dot(a, b)` or `a' * b`".to_string())
                } else if a.rows == b.rows {
                    Some("did you mean to transpose the left side (`a' * b`)?".to_string())
                } else {
                    None
                };
                Err((
                    format!(
                        "cannot multiply {a} by {b}: the left has {} columns, the right {} rows",
                        a.cols, b.rows
                    ),
                    hint,
                ))
            }
        }
        BinOp::Div => {
            if b.is_scalar() {
                Ok(a)
            } else {
                Err((
                    format!("cannot divide {a} by {b}: the divisor must be a scalar"),
                    Some("for element-wise division write `./`".to_string()),
                ))
            }
        }
        BinOp::Pow => {
            if b.is_scalar() {
                Ok(a)
            } else {
                Err((format!("the exponent must be a scalar, found {b}"), None))
            }
        }
    }
}

/// `a op b` on values whose shapes passed [`binary_shape`]: constants when folding,
/// traced values when lowering (the same arithmetic in the same order).
pub fn binary_value<S: Scalar>(op: BinOp, a: &Value<S>, b: &Value<S>) -> Option<Value<S>> {
    let shape = binary_shape(op, a.shape, b.shape).ok()?;
    if op == BinOp::Mul && !a.shape.is_scalar() && !b.shape.is_scalar() {
        let (n, m, p) = (a.shape.rows, a.shape.cols, b.shape.cols);
        let mut data = Vec::with_capacity(n * p);
        for i in 0..n {
            for j in 0..p {
                let mut acc = a.get(i, 0) * b.get(0, j);
                for k in 1..m {
                    acc += a.get(i, k) * b.get(k, j);
                }
                data.push(acc);
            }
        }
        return Some(Value { shape, data });
    }
    let a = a.broadcast(shape)?;
    let b = b.broadcast(shape)?;
    let f = |x: S, y: S| match op {
        BinOp::Add => x + y,
        BinOp::Sub => x - y,
        BinOp::Mul | BinOp::ElemMul => x * y,
        BinOp::Div | BinOp::ElemDiv => x / y,
        BinOp::Pow => power(x, y),
    };
    Some(Value {
        shape,
        data: a.data.iter().zip(&b.data).map(|(&x, &y)| f(x, y)).collect(),
    })
}

/// `x^y`: an integer constant exponent is an integer power (defined for negative `x`).
fn power<S: Scalar>(x: S, y: S) -> S {
    match y.as_constant() {
        Some(c) if c.fract() == 0.0 && c.abs() <= i32::MAX as f64 => x.powi(c as i32),
        _ => x.powf(y),
    }
}

pub fn unary_value<S: Scalar>(f: Unary, a: &Value<S>) -> Value<S> {
    a.map(|x| f.apply(x))
}

pub fn transpose_value<S: Copy>(a: &Value<S>) -> Value<S> {
    let s = a.shape;
    let mut data = Vec::with_capacity(s.len());
    for c in 0..s.cols {
        for r in 0..s.rows {
            data.push(a.get(r, c));
        }
    }
    Value {
        shape: s.transposed(),
        data,
    }
}

pub fn slice_value<S: Copy>(a: &Value<S>, rows: (usize, usize), cols: (usize, usize)) -> Value<S> {
    let mut data = Vec::new();
    for r in rows.0..rows.1 {
        for c in cols.0..cols.1 {
            data.push(a.get(r, c));
        }
    }
    Value {
        shape: Shape::mat(rows.1 - rows.0, cols.1 - cols.0),
        data,
    }
}

/// The result shape of a built-in, or what is wrong with its arguments.
pub fn builtin_shape(f: Builtin, args: &[Shape]) -> Result<Shape, String> {
    let arity = f.arity();
    if args.len() != arity {
        return Err(format!(
            "`{}` takes {arity} argument{}, found {}",
            f.name(),
            if arity == 1 { "" } else { "s" },
            args.len()
        ));
    }
    match f {
        Builtin::Atan2 => binary_shape(BinOp::ElemMul, args[0], args[1]).map_err(|_| {
            format!(
                "`atan2` needs equal shapes, found {} and {}",
                args[0], args[1]
            )
        }),
        Builtin::Dot => {
            if args[0] == args[1] {
                Ok(Shape::SCALAR)
            } else {
                Err(format!(
                    "`dot` needs equal shapes, found {} and {}",
                    args[0], args[1]
                ))
            }
        }
        Builtin::Cross => {
            if args[0] == Shape::vec(3) && args[1] == Shape::vec(3) {
                Ok(Shape::vec(3))
            } else {
                Err(format!(
                    "`cross` needs two vec[3], found {} and {}",
                    args[0], args[1]
                ))
            }
        }
        Builtin::Norm | Builtin::Sum => Ok(Shape::SCALAR),
        Builtin::Diag => {
            if args[0].is_vec() {
                Ok(Shape::mat(args[0].rows, args[0].rows))
            } else {
                Err(format!("`diag` needs a vector, found {}", args[0]))
            }
        }
        Builtin::Solve | Builtin::Inv => {
            let a = args[0];
            if a.rows != a.cols {
                return Err(format!("`{}` needs a square matrix, found {a}", f.name()));
            }
            if a.rows > MAX_SOLVE_SIZE {
                return Err(format!(
                    "`{}` is for matrices up to {MAX_SOLVE_SIZE} x {MAX_SOLVE_SIZE}, found {a}",
                    f.name()
                ));
            }
            match (f, args.get(1)) {
                (Builtin::Solve, Some(&b)) if b.rows != a.rows => Err(format!(
                    "`solve(A, B)` needs B with {} rows like A, found {b}",
                    a.rows
                )),
                (Builtin::Solve, Some(&b)) => Ok(b),
                _ => Ok(a),
            }
        }
    }
}

/// A built-in on values whose shapes passed [`builtin_shape`]: constants when folding,
/// traced values when lowering.
pub fn builtin_value<S: Scalar>(f: Builtin, args: &[Value<S>]) -> Option<Value<S>> {
    let shapes: Vec<Shape> = args.iter().map(|a| a.shape).collect();
    let shape = builtin_shape(f, &shapes).ok()?;
    let dot = |x: &[S], y: &[S]| {
        let mut acc = x[0] * y[0];
        for i in 1..x.len() {
            acc += x[i] * y[i];
        }
        acc
    };
    Some(match f {
        Builtin::Atan2 => {
            let y = args[0].broadcast(shape)?;
            let x = args[1].broadcast(shape)?;
            Value {
                shape,
                data: y
                    .data
                    .iter()
                    .zip(&x.data)
                    .map(|(&y, &x)| y.atan2(x))
                    .collect(),
            }
        }
        Builtin::Dot => Value::scalar(dot(&args[0].data, &args[1].data)),
        Builtin::Norm => Value::scalar(dot(&args[0].data, &args[0].data).sqrt()),
        Builtin::Sum => {
            let mut acc = args[0].data[0];
            for &x in &args[0].data[1..] {
                acc += x;
            }
            Value::scalar(acc)
        }
        Builtin::Cross => {
            let (a, b) = (&args[0].data, &args[1].data);
            Value {
                shape,
                data: vec![
                    a[1] * b[2] - a[2] * b[1],
                    a[2] * b[0] - a[0] * b[2],
                    a[0] * b[1] - a[1] * b[0],
                ],
            }
        }
        Builtin::Diag => {
            let n = shape.rows;
            let mut data = vec![S::zero(); n * n];
            for i in 0..n {
                data[i * n + i] = args[0].data[i];
            }
            Value { shape, data }
        }
        Builtin::Solve => Value {
            shape,
            data: linalg::solve(shape.rows, &args[0].data, shape.cols, &args[1].data),
        },
        Builtin::Inv => Value {
            shape,
            data: linalg::inverse(shape.rows, &args[0].data),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(rows: usize, cols: usize, data: &[f64]) -> Value {
        Value {
            shape: Shape::mat(rows, cols),
            data: data.to_vec(),
        }
    }

    #[test]
    fn matrix_product_and_transpose() {
        let a = v(2, 3, &[1., 2., 3., 4., 5., 6.]);
        let b = v(3, 1, &[1., 0., -1.]);
        assert_eq!(
            binary_value(BinOp::Mul, &a, &b).unwrap(),
            v(2, 1, &[-2., -2.])
        );
        assert_eq!(transpose_value(&a), v(3, 2, &[1., 4., 2., 5., 3., 6.]));
        let at_a = binary_value(BinOp::Mul, &transpose_value(&a), &a).unwrap();
        assert_eq!(at_a.shape, Shape::mat(3, 3));
        assert_eq!(at_a.get(0, 0), 17.0);
    }

    #[test]
    fn shape_errors_name_both_shapes() {
        let (msg, _) = binary_shape(BinOp::Add, Shape::vec(3), Shape::vec(4)).unwrap_err();
        assert_eq!(msg, "cannot add vec[3] and vec[4]");
        let (msg, hint) = binary_shape(BinOp::Mul, Shape::vec(3), Shape::vec(3)).unwrap_err();
        assert!(msg.contains("vec[3] by vec[3]"));
        assert!(hint.unwrap().contains(".*"));
    }

    #[test]
    fn cross_and_slices() {
        let x = v(3, 1, &[1., 0., 0.]);
        let y = v(3, 1, &[0., 1., 0.]);
        assert_eq!(
            builtin_value(Builtin::Cross, &[x.clone(), y]).unwrap(),
            v(3, 1, &[0., 0., 1.])
        );
        let m = v(2, 2, &[1., 2., 3., 4.]);
        assert_eq!(slice_value(&m, (1, 2), (0, 2)), v(1, 2, &[3., 4.]));
        assert_eq!(
            builtin_value(Builtin::Norm, &[v(2, 1, &[3., 4.])]).unwrap(),
            Value::scalar(5.)
        );
    }
}
