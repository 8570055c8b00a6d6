//! Text layout: lines of glyphs set at a point (aligned, anchored, rotated, slanted), or along a
//! path, into polylines in page millimetres (y down).
//!
//! Each character's glyph is placed by one affine map from its normalised units (cap height 1,
//! y up) to the page: scale by the cap height (`size`) with y turned down, shear by the slant,
//! translate to its cell on the line, then the line's own rotation and position. Cells follow each
//! other by the glyph's advance (`right − left`, as the Hershey data gives it: the data has no
//! kerning pairs) plus `letter_spacing`. The work is one pass over the characters and one over
//! the points (a path adds a binary search per glyph), and the text's length is capped
//! ([`MAX_TEXT_CHARS`]) before any of it.

use super::face::{Coverage, Face, Glyph, DESCENDER};
use crate::error::{Error, Result};
use crate::geom::{Affine, Point, Polyline};
use std::collections::BTreeMap;

/// The longest text set, in characters: beyond any label a pen would draw, refused before any work.
pub const MAX_TEXT_CHARS: usize = 1_000_000;
/// The largest cap height, mm (the page's coordinate limit).
pub const MAX_SIZE_MM: f64 = crate::geom::COORDINATE_LIMIT;
/// The largest slant, degrees either way.
pub const MAX_SLANT_DEG: f64 = 80.0;
/// Tab stops are every this many spaces.
pub const TAB_SPACES: f64 = 4.0;

/// Horizontal alignment of each line about the text's point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Align {
    /// Lines start at the point.
    #[default]
    Left,
    /// Lines are centred on the point (by their advance width, as SVG's `text-anchor="middle"`).
    Centre,
    /// Lines end at the point.
    Right,
}

impl Align {
    /// Parses `left`, `center`/`centre`/`middle`, `right` (also SVG's `start`/`end`).
    pub fn parse(s: &str) -> Option<Align> {
        match s.trim().to_ascii_lowercase().as_str() {
            "left" | "start" => Some(Align::Left),
            "center" | "centre" | "middle" => Some(Align::Centre),
            "right" | "end" => Some(Align::Right),
            _ => None,
        }
    }
}

/// Which height of the text block lies at the text's point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Anchor {
    /// The first line's baseline.
    #[default]
    Baseline,
    /// The first line's cap height.
    Top,
    /// Halfway between the first line's cap height and the last line's baseline (the middle of
    /// the capitals of a single line).
    Middle,
    /// The last line's descender line (nothing hangs below it).
    Bottom,
}

impl Anchor {
    /// Parses `baseline`, `top`, `middle`/`center`/`centre`, `bottom`.
    pub fn parse(s: &str) -> Option<Anchor> {
        match s.trim().to_ascii_lowercase().as_str() {
            "baseline" => Some(Anchor::Baseline),
            "top" => Some(Anchor::Top),
            "middle" | "center" | "centre" => Some(Anchor::Middle),
            "bottom" => Some(Anchor::Bottom),
            _ => None,
        }
    }
}

/// How text is set.
#[derive(Clone, Copy, Debug)]
pub struct TextStyle {
    /// The face.
    pub face: &'static Face,
    /// Cap height, mm.
    pub size: f64,
    /// Alignment of each line.
    pub align: Align,
    /// Which height of the block lies at the point.
    pub anchor: Anchor,
    /// Distance between baselines, in cap heights (default 1.6; Hershey's own line is 32 units
    /// to a 21-unit cap, 1.52).
    pub line_spacing: f64,
    /// Rotation of the whole text about its point, degrees, clockwise on the page (as SVG
    /// measures angles). Along a path, added to each glyph's tangent.
    pub rotate_deg: f64,
    /// Slant, degrees: positive leans the tops of the letters to the right (an oblique).
    pub slant_deg: f64,
    /// Extra space after each character, mm (may be negative).
    pub letter_spacing: f64,
}

impl Default for TextStyle {
    fn default() -> Self {
        TextStyle::new(Face::default_face(), 5.0)
    }
}

