//! A uniform grid over a fixed set of points, for nearest-point queries while points are taken away.
//!
//! Stroke ordering, tour improvement and merging all ask the same question — "which remaining stroke
//! end is nearest to here?" — so they share this one index. The points are stored by cell in one
//! compressed array (coordinates inline, cell `c` holding `slots[start[c]..start[c] + len[c]]`), so a
//! query touches a few contiguous cache lines instead of chasing one heap allocation per cell or per
//! stroke. Removal swaps the point with its cell's last live one, so cells only ever hold live points
//! and removal costs O(1). Cells are square, sized for about one point each; when three quarters of
//! the points are gone the grid is rebuilt coarser (O(live) each time, O(n) in all), so late queries
//! do not wade through empty cells.
//!
//! Queries search square rings of cells around the query point outwards. After ring `r` every point
//! within `r` cell sides of the query has been seen (the query lies in, or is clamped into, the centre
//! cell, and any unsearched cell is at least `r` sides away), so the search stops as soon as the best
//! distance found is at most that reach. On points spread over a page a query costs O(1) expected.

use super::{Point, Rect};

/// Points `0..n` in a uniform grid for nearest-point queries while points are taken away. The
/// points are stored by cell in one compressed array, removal is O(1), the grid is rebuilt coarser
/// when three quarters of the points are gone, and queries search square rings of cells outwards
/// until every unsearched cell is farther than the best point found (O(1) expected on points spread
/// over a page).
#[derive(Clone, Debug)]
pub struct PointGrid {
    points: Vec<Point>,
    bounds: Rect,
    cell: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    len: Vec<u32>,
    slot_id: Vec<u32>,
    slot_pt: Vec<Point>,
    /// Slot of each id, `u32::MAX` once removed.
    slot_of: Vec<u32>,
    live: usize,
    built_for: usize,
}

const GONE: u32 = u32::MAX;
/// Side of the square tiles cells are stored in.
const TILE: usize = 8;

impl PointGrid {
    /// A grid holding every point of `points` (ids are their indices). Non-finite points are never
    /// found.
    pub fn new(points: Vec<Point>) -> PointGrid {
        let mut bounds = Rect::EMPTY;
        for &p in &points {
            if p.is_finite() {
                bounds.include(p);
            }
        }
        let n = points.len();
        let mut g = PointGrid {
            slot_of: points.iter().map(|p| if p.is_finite() { 0 } else { GONE }).collect(),
            points,
            bounds,
            cell: 1.0,
            nx: 1,
            ny: 1,
            start: Vec::new(),
            len: Vec::new(),
            slot_id: Vec::new(),
            slot_pt: Vec::new(),
            live: 0,
            built_for: n,
        };
        g.live = g.slot_of.iter().filter(|&&s| s != GONE).count();
        g.rebuild();
        g
    }

    /// Number of points not yet removed.
    pub fn live(&self) -> usize {
        self.live
    }

    /// The point with id `id` (removed or not).
    pub fn point(&self, id: u32) -> Point {
        self.points[id as usize]
    }

    /// Whether `id` is still in the grid.
    pub fn contains(&self, id: u32) -> bool {
        self.slot_of.get(id as usize).is_some_and(|&s| s != GONE)
    }

    fn rebuild(&mut self) {
        let count = self.live.max(1);
        let (w, h) = (self.bounds.width().max(0.0), self.bounds.height().max(0.0));
        let finite = w.is_finite() && h.is_finite();
        // Square cells of about one point each, at most 4M cells.
        let cells_wanted = (count as f64).min(4.0e6);
        let area = (w * h).max(0.0);
        let mut cell = if area > 0.0 { (area / cells_wanted).sqrt() } else { w.max(h) / cells_wanted };
        if cell.is_nan() || cell <= 0.0 || !finite {
            cell = 1.0;
        }
        let (mut nx, mut ny) =
            if finite { ((w / cell).floor() as usize + 1, (h / cell).floor() as usize + 1) } else { (1, 1) };
        while (nx + TILE).saturating_mul(ny + TILE) > 8_000_000 {
            cell *= 2.0;
            nx = (w / cell).floor() as usize + 1;
            ny = (h / cell).floor() as usize + 1;
        }
        self.cell = cell;
        self.nx = nx;
        self.ny = ny;
        let ncell = nx.div_ceil(TILE) * ny.div_ceil(TILE) * TILE * TILE;
        // Live ids in the old grid's cell order (spatially coherent, so the scatter below stays
        // local); on the first build, in id order.
        let live_ids: Vec<u32> = if self.slot_id.is_empty() {
            (0..self.points.len() as u32).filter(|&id| self.slot_of[id as usize] != GONE).collect()
        } else {
            let mut v = Vec::with_capacity(self.live);
            for c in 0..self.len.len() {
                let s = self.start[c] as usize;
                v.extend_from_slice(&self.slot_id[s..s + self.len[c] as usize]);
            }
            v
        };
        let cells: Vec<u32> =
            live_ids.iter().map(|&id| self.cell_index(self.points[id as usize]) as u32).collect();
        let mut counts = vec![0u32; ncell];
        for &c in &cells {
            counts[c as usize] += 1;
        }
        let mut start = vec![0u32; ncell + 1];
        let mut acc = 0u32;
        for c in 0..ncell {
            start[c] = acc;
            acc += counts[c];
        }
        start[ncell] = acc;
        let mut fill = vec![0u32; ncell];
        let mut slot_id = vec![0u32; acc as usize];
        let mut slot_pt = vec![Point::ZERO; acc as usize];
        for (&id, &c) in live_ids.iter().zip(&cells) {
            let c = c as usize;
            let s = start[c] + fill[c];
            fill[c] += 1;
            slot_id[s as usize] = id;
            slot_pt[s as usize] = self.points[id as usize];
            self.slot_of[id as usize] = s;
        }
        self.start = start;
        self.len = fill;
        self.slot_id = slot_id;
        self.slot_pt = slot_pt;
        self.built_for = self.live;
    }

