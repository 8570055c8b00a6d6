//! SVG input through usvg: the full SVG model (nested `svg`, viewBox and preserveAspectRatio, units,
//! transforms, `use`/`symbol`/`defs`, CSS, every shape, text) resolved into paths, which are
//! flattened into page millimetres with the curve flattener. Text is set in single-stroke faces
//! ([`TextMode::Stroke`], the default: see [`text`]) each run as wide as the installed font a
//! browser would choose sets it, or drawn as the outlines of that font ([`TextMode::Outline`]),
//! chosen as fontconfig chooses ([`font_match`]).
//!
//! Every visible shape's outline is drawn, whether it is stroked or filled (as vpype does); hidden
//! elements are not; what lies outside the outermost viewport is clipped, as a browser shows it.
//! Layers come from Inkscape layers (`<g inkscape:groupmode="layer">`) or, as an option, from stroke
//! colour; pens are numbered in order of first appearance.

mod fixups;
mod paint;

pub use paint::{CLIP_SNAP_MM, DOT_MM, MAX_DASHES};

use crate::curve::{Bezier, Flattener, Segment};
use crate::error::{Error, Result};
use crate::geom::{Drawing, PageSize, Point, Polyline};
use crate::ops::clip::clip_drawing;
use std::collections::HashMap;
use std::path::Path;

pub mod font_match;
mod stand_in_font;
pub mod text;

/// How strokes are sorted into layers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LayerMode {
    /// By Inkscape layer (top-level `<g inkscape:groupmode="layer">`); the rest on layer 1.
    #[default]
    Inkscape,
    /// By stroke colour (fill colour where there is no stroke), in order of first appearance.
    Color,
    /// Everything on layer 1.
    Single,
}

/// How SVG text is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TextMode {
    /// Set in the nearest single-stroke face (what a pen should draw): see [`text`].
    #[default]
    Stroke,
    /// The outlines of the system font fontconfig's rules choose ([`font_match`]), as a browser
    /// fills them (drawn as contours).
    Outline,
    /// Labels the plotter draws in its own font (HP-GL `LB`) where the output is HP-GL; drawn as
    /// that font's strokes elsewhere ([`crate::text::native`]).
    Native,
}

impl TextMode {
    /// Parses `stroke`, `outline` or `native`.
    pub fn parse(s: &str) -> Option<TextMode> {
        match s {
            "stroke" => Some(TextMode::Stroke),
            "outline" => Some(TextMode::Outline),
            "native" => Some(TextMode::Native),
            _ => None,
        }
    }
}

/// Options for reading SVG.
#[derive(Clone, Debug)]
pub struct SvgOptions {
    /// Flattening tolerance in mm on the page.
    pub tolerance: f64,
    /// How layers are assigned.
    pub layers: LayerMode,
    /// How text is drawn.
    pub text: TextMode,
    /// Whether dashed strokes (`stroke-dasharray`) are drawn as their dashes or solid.
    pub dashes: DashMode,
    /// Whether filled shapes hide what they cover, in paint order (`--occlude`; off by default).
    pub occlude: bool,
    /// Hatch filled shapes with these settings (`--fill hatch`); the hatching is clipped and
    /// occluded as the shape's outline is.
    pub hatch: Option<crate::ops::hatch::Hatch>,
    /// How wide text set in single strokes runs (`--text stroke` and `native`): as the font a
    /// browser would choose sets it (the default), or in the Hershey faces' own widths.
    pub text_widths: text::TextWidths,
}

impl Default for SvgOptions {
    fn default() -> Self {
        SvgOptions {
            tolerance: 0.05,
            layers: LayerMode::Inkscape,
            text: TextMode::Stroke,
            dashes: DashMode::Pattern,
            occlude: false,
            hatch: None,
            text_widths: text::TextWidths::Font,
        }
    }
}

/// How `stroke-dasharray` is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DashMode {
    /// The dashes, as a browser shows them (the default).
    #[default]
    Pattern,
    /// Solid strokes, the pattern ignored (`--dashes solid`).
    Solid,
}

/// CSS pixels per millimetre (SVG user units are CSS pixels, 96 per inch).
pub const PX_PER_MM: f64 = 96.0 / 25.4;

/// The deepest element nesting read (real drawings stay below a few dozen levels).
pub const MAX_DEPTH: usize = 256;

