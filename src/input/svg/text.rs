//! SVG `<text>` set in single-stroke faces (`--text stroke`, the default).
//!
//! usvg resolves the text (CSS, inheritance, `tspan`s, `x`/`y`/`dx`/`dy`/`rotate`, `textPath`,
//! `text-anchor`, letter and word spacing, visibility) into chunks — runs that start at an
//! absolute position — of spans with one style each; penplot sets each chunk itself: the nearest
//! Hershey face to the span's family, weight and style ([`face_for`]), a cap height of
//! [`CAP_PER_EM`] × `font-size`, each span's cells (advances and glyphs) scaled horizontally to
//! the width the installed font a browser would choose gives the span's text
//! ([`font_match`], [`TextWidths::Font`]; the glyphs' own advances where no font is installed,
//! for a family that names a Hershey face, or with [`TextWidths::Hershey`]). A chunk's width is the sum of its advances and spacings, so
//! `text-anchor="middle"` centres it on its position exactly. Text on a
//! path is placed glyph by glyph at its arc length from `startOffset`, rotated to the path's
//! direction there; as SVG renders it, a glyph whose middle falls off the path is not drawn.

use super::font_match;
use super::PX_PER_MM;
use crate::curve::{Bezier, Flattener, Segment};
use crate::geom::{Affine, Label, Point, Polyline};
use crate::text::{cell_map, push_glyph, Face, Glyph, PathMeasure, Setter, Slot};
use std::collections::BTreeMap;

/// Cap height per em of the font size: capitals are about 0.7 em in the common faces (0.72 in
/// Arial and DejaVu Sans, 0.66 in Times), so set text keeps about the size a browser shows.
pub const CAP_PER_EM: f64 = 0.7;

/// The slant given to a face with no italic of its own when the SVG asks for italic, degrees.
pub const SYNTHETIC_ITALIC_DEG: f64 = 12.0;

/// How wide SVG text set in single strokes runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TextWidths {
    /// Each span as wide as the installed font a browser would choose for it sets it
    /// ([`font_match`]), the Hershey cells stretched or narrowed to that width (the default);
    /// the Hershey faces' own widths where no font is installed.
    #[default]
    Font,
    /// The Hershey faces' own advances.
    Hershey,
}

/// An RGB colour, to sort text into layers by colour.
pub type Rgb = (u8, u8, u8);

/// Sets the text elements of one SVG and keeps what to warn about.
#[derive(Default)]
pub struct TextSetter {
    /// How wide the text runs.
    pub(crate) widths: TextWidths,
    setters: BTreeMap<&'static str, Setter<'static>>,
    off_path: usize,
    vertical: usize,
    /// With `--text native`: the chunks drawn as strokes instead of labels, by why.
    pub(crate) not_labels: BTreeMap<&'static str, usize>,
    /// Fonts the SVG names that are not installed, and the font measured instead
    /// ([`font_match::substitute`]).
    substitutes: std::collections::BTreeSet<(String, String)>,
}

/// One character of a chunk, placed along the chunk's line (user units from its start).
struct Cell {
    glyph: Option<&'static Glyph>,
    /// Cap height, user units.
    size: f64,
    slant: f64,
    /// Where the cell starts along the line, and its baseline below the chunk's.
    x: f64,
    y: f64,
    advance: f64,
    rotate: f64,
    visible: bool,
    color: Option<Rgb>,
    /// The character set (line breaks and tabs as spaces), its span, and the horizontal scale
    /// that brings its span to the width the span's font gives it.
    ch: char,
    span: usize,
    stretch: f64,
}

/// The broad families the SVG's fonts are mapped to.
#[derive(Clone, Copy, Debug)]
enum Family {
    Sans,
    Serif,
    Script,
    Gothic,
    Exact(&'static Face),
}

fn face(name: &str) -> &'static Face {
    Face::by_name(name).unwrap_or_else(Face::default_face)
}

