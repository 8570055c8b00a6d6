//! Single-stroke text: the Hershey fonts shipped in the binary, and text layout.
//!
//! A pen draws a letter once, so plotter text is set in stroke fonts rather than outlines. The
//! faces ([`faces`], [`Face::by_name`]) are Dr. A. V. Hershey's, in James Hurt's JHF format
//! (`src/text/fonts/`, with their acknowledgement in `src/text/fonts/README`), read by
//! [`jhf::parse`] once, on first use. A [`Glyph`] is in normalised units — cap height 1.0,
//! baseline at y = 0, y up — so every caller (scene text, SVG text, HP-GL labels) scales it by
//! its own cap height. [`layout`] sets lines at a point, [`layout_on_path`] along a polyline.
//!
//! ```
//! use penplot::geom::Point;
//! use penplot::text::{layout, Face, TextStyle};
//! let style = TextStyle::new(Face::by_name("script").unwrap(), 8.0);
//! let set = layout("Plotter", Point::new(20.0, 40.0), &style)?;
//! assert!(!set.strokes.is_empty() && set.warnings.is_empty());
//! # Ok::<(), penplot::Error>(())
//! ```

mod face;
pub mod jhf;
mod layout;
pub mod native;
mod specimen;

pub use face::{faces, Coverage, Face, Glyph, Script, ASCII_RECORDS, DESCENDER, UNITS_PER_CAP, X_HEIGHT};
pub use layout::{
    cell_map, check_length, layout, layout_on_path, push_glyph, Align, Anchor, PathMeasure, Setter, Slot,
    TextLayout, TextStyle, MAX_SIZE_MM, MAX_SLANT_DEG, MAX_TEXT_CHARS, TAB_SPACES,
};
pub use specimen::{specimen, SPECIMEN_SIZE};
