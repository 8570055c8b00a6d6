//! Readers of drawings made elsewhere: HP-GL (SVG and G-code come with the formats work).

pub mod hpgl;

pub use hpgl::{parse_hpgl, HpglPlot};
