//! The PNG preview, rasterised with tiny-skia.

use super::svg::{pen_color, travel_moves};
use crate::error::{Error, Result};
use crate::geom::Drawing;
use tiny_skia::{Color, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// Largest preview side in pixels; beyond it `--dpi` is too high for the page.
pub const MAX_SIDE: u32 = 20_000;
/// The most pixels a preview may have (400 MB of image in memory).
pub const MAX_PIXELS: u64 = 100_000_000;

/// Renders `drawing` at `dpi` on a white page; with `travel`, pen-up moves in grey.
pub fn write_png(drawing: &Drawing, dpi: f64, travel: bool) -> Result<Vec<u8>> {
    let drawing = &*crate::text::native::lower(drawing);
    if !(dpi.is_finite() && dpi > 0.0) {
        return Err(Error::usage(format!("--dpi {dpi}: give a positive number")));
    }
    let scale = dpi / 25.4;
    let (w, h) = ((drawing.page.width * scale).ceil(), (drawing.page.height * scale).ceil());
    if !(w >= 1.0 && h >= 1.0 && w <= MAX_SIDE as f64 && h <= MAX_SIDE as f64 && w * h <= MAX_PIXELS as f64) {
        return Err(Error::usage(format!(
            "a {w}×{h} pixel preview is out of range (1–{MAX_SIDE} px a side, {} million pixels in all): choose a smaller --dpi",
            MAX_PIXELS / 1_000_000
        )));
    }
    let mut pixmap =
        Pixmap::new(w as u32, h as u32).ok_or_else(|| Error::usage("cannot allocate the preview image"))?;
    pixmap.fill(Color::WHITE);
    let ts = Transform::from_scale(scale as f32, scale as f32);
    let stroke =
        Stroke { width: 0.3, line_cap: LineCap::Round, line_join: LineJoin::Round, ..Stroke::default() };
    for layer in &drawing.layers {
        let mut pb = PathBuilder::new();
        for path in &layer.paths {
            for (i, p) in path.points.iter().enumerate() {
                if i == 0 {
                    pb.move_to(p.x as f32, p.y as f32);
                } else {
                    pb.line_to(p.x as f32, p.y as f32);
                }
            }
        }
        if let Some(p) = pb.finish() {
            let mut paint = Paint::default();
            paint.set_color(parse_hex(pen_color(layer.pen)));
            paint.anti_alias = true;
            pixmap.stroke_path(&p, &paint, &stroke, ts, None);
        }
    }
    if travel {
        let mut pb = PathBuilder::new();
        for (a, b) in travel_moves(drawing) {
            pb.move_to(a.x as f32, a.y as f32);
            pb.line_to(b.x as f32, b.y as f32);
        }
        if let Some(p) = pb.finish() {
            let mut paint = Paint::default();
            paint.set_color(Color::from_rgba8(127, 127, 127, 160));
            let thin = Stroke { width: 0.15, ..Stroke::default() };
            pixmap.stroke_path(&p, &paint, &thin, ts, None);
        }
    }
    pixmap.encode_png().map_err(|e| Error::input(format!("PNG encoding failed: {e}")))
}

fn parse_hex(s: &str) -> Color {
    let v = u32::from_str_radix(s.trim_start_matches('#'), 16).unwrap_or(0);
    Color::from_rgba8((v >> 16) as u8, (v >> 8) as u8, v as u8, 255)
}
