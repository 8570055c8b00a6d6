//! Interpolating cubic splines defined by their neighbours: cardinal (tension `s`), Catmull–Rom
//! (uniform, centripetal, chordal) and Kochanek–Bartels (tension, bias, continuity).
//!
//! Each passes through every point. Open curves interpolate their end points by repeating them (the
//! phantom neighbour of an end is the end itself); closed curves wrap around.

use super::hermite::{cubic_path, locate};
use super::{basis, check_count, check_points, BezierPath, Curve};
use crate::geom::Point;

/// The control polygon with its phantom neighbours: `[P_{-1}, P_0, …, P_n, P_{n+1}]` for open curves,
/// wrapped for closed ones (a repeated closing point is dropped first). Segment `i` uses entries
/// `i … i + 3`.
fn extended(points: &[Point], closed: bool) -> Vec<Point> {
    let mut pts = points.to_vec();
    if closed {
        if pts.len() > 2 && pts.first() == pts.last() {
            pts.pop();
        }
        let n = pts.len();
        let mut e = Vec::with_capacity(n + 3);
        e.push(pts[n - 1]);
        e.extend_from_slice(&pts);
        e.push(pts[0]);
        e.push(pts[1 % n]);
        e
    } else {
        let mut e = Vec::with_capacity(pts.len() + 2);
        e.push(pts[0]);
        e.extend_from_slice(&pts);
        e.push(pts[pts.len() - 1]);
        e
    }
}

fn check(points: &[Point], what: &str) -> Result<(), String> {
    check_count(points, 2, what)?;
    check_points(points, what)
}

/// Hermite segments `[P0, P1, T0, T1]`, the common form every family here reduces to.
#[derive(Clone, Debug, PartialEq)]
struct HermiteSegments(Vec<[Point; 4]>);

impl HermiteSegments {
    fn eval(&self, t: f64) -> Point {
        let (i, u) = locate(t, self.0.len());
        basis::eval(&basis::HERMITE, &self.0[i], u)
    }
    fn deriv(&self, t: f64) -> Point {
        let (i, u) = locate(t, self.0.len());
        basis::deriv(&basis::HERMITE, &self.0[i], u)
    }
    fn to_bezier(&self) -> BezierPath {
        cubic_path(self.0.iter().map(|g| {
            let mut b = basis::to_bezier(&basis::HERMITE, g);
            b[0] = g[0];
            b[3] = g[1];
            b
        }))
    }
}

/// A cardinal spline: tangent `s·(P_{k+1} − P_{k−1})` at each point; `s = 1/2` is Catmull–Rom,
/// `s = 0` gives straight chords with zero end tangents.
#[derive(Clone, Debug, PartialEq)]
pub struct Cardinal {
    /// The points passed through.
    pub points: Vec<Point>,
    /// The tension parameter `s`.
    pub s: f64,
    /// Whether the curve closes back to its first point.
    pub closed: bool,
    ext: Vec<Point>,
}

impl Cardinal {
    /// A checked cardinal spline (at least two points, finite `s`).
    pub fn new(points: Vec<Point>, s: f64, closed: bool) -> Result<Cardinal, String> {
        check(&points, "a cardinal spline")?;
        if !s.is_finite() {
            return Err("tension must be a finite number".into());
        }
        let ext = extended(&points, closed);
        Ok(Cardinal { points, s, closed, ext })
    }

    fn segments(&self) -> usize {
        self.ext.len() - 3
    }

    fn geometry(&self, i: usize) -> [Point; 4] {
        [self.ext[i], self.ext[i + 1], self.ext[i + 2], self.ext[i + 3]]
    }
}

impl Curve for Cardinal {
    fn domain(&self) -> (f64, f64) {
        (0.0, self.segments() as f64)
    }
    fn eval(&self, t: f64) -> Point {
        let (i, u) = locate(t, self.segments());
        basis::eval(&basis::cardinal(self.s), &self.geometry(i), u)
    }
    fn deriv(&self, t: f64) -> Point {
        let (i, u) = locate(t, self.segments());
        basis::deriv(&basis::cardinal(self.s), &self.geometry(i), u)
    }
    /// Each segment by the change of basis `M_B⁻¹·M_C(s)·G`.
    fn to_bezier(&self) -> BezierPath {
        let m = basis::cardinal(self.s);
        cubic_path((0..self.segments()).map(|i| {
            let g = self.geometry(i);
            let mut b = basis::to_bezier(&m, &g);
            b[0] = g[1];
            b[3] = g[2];
            b
        }))
    }
}

/// A Catmull–Rom spline with knot spacing `|P_{i+1} − P_i|^α`: `α = 0` uniform, `α = 1/2` centripetal
/// (no cusps or self-intersections within a segment), `α = 1` chordal.
///
/// Each segment is the Barry–Goldman pyramid, written in Hermite form with the tangents
/// `m1 = (t2 − t1)·((P1 − P0)/(t1 − t0) − (P2 − P0)/(t2 − t0) + (P2 − P1)/(t2 − t1))` and its mirror,
/// rescaled to the segment's own parameter. A phantom end point takes its neighbour's spacing, so the
/// end tangents match the uniform case; coincident points count `0/0` as zero.
#[derive(Clone, Debug, PartialEq)]
pub struct CatmullRom {
    /// The points passed through.
    pub points: Vec<Point>,
    /// The knot exponent `α`.
    pub alpha: f64,
    /// Whether the curve closes back to its first point.
    pub closed: bool,
    segs: HermiteSegments,
}