    fn cell_xy(&self, p: Point) -> (usize, usize) {
        let fx = ((p.x - self.bounds.min.x) / self.cell).floor();
        let fy = ((p.y - self.bounds.min.y) / self.cell).floor();
        // `as usize` saturates negatives and NaN to 0.
        ((fx as usize).min(self.nx - 1), (fy as usize).min(self.ny - 1))
    }

    fn cell_index(&self, p: Point) -> usize {
        let (x, y) = self.cell_xy(p);
        self.cell_at(x, y)
    }

    /// Storage index of cell `(x, y)`: cells are stored in square tiles of `TILE`² cells, so cells
    /// near each other on the page are near each other in memory in both directions.
    fn cell_at(&self, x: usize, y: usize) -> usize {
        let tiles_x = self.nx.div_ceil(TILE);
        ((y / TILE) * tiles_x + x / TILE) * (TILE * TILE) + (y % TILE) * TILE + x % TILE
    }

    /// Removes `id` (no-op when already removed).
    pub fn remove(&mut self, id: u32) {
        let Some(&s) = self.slot_of.get(id as usize) else { return };
        if s == GONE {
            return;
        }
        let c = self.cell_index(self.slot_pt[s as usize]);
        let last = self.start[c] + self.len[c] - 1;
        let moved = self.slot_id[last as usize];
        self.slot_id[s as usize] = moved;
        self.slot_pt[s as usize] = self.slot_pt[last as usize];
        self.slot_of[moved as usize] = s;
        self.len[c] -= 1;
        self.slot_of[id as usize] = GONE;
        self.live -= 1;
        if self.live * 4 <= self.built_for && self.nx * self.ny > 1 {
            self.rebuild();
        }
    }

    /// Visits ring `r` around cell `(cx, cy)`: every live point of the cells at Chebyshev distance
    /// exactly `r`. Returns false once the ring covers the whole grid.
    fn ring(&self, cx: usize, cy: usize, r: usize, mut f: impl FnMut(u32, Point)) -> bool {
        let x0 = cx.saturating_sub(r);
        let x1 = (cx + r).min(self.nx - 1);
        let y0 = cy.saturating_sub(r);
        let y1 = (cy + r).min(self.ny - 1);
        let mut visit = |x: usize, y: usize| {
            let c = self.cell_at(x, y);
            let s = self.start[c] as usize;
            for k in s..s + self.len[c] as usize {
                f(self.slot_id[k], self.slot_pt[k]);
            }
        };
        for y in y0..=y1 {
            let edge_row = r == 0 || y + r == cy || y == cy + r;
            if edge_row {
                for x in x0..=x1 {
                    visit(x, y);
                }
            } else {
                if cx >= r {
                    visit(cx - r, y);
                }
                if cx + r < self.nx {
                    visit(cx + r, y);
                }
            }
        }
        !(x0 == 0 && y0 == 0 && x1 == self.nx - 1 && y1 == self.ny - 1)
    }

