//! Dedupe: overlapping collinear segments drawn once (shared wireframe edges, duplicated SVG strokes).

use crate::geom::{Point, Polyline};

/// Splits the strokes into segments, groups segments lying on the same line (direction and offset
/// within `tol`), unites their intervals along that line, and rebuilds strokes from the union by
/// joining segments that meet exactly. Every point drawn before is drawn after, and no stretch of
/// line is drawn twice.
pub fn dedupe(paths: &[Polyline], tol: f64) -> Vec<Polyline> {
    let tol = if tol > 0.0 { tol } else { 1e-6 };
    let angle_tol = (tol / 1000.0).max(1e-9);
    // Each segment as a directed line: direction angle θ in [0, π), unit direction u, signed offset
    // c of the line from the origin along the normal n, and its interval [lo, hi] along u. The
    // direction is folded so that θ near π counts as θ near 0 (u, n and c flip with it): a nearly
    // horizontal segment is the same line whichever way it runs.
    struct Seg {
        theta: f64,
        u: Point,
        c: f64,
        lo: f64,
        hi: f64,
    }
    let mut all: Vec<Seg> = Vec::new();
    let mut points: Vec<Polyline> = Vec::new();
    for p in paths {
        if p.points.len() == 1 {
            points.push(p.clone());
        }
        for w in p.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let d = b - a;
            let len = d.length();
            if len.is_nan() || len <= tol {
                continue;
            }
            let mut u = d / len;
            let mut theta = u.y.atan2(u.x);
            if theta < 0.0 {
                theta += std::f64::consts::PI;
                u = -u;
            }
            if theta >= std::f64::consts::PI - angle_tol {
                theta -= std::f64::consts::PI;
                u = -u;
            }
            let n = Point::new(-u.y, u.x);
            let (ta, tb) = (u.dot(a), u.dot(b));
            all.push(Seg { theta, u, c: n.dot(a), lo: ta.min(tb), hi: ta.max(tb) });
        }
    }
    // Lines are clusters: runs of segments whose angles differ by at most `angle_tol` from the
    // next, then within those, runs whose offsets differ by at most `tol` (a sweep, so no
    // quantisation boundary can split two segments that lie on one line).
    all.sort_by(|a, b| a.theta.total_cmp(&b.theta));
    let mut segs: Vec<Polyline> = Vec::new();
    let mut i = 0;
    while i < all.len() {
        let mut j = i + 1;
        while j < all.len() && all[j].theta - all[j - 1].theta <= angle_tol {
            j += 1;
        }
        let group = &mut all[i..j];
        group.sort_by(|a, b| a.c.total_cmp(&b.c));
        let mut k = 0;
        while k < group.len() {
            let mut m = k + 1;
            while m < group.len() && group[m].c - group[m - 1].c <= tol {
                m += 1;
            }
            let line = &mut group[k..m];
            let (u, c) = (line[0].u, line[0].c);
            let base = Point::new(-u.y, u.x) * c;
            line.sort_by(|a, b| a.lo.total_cmp(&b.lo));
            let (mut lo, mut hi) = (line[0].lo, line[0].hi);
            for s in &line[1..] {
                if s.lo <= hi + tol {
                    hi = hi.max(s.hi);
                } else {
                    segs.push(Polyline::new(vec![base + u * lo, base + u * hi]));
                    lo = s.lo;
                    hi = s.hi;
                }
            }
            segs.push(Polyline::new(vec![base + u * lo, base + u * hi]));
            k = m;
        }
        i = j;
    }
    let mut out = crate::ops::merge::merge_strokes(segs, tol);
    out.extend(points);
    out
}