/// The family a font-family name reads as: a face's own name (`hershey-script`), or a common
/// font's family by its name (`Times New Roman` → serif, `Arial` → sans, `Symbol` → Greek on the
/// Symbol font's keys). `None` for names that say nothing.
fn named_family(name: &str) -> Option<Family> {
    // Before the faces' own names: `symbol` is also the short name of Hershey's symbol face, but
    // in an SVG it names the Symbol font, Greek letters on Latin keys.
    if name.trim().eq_ignore_ascii_case("symbol") {
        return Some(Family::Exact(face("hershey-greek-symbol")));
    }
    if let Some(f) = Face::by_name(name) {
        // A family's regular face (by its name or an alias: `hershey-sans`, `Times`) is the
        // family, so that `font-weight` and `font-style` choose among its variants as CSS does.
        return Some(match f.name {
            "hershey-sans" => Family::Sans,
            "hershey-serif" => Family::Serif,
            "hershey-script" => Family::Script,
            "hershey-gothic" => Family::Gothic,
            _ => Family::Exact(f),
        });
    }
    let n = name.to_lowercase();
    let any = |words: &[&str]| words.iter().any(|w| n.contains(w));
    if any(&["script", "brush", "hand", "cursive", "chancery", "comic"]) {
        Some(Family::Script)
    } else if any(&["fraktur", "blackletter", "old english", "textura"]) {
        Some(Family::Gothic)
    } else if any(&["mono", "courier", "consol", "menlo", "typewriter", "sans"]) {
        Some(Family::Sans)
    } else if any(&[
        "serif",
        "times",
        "georgia",
        "garamond",
        "roman",
        "palatino",
        "baskerville",
        "cambria",
        "bodoni",
        "caslon",
        "didot",
        "minion",
        "schoolbook",
    ]) {
        Some(Family::Serif)
    } else if any(&[
        "arial",
        "helvetica",
        "verdana",
        "futura",
        "roboto",
        "segoe",
        "tahoma",
        "calibri",
        "gill",
        "frutiger",
        "univers",
        "franklin",
        "gothic",
        "avenir",
        "inter",
        "lato",
        "ubuntu",
        "cantarell",
        "noto",
        "dejavu",
        "liberation",
        "open",
        "source",
    ]) {
        Some(Family::Sans)
    } else {
        None
    }
}

/// The single-stroke face nearest to an SVG font, and the slant to give it: the first of its
/// families that says something (`serif` and serif fonts → `hershey-serif`, `sans-serif`,
/// `monospace` and sans fonts → `hershey-sans`, `cursive` → `hershey-script`, `fantasy` →
/// `hershey-gothic`, a face's own name → that face), then the bold and italic variants where
/// the family has them (weight 600 and more is bold), else a slant of [`SYNTHETIC_ITALIC_DEG`].
pub fn face_for(font: &usvg::Font) -> (&'static Face, f64) {
    let family = font
        .families()
        .iter()
        .find_map(|f| match f {
            usvg::FontFamily::Serif => Some(Family::Serif),
            usvg::FontFamily::SansSerif | usvg::FontFamily::Monospace => Some(Family::Sans),
            usvg::FontFamily::Cursive => Some(Family::Script),
            usvg::FontFamily::Fantasy => Some(Family::Gothic),
            usvg::FontFamily::Named(n) => named_family(n),
        })
        .unwrap_or(Family::Sans);
    let bold = font.weight() >= 600;
    let italic = font.style() != usvg::FontStyle::Normal;
    let slant = if italic { SYNTHETIC_ITALIC_DEG } else { 0.0 };
    match family {
        Family::Exact(f) => (f, 0.0),
        Family::Sans => (face(if bold { "hershey-sans-bold" } else { "hershey-sans" }), slant),
        Family::Serif => match (bold, italic) {
            (false, false) => (face("hershey-serif"), 0.0),
            (true, false) => (face("hershey-serif-bold"), 0.0),
            (false, true) => (face("hershey-serif-italic"), 0.0),
            (true, true) => (face("hershey-serif-bold-italic"), 0.0),
        },
        Family::Script => (face(if bold { "hershey-script-bold" } else { "hershey-script" }), 0.0),
        Family::Gothic => (face("hershey-gothic"), slant),
    }
}

/// The single-stroke face SVG text in the font `name` is set in (`Helvetica` → hershey-sans,
/// `Times New Roman` → hershey-serif), for a message that names it where `name` is no face's;
/// `None` for a name that says nothing of its family.
///
/// ```
/// use penplot::input::svg::text::nearest_face;
/// assert_eq!(nearest_face("Helvetica").map(|f| f.name), Some("hershey-sans"));
/// assert_eq!(nearest_face("Georgia").map(|f| f.name), Some("hershey-serif"));
/// ```
pub fn nearest_face(name: &str) -> Option<&'static Face> {
    Some(match named_family(name)? {
        Family::Sans => face("hershey-sans"),
        Family::Serif => face("hershey-serif"),
        Family::Script => face("hershey-script"),
        Family::Gothic => face("hershey-gothic"),
        Family::Exact(f) => f,
    })
}

