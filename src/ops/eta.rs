//! The time left while plotting: what the progress bar shows.
//!
//! Bytes sent are not bytes drawn: the device's buffer holds up to its size (less the reserve)
//! ahead of the pen, so what is left counts from what was sent less that. Before the plot has shown
//! its pace, the estimate is a prior: the larger of the plot-time model (motion) and those bytes at
//! the link's byte rate (a plot of many short strokes at 9600 baud is bound by the line, not the
//! pen) — or, on a simulated controller, which consumes at the byte rate and moves no motors, the
//! byte time alone, which is then exact. What is left of the motion is the model's time of what is
//! not yet drawn, located in the bytes where the job's moves are ([`TimeLeft::motion_by_byte`]);
//! on a real device (and on the simulated HP-GL plotter, which moves motors) the estimate moves to
//! the pace actually observed against the model's, fully so by a fifth of the way.

/// Estimates the time left of a stream.
#[derive(Clone, Debug)]
pub struct TimeLeft {
    /// The model's time for the whole job, s.
    pub motion_s: f64,
    /// Bytes in the whole job.
    pub total_bytes: usize,
    /// Bytes per second the link carries.
    pub byte_rate: f64,
    /// The device moves no motors (a simulator): only the bytes take time.
    pub link_only: bool,
    /// Bytes already done when this stream started (a resumed plot).
    pub start_bytes: usize,
    /// Bytes the device holds unplotted once its buffer is full (its buffer less the reserve kept
    /// free): sent is not drawn until they drain.
    pub buffered: usize,
    /// Where the model's time falls in the bytes: `(byte, seconds of motion complete once that
    /// byte is drawn)`, increasing, in the same seconds as [`TimeLeft::motion_s`] (for an HP-GL job
    /// whose bytes are far from even in time: a short `PD` of a long stroke). Empty: the motion is
    /// spread evenly over the bytes.
    pub motion_by_byte: Vec<(usize, f64)>,
}

impl TimeLeft {
    /// Seconds left when `sent` of the job's bytes are done, `elapsed` seconds into this stream.
    ///
    /// ```
    /// let t = penplot::ops::eta::TimeLeft {
    ///     motion_s: 100.0, total_bytes: 1000, byte_rate: 100.0, link_only: false, start_bytes: 0,
    ///     buffered: 0, motion_by_byte: Vec::new(),
    /// };
    /// assert_eq!(t.left(0, 0.0), 100.0); // the model says 100 s, the link 10 s
    /// // Half done in 10 s: the pace says 10 s more, and by now it is trusted entirely.
    /// assert!((t.left(500, 10.0) - 10.0).abs() < 1e-9);
    /// ```
    pub fn left(&self, sent: usize, elapsed: f64) -> f64 {
        let total = self.total_bytes.max(1) as f64;
        // What has been drawn: what was sent, less what waits in the device's buffer.
        let drawn = sent.saturating_sub(self.buffered).max(self.start_bytes.min(sent));
        let remaining = (self.total_bytes.saturating_sub(drawn)) as f64;
        let link = remaining / self.byte_rate.max(1e-9);
        if self.link_only {
            return link;
        }
        // The model's seconds done once `b` bytes are drawn.
        let done_by = |b: usize| {
            if self.motion_by_byte.is_empty() {
                self.motion_s * (b as f64 / total).min(1.0)
            } else {
                let k = self.motion_by_byte.partition_point(|m| m.0 < b);
                if k == 0 {
                    0.0
                } else {
                    self.motion_by_byte[k - 1].1
                }
            }
        };
        let model_left = (self.motion_s - done_by(drawn)).max(0.0);
        let prior = model_left.max(link);
        let done_here = done_by(drawn) - done_by(self.start_bytes);
        if done_here <= 0.0 || elapsed <= 0.0 {
            return prior;
        }
        // The pace observed against the model's, trusted fully by a fifth of the way.
        let observed = (model_left * elapsed / done_here).max(link);
        let w = (1.0 - (done_here / self.motion_s.max(1e-9)) / 0.2).clamp(0.0, 1.0);
        w * prior + (1.0 - w) * observed
    }
}
