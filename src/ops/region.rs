//! Regions of the page — polygons under a fill rule, combined by union, intersection and complement
//! — and strokes clipped exactly to them. SVG clip paths, nested viewports, masks and the fills that
//! hide what lies under them (occlusion) are all regions; [`clip_to_region`] is the one primitive
//! that cuts a stroke by any of them.
//!
//! # The algorithm, and why it is exact
//!
//! Whether a point belongs to a region can change only where the point crosses an edge of one of
//! the polygons the region is built from: the crossing number and winding number of every polygon
//! are constant on every connected set that meets none of its edges, and union, intersection and
//! complement are functions of those. So each segment of a stroke is split at every parameter where
//! it meets an edge (found by solving the two lines' intersection exactly, up to floating point),
//! and each piece between two consecutive splits lies wholly inside or wholly outside: testing its
//! midpoint (a crossing-number or winding-number test, by the polygon's fill rule) classifies the
//! whole piece. Kept pieces that touch are joined back into one polyline, so a stroke that is
//! never cut comes out as it went in.
//!
//! Speed: a uniform grid over every edge of the region finds the edges a segment can meet (only the
//! grid cells the segment passes through are visited), and each polygon keeps its edges in
//! horizontal bands so a point test looks only at the edges of one band. A segment whose cells hold
//! no edge at all keeps the classification of the piece before it (no boundary lies near the vertex
//! they share), so long strokes far from any edge cost one point test.
//!
//! Boundaries: with a *snap* distance `s > 0` ([`Region::with_snap`]), a piece whose midpoint lies
//! within `s` of an edge is on the boundary and kept both by [`Keep::Inside`] and [`Keep::Outside`]
//! (a stroke drawn along a clip path's edge is half shown by a browser: a plotter draws it). With
//! the default snap of zero every piece is on exactly one side, so what is kept inside and what is
//! kept outside add up to the stroke.

use crate::geom::{Point, Polyline, Rect};
pub use crate::ops::hatch::FillRule;
use std::sync::{Arc, OnceLock};

/// Which part of a stroke [`clip_to_region`] keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Keep {
    /// The parts inside the region (clipping).
    Inside,
    /// The parts outside the region (occlusion: what a fill does not cover).
    Outside,
}

/// Where a point lies with respect to a region.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// In the region's interior.
    Inside,
    /// Outside the region.
    Outside,
    /// Within the region's snap distance of one of its edges.
    Boundary,
}

/// A region of the page: polygons under a fill rule, or unions, intersections and complements of
/// regions. Cheap to clone and to combine (the parts are shared); the spatial index a region needs
/// for clipping is built once, on first use.
///
/// ```
/// use penplot::geom::{Point, Polyline, Rect};
/// use penplot::ops::region::{clip_to_region, FillRule, Keep, Region};
/// // A 10 × 10 square with a 4 × 4 hole (even-odd), cut by a line through the middle.
/// let square = |a: f64, b: f64| {
///     Polyline::new(vec![Point::new(a, a), Point::new(b, a), Point::new(b, b), Point::new(a, b)])
/// };
/// let region = Region::polygons(&[square(0.0, 10.0), square(3.0, 7.0)], FillRule::EvenOdd);
/// let line = Polyline::new(vec![Point::new(-5.0, 5.0), Point::new(15.0, 5.0)]);
/// let inside = clip_to_region(&line, &region, Keep::Inside);
/// assert_eq!(inside.len(), 2); // 0–3 and 7–10
/// assert_eq!(inside[0].points, vec![Point::new(0.0, 5.0), Point::new(3.0, 5.0)]);
/// let outside: f64 = clip_to_region(&line, &region, Keep::Outside).iter().map(|p| p.length()).sum();
/// assert!((outside - 14.0).abs() < 1e-12); // 5 + 4 + 5
/// // Intersected with a rectangle, the region keeps only x ≤ 2 of the left part.
/// let left = region.intersect(&Region::rect(Rect::from_corners(Point::new(-1.0, -1.0), Point::new(2.0, 11.0))));
/// let kept = clip_to_region(&line, &left, Keep::Inside);
/// assert_eq!(kept[0].points, vec![Point::new(0.0, 5.0), Point::new(2.0, 5.0)]);
/// ```
#[derive(Clone)]
pub struct Region {
    root: Arc<Node>,
    snap: f64,
    index: Arc<OnceLock<EdgeIndex>>,
}

