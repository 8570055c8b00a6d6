//! Talking to plotters: the HP-GL buffer-query streamer over any serial link, and a simulated HP-GL
//! plotter that answers like one on the other end of a pseudo-terminal.

pub mod grbl;
pub mod marlin;
pub mod sim;
pub mod stream;

pub use grbl::{stream_grbl, GrblReport, GrblSim, GrblSimReport};
pub use marlin::{numbered, stream_marlin, MarlinReport, MarlinSim};
pub use sim::{SimConfig, SimReport, Simulator};
pub use stream::{split_instructions, stream_hpgl, StreamOptions, StreamReport};
