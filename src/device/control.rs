//! How a stream reports as it goes and is told to stop: the one interface between every protocol's
//! streamer and the program driving it (progress bar, checkpoint file, Ctrl-C).

use std::sync::atomic::{AtomicBool, Ordering};

/// Observes a stream. Every method has a default, so an implementation picks what it needs.
pub trait Monitor {
    /// Whether the user asked to stop (Ctrl-C). Polled between sends; a streamer that sees it
    /// stops the plotter safely and returns [`crate::ErrorKind::Interrupted`].
    fn cancelled(&self) -> bool {
        false
    }
    /// Whether the plot should hold for now (Grbl: feed hold `!`, resumed with `~` once this is
    /// false again; HP-GL: no more data is sent while it holds).
    fn hold(&self) -> bool {
        false
    }
    /// `sent` of `total` plot bytes have gone out.
    fn progress(&mut self, _sent: usize, _total: usize) {}
    /// The device has taken the first `bytes` of the plot bytes out of its buffer (drawn, or the
    /// instruction under way): from an HP-GL plotter's free buffer space, after every query —
    /// also while the buffer is full and nothing can be sent.
    fn plotted(&mut self, _bytes: usize) {}
    /// The plot has paused for a pen change, with the pen raised and the carriage parked: return
    /// once the user has loaded `pen` (`true`), or `false` to stop the plot there (it ends as
    /// interrupted, resumable from the new pen's first unit). By default the plot goes on at once.
    fn pen_change(&mut self, _pen: u32) -> bool {
        true
    }
    /// The device has certainly carried out the first `units` units of the job (HP-GL
    /// instructions, G-code lines), counted from the start of the whole job; a resumed job
    /// continues from there.
    fn confirmed(&mut self, _units: usize) {}
}

/// A monitor that only passes progress on to a closure `(sent, total)`.
pub struct OnProgress<F>(pub F);
impl<F: FnMut(usize, usize)> Monitor for OnProgress<F> {
    fn progress(&mut self, sent: usize, total: usize) {
        (self.0)(sent, total)
    }
}

/// A monitor that observes nothing.
pub struct Quiet;
impl Monitor for Quiet {}

/// A monitor that records the confirmations and stops when a flag is set: handy for tests and for
/// driving a stream from another thread.
#[derive(Default)]
pub struct Recorder<'a> {
    /// Set to stop the stream.
    pub stop: Option<&'a AtomicBool>,
    /// The last confirmed unit count.
    pub confirmed: usize,
    /// The last `sent` progress value.
    pub sent: usize,
}

impl Monitor for Recorder<'_> {
    fn cancelled(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::SeqCst))
    }
    fn progress(&mut self, sent: usize, _total: usize) {
        self.sent = sent;
    }
    fn confirmed(&mut self, units: usize) {
        self.confirmed = self.confirmed.max(units);
    }
}
