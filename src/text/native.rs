//! Text the plotter draws itself (`--text native`): set text as HP-GL labels, their instructions
//! for a plotter, and the strokes the plotter's font gives them.
//!
//! A pen plotter's character generator draws a label from a few bytes (`LB` and the text), far
//! faster than the host could send the strokes. penplot keeps such text as [`Label`]s through
//! the pipeline; the HP-GL writers emit them as `SI`/`DI`/`SL`/`LO`/`ES` and `LB`
//! ([`PlotterLabel`]), and every other consumer draws them with [`label_strokes`], which runs the
//! HP-GL interpreter on those very instructions — so a preview shows what the plotter's font
//! would draw, from the one model of it that the reader and the simulated plotter also use.
//!
//! ```
//! use penplot::geom::{Label, Point};
//! use penplot::text::native::label_strokes;
//! let l = Label::new("HI", Point::new(10.0, 20.0), 4.0, 0.0, 0.0, 1);
//! let strokes = label_strokes(&l);
//! assert_eq!(strokes.len(), 3 + 1); // an H is three strokes, an I one
//! let b = strokes.iter().fold(penplot::geom::Rect::EMPTY, |r, s| r.union(&s.bounds()));
//! // The capitals stand on the baseline at y = 20, 4 mm tall (y down).
//! assert!((b.max.y - 20.0).abs() < 1e-9 && (b.min.y - 16.0).abs() < 1e-9);
//! ```

use super::{layout, Align, TextStyle};
use crate::error::Result;
use crate::geom::{Affine, Drawing, Label, Point, Polyline};
use crate::lang::hpgl::{Event, Interpreter, UNITS_PER_CM};
use std::borrow::Cow;
use std::fmt::Write;

/// The longest line sent as one label: longer lines are drawn as strokes (a plotter's buffer
/// holds an instruction whole, and the smallest hold 256 bytes).
pub const MAX_LABEL_CHARS: usize = 100;

/// Why a line cannot go to the plotter as a label, if it cannot: it must be printable ASCII (the
/// standard character set every HP plotter has) and at most [`MAX_LABEL_CHARS`] long.
pub fn unlabelable(line: &str) -> Option<String> {
    if let Some(c) = line.chars().find(|c| !(' '..='~').contains(c)) {
        return Some(format!(
            "'{}' (U+{:04X}) is not in the plotter's standard character set",
            c.escape_debug(),
            c as u32
        ));
    }
    let n = line.chars().count();
    (n > MAX_LABEL_CHARS).then(|| format!("it is {n} characters long, more than {MAX_LABEL_CHARS}"))
}

/// Text set as labels: the labels, the strokes of the lines that could not be labels, and what
/// the user should be told.
#[derive(Clone, Debug, Default)]
pub struct NativeText {
    /// One label per line, in page mm.
    pub labels: Vec<Label>,
    /// The lines set in the style's face instead (see [`unlabelable`]).
    pub strokes: Vec<Polyline>,
    /// One line each.
    pub warnings: Vec<String>,
}