impl std::fmt::Debug for Region {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Region").field("edges", &self.edge_count()).field("snap", &self.snap).finish()
    }
}

enum Node {
    All,
    Nothing,
    Shape(Shape),
    Union(Vec<Arc<Node>>, Option<Rect>),
    Intersection(Vec<Arc<Node>>, Option<Rect>),
    Not(Arc<Node>),
}

/// One set of polygons under a fill rule, with its edges in horizontal bands for point tests.
struct Shape {
    edges: Vec<(Point, Point)>,
    rule: FillRule,
    bbox: Rect,
    y0: f64,
    band_h: f64,
    /// Compressed rows: the edges of band `k` are `ids[start[k]..start[k + 1]]`.
    start: Vec<u32>,
    ids: Vec<u32>,
}

impl Region {
    fn from_node(node: Node, snap: f64) -> Region {
        Region { root: Arc::new(node), snap, index: Arc::new(OnceLock::new()) }
    }

    /// The whole plane.
    pub fn all() -> Region {
        Region::from_node(Node::All, 0.0)
    }

    /// The empty region.
    pub fn nothing() -> Region {
        Region::from_node(Node::Nothing, 0.0)
    }

    /// The region bounded by closed polygons (each ring closes by itself from its last point to its
    /// first; orientation matters for [`FillRule::NonZero`]) under `rule`. Rings with no area of
    /// their own still count for the fill rule; polygons whose points are not finite are left out.
    /// A set of rings that encloses no area at all (none, or all on one line) is the empty region.
    pub fn polygons(rings: &[Polyline], rule: FillRule) -> Region {
        let mut edges = Vec::new();
        for r in rings.iter().filter(|r| r.points.len() >= 2 && r.is_finite()) {
            let n = r.points.len();
            for i in 0..n {
                let (a, b) = (r.points[i], r.points[(i + 1) % n]);
                if a != b {
                    edges.push((a, b));
                }
            }
        }
        let mut bbox = Rect::EMPTY;
        for (a, b) in &edges {
            bbox.include(*a);
            bbox.include(*b);
        }
        if edges.len() < 2 || bbox.width() <= 0.0 || bbox.height() <= 0.0 {
            return Region::nothing();
        }
        Region::from_node(Node::Shape(Shape::new(edges, rule, bbox)), 0.0)
    }

    /// An axis-aligned rectangle.
    pub fn rect(r: Rect) -> Region {
        let pts = vec![r.min, Point::new(r.max.x, r.min.y), r.max, Point::new(r.min.x, r.max.y)];
        Region::polygons(&[Polyline::new(pts)], FillRule::NonZero)
    }

    /// The same region, with points within `snap` of an edge counting as on its boundary (kept by
    /// both [`Keep::Inside`] and [`Keep::Outside`]). Regions combined take the largest snap.
    pub fn with_snap(mut self, snap: f64) -> Region {
        self.snap = if snap.is_finite() { snap.max(0.0) } else { 0.0 };
        self.index = Arc::new(OnceLock::new());
        self
    }

    /// The snap distance (see [`Region::with_snap`]).
    pub fn snap(&self) -> f64 {
        self.snap
    }

    /// The points in both regions.
    pub fn intersect(&self, other: &Region) -> Region {
        Region::intersection(&[self.clone(), other.clone()])
    }

