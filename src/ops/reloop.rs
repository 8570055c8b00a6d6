//! Reloop: choose where a closed stroke starts (and so ends), to shorten the pen-up move into it.

use crate::geom::{Point, Polyline};

/// Rotates every closed stroke so it starts (and ends) at its vertex nearest to where the pen is when
/// it arrives, following the strokes in order from `home`. Open strokes are left alone. The drawn
/// segments are the same; only the seam moves.
pub fn reloop(paths: &mut [Polyline], home: Point) {
    let mut pos = home;
    for p in paths.iter_mut() {
        if p.is_closed() {
            let n = p.points.len() - 1; // the last point repeats the first
            let (best, _) =
                p.points[..n].iter().enumerate().fold((0usize, f64::INFINITY), |(bi, bd), (i, q)| {
                    let d = q.distance_squared(pos);
                    if d < bd {
                        (i, d)
                    } else {
                        (bi, bd)
                    }
                });
            if best != 0 {
                p.points.pop();
                p.points.rotate_left(best);
                let first = p.points[0];
                p.points.push(first);
            }
        }
        if let Some(e) = p.end() {
            pos = e;
        }
    }
}
