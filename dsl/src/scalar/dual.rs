//! Forward-mode dual numbers: `re + eps * d` with `d^2 = 0`, so running any
//! [`Scalar`]-generic function on `Dual` gives its value and one directional derivative.

use super::Scalar;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// One directional derivative: the one-lane [`DualN`].
pub type Dual = DualN<1>;

impl Dual {
    /// `re` with derivative `eps` along the one direction.
    pub fn with_derivative(re: f64, eps: f64) -> Self {
        DualN { re, eps: [eps] }
    }
}

/// A dual number carrying `N` directional derivatives at once (`eps[k]` along direction
/// k): one sweep of an algorithm gives N columns of its Jacobian. The lanes are plain
/// arrays, so the compiler vectorises them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DualN<const N: usize> {
    pub re: f64,
    pub eps: [f64; N],
}

impl<const N: usize> DualN<N> {
    pub fn constant(re: f64) -> Self {
        DualN { re, eps: [0.0; N] }
    }
    /// A variable seeded along lane `lane`.
    pub fn variable(re: f64, lane: usize) -> Self {
        let mut eps = [0.0; N];
        eps[lane] = 1.0;
        DualN { re, eps }
    }
    #[inline]
    fn chain(self, value: f64, slope: f64) -> Self {
        DualN {
            re: value,
            eps: self.eps.map(|e| e * slope),
        }
    }
}

impl<const N: usize> Add for DualN<N> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        DualN {
            re: self.re + o.re,
            eps: std::array::from_fn(|k| self.eps[k] + o.eps[k]),
        }
    }
}
impl<const N: usize> Sub for DualN<N> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        DualN {
            re: self.re - o.re,
            eps: std::array::from_fn(|k| self.eps[k] - o.eps[k]),
        }
    }
}
// The product rule: the derivative part of a product is a sum.
#[allow(clippy::suspicious_arithmetic_impl)]
impl<const N: usize> Mul for DualN<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        DualN {
            re: self.re * o.re,
            eps: std::array::from_fn(|k| self.eps[k] * o.re + self.re * o.eps[k]),
        }
    }
}
// The quotient rule: the derivative part of a quotient takes `-` and `*`.
#[allow(clippy::suspicious_arithmetic_impl)]
impl<const N: usize> Div for DualN<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let re = self.re / o.re;
        DualN {
            re,
            eps: std::array::from_fn(|k| (self.eps[k] - re * o.eps[k]) / o.re),
        }
    }
}
impl<const N: usize> Neg for DualN<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        DualN {
            re: -self.re,
            eps: self.eps.map(|e| -e),
        }
    }
}
impl<const N: usize> AddAssign for DualN<N> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<const N: usize> SubAssign for DualN<N> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<const N: usize> MulAssign for DualN<N> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl<const N: usize> Add<f64> for DualN<N> {
    type Output = Self;
    #[inline]
    fn add(self, o: f64) -> Self {
        DualN {
            re: self.re + o,
            eps: self.eps,
        }
    }
}
impl<const N: usize> Mul<f64> for DualN<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: f64) -> Self {
        DualN {
            re: self.re * o,
            eps: self.eps.map(|e| e * o),
        }
    }
}