impl TextStyle {
    /// Left-aligned on the baseline, upright, in `face` at `size` mm cap height.
    pub fn new(face: &'static Face, size: f64) -> TextStyle {
        TextStyle {
            face,
            size,
            align: Align::Left,
            anchor: Anchor::Baseline,
            line_spacing: 1.6,
            rotate_deg: 0.0,
            slant_deg: 0.0,
            letter_spacing: 0.0,
        }
    }

    /// Checks every number: a size that is positive and at most [`MAX_SIZE_MM`], finite angles,
    /// a slant within ±[`MAX_SLANT_DEG`], finite spacings. The message names the value.
    pub fn check(&self) -> Result<()> {
        match self.problem() {
            None => Ok(()),
            Some((_, m)) => Err(Error::input(m)),
        }
    }

    /// The first value [`TextStyle::check`] refuses, as the field's name (`size`, `line_spacing`,
    /// `rotate_deg`, `slant_deg`, `letter_spacing`) and the message, for callers that name their
    /// own keys.
    pub fn problem(&self) -> Option<(&'static str, String)> {
        if !(self.size.is_finite() && self.size > 0.0 && self.size <= MAX_SIZE_MM) {
            return Some((
                "size",
                format!("text size {} mm: give a cap height above 0 and up to {MAX_SIZE_MM} mm", self.size),
            ));
        }
        if !(self.line_spacing.is_finite() && self.line_spacing.abs() <= 1000.0) {
            return Some((
                "line_spacing",
                format!(
                    "line spacing {}: give a number of cap heights from -1000 to 1000",
                    self.line_spacing
                ),
            ));
        }
        if !self.rotate_deg.is_finite() {
            return Some(("rotate_deg", format!("text rotation {}: give a finite angle", self.rotate_deg)));
        }
        if !(self.slant_deg.is_finite() && self.slant_deg.abs() <= MAX_SLANT_DEG) {
            return Some((
                "slant_deg",
                format!(
                    "slant {}°: give an angle from -{MAX_SLANT_DEG} to {MAX_SLANT_DEG} degrees",
                    self.slant_deg
                ),
            ));
        }
        if !(self.letter_spacing.is_finite() && self.letter_spacing.abs() <= MAX_SIZE_MM) {
            return Some((
                "letter_spacing",
                format!(
                    "letter spacing {} mm: give a finite length up to {MAX_SIZE_MM} mm",
                    self.letter_spacing
                ),
            ));
        }
        None
    }
}

/// Set text: its strokes on the page and what the user should be told.
#[derive(Clone, Debug, Default)]
pub struct TextLayout {
    /// The strokes, glyph by glyph in reading order, in page mm.
    pub strokes: Vec<Polyline>,
    /// Warnings: missing glyphs, substitutions, skipped control characters, text longer than its
    /// path. Each is one line, without the caller's context.
    pub warnings: Vec<String>,
    /// The number of lines.
    pub lines: usize,
    /// The advance width of the widest line, mm.
    pub width: f64,
}

/// Refuses text longer than [`MAX_TEXT_CHARS`], before any other work (the byte length bounds
/// the count first, so a huge string is not even counted in full).
pub fn check_length(text: &str) -> Result<()> {
    let too_long = |n: String| {
        Error::input(format!(
            "text of {n} characters is longer than the {MAX_TEXT_CHARS} penplot sets in one label: split it"
        ))
    };
    if text.len() > 4 * MAX_TEXT_CHARS {
        return Err(too_long(format!("more than {}", text.len() / 4)));
    }
    let n = text.chars().count();
    if n > MAX_TEXT_CHARS {
        return Err(too_long(n.to_string()));
    }
    Ok(())
}

/// What one character of a line is.
#[derive(Clone, Copy, Debug)]
pub enum Slot<'a> {
    /// A glyph to draw.
    Glyph(&'a Glyph),
    /// An empty cell of this advance, in cap heights (a missing glyph, a tab).
    Gap(f64),
    /// Nothing: a control character, skipped.
    Skip,
}