    /// The nearest live point to `p` that `accept` allows, with its squared distance, searching no
    /// farther than `radius`; ties go to the smallest id.
    pub fn nearest_within(
        &self,
        p: Point,
        radius: f64,
        mut accept: impl FnMut(u32) -> bool,
    ) -> Option<(u32, f64)> {
        if self.live == 0 {
            return None;
        }
        let (cx, cy) = self.cell_xy(p);
        let mut best: Option<(u32, f64)> = None;
        let r2 = radius * radius;
        let mut r = 0usize;
        loop {
            let more = self.ring(cx, cy, r, |id, q| {
                let d = q.distance_squared(p);
                if d <= r2 && best.is_none_or(|(bi, bd)| d < bd || (d == bd && id < bi)) && accept(id) {
                    best = Some((id, d));
                }
            });
            let reach = r as f64 * self.cell;
            if best.is_some_and(|(_, bd)| bd.sqrt() <= reach) || reach >= radius || !more {
                return best;
            }
            r += 1;
        }
    }

    /// The nearest live point to `p` that `accept` allows.
    pub fn nearest(&self, p: Point, accept: impl FnMut(u32) -> bool) -> Option<(u32, f64)> {
        self.nearest_within(p, f64::INFINITY, accept)
    }

    /// The `k` nearest live points to `p` that `accept` allows, nearest first (fewer when fewer are
    /// left), as `(squared distance, id)` in `out`.
    pub fn k_nearest(
        &self,
        p: Point,
        k: usize,
        mut accept: impl FnMut(u32) -> bool,
        out: &mut Vec<(f64, u32)>,
    ) {
        out.clear();
        if k == 0 || self.live == 0 {
            return;
        }
        let (cx, cy) = self.cell_xy(p);
        let mut r = 0usize;
        loop {
            let more = self.ring(cx, cy, r, |id, q| {
                if accept(id) {
                    out.push((q.distance_squared(p), id));
                }
            });
            if out.len() >= k || !more {
                let cmp = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
                if out.len() > k {
                    out.select_nth_unstable_by(k - 1, cmp);
                    out.truncate(k);
                }
                let reach = r as f64 * self.cell;
                let kth = out.iter().map(|e| e.0).fold(0.0, f64::max);
                if kth.sqrt() <= reach || !more {
                    out.sort_unstable_by(cmp);
                    return;
                }
            }
            r += 1;
        }
    }
}