    /// The points in every one of `parts` (the whole plane for none).
    pub fn intersection(parts: &[Region]) -> Region {
        let snap = parts.iter().map(|r| r.snap).fold(0.0, f64::max);
        let live: Vec<&Region> = parts.iter().filter(|p| !p.is_all()).collect();
        if live.iter().any(|p| p.is_nothing()) {
            return Region::nothing().with_snap(snap);
        }
        match live.len() {
            0 => return Region::all().with_snap(snap),
            // The one part itself, so its spatial index, once built, is shared.
            1 => return live[0].clone().snapped_to(snap),
            _ => {}
        }
        let mut kids: Vec<Arc<Node>> = Vec::new();
        for p in live {
            match &*p.root {
                Node::Intersection(k, _) => kids.extend(k.iter().cloned()),
                _ => kids.push(p.root.clone()),
            }
        }
        let mut bounds: Option<Rect> = None;
        for k in &kids {
            if let Some(b) = k.bounds() {
                bounds = Some(match bounds {
                    None => b,
                    Some(r) => Rect { min: r.min.max(b.min), max: r.max.min(b.max) },
                });
            }
        }
        Region::from_node(Node::Intersection(kids, bounds), snap)
    }

    fn snapped_to(self, snap: f64) -> Region {
        if self.snap == snap {
            self
        } else {
            self.with_snap(snap)
        }
    }

    /// An identity of the region as built (equal for clones), for caches.
    pub(crate) fn key(&self) -> usize {
        Arc::as_ptr(&self.root) as *const u8 as usize
    }

    /// The points in either region.
    pub fn or(&self, other: &Region) -> Region {
        Region::union(&[self.clone(), other.clone()])
    }

    /// The points in any one of `parts` (empty for none).
    pub fn union(parts: &[Region]) -> Region {
        let snap = parts.iter().map(|r| r.snap).fold(0.0, f64::max);
        let live: Vec<&Region> = parts.iter().filter(|p| !p.is_nothing()).collect();
        if live.iter().any(|p| p.is_all()) {
            return Region::all().with_snap(snap);
        }
        match live.len() {
            0 => return Region::nothing().with_snap(snap),
            1 => return live[0].clone().snapped_to(snap),
            _ => {}
        }
        let mut kids: Vec<Arc<Node>> = Vec::new();
        for p in live {
            match &*p.root {
                Node::Union(k, _) => kids.extend(k.iter().cloned()),
                _ => kids.push(p.root.clone()),
            }
        }
        let mut bounds = Some(Rect::EMPTY);
        for k in &kids {
            bounds = match (bounds, k.bounds()) {
                (Some(a), Some(b)) => Some(a.union(&b)),
                _ => None,
            };
        }
        Region::from_node(Node::Union(kids, bounds), snap)
    }

    /// The points not in the region.
    pub fn complement(&self) -> Region {
        let node = match &*self.root {
            Node::All => Node::Nothing,
            Node::Nothing => Node::All,
            Node::Not(inner) => {
                return Region { root: inner.clone(), snap: self.snap, index: Arc::new(OnceLock::new()) }
            }
            _ => Node::Not(self.root.clone()),
        };
        Region::from_node(node, self.snap)
    }

    /// The points in this region and not in `other`.
    pub fn minus(&self, other: &Region) -> Region {
        self.intersect(&other.complement())
    }

    /// Whether the region is the whole plane, as built (not by geometry).
    pub fn is_all(&self) -> bool {
        matches!(*self.root, Node::All)
    }

    /// Whether the region is empty, as built (not by geometry).
    pub fn is_nothing(&self) -> bool {
        matches!(*self.root, Node::Nothing)
    }

    /// A rectangle the region lies in, or `None` where it is unbounded.
    pub fn bounds(&self) -> Option<Rect> {
        self.root.bounds()
    }

    /// The number of polygon edges the region is built from.
    pub fn edge_count(&self) -> usize {
        self.root.edge_count()
    }

    /// Where `p` lies.
    pub fn side(&self, p: Point) -> Side {
        self.root.side(p, self.snap)
    }

