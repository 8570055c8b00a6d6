//! Grbl's motion planner on the host. See the [module documentation](super).

use crate::geom::Point;
use crate::lang::gcode::{Event, Interpreter, LineKind};
use crate::profile::{GcodeDialect, Profile};

/// Blocks Grbl 1.1 plans ahead on an ATmega328p (its 16-block ring buffer holds 15).
pub const GRBL_LOOKAHEAD: usize = 15;

/// The limits a machine moves within.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Top speed of each axis, mm/s (Grbl `$110`, `$111`).
    pub max_rate_mm_s: [f64; 2],
    /// Acceleration of each axis, mm/s² (Grbl `$120`, `$121`).
    pub accel_mm_s2: [f64; 2],
    /// Junction deviation, mm (Grbl `$11`): how far the path may stray from a corner at the speed
    /// the corner is taken. 0 stops at every corner.
    pub junction_deviation_mm: f64,
    /// Blocks planned ahead (the firmware's buffer); `None` plans the whole program at once.
    pub lookahead: Option<usize>,
}

impl Limits {
    /// The limits of `profile`: its per-axis limits where it gives them (else its pen-up speed and
    /// acceleration on both axes), its junction deviation (else 0), Grbl's look-ahead.
    pub fn of(profile: &Profile) -> Limits {
        let s = &profile.speed;
        Limits {
            max_rate_mm_s: s.axis_mm_s.unwrap_or([s.pen_up_mm_s; 2]),
            accel_mm_s2: s.axis_accel_mm_s2.unwrap_or([s.accel_mm_s2; 2]),
            junction_deviation_mm: s.junction_deviation_mm.unwrap_or(0.0),
            lookahead: Some(GRBL_LOOKAHEAD),
        }
    }

    /// `value` per axis limited along the unit vector `u`: the largest path value at which no axis
    /// exceeds its own (Grbl's `limit_value_by_axis_maximum`).
    fn along(value: [f64; 2], u: Point) -> f64 {
        let mut v = f64::INFINITY;
        for (limit, c) in value.iter().zip([u.x, u.y]) {
            if c != 0.0 {
                v = v.min((limit / c).abs());
            }
        }
        v
    }
}

/// A planned line of motion (squared speeds, mm²/s²).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Block {
    pub(crate) length: f64,
    pub(crate) accel: f64,
    pub(crate) nominal_sqr: f64,
    pub(crate) max_entry_sqr: f64,
    pub(crate) entry_sqr: f64,
}

/// The squared speed a machine may keep through the junction from direction `prev` into `u` (unit
/// vectors) by Grbl's junction-deviation rule: `a·δ·sin(θ/2)/(1 − sin(θ/2))`, θ the angle between
/// the reversed incoming and the outgoing direction, `a` the acceleration `accel_along` allows
/// along the change of direction; a reversal stops, straight on is unlimited.
pub(crate) fn junction_sqr(prev: Point, u: Point, accel_along: impl Fn(Point) -> f64, deviation: f64) -> f64 {
    let cos_theta = -prev.dot(u);
    if cos_theta > 0.999_999 {
        0.0 // a reversal: stop
    } else if cos_theta < -0.999_999 {
        f64::INFINITY // straight on
    } else {
        let ju = u - prev;
        let sin_half = (0.5 * (1.0 - cos_theta)).sqrt();
        accel_along(ju / ju.length()) * deviation * sin_half / (1.0 - sin_half)
    }
}

/// Plans motion as Grbl does and adds up its time. See the [module documentation](super).
///
/// ```
/// use penplot::geom::Point;
/// use penplot::motion::{Limits, Planner};
/// let limits = Limits {
///     max_rate_mm_s: [100.0, 100.0],
///     accel_mm_s2: [1000.0, 1000.0],
///     junction_deviation_mm: 0.01,
///     lookahead: None,
/// };
/// // 100 mm at 50 mm/s from rest to rest: 0.05 s up to speed over 1.25 mm, the same down, and
/// // 97.5 mm at speed.
/// let mut p = Planner::new(limits);
/// p.line(Point::new(100.0, 0.0), 50.0);
/// assert!((p.finish() - (0.1 + 97.5 / 50.0)).abs() < 1e-9);
/// // Two halves in a straight line take the same time: the junction is taken at full speed.
/// let mut p = Planner::new(limits);
/// p.line(Point::new(50.0, 0.0), 50.0);
/// p.line(Point::new(100.0, 0.0), 50.0);
/// assert!((p.finish() - (0.1 + 97.5 / 50.0)).abs() < 1e-9);
/// ```
#[derive(Clone, Debug)]
pub struct Planner {
    limits: Limits,
    pos: Point,
    /// The blocks since the last stop, and the unit vector and nominal speed of the last.
    run: Vec<Block>,
    last: Option<(Point, f64)>,
    seconds: f64,
}

