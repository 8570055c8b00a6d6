//! Hatch fill of closed shapes by scanlines: even-odd or non-zero rule, any angle and spacing,
//! cross-hatching, and hatch lines linked into zig-zags where the link stays inside the shape.

use crate::geom::{Affine, Point, Polyline};

/// The fill rule deciding what is inside.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FillRule {
    /// Inside where a ray crosses the outline an odd number of times (holes stay empty).
    EvenOdd,
    /// Inside where the outline winds around the point a non-zero number of times.
    NonZero,
}

/// Hatching parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hatch {
    /// Distance between hatch lines, mm.
    pub spacing: f64,
    /// Direction of the lines, degrees (clockwise on the page from +x).
    pub angle: f64,
    /// Also hatch at `angle + 90°`.
    pub cross: bool,
    /// Fill rule.
    pub rule: FillRule,
    /// Join consecutive lines into zig-zags where the joining move stays inside (fewer pen lifts).
    pub link: bool,
}

/// The hatch spacing `--fill hatch` uses unless told (`--hatch-spacing`), mm: lines a fine
/// pen (0.3–0.5 mm) lays close to touching.
pub const DEFAULT_SPACING_MM: f64 = 0.5;

impl Default for Hatch {
    fn default() -> Self {
        Hatch { spacing: 1.0, angle: 45.0, cross: false, rule: FillRule::EvenOdd, link: true }
    }
}

/// Hatches the region bounded by `rings` (closed polylines; their orientation matters for
/// `NonZero`). Hatch lines lie on `y' = k·spacing` in the frame turned by `angle`, so spacing is exact
/// and shapes hatched separately line up. Returns strokes; an invalid spacing gives none.
pub fn hatch(rings: &[Polyline], h: &Hatch) -> Vec<Polyline> {
    hatch_within(rings, h).unwrap_or_default()
}

/// The most hatch rows one shape gets, in one direction.
pub const MAX_ROWS: i64 = 1_000_000;

/// [`hatch`], or `Err(rows)` when a direction would take more than [`MAX_ROWS`] rows (the shape
/// is too large for the spacing), so the caller can say so rather than draw nothing in silence.
///
/// ```
/// use penplot::geom::{Point, Polyline};
/// use penplot::ops::hatch::{hatch_within, Hatch};
/// let square = Polyline::new(vec![Point::new(0.0, 0.0), Point::new(1000.0, 0.0), Point::new(1000.0, 1000.0), Point::new(0.0, 1000.0)]);
/// let fine = Hatch { spacing: 0.0005, angle: 0.0, ..Hatch::default() };
/// assert!(hatch_within(&[square.clone()], &fine).unwrap_err() > 1_000_000);
/// let h = Hatch { spacing: 100.0, angle: 0.0, link: false, ..Hatch::default() };
/// assert_eq!(hatch_within(&[square], &h).unwrap().len(), 10);
/// ```
pub fn hatch_within(rings: &[Polyline], h: &Hatch) -> std::result::Result<Vec<Polyline>, u64> {
    if !(h.spacing.is_finite() && h.spacing > 0.0) {
        return Ok(Vec::new());
    }
    let mut out = hatch_at(rings, h, h.angle)?;
    if h.cross {
        out.extend(hatch_at(rings, h, h.angle + 90.0)?);
    }
    Ok(out)
}

