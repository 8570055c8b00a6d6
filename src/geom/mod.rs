//! Geometry at the bottom of the pipeline: points, rectangles, polylines, layers, drawings, pages and
//! affine transforms, all in page millimetres (origin top-left, y down, as in SVG).

mod drawing;
mod grid;
mod label;
mod page;
mod polyline;
mod rect;
mod transform;

pub use drawing::{Drawing, Layer};
pub use grid::{cell_lists, spatial_order, CellSpan, PointGrid};
pub use label::{Label, LABEL_WIDTH_PER_CAP};
pub use page::{PageSize, PAPER_NAMES};
pub use polyline::Polyline;
pub use rect::Rect;
pub use transform::{parse_svg_transform, rotate_about, Affine};

/// A point or vector in page millimetres.
pub type Point = glam::DVec2;

/// Largest coordinate accepted, mm (a kilometre: beyond any plotter, and far from `f64` trouble).
pub const COORDINATE_LIMIT: f64 = 1e6;
