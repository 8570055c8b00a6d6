//! Occlusion: strokes hidden where a filled shape painted above them covers them, as a browser
//! shows a drawing whose shapes overlap (SVG's painter's model, `--occlude`).

use crate::error::{Error, Result};
use crate::geom::{Point, Polyline, Rect};
use crate::ops::region::{clip_to_region_into, Keep, Region};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The default work budget of [`occlude`]: segment–edge and point tests, about ten seconds of work.
pub const DEFAULT_BUDGET: u64 = 2_000_000_000;

/// Hides the parts of strokes that fills painted above them cover: the painter's algorithm, done
/// exactly on polylines.
///
/// `lines` are `(order, stroke)`, `fills` are `(order, region)`: both by their position in paint
/// order (higher is painted later, so on top). A stroke at order `i` keeps only what lies outside
/// every fill of order greater than `i` — a fill at the same order is its own shape's, painted
/// under its stroke, and does not hide it. Each stroke is clipped by the fills above it one at a
/// time with [`clip_to_region_into`] (keep = outside), which is exact (see
/// [`crate::ops::region`]); the union of the fills above is never built, and a stroke stops being
/// examined once nothing of it is left. A uniform grid over the fills' bounding boxes gives each
/// stroke only the fills that can touch it, so the work grows with the overlaps, not with the
/// product of the counts; strokes are independent and are examined in parallel.
///
/// Returns, for each input stroke in order, its visible pieces. The work (segment–edge and point
/// tests) is bounded by `budget`: past it, a one-line error rather than a long wait.
///
/// ```
/// use penplot::geom::{Point, Polyline, Rect};
/// use penplot::ops::occlude::occlude;
/// use penplot::ops::region::Region;
/// let line = Polyline::new(vec![Point::new(0.0, 5.0), Point::new(20.0, 5.0)]);
/// let square = Region::rect(Rect::from_corners(Point::new(5.0, 0.0), Point::new(10.0, 10.0)));
/// // The square painted after the line (order 1 > 0) hides 5 mm of it.
/// let seen = occlude(&[(0, line.clone())], &[(1, square.clone())], 1_000_000).unwrap();
/// let len: f64 = seen[0].iter().map(|p| p.length()).sum();
/// assert!((len - 15.0).abs() < 1e-12);
/// // Painted before it (order 0 < 1), it hides nothing.
/// let seen = occlude(&[(1, line)], &[(0, square)], 1_000_000).unwrap();
/// assert_eq!(seen[0].len(), 1);
/// ```
pub fn occlude(
    lines: &[(usize, Polyline)],
    fills: &[(usize, Region)],
    budget: u64,
) -> Result<Vec<Vec<Polyline>>> {
    if fills.is_empty() {
        return Ok(lines.iter().map(|(_, p)| vec![p.clone()]).collect());
    }
    let mut world = Rect::EMPTY;
    for (_, p) in lines {
        world = world.union(&p.bounds());
    }
    let boxes: Vec<Rect> = fills.iter().map(|(_, r)| r.bounds().unwrap_or(world)).collect();
    let grid = BoxGrid::new(&boxes);
    let work = AtomicU64::new(0);
    let over = std::sync::atomic::AtomicBool::new(false);
    let result: Vec<Vec<Polyline>> = lines
        .par_iter()
        .map(|(order, path)| {
            if over.load(Ordering::Relaxed) {
                return Vec::new();
            }
            let bb = path.bounds();
            let mut pieces = vec![path.clone()];
            let mut next = Vec::new();
            let mut w = 0usize;
            // The fills above, as the grid gives them; the stroke is clipped by each in turn, and
            // the search ends as soon as nothing of it is left.
            let visited = grid.query(
                &bb,
                &boxes,
                |i| fills[i as usize].0 > *order,
                |i| {
                    let (_, region) = &fills[i as usize];
                    next.clear();
                    for p in pieces.drain(..) {
                        if overlaps(&boxes[i as usize], &p.bounds()) {
                            w += clip_to_region_into(&p, region, Keep::Outside, &mut next);
                        } else {
                            next.push(p);
                        }
                    }
                    std::mem::swap(&mut pieces, &mut next);
                    !pieces.is_empty()
                },
            );
            let w = (w + visited) as u64;
            if work.fetch_add(w, Ordering::Relaxed) + w > budget {
                over.store(true, Ordering::Relaxed);
                return Vec::new();
            }
            pieces
        })
        .collect();
    if over.load(Ordering::Relaxed) {
        return Err(Error::input(format!(
            "occlusion needs more than {budget} edge tests ({} fills over {} strokes): draw without --occlude, or simplify the drawing",
            fills.len(),
            lines.len()
        )));
    }
    Ok(result)
}

