//! Steps of a straight move, and when each is taken: what a stepper-motor machine executes.
//!
//! [`Dda`] distributes a move of `(dx, dy)` whole steps over its major axis by the digital
//! differential analyser of Bresenham's line algorithm (J. E. Bresenham, "Algorithm for computer
//! control of a digital plotter", IBM Systems Journal 4(1), 1965 — written for a plotter's two
//! stepper motors): the axis with more steps steps every tick, the other accumulates its count
//! and steps whenever the accumulated error passes half a tick. Integer arithmetic only, so the
//! move ends *exactly* `(dx, dy)` steps away and no step is ever taken off the line by more than
//! half a step on the minor axis; a chain of moves therefore never drifts.
//!
//! [`Trapezoid`] is the velocity profile of a move from rest to rest (accelerate at `a`, cruise at
//! `v`, decelerate; a triangle where the move is too short to reach `v`), and gives the time at
//! which the carriage has travelled any distance along it, so each step can be given its moment.

/// The steps of a straight move of `(dx, dy)` steps, one item per tick of the major axis: the
/// step (−1, 0 or +1) each axis takes at that tick.
///
/// ```
/// use penplot::motion::Dda;
/// let steps: Vec<[i8; 2]> = Dda::new(5, -2).collect();
/// assert_eq!(steps.len(), 5);
/// let end = steps.iter().fold([0i64, 0], |p, s| [p[0] + s[0] as i64, p[1] + s[1] as i64]);
/// assert_eq!(end, [5, -2]);
/// ```
#[derive(Clone, Debug)]
pub struct Dda {
    /// Steps to take on each axis, as magnitudes, and their directions.
    count: [u64; 2],
    dir: [i8; 2],
    /// The major axis (0 or 1) and its step count.
    major: usize,
    ticks: u64,
    /// Ticks taken, and the minor axis's accumulated error (in units of half a tick).
    done: u64,
    error: i128,
}

impl Dda {
    /// The steps of a move of `dx`, `dy` steps.
    pub fn new(dx: i64, dy: i64) -> Dda {
        let count = [dx.unsigned_abs(), dy.unsigned_abs()];
        let dir = [dx.signum() as i8, dy.signum() as i8];
        let major = usize::from(count[1] > count[0]);
        let ticks = count[major];
        // Starting the error at −ticks (half a tick, doubled) centres the minor steps on the line.
        Dda { count, dir, major, ticks, done: 0, error: -(ticks as i128) }
    }

    /// Ticks of the major axis: the number of items.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }
}

impl Iterator for Dda {
    type Item = [i8; 2];

    fn next(&mut self) -> Option<[i8; 2]> {
        if self.done >= self.ticks {
            return None;
        }
        self.done += 1;
        let minor = 1 - self.major;
        let mut step = [0i8; 2];
        step[self.major] = self.dir[self.major];
        self.error += 2 * self.count[minor] as i128;
        if self.error >= 0 {
            self.error -= 2 * self.ticks as i128;
            step[minor] = self.dir[minor];
        }
        Some(step)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = usize::try_from(self.ticks - self.done).unwrap_or(usize::MAX);
        (left, Some(left))
    }
}

impl ExactSizeIterator for Dda {}

/// A rest-to-rest velocity profile: a move of `length` at top speed `v` with acceleration `a`
/// (trapezoidal, or triangular where `length < v²/a`).
///
/// ```
/// use penplot::motion::Trapezoid;
/// // 100 mm at 50 mm/s with 500 mm/s²: 0.1 s up, 1.9 s cruising (95 mm), 0.1 s down.
/// let t = Trapezoid::new(100.0, 50.0, 500.0);
/// assert!((t.seconds() - 2.1).abs() < 1e-12);
/// assert!((t.time_at(2.5) - 0.1).abs() < 1e-12); // the end of the ramp: a·t²/2 = 2.5 mm
/// assert!((t.time_at(50.0) - 1.05).abs() < 1e-12); // half way, half the time
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trapezoid {
    length: f64,
    /// The top speed reached (`v`, or less in a triangle) and the acceleration.
    peak: f64,
    accel: f64,
}

impl Trapezoid {
    /// The profile of a move of `length` (≥ 0) at top speed `v` (> 0) with acceleration `a` (> 0);
    /// non-finite or non-positive limits are taken as instant (an infinite acceleration) or as a
    /// move that takes no time.
    pub fn new(length: f64, v: f64, a: f64) -> Trapezoid {
        let length = if length.is_finite() { length.max(0.0) } else { 0.0 };
        let v = if v.is_finite() && v > 0.0 { v } else { f64::INFINITY };
        let accel = if a.is_finite() && a > 0.0 { a } else { f64::INFINITY };
        // The peak: v, or where the ramps meet (a·d = v_peak² for two ramps over `length`).
        let peak = v.min((accel * length).sqrt());
        Trapezoid { length, peak, accel }
    }

