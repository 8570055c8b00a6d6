//! The pen-lift servo of an EiBotBoard (EBB) machine, as the firmware drives it and as the maker's
//! host software (`pen_handling.py`, `axidraw_conf.py` of evil-mad/axidraw) configures it.
//!
//! **The firmware.** The EBB's RC servo output cycles through `SC,8` channels (8 after reset) of
//! `SC,9` ms (3 ms) each, so each channel's pulse is sent once every `channels × 3 ms`: **24 ms**
//! for the standard servo on 8 channels, **3 ms** for the narrow-band brushless servo, for which
//! the host sets `SC,8,1`. Each time the pen servo's pulse is sent, the firmware moves its width
//! (83.3 ns units) by the rate (`SC,11` raising, `SC,12` lowering) towards the target (`SC,4` up,
//! `SC,5` down), so a move of `d` units at rate `r` lasts `⌈d / r⌉` cycles (EBB command reference,
//! FAQ 1: "the rate value gets added or subtracted from the current pulse duration every 24 ms").
//!
//! **The host.** With `min`..`max` the servo's pulse range (standard 9,855–27,831; narrow-band
//! 5,400–12,600), `sweep` the time to sweep the whole range at 100 % rate (200 ms; 70 ms) and
//! `cycle` the firmware's cycle (24 ms; 3 ms):
//!
//! - position at `p` %: `min + (max − min) · p / 100` (`SC,4`/`SC,5`),
//! - rate at `r` %: `(max − min) · (cycle / 100) / sweep · r` (`SC,11`/`SC,12`): the whole range
//!   is then swept in `sweep · 100 / r` ms,
//! - the wait after a move of `d` % at rate `r` % (`SP,<0|1>,<ms>`): the 4-norm of the servo's
//!   physical transit `slope · d + min_move` (2.69 ms/% and 45 ms; 1.28 ms/% and 20 ms) and the
//!   signal's sweep `sweep · d / r`, truncated to whole ms, plus the user's extra delay.
//!
//! ```
//! use penplot::motion::servo::ServoModel;
//! use penplot::profile::ServoKind;
//! let s = ServoModel::of(ServoKind::Standard);
//! // The maker's defaults: up at 60 %, down at 30 %, raising at 75 %, lowering at 50 %.
//! assert_eq!((s.position(60.0), s.position(30.0)), (20641, 15248));
//! assert_eq!((s.rate(75.0), s.rate(50.0)), (1618, 1079));
//! assert_eq!((s.wait_ms(30.0, 75.0), s.wait_ms(30.0, 50.0)), (130, 146));
//! // The signal sweeps 5,393 units down in ⌈5393 / 1079⌉ = 5 cycles of 24 ms: within the wait.
//! assert_eq!(s.signal_ms(20641, 15248, 1079), 120.0);
//! let nb = ServoModel::of(ServoKind::NarrowBand);
//! assert_eq!((nb.rate(75.0), nb.rate(50.0)), (231, 154));
//! assert_eq!((nb.wait_ms(30.0, 75.0), nb.wait_ms(30.0, 50.0)), (59, 61));
//! ```

use crate::profile::{EbbSettings, ServoKind};

/// The firmware's time slot of one servo channel after reset (`SC,9`), ms.
pub const SLOT_MS: u32 = 3;

/// One kind of pen-lift servo, as the maker's software describes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoModel {
    /// Which kind.
    pub kind: ServoKind,
    /// The pulse width at 0 % (the lowest pen position), 83.3 ns units.
    pub min: u32,
    /// The pulse width at 100 %.
    pub max: u32,
    /// The firmware's servo cycle: the rate is added once per cycle, ms (channels × 3 ms).
    pub cycle_ms: u32,
    /// The time to sweep the whole range at 100 % rate, ms.
    pub sweep_ms: f64,
    /// The servo's shortest physical move, ms.
    pub move_min_ms: f64,
    /// The servo's physical move time per % of travel, ms.
    pub move_slope_ms: f64,
    /// The EBB port B pin the servo is plugged into (`SP,<v>,<ms>,<pin>`).
    pub pin: u8,
}

