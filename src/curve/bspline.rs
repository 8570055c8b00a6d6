//! B-splines of any degree with any knot vector, rational (NURBS) or not: Cox–de Boor blending
//! functions, de Boor evaluation, Boehm knot insertion, and conversion to Bézier pieces by blossoming.

use super::{check_points, Bezier, BezierPath, Curve, RationalBezier, Segment};
use crate::geom::Point;
use glam::DVec3;

/// How the knot vector is given.
#[derive(Clone, Debug, PartialEq)]
pub enum KnotSpec {
    /// `0, 1, 2, …`: uniform (periodic blending functions); the curve does not reach its end points.
    Uniform,
    /// Open uniform (clamped): the end knots repeated `degree + 1` times, so the curve starts at the
    /// first control point and ends at the last.
    Open,
    /// An explicit non-decreasing vector of `points + degree + 1` knots.
    Explicit(Vec<f64>),
}

/// A B-spline curve `P(t) = Σ N_{i,p}(t)·wᵢ·Pᵢ / Σ N_{i,p}(t)·wᵢ` of degree `p` (order `d = p + 1`,
/// as the course writes `B_{k,d}`), over the domain `[t_p, t_{n+1}]`.
#[derive(Clone, Debug, PartialEq)]
pub struct BSpline {
    /// Degree `p ≥ 1`.
    pub degree: usize,
    /// The knot vector, `n + p + 2` non-decreasing values for `n + 1` control points.
    pub knots: Vec<f64>,
    /// Control points (for a closed curve, the first `p` repeated at the end).
    pub points: Vec<Point>,
    /// Weights (all 1 for a non-rational B-spline).
    pub weights: Vec<f64>,
    rational: bool,
}

