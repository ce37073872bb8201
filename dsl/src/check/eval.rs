//! Evaluation of constant expressions, including calls of user functions with constant
//! arguments. Used for folding; trajectories are evaluated by later stages.

use std::borrow::Cow;

use super::Checker;
use super::ir::*;
use super::ops;

/// Values of the parameters and lets of the function being evaluated.
#[derive(Debug, Default)]
pub struct Env {
    pub params: Vec<Value>,
    pub lets: Vec<Value>,
}

/// What one step of folding counts towards [`super::MAX_FOLDED`] at least, however few
/// its entries: its bookkeeping costs as much as copying a few entries.
const FOLD_STEP: usize = 8;

/// Calls of user functions may nest this deep while folding (recursion is an error).
const MAX_CALL_DEPTH: usize = 64;

impl Checker<'_> {
    /// The value of `e`, if it depends only on constants and `env`. `None` without a
    /// diagnostic means "not constant" or an error already reported.
    pub(super) fn eval(&mut self, e: &Expr, env: &Env) -> Option<Value> {
        if !self.charge(e.shape.len().max(FOLD_STEP), e.span) {
            return None;
        }
        Some(match &e.kind {
            ExprKind::Const(v) => v.clone(),
            ExprKind::Param(i) => env.params.get(*i)?.clone(),
            ExprKind::FnLet(i) => env.lets.get(*i)?.clone(),
            ExprKind::Neg(x) => {
                let v = self.operand(x, env)?;
                Value {
                    shape: v.shape,
                    data: v.data.iter().map(|x| -x).collect(),
                }
            }
            ExprKind::Binary(op, a, b) => {
                let a = self.operand(a, env)?;
                let b = self.operand(b, env)?;
                // A matrix product costs a multiply-add per entry and inner index.
                if *op == BinOp::Mul && !a.shape.is_scalar() && !b.shape.is_scalar() {
                    let cost = e.shape.len().saturating_mul(a.shape.cols);
                    if !self.charge(cost, e.span) {
                        return None;
                    }
                }
                ops::binary_value(*op, &*a, &*b)?
            }
            ExprKind::Transpose(x) => ops::transpose_value(&*self.operand(x, env)?),
            ExprKind::Slice { base, rows, cols } => {
                ops::slice_value(&*self.operand(base, env)?, *rows, *cols)
            }
            ExprKind::Concat(xs) => {
                let mut data = Vec::new();
                for x in xs {
                    data.extend_from_slice(&self.operand(x, env)?.data);
                }
                Value {
                    shape: e.shape,
                    data,
                }
            }
            ExprKind::Matrix { entries, .. } => {
                let mut data = Vec::new();
                for x in entries {
                    data.extend_from_slice(&self.operand(x, env)?.data);
                }
                Value {
                    shape: e.shape,
                    data,
                }
            }
            ExprKind::Unary(f, x) => ops::unary_value(*f, &*self.operand(x, env)?),
            ExprKind::Builtin(b, xs) => {
                let mut vs = Vec::new();
                for x in xs {
                    vs.push(self.eval(x, env)?);
                }
                ops::builtin_value(*b, &vs)?
            }
            ExprKind::Call(f, xs) => {
                let mut params = Vec::new();
                for x in xs {
                    params.push(self.eval(x, env)?);
                }
                self.eval_call(f.0, params)?
            }
            _ => return None,
        })
    }

    /// An operand of `e`'s operation: a constant as it is (folding a node reads its
    /// folded children without copying them), anything else evaluated.
    fn operand<'e>(&mut self, e: &'e Expr, env: &Env) -> Option<Cow<'e, Value>> {
        match &e.kind {
            ExprKind::Const(v) => Some(Cow::Borrowed(v)),
            _ => self.eval(e, env).map(Cow::Owned),
        }
    }

    fn eval_call(&mut self, f: usize, params: Vec<Value>) -> Option<Value> {
        if self.eval_depth >= MAX_CALL_DEPTH {
            return None;
        }
        let function = self.fn_body(f)?;
        self.eval_depth += 1;
        let mut env = Env {
            params,
            lets: Vec::new(),
        };
        let mut result = None;
        let mut ok = true;
        for l in &function.lets {
            match self.eval(l, &env) {
                Some(v) => env.lets.push(v),
                None => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            result = self.eval(&function.body, &env);
        }
        self.eval_depth -= 1;
        result
    }
}
