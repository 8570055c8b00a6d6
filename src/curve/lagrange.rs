//! Lagrange interpolation: the polynomial curve of degree `n` through `n + 1` points.

use super::{check_count, check_points, Bezier, BezierPath, Curve, Segment};
use crate::geom::Point;

/// The polynomial curve through `P_0 … P_n` at the uniform parameters `t_i = i/n`,
/// `P(t) = Σ P_i·L_i(t)` with `L_i(t) = Π_{j≠i} (t − t_j)/(t_i − t_j)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lagrange {
    /// The points passed through.
    pub points: Vec<Point>,
    bezier: Bezier,
}

impl Lagrange {
    /// A checked Lagrange curve (2 to 40 points; beyond that the polynomial oscillates wildly and the
    /// conversion loses precision).
    pub fn new(points: Vec<Point>) -> Result<Lagrange, String> {
        check_count(&points, 2, "a Lagrange curve")?;
        check_points(&points, "a Lagrange curve")?;
        if points.len() > 40 {
            return Err(format!(
                "{} points is too many for one interpolating polynomial (at most 40): use a natural-spline",
                points.len()
            ));
        }
        let bezier = Bezier { points: bernstein_interpolate(&points) };
        Ok(Lagrange { points, bezier })
    }

    fn param(&self, i: usize) -> f64 {
        i as f64 / (self.points.len() - 1) as f64
    }
}

/// The Bézier control points of the polynomial through `P_i` at `t_i = i/n`: the solution of the
/// collocation system `Σ_j B_j^n(t_i)·Q_j = P_i` (Gaussian elimination with partial pivoting).
fn bernstein_interpolate(p: &[Point]) -> Vec<Point> {
    let n = p.len() - 1;
    let mut m: Vec<Vec<f64>> = (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            (0..=n).map(|j| bernstein(n, j, t)).collect()
        })
        .collect();
    let mut r = p.to_vec();
    for col in 0..=n {
        let piv = (col..=n).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs())).unwrap_or(col);
        m.swap(col, piv);
        r.swap(col, piv);
        for row in col + 1..=n {
            let f = m[row][col] / m[col][col];
            if f != 0.0 {
                let pivot_row = m[col].clone();
                for (v, pv) in m[row][col..].iter_mut().zip(&pivot_row[col..]) {
                    *v -= f * pv;
                }
                r[row] = r[row] - r[col] * f;
            }
        }
    }
    let mut q = vec![Point::ZERO; n + 1];
    for row in (0..=n).rev() {
        let mut s = r[row];
        for k in row + 1..=n {
            s -= q[k] * m[row][k];
        }
        q[row] = s / m[row][row];
    }
    // The end points are interpolated exactly (B_0(0) = B_n(1) = 1).
    q[0] = p[0];
    q[n] = p[n];
    q
}

fn bernstein(n: usize, j: usize, t: f64) -> f64 {
    let mut c = 1.0;
    for k in 0..j {
        c = c * (n - k) as f64 / (k + 1) as f64;
    }
    c * t.powi(j as i32) * (1.0 - t).powi((n - j) as i32)
}

impl Curve for Lagrange {
    fn domain(&self) -> (f64, f64) {
        (0.0, 1.0)
    }
    /// Evaluates the Lagrange form directly (independent of the Bézier conversion).
    fn eval(&self, t: f64) -> Point {
        let n = self.points.len();
        (0..n)
            .map(|i| {
                let li: f64 = (0..n)
                    .filter(|&j| j != i)
                    .map(|j| (t - self.param(j)) / (self.param(i) - self.param(j)))
                    .product();
                self.points[i] * li
            })
            .sum()
    }
    fn deriv(&self, t: f64) -> Point {
        self.bezier.deriv(t)
    }
    fn to_bezier(&self) -> BezierPath {
        BezierPath::new(vec![Segment::Poly(self.bezier.clone())])
    }
}