/// Sets `text` at `at` as [`layout`] would — the same lines, baselines, rotation and slant — but
/// each line as a label in the plotter's font: at the line's point on its baseline (its start,
/// centre or end by `style.align`), with capitals `style.size` tall, as long as the line set in
/// `style.face` ([`Label::with_length`]: a layout made for the face keeps its room), and its
/// letter spacing as `ES`. The plotter aligns each line by its own font's length, which is why the
/// label keeps the alignment rather than a start computed here. A line that cannot be a label
/// ([`unlabelable`]) is set in `style.face` at the same place, with a warning.
///
/// ```
/// use penplot::geom::Point;
/// use penplot::text::{native::layout_native, Align, Face, TextStyle};
/// let mut style = TextStyle::new(Face::default_face(), 5.0);
/// style.align = Align::Centre;
/// let set = layout_native("TITLE\nsub-title", Point::new(100.0, 50.0), &style)?;
/// assert_eq!(set.labels.len(), 2);
/// assert_eq!((set.labels[0].at, set.labels[0].origin), (Point::new(100.0, 50.0), 4));
/// assert_eq!(set.labels[1].at, Point::new(100.0, 58.0)); // 1.6 cap heights below
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn layout_native(text: &str, at: Point, style: &TextStyle) -> Result<NativeText> {
    super::check_length(text)?;
    style.check()?;
    if !at.is_finite() {
        return Err(crate::Error::input(format!("text position ({}, {}) is not finite", at.x, at.y)));
    }
    let lines: Vec<&str> = super::layout::split_lines(text).collect();
    let widths = super::layout::line_widths(text, style);
    let n = lines.len();
    let turn = Affine::from_angle(style.rotate_deg.to_radians());
    let origin = match style.align {
        Align::Left => 1,
        Align::Centre => 4,
        Align::Right => 7,
    };
    let mut out = NativeText::default();
    let mut controls = 0usize;
    for (k, line) in lines.iter().enumerate() {
        // Control characters are skipped, as the stroke layout skips them (a tab stays: it
        // advances to a stop, which a label cannot).
        let kept: String = line.chars().filter(|c| !c.is_control() || *c == '\t').collect();
        controls += line.chars().count() - kept.chars().count();
        let line = kept.as_str();
        if line.is_empty() {
            continue;
        }
        let point = at + turn.transform_vector2(Point::new(0.0, super::layout::baseline(style, k, n)));
        match unlabelable(line) {
            None => {
                let mut l = Label::new(line, point, style.size, style.rotate_deg, style.slant_deg, origin);
                l.set_letter_spacing(style.letter_spacing);
                let length = widths.get(k).copied().unwrap_or(0.0)
                    + style.letter_spacing * (line.chars().count() as f64 - 1.0);
                out.labels.push(l.with_length(length));
            }
            Some(why) => {
                let mut one = *style;
                one.anchor = super::Anchor::Baseline;
                let set = layout(line, point, &one)?;
                out.strokes.extend(set.strokes);
                out.warnings.extend(set.warnings);
                out.warnings.push(format!(
                    "line {} is drawn in {}, not as a label: {why}",
                    k + 1,
                    style.face.name
                ));
            }
        }
    }
    if controls > 0 {
        out.warnings.push(format!("{controls} control character(s) skipped"));
    }
    out.warnings.dedup();
    Ok(out)
}

/// A label as a plotter takes it: its point in plotter units and its `SI`, `DI`, `SL`, `LO`
/// and `ES` parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotterLabel {
    /// The label's point, plotter units.
    pub at: Point,
    /// Character width and cap height, cm (`SI`).
    pub size_cm: Point,
    /// The direction of the baseline, a unit vector in plotter axes (`DI`).
    pub direction: Point,
    /// tan of the slant (`SL`).
    pub slant: f64,
    /// `LO`, 1–9.
    pub origin: u8,
    /// `ES`, in character spaces.
    pub extra: f64,
    /// The text (printable ASCII).
    pub text: String,
}

/// The steepest slant sent (tan 80°, as [`super::MAX_SLANT_DEG`]); a frame sheared further is
/// drawn as strokes.
const MAX_SLANT_TAN: f64 = 5.671_281_819_617_709;