/// Looks up characters in a face and keeps count of what the user should hear about: characters
/// with no glyph, substitutions, control characters. Used by every layout (and by the HP-GL
/// label interpreter, so its warnings read the same).
///
/// ```
/// use penplot::text::{Face, Setter, Slot};
/// let mut s = Setter::new(Face::default_face());
/// assert!(matches!(s.slot('A'), Slot::Glyph(_)));
/// assert!(matches!(s.slot('\u{7}'), Slot::Skip));
/// assert!(matches!(s.slot('\u{2603}'), Slot::Gap(_)));
/// let w = s.warnings();
/// assert_eq!(w.len(), 2);
/// assert!(w[0].contains("U+2603") && w[1].contains("control"));
/// ```
pub struct Setter<'f> {
    face: &'f Face,
    missing: BTreeMap<char, usize>,
    substituted: BTreeMap<char, &'static str>,
    controls: BTreeMap<char, usize>,
}

impl<'f> Setter<'f> {
    /// A setter for `face`.
    pub fn new(face: &'f Face) -> Setter<'f> {
        Setter { face, missing: BTreeMap::new(), substituted: BTreeMap::new(), controls: BTreeMap::new() }
    }

    /// The face.
    pub fn face(&self) -> &'f Face {
        self.face
    }

    /// What `c` is in the face. Control characters (C0, DEL, C1) are skipped; a character the face
    /// has no glyph for is a gap the width of a space. Line breaks and tabs are the caller's.
    pub fn slot(&mut self, c: char) -> Slot<'f> {
        if c.is_control() {
            *self.controls.entry(c).or_insert(0) += 1;
            return Slot::Skip;
        }
        match self.face.glyph_ref(c) {
            Some((g, cov)) => {
                if let Coverage::Substituted(s) = cov {
                    self.substituted.insert(c, s);
                }
                Slot::Glyph(g)
            }
            None => {
                *self.missing.entry(c).or_insert(0) += 1;
                Slot::Gap(self.face.space_advance())
            }
        }
    }

    /// The warnings so far, one line each (at most eight characters named in each).
    pub fn warnings(&self) -> Vec<String> {
        let name = |c: char| format!("'{c}' (U+{:04X})", c as u32);
        let list = |m: &mut dyn Iterator<Item = String>, n: usize| {
            let v: Vec<String> = m.take(8).collect();
            let more = if n > 8 { format!(" and {} more", n - 8) } else { String::new() };
            format!("{}{more}", v.join(", "))
        };
        let mut w = Vec::new();
        if !self.missing.is_empty() {
            let total: usize = self.missing.values().sum();
            w.push(format!(
                "{total} character(s) have no glyph in {} and were left as spaces: {}",
                self.face.name,
                list(&mut self.missing.keys().map(|c| name(*c)), self.missing.len())
            ));
        }
        if !self.substituted.is_empty() {
            w.push(format!(
                "{} has no glyph for {} character(s), set as look-alikes: {}",
                self.face.name,
                self.substituted.len(),
                list(
                    &mut self.substituted.iter().map(|(c, s)| format!("'{c}' as '{s}'")),
                    self.substituted.len()
                )
            ));
        }
        if !self.controls.is_empty() {
            let total: usize = self.controls.values().sum();
            w.push(format!(
                "{total} control character(s) skipped: {}",
                list(&mut self.controls.keys().map(|c| format!("U+{:04X}", *c as u32)), self.controls.len())
            ));
        }
        w
    }
}

/// One character of a line, ready to place: its glyph (if any) and its cell.
struct Cell<'a> {
    glyph: Option<&'a Glyph>,
    /// Where the cell starts along the line, mm.
    x: f64,
    /// Its advance, mm.
    advance: f64,
}

/// The advance width of each line of `text` in `style` without its letter spacing, mm (the
/// lines of [`split_lines`]).
pub(crate) fn line_widths(text: &str, style: &TextStyle) -> Vec<f64> {
    let mut plain = *style;
    plain.letter_spacing = 0.0;
    let mut setter = Setter::new(style.face);
    lines(text, &plain, &mut setter).into_iter().map(|(_, w)| w).collect()
}

