//! Stroke ordering: greedy nearest neighbour through a uniform grid of stroke ends, reversing strokes
//! where that shortens the pen-up move.

use crate::geom::{Drawing, Point, Polyline, Rect};

/// Orders every layer's strokes to shorten pen-up travel, starting from the pen's home (the page
/// origin) and continuing from where the previous layer ended. Layer order is kept: greedy nearest
/// neighbour, then [`crate::ops::tour::improve`] (2-opt and Or-opt) for up to `passes` passes.
pub fn sort_drawing_with(drawing: &mut Drawing, passes: usize) {
    sort_drawing_by(drawing, passes, |l| l)
}

/// [`sort_drawing_with`] minimising `Σ cost(pen-up length)` (for example the plot time of the moves).
pub fn sort_drawing_by(drawing: &mut Drawing, passes: usize, cost: impl Fn(f64) -> f64 + Copy) {
    let mut pos = Point::ZERO;
    for layer in &mut drawing.layers {
        let paths = std::mem::take(&mut layer.paths);
        layer.paths = improve_windows(sort_greedy(paths, pos), pos, passes, cost);
        if let Some(e) = layer.paths.last().and_then(Polyline::end) {
            pos = e;
        }
    }
}

/// Strokes per improvement window on large drawings.
pub const WINDOW: usize = usize::MAX;

/// Runs [`crate::ops::tour::improve_by`] on the whole tour when it is small, else on consecutive
/// windows of [`WINDOW`] strokes of the greedy tour (which is spatially coherent), twice, the second
/// time with the windows shifted by half, so moves across the first round's boundaries are found too.
/// Each window's moves cost at most its own length, so the whole improvement is linear in the number
/// of strokes instead of quadratic.
fn improve_windows(
    mut paths: Vec<Polyline>,
    home: Point,
    passes: usize,
    cost: impl Fn(f64) -> f64 + Copy,
) -> Vec<Polyline> {
    let n = paths.len();
    if n <= WINDOW.saturating_mul(2) {
        return crate::ops::tour::improve_by(paths, home, passes, cost);
    }
    for offset in [0, WINDOW / 2] {
        // Window boundaries: offset, offset + WINDOW, … (the first window may be shorter).
        let mut start = 0;
        while start < n {
            let end = if start == 0 && offset > 0 { offset } else { start + WINDOW }.min(n);
            let from = if start == 0 { home } else { paths[start - 1].end().unwrap_or(home) };
            let window: Vec<Polyline> = paths[start..end].to_vec();
            let better = crate::ops::tour::improve_by(window, from, passes, cost);
            for (k, p) in better.into_iter().enumerate() {
                paths[start + k] = p;
            }
            start = end;
        }
    }
    paths
}

/// [`sort_drawing_with`] with the default number of improvement passes.
pub fn sort_drawing(drawing: &mut Drawing) {
    sort_drawing_with(drawing, DEFAULT_PASSES);
}

/// Improvement passes by default (passes stop early once no move improves).
pub const DEFAULT_PASSES: usize = 30;

