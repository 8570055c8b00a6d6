//! Piecewise cubic Hermite curves: points and a tangent at each point.

use super::{basis, check_count, check_points, Bezier, BezierPath, Curve, Segment};
use crate::geom::Point;

/// A C1 piecewise cubic Hermite curve through `points` with `tangents` (derivatives with respect to
/// each segment's own parameter `t ∈ [0, 1]`). The domain is `[0, segments]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Hermite {
    /// The points passed through.
    pub points: Vec<Point>,
    /// One tangent per point.
    pub tangents: Vec<Point>,
}

impl Hermite {
    /// A checked Hermite curve: at least two points, one tangent per point.
    pub fn new(points: Vec<Point>, tangents: Vec<Point>) -> Result<Hermite, String> {
        check_count(&points, 2, "a Hermite curve")?;
        check_points(&points, "a Hermite curve")?;
        check_points(&tangents, "a Hermite curve's tangents")?;
        if tangents.len() != points.len() {
            return Err(format!(
                "{} tangents for {} points: give one tangent per point",
                tangents.len(),
                points.len()
            ));
        }
        Ok(Hermite { points, tangents })
    }

    /// The geometry vector `[P_i, P_{i+1}, T_i, T_{i+1}]` of segment `i`.
    pub fn geometry(&self, i: usize) -> [Point; 4] {
        [self.points[i], self.points[i + 1], self.tangents[i], self.tangents[i + 1]]
    }

    /// The Bézier control points of segment `i`, `M_B⁻¹·M_H·G`, which is
    /// `[P_i, P_i + T_i/3, P_{i+1} − T_{i+1}/3, P_{i+1}]`.
    pub fn segment_bezier(&self, i: usize) -> [Point; 4] {
        let mut b = basis::to_bezier(&basis::HERMITE, &self.geometry(i));
        // The ends are the interpolated points exactly, not up to rounding.
        b[0] = self.points[i];
        b[3] = self.points[i + 1];
        b
    }

    fn locate(&self, t: f64) -> (usize, f64) {
        locate(t, self.points.len() - 1)
    }
}

/// Splits a global parameter over `[0, n]` into (segment, local parameter).
pub(crate) fn locate(t: f64, n: usize) -> (usize, f64) {
    let t = t.clamp(0.0, n as f64);
    let i = (t.floor() as usize).min(n - 1);
    (i, t - i as f64)
}

/// Bézier path of a list of cubic control-point quadruples.
pub(crate) fn cubic_path(pieces: impl IntoIterator<Item = [Point; 4]>) -> BezierPath {
    BezierPath::new(pieces.into_iter().map(|b| Segment::Poly(Bezier { points: b.to_vec() })).collect())
}

impl Curve for Hermite {
    fn domain(&self) -> (f64, f64) {
        (0.0, (self.points.len() - 1) as f64)
    }
    fn eval(&self, t: f64) -> Point {
        let (i, u) = self.locate(t);
        basis::eval(&basis::HERMITE, &self.geometry(i), u)
    }
    fn deriv(&self, t: f64) -> Point {
        let (i, u) = self.locate(t);
        basis::deriv(&basis::HERMITE, &self.geometry(i), u)
    }
    fn to_bezier(&self) -> BezierPath {
        cubic_path((0..self.points.len() - 1).map(|i| self.segment_bezier(i)))
    }
}