/// Splits text into lines (at `\n`, `\r\n`, `\r`, U+2028 and U+2029) and each line into cells;
/// returns the lines with their advance widths (the last character's letter spacing not counted).
fn lines<'a>(text: &str, style: &TextStyle, setter: &mut Setter<'a>) -> Vec<(Vec<Cell<'a>>, f64)> {
    let size = style.size;
    let mut out = Vec::new();
    for line in split_lines(text) {
        let mut cells = Vec::new();
        let mut x = 0.0;
        let mut last_spacing = 0.0;
        for c in line.chars() {
            let (glyph, advance) = if c == '\t' {
                let stop = TAB_SPACES * setter.face().space_advance() * size;
                let next = ((x / stop).floor() + 1.0) * stop;
                (None, next - x)
            } else {
                match setter.slot(c) {
                    Slot::Glyph(g) => (Some(g), g.advance() * size),
                    Slot::Gap(a) => (None, a * size),
                    Slot::Skip => continue,
                }
            };
            cells.push(Cell { glyph, x, advance });
            x += advance + style.letter_spacing;
            last_spacing = style.letter_spacing;
        }
        let width = if cells.is_empty() { 0.0 } else { x - last_spacing };
        out.push((cells, width));
    }
    out
}

/// The lines of `text`: broken at `\n`, `\r\n`, `\r`, U+2028 and U+2029.
pub(crate) fn split_lines(text: &str) -> impl Iterator<Item = &str> {
    text.split('\n').flat_map(|l| l.strip_suffix('\r').unwrap_or(l).split(['\r', '\u{2028}', '\u{2029}']))
}

/// The baseline of line `k` below the text's point (mm, y down), for `n` lines, after the anchor.
pub(crate) fn baseline(style: &TextStyle, k: usize, n: usize) -> f64 {
    let pitch = style.line_spacing * style.size;
    let last = (n.saturating_sub(1)) as f64 * pitch;
    let shift = match style.anchor {
        Anchor::Baseline => 0.0,
        Anchor::Top => style.size,
        Anchor::Middle => (style.size - last) / 2.0,
        Anchor::Bottom => -(last + DESCENDER * style.size),
    };
    k as f64 * pitch + shift
}

/// The map from a glyph's units (cap height 1, y up, origin on its baseline) to a line's own mm
/// (y down) for a cell starting at `x` on a baseline at `y`: scale by the cap height `size` with
/// y turned down, shear by `slant_deg` (tops to the right), and put the cell's start (the glyph's
/// left bearing) at `x`. Every layout places glyphs with it; compose it with the line's own
/// rotation and position.
///
/// ```
/// use penplot::geom::Point;
/// let h = penplot::text::Face::default_face().glyph('H').unwrap();
/// let t = penplot::text::cell_map(&h, 21.0, 0.0, 100.0, 50.0);
/// // The left stem's foot: 7 units left of the origin, whose cell starts 11 units left of it.
/// assert_eq!(t.transform_point2(Point::new(-7.0 / 21.0, 0.0)), Point::new(104.0, 50.0));
/// assert_eq!(t.transform_point2(Point::new(-7.0 / 21.0, 1.0)), Point::new(104.0, 29.0));
/// ```
pub fn cell_map(glyph: &Glyph, size: f64, slant_deg: f64, x: f64, y: f64) -> Affine {
    let s = size;
    let shear = slant_deg.to_radians().tan();
    // (gx, gy) ↦ (x + (gx − left)·s + shear·gy·s, y − gy·s)
    Affine::from_cols_array(&[s, 0.0, shear * s, -s, x - glyph.left * s, y])
}