fn overlaps(a: &Rect, b: &Rect) -> bool {
    a.min.x <= b.max.x && b.min.x <= a.max.x && a.min.y <= b.max.y && b.min.y <= a.max.y
}

/// A uniform grid over rectangles: each listed in the cells its rectangle covers.
struct BoxGrid {
    origin: Point,
    cell: Point,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    ids: Vec<u32>,
}

impl BoxGrid {
    fn new(boxes: &[Rect]) -> BoxGrid {
        let mut all = Rect::EMPTY;
        for b in boxes.iter().filter(|b| !b.is_empty() && b.min.is_finite() && b.max.is_finite()) {
            all = all.union(b);
        }
        let n = boxes.len().max(1);
        let (w, h) = (all.width().max(1e-9), all.height().max(1e-9));
        let cells = (n as f64).clamp(64.0, (1 << 18) as f64);
        let mut nx = ((cells * w / h).sqrt().ceil() as usize).clamp(1, 2048);
        let mut ny = ((cells / nx as f64).ceil() as usize).clamp(1, 2048);
        let origin = if all.is_empty() { Point::ZERO } else { all.min };
        loop {
            let cell = Point::new(w / nx as f64, h / ny as f64);
            let g = BoxGrid { origin, cell, nx, ny, start: Vec::new(), ids: Vec::new() };
            let spans: Vec<Option<(usize, usize, usize, usize)>> = boxes.iter().map(|b| g.span(b)).collect();
            let entries: usize =
                spans.iter().flatten().map(|&(x0, x1, y0, y1)| (x1 - x0 + 1) * (y1 - y0 + 1)).sum();
            if entries > 16 * n + 1024 && nx * ny > 1 {
                nx = (nx / 2).max(1);
                ny = (ny / 2).max(1);
                continue;
            }
            let (start, ids) = crate::geom::cell_lists(nx, ny, spans.iter().copied());
            return BoxGrid { start, ids, ..g };
        }
    }

    fn span(&self, b: &Rect) -> Option<(usize, usize, usize, usize)> {
        if b.is_empty() || !b.min.is_finite() || !b.max.is_finite() {
            return None;
        }
        let cx = |x: f64| (((x - self.origin.x) / self.cell.x).floor().max(0.0) as usize).min(self.nx - 1);
        let cy = |y: f64| (((y - self.origin.y) / self.cell.y).floor().max(0.0) as usize).min(self.ny - 1);
        Some((cx(b.min.x), cx(b.max.x), cy(b.min.y), cy(b.max.y)))
    }

    /// Calls `each` with the rectangles of `boxes` (those the grid was built from) that overlap `q`
    /// and pass `keep`, each once, until it returns `false`: a rectangle listed in several cells is
    /// reported only from the cell that holds the lower corner of its overlap with `q`. Returns
    /// how many listings were looked at.
    fn query(
        &self,
        q: &Rect,
        boxes: &[Rect],
        keep: impl Fn(u32) -> bool,
        mut each: impl FnMut(u32) -> bool,
    ) -> usize {
        let Some((x0, x1, y0, y1)) = self.span(q) else { return 0 };
        let mut visited = 0;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let k = y * self.nx + x;
                let ids = &self.ids[self.start[k] as usize..self.start[k + 1] as usize];
                visited += ids.len();
                for &i in ids {
                    if !keep(i) {
                        continue;
                    }
                    let b = &boxes[i as usize];
                    if !overlaps(b, q) {
                        continue;
                    }
                    let corner = b.min.max(q.min);
                    if self.cell_of(corner) == (x, y) && !each(i) {
                        return visited;
                    }
                }
            }
        }
        visited
    }

    fn cell_of(&self, p: Point) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) / self.cell.x).floor().max(0.0) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) / self.cell.y).floor().max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_stops_the_work_with_one_line() {
        let line = Polyline::new((0..1000).map(|i| Point::new(i as f64 * 0.01, (i % 2) as f64)).collect());
        let sq = Region::rect(Rect::from_corners(Point::new(-1.0, -1.0), Point::new(20.0, 2.0)));
        let fills: Vec<(usize, Region)> = (1..50).map(|k| (k, sq.clone())).collect();
        // The first square hides it all: cheap.
        assert!(occlude(&[(0, line.clone())], &fills, 100_000).unwrap()[0].is_empty());
        let e = occlude(&[(0, line)], &fills, 10).unwrap_err();
        assert!(
            e.message.starts_with("occlusion needs more than 10 edge tests") && !e.message.contains('\n')
        );
    }
}
