use super::{Bezier, Curve, RationalBezier};
use crate::geom::Point;

/// One piece of Bézier form: polynomial of any degree, or rational with positive weights.
#[derive(Clone, Debug, PartialEq)]
pub enum Segment {
    /// A polynomial Bézier curve.
    Poly(Bezier),
    /// A rational Bézier curve.
    Rational(RationalBezier),
}

impl Segment {
    /// First point (the curve passes through it).
    pub fn start(&self) -> Point {
        match self {
            Segment::Poly(b) => b.points[0],
            Segment::Rational(r) => r.points[0],
        }
    }

    /// Last point (the curve passes through it).
    pub fn end(&self) -> Point {
        match self {
            Segment::Poly(b) => *b.points.last().unwrap_or(&Point::ZERO),
            Segment::Rational(r) => *r.points.last().unwrap_or(&Point::ZERO),
        }
    }

    /// The point at `t ∈ [0, 1]`.
    pub fn eval(&self, t: f64) -> Point {
        match self {
            Segment::Poly(b) => b.eval(t),
            Segment::Rational(r) => r.eval(t),
        }
    }

    /// Applies an affine map to the control points (Bézier form, polynomial or rational, is affinely
    /// invariant, so this maps the curve exactly).
    pub fn transform(&mut self, t: &crate::geom::Affine) {
        let pts = match self {
            Segment::Poly(b) => &mut b.points,
            Segment::Rational(r) => &mut r.points,
        };
        for p in pts {
            *p = t.transform_point2(*p);
        }
    }
}

/// A chain of Bézier segments, each starting where the previous one ends.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BezierPath {
    /// The segments, in order.
    pub segments: Vec<Segment>,
}

impl BezierPath {
    /// A path of the given segments.
    pub fn new(segments: Vec<Segment>) -> BezierPath {
        BezierPath { segments }
    }

    /// Start of the first segment.
    pub fn start(&self) -> Option<Point> {
        self.segments.first().map(Segment::start)
    }

    /// End of the last segment.
    pub fn end(&self) -> Option<Point> {
        self.segments.last().map(Segment::end)
    }

    /// Maps every segment by an affine transform (exact).
    pub fn transform(&mut self, t: &crate::geom::Affine) {
        for s in &mut self.segments {
            s.transform(t);
        }
    }
}

// Both kinds of segment are curves; their Bézier form is the segment itself.
impl Curve for Bezier {
    fn domain(&self) -> (f64, f64) {
        (0.0, 1.0)
    }
    fn eval(&self, t: f64) -> Point {
        Bezier::eval(self, t)
    }
    fn deriv(&self, t: f64) -> Point {
        Bezier::deriv(self, t)
    }
    fn to_bezier(&self) -> BezierPath {
        BezierPath::new(vec![Segment::Poly(self.clone())])
    }
}

impl Curve for RationalBezier {
    fn domain(&self) -> (f64, f64) {
        (0.0, 1.0)
    }
    fn eval(&self, t: f64) -> Point {
        RationalBezier::eval(self, t)
    }
    fn deriv(&self, t: f64) -> Point {
        RationalBezier::deriv(self, t)
    }
    fn to_bezier(&self) -> BezierPath {
        BezierPath::new(vec![Segment::Rational(self.clone())])
    }
}