/// Greedy nearest-neighbour order: from `start`, repeatedly draws the stroke with the nearest end
/// (either end; a stroke taken by its far end is reversed). Ends are kept in a uniform grid of about
/// one end per cell and searched ring by ring, so each step costs about O(1) on spread-out drawings and
/// the whole sort about O(n) expected (O(n²) worst case on adversarial clusters).
pub fn sort_greedy(mut paths: Vec<Polyline>, start: Point) -> Vec<Polyline> {
    paths.retain(|p| !p.points.is_empty());
    let n = paths.len();
    if n <= 1 {
        return paths;
    }
    let mut bounds = Rect::EMPTY;
    for p in &paths {
        bounds.include(p.points[0]);
        bounds.include(*p.points.last().unwrap_or(&p.points[0]));
    }
    let (w, h) = (bounds.width().max(1e-9), bounds.height().max(1e-9));
    // The grid of remaining ends; rebuilt coarser whenever three quarters of its ends are used, so
    // the ring search does not wade through empty cells late in the sort.
    let build = |count: usize, used: &[bool]| -> (usize, Vec<Vec<u32>>) {
        let side = ((count as f64).sqrt().ceil() as usize).clamp(1, 2048);
        let mut grid: Vec<Vec<u32>> = vec![Vec::new(); side * side];
        for (i, p) in paths.iter().enumerate() {
            if used.get(i).copied().unwrap_or(false) {
                continue;
            }
            for (k, q) in [(0u32, p.points[0]), (1u32, *p.points.last().unwrap_or(&p.points[0]))] {
                let cx = (((q.x - bounds.min.x) / w * side as f64) as usize).min(side - 1);
                let cy = (((q.y - bounds.min.y) / h * side as f64) as usize).min(side - 1);
                grid[cy * side + cx].push(2 * i as u32 + k);
            }
        }
        (side, grid)
    };
    let (mut side, mut grid) = build(n, &[]);
    let mut built_for = n;
    let end_point = |paths: &[Polyline], e: u32| -> Point {
        let p = &paths[(e / 2) as usize];
        if e % 2 == 0 {
            p.points[0]
        } else {
            *p.points.last().unwrap_or(&p.points[0])
        }
    };
    let mut used = vec![false; n];
    let mut order: Vec<(usize, bool)> = Vec::with_capacity(n);
    let mut pos = start;
    for step in 0..n {
        let remaining = n - step;
        if remaining * 4 <= built_for && side > 1 {
            (side, grid) = build(remaining, &used);
            built_for = remaining;
        }
        let cell_min = (w / side as f64).min(h / side as f64);
        let cell_of = |p: Point| -> (usize, usize) {
            let cx = (((p.x - bounds.min.x) / w * side as f64) as usize).min(side - 1);
            let cy = (((p.y - bounds.min.y) / h * side as f64) as usize).min(side - 1);
            (cx, cy)
        };
        let (cx, cy) = cell_of(pos.clamp(bounds.min, bounds.max));
        let mut best: Option<(f64, u32)> = None;
        let mut r = 0usize;
        loop {
            let x0 = cx.saturating_sub(r);
            let x1 = (cx + r).min(side - 1);
            let y0 = cy.saturating_sub(r);
            let y1 = (cy + r).min(side - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    if r > 0 && x != x0 && x != x1 && y != y0 && y != y1 {
                        continue; // interior already searched
                    }
                    let cell = &mut grid[y * side + x];
                    cell.retain(|&e| !used[(e / 2) as usize]);
                    for &e in cell.iter() {
                        let d = end_point(&paths, e).distance_squared(pos);
                        if best.is_none_or(|(bd, be)| d < bd || (d == bd && e < be)) {
                            best = Some((d, e));
                        }
                    }
                }
            }
            // Everything within r cells is searched; a nearer end could lie only beyond that ring.
            // (pos lies in or beyond the centre cell, so the gap to the ring's outside is ≥ r cells).
            let reach = r as f64 * cell_min;
            if let Some((bd, _)) = best {
                if bd.sqrt() <= reach {
                    break;
                }
            }
            if x0 == 0 && y0 == 0 && x1 == side - 1 && y1 == side - 1 {
                break;
            }
            r += 1;
        }
        let Some((_, e)) = best else { break };
        let i = (e / 2) as usize;
        used[i] = true;
        let reversed = e % 2 == 1;
        order.push((i, reversed));
        let p = &paths[i];
        pos = if reversed { p.points[0] } else { *p.points.last().unwrap_or(&p.points[0]) };
    }
    let mut slots: Vec<Option<Polyline>> = paths.into_iter().map(Some).collect();
    order
        .into_iter()
        .filter_map(|(i, rev)| {
            let mut p = slots[i].take()?;
            if rev {
                p.reverse();
            }
            Some(p)
        })
        .collect()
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
