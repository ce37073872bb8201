//! The uncertainty sets of robust blocks: one table that a new set extends.
//!
//! Every set is the image of a *unit set* in a parameter φ under a linear map:
//! `f = r * E * φ` with the radius `r` and an embedding `E` (nf x nφ). The robust
//! counterpart (`crate::robust`) only needs the unit set's support function and `E`, so a
//! new set is one row here: its name, its extra argument and which unit set it maps.

use super::ir::{Shape, Value};

/// The unit sets in the parameter φ, each with its own support function
/// `sigma(c) = max over φ of c'φ`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitSet {
    /// `norm(φ) <= 1`: `sigma(c) = norm(c)`.
    Ball,
    /// Every `abs(φ_i) <= 1`: `sigma(c) = sum(abs(c))`.
    Cube,
    /// `0 <= φ <= 1`, φ a scalar: `sigma(c) = max(0, c)`.
    Interval,
}

/// The argument a set takes after its radius.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExtraArg {
    None,
    /// A constant matrix `E` with one row per disturbance entry: `f = r E u`.
    Matrix,
    /// A constant direction `d` of the disturbance's size, normalised by the compiler.
    Direction,
}

/// One row of the set table.
#[derive(Debug, PartialEq)]
pub struct SetDef {
    pub name: &'static str,
    /// How it is written, for messages and docs.
    pub syntax: &'static str,
    /// What it means, for messages and docs.
    pub meaning: &'static str,
    pub extra: ExtraArg,
    pub unit: UnitSet,
}

/// Every uncertainty set of the language.
pub static SETS: &[SetDef] = &[
    SetDef {
        name: "ball",
        syntax: "ball(r)",
        meaning: "norm(f) <= r",
        extra: ExtraArg::None,
        unit: UnitSet::Ball,
    },
    SetDef {
        name: "box",
        syntax: "box(r)",
        meaning: "every abs(f[i]) <= r",
        extra: ExtraArg::None,
        unit: UnitSet::Cube,
    },
    SetDef {
        name: "ellipsoid",
        syntax: "ellipsoid(r, E)",
        meaning: "f = r * E * u, norm(u) <= 1",
        extra: ExtraArg::Matrix,
        unit: UnitSet::Ball,
    },
    SetDef {
        name: "segment",
        syntax: "segment(r, d)",
        meaning: "a push along d: f = s * r * d / norm(d), 0 <= s <= 1",
        extra: ExtraArg::Direction,
        unit: UnitSet::Interval,
    },
];

/// The table row of a set name.
pub fn lookup(name: &str) -> Option<&'static SetDef> {
    SETS.iter().find(|s| s.name == name)
}

impl SetDef {
    /// Number of arguments, the radius included.
    pub fn arity(&self) -> usize {
        match self.extra {
            ExtraArg::None => 1,
            _ => 2,
        }
    }

    /// The embedding `E` (nf x nφ, row-major) for a disturbance of `nf` entries and the
    /// set's extra argument, or why the argument does not fit.
    pub fn embedding(&self, nf: usize, extra: Option<&Value>) -> Result<Value, String> {
        match (self.extra, extra) {
            (ExtraArg::None, _) => {
                let mut data = vec![0.0; nf * nf];
                for i in 0..nf {
                    data[i * nf + i] = 1.0;
                }
                Ok(Value {
                    shape: Shape::mat(nf, nf),
                    data,
                })
            }
            (ExtraArg::Matrix, Some(e)) => {
                if e.shape.rows != nf || e.shape.cols == 0 {
                    return Err(format!(
                        "the matrix of an ellipsoid needs {nf} rows (one per disturbance entry), found {}",
                        e.shape
                    ));
                }
                Ok(e.clone())
            }
            (ExtraArg::Direction, Some(d)) => {
                if d.shape != Shape::vec(nf) {
                    return Err(format!(
                        "the direction of a segment is vec[{nf}] like the disturbance, found {}",
                        d.shape
                    ));
                }
                let norm = d.data.iter().map(|x| x * x).sum::<f64>().sqrt();
                if !(norm > 0.0 && norm.is_finite()) {
                    return Err("the direction of a segment must be non-zero and finite".into());
                }
                Ok(Value {
                    shape: Shape::vec(nf),
                    data: d.data.iter().map(|x| x / norm).collect(),
                })
            }
            (_, None) => Err(format!("`{}` needs a second argument", self.syntax)),
        }
    }

    /// What the set's arguments are, for a wrong-count message.
    pub fn arguments(&self) -> &'static str {
        match self.extra {
            ExtraArg::None => "the radius",
            ExtraArg::Matrix => "the radius and a constant matrix",
            ExtraArg::Direction => "the radius and a constant direction",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_distinct_and_found() {
        for s in SETS {
            assert!(std::ptr::eq(lookup(s.name).unwrap(), s));
        }
        assert!(lookup("sphere").is_none());
    }

    #[test]
    fn segment_direction_is_normalised_and_checked() {
        let seg = lookup("segment").unwrap();
        let d = Value {
            shape: Shape::vec(2),
            data: vec![3.0, 4.0],
        };
        assert_eq!(seg.embedding(2, Some(&d)).unwrap().data, vec![0.6, 0.8]);
        let zero = Value {
            shape: Shape::vec(2),
            data: vec![0.0, 0.0],
        };
        assert!(seg.embedding(2, Some(&zero)).is_err());
        assert!(seg.embedding(3, Some(&d)).is_err());
    }

    #[test]
    fn ellipsoid_needs_one_row_per_entry() {
        let ell = lookup("ellipsoid").unwrap();
        let e = Value {
            shape: Shape::mat(3, 2),
            data: vec![1.0; 6],
        };
        assert_eq!(ell.embedding(3, Some(&e)).unwrap().shape, Shape::mat(3, 2));
        assert!(ell.embedding(2, Some(&e)).is_err());
        let ball = lookup("ball").unwrap();
        assert_eq!(
            ball.embedding(2, None).unwrap().data,
            vec![1.0, 0.0, 0.0, 1.0]
        );
    }
}
