//! Barsky's uniform cubic beta-splines: bias `β1` and tension `β2` shape a G2 curve.

use super::hermite::{cubic_path, locate};
use super::{basis, check_count, check_points, BezierPath, Curve};
use crate::geom::Point;

/// A uniform cubic beta-spline. Segment `i` blends control points `i … i + 3` with Barsky's blending
/// functions (basis matrix [`basis::beta_spline`]); an open curve of `n` points has `n − 3` segments,
/// a closed one wraps around and has `n`. With `β1 = 1, β2 = 0` it is the uniform cubic B-spline.
#[derive(Clone, Debug, PartialEq)]
pub struct BetaSpline {
    /// Control points.
    pub points: Vec<Point>,
    /// Bias `β1 > 0`.
    pub beta1: f64,
    /// Tension `β2 ≥ 0`.
    pub beta2: f64,
    /// Whether the curve is closed (periodic).
    pub closed: bool,
    m: basis::Basis,
    ext: Vec<Point>,
}

impl BetaSpline {
    /// A checked beta-spline: at least 4 points (3 if closed), `β1 > 0`, `β2 ≥ 0`.
    pub fn new(points: Vec<Point>, beta1: f64, beta2: f64, closed: bool) -> Result<BetaSpline, String> {
        let mut pts = points.clone();
        if closed && pts.len() > 3 && pts.first() == pts.last() {
            pts.pop();
        }
        check_count(&pts, if closed { 3 } else { 4 }, "a beta-spline")?;
        check_points(&pts, "a beta-spline")?;
        if !(beta1.is_finite() && beta1 > 0.0) {
            return Err(format!("beta1 is {beta1}: the bias must be a positive number"));
        }
        if !(beta2.is_finite() && beta2 >= 0.0) {
            return Err(format!("beta2 is {beta2}: the tension must be zero or positive"));
        }
        let mut ext = pts.clone();
        if closed {
            ext.extend_from_slice(&pts[..3]);
        }
        Ok(BetaSpline { points, beta1, beta2, closed, m: basis::beta_spline(beta1, beta2), ext })
    }

    fn segments(&self) -> usize {
        self.ext.len() - 3
    }

    fn geometry(&self, i: usize) -> [Point; 4] {
        [self.ext[i], self.ext[i + 1], self.ext[i + 2], self.ext[i + 3]]
    }
}

impl Curve for BetaSpline {
    fn domain(&self) -> (f64, f64) {
        (0.0, self.segments() as f64)
    }
    fn eval(&self, t: f64) -> Point {
        let (i, u) = locate(t, self.segments());
        basis::eval(&self.m, &self.geometry(i), u)
    }
    fn deriv(&self, t: f64) -> Point {
        let (i, u) = locate(t, self.segments());
        basis::deriv(&self.m, &self.geometry(i), u)
    }
    fn to_bezier(&self) -> BezierPath {
        let mut pieces: Vec<[Point; 4]> =
            (0..self.segments()).map(|i| basis::to_bezier(&self.m, &self.geometry(i))).collect();
        // Consecutive segments meet exactly (G0), not only up to rounding.
        for i in 1..pieces.len() {
            pieces[i][0] = pieces[i - 1][3];
        }
        if self.closed {
            if let (Some(first), Some(last)) = (pieces.first().map(|p| p[0]), pieces.last_mut()) {
                last[3] = first;
            }
        }
        cubic_path(pieces)
    }
}
