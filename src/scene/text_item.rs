//! `[[text]]` items: single-stroke text set at a point or along a curve (docs/scenes.md).
//!
//! Keys: `text` (required; newlines break lines), `font` (a name from `penplot fonts`, default
//! `hershey-sans`), `size` (cap height, mm, default 5), `at` (the text's point, required unless
//! `path` is given), `align` (`left`, `center`/`centre`, `right`), `anchor` (`baseline`, `top`,
//! `middle`, `bottom`), `line_spacing` (baselines apart, in cap heights, default 1.6), `rotate`
//! (degrees, clockwise, about `at`; along a path, added to each glyph's tangent), `slant`
//! (degrees, tops to the right), `letter_spacing` (mm), `path` (an inline curve item, as a
//! `[[curve]]` table: the text's baseline runs along it), `offset` (with `path`: the arc length, mm,
//! where the alignment point lies, as SVG's `startOffset`), `pen`, `transform` (an SVG transform
//! applied to the set text). Unlike other items, `at`, `size` and `rotate` do not fit the item into
//! a box: they are the text's own point, cap height and angle.

use super::reader::Item;
use super::*;
use crate::text::{Align, Anchor, Face, TextStyle};

/// A parsed `[[text]]` item: the text laid out once when the scene is read (so its warnings are
/// known then), laid out again at render time only if a path must be flattened at another
/// tolerance.
pub struct TextItem {
    text: String,
    style: TextStyle,
    at: Point,
    /// The path, as a curve item (placed by its own keys), and the offset along it.
    path: Option<(SceneItem, Option<f64>)>,
    transform: Option<Affine>,
    /// The strokes at the scene's tolerance, and that tolerance.
    strokes: Vec<Polyline>,
    tolerance: f64,
    /// What the layout warned about, each naming the item and its line.
    pub warnings: Vec<String>,
}

impl std::fmt::Debug for TextItem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TextItem")
            .field("chars", &self.text.chars().count())
            .field("face", &self.style.face.name)
            .field("size", &self.style.size)
            .finish()
    }
}

/// The keys a `[[text]]` item accepts.
const TEXT_KEYS: &[&str] = &[
    "text",
    "font",
    "size",
    "at",
    "align",
    "anchor",
    "line_spacing",
    "rotate",
    "slant",
    "letter_spacing",
    "path",
    "offset",
    "pen",
    "transform",
];

/// Builds one `[[text]]` item, laid out at the scene's `tolerance` (for its path).
pub fn build_text(item: &mut Item, tolerance: f64) -> Result<SceneItem> {
    let label = item.label.clone();
    let item = &*item;
    let text = item.str("text")?.ok_or_else(|| item.error("missing key `text` (the string to set)"))?;
    crate::text::check_length(text).map_err(|e| item.key_error("text", e.message))?;
    let face = match item.str("font")? {
        None => Face::default_face(),
        Some(name) => Face::find(name).map_err(|e| item.key_error("font", with_nearest(e.message, name)))?,
    };
    if matches!(item.raw("rotate").map(|v| v.get_ref()), Some(DeValue::Array(_))) {
        return Err(item.key_error("rotate", "expected a number of degrees (text turns in the page's plane)"));
    }
    let mut style = TextStyle::new(face, 5.0);
    if let Some(s) = item.f64("size")? {
        style.size = s;
    }
    if let Some(a) = item.str("align")? {
        style.align = Align::parse(a).ok_or_else(|| {
            item.key_error("align", format!("`{a}`: use left, center (or centre) or right"))
        })?;
    }
    if let Some(a) = item.str("anchor")? {
        style.anchor = Anchor::parse(a)
            .ok_or_else(|| item.key_error("anchor", format!("`{a}`: use baseline, top, middle or bottom")))?;
    }
    style.line_spacing = item.f64("line_spacing")?.unwrap_or(style.line_spacing);
    style.rotate_deg = item.f64("rotate")?.unwrap_or(0.0);
    style.slant_deg = item.f64("slant")?.unwrap_or(0.0);
    style.letter_spacing = item.f64("letter_spacing")?.unwrap_or(0.0);
    if let Some((field, msg)) = style.problem() {
        let key = match field {
            "rotate_deg" => "rotate",
            "slant_deg" => "slant",
            other => other,
        };
        return Err(item.key_error(key, msg));
    }
    let transform = match item.str("transform")? {
        None => None,
        Some(s) => Some(parse_svg_transform(s).map_err(|m| item.key_error("transform", m))?),
    };
    let pen = item.uint("pen")?.unwrap_or(1);
    if !(1..=255).contains(&pen) {
        return Err(item.key_error("pen", format!("pen {pen}: pens are numbered from 1 to 255")));
    }
    let offset = item.f64("offset")?;
    let at = item.point("at")?;
    let path = match item.table("path")? {
        None => None,
        Some(mut sub) => {
            if at.is_some() {
                return Err(
                    item.error("give `at` or `path`, not both (along a path, `offset` places the text)")
                );
            }
            Some((build_curve(&mut sub)?, offset))
        }
    };
    if path.is_none() && offset.is_some() {
        return Err(item.key_error("offset", "`offset` is an arc length along `path`: give a path"));
    }
    let at = match (at, &path) {
        (Some(p), _) => checked(item, "at", vec![p])?[0],
        (None, Some(_)) => Point::ZERO,
        (None, None) => {
            return Err(
                item.error("missing key `at` (the text's point [x, y]) or `path` (a curve to set it along)")
            )
        }
    };
    item.finish(TEXT_KEYS)?;
    let mut t = TextItem {
        text: text.to_string(),
        style,
        at,
        path,
        transform,
        strokes: Vec::new(),
        tolerance,
        warnings: Vec::new(),
    };
    let (strokes, warnings) = t.set(tolerance).map_err(|e| item.error(e.message))?;
    t.strokes = strokes;
    t.warnings = warnings.into_iter().map(|w| item.error(w).message).collect();
    Ok(SceneItem {
        label,
        pen: pen as u32,
        geometry: Geometry::Text(std::sync::Arc::new(t)),
        dimension: None,
        placement: Placement::default(),
        clip: false,
    })
}

