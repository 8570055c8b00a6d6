//! What every simulated device shares: the faults to inject ([`Faults`]), the motors and the
//! carriage they move step by step ([`Motors`], [`Carriage`]), and the link's reads. Each protocol's
//! simulator is in its own folder (`hpgl/sim.rs`, `grbl/sim.rs`, `marlin/sim.rs`, `ebb/sim.rs`).

use crate::lang::hpgl::Event;
use crate::motion::{Dda, Trapezoid};
use crate::profile::Speed;
use std::io::Read;
use std::time::{Duration, Instant};

/// How long the link must have been quiet before a simulator told to stop does so.
pub const QUIET_BEFORE_STOP: Duration = Duration::from_millis(100);
/// Faults to inject, at positions counted in bytes received.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// Seed for the random parts (reply delays, which replies are corrupted).
    pub seed: u64,
    /// Longest extra delay before a reply, ms.
    pub reply_delay_ms: u64,
    /// Plotting stops for [`Faults::stall_ms`] after these byte counts (`ESC.O` says VIEW meanwhile).
    pub stall_at: Vec<usize>,
    /// How long a stall lasts, ms.
    pub stall_ms: u64,
    /// Bursts of XOFF/XON (Xon/Xoff flow) after these byte counts.
    pub storm_at: Vec<usize>,
    /// Corrupt about one reply (or XON, or ACK) in this many; 0 never.
    pub corrupt_every: u64,
    /// Report RS-232 error 15 once after this many bytes.
    pub error_at: Option<usize>,
    /// The cable comes out after this many bytes: the link closes, the buffer is still plotted.
    pub unplug_at: Option<usize>,
    /// The power fails after this many bytes: the buffer is lost, the plotter is deaf for
    /// [`Faults::off_ms`], then starts afresh.
    pub power_cycle_at: Option<usize>,
    /// How long the power stays off, ms.
    pub off_ms: u64,
    /// The plotter hangs after this many bytes, the cable still in: it answers nothing and plots
    /// nothing more (what arrives is kept in [`crate::device::SimReport::ignored`]).
    pub silent_at: Option<usize>,
    /// The plotter stops plotting after this many bytes but goes on answering: its buffer never
    /// drains and `ESC.O` reports nothing (no VIEW, no paper lever).
    pub wedged_at: Option<usize>,
}

impl Faults {
    /// A seeded mix of faults for a job of about `bytes` bytes: delays, two stalls, XOFF storms,
    /// corrupted replies, and one of an RS-232 error, an unplugged cable or a power cycle (by
    /// `seed % 3`). The stalls last `stall_ms`; the power stays off `off_ms`.
    pub fn seeded(seed: u64, bytes: usize, stall_ms: u64, off_ms: u64) -> Faults {
        let mut r = crate::rng::Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5EED);
        let mut at = || (r.next_f64() * bytes as f64 * 0.9) as usize + 1;
        let stall_at = vec![at(), at()];
        let storm_at = vec![at(), at(), at()];
        let fatal = at();
        Faults {
            seed,
            reply_delay_ms: 3,
            stall_at,
            stall_ms,
            storm_at,
            corrupt_every: 7,
            error_at: seed.is_multiple_of(3).then_some(fatal),
            unplug_at: (seed % 3 == 1).then_some(fatal),
            power_cycle_at: (seed % 3 == 2).then_some(fatal),
            off_ms,
            silent_at: None,
            wedged_at: None,
        }
    }
}

/// A plotter's motors: one step is one plotter unit on either axis.
#[derive(Clone, Debug)]
pub struct Motors {
    /// One plotter unit (one step), mm.
    pub unit_mm: f64,
    /// The profile's speeds, accelerations and pen times.
    pub speed: Speed,
    /// How many times faster than the plotter it runs on the wall clock (the `--speed` of
    /// `--simulate`); its own clock ([`Carriage::seconds`]) is the plotter's.
    pub speedup: f64,
}

/// The carriage and pen of a simulated plotter, moved step by step.
#[derive(Clone, Debug, Default)]
pub struct Carriage {
    /// Where the steps have put the pen, plotter units (steps from the origin).
    pub position: [i64; 2],
    /// The plotter's own clock: every move's profile and every pen lift, drop and change, s.
    pub seconds: f64,
    /// Steps taken by each motor.
    pub steps: [u64; 2],
    /// Each motor's highest step rate (steps a second, from the interval between two of its
    /// steps; its first step in a move from the move's start).
    pub max_step_rate: [f64; 2],
    /// What the pen drew, as HP-GL made from the steps (`SP`, then `PU x,y;PD x,y,…;` in plotter
    /// units at the ends of the moves): a sheet drawn by the motors, not by the job's numbers.
    pub drawn: Vec<u8>,
    down: bool,
    /// The pen in the holder (0: none).
    pen: u32,
    /// A `PD` of [`Carriage::drawn`] is open (the pen is drawing from the last point written).
    open: bool,
    /// The pen-down speed, lowered by a slower `VS`, mm/s (`None`: the profile's).
    v_down: Option<f64>,
}