/// Appends a glyph's strokes mapped by `t` (a stroke of one vertex becomes a dot of two).
pub fn push_glyph(glyph: &Glyph, t: &Affine, out: &mut Vec<Polyline>) {
    for s in &glyph.strokes {
        let mut pts: Vec<Point> = s.iter().map(|p| t.transform_point2(*p)).collect();
        if pts.len() == 1 {
            pts.push(pts[0]);
        }
        if pts.len() >= 2 {
            out.push(Polyline::new(pts));
        }
    }
}

/// Lays out `text` at `at` (page mm, y down): lines broken at newlines, each aligned by
/// `style.align` about `at`, the block placed by `style.anchor`, then rotated about `at` by
/// `style.rotate_deg`. Tabs advance to the next stop every [`TAB_SPACES`] spaces; control
/// characters are skipped and characters the face lacks are left as spaces, each with a warning.
///
/// Why the alignment holds exactly: a line's width is the sum of its cells' advances and the
/// letter spacing between them, and the same cells are then placed at those offsets, so a centred
/// line's cells run from −width/2 to +width/2 about the point (before rotation).
///
/// ```
/// use penplot::geom::Point;
/// use penplot::text::{layout, Align, Anchor, Face, TextStyle};
/// // "HHH" in hershey-sans, 10 mm capitals, centred on (100, 50) by the middle of the capitals.
/// let mut style = TextStyle::new(Face::by_name("sans").unwrap(), 10.0);
/// style.align = Align::Centre;
/// style.anchor = Anchor::Middle;
/// let t = layout("HHH", Point::new(100.0, 50.0), &style)?;
/// assert_eq!(t.strokes.len(), 9); // three strokes an H
/// let b = t.strokes.iter().fold(penplot::geom::Rect::EMPTY, |r, p| r.union(&p.bounds()));
/// // Each H is 22 units wide with its stems at ±7 units: the ink spans 66 − 2·4 units.
/// let unit = 10.0 / 21.0;
/// assert!((b.width() - 58.0 * unit).abs() < 1e-9 && (b.height() - 10.0).abs() < 1e-9);
/// assert!((b.center() - Point::new(100.0, 50.0)).length() < 1e-9);
/// assert!(t.warnings.is_empty());
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn layout(text: &str, at: Point, style: &TextStyle) -> Result<TextLayout> {
    check_length(text)?;
    style.check()?;
    if !at.is_finite() {
        return Err(Error::input(format!("text position ({}, {}) is not finite", at.x, at.y)));
    }
    let mut setter = Setter::new(style.face);
    let lines = lines(text, style, &mut setter);
    let n = lines.len();
    let place = Affine::from_translation(at) * Affine::from_angle(style.rotate_deg.to_radians());
    let mut out = TextLayout { lines: n, ..TextLayout::default() };
    for (k, (cells, width)) in lines.iter().enumerate() {
        out.width = out.width.max(*width);
        let x0 = match style.align {
            Align::Left => 0.0,
            Align::Centre => -width / 2.0,
            Align::Right => -width,
        };
        let y = baseline(style, k, n);
        for cell in cells {
            if let Some(g) = cell.glyph {
                let t = place * cell_map(g, style.size, style.slant_deg, x0 + cell.x, y);
                push_glyph(g, &t, &mut out.strokes);
            }
        }
    }
    out.warnings = setter.warnings();
    Ok(out)
}

/// A polyline measured by arc length, for placing glyphs along it.
///
/// ```
/// use penplot::geom::Point;
/// let path = [Point::ZERO, Point::new(10.0, 0.0), Point::new(10.0, 10.0)];
/// let m = penplot::text::PathMeasure::new(&path)?;
/// assert_eq!(m.length(), 20.0);
/// assert_eq!(m.point(15.0), Point::new(10.0, 5.0));
/// assert_eq!(m.point(-2.0), Point::new(-2.0, 0.0)); // beyond the start, straight on
/// # Ok::<(), penplot::Error>(())
/// ```
pub struct PathMeasure<'a> {
    pts: &'a [Point],
    /// Arc length at each vertex.
    at: Vec<f64>,
}