impl TextItem {
    /// Lays the text out: at its point, or along its path flattened within `tolerance`; then
    /// through its transform.
    fn set(&self, tolerance: f64) -> Result<(Vec<Polyline>, Vec<String>)> {
        let laid = match &self.path {
            None => crate::text::layout(&self.text, self.at, &self.style)?,
            Some((curve, offset)) => {
                let Geometry::Curve(bez) = &curve.geometry else {
                    return Err(Error::input("the text's path is not a curve"));
                };
                let mut flattener = Flattener::new(tolerance);
                let placed = curve.placed(bez, &mut flattener);
                let mut pts = Vec::new();
                flattener.flatten_path_into(&placed, &mut pts);
                crate::text::layout_on_path(&self.text, &pts, *offset, &self.style)?
            }
        };
        let mut strokes = laid.strokes;
        if let Some(t) = &self.transform {
            for s in &mut strokes {
                s.transform(t);
            }
        }
        let far = |s: &Polyline| {
            let b = s.bounds();
            !s.is_finite() || b.min.abs().max_element().max(b.max.abs().max_element()) > COORDINATE_LIMIT
        };
        if strokes.iter().any(far) {
            return Err(Error::input(format!(
                "the set text reaches beyond ±{COORDINATE_LIMIT} mm: give a smaller size or a nearer point"
            )));
        }
        Ok((strokes, laid.warnings))
    }

    /// The text as labels the plotter draws in its own font (`--text native`), and the strokes
    /// of what cannot be labels: the lines outside the plotter's character set
    /// ([`crate::text::native::unlabelable`]), or all of it along a path (a plotter's labels run
    /// straight). The warnings say which, without the item's name.
    pub fn labels(&self, tolerance: f64) -> Result<crate::text::native::NativeText> {
        if self.path.is_some() {
            let strokes = self.strokes(tolerance)?;
            return Ok(crate::text::native::NativeText {
                labels: Vec::new(),
                strokes,
                warnings: vec![
                    "text along a path is drawn as strokes, not labels: a plotter's labels run straight"
                        .into(),
                ],
            });
        }
        let mut set = crate::text::native::layout_native(&self.text, self.at, &self.style)?;
        if let Some(t) = &self.transform {
            for s in &mut set.strokes {
                s.transform(t);
            }
            for l in &mut set.labels {
                l.transform(t);
            }
        }
        let far = |q: &Point| !q.is_finite() || q.abs().max_element() > COORDINATE_LIMIT;
        if set.labels.iter().any(|l| l.corners().iter().any(far)) {
            return Err(Error::input(format!(
                "the set text reaches beyond ±{COORDINATE_LIMIT} mm: give a smaller size or a nearer point"
            )));
        }
        Ok(set)
    }

    /// The strokes on the page at `tolerance` (the one the scene was read at reuses the layout).
    pub fn strokes(&self, tolerance: f64) -> Result<Vec<Polyline>> {
        if self.path.is_none() || tolerance == self.tolerance {
            return Ok(self.strokes.clone());
        }
        self.set(tolerance).map(|(s, _)| s)
    }
}

/// An unknown font's message, with the single-stroke face SVG text in that font is set in, where
/// the name says which (`helvetica` → hershey-sans).
pub(crate) fn with_nearest(message: String, name: &str) -> String {
    match crate::input::svg::text::nearest_face(name) {
        Some(f) => format!(
            "unknown font `{name}`: the nearest is `{}` (what SVG text in {name} is set in); or {}",
            f.name,
            message.split_once(": ").map_or(message.as_str(), |(_, rest)| rest)
        ),
        None => message,
    }
}
