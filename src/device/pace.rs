//! How long the HP-GL a plotter holds can keep it from taking more data.
//!
//! A plotter takes an instruction off its buffer, then carries it out: a 2 m `PD` at 38 cm/s, or a
//! large `CI`, keeps the buffer from draining for seconds, with nothing wrong. The streamers
//! therefore never call a plotter stalled before the motion it has been given and not yet confirmed
//! is over. A timeline estimates that motion from the job's bytes with the profile's speeds
//! ([`Pace`]), erring long: every move starts and ends at rest, a `VS` slower than the profile counts
//! for the rest of the job, circles and arcs go chord by chord.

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
        let mut t = Tracker::new(*pace);
        let mut i = 0usize;
        for u in units {
            for &b in u {
                t.feed(i, b);
                i += 1;
            }
        }
        t.finish(i);
        let mut cum = Vec::with_capacity(t.marks.len() + 1);
        cum.push(0.0);
        let mut ends = Vec::with_capacity(t.marks.len());
        for (e, s) in t.marks {
            cum.push(cum[cum.len() - 1] + s);
            ends.push(e);
        }
        Timeline { ends, cum }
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

#[derive(Clone, Copy, Debug, PartialEq)]
enum State {
    Idle,
    /// The first letter of a mnemonic.
    Letter(u8),
    Params,
    /// Polyline Encoded data, to its `;`.
    Pe,
    /// Label text, to ETX.
    Label,
    /// A device-control instruction: bytes seen after ESC, and whether it runs to `:`.
    Esc(usize, bool),
}

/// A small HP-GL interpreter that only keeps what moves the pen.
struct Tracker {
    pace: Pace,
    marks: Vec<(usize, f64)>,
    state: State,
    mn: [u8; 2],
    num: String,
    nums: Vec<f64>,
    pos: (f64, f64),
    relative: bool,
    down: bool,
    v_down: f64,
    // Polyline Encoded state.
    pe_digits: Vec<u8>,
    pe_base32: bool,
    pe_up: bool,
    pe_abs: bool,
    pe_next_pen: bool,
    pe_next_frac: bool,
    pe_frac: u32,
    pe_pair: Vec<f64>,
}

impl Tracker {
    fn new(pace: Pace) -> Tracker {
        Tracker {
            pace,
            marks: Vec::new(),
            state: State::Idle,
            mn: [0, 0],
            num: String::new(),
            nums: Vec::new(),
            pos: (0.0, 0.0),
            relative: false,
            down: false,
            v_down: pace.pen_down_mm_s,
            pe_digits: Vec::new(),
            pe_base32: false,
            pe_up: false,
            pe_abs: false,
            pe_next_pen: false,
            pe_next_frac: false,
            pe_frac: 0,
            pe_pair: Vec::new(),
        }
    }

    fn mark(&mut self, at: usize, secs: f64) {
        if !(secs.is_finite() && secs > 0.0) {
            return;
        }
        match self.marks.last_mut() {
            Some(last) if last.0 == at => last.1 += secs,
            _ => self.marks.push((at, secs)),
        }
    }

    fn speed(&self, down: bool) -> f64 {
        if down {
            self.v_down
        } else {
            self.pace.pen_up_mm_s
        }
    }