    /// Whether `p` lies in the region or on its boundary.
    pub fn contains(&self, p: Point) -> bool {
        self.side(p) != Side::Outside
    }

    fn index(&self) -> &EdgeIndex {
        self.index.get_or_init(|| {
            let mut edges = Vec::new();
            self.root.collect_edges(&mut edges);
            EdgeIndex::new(edges, self.snap)
        })
    }
}

impl Node {
    fn bounds(&self) -> Option<Rect> {
        match self {
            Node::All | Node::Not(_) => None,
            Node::Nothing => Some(Rect::EMPTY),
            Node::Shape(s) => Some(s.bbox),
            Node::Union(_, b) | Node::Intersection(_, b) => *b,
        }
    }

    fn edge_count(&self) -> usize {
        match self {
            Node::All | Node::Nothing => 0,
            Node::Shape(s) => s.edges.len(),
            Node::Union(k, _) | Node::Intersection(k, _) => k.iter().map(|n| n.edge_count()).sum(),
            Node::Not(n) => n.edge_count(),
        }
    }

    fn collect_edges(&self, out: &mut Vec<(Point, Point)>) {
        match self {
            Node::All | Node::Nothing => {}
            Node::Shape(s) => out.extend_from_slice(&s.edges),
            Node::Union(k, _) | Node::Intersection(k, _) => k.iter().for_each(|n| n.collect_edges(out)),
            Node::Not(n) => n.collect_edges(out),
        }
    }

    fn side(&self, p: Point, snap: f64) -> Side {
        if let Some(b) = self.bounds() {
            if !b.contains(p, snap) {
                return Side::Outside;
            }
        }
        match self {
            Node::All => Side::Inside,
            Node::Nothing => Side::Outside,
            Node::Shape(s) => s.side(p, snap),
            Node::Union(kids, _) => {
                let mut boundary = false;
                for k in kids {
                    match k.side(p, snap) {
                        Side::Inside => return Side::Inside,
                        Side::Boundary => boundary = true,
                        Side::Outside => {}
                    }
                }
                if boundary {
                    Side::Boundary
                } else {
                    Side::Outside
                }
            }
            Node::Intersection(kids, _) => {
                let mut boundary = false;
                for k in kids {
                    match k.side(p, snap) {
                        Side::Outside => return Side::Outside,
                        Side::Boundary => boundary = true,
                        Side::Inside => {}
                    }
                }
                if boundary {
                    Side::Boundary
                } else {
                    Side::Inside
                }
            }
            Node::Not(n) => match n.side(p, snap) {
                Side::Inside => Side::Outside,
                Side::Outside => Side::Inside,
                Side::Boundary => Side::Boundary,
            },
        }
    }
}

/// Distance from `p` to the segment `a → b`.
fn segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let d = b - a;
    let len2 = d.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(d) / len2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + d * t)
}

impl Shape {
    fn new(edges: Vec<(Point, Point)>, rule: FillRule, bbox: Rect) -> Shape {
        let n = edges.len();
        let h = bbox.height();
        // About √n bands, fewer where long edges would be listed in many of them.
        let mut bands = ((n as f64).sqrt().ceil() as usize).clamp(1, 1024);
        loop {
            let band_h = h / bands as f64;
            let band = |y: f64| (((y - bbox.min.y) / band_h).floor().max(0.0) as usize).min(bands - 1);
            let entries: usize = edges.iter().map(|(a, b)| band(a.y.max(b.y)) - band(a.y.min(b.y)) + 1).sum();
            if entries <= 8 * n + 64 || bands == 1 {
                let mut count = vec![0u32; bands + 1];
                for (a, b) in &edges {
                    for k in band(a.y.min(b.y))..=band(a.y.max(b.y)) {
                        count[k + 1] += 1;
                    }
                }
                for k in 0..bands {
                    count[k + 1] += count[k];
                }
                let mut fill = count.clone();
                let mut ids = vec![0u32; entries];
                for (i, (a, b)) in edges.iter().enumerate() {
                    for k in band(a.y.min(b.y))..=band(a.y.max(b.y)) {
                        ids[fill[k] as usize] = i as u32;
                        fill[k] += 1;
                    }
                }
                return Shape { edges, rule, bbox, y0: bbox.min.y, band_h, start: count, ids };
            }
            bands = (bands / 2).max(1);
        }
    }