    /// The move's duration.
    pub fn seconds(&self) -> f64 {
        self.time_at(self.length)
    }

    /// Seconds from the start until the carriage has travelled `s` (clamped to the move).
    pub fn time_at(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, self.length);
        if self.length <= 0.0 || !self.peak.is_finite() && !self.accel.is_finite() {
            return 0.0;
        }
        let (v, a) = (self.peak, self.accel);
        if v <= 0.0 {
            return 0.0;
        }
        // Ramp length v²/(2a) at each end (zero for an instant acceleration).
        let ramp = if a.is_finite() { v * v / (2.0 * a) } else { 0.0 };
        let ramp_t = if a.is_finite() { v / a } else { 0.0 };
        if s <= ramp {
            (2.0 * s / a).sqrt()
        } else if s <= self.length - ramp {
            ramp_t + (s - ramp) / v
        } else {
            // Decelerating: the time to the end less the time the rest of the way takes.
            let total = 2.0 * ramp_t + (self.length - 2.0 * ramp) / v;
            total - (2.0 * (self.length - s) / a).sqrt()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(dx: i64, dy: i64) -> Vec<[i64; 2]> {
        let mut p = [0i64, 0];
        let mut out = vec![p];
        for s in Dda::new(dx, dy) {
            p = [p[0] + s[0] as i64, p[1] + s[1] as i64];
            out.push(p);
        }
        out
    }

    #[test]
    fn every_move_ends_exactly_and_stays_within_half_a_step_of_the_line() {
        for (dx, dy) in [(0, 0), (7, 0), (0, -7), (5, 3), (-3, 5), (1000, 1), (-999, -998), (13, -13)] {
            let path = walk(dx, dy);
            assert_eq!(path.last(), Some(&[dx, dy]), "({dx}, {dy})");
            assert_eq!(path.len() as i64 - 1, dx.abs().max(dy.abs()));
            // Distance from the line, measured along the minor axis, is at most half a step.
            for p in &path {
                let off = if dx == 0 && dy == 0 {
                    0.0
                } else if dx.abs() >= dy.abs() {
                    (p[1] as f64 - dy as f64 * p[0] as f64 / dx as f64).abs()
                } else {
                    (p[0] as f64 - dx as f64 * p[1] as f64 / dy as f64).abs()
                };
                assert!(off <= 0.5 + 1e-9, "({dx}, {dy}) at {p:?}: {off}");
            }
        }
    }

    #[test]
    fn a_chain_of_moves_never_drifts() {
        // 10,000 moves to points on a circle: the sum of the steps is the last point, exactly.
        let mut at = [0i64, 0];
        let mut pos = [0i64, 0];
        for i in 0..10_000 {
            let a = i as f64 * 0.0137;
            let to = [(4000.0 * a.cos()).round() as i64, (4000.0 * a.sin()).round() as i64];
            for s in Dda::new(to[0] - at[0], to[1] - at[1]) {
                pos = [pos[0] + s[0] as i64, pos[1] + s[1] as i64];
            }
            at = to;
            assert_eq!(pos, at);
        }
    }

    #[test]
    fn triangle_and_instant_profiles() {
        // Too short to reach 50 mm/s at 500 mm/s²: peak √(500·1) ≈ 22.4 mm/s, 2·√(1/500) s.
        let t = Trapezoid::new(1.0, 50.0, 500.0);
        assert!((t.seconds() - 2.0 * (1.0f64 / 500.0).sqrt()).abs() < 1e-12);
        assert!((t.time_at(0.5) - t.seconds() / 2.0).abs() < 1e-12);
        // Instant acceleration: length over speed.
        assert!((Trapezoid::new(10.0, 5.0, f64::INFINITY).seconds() - 2.0).abs() < 1e-12);
        // Nothing to do.
        assert_eq!(Trapezoid::new(0.0, 5.0, 10.0).seconds(), 0.0);
        assert_eq!(Trapezoid::new(f64::NAN, 5.0, 10.0).seconds(), 0.0);
        // Time is increasing along the move.
        let t = Trapezoid::new(100.0, 50.0, 500.0);
        let mut last = -1.0;
        for i in 0..=1000 {
            let now = t.time_at(i as f64 * 0.1);
            assert!(now > last || i == 0);
            last = now;
        }
    }
}