impl PlotterLabel {
    /// The label in plotter axes, through `to_device` (page mm → plotter units). Its `SI` size
    /// is in HP's nominal [`UNITS_PER_CM`], which every HP-GL interpreter (penplot's reader and
    /// simulated plotter, hp2xx) turns back into the same units: a label keeps its size in the
    /// units of the strokes around it, also on a profile whose unit is measured a little off
    /// 0.025 mm (the 7475A's 0.02488 mm, 0.5 %). `None` where a plotter cannot draw it so: the map
    /// mirrors it (a label is never drawn backwards), it is degenerate, sheared beyond 80°, larger
    /// than 10⁸ units or spaced more than 100 characters, or its text cannot be a label.
    ///
    /// Why the parameters are exact: a plotter draws the glyph point (x, y) — character widths
    /// along, cap heights up — at `at + x·w·d + y·h·(n + s·d)`, with `d` the direction and `n` it
    /// turned a quarter counter-clockwise. The map takes the label's frame to two vectors
    /// `along'` and `up'`; `w = |along'|`, `d = along'/w`, `h = up'·n` and `s = (up'·d)/h` solve
    /// that for any affine map that keeps orientation (`h > 0`).
    pub fn new(label: &Label, to_device: impl Fn(Point) -> Point) -> Option<PlotterLabel> {
        if !label.is_finite() || unlabelable(&label.text).is_some() {
            return None;
        }
        let at = to_device(label.at);
        let along = to_device(label.at + label.along) - at;
        let up = to_device(label.at + label.up) - at;
        let w = along.length();
        if !(w > 0.0 && w.is_finite() && at.is_finite()) {
            return None;
        }
        let d = along / w;
        let h = up.dot(d.perp());
        if h.is_nan() || h <= 1e-9 * w {
            return None;
        }
        let slant = up.dot(d) / h;
        // Sizes a plotter takes (the interpreter's own bound, a 250 m character), and extra space
        // of at most a hundred characters either way.
        if slant.abs() > MAX_SLANT_TAN || w.max(h) > 1e8 || label.extra.abs() > 100.0 {
            return None;
        }
        Some(PlotterLabel {
            at,
            size_cm: Point::new(w, h) / UNITS_PER_CM,
            direction: d,
            slant,
            origin: label.origin.clamp(1, 9),
            extra: label.extra,
            text: label.text.clone(),
        })
    }

    /// The set-up instructions (`SI`, `DI`, `SL`, `LO`, `ES`), each ended by `;`.
    pub fn setup(&self) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "SI{},{};DI{},{};SL{};LO{};ES{};",
            num(self.size_cm.x, 4),
            num(self.size_cm.y, 4),
            num(self.direction.x, 6),
            num(self.direction.y, 6),
            num(self.slant, 4),
            self.origin,
            num(self.extra, 4),
        );
        s
    }

    /// The label itself: `LB`, the text, and the default terminator (ETX).
    pub fn lb(&self) -> String {
        format!("LB{}\u{3}", self.text)
    }
}