    fn feed(&mut self, i: usize, b: u8) {
        match self.state {
            State::Esc(n, params) => {
                self.state = match (n, params) {
                    (0, _) => State::Esc(1, false),
                    // The instructions with parameters run to `:`; the rest are two bytes.
                    (1, _) if b"@HIMNST".contains(&b.to_ascii_uppercase()) => State::Esc(2, true),
                    (1, _) => State::Idle,
                    (_, true) if b == b':' || n > 40 => State::Idle,
                    (_, p) => State::Esc(n + 1, p),
                };
            }
            _ if b == 0x1b => {
                self.end_instruction(i);
                self.state = State::Esc(0, false);
            }
            State::Idle => {
                if b.is_ascii_alphabetic() {
                    self.state = State::Letter(b.to_ascii_uppercase());
                }
            }
            State::Letter(a) => {
                if b.is_ascii_alphabetic() {
                    self.begin([a, b.to_ascii_uppercase()], i);
                } else if b != b' ' && b != b'\n' && b != b'\r' {
                    self.state = State::Idle;
                }
            }
            State::Params => {
                if b.is_ascii_digit() || b == b'.' || b == b'-' || b == b'+' {
                    self.num.push(b as char);
                } else if b == b';' {
                    self.end_number(i);
                    self.end_instruction(i);
                    self.state = State::Idle;
                } else if b.is_ascii_alphabetic() {
                    self.end_number(i);
                    self.end_instruction(i);
                    self.state = State::Letter(b.to_ascii_uppercase());
                } else {
                    self.end_number(i);
                }
            }
            State::Label => {
                if b == 0x03 {
                    self.state = State::Idle;
                } else {
                    // A character: a few strokes of a couple of millimetres, with pen lifts.
                    let stroke = 2.0 / self.pace.unit_mm;
                    let t = 4.0 * self.pace.move_s(stroke, self.v_down) + 2.0 * self.pace.pen_lift_s;
                    self.mark(i, t);
                }
            }
            State::Pe => self.pe_byte(i, b),
        }
    }

    fn finish(&mut self, end: usize) {
        if self.state == State::Params {
            self.end_number(end);
            self.end_instruction(end);
        }
        self.state = State::Idle;
    }

    fn begin(&mut self, mn: [u8; 2], i: usize) {
        self.mn = mn;
        self.num.clear();
        self.nums.clear();
        self.state = State::Params;
        match &mn {
            b"PA" => self.relative = false,
            b"PR" => self.relative = true,
            b"PU" | b"PD" => {
                let down = mn[1] == b'D';
                if down != self.down {
                    self.mark(i, self.pace.pen_lift_s);
                }
                self.down = down;
            }
            b"PE" => {
                self.state = State::Pe;
                self.pe_digits.clear();
                self.pe_pair.clear();
                (self.pe_base32, self.pe_up, self.pe_abs) = (false, false, false);
                (self.pe_next_pen, self.pe_next_frac, self.pe_frac) = (false, false, 0);
            }
            b"LB" => self.state = State::Label,
            _ => {}
        }
    }

    fn end_number(&mut self, i: usize) {
        if self.num.is_empty() {
            return;
        }
        let v = self.num.parse::<f64>().unwrap_or(0.0);
        self.num.clear();
        self.nums.push(v);
        if matches!(&self.mn, b"PA" | b"PR" | b"PU" | b"PD") && self.nums.len() % 2 == 0 {
            let n = self.nums.len();
            let (x, y) = (self.nums[n - 2], self.nums[n - 1]);
            let to = if self.relative { (self.pos.0 + x, self.pos.1 + y) } else { (x, y) };
            let t = self.pace.move_s((to.0 - self.pos.0).hypot(to.1 - self.pos.1), self.speed(self.down));
            self.pos = to;
            self.mark(i, t);
        }
    }

    /// Seconds to draw an arc of `radius` units over `sweep_deg` degrees in chords of `chord_deg`.
    fn arc_s(&self, radius: f64, sweep_deg: f64, chord_deg: f64) -> f64 {
        let chord_deg = if chord_deg.is_finite() { chord_deg.abs().clamp(0.5, 180.0) } else { 5.0 };
        let sweep = if sweep_deg.is_finite() { sweep_deg.abs().min(360.0) } else { 360.0 };
        let n = (sweep / chord_deg).ceil().max(1.0);
        let chord = 2.0 * radius.abs() * (sweep.to_radians() / n / 2.0).sin();
        n * self.pace.move_s(chord, self.v_down)
    }