fn div0(v: Point, d: f64) -> Point {
    if d == 0.0 {
        Point::ZERO
    } else {
        v / d
    }
}

impl CatmullRom {
    /// A checked Catmull–Rom spline (at least two points, `α` finite).
    pub fn new(points: Vec<Point>, alpha: f64, closed: bool) -> Result<CatmullRom, String> {
        check(&points, "a Catmull–Rom spline")?;
        if !alpha.is_finite() {
            return Err("alpha must be a finite number".into());
        }
        let e = extended(&points, closed);
        let n = e.len();
        let mut spans: Vec<f64> = e.windows(2).map(|w| w[0].distance(w[1]).powf(alpha)).collect();
        if !closed {
            // Phantom ends repeat the end point: give them the neighbouring spacing.
            spans[0] = spans[1];
            spans[n - 2] = spans[n - 3];
        }
        let segs = (0..n - 3)
            .map(|i| {
                let (p0, p1, p2, p3) = (e[i], e[i + 1], e[i + 2], e[i + 3]);
                let (d0, d1, d2) = (spans[i], spans[i + 1], spans[i + 2]);
                let m1 = (div0(p1 - p0, d0) - div0(p2 - p0, d0 + d1) + div0(p2 - p1, d1)) * d1;
                let m2 = (div0(p2 - p1, d1) - div0(p3 - p1, d1 + d2) + div0(p3 - p2, d2)) * d1;
                [p1, p2, m1, m2]
            })
            .collect();
        Ok(CatmullRom { points, alpha, closed, segs: HermiteSegments(segs) })
    }
}

impl Curve for CatmullRom {
    fn domain(&self) -> (f64, f64) {
        (0.0, self.segs.0.len() as f64)
    }
    fn eval(&self, t: f64) -> Point {
        self.segs.eval(t)
    }
    fn deriv(&self, t: f64) -> Point {
        self.segs.deriv(t)
    }
    fn to_bezier(&self) -> BezierPath {
        self.segs.to_bezier()
    }
}

/// A Kochanek–Bartels spline: at each point an incoming and an outgoing tangent shaped by tension
/// `T`, bias `B` and continuity `C`:
///
/// `out_i = (1−T)(1+B)(1+C)/2·(P_i − P_{i−1}) + (1−T)(1−B)(1−C)/2·(P_{i+1} − P_i)`,
/// `in_i  = (1−T)(1+B)(1−C)/2·(P_i − P_{i−1}) + (1−T)(1−B)(1+C)/2·(P_{i+1} − P_i)`.
///
/// `T = B = C = 0` is Catmull–Rom.
#[derive(Clone, Debug, PartialEq)]
pub struct KochanekBartels {
    /// The points passed through.
    pub points: Vec<Point>,
    /// Tension `T`, bias `B`, continuity `C`.
    pub tbc: [f64; 3],
    /// Whether the curve closes back to its first point.
    pub closed: bool,
    segs: HermiteSegments,
}

impl KochanekBartels {
    /// A checked Kochanek–Bartels spline.
    pub fn new(
        points: Vec<Point>,
        tension: f64,
        bias: f64,
        continuity: f64,
        closed: bool,
    ) -> Result<KochanekBartels, String> {
        check(&points, "a Kochanek–Bartels spline")?;
        if ![tension, bias, continuity].iter().all(|v| v.is_finite()) {
            return Err("tension, bias and continuity must be finite numbers".into());
        }
        let e = extended(&points, closed);
        let (t, b, c) = (tension, bias, continuity);
        let tangents = |i: usize| -> (Point, Point) {
            let (a, d) = (e[i] - e[i - 1], e[i + 1] - e[i]);
            let out =
                a * ((1.0 - t) * (1.0 + b) * (1.0 + c) / 2.0) + d * ((1.0 - t) * (1.0 - b) * (1.0 - c) / 2.0);
            let inn =
                a * ((1.0 - t) * (1.0 + b) * (1.0 - c) / 2.0) + d * ((1.0 - t) * (1.0 - b) * (1.0 + c) / 2.0);
            (inn, out)
        };
        let segs = (1..e.len() - 2).map(|i| [e[i], e[i + 1], tangents(i).1, tangents(i + 1).0]).collect();
        Ok(KochanekBartels { points, tbc: [t, b, c], closed, segs: HermiteSegments(segs) })
    }
}

impl Curve for KochanekBartels {
    fn domain(&self) -> (f64, f64) {
        (0.0, self.segs.0.len() as f64)
    }
    fn eval(&self, t: f64) -> Point {
        self.segs.eval(t)
    }
    fn deriv(&self, t: f64) -> Point {
        self.segs.deriv(t)
    }
    fn to_bezier(&self) -> BezierPath {
        self.segs.to_bezier()
    }
}