const INKSCAPE_NS: &str = "http://www.inkscape.org/namespaces/inkscape";
const LAYER_ID_PREFIX: &str = "__penplot_layer_";

/// What reading an SVG gives, besides the drawing.
#[derive(Clone, Debug, Default)]
pub struct SvgReport {
    /// Warnings for the user.
    pub warnings: Vec<String>,
    /// Closed, filled shapes (outlines in page mm, as the file gives them: not clipped) with their
    /// pen, for a caller's own filling ([`SvgOptions::hatch`] hatches them clipped and occluded).
    pub filled: Vec<(u32, Vec<Polyline>)>,
}

/// Reads an SVG document. `name` is used in messages; `base` resolves relative references.
pub fn read_svg(
    data: &[u8],
    name: &str,
    base: Option<&Path>,
    opts: &SvgOptions,
) -> Result<(Drawing, SvgReport)> {
    if !(opts.tolerance.is_finite() && opts.tolerance >= 1e-4) {
        return Err(Error::usage(format!("tolerance {} mm: give at least 0.0001 mm", opts.tolerance)));
    }
    let mut report = SvgReport::default();
    let inflated;
    let data = if data.starts_with(&[0x1f, 0x8b]) {
        inflated = crate::input::file::gunzip(data, name)?;
        &inflated[..]
    } else {
        data
    };
    let text = std::str::from_utf8(data).map_err(|e| {
        Error::input(format!("{name}: not UTF-8 text at byte {} (is it an SVG file?)", e.valid_up_to()))
    })?;
    let (text, layers, image_elements, foreign_objects) = mark_layers(text, name)?;
    let text = fixups::nested_svg_transforms(&text).unwrap_or(text);
    let empty_clips = fixups::empty_clip_paths(&text);
    let mut uopt = usvg::Options::default();
    if let Some(b) = base {
        uopt.resources_dir = Some(b.to_path_buf());
    }
    // A plotter draws no raster images, so none is opened: an `<image href>` naming any file on the
    // machine (or a FIFO that blocks) is never read. Such images are counted and reported.
    uopt.image_href_resolver = usvg::ImageHrefResolver {
        resolve_data: Box::new(|_, _, _| None),
        resolve_string: Box::new(|_, _| None),
    };
    if text.contains("<text") || text.contains(":text") {
        match opts.text {
            TextMode::Outline => load_fonts(&mut uopt),
            TextMode::Stroke | TextMode::Native => stand_in_font(&mut uopt),
        }
    }
    let tree = usvg::Tree::from_str(&text, &uopt).map_err(|e| Error::input(format!("{name}: {e}")))?;
    let size = tree.size();
    let page = PageSize::new(size.width() as f64 / PX_PER_MM, size.height() as f64 / PX_PER_MM);
    if !(page.width > 0.0 && page.height > 0.0 && page.width < 1e6 && page.height < 1e6) {
        return Err(Error::input(format!("{name}: absurd page size {} × {} mm", page.width, page.height)));
    }
    let mut drawing = Drawing::new(page);
    let mut ctx = Walk {
        flattener: Flattener::new(opts.tolerance),
        viewport: page.rect(),
        opts,
        layer_pen: layers
            .iter()
            .enumerate()
            .map(|(i, l)| (l.id.clone(), (i as u32 + 1, l.label.clone())))
            .collect(),
        colors: HashMap::new(),
        report: &mut report,
        texts_without_glyphs: 0,
        images: 0,
        text: text::TextSetter::new(opts.text_widths),
        painting: paint::Painting::default(),
    };
    ctx.group(tree.root(), 1, usvg::Transform::identity(), &mut drawing);
    if opts.occlude {
        let painting = std::mem::take(&mut ctx.painting);
        let lines: Vec<(usize, Polyline)> = painting.lines.iter().map(|(_, o, l)| (*o, l.clone())).collect();
        let seen = crate::ops::occlude::occlude(&lines, &painting.fills, crate::ops::occlude::DEFAULT_BUDGET)
            .map_err(|e| Error::input(format!("{name}: {}", e.message)))?;
        for ((pen, _, _), pieces) in painting.lines.iter().zip(seen) {
            for piece in pieces {
                drawing.add(*pen, piece);
            }
        }
        ctx.painting = painting;
    }
    let painting = &ctx.painting;
    if painting.dashes_dropped > 0 {
        ctx.report.warnings.push(format!(
            "{name}: {} dashed stroke(s) drawn solid: their patterns would cut the file into more than {MAX_DASHES} dashes",
            painting.dashes_dropped
        ));
    }
    if painting.hatches_dropped > 0 {
        let spacing = opts.hatch.as_ref().map_or(0.0, |h| h.spacing);
        ctx.report.warnings.push(format!(
            "{name}: {} filled shape(s) not hatched: at {spacing} mm they would take more than {} rows (the spacing is in the SVG's own millimetres, before --fit): give a larger --hatch-spacing",
            painting.hatches_dropped,
            crate::ops::hatch::MAX_ROWS
        ));
    }
    if painting.masks_approximated > 0 {
        ctx.report.warnings.push(format!(
            "{name}: {} mask(s) drawn as clips by their shapes' areas: their gradients, strokes, images or translucent groups are not followed exactly",
            painting.masks_approximated
        ));
    }
    if foreign_objects > 0 {
        // draw.io writes its formatted labels as HTML in a foreignObject, with a fallback text
        // (the label, or "[Not supported by viewer]") beside it in a <switch>.
        ctx.report.warnings.push(format!(
            "{name}: {foreign_objects} foreignObject element(s) (HTML content, as draw.io writes formatted labels) not drawn; their fallback text, if any, is drawn instead: turn off formatted text in the drawing, or convert the labels to SVG text before plotting"
        ));
    }
    if painting.empty_clips + empty_clips > 0 {
        ctx.report.warnings.push(format!(
            "{name}: {} clip path(s) are empty or enclose no area: what they clip is not drawn",
            painting.empty_clips + empty_clips
        ));
    }
    // usvg drops the images it was not given; count them from the document itself.
    let (texts, images) = (ctx.texts_without_glyphs, ctx.images.max(image_elements));
    let text_warnings = ctx.text.warnings(name);
    // Layer names from Inkscape labels.
    for (id, (pen, label)) in &ctx.layer_pen {
        let _ = id;
        if let Some(l) = drawing.layers.iter_mut().find(|l| l.pen == *pen) {
            l.name = label.clone();
        }
    }
    // Layers by colour are named by it (`#ff0000`): previews show it, and `--fold-pens` joins
    // the nearest colours.
    for (&(r, g, b), pen) in &ctx.colors {
        if let Some(l) = drawing.layers.iter_mut().find(|l| l.pen == *pen) {
            l.name = Some(format!("#{r:02x}{g:02x}{b:02x}"));
        }
    }
    report.warnings.extend(text_warnings);
    if texts > 0 {
        report.warnings.push(format!("{name}: {texts} text element(s) not drawn: no font found for them (install a font such as fonts-dejavu, or convert text to paths)"));
    }
    if images > 0 {
        report
            .warnings
            .push(format!("{name}: {images} raster image(s) skipped (a plotter draws lines only)"));
    }
    // The viewport, with a slack of a tenth of a micrometre for the single-precision rounding usvg's
    // geometry carries (an edge lying on the page border must not be clipped away).
    let mut view = page.rect();
    view.min -= Point::splat(1e-4);
    view.max += Point::splat(1e-4);
    crate::text::native::outside_to_strokes(&mut drawing, &view);
    let cut = clip_drawing(&mut drawing, &view);
    if cut > 0 {
        report.warnings.push(format!("{name}: {cut} segment(s) outside the SVG's viewport were clipped"));
    }
    Ok((drawing, report))
}

