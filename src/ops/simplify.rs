//! Simplify: Douglas–Peucker within a tolerance.

use crate::geom::{Point, Polyline};

/// Removes vertices while every removed vertex stays within `tol` mm of the simplified stroke
/// (Douglas–Peucker: keep the vertex farthest from the chord if it is beyond `tol`, recurse on both
/// halves). End points are kept, so closed strokes stay closed. A `tol` that is not positive is a
/// no-op.
pub fn simplify(path: &Polyline, tol: f64) -> Polyline {
    let n = path.points.len();
    if n <= 2 || tol.is_nan() || tol <= 0.0 {
        return path.clone();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0usize, n - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (path.points[a], path.points[b]);
        let (mut far, mut fd) = (a, -1.0f64);
        for i in a + 1..b {
            let d = seg_dist(path.points[i], pa, pb);
            if d > fd {
                fd = d;
                far = i;
            }
        }
        if fd > tol {
            keep[far] = true;
            stack.push((a, far));
            stack.push((far, b));
        }
    }
    Polyline::new(path.points.iter().zip(&keep).filter(|(_, k)| **k).map(|(p, _)| *p).collect())
}

/// Distance from `p` to the segment `a b`.
pub fn seg_dist(p: Point, a: Point, b: Point) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * t).distance(p)
}