fn hatch_at(rings: &[Polyline], h: &Hatch, angle: f64) -> std::result::Result<Vec<Polyline>, u64> {
    let to_frame = Affine::from_angle(-angle.to_radians());
    let back = Affine::from_angle(angle.to_radians());
    // Edges in the turned frame, each with its direction's sign in y.
    let mut edges: Vec<(Point, Point)> = Vec::new();
    let (mut ymin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY);
    for r in rings {
        let pts: Vec<Point> = r.points.iter().map(|p| to_frame.transform_point2(*p)).collect();
        if pts.len() < 3 {
            continue;
        }
        let n = pts.len();
        for i in 0..n {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            if a == b {
                continue;
            }
            ymin = ymin.min(a.y);
            ymax = ymax.max(a.y);
            edges.push((a, b));
        }
    }
    if edges.is_empty() {
        return Ok(Vec::new());
    }
    let rows = ((ymax - ymin) / h.spacing).min(u64::MAX as f64);
    if rows > MAX_ROWS as f64 {
        return Err(rows as u64);
    }
    let k0 = (ymin / h.spacing).ceil() as i64;
    let k1 = (ymax / h.spacing).floor() as i64;
    // Rows of intervals, in the turned frame.
    let mut rows: Vec<(f64, Vec<(f64, f64)>)> = Vec::new();
    let mut xs: Vec<(f64, i32)> = Vec::new();
    for k in k0..=k1 {
        let y = k as f64 * h.spacing;
        xs.clear();
        for &(a, b) in &edges {
            // Half-open rule on y avoids counting a vertex twice.
            let (lo, hi, dir) = if a.y < b.y { (a, b, 1) } else { (b, a, -1) };
            if y >= lo.y && y < hi.y {
                let t = (y - lo.y) / (hi.y - lo.y);
                xs.push((lo.x + (hi.x - lo.x) * t, dir));
            }
        }
        xs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut intervals = Vec::new();
        let (mut parity, mut wind, mut start) = (false, 0i32, 0.0f64);
        for &(x, dir) in xs.iter() {
            let was = if h.rule == FillRule::EvenOdd { parity } else { wind != 0 };
            parity = !parity;
            wind += dir;
            let now = if h.rule == FillRule::EvenOdd { parity } else { wind != 0 };
            if !was && now {
                start = x;
            } else if was && !now {
                intervals.push((start, x));
            }
        }
        intervals.retain(|iv: &(f64, f64)| iv.1.is_finite() && iv.1 > iv.0);
        if !intervals.is_empty() {
            rows.push((y, intervals));
        }
    }
    let crosses = |p: Point, q: Point| -> bool { edges.iter().any(|&(a, b)| segments_cross(p, q, a, b)) };
    let mut strokes: Vec<Vec<Point>> = Vec::new();
    // Boustrophedon linking: each row's intervals in alternating direction; a stroke continues into
    // an interval of the next row when the joining move crosses no edge.
    let mut open: Vec<Vec<Point>> = Vec::new();
    for (ri, (y, ivs)) in rows.iter().enumerate() {
        let reverse = ri % 2 == 1;
        let mut next_open: Vec<Vec<Point>> = Vec::new();
        let order: Vec<&(f64, f64)> = if reverse { ivs.iter().rev().collect() } else { ivs.iter().collect() };
        for iv in order {
            let (s, e) = if reverse {
                (Point::new(iv.1, *y), Point::new(iv.0, *y))
            } else {
                (Point::new(iv.0, *y), Point::new(iv.1, *y))
            };
            let mut joined = false;
            if h.link {
                if let Some(idx) = open.iter().position(|st| {
                    let last = *st.last().unwrap_or(&s);
                    (last.y - y).abs() <= h.spacing * 1.000001 && !crosses(last, s) && {
                        // The link's midpoint inside the shape, or on its outline (a link along an edge).
                        let m = back.transform_point2((last + s) * 0.5);
                        inside(rings, m, h.rule) || on_outline(rings, m, 1e-9 * (1.0 + m.abs().max_element()))
                    }
                }) {
                    let mut st = open.swap_remove(idx);
                    st.push(s);
                    st.push(e);
                    next_open.push(st);
                    joined = true;
                }
            }
            if !joined {
                next_open.push(vec![s, e]);
            }
        }
        strokes.append(&mut open);
        open = next_open;
    }
    strokes.append(&mut open);
    Ok(strokes
        .into_iter()
        .map(|s| Polyline::new(s.into_iter().map(|p| back.transform_point2(p)).collect()))
        .collect())
}

/// Whether segments `p q` and `a b` cross at an interior point of both (touching ends do not count).
fn segments_cross(p: Point, q: Point, a: Point, b: Point) -> bool {
    let d1 = (q - p).perp_dot(a - p);
    let d2 = (q - p).perp_dot(b - p);
    let d3 = (b - a).perp_dot(p - a);
    let d4 = (b - a).perp_dot(q - a);
    let eps = 1e-12 * (1.0 + (q - p).length_squared() + (b - a).length_squared());
    ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
}

/// Whether `p` lies within `eps` of an edge of `rings`.
fn on_outline(rings: &[Polyline], p: Point, eps: f64) -> bool {
    rings.iter().any(|r| {
        let n = r.points.len();
        (0..n).any(|i| crate::ops::simplify::seg_dist(p, r.points[i], r.points[(i + 1) % n]) <= eps)
    })
}

/// Whether `p` is inside `rings` under `rule` (for tests and callers that need the same decision).
pub fn inside(rings: &[Polyline], p: Point, rule: FillRule) -> bool {
    let mut wind = 0i32;
    let mut crossings = 0;
    for r in rings {
        let n = r.points.len();
        for i in 0..n {
            let (a, b) = (r.points[i], r.points[(i + 1) % n]);
            if (a.y <= p.y) != (b.y <= p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x > p.x {
                    crossings += 1;
                    wind += if b.y > a.y { 1 } else { -1 };
                }
            }
        }
    }
    match rule {
        FillRule::EvenOdd => crossings % 2 == 1,
        FillRule::NonZero => wind != 0,
    }
}
