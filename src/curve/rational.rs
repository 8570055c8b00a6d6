//! Rational Bézier curves: Bézier form in homogeneous coordinates, which represents conics exactly.

use super::{check_count, check_points};
use crate::geom::Point;
use glam::DVec3;

/// A rational Bézier curve `R(t) = Σ wᵢ·Pᵢ·Bᵢⁿ(t) / Σ wᵢ·Bᵢⁿ(t)`, `t ∈ [0, 1]`, with positive weights.
///
/// With positive weights the curve lies in the convex hull of its control points, which the flattener's
/// deviation bound relies on. A quadratic with end weights 1 and middle weight `w` is a conic: an
/// ellipse arc for `w < 1`, a parabola for `w = 1`, a hyperbola for `w > 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct RationalBezier {
    /// Control points `P0 … Pn`.
    pub points: Vec<Point>,
    /// Weights `w0 … wn`, all positive.
    pub weights: Vec<f64>,
}

impl RationalBezier {
    /// A checked rational Bézier: as many weights as points, every weight finite and positive.
    pub fn new(points: Vec<Point>, weights: Vec<f64>) -> Result<RationalBezier, String> {
        check_count(&points, 2, "a rational Bézier curve")?;
        check_points(&points, "a rational Bézier curve")?;
        if weights.len() != points.len() {
            return Err(format!(
                "{} weights for {} points: give one weight per point",
                weights.len(),
                points.len()
            ));
        }
        if let Some(i) = weights.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(format!("weight {} is {}: weights must be positive numbers", i + 1, weights[i]));
        }
        Ok(RationalBezier { points, weights })
    }

    /// The conic from `p0` to `p2` with middle control point `p1` and middle weight `w` (> 0):
    /// ellipse arc for `w < 1`, parabola for `w = 1`, hyperbola for `w > 1`.
    pub fn conic(p0: Point, p1: Point, p2: Point, w: f64) -> RationalBezier {
        RationalBezier { points: vec![p0, p1, p2], weights: vec![1.0, w, 1.0] }
    }

    /// The exact arc of the unit-free circle of `radius` about `center` from angle `start` over
    /// `sweep` (radians, positive clockwise on the page), as conic pieces of at most 90°.
    ///
    /// Each piece over an angle `2φ` has its middle control point at the intersection of the end
    /// tangents, at distance `r / cos φ` from the centre, and middle weight `cos φ`.
    pub fn circle_arc(center: Point, radius: f64, start: f64, sweep: f64) -> Vec<RationalBezier> {
        let pieces = ((sweep.abs() / std::f64::consts::FRAC_PI_2) - 1e-9).ceil().max(1.0) as usize;
        let step = sweep / pieces as f64;
        let half = step / 2.0;
        let w = half.cos();
        (0..pieces)
            .map(|i| {
                let a0 = start + step * i as f64;
                let a1 = a0 + step;
                let am = a0 + half;
                let on = |a: f64| center + Point::new(a.cos(), a.sin()) * radius;
                let mid = center + Point::new(am.cos(), am.sin()) * (radius / w);
                RationalBezier::conic(on(a0), mid, on(a1), w)
            })
            .collect()
    }

    /// The degree `n`.
    pub fn degree(&self) -> usize {
        self.points.len() - 1
    }

    /// Control points in homogeneous form `(w·x, w·y, w)`.
    pub fn homogeneous(&self) -> Vec<DVec3> {
        self.points.iter().zip(&self.weights).map(|(p, &w)| DVec3::new(p.x * w, p.y * w, w)).collect()
    }

    /// Evaluates by de Casteljau's algorithm in homogeneous coordinates, then projects.
    pub fn eval(&self, t: f64) -> Point {
        let h = de_casteljau3(&self.homogeneous(), t);
        Point::new(h.x / h.z, h.y / h.z)
    }

    /// The derivative by the quotient rule: `R' = (N' − R·W') / W` for `R = N / W`.
    pub fn deriv(&self, t: f64) -> Point {
        let h = self.homogeneous();
        let n = self.degree() as f64;
        let v = de_casteljau3(&h, t);
        let dh: Vec<DVec3> = h.windows(2).map(|w| (w[1] - w[0]) * n).collect();
        let d = de_casteljau3(&dh, t);
        let r = Point::new(v.x / v.z, v.y / v.z);
        (Point::new(d.x, d.y) - r * d.z) / v.z
    }

    /// Splits at `t` in homogeneous coordinates (exact: the pieces trace the same curve).
    pub fn split(&self, t: f64) -> (RationalBezier, RationalBezier) {
        let (l, r) = split3(&self.homogeneous(), t);
        (from_homogeneous(&l), from_homogeneous(&r))
    }
}

