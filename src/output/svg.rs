//! The SVG preview (docs/commands.md): size in mm with a matching viewBox, one Inkscape layer per pen,
//! strokes in plot order, coordinates to 3 decimals (1 µm), optional pen-up travel.

use crate::geom::{Drawing, Point};
use std::fmt::Write;

/// Preview colours by pen (pen 1 first), cycling.
pub const PEN_COLORS: &[&str] =
    &["#000000", "#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"];

/// The preview colour of `pen`.
pub fn pen_color(pen: u32) -> &'static str {
    PEN_COLORS[(pen.max(1) as usize - 1) % PEN_COLORS.len()]
}

/// Writes a coordinate with 3 decimals, without trailing zeros.
pub(crate) fn num(out: &mut String, v: f64) {
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
    let start = out.len();
    let _ = write!(out, "{v:.3}");
    let trimmed = out[start..].trim_end_matches('0').trim_end_matches('.').len();
    out.truncate(start + trimmed);
    if out.len() == start + 1 && out.ends_with('-') {
        out.truncate(start);
        out.push('0');
    }
}

/// The SVG document of `drawing`; with `travel`, pen-up moves between consecutive strokes (layer
/// changes included) in a group `id="travel"`.
pub fn write_svg(drawing: &Drawing, travel: bool) -> String {
    let drawing = &*crate::text::native::lower(drawing);
    let (w, h) = (drawing.page.width, drawing.page.height);
    let mut out = String::with_capacity(drawing.segment_count() * 18 + 512);
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str("<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\" width=\"");
    num(&mut out, w);
    out.push_str("mm\" height=\"");
    num(&mut out, h);
    out.push_str("mm\" viewBox=\"0 0 ");
    num(&mut out, w);
    out.push(' ');
    num(&mut out, h);
    out.push_str("\">\n");
    for layer in &drawing.layers {
        let _ = writeln!(
            out,
            "<g id=\"layer{}\" inkscape:groupmode=\"layer\" inkscape:label=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"0.3\" stroke-linecap=\"round\" stroke-linejoin=\"round\">",
            layer.pen,
            escape(&layer.label()),
            pen_color(layer.pen)
        );
        for path in &layer.paths {
            out.push_str("<polyline points=\"");
            for (i, p) in path.points.iter().enumerate() {
                if i > 0 {
                    out.push(' ');
                }
                num(&mut out, p.x);
                out.push(',');
                num(&mut out, p.y);
            }
            out.push_str("\"/>\n");
        }
        out.push_str("</g>\n");
    }
    if travel {
        out.push_str("<g id=\"travel\" fill=\"none\" stroke=\"#7f7f7f\" stroke-width=\"0.15\" stroke-dasharray=\"1 1\">\n");
        for (a, b) in travel_moves(drawing) {
            out.push_str("<line x1=\"");
            num(&mut out, a.x);
            out.push_str("\" y1=\"");
            num(&mut out, a.y);
            out.push_str("\" x2=\"");
            num(&mut out, b.x);
            out.push_str("\" y2=\"");
            num(&mut out, b.y);
            out.push_str("\"/>\n");
        }
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
}

/// The pen-up moves between consecutive strokes in plot order.
pub fn travel_moves(drawing: &Drawing) -> Vec<(Point, Point)> {
    let drawing = &*crate::text::native::lower(drawing);
    let mut moves = Vec::new();
    let mut last: Option<Point> = None;
    for path in drawing.paths() {
        if let (Some(a), Some(b)) = (last, path.start()) {
            if a != b {
                moves.push((a, b));
            }
        }
        last = path.end();
    }
    moves
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
