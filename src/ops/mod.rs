//! Toolpath operations on drawings: clipping, ordering, statistics and the plot-time model.
//! Every operation is a plain function on [`crate::geom::Drawing`]s; none knows about file formats.

pub mod clip;
pub mod dimension;
pub mod layout;
pub mod merge;
pub mod sort;
pub mod stats;

pub use sort::sort_drawing;
pub use stats::{plot_time, Stats};