/// The colour a span is drawn in: its stroke's, else its fill's; `None` when it has neither (it
/// is invisible) or paints with a gradient or pattern (black then).
fn paint(span: &usvg::TextSpan) -> Option<Option<Rgb>> {
    let p = span.stroke().map(|s| s.paint()).or_else(|| span.fill().map(|f| f.paint()))?;
    Some(match p {
        usvg::Paint::Color(c) => Some((c.red, c.green, c.blue)),
        _ => None,
    })
}

/// How far below the chunk's baseline a span's baseline lies (user units, y down), from its
/// `baseline-shift` and `dominant-baseline`: `central`/`middle` centre the capitals on the
/// position, `hanging` and `text-before-edge` hang them from it.
fn baseline_offset(span: &usvg::TextSpan, em: f64) -> f64 {
    let cap = CAP_PER_EM * em;
    let mut y = match span.dominant_baseline() {
        usvg::DominantBaseline::Central | usvg::DominantBaseline::Middle => cap / 2.0,
        usvg::DominantBaseline::Hanging | usvg::DominantBaseline::TextBeforeEdge => cap,
        usvg::DominantBaseline::TextAfterEdge | usvg::DominantBaseline::Ideographic => {
            -crate::text::DESCENDER * cap
        }
        _ => 0.0,
    };
    for shift in span.baseline_shift() {
        y -= match shift {
            usvg::BaselineShift::Baseline => 0.0,
            usvg::BaselineShift::Subscript => -0.2 * em,
            usvg::BaselineShift::Superscript => 0.4 * em,
            usvg::BaselineShift::Number(n) => *n as f64,
        };
    }
    y
}

/// A chunk as one label of the plotter's font (`--text native`), in its user space, its point
/// relative to the chunk's position (add that, then map to the page) — where the chunk is one
/// line a label draws as SVG places it: straight (not on a path), one span (one size, face,
/// slant, colour; visible; no decoration or baseline shift; no word spacing), no per-character
/// `dx`/`dy`/`rotate` after the first character, and printable ASCII. `text-anchor` becomes the
/// label's origin (LO 1, 4, 7: the plotter aligns by its own font's length); letter spacing
/// becomes `ES`; the label is as long as the chunk set in its stroke face, `width`
/// ([`Label::with_length`]). Otherwise why not: the chunk is set in a stroke face as with
/// `--text stroke`.
fn chunk_label(
    chunk: &usvg::TextChunk,
    cells: &[Cell],
    width: f64,
    (dx, dy, rot, chars): (&[f32], &[f32], &[f32], std::ops::Range<usize>),
) -> Result<(Option<Rgb>, Label), &'static str> {
    let [span] = chunk.spans() else { return Err("in more than one style (tspans)") };
    let text = chunk.text();
    let c0 = cells.first().ok_or("with no characters")?;
    let moved = |v: &[f32], i: usize| v.get(i).is_some_and(|d| *d != 0.0);
    if !(span.is_visible() && c0.visible && cells.len() == text.chars().count()) {
        return Err("partly hidden or with characters skipped");
    }
    if span.word_spacing() != 0.0 || !span.baseline_shift().is_empty() {
        return Err("with word spacing or a baseline shift");
    }
    if moved(rot, chars.start) || chars.clone().skip(1).any(|i| moved(dx, i) || moved(dy, i) || moved(rot, i))
    {
        return Err("with per-character dx, dy or rotate");
    }
    if crate::text::native::unlabelable(text).is_some() {
        return Err("beyond printable ASCII or longer than 100 characters");
    }
    let d = span.decoration();
    if d.underline().is_some() || d.overline().is_some() || d.line_through().is_some() {
        return Err("decorated (underline, overline, line-through)");
    }
    let origin = match chunk.anchor() {
        usvg::TextAnchor::Start => 1,
        usvg::TextAnchor::Middle => 4,
        usvg::TextAnchor::End => 7,
    };
    let mut label = Label::new(text, Point::new(c0.x, c0.y), c0.size, 0.0, c0.slant, origin);
    label.set_letter_spacing(span.letter_spacing() as f64);
    Ok((c0.color, label.with_length(width)))
}

