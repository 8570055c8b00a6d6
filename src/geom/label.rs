use super::{Affine, Point, Rect};

/// A line of text the plotter draws itself, in its own character font (HP-GL `LB`, `--text
/// native`), kept as text through the pipeline until a writer that speaks labels emits it (every
/// other writer draws it as the strokes the plotter would, [`crate::text::native`]).
///
/// It is held as a frame in page millimetres — its point and two vectors — so that any affine map
/// (a scene transform, `--fit`, the plotter's own axes) carries it exactly: a character at
/// `(gx, gy)`, in character widths along the baseline and cap heights up, lies at
/// `at + gx·along + gy·up` before the origin's shift. A slant leans `up` toward `along`.
///
/// ```
/// use penplot::geom::{Affine, Label, Point};
/// let mut l = Label::new("HELLO", Point::new(10.0, 20.0), 5.0, 0.0, 0.0, 1);
/// assert_eq!((l.along, l.up), (Point::new(5.0 * 19.0 / 27.0, 0.0), Point::new(0.0, -5.0)));
/// l.transform(&Affine::from_scale(Point::splat(2.0)));
/// assert_eq!((l.at, l.cap_height()), (Point::new(20.0, 40.0), 10.0));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// The text: printable ASCII (the plotter's standard character set), one line.
    pub text: String,
    /// The label's point, page mm: where [`Label::origin`] puts it on the label.
    pub at: Point,
    /// One character width along the baseline, page mm (a vector).
    pub along: Point,
    /// From the baseline to the top of the capitals, page mm (a vector; up on the page is −y).
    pub up: Point,
    /// Where `at` lies on the label, numbered as HP-GL's `LO`: 1, 2, 3 at the left on the
    /// baseline, the middle and the top of the capitals; 4–6 the same at the centre of the line;
    /// 7–9 at its right end.
    pub origin: u8,
    /// Extra space between characters, in character spaces — cells of 1.5 widths (HP-GL `ES`;
    /// may be negative). [`Label::set_letter_spacing`] sets it in mm.
    pub extra: f64,
}

/// HP's own proportion of character width to cap height (0.19 × 0.27 cm after `IN`), which
/// [`Label::new`] keeps at any size.
pub const LABEL_WIDTH_PER_CAP: f64 = 19.0 / 27.0;

impl Label {
    /// A label of `cap` mm capitals (HP's width to height), turned `rotate_deg` clockwise on the
    /// page, slanted `slant_deg` (tops to the right), with `at` at LO position `origin`.
    pub fn new(text: &str, at: Point, cap: f64, rotate_deg: f64, slant_deg: f64, origin: u8) -> Label {
        let r = Affine::from_angle(rotate_deg.to_radians());
        let shear = slant_deg.to_radians().tan();
        Label {
            text: text.to_string(),
            at,
            along: r.transform_vector2(Point::new(cap * LABEL_WIDTH_PER_CAP, 0.0)),
            up: r.transform_vector2(Point::new(shear * cap, -cap)),
            origin: origin.clamp(1, 9),
            extra: 0.0,
        }
    }

    /// The label with its character width set so that its line is `length` mm long — `n` cells
    /// of 1.5 widths, less the last one's half width, plus its extra space — kept within 0.5 and
    /// 1 cap height (HP's own is 0.7), so that a label takes about the room of the same line set
    /// in a stroke face. Its extra space (`ES`, in character spaces) is kept in mm.
    pub fn with_length(mut self, length: f64) -> Label {
        let n = self.text.chars().count() as f64;
        let cap = self.cap_height();
        let w = self.along.length();
        if n == 0.0 || w == 0.0 || !(length.is_finite() && length > 0.0) {
            return self;
        }
        let spacing = self.extra * 1.5 * w * (n - 1.0);
        let target = ((length - spacing) / (1.5 * n - 0.5)).clamp(0.5 * cap, cap);
        self.along *= target / w;
        self.extra *= w / target;
        self
    }

    /// Sets the extra space between characters to `mm` (as `ES`, in character spaces).
    pub fn set_letter_spacing(&mut self, mm: f64) {
        let w = self.along.length();
        self.extra = if w > 0.0 { mm / (1.5 * w) } else { 0.0 };
    }

    /// Maps the label by `t`: its point as a point, its vectors by the linear part.
    pub fn transform(&mut self, t: &Affine) {
        self.at = t.transform_point2(self.at);
        self.along = t.transform_vector2(self.along);
        self.up = t.transform_vector2(self.up);
    }

    /// The cap height, mm: the part of `up` across the baseline.
    pub fn cap_height(&self) -> f64 {
        let a = self.along.length();
        if a == 0.0 {
            return self.up.length();
        }
        (self.along.perp_dot(self.up) / a).abs()
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.at.is_finite() && self.along.is_finite() && self.up.is_finite() && self.extra.is_finite()
    }

    /// The four corners of the label's character cells, page mm: along the line from its first
    /// cell's start to its last character's right edge (1.5 widths a cell, as HP's cell), and
    /// from half a cap height below the baseline (descenders) to the top of the capitals, shifted
    /// by the origin. Every stroke of the label lies inside, whatever the plotter's font.
    pub fn corners(&self) -> [Point; 4] {
        let n = self.text.chars().count() as f64;
        let pitch = 1.5 * (1.0 + self.extra);
        // The last character's cell starts (n − 1) pitches along — behind the first where the
        // extra space is negative enough — and each character is one width wide.
        let last = (n - 1.0).max(0.0) * pitch;
        let (lo, hi) = (last.min(0.0), last.max(0.0) + 1.0);
        let k = self.origin.clamp(1, 9) - 1;
        let shift = [0.0, -0.5, -1.0][(k / 3) as usize] * (last + 1.0).max(0.0);
        let y0 = [0.0, -0.5, -1.0][(k % 3) as usize];
        let p = |x: f64, y: f64| self.at + self.along * (x + shift) + self.up * y;
        [p(lo, y0 - 0.5), p(hi, y0 - 0.5), p(hi, y0 + 1.0), p(lo, y0 + 1.0)]
    }

    /// The bounding box of [`Label::corners`].
    pub fn bounds(&self) -> Rect {
        let mut r = Rect::EMPTY;
        for c in self.corners() {
            r.include(c);
        }
        r
    }
}
