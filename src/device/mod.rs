//! Talking to plotters, in the order a plot goes: a [`PlotJob`] cut into resumable units
//! ([`job`]), streamed over a link ([`transport`]) with the device's protocol, observed by a
//! [`Monitor`] (progress, checkpoints, Ctrl-C); and simulated devices that answer like the real
//! ones on the other end of a pseudo-terminal, with fault injection.
//!
//! One folder per protocol, each with its streamer (`mod.rs`), its simulator (`sim.rs`) and
//! whatever else the protocol has (direct commands, a pace model):
//!
//! | folder | devices | streams by | simulator stands for |
//! |---|---|---|---|
//! | [`hpgl`] | HP 7475A, 7550A, 7585B … | `ESC.B` buffer queries, Xon/Xoff, RTS/CTS, ENQ/ACK | HP 7475A ROM |
//! | [`grbl`] | Grbl 1.1 machines | character counting in the 128-byte buffer | Grbl 1.1h |
//! | [`marlin`] | Marlin 2 machines | numbered, checksummed lines, one in flight | Marlin 2.1 |
//! | [`ebb`] | AxiDraw-class EBB boards | one command per `OK` | EBB firmware 2.8.1 |
//!
//! A new protocol is a new folder that provides the same two things — a streamer of
//! [`PlotJob`] units reporting to a [`Monitor`], and a simulator serving a port until it is told to
//! stop — and an implementation of [`Protocol`], chosen by [`protocol`] from the profile's
//! [`Flow`]. What every simulator shares (faults, motors, the carriage) is in [`sim`].

pub mod control;
pub mod ebb;
pub mod grbl;
pub mod hpgl;
pub mod job;
pub mod marlin;
mod protocol;
pub mod sim;
pub mod transport;

pub use control::{Monitor, Quiet, Recorder};
pub use ebb::{stream_ebb_units, EbbFaults, EbbOptions, EbbReport, EbbSim, EbbSimReport};
pub use grbl::{stream_grbl, GrblReport, GrblSim, GrblSimReport};
pub use hpgl::pace::Pace;
pub use hpgl::sim::{hp7475a_scaling_points, SimConfig, SimReport, Simulator, HP7475A_INSTRUCTIONS};
pub use hpgl::{query_hard_clip, split_instructions, stream_hpgl, stream_units, StreamOptions, StreamReport};
pub use job::{Checkpoint, PlotJob};
pub use marlin::{
    numbered, stream_marlin, MarlinCarriage, MarlinMotors, MarlinOptions, MarlinReport, MarlinSim,
    MARLIN_PLANNER,
};
pub use protocol::{Drawn, Protocol, SimSetup, StreamSetup, Streamed};
pub use sim::{Carriage, Faults, Motors};
pub use transport::ReadWrite;

pub use crate::profile::Flow;

/// The protocol that talks with `flow`.
///
/// ```
/// use penplot::device::{protocol, Flow};
/// assert_eq!(protocol(Flow::Grbl).name(), "Grbl");
/// assert_eq!(protocol(Flow::XonXoff).name(), "HP-GL");
/// ```
pub fn protocol(flow: Flow) -> Box<dyn Protocol> {
    match flow {
        Flow::Grbl => Box::new(crate::device::grbl::Grbl),
        Flow::Marlin => Box::new(crate::device::marlin::Marlin),
        Flow::Ebb => Box::new(crate::device::ebb::Ebb),
        flow => Box::new(crate::device::hpgl::Hpgl { flow }),
    }
}
