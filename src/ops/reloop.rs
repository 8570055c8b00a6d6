//! Reloop: choose where a closed stroke starts (and so ends), to shorten the pen-up move into it.

use crate::geom::{Point, Polyline};

/// Rotates every closed stroke so it starts (and ends) at the vertex where the pen-up moves into
/// and out of it are shortest together: from where the pen is when it arrives to the seam, and from
/// the seam to the next stroke's start (as that stroke stands when this one is chosen). Strokes are
/// taken in order from `home`, each seam choice counting its current seam among the candidates, so
/// the total pen-up travel never grows. Open strokes are left alone. The drawn segments are the
/// same; only the seams move.
pub fn reloop(paths: &mut [Polyline], home: Point) {
    let mut pos = home;
    for k in 0..paths.len() {
        let next = paths.get(k + 1).and_then(Polyline::start);
        let p = &mut paths[k];
        if p.is_closed() {
            let n = p.points.len() - 1; // the last point repeats the first
            let cost = |q: Point| q.distance(pos) + next.map_or(0.0, |s| q.distance(s));
            let (best, _) =
                p.points[..n].iter().enumerate().fold((0usize, cost(p.points[0])), |(bi, bc), (i, &q)| {
                    let c = cost(q);
                    if c < bc {
                        (i, c)
                    } else {
                        (bi, bc)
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
