//! Clipping strokes to a rectangle (Liang–Barsky per segment).

use crate::geom::{Drawing, Point, Polyline, Rect};

/// Clips every stroke of `drawing` to `rect`, splitting strokes that leave and re-enter it.
/// Returns how many segments were cut or dropped (0 when everything was inside).
pub fn clip_drawing(drawing: &mut Drawing, rect: &Rect) -> usize {
    let mut cut = 0;
    for layer in &mut drawing.layers {
        let mut out = Vec::with_capacity(layer.paths.len());
        for path in layer.paths.drain(..) {
            cut += clip_polyline(&path, rect, &mut out);
        }
        layer.paths = out;
    }
    drawing.prune();
    cut
}

/// The segments of `drawing`'s strokes with an end beyond `rect` (by more than `eps`): what a
/// plotter with that hard-clip area could not draw whole.
///
/// ```
/// use penplot::geom::{Drawing, PageSize, Point, Polyline, Rect};
/// let mut d = Drawing::new(PageSize::new(100.0, 100.0));
/// d.add(1, Polyline::new(vec![Point::new(10.0, 10.0), Point::new(20.0, 10.0), Point::new(200.0, 10.0)]));
/// let r = Rect::from_corners(Point::ZERO, Point::splat(100.0));
/// assert_eq!(penplot::ops::clip::count_outside(&d, &r, 1e-6), 1);
/// ```
pub fn count_outside(drawing: &Drawing, rect: &Rect, eps: f64) -> usize {
    drawing
        .layers
        .iter()
        .flat_map(|l| &l.paths)
        .flat_map(|p| p.points.windows(2))
        .filter(|w| !(rect.contains(w[0], eps) && rect.contains(w[1], eps)))
        .count()
}

/// Clips one stroke to `rect`, pushing the pieces inside to `out`; returns the number of segments that
/// were cut or dropped.
pub fn clip_polyline(path: &Polyline, rect: &Rect, out: &mut Vec<Polyline>) -> usize {
    if path.points.iter().all(|&p| rect.contains(p, 0.0)) {
        out.push(path.clone());
        return 0;
    }
    let mut cut = 0;
    let mut current = Polyline::default();
    for w in path.points.windows(2) {
        match clip_segment(w[0], w[1], rect) {
            Some((a, b, whole)) => {
                if !whole {
                    cut += 1;
                }
                if current.end() != Some(a) {
                    if current.points.len() >= 2 {
                        out.push(std::mem::take(&mut current));
                    }
                    current = Polyline::new(vec![a]);
                }
                current.push_dedup(b);
            }
            None => {
                cut += 1;
                if current.points.len() >= 2 {
                    out.push(std::mem::take(&mut current));
                }
                current = Polyline::default();
            }
        }
    }
    if current.points.len() >= 2 {
        out.push(current);
    }
    cut
}

/// Liang–Barsky: the part of segment `a → b` inside `r`, and whether that is the whole segment.
pub fn clip_segment(a: Point, b: Point, r: &Rect) -> Option<(Point, Point, bool)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-d.x, a.x - r.min.x), (d.x, r.max.x - a.x), (-d.y, a.y - r.min.y), (d.y, r.max.y - a.y)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let pa = if t0 > 0.0 { a + d * t0 } else { a };
    let pb = if t1 < 1.0 { a + d * t1 } else { b };
    Some((pa, pb, t0 == 0.0 && t1 == 1.0))
}

/// Clips strokes to the region bounded by `rings` under `rule` (any polygons, holes included):
/// each segment is cut where it crosses an edge, and the pieces whose midpoints lie inside are kept
/// (`inside = false` keeps the outside instead).
pub fn clip_to_polygon(
    paths: &[Polyline],
    rings: &[Polyline],
    rule: crate::ops::hatch::FillRule,
    inside: bool,
) -> Vec<Polyline> {
    let edges: Vec<(Point, Point)> = rings
        .iter()
        .flat_map(|r| {
            let n = r.points.len();
            (0..n).map(move |i| (r.points[i], r.points[(i + 1) % n]))
        })
        .filter(|(a, b)| a != b)
        .collect();
    let mut out = Vec::new();
    for path in paths {
        let mut cur: Vec<Point> = Vec::new();
        for w in path.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let d = b - a;
            let mut ts: Vec<f64> = vec![0.0, 1.0];
            for &(p, q) in &edges {
                let e = q - p;
                let den = d.perp_dot(e);
                if den.abs() < 1e-300 {
                    continue;
                }
                let t = (p - a).perp_dot(e) / den;
                let u = (p - a).perp_dot(d) / den;
                if t > 0.0 && t < 1.0 && (0.0..=1.0).contains(&u) {
                    ts.push(t);
                }
            }
            ts.sort_by(|x, y| x.total_cmp(y));
            for tw in ts.windows(2) {
                if tw[1] - tw[0] <= 1e-15 {
                    continue;
                }
                let (p0, p1) = (a + d * tw[0], a + d * tw[1]);
                let keep = crate::ops::hatch::inside(rings, (p0 + p1) * 0.5, rule) == inside;
                if keep {
                    if cur.last() != Some(&p0) {
                        if cur.len() >= 2 {
                            out.push(Polyline::new(std::mem::take(&mut cur)));
                        }
                        cur = vec![p0];
                    }
                    cur.push(p1);
                } else if cur.len() >= 2 {
                    out.push(Polyline::new(std::mem::take(&mut cur)));
                } else {
                    cur.clear();
                }
            }
        }
        if cur.len() >= 2 {
            out.push(Polyline::new(cur));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_and_splits() {
        let r = Rect::from_corners(Point::ZERO, Point::new(10.0, 10.0));
        let path = Polyline::new(vec![
            Point::new(-5.0, 5.0),
            Point::new(5.0, 5.0),
            Point::new(5.0, 15.0),
            Point::new(8.0, 15.0),
            Point::new(8.0, 5.0),
        ]);
        let mut out = Vec::new();
        let cut = clip_polyline(&path, &r, &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].points, vec![Point::new(0.0, 5.0), Point::new(5.0, 5.0), Point::new(5.0, 10.0)]);
        assert_eq!(out[1].points, vec![Point::new(8.0, 10.0), Point::new(8.0, 5.0)]);
        assert_eq!(cut, 4);
        for p in out.iter().flat_map(|p| &p.points) {
            assert!(r.contains(*p, 1e-12));
        }
    }
}
