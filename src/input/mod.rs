//! Readers of drawings made elsewhere: SVG (through usvg), HP-GL and G-code.

pub mod file;
pub mod gcode;
pub mod hpgl;
pub mod svg;

pub use gcode::{parse_gcode, GcodePlot};
pub use hpgl::{parse_hpgl, HpglPlot};
pub use svg::{read_svg, LayerMode, SvgOptions};
