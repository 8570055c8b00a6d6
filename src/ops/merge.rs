//! Merging strokes whose ends meet: fewer pen lifts for the same drawing.

use crate::geom::{spatial_order, Point, PointGrid, Polyline};

/// Joins strokes whose end points are within `tol` of each other (exactly equal for `tol = 0`),
/// reversing strokes where that lets them join; the merged strokes keep the file order of the strokes
/// they grew from. Greedy, in [`spatial_order`]: each stroke is extended at its end, then at
/// its start, by the nearest unused stroke end within `tol`, until none is left there. Free ends are
/// kept in a [`PointGrid`], from which a stroke's ends are removed once it is used, so each lookup
/// costs O(1) expected and the whole merge is about linear in the number of strokes.
///
/// The merged drawing covers exactly the same segments; closed strokes stay closed.
pub fn merge_strokes(paths: Vec<Polyline>, tol: f64) -> Vec<Polyline> {
    let paths: Vec<Polyline> = paths.into_iter().filter(|p| p.points.len() >= 2).collect();
    let n = paths.len();
    if n <= 1 {
        return paths;
    }
    let tol = if tol > 0.0 { tol } else { 0.0 };
    // Work in spatial order (so the grid's memory is visited locally), remembering file order.
    let by_place = spatial_order(&paths.iter().map(|p| p.points[0]).collect::<Vec<_>>());
    let paths = super::arrange(paths, by_place.iter().map(|&i| (i as usize, false)));
    // End e of stroke i: 2i is its start, 2i + 1 its end.
    let ends: Vec<Point> = paths.iter().flat_map(|p| [p.points[0], p.points[p.points.len() - 1]]).collect();
    let mut grid = PointGrid::new(ends);
    let take = |grid: &mut PointGrid, i: usize| {
        grid.remove(2 * i as u32);
        grid.remove(2 * i as u32 + 1);
    };
    for (i, p) in paths.iter().enumerate() {
        if p.is_closed() {
            take(&mut grid, i); // a closed stroke has no free end to join
        }
    }
    let mut used = vec![false; n];
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if used[i] {
            continue;
        }
        used[i] = true;
        take(&mut grid, i);
        let mut cur = paths[i].points.clone();
        if !paths[i].is_closed() {
            // Extend at the end, then (reversed) at the start.
            for side in 0..2 {
                loop {
                    let at = *cur.last().unwrap_or(&Point::ZERO);
                    let Some((e, _)) = grid.nearest_within(at, tol, |_| true) else { break };
                    let j = (e / 2) as usize;
                    used[j] = true;
                    take(&mut grid, j);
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
        out.push((by_place[i], Polyline::new(cur)));
    }
    // Each merged stroke takes the file position of the stroke it grew from.
    out.sort_unstable_by_key(|o| o.0);
    out.into_iter().map(|o| o.1).collect()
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