/// The usvg transform as an affine map to page millimetres.
fn page_map(t: usvg::Transform) -> Affine {
    let s = 1.0 / PX_PER_MM;
    Affine::from_cols_array(&[
        t.sx as f64 * s,
        t.ky as f64 * s,
        t.kx as f64 * s,
        t.sy as f64 * s,
        t.tx as f64 * s,
        t.ty as f64 * s,
    ])
}

impl TextSetter {
    /// A setter whose text runs as `widths` says.
    pub fn new(widths: TextWidths) -> TextSetter {
        TextSetter { widths, ..TextSetter::default() }
    }

    fn slot(&mut self, face: &'static Face, c: char) -> Slot<'static> {
        self.setters.entry(face.name).or_insert_with(|| Setter::new(face)).slot(c)
    }

    /// Sets one text element whose user space maps to the page by `t` (the composed group
    /// transforms), appending its strokes with their colours to `out`; text on a path is
    /// flattened within `tolerance` mm. With `labels` (`--text native`), each chunk that a
    /// plotter's label can draw as SVG places it — straight, in one span, without per-character
    /// moves, in printable ASCII — goes there instead, as a label.
    pub fn set(
        &mut self,
        text: &usvg::Text,
        t: usvg::Transform,
        tolerance: f64,
        out: &mut Vec<(Option<Rgb>, Polyline)>,
        mut labels: Option<&mut Vec<(Option<Rgb>, Label)>>,
    ) {
        if text.writing_mode() == usvg::WritingMode::TopToBottom {
            self.vertical += 1;
        }
        let page = page_map(t);
        let (dx, dy, rot) = (text.dx(), text.dy(), text.rotate());
        let mut index = 0usize;
        let mut last = Point::ZERO;
        for chunk in text.chunks() {
            let first = index;
            let mut cells = Vec::new();
            let (mut x, mut y) = (0.0, 0.0);
            let mut trailing = 0.0;
            let mut decorations: Vec<(usize, usize, &usvg::TextSpan, f64)> = Vec::new();
            // Spans are in order and do not overlap: walk them along with the characters.
            let spans = chunk.spans();
            let mut k = 0;
            for (byte, c) in chunk.text().char_indices() {
                let i = index;
                index += 1;
                while k < spans.len() && spans[k].end() <= byte {
                    k += 1;
                }
                let Some(span) = spans.get(k).filter(|s| s.start() <= byte) else {
                    continue;
                };
                x += dx.get(i).copied().unwrap_or(0.0) as f64;
                y += dy.get(i).copied().unwrap_or(0.0) as f64;
                // SVG draws the line breaks and tabs it keeps (xml:space="preserve") as spaces.
                let c = if matches!(c, '\n' | '\r' | '\t') { ' ' } else { c };
                let (face, slant) = face_for(span.font());
                let em = span.font_size().get() as f64;
                let size = CAP_PER_EM * em;
                let (glyph, advance) = match self.slot(face, c) {
                    Slot::Glyph(g) => (Some(g), g.advance() * size),
                    Slot::Gap(a) => (None, a * size),
                    Slot::Skip => continue,
                };
                let colour = paint(span);
                cells.push(Cell {
                    glyph,
                    size,
                    slant,
                    x,
                    y: y + baseline_offset(span, em),
                    advance,
                    rotate: rot.get(i).copied().unwrap_or(0.0) as f64,
                    visible: span.is_visible() && colour.is_some(),
                    color: colour.flatten(),
                    ch: c,
                    span: k,
                    stretch: 1.0,
                });
                let spacing =
                    span.letter_spacing() as f64 + if c == ' ' { span.word_spacing() as f64 } else { 0.0 };
                x += advance + spacing;
                trailing = spacing;
                let d = span.decoration();
                if d.underline().is_some() || d.overline().is_some() || d.line_through().is_some() {
                    match decorations.last_mut() {
                        Some(last) if std::ptr::eq(last.2, span) => last.1 = cells.len(),
                        _ => decorations.push((cells.len() - 1, cells.len(), span, em)),
                    }
                }
            }
            if self.widths == TextWidths::Font {
                x += fit_widths(spans, &mut cells, &mut self.substitutes);
            }
            let width = x - trailing;
            let shift = match chunk.anchor() {
                usvg::TextAnchor::Start => 0.0,
                usvg::TextAnchor::Middle => -width / 2.0,
                usvg::TextAnchor::End => -width,
            };
            match chunk.text_flow() {
                usvg::TextFlow::Linear => {
                    let origin = Point::new(
                        chunk.x().map_or(last.x, |v| v as f64),
                        chunk.y().map_or(last.y, |v| v as f64),
                    );
                    let per_char = (dx, dy, rot, first..index);
                    if let Some(v) = labels.as_deref_mut() {
                        match chunk_label(chunk, &cells, width, per_char) {
                            Ok((colour, mut label)) => {
                                label.at += origin;
                                label.transform(&page);
                                v.push((colour, label));
                                last = origin + Point::new(shift + x, y);
                                continue;
                            }
                            Err(why) => *self.not_labels.entry(why).or_default() += 1,
                        }
                    }
                    for cell in &cells {
                        let Some(g) = cell.glyph.filter(|_| cell.visible) else { continue };
                        let at = origin + Point::new(shift + cell.x, cell.y);
                        let m = page
                            * Affine::from_translation(at)
                            * Affine::from_angle(cell.rotate.to_radians())
                            * Affine::from_scale(Point::new(cell.stretch, 1.0))
                            * cell_map(g, cell.size, cell.slant, 0.0, 0.0);
                        let mut strokes = Vec::new();
                        push_glyph(g, &m, &mut strokes);
                        out.extend(strokes.into_iter().map(|s| (cell.color, s)));
                    }
                    for (from, to, span, em) in &decorations {
                        let (a, b) = (&cells[*from], &cells[to - 1]);
                        if !a.visible {
                            continue;
                        }
                        let (x0, x1) = (origin.x + shift + a.x, origin.x + shift + b.x + b.advance);
                        let base = origin.y + a.y;
                        let d = span.decoration();
                        let mut ys = Vec::new();
                        if d.underline().is_some() {
                            ys.push(base + 0.12 * em);
                        }
                        if d.overline().is_some() {
                            ys.push(base - CAP_PER_EM * em - 0.12 * em);
                        }
                        if d.line_through().is_some() {
                            ys.push(base - CAP_PER_EM * em / 2.0);
                        }
                        for yy in ys {
                            let line = vec![
                                page.transform_point2(Point::new(x0, yy)),
                                page.transform_point2(Point::new(x1, yy)),
                            ];
                            out.push((a.color, Polyline::new(line)));
                        }
                    }
                    last = origin + Point::new(shift + x, y);
                }
                usvg::TextFlow::Path(tp) => {
                    if labels.is_some() {
                        *self.not_labels.entry("on a textPath (a label runs straight)").or_default() += 1;
                    }
                    let pts = flatten_path(tp.path(), &page, tolerance);
                    let Ok(m) = PathMeasure::new(&pts) else { continue };
                    let (a, b, c, d) = (
                        page.matrix2.x_axis.x,
                        page.matrix2.y_axis.x,
                        page.matrix2.x_axis.y,
                        page.matrix2.y_axis.y,
                    );
                    let k = (a * d - b * c).abs().sqrt();
                    let start = tp.start_offset() as f64;
                    for cell in &cells {
                        let Some(g) = cell.glyph.filter(|_| cell.visible) else { continue };
                        let half = cell.advance * k / 2.0;
                        let mid = (start + shift + cell.x) * k + half;
                        if mid < 0.0 || mid > m.length() {
                            self.off_path += 1;
                            continue;
                        }
                        let (p, angle) = m.frame(mid, half);
                        let t = Affine::from_translation(p)
                            * Affine::from_angle(angle + cell.rotate.to_radians())
                            * Affine::from_scale(Point::new(cell.stretch, 1.0))
                            * cell_map(g, cell.size * k, cell.slant, -half / cell.stretch, cell.y * k);
                        let mut strokes = Vec::new();
                        push_glyph(g, &t, &mut strokes);
                        out.extend(strokes.into_iter().map(|s| (cell.color, s)));
                    }
                }
            }
        }
    }

    /// The warnings, each naming the file.
    pub fn warnings(&self, name: &str) -> Vec<String> {
        let mut w: Vec<String> =
            self.setters.values().flat_map(|s| s.warnings()).map(|m| format!("{name}: text: {m}")).collect();
        if self.off_path > 0 {
            w.push(format!(
                "{name}: text: {} glyph(s) on a textPath fall beyond the path's ends and were not drawn (as SVG renders them)",
                self.off_path
            ));
        }
        if self.vertical > 0 {
            w.push(format!(
                "{name}: text: {} text element(s) with vertical writing-mode set horizontally",
                self.vertical
            ));
        }
        if !self.substitutes.is_empty() {
            let subs: Vec<String> = self.substitutes.iter().map(|(a, b)| format!("`{a}` in {b}")).collect();
            w.push(format!(
                "{name}: text: fonts not installed here, their text measured as a browser here would set it: {} — words run to that font's widths and may not fit the drawing's layout; install the fonts (for Times, Arial, Helvetica and Courier, the Liberation fonts have their widths)",
                subs.join(", ")
            ));
        }
        if !self.not_labels.is_empty() {
            let n: usize = self.not_labels.values().sum();
            let why: Vec<String> = self.not_labels.iter().map(|(r, k)| format!("{r} ({k})")).collect();
            w.push(format!(
                "{name}: text: {n} text chunk(s) drawn as strokes, not as labels: {}",
                why.join(", ")
            ));
        }
        w
    }
}

/// Brings each span's cells to the width the installed font a browser would choose sets the
/// span's text in ([`font_match::advance`]): the cells' advances and glyphs scaled horizontally
/// by one factor per span, the cells after them moved along. Returns how much longer the chunk
/// became (negative: shorter). Where no font is installed, and in a span whose family names a
/// Hershey face (`font-family="hershey-script"`), the cells are kept.
fn fit_widths(
    spans: &[usvg::TextSpan],
    cells: &mut [Cell],
    substitutes: &mut std::collections::BTreeSet<(String, String)>,
) -> f64 {
    let mut delta = 0.0;
    let mut i = 0;
    while i < cells.len() {
        let k = cells[i].span;
        let j = cells[i..].iter().position(|c| c.span != k).map_or(cells.len(), |n| i + n);
        let run = &mut cells[i..j];
        i = j;
        let text: String = run.iter().map(|c| c.ch).collect();
        let own: f64 = run.iter().map(|c| c.advance).sum();
        let Some(span) = spans.get(k) else { continue };
        if names_a_face(span.font()) {
            continue;
        }
        let font = font_match::Run {
            font: span.font(),
            size: span.font_size().get() as f64,
            kerning: span.apply_kerning(),
            small_caps: span.small_caps(),
        };
        let stretch = match font_match::advance(&font, &text) {
            Some(w) if own > 0.0 && w > 0.0 && w.is_finite() => {
                substitutes.extend(font_match::substitute(span.font()));
                w / own
            }
            _ => 1.0,
        };
        for c in run {
            c.x += delta;
            delta += (stretch - 1.0) * c.advance;
            c.advance *= stretch;
            c.stretch = stretch;
        }
    }
    delta
}

/// Whether a font's first family names a Hershey face itself (`hershey-script`): written for
/// penplot, which no browser has, so the face keeps its own widths.
fn names_a_face(font: &usvg::Font) -> bool {
    matches!(font.families().first(), Some(usvg::FontFamily::Named(n))
        if n.trim().to_lowercase().starts_with("hershey") && Face::by_name(n).is_some())
}

/// A usvg path's points mapped to page mm by `page` and flattened within `tolerance` mm (all its
/// subpaths joined, as a text path follows them).
fn flatten_path(path: &usvg::tiny_skia_path::Path, page: &Affine, tolerance: f64) -> Vec<Point> {
    use usvg::tiny_skia_path::PathSegment as S;
    let mut f = Flattener::new(tolerance);
    let map = |q: usvg::tiny_skia_path::Point| page.transform_point2(Point::new(q.x as f64, q.y as f64));
    let mut out: Vec<Point> = Vec::new();
    let mut start = Point::ZERO;
    for seg in path.segments() {
        match seg {
            S::MoveTo(q) => {
                start = map(q);
                out.push(start);
            }
            S::LineTo(q) => out.push(map(q)),
            S::QuadTo(c, q) => {
                let a = *out.last().unwrap_or(&start);
                f.flatten_segment(&Segment::Poly(Bezier { points: vec![a, map(c), map(q)] }), &mut out);
            }
            S::CubicTo(c1, c2, q) => {
                let a = *out.last().unwrap_or(&start);
                f.flatten_segment(
                    &Segment::Poly(Bezier { points: vec![a, map(c1), map(c2), map(q)] }),
                    &mut out,
                );
            }
            S::Close => out.push(start),
        }
    }
    out.dedup();
    out
}