    fn band(&self, y: f64) -> usize {
        let k = self.start.len() - 1;
        (((y - self.y0) / self.band_h).floor().max(0.0) as usize).min(k - 1)
    }

    /// Crossing and winding numbers of a ray from `p` towards +x (half-open in y, so a ray through a
    /// vertex counts it once), or the boundary where an edge lies within `snap`.
    fn side(&self, p: Point, snap: f64) -> Side {
        // Edges within `snap` above or below p may sit in the next band: look there too.
        let (k0, k1) = if snap > 0.0 { (self.band(p.y - snap), self.band(p.y + snap)) } else { (0, 0) };
        if snap > 0.0 {
            for k in k0..=k1 {
                for &i in &self.ids[self.start[k] as usize..self.start[k + 1] as usize] {
                    let (a, b) = self.edges[i as usize];
                    if segment_distance(p, a, b) <= snap {
                        return Side::Boundary;
                    }
                }
            }
        }
        let k = self.band(p.y);
        let (mut crossings, mut wind) = (0u32, 0i32);
        for &i in &self.ids[self.start[k] as usize..self.start[k + 1] as usize] {
            let (a, b) = self.edges[i as usize];
            if (a.y <= p.y) != (b.y <= p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x > p.x {
                    crossings += 1;
                    wind += if b.y > a.y { 1 } else { -1 };
                }
            }
        }
        let inside = match self.rule {
            FillRule::EvenOdd => crossings % 2 == 1,
            FillRule::NonZero => wind != 0,
        };
        if inside {
            Side::Inside
        } else {
            Side::Outside
        }
    }
}

/// A uniform grid over edges, for finding the edges a segment may meet.
struct EdgeIndex {
    edges: Vec<(Point, Point)>,
    bbox: Rect,
    origin: Point,
    cell: Point,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    ids: Vec<u32>,
    snap: f64,
}

impl EdgeIndex {
    fn new(edges: Vec<(Point, Point)>, snap: f64) -> EdgeIndex {
        let mut bbox = Rect::EMPTY;
        for (a, b) in &edges {
            bbox.include(*a);
            bbox.include(*b);
        }
        let n = edges.len();
        if n == 0 {
            return EdgeIndex {
                edges,
                bbox,
                origin: Point::ZERO,
                cell: Point::ONE,
                nx: 1,
                ny: 1,
                start: vec![0, 0],
                ids: Vec::new(),
                snap,
            };
        }
        bbox.min -= Point::splat(snap);
        bbox.max += Point::splat(snap);
        let (w, h) = (bbox.width().max(1e-12), bbox.height().max(1e-12));
        // About four cells an edge (at least 16 × 16, so the inside of a small clip path is free
        // of edges), coarser where long edges would be listed in too many cells.
        let cells = (4 * n).clamp(256, 1 << 20) as f64;
        let mut nx = ((cells * w / h).sqrt().ceil() as usize).clamp(1, 4096);
        let mut ny = ((cells / nx as f64).ceil() as usize).clamp(1, 4096);
        loop {
            let cell = Point::new(w / nx as f64, h / ny as f64);
            let cx = |x: f64| (((x - bbox.min.x) / cell.x).floor().max(0.0) as usize).min(nx - 1);
            let cy = |y: f64| (((y - bbox.min.y) / cell.y).floor().max(0.0) as usize).min(ny - 1);
            let span = |(a, b): &(Point, Point)| {
                let (lo, hi) = (a.min(*b) - Point::splat(snap), a.max(*b) + Point::splat(snap));
                (cx(lo.x), cx(hi.x), cy(lo.y), cy(hi.y))
            };
            let entries: usize = edges
                .iter()
                .map(|e| {
                    let (x0, x1, y0, y1) = span(e);
                    (x1 - x0 + 1) * (y1 - y0 + 1)
                })
                .sum();
            if entries > 16 * n + 1024 && nx * ny > 1 {
                nx = (nx / 2).max(1);
                ny = (ny / 2).max(1);
                continue;
            }
            // Long diagonal edges are listed in their bounding boxes' cells: enough for a query,
            // which visits only the cells its segment passes.
            let (start, ids) = crate::geom::cell_lists(nx, ny, edges.iter().map(|e| Some(span(e))));
            return EdgeIndex { edges, bbox, origin: bbox.min, cell, nx, ny, start, ids, snap };
        }
    }