    fn end_instruction(&mut self, i: usize) {
        let nums = std::mem::take(&mut self.nums);
        let at = |k: usize| nums.get(k).copied();
        match &self.mn {
            b"IN" | b"DF" => {
                self.relative = false;
                self.down = false;
                self.v_down = self.v_down.min(self.pace.pen_down_mm_s);
            }
            b"VS" => {
                if let Some(v) = at(0).filter(|v| *v > 0.0) {
                    self.v_down = self.v_down.min(v * 10.0);
                }
            }
            b"SP" => self.mark(i, self.pace.pen_change_s),
            b"CI" => {
                if let Some(r) = at(0) {
                    // Out to the circle and back with the pen up, around it with the pen down.
                    let t = 2.0 * self.pace.move_s(r, self.pace.pen_up_mm_s)
                        + 2.0 * self.pace.pen_lift_s
                        + self.arc_s(r, 360.0, at(1).unwrap_or(5.0));
                    self.mark(i, t);
                }
            }
            b"AA" | b"AR" => {
                if let (Some(x), Some(y), Some(sweep)) = (at(0), at(1), at(2)) {
                    let c = if &self.mn == b"AR" { (self.pos.0 + x, self.pos.1 + y) } else { (x, y) };
                    let (dx, dy) = (self.pos.0 - c.0, self.pos.1 - c.1);
                    let r = dx.hypot(dy);
                    let t = self.arc_s(r, sweep, at(3).unwrap_or(5.0));
                    let (s, co) = sweep.to_radians().sin_cos();
                    if s.is_finite() && co.is_finite() {
                        self.pos = (c.0 + dx * co - dy * s, c.1 + dx * s + dy * co);
                    }
                    self.mark(i, t);
                }
            }
            b"EA" | b"ER" | b"RA" | b"RR" => {
                if let (Some(x), Some(y)) = (at(0), at(1)) {
                    let (w, h) = if self.mn[1] == b'A' { (x - self.pos.0, y - self.pos.1) } else { (x, y) };
                    let mut t = 2.0 * (self.pace.move_s(w, self.v_down) + self.pace.move_s(h, self.v_down));
                    if self.mn[0] == b'R' {
                        // Filled: strokes 0.3 mm apart, each from rest.
                        let lines = (h.abs() * self.pace.unit_mm / 0.3).ceil().min(1e7);
                        t += lines
                            * (self.pace.move_s(w, self.v_down)
                                + self.pace.move_s(0.3 / self.pace.unit_mm, self.v_down));
                    }
                    self.mark(i, t);
                }
            }
            _ => {}
        }
    }

    fn pe_byte(&mut self, i: usize, b: u8) {
        match b {
            b';' => {
                self.state = State::Idle;
                self.down = false;
                return;
            }
            b'7' if self.pe_digits.is_empty() => {
                self.pe_base32 = true;
                return;
            }
            b'<' => {
                self.pe_up = true;
                return;
            }
            b'=' => {
                self.pe_abs = true;
                return;
            }
            b':' => {
                self.pe_next_pen = true;
                return;
            }
            b'>' => {
                self.pe_next_frac = true;
                return;
            }
            _ => {}
        }
        let (final_lo, final_hi, bits) = if self.pe_base32 { (95u8, 126u8, 5) } else { (191u8, 254u8, 6) };
        if (63..final_lo).contains(&b) {
            self.pe_digits.push(b - 63);
            return;
        }
        if !(final_lo..=final_hi).contains(&b) {
            return;
        }
        self.pe_digits.push(b - final_lo);
        let mut n: u64 = 0;
        for (k, &d) in self.pe_digits.iter().enumerate() {
            n |= (d as u64).checked_shl(bits * k as u32).unwrap_or(0);
        }
        self.pe_digits.clear();
        let v = if n & 1 == 1 { -((n >> 1) as f64) } else { (n >> 1) as f64 };
        if self.pe_next_pen {
            self.pe_next_pen = false;
            self.mark(i, self.pace.pen_change_s);
            return;
        }
        if self.pe_next_frac {
            self.pe_next_frac = false;
            self.pe_frac = v.clamp(0.0, 26.0) as u32;
            return;
        }
        self.pe_pair.push(v / f64::from(1u32 << self.pe_frac));
        if self.pe_pair.len() == 2 {
            let (x, y) = (self.pe_pair[0], self.pe_pair[1]);
            self.pe_pair.clear();
            let to = if self.pe_abs { (x, y) } else { (self.pos.0 + x, self.pos.1 + y) };
            let down = !self.pe_up;
            let mut t = self.pace.move_s((to.0 - self.pos.0).hypot(to.1 - self.pos.1), self.speed(down));
            if down != self.down {
                t += self.pace.pen_lift_s;
            }
            (self.pos, self.down, self.pe_up, self.pe_abs) = (to, down, false, false);
            self.mark(i, t);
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
        super::super::split_instructions(s.as_bytes(), 512)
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