/// A number with at most `places` decimals and no trailing zeros.
fn num(v: f64, places: usize) -> String {
    let s = format!("{v:.places$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// The strokes the plotter draws for `label`, page mm: its instructions ([`PlotterLabel`]) run
/// through the HP-GL interpreter in a frame of HP units (0.025 mm, y up; y down for a mirrored
/// frame, which a preview still draws). Empty for a label that is not finite or not printable
/// ASCII.
pub fn label_strokes(label: &Label) -> Vec<Polyline> {
    const UNIT: f64 = 10.0 / UNITS_PER_CM;
    let up = |p: Point| Point::new(p.x / UNIT, -p.y / UNIT);
    let down = |p: Point| Point::new(p.x / UNIT, p.y / UNIT);
    let (pl, flip) = match PlotterLabel::new(label, up) {
        Some(pl) => (pl, -1.0),
        None => match PlotterLabel::new(label, down) {
            Some(pl) => (pl, 1.0),
            None => return Vec::new(),
        },
    };
    let bytes = format!("SP1;PU{},{};{}{}", pl.at.x, pl.at.y, pl.setup(), pl.lb());
    let mut hp = Interpreter::new();
    let mut out: Vec<Polyline> = Vec::new();
    let back = |p: Point| Point::new(p.x * UNIT, flip * p.y * UNIT);
    hp.run(bytes.as_bytes(), &mut |e| {
        if let Event::Move { from, to, down: true } = e {
            let (from, to) = (back(from), back(to));
            match out.last_mut() {
                Some(s) if s.end() == Some(from) => s.points.push(to),
                _ => out.push(Polyline::new(vec![from, to])),
            }
        }
    });
    out
}

/// `drawing` with every label drawn as its strokes ([`label_strokes`], after the layer's own):
/// for the writers and views that do not speak labels. Borrowed when there are none.
pub fn lower(drawing: &Drawing) -> Cow<'_, Drawing> {
    if drawing.label_count() == 0 {
        return Cow::Borrowed(drawing);
    }
    let mut d = drawing.clone();
    for layer in &mut d.layers {
        for label in std::mem::take(&mut layer.labels) {
            layer.paths.extend(label_strokes(&label));
        }
    }
    Cow::Owned(d)
}

/// Draws as strokes ([`label_strokes`]) the labels of `drawing` not wholly inside `rect` (their
/// cells' corners, [`Label::corners`]), for a clip to `rect` to cut as it cuts every stroke;
/// returns how many. A label cannot be cut, so what reaches beyond a viewport or a page becomes
/// strokes first.
pub fn outside_to_strokes(drawing: &mut Drawing, rect: &crate::geom::Rect) -> usize {
    let mut n = 0;
    for layer in &mut drawing.layers {
        let (inside, outside): (Vec<Label>, Vec<Label>) = std::mem::take(&mut layer.labels)
            .into_iter()
            .partition(|l| l.corners().iter().all(|&c| rect.contains(c, 0.0)));
        n += outside.len();
        for l in &outside {
            layer.paths.extend(label_strokes(l));
        }
        layer.labels = inside;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parameters solve the plotter's placement for any orientation-keeping affine map: the
    /// glyph point (x, y) at `at + x·w·d + y·h·(n + s·d)` is the map of `at + x·along + y·up`.
    #[test]
    fn plotter_parameters_reproduce_the_mapped_frame() {
        let label = Label::new("HI", Point::new(12.0, 34.0), 5.0, 30.0, 15.0, 4);
        let maps = [
            Affine::from_cols_array(&[40.0, 0.0, 0.0, -40.0, 100.0, 9000.0]),
            Affine::from_cols_array(&[0.0, 40.0, 40.0, 0.0, 0.0, 0.0]) * Affine::from_angle(0.3),
            Affine::from_cols_array(&[30.0, 5.0, 12.0, -50.0, -7.0, 3.0]),
        ];
        for m in maps {
            let pl =
                PlotterLabel::new(&label, |p| m.transform_point2(p)).expect("an orientation-keeping map");
            let (w, h) = (pl.size_cm.x * UNITS_PER_CM, pl.size_cm.y * UNITS_PER_CM);
            let (d, n) = (pl.direction, pl.direction.perp());
            for (x, y) in [(1.0, 0.0), (0.0, 1.0), (2.5, -0.5)] {
                let plotter = pl.at + d * (x * w) + (n + d * pl.slant) * (y * h);
                let mapped = m.transform_point2(label.at + label.along * x + label.up * y);
                assert!((plotter - mapped).length() < 1e-9 * (1.0 + mapped.length()), "{m:?}: {x},{y}");
            }
        }
        // A mirror cannot be drawn by a label; a degenerate map neither.
        let mirror = Affine::from_cols_array(&[40.0, 0.0, 0.0, 40.0, 0.0, 0.0]);
        assert!(PlotterLabel::new(&label, |p| mirror.transform_point2(p)).is_none());
        assert!(PlotterLabel::new(&label, |_| Point::ZERO).is_none());
    }

    #[test]
    fn lines_outside_ascii_or_too_long_are_not_labels() {
        assert!(unlabelable("PLAIN text, 42 ~!").is_none());
        assert!(unlabelable("Café").unwrap().contains("U+00E9"));
        assert!(unlabelable("tab\there").is_some());
        assert!(unlabelable(&"x".repeat(MAX_LABEL_CHARS)).is_none());
        assert!(unlabelable(&"x".repeat(MAX_LABEL_CHARS + 1)).unwrap().contains("101 characters"));
    }

    #[test]
    fn lowering_draws_labels_as_strokes_and_borrows_when_there_are_none() {
        let mut d = Drawing::new(crate::geom::PageSize::new(100.0, 100.0));
        assert!(matches!(lower(&d), Cow::Borrowed(_)));
        d.layer_mut(2).labels.push(Label::new("HH", Point::new(10.0, 50.0), 5.0, 0.0, 0.0, 1));
        let low = lower(&d);
        assert_eq!((low.label_count(), low.path_count()), (0, 6));
        // A label reaching beyond a rectangle becomes strokes for the clip; one inside stays.
        d.layer_mut(2).labels.push(Label::new("HH", Point::new(95.0, 50.0), 5.0, 0.0, 0.0, 1));
        let n =
            outside_to_strokes(&mut d, &crate::geom::Rect::from_corners(Point::ZERO, Point::splat(100.0)));
        assert_eq!((n, d.label_count(), d.path_count()), (1, 1, 6));
    }
}