/// Scans XML text for element nesting deeper than `limit`, without parsing it: counts start tags
/// and end tags, passing over comments, CDATA, processing instructions, declarations and quoted
/// attribute values. Returns the depth reached once it passes `limit`. Malformed text is left for
/// the real parser to report.
fn nesting_over(t: &[u8], limit: usize) -> Option<usize> {
    let find = |from: usize, pat: &[u8]| -> usize {
        t[from.min(t.len())..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map_or(t.len(), |k| from + k + pat.len())
    };
    let (mut i, mut depth) = (0usize, 0usize);
    while i < t.len() {
        if t[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &t[i..];
        if rest.starts_with(b"<!--") {
            i = find(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = find(i + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            // A declaration, with an internal subset in brackets.
            let mut j = i + 2;
            let mut bracket = 0i32;
            while j < t.len() {
                match t[j] {
                    b'[' => bracket += 1,
                    b']' => bracket -= 1,
                    b'>' if bracket <= 0 => break,
                    _ => {}
                }
                j += 1;
            }
            i = j + 1;
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find(i + 2, b">");
        } else {
            // A start tag: to its `>`, past quoted values; `/>` closes it at once.
            let mut j = i + 1;
            let mut quote = 0u8;
            while j < t.len() {
                let c = t[j];
                if quote != 0 {
                    if c == quote {
                        quote = 0;
                    }
                } else if c == b'"' || c == b'\'' {
                    quote = c;
                } else if c == b'>' {
                    break;
                }
                j += 1;
            }
            if !(j > i + 1 && t[j - 1] == b'/') {
                depth += 1;
                if depth > limit {
                    return Some(depth);
                }
            }
            i = j + 1;
        }
    }
    None
}

/// Gives usvg the stand-in font for every text (see [`stand_in_font`]), so it keeps the text for
/// penplot to set in single-stroke faces; unstyled text reads as [`font_match::DEFAULT_FAMILY`].
fn stand_in_font(uopt: &mut usvg::Options) {
    let db = uopt.fontdb_mut();
    db.load_font_data(stand_in_font::stand_in_font());
    let id = db
        .faces()
        .find(|f| f.families.iter().any(|(n, _)| n == stand_in_font::STAND_IN_FAMILY))
        .map(|f| f.id);
    uopt.font_resolver = usvg::FontResolver {
        select_font: Box::new(move |_, _| id),
        select_fallback: Box::new(|_, _, _| None),
    };
    uopt.font_family = font_match::DEFAULT_FAMILY.into();
}

/// Gives usvg the system's fonts (loaded once per process: [`font_match::system_fonts`]) and
/// chooses among them as fontconfig does ([`font_match`]), generics and text with no family
/// included (a browser's default, [`font_match::DEFAULT_FAMILY`]); a character the chosen face lacks
/// comes from another face, as usvg's fallback finds it.
fn load_fonts(uopt: &mut usvg::Options) {
    uopt.fontdb = std::sync::Arc::clone(font_match::system_fonts());
    uopt.font_resolver = usvg::FontResolver {
        select_font: Box::new(|font, db| font_match::select(font, db)),
        select_fallback: usvg::FontResolver::default_fallback_selector(),
    };
    uopt.font_family = font_match::DEFAULT_FAMILY.into();
}

struct LayerGroup {
    id: String,
    label: Option<String>,
}

/// Finds the top-level Inkscape layers and gives each an id usvg will keep (usvg keeps every `<g>`
/// with its id), returning the edited text, and counts the `<image>` elements.
/// Inkscape's layers given ids, with the `<image>` and `<foreignObject>` elements counted (neither
/// is drawn).
fn mark_layers(text: &str, name: &str) -> Result<(String, Vec<LayerGroup>, usize, usize)> {
    // The XML parser and usvg's converter both recurse per level: refuse nesting that would
    // exhaust the stack, before either runs.
    if let Some(depth) = nesting_over(text.as_bytes(), MAX_DEPTH) {
        return Err(Error::input(format!(
            "{name}: elements nested {depth} deep, more than the {MAX_DEPTH} levels penplot reads"
        )));
    }
    let doc = roxmltree::Document::parse_with_options(
        text,
        roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() },
    )
    .map_err(|e| Error::input(format!("{name}: broken XML: {e}")))?;
    let root = doc.root_element();
    let mut layers = Vec::new();
    let mut inserts: Vec<(usize, String)> = Vec::new();
    for g in root.children().filter(|n| n.is_element() && n.tag_name().name() == "g") {
        if g.attribute((INKSCAPE_NS, "groupmode")) != Some("layer") {
            continue;
        }
        let label = g.attribute((INKSCAPE_NS, "label")).map(str::to_string);
        let id = match g.attribute("id") {
            Some(id) => id.to_string(),
            None => {
                let id = format!("{LAYER_ID_PREFIX}{}", layers.len());
                // After "<g" at the element's start.
                inserts.push((g.range().start + 2, format!(" id=\"{id}\"")));
                id
            }
        };
        layers.push(LayerGroup { id, label });
    }
    let mut out = String::with_capacity(text.len() + inserts.len() * 32);
    let mut last = 0;
    for (pos, s) in inserts {
        out.push_str(&text[last..pos]);
        out.push_str(&s);
        last = pos;
    }
    out.push_str(&text[last..]);
    let count =
        |tag: &str| root.descendants().filter(|n| n.is_element() && n.tag_name().name() == tag).count();
    let (images, foreign) = (count("image"), count("foreignObject"));
    check_text_work(&root, name)?;
    Ok((out, layers, images, foreign))
}

/// The most work text layout may cost, in characters × styled pieces of one run (a run: the
/// characters from one absolute `x`/`y` position to the next; usvg's layout visits every character
/// of a run once for each styled piece of it): about a second and a half.
pub const MAX_TEXT_RUN_WORK: u64 = 4_000_000;

/// Bounds the text before usvg lays it out: at most [`crate::text::MAX_TEXT_CHARS`] characters in
/// all, and usvg's layout, which for every styled piece of a run (a run: the characters from one
/// absolute `x`/`y` position to the next) visits every character of the run, at most
/// [`MAX_TEXT_RUN_WORK`] such visits for each text element. The runs are found as usvg finds
/// them, from the `x`/`y` attributes and `textPath`s; each text node counts as a piece.
fn check_text_work(root: &roxmltree::Node, name: &str) -> Result<()> {
    let mut chars = 0usize;
    for t in root.descendants().filter(|n| n.is_element() && n.tag_name().name() == "text") {
        let (mut run_chars, mut run_pieces, mut work) = (0u64, 0u64, 0u64);
        for n in t.descendants().skip(1) {
            if n.is_element() {
                let positioned = n.attribute("x").is_some() || n.attribute("y").is_some();
                if positioned || n.tag_name().name() == "textPath" {
                    work += run_chars * run_pieces;
                    (run_chars, run_pieces) = (0, 0);
                }
            } else if let Some(s) = n.text().filter(|_| n.is_text()) {
                let c = s.chars().count();
                chars += c;
                run_chars += c as u64;
                run_pieces += 1;
            }
        }
        work += run_chars * run_pieces;
        if chars > crate::text::MAX_TEXT_CHARS {
            break;
        }
        if work > MAX_TEXT_RUN_WORK {
            let line = t.document().text_pos_at(t.range().start).row;
            return Err(Error::input(format!(
                "{name}:{line}: a <text> whose runs of characters are cut into so many styled pieces that laying it out would cost {work} steps, more than the {MAX_TEXT_RUN_WORK} penplot allows: give its lines their own x/y, or use fewer tspans"
            )));
        }
    }
    if chars > crate::text::MAX_TEXT_CHARS {
        return Err(Error::input(format!(
            "{name}: its <text> elements hold {chars} characters, more than the {} penplot sets in one drawing",
            crate::text::MAX_TEXT_CHARS
        )));
    }
    Ok(())
}

struct Walk<'a> {
    flattener: Flattener,
    viewport: crate::geom::Rect,
    opts: &'a SvgOptions,
    layer_pen: HashMap<String, (u32, Option<String>)>,
    colors: HashMap<(u8, u8, u8), u32>,
    report: &'a mut SvgReport,
    texts_without_glyphs: usize,
    images: usize,
    text: text::TextSetter,
    painting: paint::Painting,
}

impl Walk<'_> {
    /// Walks a group, composing the groups' own transforms from the root (as resvg renders; usvg's
    /// precomputed absolute transforms count a `use` element's transform twice).
    fn group(&mut self, g: &usvg::Group, pen: u32, parent: usvg::Transform, out: &mut Drawing) {
        let pen = match (self.opts.layers, self.layer_pen.get(g.id())) {
            (LayerMode::Inkscape, Some((p, _))) => *p,
            _ => pen,
        };
        let t = parent.pre_concat(g.transform());
        let saved = self.enter_group(g, t);
        for node in g.children() {
            match node {
                usvg::Node::Group(child) => self.group(child, pen, t, out),
                usvg::Node::Path(p) => self.path(p, pen, t, out),
                usvg::Node::Text(text) if self.opts.text != TextMode::Outline => {
                    self.stroke_text(text, pen, t, out)
                }
                usvg::Node::Text(text) => {
                    let flat = text.flattened();
                    if flat.children().is_empty() {
                        self.texts_without_glyphs += 1;
                    } else {
                        self.group(flat, pen, t, out);
                    }
                }
                usvg::Node::Image(_) => self.images += 1,
            }
        }
        self.leave_group(saved);
    }

    /// Sets a text element in single-stroke faces, each stroke on the pen of its layer (or of
    /// its colour), clipped by the clip in force and, with `--occlude`, hidden by the fills painted
    /// above it, as the paths around it are.
    ///
    /// With `--text native`, text outside any clip and not occluded becomes labels for the
    /// plotter's own font where it can (see [`text::TextSetter::set`]); a clip or an occluding
    /// fill cuts letters, which a label cannot follow.
    fn stroke_text(&mut self, text: &usvg::Text, pen: u32, t: usvg::Transform, out: &mut Drawing) {
        let mut strokes = Vec::new();
        let mut labels = Vec::new();
        let native = self.opts.text == TextMode::Native && self.painting.clip.is_none() && !self.opts.occlude;
        if self.opts.text == TextMode::Native && !native {
            *self.text.not_labels.entry("clipped or under --occlude (a label cannot be cut)").or_default() +=
                1;
        }
        self.text.set(text, t, self.opts.tolerance, &mut strokes, native.then_some(&mut labels));
        let mut lines = Vec::with_capacity(strokes.len());
        for (colour, s) in strokes {
            let pen = self.text_pen(colour, pen);
            if s.is_finite() {
                lines.push((pen, s));
            }
        }
        self.paint_lines(lines, out);
        for (colour, label) in labels {
            let pen = self.text_pen(colour, pen);
            if label.is_finite() {
                out.layer_mut(pen).labels.push(label);
            }
        }
    }

    /// The pen of text of `colour` in a group on `pen`, by the layer mode.
    fn text_pen(&mut self, colour: Option<text::Rgb>, pen: u32) -> u32 {
        match self.opts.layers {
            LayerMode::Color => {
                let next = self.colors.len() as u32 + 1;
                *self.colors.entry(colour.unwrap_or((0, 0, 0))).or_insert(next)
            }
            LayerMode::Single => 1,
            LayerMode::Inkscape => pen,
        }
    }

    /// Flattens a curve, but only where it can reach the viewport: a piece whose control points all
    /// lie outside it (so the whole piece does, by the convex-hull property) is replaced by its
    /// chord, which clipping then removes; a piece far larger than the viewport is split first. A
    /// huge curve passing through the page therefore costs segments only on the page.
    fn flatten_visible(&mut self, b: Bezier, out: &mut Vec<Point>, depth: u32) {
        let mut bb = crate::geom::Rect::EMPTY;
        for p in &b.points {
            bb.include(*p);
        }
        let v = self.viewport;
        let outside = bb.max.x < v.min.x || bb.min.x > v.max.x || bb.max.y < v.min.y || bb.min.y > v.max.y;
        if outside || !bb.min.is_finite() || !bb.max.is_finite() {
            out.push(*b.points.last().unwrap_or(&Point::ZERO));
            return;
        }
        let big = bb.width().max(bb.height()) > 4.0 * v.width().max(v.height());
        if big && depth < 64 {
            let (l, r) = b.split(0.5);
            self.flatten_visible(l, out, depth + 1);
            self.flatten_visible(r, out, depth + 1);
            return;
        }
        self.flattener.flatten_segment(&Segment::Poly(b), out);
    }

    fn path(&mut self, p: &usvg::Path, pen: u32, t: usvg::Transform, out: &mut Drawing) {
        if !p.is_visible() || (p.fill().is_none() && p.stroke().is_none()) {
            return;
        }
        let pen = match self.opts.layers {
            LayerMode::Color => {
                let paint = p.stroke().map(|s| s.paint()).or_else(|| p.fill().map(|f| f.paint()));
                let key = match paint {
                    Some(usvg::Paint::Color(c)) => (c.red, c.green, c.blue),
                    _ => (0, 0, 0),
                };
                let next = self.colors.len() as u32 + 1;
                *self.colors.entry(key).or_insert(next)
            }
            LayerMode::Single => 1,
            LayerMode::Inkscape => pen,
        };
        let subpaths = self.subpaths(p.data(), t);
        if p.fill().is_some() {
            let closed: Vec<Polyline> = subpaths.iter().filter(|s| s.points.len() >= 3).cloned().collect();
            if !closed.is_empty() {
                self.report.filled.push((pen, closed));
            }
        }
        self.paint_path(p, pen, t, &subpaths, out);
    }
}