impl BSpline {
    /// A checked B-spline. `closed` makes a periodic curve: the first `degree` points are appended and
    /// the knots are uniform, so the curve closes with the continuity of the degree.
    pub fn new(
        degree: usize,
        knots: KnotSpec,
        points: Vec<Point>,
        weights: Option<Vec<f64>>,
        closed: bool,
    ) -> Result<BSpline, String> {
        check_points(&points, "a B-spline")?;
        if degree == 0 {
            return Err("degree must be at least 1".into());
        }
        let rational = weights.is_some();
        let mut weights = weights.unwrap_or_else(|| vec![1.0; points.len()]);
        if weights.len() != points.len() {
            return Err(format!(
                "{} weights for {} points: give one weight per point",
                weights.len(),
                points.len()
            ));
        }
        if let Some(i) = weights.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(format!("weight {} is {}: weights must be positive numbers", i + 1, weights[i]));
        }
        let mut points = points;
        if closed {
            if points.len() > degree + 1 && points.first() == points.last() {
                points.pop();
                weights.pop();
            }
            if points.len() < degree {
                return Err(format!("a closed B-spline of degree {degree} needs at least {degree} points"));
            }
            for i in 0..degree {
                points.push(points[i]);
                weights.push(weights[i]);
            }
        }
        let count = points.len();
        if count < degree + 1 {
            return Err(format!(
                "a B-spline of degree {degree} needs at least {} points, got {count}",
                degree + 1
            ));
        }
        let m = count + degree + 1;
        let knots = match knots {
            _ if closed => (0..m).map(|i| i as f64).collect(),
            KnotSpec::Uniform => (0..m).map(|i| i as f64).collect(),
            KnotSpec::Open => {
                let inner = count - degree; // number of spans
                (0..m)
                    .map(|i| {
                        if i <= degree {
                            0.0
                        } else if i >= count {
                            inner as f64
                        } else {
                            (i - degree) as f64
                        }
                    })
                    .collect()
            }
            KnotSpec::Explicit(k) => {
                if k.len() != m {
                    return Err(format!(
                        "{} knots for {count} points of degree {degree}: a B-spline needs points + degree + 1 = {m}",
                        k.len()
                    ));
                }
                if let Some(i) = k.iter().position(|v| !v.is_finite()) {
                    return Err(format!("knot {} is not a finite number", i + 1));
                }
                if let Some(i) = k.windows(2).position(|w| w[1] < w[0]) {
                    return Err(format!(
                        "knots must not decrease: knot {} ({}) < knot {} ({})",
                        i + 2,
                        k[i + 1],
                        i + 1,
                        k[i]
                    ));
                }
                // A knot repeated more than `degree` times inside (more than `degree + 1` at the ends)
                // would break the curve apart or leave a blending function identically zero.
                let mut i = 0;
                while i < m {
                    let mut j = i;
                    while j + 1 < m && k[j + 1] == k[i] {
                        j += 1;
                    }
                    let mult = j - i + 1;
                    let at_end = i == 0 || j == m - 1;
                    let limit = if at_end { degree + 1 } else { degree };
                    if mult > limit {
                        return Err(format!(
                            "knot {} appears {mult} times: at most {limit} times {} for degree {degree}",
                            k[i],
                            if at_end { "at an end" } else { "inside the vector" }
                        ));
                    }
                    i = j + 1;
                }
                if k[degree] >= k[count] {
                    return Err(format!("the knots leave an empty domain [{}, {}]", k[degree], k[count]));
                }
                k
            }
        };
        Ok(BSpline { degree, knots, points, weights, rational })
    }

    /// Whether the curve has weights (NURBS).
    pub fn is_rational(&self) -> bool {
        self.rational
    }

    /// The exact unit-free circle as a NURBS: degree 2, nine control points on the square around the
    /// circle, weights `1, √2/2, 1, …`, knots `0,0,0,¼,¼,½,½,¾,¾,1,1,1`.
    pub fn circle(center: Point, radius: f64) -> BSpline {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let points = CIRCLE_SQUARE.iter().map(|&(x, y)| center + Point::new(x, y) * radius).collect();
        let weights = vec![1.0, s, 1.0, s, 1.0, s, 1.0, s, 1.0];
        let knots = vec![0.0, 0.0, 0.0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1.0, 1.0, 1.0];
        BSpline { degree: 2, knots, points, weights, rational: true }
    }

    fn homogeneous(&self) -> Vec<DVec3> {
        self.points.iter().zip(&self.weights).map(|(p, &w)| DVec3::new(p.x * w, p.y * w, w)).collect()
    }

    /// The knot span `j` with `t_j ≤ t < t_{j+1}`, clamped into the domain `p ≤ j ≤ n`.
    fn span(&self, t: f64) -> usize {
        let n = self.points.len() - 1;
        let p = self.degree;
        let mut j = self.knots.partition_point(|&k| k <= t).saturating_sub(1);
        j = j.clamp(p, n);
        // Skip back over empty spans at the top end so that t = t_{n+1} uses the last real span.
        while j > p && self.knots[j] >= self.knots[j + 1] {
            j -= 1;
        }
        j
    }

    /// Inserts knot `t` once (Boehm's algorithm): the curve is unchanged, one control point more.
    pub fn insert_knot(&self, t: f64) -> BSpline {
        let p = self.degree;
        let j = self.span(t);
        let h = self.homogeneous();
        let mut q = Vec::with_capacity(h.len() + 1);
        for i in 0..=h.len() {
            let v = if i + p <= j {
                h[i]
            } else if i > j {
                h[i - 1]
            } else {
                let (lo, hi) = (self.knots[i], self.knots[i + p]);
                let a = if hi > lo { (t - lo) / (hi - lo) } else { 0.0 };
                h[i - 1] * (1.0 - a) + h[i] * a
            };
            q.push(v);
        }
        let mut knots = self.knots.clone();
        knots.insert(j + 1, t);
        BSpline {
            degree: p,
            knots,
            points: q.iter().map(|v| Point::new(v.x / v.z, v.y / v.z)).collect(),
            weights: q.iter().map(|v| v.z).collect(),
            rational: self.rational,
        }
    }

    /// The Bézier control points (homogeneous) of every non-empty span, by blossoming (the
    /// control points of a span are blossoms of its knots) — the same result as inserting every interior knot until its
    /// multiplicity is `p`.
    pub fn bezier_pieces(&self) -> Vec<Vec<DVec3>> {
        bezier_pieces_of(&self.homogeneous(), &self.knots, self.degree)
    }

    /// The derivative of the homogeneous curve at `t`: a B-spline of degree `p − 1` on the inner knots
    /// with control points `p·(H_{i+1} − H_i)/(t_{i+p+1} − t_{i+1})`.
    fn homogeneous_deriv(&self, t: f64) -> DVec3 {
        let p = self.degree;
        let h = self.homogeneous();
        let dq: Vec<DVec3> = (0..h.len() - 1)
            .map(|i| {
                let d = self.knots[i + p + 1] - self.knots[i + 1];
                if d > 0.0 {
                    (h[i + 1] - h[i]) * (p as f64 / d)
                } else {
                    DVec3::ZERO
                }
            })
            .collect();
        (0..dq.len()).map(|i| dq[i] * basis_function(&self.knots[1..self.knots.len() - 1], i, p - 1, t)).sum()
    }
}

