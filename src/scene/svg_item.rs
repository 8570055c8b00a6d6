//! `[[svg]]` items: an SVG file drawn into the scene's page (docs/scenes.md), placed like every other
//! item — `transform`, `rotate`, `size` (the width of the SVG's page, mm), `at` (where the centre of
//! the SVG's page goes) — or, without them, at its own size with its page's corner at the page's
//! corner. Its layers go on `pen`, `pen + 1`, … in the order the SVG gives them.
//!
//! The SVG is drawn as a browser shows it: clipped by its clip paths and viewports, dashed strokes
//! as dashes (`dashes = "solid"` keeps them solid), and with `occlude = true` its filled shapes
//! hide what they cover, in paint order (off unless asked, here or by `render --occlude`).

use super::reader::Item;
use super::*;
use crate::input::{read_svg, DashMode, SvgOptions};

/// A parsed `[[svg]]` item: the file's bytes, read once when the scene is parsed, drawn when the
/// scene is rendered.
pub struct SvgItem {
    data: Vec<u8>,
    shown: String,
    /// The SVG's page in its own millimetres.
    page: PageSize,
    placement: Placement,
    dashes: DashMode,
    occlude: bool,
}

impl std::fmt::Debug for SvgItem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SvgItem").field("file", &self.shown).field("placement", &self.placement).finish()
    }
}

/// Builds one `[[svg]]` item.
pub fn build_svg(item: &mut Item, _page: PageSize) -> Result<SceneItem> {
    let file = item
        .str("file")?
        .ok_or_else(|| item.error("missing key `file` (the SVG's path, beside the scene)"))?;
    let (data, full) = read_item_file(item, "file", file)?;
    let shown = full.display().to_string();
    let (pen, placement) = common(item)?;
    let dashes = match item.str("dashes")? {
        None => item.src().svg_dashes,
        Some("pattern") => DashMode::Pattern,
        Some("solid") => DashMode::Solid,
        Some(other) => {
            return Err(item.key_error("dashes", format!("`{other}`: use \"pattern\" or \"solid\"")))
        }
    };
    let occlude = item.bool("occlude")?.unwrap_or(item.src().svg_occlude);
    item.finish(&["file", "pen", "at", "size", "rotate", "transform", "dashes", "occlude"])?;
    // Read once now, so a broken file is reported when the scene is read, and its page is known.
    // (Occlusion waits for the drawing: it changes no page.)
    let (d, _) = read_svg(&data, &shown, None, &SvgOptions { dashes, ..SvgOptions::default() })
        .map_err(|e| item.key_error("file", e.message))?;
    if pen as usize + d.layers.len() > 256 {
        return Err(
            item.key_error("pen", format!("{} layers from pen {pen} go past pen 255", d.layers.len()))
        );
    }
    let label = item.label.clone();
    Ok(SceneItem {
        label,
        pen,
        geometry: Geometry::Svg(std::sync::Arc::new(SvgItem {
            data,
            shown,
            page: d.page,
            placement,
            dashes,
            occlude,
        })),
        dimension: None,
        placement: Placement::default(),
        clip: false,
    })
}

impl SvgItem {
    /// The strokes on the page with their pens, flattened so that they lie within `tolerance` mm of
    /// the SVG's curves *after* placement: the SVG is read at `tolerance / σ`, σ the placement's
    /// largest stretch (its linear part's largest singular value), so no chord deviates by more
    /// than `tolerance` once scaled.
    /// Its text is drawn as `text` says.
    pub fn strokes(
        &self,
        tolerance: f64,
        pen: u32,
        text: crate::input::svg::TextMode,
    ) -> Result<Vec<(u32, Polyline)>> {
        let rect = self.page.rect();
        let corners = |a: Affine| {
            let mut r = Rect::EMPTY;
            for p in
                [rect.min, rect.max, Point::new(rect.min.x, rect.max.y), Point::new(rect.max.x, rect.min.y)]
            {
                r.include(a.transform_point2(p));
            }
            r
        };
        let t = self.placement.affine(|| rect, corners);
        let m = t.matrix2;
        // Largest singular value of the 2×2 linear part.
        let (a, b, c, d) = (m.x_axis.x, m.y_axis.x, m.x_axis.y, m.y_axis.y);
        let s1 = a * a + b * b + c * c + d * d;
        let det = a * d - b * c;
        let sigma = ((s1 + (s1 * s1 - 4.0 * det * det).max(0.0).sqrt()) / 2.0).sqrt();
        let tol = tolerance / sigma.max(1e-12);
        if !(tol.is_finite() && tol >= MIN_SVG_TOLERANCE) {
            return Err(Error::input(format!(
                "{}: placed {sigma:.0} times its size, its curves would need a tolerance of {tol:e} mm in the file: give a smaller `size` or a larger tolerance",
                self.shown
            )));
        }
        let opts = SvgOptions {
            tolerance: tol,
            text,
            dashes: self.dashes,
            occlude: self.occlude,
            ..SvgOptions::default()
        };
        let (d, _) = read_svg(&self.data, &self.shown, None, &opts)?;
        let mut out = Vec::new();
        for (k, layer) in d.layers.iter().enumerate() {
            for p in &layer.paths {
                let mut p = p.clone();
                p.transform(&t);
                out.push((pen + k as u32, p));
            }
        }
        Ok(out)
    }
}

/// The smallest tolerance an SVG is read at, mm (a tenth of a micrometre).
pub const MIN_SVG_TOLERANCE: f64 = 1e-4;