    fn cx(&self, x: f64) -> usize {
        (((x - self.origin.x) / self.cell.x).floor().max(0.0) as usize).min(self.nx - 1)
    }

    fn cy(&self, y: f64) -> usize {
        (((y - self.origin.y) / self.cell.y).floor().max(0.0) as usize).min(self.ny - 1)
    }

    /// The edges listed in the cells segment `a → b` passes through (widened by the snap), into
    /// `out` (sorted, each once).
    fn candidates(&self, a: Point, b: Point, out: &mut Vec<u32>) {
        out.clear();
        let s = self.snap;
        let (lo, hi) = (a.min(b), a.max(b));
        if self.ids.is_empty()
            || hi.x < self.bbox.min.x - s
            || lo.x > self.bbox.max.x + s
            || hi.y < self.bbox.min.y - s
            || lo.y > self.bbox.max.y + s
        {
            return;
        }
        // A small slack against rounding in the cell arithmetic.
        let slack_x = s + 1e-9 * self.cell.x;
        let slack_y = s + 1e-9 * self.cell.y;
        let (c0, c1) = (self.cx(lo.x - slack_x), self.cx(hi.x + slack_x));
        let d = b - a;
        for c in c0..=c1 {
            // The part of the segment over column c: its y-range there.
            let x_lo = (self.origin.x + c as f64 * self.cell.x - slack_x).max(lo.x);
            let x_hi = (self.origin.x + (c + 1) as f64 * self.cell.x + slack_x).min(hi.x);
            let (y_lo, y_hi) = if d.x.abs() > 0.0 && x_hi >= x_lo {
                let ya = a.y + (x_lo - a.x) / d.x * d.y;
                let yb = a.y + (x_hi - a.x) / d.x * d.y;
                (ya.min(yb).max(lo.y), ya.max(yb).min(hi.y))
            } else {
                (lo.y, hi.y)
            };
            for r in self.cy(y_lo - slack_y)..=self.cy(y_hi + slack_y) {
                let k = r * self.nx + c;
                out.extend_from_slice(&self.ids[self.start[k] as usize..self.start[k + 1] as usize]);
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// Where segment `a → b` meets edge `p → q`, as parameters along `a → b` strictly between 0 and 1:
/// the crossing of the two lines, or for an edge parallel to the segment and within `snap` of it
/// (or on its line), the projections of the edge's ends.
fn meet(a: Point, d: Point, p: Point, q: Point, snap: f64, ts: &mut Vec<f64>) {
    let e = q - p;
    let den = d.perp_dot(e);
    let scale = d.length() * e.length();
    if den.abs() > 1e-12 * scale {
        let ap = p - a;
        let t = ap.perp_dot(e) / den;
        let u = ap.perp_dot(d) / den;
        // A little slack on u: a crossing through the polygon's vertex is found by one of the
        // two edges there, whatever the rounding.
        if t > 0.0 && t < 1.0 && (-1e-12..=1.0 + 1e-12).contains(&u) {
            ts.push(t);
        }
        return;
    }
    let len2 = d.length_squared();
    if len2 <= 0.0 {
        return;
    }
    // Parallel: only an edge on (or within the snap of) the segment's line matters.
    let off = (p - a).perp_dot(d).abs() / len2.sqrt();
    if off <= snap.max(1e-12 * len2.sqrt()) {
        for r in [p, q] {
            let t = (r - a).dot(d) / len2;
            if t > 0.0 && t < 1.0 {
                ts.push(t);
            }
        }
    }
}

/// The parts of `path` inside (or outside) `region`: each segment split at every point where it
/// meets an edge of the region, the pieces kept by the side their midpoints lie on (see the module
/// documentation for why that is exact), touching pieces joined. A closed path cut open keeps the
/// piece across its seam in one polyline.
pub fn clip_to_region(path: &Polyline, region: &Region, keep: Keep) -> Vec<Polyline> {
    let mut out = Vec::new();
    clip_to_region_into(path, region, keep, &mut out);
    out
}

/// [`clip_to_region`] into `out`; returns the work done (segment–edge tests and point tests, for a
/// caller's budget).
pub fn clip_to_region_into(path: &Polyline, region: &Region, keep: Keep, out: &mut Vec<Polyline>) -> usize {
    let kept = |s: Side| {
        matches!(
            (s, keep),
            (Side::Boundary, _) | (Side::Inside, Keep::Inside) | (Side::Outside, Keep::Outside)
        )
    };
    if path.points.len() < 2 {
        return 0;
    }
    // Regions with no edges: all or nothing.
    match &*region.root {
        Node::All | Node::Nothing => {
            if kept(region.side(path.points[0])) {
                out.push(path.clone());
            }
            return 1;
        }
        _ => {}
    }
    let index = region.index();
    let snap = region.snap;
    let first_out = out.len();
    let mut work = 0usize;
    let mut cur: Vec<Point> = Vec::new();
    let mut cands: Vec<u32> = Vec::new();
    let mut ts: Vec<f64> = Vec::new();
    // The side of the last piece, while it may be carried into the next segment.
    let mut last: Option<Side> = None;
    let mut cut = false;
    let mut emit = |p0: Point, p1: Point, keep_it: bool, cur: &mut Vec<Point>, out: &mut Vec<Polyline>| {
        if keep_it {
            if cur.last() != Some(&p0) {
                if cur.len() >= 2 {
                    out.push(Polyline::new(std::mem::take(cur)));
                }
                cur.clear();
                cur.push(p0);
            }
            cur.push(p1);
        } else {
            cut = true;
            if cur.len() >= 2 {
                out.push(Polyline::new(std::mem::take(cur)));
            }
            cur.clear();
        }
    };
    for w in path.points.windows(2) {
        let (a, b) = (w[0], w[1]);
        if a == b {
            continue;
        }
        index.candidates(a, b, &mut cands);
        work += cands.len() + 1;
        if cands.is_empty() {
            let side = match last {
                Some(s) if s != Side::Boundary => s,
                _ => region.side((a + b) * 0.5),
            };
            last = Some(side);
            emit(a, b, kept(side), &mut cur, out);
            continue;
        }
        let d = b - a;
        ts.clear();
        ts.push(0.0);
        ts.push(1.0);
        for &i in &cands {
            let (p, q) = index.edges[i as usize];
            meet(a, d, p, q, snap, &mut ts);
        }
        ts.sort_unstable_by(f64::total_cmp);
        for tw in ts.windows(2) {
            let (t0, t1) = (tw[0], tw[1]);
            let p0 = if t0 == 0.0 { a } else { a + d * t0 };
            let p1 = if t1 == 1.0 { b } else { a + d * t1 };
            if p0 == p1 {
                continue;
            }
            let side = region.side(a + d * (0.5 * (t0 + t1)));
            work += 1;
            emit(p0, p1, kept(side), &mut cur, out);
            last = Some(side);
        }
    }
    if cur.len() >= 2 {
        out.push(Polyline::new(cur));
    }
    // A closed stroke cut open: join the piece that ends at the seam with the one that starts there.
    let n = out.len() - first_out;
    if cut && n >= 2 && path.is_closed() {
        let seam = path.points[0];
        if out[first_out].points.first() == Some(&seam) && out[out.len() - 1].points.last() == Some(&seam) {
            let head = out.remove(first_out);
            if let Some(tail) = out.last_mut() {
                tail.points.extend_from_slice(&head.points[1..]);
            }
        }
    }
    work
}

/// [`clip_to_region`] for many strokes.
pub fn clip_all(paths: &[Polyline], region: &Region, keep: Keep) -> Vec<Polyline> {
    let mut out = Vec::new();
    for p in paths {
        clip_to_region_into(p, region, keep, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(a: f64, b: f64) -> Polyline {
        Polyline::new(vec![Point::new(a, a), Point::new(b, a), Point::new(b, b), Point::new(a, b)])
    }

    #[test]
    fn nonzero_and_evenodd_differ_on_a_doubly_wound_hole() {
        // Two squares wound the same way: non-zero fills the inner one, even-odd leaves it empty.
        let rings = [square(0.0, 10.0), square(3.0, 7.0)];
        let line = Polyline::new(vec![Point::new(-1.0, 5.0), Point::new(11.0, 5.0)]);
        let nz = clip_to_region(&line, &Region::polygons(&rings, FillRule::NonZero), Keep::Inside);
        assert_eq!(nz.len(), 1);
        assert!((nz[0].length() - 10.0).abs() < 1e-12);
        let eo = clip_to_region(&line, &Region::polygons(&rings, FillRule::EvenOdd), Keep::Inside);
        assert_eq!(eo.len(), 2);
    }

    #[test]
    fn a_closed_stroke_keeps_its_seam_piece_whole() {
        // A square outline cut by a half-plane-like rectangle through its middle: one piece (the
        // left half, across the seam at the top-left corner).
        let sq = Polyline::new(vec![
            Point::new(0.0, 0.0),
            Point::new(10.0, 0.0),
            Point::new(10.0, 10.0),
            Point::new(0.0, 10.0),
            Point::new(0.0, 0.0),
        ]);
        let r = Region::rect(Rect::from_corners(Point::new(-1.0, -1.0), Point::new(5.0, 11.0)));
        let kept = clip_to_region(&sq, &r, Keep::Inside);
        assert_eq!(kept.len(), 1);
        assert!((kept[0].length() - 20.0).abs() < 1e-12);
        assert_eq!(
            kept[0].points,
            vec![Point::new(5.0, 10.0), Point::new(0.0, 10.0), Point::new(0.0, 0.0), Point::new(5.0, 0.0)]
        );
    }

    #[test]
    fn the_snap_keeps_strokes_along_an_edge() {
        let r = Region::rect(Rect::from_corners(Point::ZERO, Point::new(10.0, 10.0)));
        let edge = Polyline::new(vec![Point::new(-5.0, 0.0), Point::new(15.0, 0.0)]);
        let snapped = r.clone().with_snap(1e-6);
        let inside = clip_to_region(&edge, &snapped, Keep::Inside);
        assert_eq!(inside.len(), 1);
        assert!((inside[0].length() - 10.0).abs() < 1e-12);
        let outside: f64 = clip_to_region(&edge, &snapped, Keep::Outside).iter().map(|p| p.length()).sum();
        assert!((outside - 20.0).abs() < 1e-12);
        // Complement and intersection with the whole plane.
        assert!(r.complement().complement().side(Point::new(5.0, 5.0)) == Side::Inside);
        assert!(r.intersect(&Region::all()).side(Point::new(20.0, 5.0)) == Side::Outside);
        assert!(Region::union(&[]).is_nothing() && Region::intersection(&[]).is_all());
    }
}
