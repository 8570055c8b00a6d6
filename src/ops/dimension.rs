//! Box-counting dimension of a drawing.

use crate::geom::{Drawing, Point};
use std::collections::HashSet;

/// Estimates the box-counting dimension: the slope of `log N(s)` against `log(1/s)`, where `N(s)` is
/// the number of grid boxes of side `s` that the strokes pass through, fitted by least squares.
///
/// Box sizes shrink by `2^¼` from an eighth of the drawing's extent down to its median segment length
/// (finer boxes only see straight segments, coarser ones only the outline). For each size `N(s)` is
/// the smallest count over four grid offsets, which removes most of the bias a grid aligned with the
/// figure's own subdivision would give. Each segment is traced exactly through the boxes it crosses
/// (a grid walk), not sampled. Returns `None` for an empty or degenerate drawing.
pub fn box_counting_dimension(drawing: &Drawing) -> Option<f64> {
    let bounds = drawing.bounds();
    let extent = bounds.width().max(bounds.height());
    if extent.is_nan() || extent <= 0.0 {
        return None;
    }
    let mut lengths: Vec<f64> = drawing
        .paths()
        .flat_map(|p| p.points.windows(2).map(|w| w[0].distance(w[1])))
        .filter(|l| *l > 0.0)
        .collect();
    if lengths.is_empty() {
        return None;
    }
    let mid = lengths.len() / 2;
    let median = *lengths.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    let finest = median.max(extent / 4096.0);
    let mut sizes = Vec::new();
    let mut s = extent / 8.0;
    while s >= finest && sizes.len() < 64 {
        sizes.push(s);
        s /= 2f64.powf(0.25);
    }
    if sizes.len() < 4 {
        return None;
    }
    let pts: Vec<(f64, f64)> = sizes
        .iter()
        .map(|&s| {
            let n = [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.5, 0.5)]
                .iter()
                .map(|&(ox, oy)| count_boxes(drawing, bounds.min - Point::new(ox, oy) * s, s))
                .min()
                .unwrap_or(0);
            ((1.0 / s).ln(), (n.max(1) as f64).ln())
        })
        .collect();
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / m, sy / m);
    let (num, den) =
        pts.iter().fold((0.0, 0.0), |(n, d), p| (n + (p.0 - mx) * (p.1 - my), d + (p.0 - mx).powi(2)));
    (den > 0.0).then(|| num / den)
}

/// Boxes of side `s` (grid anchored at `origin`) that the drawing's segments pass through.
fn count_boxes(drawing: &Drawing, origin: Point, s: f64) -> usize {
    let mut boxes: HashSet<(i64, i64)> = HashSet::new();
    for path in drawing.paths() {
        for w in path.points.windows(2) {
            walk(w[0], w[1], origin, s, &mut boxes);
        }
        if path.points.len() == 1 {
            let p = (path.points[0] - origin) / s;
            boxes.insert((p.x.floor() as i64, p.y.floor() as i64));
        }
    }
    boxes.len()
}

/// Amanatides–Woo grid traversal: every box the segment `a → b` passes through.
fn walk(a: Point, b: Point, origin: Point, s: f64, boxes: &mut HashSet<(i64, i64)>) {
    let (pa, pb) = ((a - origin) / s, (b - origin) / s);
    let (mut x, mut y) = (pa.x.floor() as i64, pa.y.floor() as i64);
    let (ex, ey) = (pb.x.floor() as i64, pb.y.floor() as i64);
    boxes.insert((x, y));
    let d = pb - pa;
    let step_x = if d.x > 0.0 { 1 } else { -1 };
    let step_y = if d.y > 0.0 { 1 } else { -1 };
    let t_delta_x = if d.x != 0.0 { (1.0 / d.x).abs() } else { f64::INFINITY };
    let t_delta_y = if d.y != 0.0 { (1.0 / d.y).abs() } else { f64::INFINITY };
    let next = |p: f64, cell: i64, step: i64, dd: f64| -> f64 {
        if dd == 0.0 {
            return f64::INFINITY;
        }
        let boundary = if step > 0 { (cell + 1) as f64 } else { cell as f64 };
        ((boundary - p) / dd).max(0.0)
    };
    let mut t_max_x = next(pa.x, x, step_x, d.x);
    let mut t_max_y = next(pa.y, y, step_y, d.y);
    let limit = (ex - x).abs() + (ey - y).abs();
    for _ in 0..limit {
        if t_max_x < t_max_y {
            x += step_x;
            t_max_x += t_delta_x;
        } else {
            y += step_y;
            t_max_y += t_delta_y;
        }
        boxes.insert((x, y));
    }
}
