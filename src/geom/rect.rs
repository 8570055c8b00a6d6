use super::Point;

/// An axis-aligned rectangle; `Rect::EMPTY` is the identity of [`Rect::union`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Smallest corner (left, top on the page).
    pub min: Point,
    /// Largest corner (right, bottom on the page).
    pub max: Point,
}

impl Rect {
    /// The empty rectangle: contains nothing, and `EMPTY ∪ r = r`.
    pub const EMPTY: Rect = Rect {
        min: Point::new(f64::INFINITY, f64::INFINITY),
        max: Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    };

    /// The rectangle spanned by two corners, in any order.
    pub fn from_corners(a: Point, b: Point) -> Rect {
        Rect { min: a.min(b), max: a.max(b) }
    }

    /// Whether the rectangle contains no point.
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y)
    }

    /// Width (0 for an empty rectangle).
    pub fn width(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.max.x - self.min.x
        }
    }

    /// Height (0 for an empty rectangle).
    pub fn height(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.max.y - self.min.y
        }
    }

    /// The centre point.
    pub fn center(&self) -> Point {
        (self.min + self.max) * 0.5
    }

    /// Grows the rectangle to include `p`.
    pub fn include(&mut self, p: Point) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The smallest rectangle containing both.
    pub fn union(&self, other: &Rect) -> Rect {
        Rect { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    /// Whether `p` lies inside or on the border, with a slack of `eps`.
    pub fn contains(&self, p: Point, eps: f64) -> bool {
        p.x >= self.min.x - eps
            && p.x <= self.max.x + eps
            && p.y >= self.min.y - eps
            && p.y <= self.max.y + eps
    }

    /// `[xmin, ymin, xmax, ymax]`, as `stats --json` reports it.
    pub fn to_array(&self) -> [f64; 4] {
        [self.min.x, self.min.y, self.max.x, self.max.y]
    }
}
