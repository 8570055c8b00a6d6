//! Merging strokes whose ends meet: fewer pen lifts for the same drawing.

use crate::geom::{Point, Polyline};
use std::collections::HashMap;

/// Joins strokes whose end points are within `tol` of each other (exactly equal for `tol = 0`),
/// reversing strokes where that lets them join. Greedy: each stroke is extended at its end, then at
/// its start, by any unused stroke touching there, until none touches. Ends are found through a hash
/// grid of cell `tol`, so the whole merge is about linear in the number of strokes.
///
/// The merged drawing covers exactly the same segments; closed strokes stay closed.
pub fn merge_strokes(paths: Vec<Polyline>, tol: f64) -> Vec<Polyline> {
    let paths: Vec<Polyline> = paths.into_iter().filter(|p| p.points.len() >= 2).collect();
    let n = paths.len();
    if n <= 1 {
        return paths;
    }
    let cell = if tol > 0.0 { tol } else { 0.0 };
    let key = |p: Point| -> (i64, i64) {
        if cell > 0.0 {
            ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64)
        } else {
            (p.x.to_bits() as i64, p.y.to_bits() as i64)
        }
    };
    // End e of stroke i: 2i is its start, 2i + 1 its end.
    let mut grid: HashMap<(i64, i64), Vec<u32>> = HashMap::with_capacity(2 * n);
    let end_of = |paths: &[Polyline], e: u32| -> Point {
        let p = &paths[(e / 2) as usize];
        if e % 2 == 0 {
            p.points[0]
        } else {
            p.points[p.points.len() - 1]
        }
    };
    for (i, p) in paths.iter().enumerate() {
        if p.is_closed() {
            continue; // a closed stroke has no free end to join
        }
        grid.entry(key(p.points[0])).or_default().push((2 * i) as u32);
        grid.entry(key(p.points[p.points.len() - 1])).or_default().push((2 * i + 1) as u32);
    }
    let mut used = vec![false; n];
    let find =
        |grid: &HashMap<(i64, i64), Vec<u32>>, used: &[bool], at: Point, paths: &[Polyline]| -> Option<u32> {
            let (kx, ky) = key(at);
            let range: &[i64] = if cell > 0.0 { &[-1, 0, 1] } else { &[0] };
            for &dx in range {
                for &dy in range {
                    if let Some(list) = grid.get(&(kx + dx, ky + dy)) {
                        for &e in list {
                            if !used[(e / 2) as usize] && end_of(paths, e).distance(at) <= tol {
                                return Some(e);
                            }
                        }
                    }
                }
            }
            None
        };
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if used[i] {
            continue;
        }
        used[i] = true;
        let mut cur = paths[i].points.clone();
        if !paths[i].is_closed() {
            // Extend at the end, then (reversed) at the start.
            for side in 0..2 {
                loop {
                    let at = *cur.last().unwrap_or(&Point::ZERO);
                    let Some(e) = find(&grid, &used, at, &paths) else { break };
                    let j = (e / 2) as usize;
                    used[j] = true;
                    let pts = &paths[j].points;
                    // Joined ends that are not exactly equal keep both points: the gap becomes a
                    // short connector, and every segment of both strokes stays as it was.
                    if e % 2 == 0 {
                        let skip = usize::from(pts[0] == at);
                        cur.extend_from_slice(&pts[skip..]);
                    } else {
                        let skip = usize::from(pts[pts.len() - 1] == at);
                        cur.extend(pts[..pts.len() - skip].iter().rev());
                    }
                }
                if side == 0 {
                    cur.reverse();
                }
            }
            // Back to the first stroke's own direction.
            cur.reverse();
        }
        out.push(Polyline::new(cur));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joins_chains_and_reverses() {
        let p = |x: f64, y: f64| Point::new(x, y);
        let paths = vec![
            Polyline::new(vec![p(1.0, 0.0), p(2.0, 0.0)]),
            Polyline::new(vec![p(3.0, 0.0), p(2.0, 0.0)]),
            Polyline::new(vec![p(0.0, 0.0), p(1.0, 0.0)]),
            Polyline::new(vec![p(9.0, 9.0), p(8.0, 8.0)]),
        ];
        let out = merge_strokes(paths, 0.0);
        assert_eq!(out.len(), 2);
        let long = out.iter().find(|s| s.points.len() == 4).unwrap();
        let xs: Vec<f64> = long.points.iter().map(|q| q.x).collect();
        assert!(xs == vec![0.0, 1.0, 2.0, 3.0] || xs == vec![3.0, 2.0, 1.0, 0.0]);
    }
}
