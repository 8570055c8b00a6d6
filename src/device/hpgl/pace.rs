//! How long the HP-GL a plotter holds can keep it from taking more data.
//!
//! A plotter takes an instruction off its buffer, then carries it out: a 2 m `PD` at 38 cm/s, or a
//! large `CI`, keeps the buffer from draining for seconds, with nothing wrong. The streamers
//! therefore never call a plotter stalled before the motion it has been given and not yet confirmed
//! is over. A timeline estimates that motion from the job's bytes with the profile's speeds
//! ([`Pace`]), erring long: every move starts and ends at rest, a `VS` slower than the profile counts
//! for the rest of the job, circles and arcs go chord by chord.

use crate::lang::hpgl::{Event, Interpreter};
use crate::profile::Profile;

/// The plotter's speeds, for the motion estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pace {
    /// One plotter unit, mm.
    pub unit_mm: f64,
    /// Pen-down speed, mm/s (a slower `VS` in the job counts instead).
    pub pen_down_mm_s: f64,
    /// Pen-up speed, mm/s.
    pub pen_up_mm_s: f64,
    /// Acceleration, mm/s².
    pub accel_mm_s2: f64,
    /// Time to lift or drop the pen, s.
    pub pen_lift_s: f64,
    /// Time to change pens, s.
    pub pen_change_s: f64,
}

impl Default for Pace {
    /// Slow on purpose (1 cm/s, the `VS1` of HP plotters, and 1 m/s²), so that a stream without the
    /// profile's speeds waits too long rather than too little.
    fn default() -> Self {
        Pace {
            unit_mm: 0.025,
            pen_down_mm_s: 10.0,
            pen_up_mm_s: 10.0,
            accel_mm_s2: 1000.0,
            pen_lift_s: 0.1,
            pen_change_s: 10.0,
        }
    }
}

impl Pace {
    /// The speeds of `profile`, limited by its slowest axis where it gives per-axis limits.
    pub fn of(profile: &Profile) -> Pace {
        let s = &profile.speed;
        let axis = s.axis_mm_s.map_or(f64::INFINITY, |[x, y]| x.min(y));
        let accel = s.axis_accel_mm_s2.map_or(s.accel_mm_s2, |[x, y]| x.min(y).min(s.accel_mm_s2));
        Pace {
            unit_mm: profile.unit_mm,
            pen_down_mm_s: s.pen_down_mm_s.min(axis),
            pen_up_mm_s: s.pen_up_mm_s.min(axis),
            accel_mm_s2: accel,
            pen_lift_s: s.pen_lift_s,
            pen_change_s: s.pen_change_s,
        }
    }

    /// Seconds for a move of `units` plotter units at top speed `v` mm/s, from rest to rest.
    fn move_s(&self, units: f64, v: f64) -> f64 {
        let d = units.abs() * self.unit_mm;
        if !d.is_finite() || d <= 0.0 {
            return 0.0;
        }
        let a = self.accel_mm_s2.max(1e-3);
        let v = v.max(1e-3);
        if d < v * v / a {
            2.0 * (d / a).sqrt()
        } else {
            d / v + v / a
        }
    }
}

/// The motion of a job by byte: moves (each ending at a byte of the job's stream) with their
/// estimated seconds.
#[derive(Clone, Debug, Default)]
pub(crate) struct Timeline {
    /// Byte index (in the concatenated units) at which each move is complete, increasing.
    ends: Vec<usize>,
    /// `cum[m]` = seconds of moves `0..m`.
    cum: Vec<f64>,
}

impl Timeline {
    /// The timeline of HP-GL `units` sent one after another.
    pub(crate) fn new(units: &[Vec<u8>], pace: &Pace) -> Timeline {
        let mut t = Tracker { pace: *pace, marks: Vec::new(), v_down: pace.pen_down_mm_s };
        let mut hp = Interpreter::new();
        let mut i = 0usize;
        for u in units {
            for &b in u {
                hp.feed(b, &mut |e| t.event(i, e));
                i += 1;
            }
        }
        hp.finish(&mut |e| t.event(i, e));
        let mut cum = Vec::with_capacity(t.marks.len() + 1);
        cum.push(0.0);
        let mut ends = Vec::with_capacity(t.marks.len());
        for (e, s) in t.marks {
            cum.push(cum[cum.len() - 1] + s);
            ends.push(e);
        }
        Timeline { ends, cum }
    }

    /// `(byte, seconds of motion complete by it)` for each move, the seconds scaled so that the
    /// whole job takes `total` (the shape of the time over the bytes, for
    /// [`crate::ops::eta::TimeLeft::motion_by_byte`]).
    pub(crate) fn by_byte(&self, total: f64) -> Vec<(usize, f64)> {
        let all = self.cum.last().copied().unwrap_or(0.0);
        let k = if all > 0.0 { total / all } else { 0.0 };
        self.ends.iter().zip(&self.cum[1..]).map(|(&e, &c)| (e, c * k)).collect()
    }

