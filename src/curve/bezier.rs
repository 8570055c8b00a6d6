//! Polynomial Bézier curves of any degree: de Casteljau evaluation and splitting, the hodograph,
//! degree elevation.

use super::{check_count, check_points};
use crate::geom::Point;

/// A polynomial Bézier curve `B(t) = Σ Bᵢⁿ(t)·Pᵢ`, `t ∈ [0, 1]`, of degree `n = points − 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Bezier {
    /// Control points `P0 … Pn` (at least two).
    pub points: Vec<Point>,
}

impl Bezier {
    /// A Bézier curve through checked control points (at least two, all finite).
    pub fn new(points: Vec<Point>) -> Result<Bezier, String> {
        check_count(&points, 2, "a Bézier curve")?;
        check_points(&points, "a Bézier curve")?;
        Ok(Bezier { points })
    }

    /// The degree `n`.
    pub fn degree(&self) -> usize {
        self.points.len() - 1
    }

    /// Evaluates by de Casteljau's algorithm (repeated linear interpolation: numerically stable, and
    /// every intermediate point is a convex combination of control points).
    pub fn eval(&self, t: f64) -> Point {
        de_casteljau(&self.points, t)
    }

    /// The hodograph: the derivative curve, of degree `n − 1`, with control points `n·(Pᵢ₊₁ − Pᵢ)`.
    /// A line's derivative is a constant (one control point).
    pub fn derivative(&self) -> Bezier {
        let n = self.degree() as f64;
        let pts: Vec<Point> = self.points.windows(2).map(|w| (w[1] - w[0]) * n).collect();
        Bezier { points: pts }
    }

    /// The derivative `B'(t)`.
    pub fn deriv(&self, t: f64) -> Point {
        let n = self.degree() as f64;
        let diffs: Vec<Point> = self.points.windows(2).map(|w| (w[1] - w[0]) * n).collect();
        de_casteljau(&diffs, t)
    }

    /// Splits at `t` into the pieces over `[0, t]` and `[t, 1]`: the two sides of de Casteljau's
    /// triangle are their control points.
    pub fn split(&self, t: f64) -> (Bezier, Bezier) {
        let n = self.points.len();
        let mut work = self.points.clone();
        let mut left = Vec::with_capacity(n);
        let mut right = vec![Point::ZERO; n];
        for level in 0..n {
            left.push(work[0]);
            right[n - 1 - level] = work[n - 1 - level];
            for i in 0..n - 1 - level {
                work[i] = work[i].lerp(work[i + 1], t);
            }
        }
        (Bezier { points: left }, Bezier { points: right })
    }

    /// The piece over `[a, b] ⊂ [0, 1]`, as a Bézier of the same degree.
    pub fn subsegment(&self, a: f64, b: f64) -> Bezier {
        let (_, right) = self.split(a);
        if a >= 1.0 {
            return right;
        }
        right.split((b - a) / (1.0 - a)).0
    }

    /// Degree elevation: the same curve with one more control point,
    /// `Qᵢ = (i/(n+1))·Pᵢ₋₁ + (1 − i/(n+1))·Pᵢ`.
    pub fn elevate(&self) -> Bezier {
        let n = self.points.len();
        let mut q = Vec::with_capacity(n + 1);
        q.push(self.points[0]);
        for i in 1..n {
            let a = i as f64 / n as f64;
            q.push(self.points[i - 1] * a + self.points[i] * (1.0 - a));
        }
        q.push(self.points[n - 1]);
        Bezier { points: q }
    }
}

/// De Casteljau evaluation of a control polygon at `t`.
pub(crate) fn de_casteljau(points: &[Point], t: f64) -> Point {
    match points.len() {
        0 => Point::ZERO,
        1 => points[0],
        2 => points[0].lerp(points[1], t),
        3 => {
            let a = points[0].lerp(points[1], t);
            let b = points[1].lerp(points[2], t);
            a.lerp(b, t)
        }
        4 => {
            let a = points[0].lerp(points[1], t);
            let b = points[1].lerp(points[2], t);
            let c = points[2].lerp(points[3], t);
            let d = a.lerp(b, t);
            let e = b.lerp(c, t);
            d.lerp(e, t)
        }
        _ => {
            let mut w = points.to_vec();
            for level in (1..w.len()).rev() {
                for i in 0..level {
                    w[i] = w[i].lerp(w[i + 1], t);
                }
            }
            w[0]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Point {
        Point::new(x, y)
    }

    #[test]
    fn cubic_matches_bernstein_form() {
        let b = Bezier::new(vec![p(0.0, 0.0), p(1.0, 2.0), p(3.0, 2.0), p(4.0, 0.0)]).unwrap();
        for i in 0..=10 {
            let t = i as f64 / 10.0;
            let s = 1.0 - t;
            let expect = b.points[0] * s * s * s
                + b.points[1] * 3.0 * s * s * t
                + b.points[2] * 3.0 * s * t * t
                + b.points[3] * t * t * t;
            assert!((b.eval(t) - expect).length() < 1e-12);
            let d = (b.points[1] - b.points[0]) * 3.0 * s * s
                + (b.points[2] - b.points[1]) * 6.0 * s * t
                + (b.points[3] - b.points[2]) * 3.0 * t * t;
            assert!((b.deriv(t) - d).length() < 1e-12);
        }
    }

    #[test]
    fn split_and_elevate_keep_the_curve() {
        let b = Bezier::new(vec![p(0.0, 0.0), p(1.0, 5.0), p(3.0, -2.0), p(4.0, 1.0), p(6.0, 0.0)]).unwrap();
        let (l, r) = b.split(0.3);
        let e = b.elevate();
        assert_eq!(e.degree(), 5);
        for i in 0..=20 {
            let t = i as f64 / 20.0;
            assert!((l.eval(t) - b.eval(0.3 * t)).length() < 1e-12);
            assert!((r.eval(t) - b.eval(0.3 + 0.7 * t)).length() < 1e-12);
            assert!((e.eval(t) - b.eval(t)).length() < 1e-12);
        }
        let s = b.subsegment(0.2, 0.7);
        assert!((s.eval(0.5) - b.eval(0.45)).length() < 1e-12);
    }

    #[test]
    fn rejects_bad_points() {
        assert!(Bezier::new(vec![p(0.0, 0.0)]).is_err());
        assert!(Bezier::new(vec![p(0.0, 0.0), p(f64::NAN, 1.0)]).is_err());
    }
}