impl Carriage {
    /// Carries out one thing the interpreter reports, returning the plotter's seconds for it.
    pub fn execute(&mut self, e: &Event<'_>, m: &Motors) -> f64 {
        let sp = &m.speed;
        match *e {
            Event::Move { to, down, .. } => {
                let target = [steps_of(to.x), steps_of(to.y)];
                let d = [target[0] - self.position[0], target[1] - self.position[1]];
                let lift = self.set_down(down, sp.pen_lift_s);
                lift + self.step(d, down, m)
            }
            Event::PenState(down) => self.set_down(down, sp.pen_lift_s),
            Event::SelectPen(pen) if pen != self.pen => {
                self.close();
                self.drawn.extend_from_slice(format!("SP{pen};").as_bytes());
                // Putting a pen back and taking one are half a change each (`SP0` only puts back).
                let halves = u32::from(self.pen != 0) + u32::from(pen != 0);
                self.pen = pen;
                let secs = sp.pen_change_s * f64::from(halves) / 2.0;
                self.seconds += secs;
                secs
            }
            Event::Velocity(v) if v.is_finite() && v > 0.0 => {
                self.v_down = Some(self.v_down.unwrap_or(f64::INFINITY).min(v * 10.0));
                0.0
            }
            _ => 0.0,
        }
    }

    /// A lift or a drop, if the pen changes state: its time.
    fn set_down(&mut self, down: bool, lift_s: f64) -> f64 {
        if self.down == down {
            return 0.0;
        }
        self.down = down;
        if !down {
            self.close();
        }
        self.seconds += lift_s;
        lift_s
    }

    /// Steps a move of `d` through the DDA, timing each step on the move's rest-to-rest profile.
    fn step(&mut self, d: [i64; 2], down: bool, m: &Motors) -> f64 {
        let sp = &m.speed;
        let unit = m.unit_mm.max(1e-9);
        let len_mm = (d[0] as f64).hypot(d[1] as f64) * unit;
        if len_mm <= 0.0 {
            return 0.0;
        }
        let mut v =
            if down { sp.pen_down_mm_s.min(self.v_down.unwrap_or(f64::INFINITY)) } else { sp.pen_up_mm_s };
        let mut a = sp.accel_mm_s2;
        // An axis moving |dᵢ| of the move's length L runs at v·|dᵢ|/L: its own limit caps v.
        for i in 0..2 {
            let share = d[i].unsigned_abs() as f64 * unit / len_mm;
            if share > 0.0 {
                if let Some(ax) = sp.axis_mm_s {
                    v = v.min(ax[i] / share);
                }
                if let Some(ax) = sp.axis_accel_mm_s2 {
                    a = a.min(ax[i] / share);
                }
            }
        }
        let profile = Trapezoid::new(len_mm, v, a);
        let secs = profile.seconds();
        self.walk(d, down, |f| profile.time_at(len_mm * f));
        self.seconds += secs;
        secs
    }

    /// A move of `d` steps taking `secs`, its steps spread evenly over the time (for a machine
    /// whose planner gives the move's time, not its profile: the step rates are the move's mean).
    pub fn travel(&mut self, d: [i64; 2], down: bool, secs: f64) {
        let secs = if secs.is_finite() { secs.max(0.0) } else { 0.0 };
        self.down = down;
        self.walk(d, down, |f| f * secs);
        self.seconds += secs;
    }

    /// The pen goes down or up (its time is the caller's: a dwell that follows, say).
    pub fn pen(&mut self, down: bool) {
        self.set_down(down, 0.0);
    }

    /// Takes the DDA's steps of `d`, the k-th of n at `time_at(k / n)` seconds into the move, and
    /// writes where the move left the pen to [`Carriage::drawn`].
    fn walk(&mut self, d: [i64; 2], down: bool, time_at: impl Fn(f64) -> f64) {
        if d == [0, 0] && !down {
            return;
        }
        if down && !self.open {
            // A stroke starts where the pen went down.
            let [x, y] = self.position;
            self.drawn.extend_from_slice(format!("PU{x},{y};PD").as_bytes());
            self.open = true;
        } else if down {
            self.drawn.push(b',');
        }
        let dda = Dda::new(d[0], d[1]);
        let ticks = dda.ticks() as f64;
        let mut last = [0.0f64; 2];
        for (k, s) in dda.enumerate() {
            let t = time_at((k as f64 + 1.0) / ticks);
            for i in 0..2 {
                if s[i] != 0 {
                    self.position[i] += i64::from(s[i]);
                    self.steps[i] += 1;
                    let dt = t - last[i];
                    if dt > 0.0 {
                        self.max_step_rate[i] = self.max_step_rate[i].max(1.0 / dt);
                    }
                    last[i] = t;
                }
            }
        }
        if down {
            let [x, y] = self.position;
            self.drawn.extend_from_slice(format!("{x},{y}").as_bytes());
        }
    }

    fn close(&mut self) {
        if self.open {
            self.drawn.push(b';');
            self.open = false;
        }
    }

    /// Ends [`Carriage::drawn`] (closes an open stroke).
    pub fn finish(&mut self) {
        self.close();
    }
}

/// Plotter units as whole steps (a coordinate beyond any plotter's travel saturates, a
/// non-finite one is the origin: the interpreter reports neither for a valid job).
pub(crate) fn steps_of(v: f64) -> i64 {
    if v.is_finite() {
        v.round().clamp(-1e12, 1e12) as i64
    } else {
        0
    }
}

/// A device switched off for `ms`: whatever arrives meanwhile is lost. False when the link closed.
pub(crate) fn power_off(port: &mut impl Read, ms: u64) -> bool {
    let off = Instant::now() + Duration::from_millis(ms);
    let mut sink = [0u8; 1024];
    while Instant::now() < off {
        if read_some(port, &mut sink).is_none() {
            return false;
        }
    }
    true
}

/// Reads what the link has: `Some(0)` when nothing arrived before the port's timeout (or it would
/// block), `None` when the link is closed or failed, so a simulator's loop stops.
pub(crate) fn read_some(port: &mut impl Read, buf: &mut [u8]) -> Option<usize> {
    match port.read(buf) {
        Ok(n) => Some(n),
        Err(e) if super::transport::is_wait(&e) => Some(0),
        Err(_) => None,
    }
}
