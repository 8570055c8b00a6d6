//! The one trait every device protocol provides: stream a job's units to the device, and be the
//! device on the far end of a link. `session` plots and simulates through it without knowing
//! which protocol it talks.

use crate::device::{Monitor, ReadWrite};
use crate::error::Result;
use crate::profile::Profile;

/// What a protocol's streamer is given beyond the units: the device's profile and the link.
#[derive(Clone, Copy, Debug)]
pub struct StreamSetup<'a> {
    /// The device's profile (its buffer, speeds, pen commands, limits).
    pub profile: &'a Profile,
    /// The link's byte rate (bytes a second), for protocols that pace what they send.
    pub line_rate: f64,
    /// Where the pen changes: `(job unit, pen)` before which the carriage parks and the plot waits
    /// for the person at the plotter (protocols without pen select).
    pub pen_changes: &'a [(usize, u32)],
}

/// What a stream did: one line for the user, and what they should know that did not stop it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Streamed {
    /// `1234 lines`, `56789 bytes (12 buffer queries, 0 pauses)`.
    pub summary: String,
    /// Warnings and notes, each one line with its `warning:`/`note:` prefix.
    pub notes: Vec<String>,
}

/// What a simulated device is given: the profile it stands for, the paper loaded, the link's byte
/// rate and how many times faster than the machine it runs on the wall clock.
#[derive(Clone, Copy, Debug)]
pub struct SimSetup<'a> {
    /// The device's profile.
    pub profile: &'a Profile,
    /// The paper loaded (a name of the profile's).
    pub paper: &'a str,
    /// The link's bytes a second, sped up.
    pub rate: f64,
    /// How many times faster than the machine it runs.
    pub speedup: f64,
}

/// What a simulated device took: HP-GL bytes, or the lines it executed (one per line).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawn {
    /// The bytes.
    pub bytes: Vec<u8>,
    /// Whether its buffer overflowed (the host broke the flow control).
    pub overflowed: bool,
    /// What the device measured, for the user (its clock, the motors' top speeds and
    /// accelerations, anything over the profile's limits).
    pub note: Option<String>,
}

/// A device protocol: its streamer and its simulator. One implementation per folder of
/// [`crate::device`]; [`crate::device::protocol`] chooses it from the profile's flow control.
pub trait Protocol {
    /// The protocol's name, for messages (`HP-GL`, `Grbl`, `Marlin`, `EBB`).
    fn name(&self) -> &'static str;

    /// Streams `units` (from [`crate::device::PlotJob::from_unit`]: `preamble` of them replay the
    /// state, the rest start at job unit `start`) to the device on `port`, reporting to `monitor`.
    fn stream(
        &self,
        port: &mut dyn ReadWrite,
        units: &[Vec<u8>],
        preamble: usize,
        start: usize,
        setup: &StreamSetup<'_>,
        monitor: &mut dyn Monitor,
    ) -> Result<Streamed>;

    /// Is the device on `port` until `stop()` (the host has closed the port and the device is
    /// done): what it drew.
    fn simulate(
        &self,
        port: &mut dyn ReadWrite,
        setup: &SimSetup<'_>,
        stop: &dyn Fn() -> bool,
    ) -> Result<Drawn>;
}

/// Executed lines as the bytes of a sheet.
pub(crate) fn lines_bytes(lines: &[String]) -> Vec<u8> {
    lines.iter().flat_map(|l| [l.as_bytes(), b"\n"]).flatten().copied().collect()
}
