//! Readers of drawings made elsewhere: SVG (through usvg), HP-GL and G-code.

pub mod file;
pub mod gcode;
pub mod hpgl;
pub mod svg;

pub use gcode::{parse_gcode, GcodePlot};
pub use hpgl::{parse_hpgl, HpglPlot};
pub use svg::{read_svg, DashMode, LayerMode, SvgOptions};

/// A plot read without a device profile, on a page of its own: points are plotter millimetres
/// (y up); the page covers the plotter's area from its origin to `frame` (the default device's
/// paper, mm) and the drawing wherever it goes beyond, with a 10 mm margin, y turned down. A fixed
/// frame keeps where the drawing is: two files that draw the same square at different places have
/// different bounds, along both axes.
pub fn unmapped_drawing<'a>(
    strokes: impl Iterator<Item = (u32, &'a [crate::geom::Point])> + Clone,
    frame: crate::geom::Point,
) -> crate::geom::Drawing {
    use crate::geom::{Drawing, PageSize, Point, Polyline, Rect};
    let mut b = Rect::from_corners(Point::ZERO, frame);
    for (_, pts) in strokes.clone() {
        for &p in pts {
            b.include(p);
        }
    }
    let margin = 10.0;
    let mut d = Drawing::new(PageSize::new(b.width() + 2.0 * margin, b.height() + 2.0 * margin));
    for (pen, pts) in strokes {
        let mapped = pts.iter().map(|p| Point::new(p.x - b.min.x + margin, b.max.y - p.y + margin)).collect();
        d.add(pen, Polyline::new(mapped));
    }
    d
}
