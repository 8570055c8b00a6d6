//! Stroke ordering: greedy nearest neighbour through a uniform grid of stroke ends, reversing strokes
//! where that shortens the pen-up move.

use crate::geom::{spatial_order, Drawing, Point, PointGrid, Polyline};
use crate::ops::tour::Search;

/// Orders every layer's strokes to shorten pen-up travel, starting from the pen's home (the page
/// origin) and continuing from where the previous layer ended. Layer order is kept: greedy nearest
/// neighbour, then [`crate::ops::tour::improve_with`] (2-opt and Or-opt with a budget of `passes`
/// examinations per stroke, then the default effort of kicks).
pub fn sort_drawing_with(drawing: &mut Drawing, passes: usize) {
    sort_drawing_by(drawing, &Search { passes, ..Search::default() }, |l| l)
}

/// [`sort_drawing_with`] with every setting of the improvement given, minimising `Σ cost(pen-up
/// length)` (the length itself, or for example the plot time of the moves).
pub fn sort_drawing_by(drawing: &mut Drawing, search: &Search, cost: impl Fn(f64) -> f64 + Copy) {
    let mut pos = Point::ZERO;
    for layer in &mut drawing.layers {
        let paths = std::mem::take(&mut layer.paths);
        layer.paths = crate::ops::tour::improve_with(sort_greedy(paths, pos), pos, search, cost);
        if let Some(e) = layer.paths.last().and_then(Polyline::end) {
            pos = e;
        }
    }
}

/// [`sort_drawing_with`] with the default number of improvement passes.
pub fn sort_drawing(drawing: &mut Drawing) {
    sort_drawing_with(drawing, DEFAULT_PASSES);
}

pub use crate::ops::tour::DEFAULT_PASSES;

/// Greedy nearest-neighbour order: from `start`, repeatedly draws the stroke with the nearest end
/// (either end; a stroke taken by its far end is reversed; exact ties are broken by a fixed spatial
/// order, so the result is deterministic). The ends live in a [`PointGrid`], from which a drawn
/// stroke's two ends are removed, so each step costs O(1) expected on spread-out drawings and the
/// whole sort about O(n) after an O(n log n) [`spatial_order`] that keeps the grid's memory accesses
/// local (O(n²) worst case on adversarial clusters).
pub fn sort_greedy(mut paths: Vec<Polyline>, start: Point) -> Vec<Polyline> {
    paths.retain(|p| !p.points.is_empty());
    let n = paths.len();
    if n <= 1 {
        return paths;
    }
    let by_place = spatial_order(&paths.iter().map(|p| p.points[0]).collect::<Vec<_>>());
    let paths = super::arrange(paths, by_place.iter().map(|&i| (i as usize, false)));
    let ends: Vec<Point> =
        paths.iter().flat_map(|p| [p.points[0], *p.points.last().unwrap_or(&p.points[0])]).collect();
    let mut grid = PointGrid::new(ends);
    let mut order: Vec<(usize, bool)> = Vec::with_capacity(n);
    let mut taken = vec![false; n];
    let mut pos = start;
    while let Some((e, _)) = grid.nearest(pos, |_| true) {
        let i = (e / 2) as usize;
        grid.remove(2 * i as u32);
        grid.remove(2 * i as u32 + 1);
        taken[i] = true;
        let reversed = e % 2 == 1;
        order.push((i, reversed));
        pos = grid.point(e ^ 1);
    }
    // Strokes whose ends are not finite are never found: they keep their place at the end.
    order.extend((0..n).filter(|&i| !taken[i]).map(|i| (i, false)));
    super::arrange(paths, order)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_matches_brute_force_order() {
        let mut s = 7u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 100.0
        };
        let paths: Vec<Polyline> =
            (0..300).map(|_| Polyline::new(vec![Point::new(r(), r()), Point::new(r(), r())])).collect();
        let sorted = sort_greedy(paths.clone(), Point::ZERO);
        // Brute-force greedy for comparison.
        let mut left = paths.clone();
        let mut pos = Point::ZERO;
        let mut brute = Vec::new();
        while !left.is_empty() {
            let (mut bi, mut brev, mut bd) = (0, false, f64::INFINITY);
            for (i, p) in left.iter().enumerate() {
                for (rev, e) in [(false, p.points[0]), (true, p.points[1])] {
                    let d = e.distance_squared(pos);
                    if d < bd {
                        (bi, brev, bd) = (i, rev, d);
                    }
                }
            }
            let mut p = left.remove(bi);
            if brev {
                p.reverse();
            }
            pos = p.points[1];
            brute.push(p);
        }
        assert_eq!(sorted, brute);
    }
}