impl Planner {
    /// A machine at rest at the origin.
    pub fn new(limits: Limits) -> Planner {
        Planner { limits, pos: Point::ZERO, run: Vec::new(), last: None, seconds: 0.0 }
    }

    /// Seconds planned so far (the blocks since the last stop not yet counted).
    pub fn seconds(&self) -> f64 {
        self.seconds
    }

    /// Puts the machine at `p` without motion (`G92`, or a plan that starts elsewhere).
    pub fn place(&mut self, p: Point) {
        self.stop();
        self.pos = p;
    }

    /// A straight move to `to` at `speed` mm/s (limited by the axes; `f64::INFINITY` for a rapid).
    pub fn line(&mut self, to: Point, speed: f64) {
        let d = to - self.pos;
        let length = d.length();
        self.pos = to;
        // Grbl plans no block for a move of no steps.
        if length.is_nan() || length <= 1e-9 {
            return;
        }
        let u = d / length;
        let l = &self.limits;
        // An infinite speed (a rapid) is the axes' top speed.
        let nominal = speed.min(Limits::along(l.max_rate_mm_s, u));
        if !nominal.is_finite() || nominal <= 0.0 {
            return;
        }
        let accel = Limits::along(l.accel_mm_s2, u);
        let max_entry_sqr = match self.last {
            None => 0.0,
            Some((prev_u, prev_nominal)) => {
                let j = junction_sqr(prev_u, u, |v| Limits::along(l.accel_mm_s2, v), l.junction_deviation_mm);
                j.min(nominal * nominal).min(prev_nominal * prev_nominal)
            }
        };
        self.run.push(Block { length, accel, nominal_sqr: nominal * nominal, max_entry_sqr, entry_sqr: 0.0 });
        self.last = Some((u, nominal));
    }

    /// The machine comes to rest (the buffer empties): the blocks since the last stop are planned
    /// and timed.
    pub fn stop(&mut self) {
        let run = std::mem::take(&mut self.run);
        self.seconds += plan(run, self.limits.lookahead);
        self.last = None;
    }

    /// A stop, then `seconds` of waiting.
    pub fn dwell(&mut self, seconds: f64) {
        self.stop();
        if seconds.is_finite() && seconds > 0.0 {
            self.seconds += seconds;
        }
    }

    /// Stops and returns the total seconds.
    pub fn finish(mut self) -> f64 {
        self.stop();
        self.seconds
    }
}

/// The first move of a firmware's queue as the firmware carries it out: the queue `moves` (each a
/// target and a speed, as [`Planner::line`] takes them) from `from`, entered at `entry` mm/s coming
/// from the direction and nominal speed `prev` (`None`: from rest), planned to end at rest after
/// the last (as a firmware plans its buffer). Returns the first move's seconds, the speed it is left
/// at, and its direction and nominal speed (the `prev` of the next call); `None` when the first
/// move has no length (it takes no time and changes nothing).
///
/// Re-planned before each move starts, with the moves since buffered, this is the look-ahead a
/// firmware does; a simulator that calls it for every move it starts takes, with a full queue, the
/// time [`gcode_time`] predicts.
pub fn front_of_queue(
    limits: &Limits,
    from: Point,
    entry: f64,
    prev: Option<(Point, f64)>,
    moves: &[(Point, f64)],
) -> Option<(f64, f64, (Point, f64))> {
    let first = moves.first()?;
    if (first.0 - from).length().is_nan() || (first.0 - from).length() <= 1e-9 {
        return None;
    }
    let mut p = Planner {
        limits: Limits { lookahead: None, ..*limits },
        pos: from,
        run: Vec::new(),
        last: prev,
        seconds: 0.0,
    };
    for &(to, speed) in moves {
        p.line(to, speed);
    }
    let dir = p.run.first().map(|_| {
        let d = first.0 - from;
        d / d.length()
    })?;
    let nominal = p.run[0].nominal_sqr.sqrt();
    // The first block is entered at the speed the move before it was left at.
    p.run[0].max_entry_sqr = p.run[0].max_entry_sqr.min(entry * entry);
    let timed = plan_blocks(&mut p.run, None);
    let (secs, exit_sqr) = timed.first().copied()?;
    Some((secs, exit_sqr.max(0.0).sqrt(), (dir, nominal)))
}