/// Builds a rational Bézier from homogeneous control points.
pub(crate) fn from_homogeneous(h: &[DVec3]) -> RationalBezier {
    RationalBezier {
        points: h.iter().map(|v| Point::new(v.x / v.z, v.y / v.z)).collect(),
        weights: h.iter().map(|v| v.z).collect(),
    }
}

/// De Casteljau evaluation of homogeneous control points.
pub(crate) fn de_casteljau3(points: &[DVec3], t: f64) -> DVec3 {
    // On the stack up to degree 15 (flattening evaluates curves millions of times).
    let mut w = Scratch::new(points.len(), DVec3::ZERO);
    let w = w.get();
    w.copy_from_slice(points);
    for level in (1..w.len()).rev() {
        for i in 0..level {
            w[i] = w[i].lerp(w[i + 1], t);
        }
    }
    w.first().copied().unwrap_or(DVec3::ZERO)
}

/// Control points handled on the stack (degree 15); longer ones go to the heap.
const STACK: usize = 16;

/// A scratch buffer of `n` values: on the stack when `n ≤ STACK`.
pub(crate) enum Scratch<T: Copy> {
    Stack([T; STACK], usize),
    Heap(Vec<T>),
}

impl<T: Copy> Scratch<T> {
    /// A buffer of `n` copies of `fill`.
    pub(crate) fn new(n: usize, fill: T) -> Scratch<T> {
        if n <= STACK {
            Scratch::Stack([fill; STACK], n)
        } else {
            Scratch::Heap(vec![fill; n])
        }
    }
    /// The `n` values.
    pub(crate) fn get(&mut self) -> &mut [T] {
        match self {
            Scratch::Stack(a, n) => &mut a[..*n],
            Scratch::Heap(v) => v,
        }
    }
}

/// De Casteljau split of homogeneous control points at `t`.
pub(crate) fn split3(points: &[DVec3], t: f64) -> (Vec<DVec3>, Vec<DVec3>) {
    let n = points.len();
    let mut work = points.to_vec();
    let mut left = Vec::with_capacity(n);
    let mut right = vec![DVec3::ZERO; n];
    for level in 0..n {
        left.push(work[0]);
        right[n - 1 - level] = work[n - 1 - level];
        for i in 0..n - 1 - level {
            work[i] = work[i].lerp(work[i + 1], t);
        }
    }
    (left, right)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_arc_is_exact() {
        let c = Point::new(3.0, -2.0);
        for piece in RationalBezier::circle_arc(c, 5.0, 0.3, 5.0) {
            for i in 0..=50 {
                let p = piece.eval(i as f64 / 50.0);
                assert!(((p - c).length() - 5.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn conic_kinds_by_middle_weight() {
        // Parabola y = x² through (-1,1), (1,1) with middle control point (0,-1).
        let par =
            RationalBezier::conic(Point::new(-1.0, 1.0), Point::new(0.0, -1.0), Point::new(1.0, 1.0), 1.0);
        for i in 0..=20 {
            let p = par.eval(i as f64 / 20.0);
            assert!((p.y - p.x * p.x).abs() < 1e-12);
        }
        // Hyperbola x·y = 1 from (1,1)… with weight > 1: the branch through (1/2, 2) and (2, 1/2);
        // tangents meet at (0.5·…); check the implicit equation instead of coordinates.
        let a = Point::new(0.5, 2.0);
        let b = Point::new(2.0, 0.5);
        // Tangent of x·y = 1 at (x0, y0): y0·x + x0·y = 2. Intersect the two tangents.
        let m = Point::new(0.8, 0.8);
        // For the hyperbola the shoulder point (1,1) is R(1/2) = (a + b + 2w·m) / (2 + 2w).
        let w = ((a + b) * 0.5 - Point::new(1.0, 1.0)).x / (Point::new(1.0, 1.0) - m).x;
        assert!(w > 1.0);
        let hyp = RationalBezier::conic(a, m, b, w);
        for i in 0..=20 {
            let p = hyp.eval(i as f64 / 20.0);
            assert!((p.x * p.y - 1.0).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let r = RationalBezier::new(
            vec![Point::new(0.0, 0.0), Point::new(2.0, 3.0), Point::new(4.0, -1.0), Point::new(5.0, 2.0)],
            vec![1.0, 3.0, 0.5, 2.0],
        )
        .unwrap();
        for i in 1..10 {
            let t = i as f64 / 10.0;
            let h = 1e-6;
            let fd = (r.eval(t + h) - r.eval(t - h)) / (2.0 * h);
            assert!((fd - r.deriv(t)).length() < 1e-6);
        }
        assert!(RationalBezier::new(vec![Point::ZERO, Point::ONE], vec![1.0, 0.0]).is_err());
    }
}