    /// Seconds of motion the plotter holds when it has taken `consumed` of the `sent` bytes off its
    /// buffer: the move it is carrying out (the last completed by a consumed byte) and every move
    /// completed by the bytes still in its buffer.
    pub(crate) fn held(&self, consumed: usize, sent: usize) -> f64 {
        let taken = self.ends.partition_point(|&e| e < consumed);
        let given = self.ends.partition_point(|&e| e < sent);
        let from = taken.saturating_sub(1);
        if given <= from {
            return 0.0;
        }
        self.cum[given] - self.cum[from]
    }
}

/// Times the pen moves the HP-GL interpreter reports.
struct Tracker {
    pace: Pace,
    /// (byte at which a move is complete, its seconds).
    marks: Vec<(usize, f64)>,
    /// The pen-down speed, lowered by a slower `VS`.
    v_down: f64,
}

impl Tracker {
    fn mark(&mut self, at: usize, secs: f64) {
        if !(secs.is_finite() && secs > 0.0) {
            return;
        }
        match self.marks.last_mut() {
            Some(last) if last.0 == at => last.1 += secs,
            _ => self.marks.push((at, secs)),
        }
    }

    fn event(&mut self, at: usize, e: Event<'_>) {
        let p = self.pace;
        match e {
            Event::Move { from, to, down } => {
                let v = if down { self.v_down } else { p.pen_up_mm_s };
                self.mark(at, p.move_s(from.distance(to), v));
            }
            Event::PenState(_) => self.mark(at, p.pen_lift_s),
            Event::SelectPen(_) => self.mark(at, p.pen_change_s),
            Event::Velocity(v) => self.v_down = self.v_down.min(v * 10.0),
            Event::Fill(o, q) => {
                // Strokes 0.3 mm apart, each from rest.
                let (w, h) = ((q.x - o.x).abs(), (q.y - o.y).abs());
                let lines = (h * p.unit_mm / 0.3).ceil().min(1e7);
                self.mark(at, lines * (p.move_s(w, self.v_down) + p.move_s(0.3 / p.unit_mm, self.v_down)));
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pace() -> Pace {
        // 40 units/mm, 100 mm/s, instant acceleration and pen lifts.
        Pace {
            unit_mm: 0.025,
            pen_down_mm_s: 100.0,
            pen_up_mm_s: 200.0,
            accel_mm_s2: 1e9,
            pen_lift_s: 0.0,
            pen_change_s: 0.0,
        }
    }

    fn units(s: &str) -> Vec<Vec<u8>> {
        crate::device::split_instructions(s.as_bytes(), 512)
    }

    #[test]
    fn a_long_stroke_is_its_length_over_the_speed() {
        // 8000 units = 200 mm at 100 mm/s: 2 s; the pen-up moves 0 s and 100 units (2.5 mm) at
        // 200 mm/s.
        let u = units("IN;SP1;PU0,0;PD8000,0;PU8100,0;");
        let t = Timeline::new(&u, &pace());
        let total: usize = u.iter().map(Vec::len).sum();
        assert!((t.held(0, total) - 2.0125).abs() < 1e-6, "{}", t.held(0, total));
        // Once the stroke is taken (its `;` consumed) it is still held: the plotter carries it out.
        let end = "IN;SP1;PU0,0;PD8000,0;".len();
        assert!((t.held(end, total) - 2.0125).abs() < 1e-6);
        // Once what follows is taken too, only that (2.5 mm at 200 mm/s) is left.
        assert!((t.held(total, total) - 0.0125).abs() < 1e-6, "{}", t.held(total, total));
        // Nothing sent, nothing held.
        assert_eq!(t.held(0, 0), 0.0);
    }

    #[test]
    fn relative_moves_slower_velocity_circles_and_pe() {
        // VS5 = 50 mm/s: 4000 units (100 mm) relative take 2 s.
        let t = Timeline::new(&units("IN;VS5;PU0,0;PR;PD2000,0,2000,0;"), &pace());
        assert_eq!(t.ends.len(), 2);
        assert!((t.held(0, 1000) - 2.0).abs() < 1e-3, "{}", t.held(0, 1000));
        // CI of 1000 units (25 mm): out and back with the pen up (2 × 0.125 s), around in 72
        // chords of 5°, a little under 2π·25 mm at 100 mm/s ≈ 1.571 s.
        let c = Timeline::new(&units("CI1000;"), &pace()).held(0, 1000);
        assert!((1.80..1.83).contains(&c), "{c}");
        // PE: an absolute pen-up move, then 8000 units down (relative).
        let mut pe = b"PE<=".to_vec();
        for v in [0i64, 0, 8000, 0] {
            crate::output::pe::encode_number(v, crate::output::PeBase::B64, &mut pe);
        }
        pe.push(b';');
        let t = Timeline::new(&[b"IN;".to_vec(), pe], &pace());
        assert!((t.held(0, 1000) - 2.0).abs() < 1e-3, "{}", t.held(0, 1000));
    }
}