impl ServoModel {
    /// The maker's configuration of `kind` (`axidraw_conf.py`: `servo_*`, `nb_servo_*`).
    pub fn of(kind: ServoKind) -> ServoModel {
        match kind {
            ServoKind::Standard => ServoModel {
                kind,
                min: 9855,
                max: 27831,
                cycle_ms: 24,
                sweep_ms: 200.0,
                move_min_ms: 45.0,
                move_slope_ms: 2.69,
                pin: 1,
            },
            ServoKind::NarrowBand => ServoModel {
                kind,
                min: 5400,
                max: 12600,
                cycle_ms: 3,
                sweep_ms: 70.0,
                move_min_ms: 20.0,
                move_slope_ms: 1.28,
                pin: 2,
            },
        }
    }

    /// The number of servo channels (`SC,8`) that makes the firmware's cycle `cycle_ms`.
    pub fn channels(&self) -> u32 {
        (self.cycle_ms / SLOT_MS).max(1)
    }

    /// The pulse width at `percent` of the range (`SC,4`/`SC,5`), rounded.
    pub fn position(&self, percent: f64) -> u32 {
        let range = self.max as f64 - self.min as f64;
        (self.min as f64 + range * percent / 100.0).round().clamp(1.0, 65535.0) as u32
    }

    /// The rate (`SC,11`/`SC,12`, units per cycle) at `percent` of full speed, rounded.
    pub fn rate(&self, percent: f64) -> u32 {
        let range = self.max as f64 - self.min as f64;
        let per_percent = range * (self.cycle_ms as f64 / 100.0) / self.sweep_ms;
        (per_percent * percent).round().clamp(0.0, 65535.0) as u32
    }

    /// The maker's wait after moving the pen `distance` % at `rate` % (the 4-norm of the physical
    /// transit and the signal's sweep), whole ms; 0 for a move under 0.9 %.
    pub fn wait_ms(&self, distance: f64, rate: f64) -> u32 {
        let d = distance.abs();
        if d < 0.9 {
            return 0;
        }
        let transit = self.move_slope_ms * d + self.move_min_ms;
        let sweep = self.sweep_ms * d / rate.max(1e-9);
        (transit.powi(4) + sweep.powi(4)).powf(0.25).floor().clamp(0.0, 65535.0) as u32
    }

    /// How long the firmware takes to move the pulse from `from` to `to` at `rate` units a cycle
    /// (rate 0: at the next cycle), ms, counted from the first cycle after the command.
    pub fn signal_ms(&self, from: u32, to: u32, rate: u32) -> f64 {
        signal_cycles(from, to, rate) as f64 * self.cycle_ms as f64
    }
}

/// The cycles the firmware takes to move a pulse from `from` to `to` at `rate` units a cycle.
pub fn signal_cycles(from: u32, to: u32, rate: u32) -> u64 {
    let d = from.abs_diff(to) as u64;
    if d == 0 {
        0
    } else if rate == 0 {
        1
    } else {
        d.div_ceil(rate as u64)
    }
}

/// The pen servo of a profile, resolved: what the host sends (`SC,4`, `SC,5`, `SC,8`, `SC,11`,
/// `SC,12`) and how long it waits after each pen move (`SP`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PenServo {
    /// Pen-up pulse (`SC,4`).
    pub up: u32,
    /// Pen-down pulse (`SC,5`).
    pub down: u32,
    /// Rate raising (`SC,11`), units a cycle.
    pub rate_up: u32,
    /// Rate lowering (`SC,12`).
    pub rate_down: u32,
    /// Servo channels (`SC,8`): the cycle is this many 3 ms slots.
    pub channels: u32,
    /// The port B pin of the servo, when not the firmware's default (1).
    pub pin: Option<u8>,
    /// The wait after raising the pen (`SP,1,<ms>`), ms.
    pub raise_ms: u32,
    /// The wait after lowering it (`SP,0,<ms>`), ms.
    pub lower_ms: u32,
}