/// Entry speeds by the backward and forward passes, every run ending at rest; with a look-ahead of
/// `h` blocks, no block is left faster than the machine could stop within the `h − 1` blocks after
/// it. Returns the run's seconds.
fn plan(mut run: Vec<Block>, lookahead: Option<usize>) -> f64 {
    plan_blocks(&mut run, lookahead).iter().map(|b| b.0).sum()
}

/// [`plan`], block by block: each block's seconds and the squared speed it is left at.
pub(crate) fn plan_blocks(run: &mut [Block], lookahead: Option<usize>) -> Vec<(f64, f64)> {
    let n = run.len();
    if n == 0 {
        return Vec::new();
    }
    // Backward pass: a block is entered no faster than it can be left at the next one's entry
    // speed (or at rest after the last).
    let mut next_entry = 0.0;
    for b in run.iter_mut().rev() {
        b.entry_sqr = b.max_entry_sqr.min(next_entry + 2.0 * b.accel * b.length);
        next_entry = b.entry_sqr;
    }
    // The look-ahead: entering block i, the buffer holds i..i+h; the machine must be able to stop
    // by its end.
    if let Some(h) = lookahead.filter(|&h| h > 0 && h < n) {
        for i in 0..n {
            let end = (i + h).min(n);
            let mut v = 0.0;
            for b in run[i..end].iter().rev() {
                v = b.max_entry_sqr.min(v + 2.0 * b.accel * b.length);
            }
            run[i].entry_sqr = run[i].entry_sqr.min(v);
        }
    }
    // Forward pass: a block's exit (the next one's entry) is reachable from its entry.
    for i in 0..n.saturating_sub(1) {
        let reach = run[i].entry_sqr + 2.0 * run[i].accel * run[i].length;
        if run[i + 1].entry_sqr > reach {
            run[i + 1].entry_sqr = reach;
        }
    }
    (0..n)
        .map(|i| {
            let exit_sqr = if i + 1 < n { run[i + 1].entry_sqr } else { 0.0 };
            (trapezoid(&run[i], exit_sqr), exit_sqr)
        })
        .collect()
}

/// Seconds of one block entered at `b.entry_sqr`, left at `exit_sqr`: accelerate to the nominal
/// speed (or as far as the length allows), cruise, decelerate.
fn trapezoid(b: &Block, exit_sqr: f64) -> f64 {
    let (a, d) = (b.accel, b.length);
    let (v0, v1) = (b.entry_sqr.max(0.0).sqrt(), exit_sqr.max(0.0).sqrt());
    let vn = b.nominal_sqr.sqrt();
    let up = (b.nominal_sqr - b.entry_sqr).max(0.0) / (2.0 * a);
    let down = (b.nominal_sqr - exit_sqr).max(0.0) / (2.0 * a);
    if up + down <= d {
        (vn - v0) / a + (vn - v1) / a + (d - up - down) / vn
    } else {
        // Never at the nominal speed: up to the peak where the two ramps meet.
        let peak = ((2.0 * a * d + b.entry_sqr + exit_sqr) / 2.0).sqrt();
        ((peak - v0) + (peak - v1)).max(0.0) / a
    }
}