/// The indices of `points` in the order of a Hilbert curve through their bounding box (non-finite
/// points last, in index order).
///
/// Work that visits many points through a spatial index runs far faster when neighbouring points
/// also sit near each other in memory: on a million strokes in file order almost every lookup misses
/// the cache. Sorting by Hilbert index (65,536 steps a side, whose curve never jumps, so points near
/// in the order are near on the page) costs one O(n log n) sort of integer keys.
pub fn spatial_order(points: &[Point]) -> Vec<u32> {
    let mut b = Rect::EMPTY;
    for &p in points {
        if p.is_finite() {
            b.include(p);
        }
    }
    let side = b.width().max(b.height());
    let scale = if side > 0.0 && side.is_finite() { 65535.0 / side } else { 0.0 };
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let key = if p.is_finite() {
                let x = ((p.x - b.min.x) * scale).clamp(0.0, 65535.0) as u32;
                let y = ((p.y - b.min.y) * scale).clamp(0.0, 65535.0) as u32;
                hilbert_index(x, y)
            } else {
                u64::MAX
            };
            (key, i as u32)
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Index of cell `(x, y)` along the Hilbert curve of order 16 (the classic rotate-and-flip walk from
/// the largest quadrant down).
fn hilbert_index(mut x: u32, mut y: u32) -> u64 {
    let n: u32 = 1 << 16;
    let mut d = 0u64;
    let mut s = n / 2;
    while s > 0 {
        let rx = u32::from(x & s > 0);
        let ry = u32::from(y & s > 0);
        d += s as u64 * s as u64 * ((3 * rx) ^ ry) as u64;
        if ry == 0 {
            if rx == 1 {
                x = n - 1 - x;
                y = n - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

/// The cell ranges `(x0, x1, y0, y1)` (inclusive) an item covers in a uniform grid.
pub type CellSpan = (usize, usize, usize, usize);

/// Lists items in the cells of a uniform `nx × ny` grid, in compressed-row form: the items of cell
/// `c = y · nx + x` are `ids[start[c]..start[c + 1]]`, in item order; `spans` gives each item's
/// cells (`None`: none). A counting sort — one pass to count each cell's items, a prefix sum, one
/// pass to place them — so the work and memory are linear in the listings, with no per-cell vector.
///
/// ```
/// // Item 0 covers cells 0 and 1 of a 2 × 1 grid, item 1 only cell 1.
/// let (start, ids) = penplot::geom::cell_lists(2, 1, [Some((0, 1, 0, 0)), Some((1, 1, 0, 0))].into_iter());
/// assert_eq!(start, [0, 1, 3]);
/// assert_eq!(ids, [0, 0, 1]);
/// ```
pub fn cell_lists(
    nx: usize,
    ny: usize,
    spans: impl Iterator<Item = Option<CellSpan>> + Clone,
) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; nx * ny + 1];
    for (x0, x1, y0, y1) in spans.clone().flatten() {
        for y in y0..=y1 {
            for x in x0..=x1 {
                start[y * nx + x + 1] += 1;
            }
        }
    }
    for k in 0..nx * ny {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut ids = vec![0u32; start[nx * ny] as usize];
    for (i, s) in spans.enumerate() {
        if let Some((x0, x1, y0, y1)) = s {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    ids[fill[y * nx + x] as usize] = i as u32;
                    fill[y * nx + x] += 1;
                }
            }
        }
    }
    (start, ids)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn queries_agree_with_brute_force_while_points_are_removed() {
        let mut r = rng(5);
        // A cluster, a line and a spread: uneven densities exercise the ring bound.
        let mut pts: Vec<Point> = (0..600).map(|_| Point::new(r() * 100.0, r() * 50.0)).collect();
        pts.extend((0..200).map(|_| Point::new(3.0 + r() * 0.01, 4.0 + r() * 0.01)));
        pts.extend((0..200).map(|i| Point::new(i as f64 * 0.5, 70.0)));
        let mut g = PointGrid::new(pts.clone());
        let mut alive = vec![true; pts.len()];
        for step in 0..pts.len() {
            let q = Point::new(r() * 140.0 - 20.0, r() * 110.0 - 20.0);
            let brute = (0..pts.len())
                .filter(|&i| alive[i] && i % 7 != 3)
                .map(|i| (pts[i].distance_squared(q), i as u32))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let got = g.nearest(q, |id| id % 7 != 3);
            assert_eq!(got.map(|g| g.0), brute.map(|b| b.1), "step {step}");
            let radius = 3.0;
            let within = g.nearest_within(q, radius, |_| true).map(|g| g.0);
            let brute_within = (0..pts.len())
                .filter(|&i| alive[i] && pts[i].distance(q) <= radius)
                .map(|i| (pts[i].distance_squared(q), i as u32))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                .map(|b| b.1);
            assert_eq!(within, brute_within);
            if step % 50 == 0 {
                let mut out = Vec::new();
                g.k_nearest(q, 16, |_| true, &mut out);
                let mut all: Vec<(f64, u32)> = (0..pts.len())
                    .filter(|&i| alive[i])
                    .map(|i| (pts[i].distance_squared(q), i as u32))
                    .collect();
                all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                all.truncate(16);
                assert_eq!(out, all);
            }
            let victim = (r() * pts.len() as f64) as usize % pts.len();
            g.remove(victim as u32);
            alive[victim] = false;
            assert_eq!(g.live(), alive.iter().filter(|&&a| a).count());
        }
    }

    #[test]
    fn hilbert_order_steps_between_neighbouring_cells() {
        // On a full 2^k grid the curve visits every cell once, each step to an edge neighbour.
        let k = 4;
        let n = 1u32 << k;
        let mut cells: Vec<(u64, u32, u32)> = Vec::new();
        for x in 0..n {
            for y in 0..n {
                let (sx, sy) = (x << (16 - k), y << (16 - k));
                cells.push((hilbert_index(sx, sy), x, y));
            }
        }
        cells.sort();
        for w in cells.windows(2) {
            let d = w[0].1.abs_diff(w[1].1) + w[0].2.abs_diff(w[1].2);
            assert_eq!(d, 1, "{w:?}");
        }
        let pts = vec![Point::new(f64::NAN, 0.0), Point::new(1.0, 1.0), Point::new(0.0, 0.0)];
        assert_eq!(spatial_order(&pts), vec![2, 1, 0]);
    }

    #[test]
    fn degenerate_sets_work() {
        let g = PointGrid::new(vec![Point::new(1.0, 1.0); 5]);
        assert_eq!(g.nearest(Point::ZERO, |_| true).map(|x| x.0), Some(0));
        let g = PointGrid::new(vec![Point::new(f64::NAN, 0.0), Point::new(2.0, 0.0)]);
        assert_eq!(g.nearest(Point::ZERO, |_| true).map(|x| x.0), Some(1));
        let g = PointGrid::new(Vec::new());
        assert_eq!(g.nearest(Point::ZERO, |_| true), None);
        let g = PointGrid::new(vec![Point::new(-1e150, 0.0), Point::new(1e150, 1e150)]);
        assert_eq!(g.nearest(Point::new(1e150, 1e149), |_| true).map(|x| x.0), Some(1));
    }
}
