//! Dedupe: overlapping collinear segments drawn once (shared wireframe edges, duplicated SVG strokes).

use crate::geom::{Point, Polyline};
use std::collections::HashMap;

/// Splits the strokes into segments, groups segments lying on the same line (direction and offset
/// within `tol`), unites their intervals along that line, and rebuilds strokes from the union by
/// joining segments that meet exactly. Every point drawn before is drawn after, and no stretch of
/// line is drawn twice.
pub fn dedupe(paths: &[Polyline], tol: f64) -> Vec<Polyline> {
    let tol = if tol > 0.0 { tol } else { 1e-6 };
    // Key: direction angle in [0, π) and signed offset of the line from the origin, quantised.
    // Per line: (direction, foot point, interval start, interval end).
    type Piece = (Point, Point, f64, f64);
    let mut lines: HashMap<(i64, i64), Vec<Piece>> = HashMap::new();
    let mut points: Vec<Polyline> = Vec::new();
    for p in paths {
        if p.points.len() == 1 {
            points.push(p.clone());
        }
        for w in p.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let d = b - a;
            let len = d.length();
            if len <= tol {
                continue;
            }
            let mut u = d / len;
            if u.y < 0.0 || (u.y == 0.0 && u.x < 0.0) {
                u = -u;
            }
            let n = Point::new(-u.y, u.x);
            let angle = u.y.atan2(u.x);
            let key = ((angle / (tol / 1000.0).max(1e-9)).round() as i64, (n.dot(a) / tol).round() as i64);
            let (ta, tb) = (u.dot(a), u.dot(b));
            lines.entry(key).or_default().push((u, n * n.dot(a), ta.min(tb), ta.max(tb)));
        }
    }
    let mut segs: Vec<Polyline> = Vec::new();
    let mut keys: Vec<_> = lines.keys().copied().collect();
    keys.sort();
    for k in keys {
        let mut v = lines.remove(&k).unwrap_or_default();
        v.sort_by(|a, b| a.2.total_cmp(&b.2));
        let (u, base) = (v[0].0, v[0].1);
        let (mut lo, mut hi) = (v[0].2, v[0].3);
        for s in &v[1..] {
            if s.2 <= hi + tol {
                hi = hi.max(s.3);
            } else {
                segs.push(Polyline::new(vec![base + u * lo, base + u * hi]));
                lo = s.2;
                hi = s.3;
            }
        }
        segs.push(Polyline::new(vec![base + u * lo, base + u * hi]));
    }
    let mut out = crate::ops::merge::merge_strokes(segs, tol);
    out.extend(points);
    out
}