/// The seconds a G-code program takes on a machine with `limits`, read by the G-code interpreter
/// with `dialect`'s pen commands: `G0` at the axes' top speed, `G1`–`G3` at the program's feed (arcs
/// as the interpreter's chords), a stop at every pen command (Grbl synchronises before `M3`/`M5`)
/// and at every dwell, plus the dwell.
///
/// ```
/// use penplot::motion::{gcode_time, Limits};
/// let limits = Limits { max_rate_mm_s: [100.0; 2], accel_mm_s2: [1000.0; 2], junction_deviation_mm: 0.01, lookahead: None };
/// let t = gcode_time("G21\nG90\nG1 X100 F3000\nG4 P0.5\n", None, &limits);
/// assert!((t - (0.1 + 97.5 / 50.0 + 0.5)).abs() < 1e-9);
/// ```
pub fn gcode_time(text: &str, dialect: Option<&GcodeDialect>, limits: &Limits) -> f64 {
    let mut g = Interpreter::new(dialect);
    let mut p = Planner::new(*limits);
    for line in text.lines() {
        let feed = g.state().feed;
        let mut steps: Vec<Event> = Vec::new();
        let kind = g.line(line, &mut |e| steps.push(e));
        let feed = g.state().feed.or(feed).map(|f| f * g.state().mm_per_unit / 60.0);
        for e in steps {
            match e {
                Event::Move { to, rapid, .. } => {
                    let v = if rapid { f64::INFINITY } else { feed.unwrap_or(0.0) };
                    p.line(to, v);
                }
                Event::PenState(_) => p.stop(),
                Event::Dwell(s) => p.dwell(s),
                Event::Z { .. } => {}
            }
        }
        if let LineKind::Pen(_) = kind {
            p.stop();
        }
    }
    p.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: Limits = Limits {
        max_rate_mm_s: [100.0; 2],
        accel_mm_s2: [1000.0; 2],
        junction_deviation_mm: 0.01,
        lookahead: None,
    };

    #[test]
    fn a_right_angle_is_taken_at_the_junction_deviation_speed() {
        // Two 100 mm moves at 50 mm/s with a right angle between them. The junction: θ = 90°,
        // sin(θ/2) = 0.70711; the junction's direction (−1, 1)/√2 lets each axis give 1000, so
        // 1414.2 mm/s² along it; v² = 1414.2 × 0.01 × 0.70711 / 0.29289 = 34.142, v = 5.843 mm/s.
        let v = 5.8432_f64;
        let up = 0.05 + (50.0 - v) / 1000.0; // 0 → 50 and 50 → v, s
        let ramps_mm = 1.25 + (2500.0 - v * v) / 2000.0;
        let one = up + (100.0 - ramps_mm) / 50.0;
        let mut p = Planner::new(LIMITS);
        p.line(Point::new(100.0, 0.0), 50.0);
        p.line(Point::new(100.0, 100.0), 50.0);
        let t = p.finish();
        assert!((t - 2.0 * one).abs() < 1e-4, "{t} vs {}", 2.0 * one);
        // A reversal stops; a pen command stops: both are two rest-to-rest moves.
        let rest = 0.1 + 97.5 / 50.0;
        let mut p = Planner::new(LIMITS);
        p.line(Point::new(100.0, 0.0), 50.0);
        p.line(Point::ZERO, 50.0);
        assert!((p.finish() - 2.0 * rest).abs() < 1e-9);
        let mut p = Planner::new(LIMITS);
        p.line(Point::new(100.0, 0.0), 50.0);
        p.stop();
        p.line(Point::new(200.0, 0.0), 50.0);
        assert!((p.finish() - 2.0 * rest).abs() < 1e-9);
    }

    #[test]
    fn the_look_ahead_limits_speed_to_what_can_stop_in_the_buffer() {
        // 100 collinear 0.1 mm blocks at 100 mm/s: with the whole plan known the machine reaches
        // √(1000 × 10) = 100 mm/s at the middle; with 2 blocks of look-ahead it must be able to stop
        // within 0.2 mm: v ≤ √(2 × 1000 × 0.2) = 20 mm/s, so it takes much longer.
        let run = |lookahead| {
            let mut p = Planner::new(Limits { lookahead, ..LIMITS });
            for i in 1..=100 {
                p.line(Point::new(0.1 * i as f64, 0.0), 100.0);
            }
            p.finish()
        };
        let free = run(None);
        assert!((free - 0.2).abs() < 1e-6, "{free}"); // a triangle: 2 × √(5 / 1000)
        let held = run(Some(2));
        assert!(held > 10.0 / 20.0 * 0.9, "{held}");
    }
}
