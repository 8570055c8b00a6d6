//! The time left while plotting: what the progress bar shows.
//!
//! Bytes sent are not bytes drawn: the device's buffer holds up to its size (less the reserve)
//! ahead of the pen. An HP-GL plotter says how much it has taken off its buffer (its free space,
//! asked after every send and while it is full), and that is what has been drawn; otherwise it is
//! what was sent less a full buffer. On a simulated controller, which consumes at the byte rate and
//! moves no motors, the time left is the byte time alone, which is then exact.
//!
//! Where the job's moves are located in its bytes ([`TimeLeft::motion_by_byte`], the stream's own
//! timeline of the plot-time model), what is left is a pipeline run forward from now: each move
//! starts once its last byte has come down the line and the move before it is done, and the line
//! carries the bytes at its rate, never more than the buffer ahead of the pen — so a plot that is
//! bound by the pen in its long strokes and by the line in its many short ones takes the sum of
//! both along the way. The pace observed against what the pipeline predicted for the part already
//! done then corrects for a device slower or faster than its profile. Without a timeline the
//! estimate is the larger of the model's motion left and the bytes left at the link's rate, moved
//! to the observed pace by a fifth of the way.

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
        self.left_plotted(sent, None, elapsed)
    }

    /// [`TimeLeft::left`] where the device said how much it has taken out of its buffer
    /// (`plotted` bytes of the job, from an HP-GL plotter's free buffer space): that, not what was
    /// sent less a full buffer, is what has been drawn.
    ///
    /// ```
    /// let t = penplot::ops::eta::TimeLeft {
    ///     motion_s: 100.0, total_bytes: 1000, byte_rate: 1e6, link_only: false, start_bytes: 0,
    ///     buffered: 900, motion_by_byte: Vec::new(),
    /// };
    /// // All sent at once into a large buffer, a tenth of it plotted: 90 s of the model left.
    /// assert_eq!(t.left_plotted(1000, Some(100), 0.0), 90.0);
    /// ```
    pub fn left_plotted(&self, sent: usize, plotted: Option<usize>, elapsed: f64) -> f64 {
        let total = self.total_bytes.max(1) as f64;
        // What has been drawn: what the device took from its buffer, or else what was sent less
        // what a full buffer holds.
        let drawn = plotted
            .map_or(sent.saturating_sub(self.buffered), |p| p.min(sent))
            .max(self.start_bytes.min(sent));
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
        if !self.motion_by_byte.is_empty() {
            // Where the moves are known in the bytes: the pipeline of link and pen, and the pace
            // observed against what it predicted for the part already done.
            let ahead = self.pipeline(drawn, sent);
            let whole = self.pipeline(self.start_bytes, self.start_bytes);
            let expected = whole - ahead;
            let done_here = done_by(drawn) - done_by(self.start_bytes);
            if expected <= 0.0 || elapsed <= 0.0 || done_here <= 0.0 {
                return ahead;
            }
            // The pipeline holds the profile's speeds and the line's rate, so the pace corrects
            // only a device slower or faster than its profile: the first 15 % either way are the
            // model's own error (the set-up before the first move, the plotter's rounding), not
            // the device's pace; beyond them it is trusted by degrees, fully by half of the way,
            // and never beyond a factor of two.
            let w = (1.0 - (done_here / self.motion_s.max(1e-9)) / 0.5).clamp(0.0, 1.0);
            let off = (elapsed / expected).clamp(0.5, 2.0) - 1.0;
            let pace = 1.0 + off.signum() * (off.abs() - 0.15).max(0.0);
            return ahead * (w + (1.0 - w) * pace);
        }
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

    /// Seconds from now to the end of the plot when `drawn` of the job's bytes are drawn and
    /// `sent` are sent, by [`TimeLeft::motion_by_byte`]: the device carries out each move once its
    /// last byte has arrived and the move before it is done; the link carries the bytes at
    /// [`TimeLeft::byte_rate`], never more than [`TimeLeft::buffered`] ahead of what is drawn.
    /// A plot alternately bound by the pen (long strokes) and by the line (many short ones) takes
    /// the sum of the two along the way, which the larger of their totals misses.
    fn pipeline(&self, drawn: usize, sent: usize) -> f64 {
        let m = &self.motion_by_byte;
        let rate = self.byte_rate.max(1e-9);
        let k = m.partition_point(|e| e.0 < drawn);
        let mut prev = if k == 0 { 0.0 } else { m[k - 1].1 };
        let (mut finish, mut arrive, mut at) = (0.0f64, 0.0f64, sent);
        let mut finishes: Vec<f64> = Vec::with_capacity(m.len() - k);
        let mut j = k;
        for (i, &(b, cum)) in m.iter().enumerate().skip(k) {
            if b > at {
                // The last of these bytes goes once the pen has taken the buffer down to room for
                // it: once the move before the one that ends at `b − buffered` is done.
                let need = b.saturating_sub(self.buffered);
                while j < i && m[j].0 < need {
                    j += 1;
                }
                let room = if j > k { finishes[j - 1 - k] } else { 0.0 };
                arrive = arrive.max(room) + (b - at) as f64 / rate;
                at = b;
            }
            finish = finish.max(arrive) + (cum - prev).max(0.0);
            prev = cum;
            finishes.push(finish);
        }
        finish
    }
}