/// The Cox–de Boor blending function `N_{i,p}(t)` (the course's `B_{i,p+1}`): `N_{i,0}` is 1 on
/// `[t_i, t_{i+1})`, and `N_{i,p} = (t − t_i)/(t_{i+p} − t_i)·N_{i,p−1} + (t_{i+p+1} − t)/(t_{i+p+1} −
/// t_{i+1})·N_{i+1,p−1}`, where a division by zero counts as zero. At the top end of the knot vector
/// the last non-empty interval is taken as closed, so the blending functions sum to 1 there too.
pub fn basis_function(knots: &[f64], i: usize, p: usize, t: f64) -> f64 {
    if p == 0 {
        let (a, b) = (knots[i], knots[i + 1]);
        if a <= t && t < b {
            return 1.0;
        }
        // t at the very end: belongs to the last non-empty span.
        let last = *knots.last().unwrap_or(&0.0);
        if t == last && b == last && a < b {
            return 1.0;
        }
        return 0.0;
    }
    let mut v = 0.0;
    let d1 = knots[i + p] - knots[i];
    if d1 > 0.0 {
        v += (t - knots[i]) / d1 * basis_function(knots, i, p - 1, t);
    }
    let d2 = knots[i + p + 1] - knots[i + 1];
    if d2 > 0.0 {
        v += (knots[i + p + 1] - t) / d2 * basis_function(knots, i + 1, p - 1, t);
    }
    v
}

impl Curve for BSpline {
    fn domain(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.points.len()])
    }
    fn eval(&self, t: f64) -> Point {
        let h = self.homogeneous();
        let v = de_boor(&h, &self.knots, self.degree, self.span(t), &vec![t; self.degree]);
        Point::new(v.x / v.z, v.y / v.z)
    }
    fn deriv(&self, t: f64) -> Point {
        let h = self.homogeneous();
        let v = de_boor(&h, &self.knots, self.degree, self.span(t), &vec![t; self.degree]);
        let d = self.homogeneous_deriv(t);
        let r = Point::new(v.x / v.z, v.y / v.z);
        (Point::new(d.x, d.y) - r * d.z) / v.z
    }
    fn to_bezier(&self) -> BezierPath {
        let mut segs: Vec<Segment> = Vec::new();
        let mut prev_end: Option<Point> = None;
        for piece in self.bezier_pieces() {
            let mut pts: Vec<Point> = piece.iter().map(|v| Point::new(v.x / v.z, v.y / v.z)).collect();
            if let Some(e) = prev_end {
                pts[0] = e; // pieces meet exactly
            }
            prev_end = pts.last().copied();
            if self.rational {
                segs.push(Segment::Rational(RationalBezier {
                    points: pts,
                    weights: piece.iter().map(|v| v.z).collect(),
                }));
            } else {
                segs.push(Segment::Poly(Bezier { points: pts }));
            }
        }
        BezierPath::new(segs)
    }
}

/// The unit circle's nine NURBS control points: the corners and edge midpoints of the square around
/// it, starting and ending at `(1, 0)`; with weights `1, √2/2, 1, …` each consecutive three are one
/// exact rational quadratic quarter arc.
pub(crate) const CIRCLE_SQUARE: [(f64, f64); 9] = [
    (1.0, 0.0),
    (1.0, 1.0),
    (0.0, 1.0),
    (-1.0, 1.0),
    (-1.0, 0.0),
    (-1.0, -1.0),
    (0.0, -1.0),
    (1.0, -1.0),
    (1.0, 0.0),
];

/// De Boor's algorithm on control points `h` (any linear coordinates: 2D homogeneous or 3D) of
/// degree `p` over `knots`, in span `j`, with a possibly different argument at each level: with all
/// arguments equal to `t` it evaluates the curve; with arguments from the span's ends it yields the
/// blossom, i.e. the Bézier control points of the span.
pub(crate) fn de_boor(h: &[DVec3], knots: &[f64], p: usize, j: usize, args: &[f64]) -> DVec3 {
    let mut d: Vec<DVec3> = h[j - p..=j].to_vec();
    for r in 1..=p {
        let u = args[r - 1];
        for i in (r..=p).rev() {
            let k = j - p + i;
            let (lo, hi) = (knots[k], knots[k + p + 1 - r]);
            let a = if hi > lo { (u - lo) / (hi - lo) } else { 0.0 };
            d[i] = d[i - 1] * (1.0 - a) + d[i] * a;
        }
    }
    d[p]
}

/// The Bézier control points of every non-empty span of the B-spline `h` (degree `p`, `knots`,
/// `knots.len() == h.len() + p + 1`), by blossoming: control point `k` of span `[t_j, t_{j+1}]` is the
/// blossom at `(t_j × (p − k), t_{j+1} × k)`.
pub(crate) fn bezier_pieces_of(h: &[DVec3], knots: &[f64], p: usize) -> Vec<Vec<DVec3>> {
    let mut out = Vec::new();
    for j in p..h.len() {
        let (a, b) = (knots[j], knots[j + 1]);
        if b <= a {
            continue;
        }
        let piece = (0..=p)
            .map(|k| {
                let args: Vec<f64> = (0..p).map(|r| if r < p - k { a } else { b }).collect();
                de_boor(h, knots, p, j, &args)
            })
            .collect();
        out.push(piece);
    }
    out
}