impl PenServo {
    /// The servo of an `[ebb]` table: the model of its `servo` kind (with the table's own range,
    /// cycle and sweep where given) at its `pen_pos_*` and `pen_rate_*`; explicit `servo_up`,
    /// `servo_rate_up`, `pen_up_ms`… replace what the model computes. A computed wait is never
    /// shorter than the firmware's sweep of the signal (whole cycles: at 25 % lowering, 11 cycles,
    /// 264 ms, where the maker's blend gives 244), so that the pen has arrived when the carriage
    /// moves, whatever the rates.
    ///
    /// ```
    /// let p = penplot::profile::Profile::find("axidraw-v3")?;
    /// let s = penplot::motion::servo::PenServo::of(p.ebb.as_ref().unwrap());
    /// assert_eq!((s.up, s.down, s.rate_up, s.rate_down), (20641, 15248, 1618, 1079));
    /// assert_eq!((s.raise_ms, s.lower_ms, s.channels, s.pin), (130, 146, 8, None));
    /// # Ok::<(), penplot::Error>(())
    /// ```
    pub fn of(e: &EbbSettings) -> PenServo {
        let m = e.servo_model();
        let up = e.servo_up.unwrap_or_else(|| m.position(e.pen_pos_up));
        let down = e.servo_down.unwrap_or_else(|| m.position(e.pen_pos_down));
        let rate_up = e.servo_rate_up.unwrap_or_else(|| m.rate(e.pen_rate_raise));
        let rate_down = e.servo_rate_down.unwrap_or_else(|| m.rate(e.pen_rate_lower));
        let distance = e.pen_pos_up - e.pen_pos_down;
        let with_delay = |t: u32, extra: i32| (t as i64 + extra as i64).clamp(0, 65535) as u32;
        // The pulse moves at the cycle boundaries after the command, the first within one cycle:
        // it arrives within `cycles × cycle` of the command.
        let floor = |rate: u32| m.signal_ms(up, down, rate).ceil() as u32;
        let raise = with_delay(m.wait_ms(distance, e.pen_rate_raise).max(floor(rate_up)), e.pen_delay_up);
        let lower = with_delay(m.wait_ms(distance, e.pen_rate_lower).max(floor(rate_down)), e.pen_delay_down);
        PenServo {
            up,
            down,
            rate_up,
            rate_down,
            channels: m.channels(),
            pin: (m.pin != 1).then_some(m.pin),
            raise_ms: e.pen_up_ms.unwrap_or(raise),
            lower_ms: e.pen_down_ms.unwrap_or(lower),
        }
    }

    /// The set-up commands of the servo, each ended by `\r`.
    pub fn setup(&self) -> Vec<String> {
        vec![
            format!("SC,4,{}\r", self.up),
            format!("SC,5,{}\r", self.down),
            format!("SC,8,{}\r", self.channels),
            format!("SC,11,{}\r", self.rate_up),
            format!("SC,12,{}\r", self.rate_down),
        ]
    }
}

// The profile's servo table resolved here, where the servo model lives (the profile knows no motion).
impl EbbSettings {
    /// The servo model of this table: its kind's ([`ServoModel::of`]) with
    /// the table's `servo_min`, `servo_max`, `servo_cycle_ms` and `servo_sweep_ms` where given.
    pub fn servo_model(&self) -> ServoModel {
        let mut m = ServoModel::of(self.servo);
        m.min = self.servo_min.unwrap_or(m.min);
        m.max = self.servo_max.unwrap_or(m.max);
        m.cycle_ms = self.servo_cycle_ms.unwrap_or(m.cycle_ms);
        m.sweep_ms = self.servo_sweep_ms.unwrap_or(m.sweep_ms);
        m
    }

    /// The pen servo resolved: the `SC` values and `SP` waits ([`PenServo`]).
    pub fn pen_servo(&self) -> PenServo {
        PenServo::of(self)
    }
}