impl<'a> PathMeasure<'a> {
    /// Measures `path`: at least two finite points, and a length above zero.
    pub fn new(path: &'a [Point]) -> Result<PathMeasure<'a>> {
        if path.len() < 2 || path.iter().any(|p| !p.is_finite()) {
            return Err(Error::input("a text path needs at least two finite points"));
        }
        let mut at = Vec::with_capacity(path.len());
        let mut s = 0.0;
        at.push(0.0);
        for w in path.windows(2) {
            s += w[0].distance(w[1]);
            at.push(s);
        }
        if !(s > 0.0 && s.is_finite()) {
            return Err(Error::input("the text path has no length"));
        }
        Ok(PathMeasure { pts: path, at })
    }

    /// The path's length.
    pub fn length(&self) -> f64 {
        self.at.last().copied().unwrap_or(0.0)
    }

    /// The point at arc length `s` (a binary search); beyond either end, straight on along the
    /// end segment.
    pub fn point(&self, s: f64) -> Point {
        let n = self.pts.len();
        // The segment holding s (the first or last one beyond the ends).
        let i = self.at.partition_point(|&a| a <= s).clamp(1, n - 1);
        let (a, b) = (self.pts[i - 1], self.pts[i]);
        let len = self.at[i] - self.at[i - 1];
        if len <= 0.0 {
            return a;
        }
        a + (b - a) * ((s - self.at[i - 1]) / len)
    }

    /// Where a glyph whose cell spans `mid ± half` along the path stands: the point at `mid`, and
    /// the direction (radians, from +x toward +y) of the chord across the cell.
    pub fn frame(&self, mid: f64, half: f64) -> (Point, f64) {
        let h = half.max(1e-6);
        let d = self.point(mid + h) - self.point(mid - h);
        let angle = if d.length() > 0.0 { d.y.atan2(d.x) } else { 0.0 };
        (self.point(mid), angle)
    }
}

/// Lays out `text` along `path` (page mm): each glyph's cell centred at its arc length along the
/// path, on the baseline, rotated to the direction of the chord across its cell (which follows
/// the tangent of a smooth path and is steadier on a sharply bent one). `style.align` places the
/// text at the start, the middle or the end of the path; `style.anchor` and further lines offset
/// it across the path (a line's baseline runs along the path, later lines on the right of the
/// direction of travel, i.e. below when the path runs left to right); `style.rotate_deg` turns
/// each glyph further. Text longer than the path continues straight on past its end, with a
/// warning. `at`, when given, is the arc length (mm) of the point the alignment refers to, as
/// SVG's `startOffset`: the text starts, is centred or ends there; without it, that point is the
/// path's start, middle or end.
///
/// ```
/// use penplot::geom::Point;
/// use penplot::text::{layout_on_path, Face, TextStyle};
/// // Along a straight path the result is the same as set at the path's start.
/// let style = TextStyle::new(Face::default_face(), 5.0);
/// let path = [Point::new(10.0, 20.0), Point::new(200.0, 20.0)];
/// let along = layout_on_path("Hello", &path, None, &style)?;
/// let flat = penplot::text::layout("Hello", path[0], &style)?;
/// for (a, b) in along.strokes.iter().zip(&flat.strokes) {
///     for (p, q) in a.points.iter().zip(&b.points) {
///         assert!((*p - *q).length() < 1e-9);
///     }
/// }
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn layout_on_path(text: &str, path: &[Point], at: Option<f64>, style: &TextStyle) -> Result<TextLayout> {
    check_length(text)?;
    style.check()?;
    if at.is_some_and(|a| !(a.is_finite() && a.abs() <= MAX_SIZE_MM)) {
        return Err(Error::input(format!(
            "text offset {} mm along the path is not a finite length",
            at.unwrap_or(0.0)
        )));
    }
    let m = PathMeasure::new(path)?;
    let total = m.length();
    let mut setter = Setter::new(style.face);
    let lines = lines(text, style, &mut setter);
    let n = lines.len();
    let mut out = TextLayout { lines: n, ..TextLayout::default() };
    let mut overflow: f64 = 0.0;
    let extra = style.rotate_deg.to_radians();
    for (k, (cells, width)) in lines.iter().enumerate() {
        out.width = out.width.max(*width);
        let s0 = match (style.align, at) {
            (Align::Left, None) => 0.0,
            (Align::Centre, None) => (total - width) / 2.0,
            (Align::Right, None) => total - width,
            (Align::Left, Some(a)) => a,
            (Align::Centre, Some(a)) => a - width / 2.0,
            (Align::Right, Some(a)) => a - width,
        };
        overflow = overflow.max(s0 + width - total).max(-s0);
        let y = baseline(style, k, n);
        for cell in cells {
            let Some(g) = cell.glyph else { continue };
            let half = cell.advance / 2.0;
            let mid = s0 + cell.x + half;
            let (p, angle) = m.frame(mid, half);
            let t = Affine::from_translation(p)
                * Affine::from_angle(angle + extra)
                * cell_map(g, style.size, style.slant_deg, -half, y);
            push_glyph(g, &t, &mut out.strokes);
        }
    }
    out.warnings = setter.warnings();
    if overflow > 1e-9 {
        out.warnings.push(format!(
            "the text runs {overflow:.1} mm past the ends of its {total:.1} mm path: it continues straight on"
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(t: &TextLayout) -> crate::geom::Rect {
        t.strokes.iter().fold(crate::geom::Rect::EMPTY, |r, p| r.union(&p.bounds()))
    }

    #[test]
    fn anchors_put_the_named_height_at_the_point() {
        let mut st = TextStyle::new(Face::default_face(), 21.0);
        let at = Point::new(0.0, 0.0);
        for (anchor, top, bottom) in
            [(Anchor::Baseline, -21.0, 0.0), (Anchor::Top, 0.0, 21.0), (Anchor::Middle, -10.5, 10.5)]
        {
            st.anchor = anchor;
            let b = bounds(&layout("H", at, &st).unwrap());
            assert!((b.min.y - top).abs() < 1e-9 && (b.max.y - bottom).abs() < 1e-9, "{anchor:?} {b:?}");
        }
        st.anchor = Anchor::Bottom;
        let b = bounds(&layout("H", at, &st).unwrap());
        assert!((b.max.y + 7.0).abs() < 1e-9, "{b:?}");
    }

    #[test]
    fn lines_stack_by_the_line_spacing_and_align() {
        let mut st = TextStyle::new(Face::default_face(), 10.0);
        st.align = Align::Right;
        let t = layout("H\nHH", Point::new(50.0, 0.0), &st).unwrap();
        assert_eq!(t.lines, 2);
        // Both lines end at x = 50 (less the H's right bearing of 4 units).
        let unit = 10.0 / 21.0;
        for (i, s) in t.strokes.iter().enumerate() {
            let b = s.bounds();
            assert!(b.max.x <= 50.0 - 4.0 * unit + 1e-9, "{i}");
        }
        let b = bounds(&t);
        assert!((b.max.y - 16.0).abs() < 1e-9 && (b.min.y + 10.0).abs() < 1e-9, "{b:?}");
    }

    #[test]
    fn slant_leans_the_tops_right() {
        let mut st = TextStyle::new(Face::default_face(), 10.0);
        st.slant_deg = 45.0;
        let upright = bounds(&layout("I", Point::ZERO, &TextStyle::new(Face::default_face(), 10.0)).unwrap());
        let leaning = layout("I", Point::ZERO, &st).unwrap();
        let stem = &leaning.strokes[0].points;
        // The stem's top (y = −10) is 10 mm right of its foot.
        let (top, foot) = if stem[0].y < stem[1].y { (stem[0], stem[1]) } else { (stem[1], stem[0]) };
        assert!((top.x - foot.x - 10.0).abs() < 1e-9 && (foot.x - upright.min.x).abs() < 1e-9);
    }

    #[test]
    fn rotation_turns_about_the_point() {
        let mut st = TextStyle::new(Face::default_face(), 10.0);
        st.rotate_deg = 90.0;
        let b = bounds(&layout("HHH", Point::new(10.0, 10.0), &st).unwrap());
        // Clockwise on the page: the text now runs down from the point, its tops to the right.
        assert!(b.min.y > 10.0 && b.min.x >= 10.0 - 1e-9 && b.max.x <= 20.0 + 1e-9, "{b:?}");
    }

    #[test]
    fn letter_spacing_widens_between_letters_only() {
        let mut st = TextStyle::new(Face::default_face(), 21.0);
        let w0 = layout("HH", Point::ZERO, &st).unwrap().width;
        st.letter_spacing = 3.0;
        let w1 = layout("HH", Point::ZERO, &st).unwrap().width;
        assert!((w0 - 44.0).abs() < 1e-9 && (w1 - 47.0).abs() < 1e-9);
    }

    #[test]
    fn tabs_and_controls() {
        let st = TextStyle::new(Face::default_face(), 21.0);
        let t = layout("\tH\u{1}", Point::ZERO, &st).unwrap();
        // A tab to the first stop: four spaces of 16 units.
        assert!((bounds(&t).min.x - (64.0 + 4.0)).abs() < 1e-9);
        assert_eq!(t.warnings.len(), 1);
        assert!(t.warnings[0].contains("U+0001"));
    }

    #[test]
    fn bad_styles_and_lengths_are_refused() {
        let f = Face::default_face();
        for size in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e9] {
            let e = layout("x", Point::ZERO, &TextStyle::new(f, size)).unwrap_err();
            assert!(e.message.contains("text size"), "{}", e.message);
        }
        let mut st = TextStyle::new(f, 5.0);
        st.slant_deg = 89.0;
        assert!(layout("x", Point::ZERO, &st).is_err());
        let long = "x".repeat(MAX_TEXT_CHARS + 1);
        assert!(layout(&long, Point::ZERO, &TextStyle::new(f, 5.0)).unwrap_err().message.contains("longer"));
        assert!(layout("x", Point::new(f64::NAN, 0.0), &TextStyle::new(f, 5.0)).is_err());
    }

    #[test]
    fn along_a_circle_glyphs_stand_on_the_arc() {
        // A circle of radius 50 run clockwise on the page (the top arc runs left to right).
        let n = 720;
        let c = Point::new(100.0, 100.0);
        let path: Vec<Point> = (0..=n)
            .map(|k| {
                let t = std::f64::consts::PI * (1.0 + k as f64 / n as f64);
                c + Point::new(50.0 * t.cos(), 50.0 * t.sin())
            })
            .collect();
        let mut st = TextStyle::new(Face::default_face(), 5.0);
        st.align = Align::Centre;
        let t = layout_on_path("HHHHH", &path, None, &st).unwrap();
        assert!(t.warnings.is_empty(), "{:?}", t.warnings);
        // Every H's stems run radially: their feet at radius 50, their tops at 55.
        for s in t.strokes.iter().step_by(3).take(5) {
            let (a, b) = (s.points[0], s.points[1]);
            let (ra, rb) = ((a - c).length(), (b - c).length());
            assert!((ra.max(rb) - 55.0).abs() < 0.05 && (ra.min(rb) - 50.0).abs() < 0.05, "{ra} {rb}");
        }
        // Centred: the middle H's cross bar straddles the top of the circle.
        let bar = &t.strokes[8].points;
        assert!(((bar[0].x + bar[1].x) / 2.0 - 100.0).abs() < 1e-6);
    }

    #[test]
    fn overlong_text_on_a_path_warns() {
        let st = TextStyle::new(Face::default_face(), 5.0);
        let t = layout_on_path("HHHHHHHHHH", &[Point::ZERO, Point::new(10.0, 0.0)], None, &st).unwrap();
        assert!(t.warnings.iter().any(|w| w.contains("past the ends")));
        assert!(layout_on_path("H", &[Point::ZERO, Point::ZERO], None, &st).is_err());
        assert!(layout_on_path("H", &[Point::ZERO], None, &st).is_err());
    }
}
