use super::{Affine, Point, Rect};

/// One continuous pen-down stroke: the pen goes down at the first point, moves straight from point to
/// point and lifts after the last. A stroke whose last point equals its first is closed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polyline {
    /// The vertices, in drawing order.
    pub points: Vec<Point>,
}

impl Polyline {
    /// A polyline through `points`.
    pub fn new(points: Vec<Point>) -> Polyline {
        Polyline { points }
    }

    /// Number of straight segments (vertices − 1, or 0).
    pub fn segment_count(&self) -> usize {
        self.points.len().saturating_sub(1)
    }

    /// Whether the last point is the first (exactly).
    pub fn is_closed(&self) -> bool {
        self.points.len() > 2 && self.points.first() == self.points.last()
    }

    /// Total length of the segments, in mm.
    pub fn length(&self) -> f64 {
        self.points.windows(2).map(|w| w[0].distance(w[1])).sum()
    }

    /// The bounding rectangle of the vertices.
    pub fn bounds(&self) -> Rect {
        let mut r = Rect::EMPTY;
        for &p in &self.points {
            r.include(p);
        }
        r
    }

    /// First vertex, if any.
    pub fn start(&self) -> Option<Point> {
        self.points.first().copied()
    }

    /// Last vertex, if any.
    pub fn end(&self) -> Option<Point> {
        self.points.last().copied()
    }

    /// Reverses the drawing direction.
    pub fn reverse(&mut self) {
        self.points.reverse();
    }

    /// Applies an affine transform to every vertex.
    pub fn transform(&mut self, t: &Affine) {
        for p in &mut self.points {
            *p = t.transform_point2(*p);
        }
    }

    /// Appends `p` unless it repeats the last vertex exactly.
    pub fn push_dedup(&mut self, p: Point) {
        if self.points.last() != Some(&p) {
            self.points.push(p);
        }
    }

    /// Whether every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.points.iter().all(|p| p.is_finite())
    }
}