impl<const N: usize> Scalar for DualN<N> {
    fn from_f64(value: f64) -> Self {
        DualN::constant(value)
    }
    fn as_constant(&self) -> Option<f64> {
        self.eps.iter().all(|&e| e == 0.0).then_some(self.re)
    }
    fn sin(self) -> Self {
        self.chain(self.re.sin(), self.re.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.re.cos(), -self.re.sin())
    }
    fn tan(self) -> Self {
        let t = self.re.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn asin(self) -> Self {
        self.chain(self.re.asin(), 1.0 / (1.0 - self.re * self.re).sqrt())
    }
    fn acos(self) -> Self {
        self.chain(self.re.acos(), -(1.0 / (1.0 - self.re * self.re).sqrt()))
    }
    fn atan(self) -> Self {
        self.chain(self.re.atan(), 1.0 / (1.0 + self.re * self.re))
    }
    fn atan2(self, x: Self) -> Self {
        let r2 = self.re * self.re + x.re * x.re;
        let (dy, dx) = (x.re / r2, -(self.re / r2));
        DualN {
            re: self.re.atan2(x.re),
            eps: std::array::from_fn(|k| dy * self.eps[k] + dx * x.eps[k]),
        }
    }
    fn sinh(self) -> Self {
        self.chain(self.re.sinh(), self.re.cosh())
    }
    fn cosh(self) -> Self {
        self.chain(self.re.cosh(), self.re.sinh())
    }
    fn tanh(self) -> Self {
        let t = self.re.tanh();
        self.chain(t, 1.0 - t * t)
    }
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.re.ln(), 1.0 / self.re)
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn abs(self) -> Self {
        self.chain(self.re.abs(), if self.re < 0.0 { -1.0 } else { 1.0 })
    }
    fn powf(self, exponent: Self) -> Self {
        let value = self.re.powf(exponent.re);
        let slope = exponent.re * self.re.powf(exponent.re - 1.0);
        let log = if exponent.eps.iter().any(|&e| e != 0.0) {
            value * self.re.ln()
        } else {
            0.0
        };
        DualN {
            re: value,
            eps: std::array::from_fn(|k| slope * self.eps[k] + log * exponent.eps[k]),
        }
    }
    fn powi(self, exponent: i32) -> Self {
        let slope = if exponent == 0 {
            0.0
        } else {
            exponent as f64 * self.re.powi(exponent - 1)
        };
        self.chain(self.re.powi(exponent), slope)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each elementary function's derivative against a central difference.
    #[test]
    fn derivatives_match_central_differences() {
        // (name, the function on duals, the same function on floats)
        type Case = (&'static str, fn(Dual) -> Dual, fn(f64) -> f64);
        let fs: [Case; 17] = [
            ("sin", |x| x.sin(), f64::sin),
            ("cos", |x| x.cos(), f64::cos),
            ("tan", |x| x.tan(), f64::tan),
            ("asin", |x| (x * 0.5).asin(), |x| (x * 0.5).asin()),
            ("acos", |x| (x * 0.5).acos(), |x| (x * 0.5).acos()),
            ("atan", |x| x.atan(), f64::atan),
            (
                "atan2 y",
                |x| x.atan2(Dual::constant(-0.4)),
                |x| x.atan2(-0.4),
            ),
            (
                "atan2 x",
                |x| Dual::constant(0.8).atan2(x),
                |x| 0.8f64.atan2(x),
            ),
            ("sinh", |x| x.sinh(), f64::sinh),
            ("cosh", |x| x.cosh(), f64::cosh),
            ("tanh", |x| x.tanh(), f64::tanh),
            ("exp", |x| x.exp(), f64::exp),
            ("ln", |x| x.ln(), f64::ln),
            ("sqrt", |x| x.sqrt(), f64::sqrt),
            ("powi3", |x| x.powi(3), |x| x.powi(3)),
            ("powf", |x| x.powf(x), |x| x.powf(x)),
            (
                "rational",
                |x| (x * x + 1.0) / (x - Dual::constant(3.0)),
                |x| (x * x + 1.0) / (x - 3.0),
            ),
        ];
        for x in [0.3, 0.7, 1.9] {
            for (name, f, g) in fs {
                let h = 1e-6;
                let fd = (g(x + h) - g(x - h)) / (2.0 * h);
                let d = f(Dual::variable(x, 0));
                assert!((d.re - g(x)).abs() < 1e-14, "{name} value at {x}");
                assert!(
                    (d.eps[0] - fd).abs() < 1e-7 * (1.0 + fd.abs()),
                    "{name}'({x}) = {} vs {fd}",
                    d.eps[0]
                );
            }
        }
    }

    /// Every lane of DualN agrees with a single-direction Dual.
    #[test]
    fn lanes_agree_with_single_duals() {
        let f = |x: DualN<3>, y: DualN<3>| {
            ((x * y).sin() + x.exp() / (y * y + 1.0)).sqrt().powf(y) * 0.5
        };
        let g = |x: Dual, y: Dual| ((x * y).sin() + x.exp() / (y * y + 1.0)).sqrt().powf(y) * 0.5;
        let (x0, y0) = (0.4, 1.3);
        let mut x = DualN::<3>::variable(x0, 0);
        x.eps[2] = 2.0;
        let mut y = DualN::<3>::variable(y0, 1);
        y.eps[2] = -1.0;
        let r = f(x, y);
        let dx = g(Dual::variable(x0, 0), Dual::constant(y0));
        let dy = g(Dual::constant(x0), Dual::variable(y0, 0));
        let dz = g(
            Dual::with_derivative(x0, 2.0),
            Dual::with_derivative(y0, -1.0),
        );
        assert_eq!(r.re, dx.re);
        for (lane, d) in [dx, dy, dz].iter().enumerate() {
            assert!(
                (r.eps[lane] - d.eps[0]).abs() < 1e-14,
                "lane {lane}: {} vs {}",
                r.eps[lane],
                d.eps[0]
            );
        }
    }
}
