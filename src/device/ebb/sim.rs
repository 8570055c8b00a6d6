//! The simulated EBB (firmware 2.8.1).

use super::SIM_VERSION;
use crate::lang::ebb::{self as lang, Command};
use crate::motion::ebb::EbbLimits;
use crate::motion::Dda;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// Faults the simulated EBB can be made to show, by the count of commands received (1-based).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EbbFaults {
    /// From this command on, nothing is answered or done.
    pub silent_from: Option<usize>,
    /// This command is answered with an error (a motor power failure).
    pub error_at: Option<usize>,
    /// Before this command the board resets: it sends its version banner, forgets its state.
    pub reset_at: Option<usize>,
    /// At this command the link closes.
    pub close_at: Option<usize>,
}

/// The simulated EBB: what it checks against and the faults to show.
#[derive(Clone, Debug)]
pub struct EbbSim {
    /// The profile's limits; with them, every motor's speed and acceleration are checked.
    pub limits: Option<EbbLimits>,
    /// Faults.
    pub faults: EbbFaults,
    /// Run in real time, this many times faster (`None`: on the motion clock only, answering at
    /// once — what the tests use). Paced, a motion command is taken (answered `OK`) only once the
    /// move before it has begun, as the firmware's one-deep queue takes it, and `QM` reports the
    /// motors moving until the motion clock has run out.
    pub pace: Option<f64>,
    /// The motor supply as its ADC reads it (`QC`'s second value; 300 is about 9 V, below 250
    /// the maker's software warns of no power).
    pub supply: u16,
}

impl Default for EbbSim {
    /// No limits, no faults, on the motion clock only, a 9 V supply.
    fn default() -> EbbSim {
        EbbSim { limits: None, faults: EbbFaults::default(), pace: None, supply: 300 }
    }
}

/// What the simulated EBB did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EbbSimReport {
    /// The commands it carried out, each ended by `\r`.
    pub executed: Vec<u8>,
    /// The motion clock: the sum of the durations of the moves and pen delays executed, ms.
    pub executed_ms: u64,
    /// Steps taken by each motor (every step of every move's DDA).
    pub steps: [u64; 2],
    /// Motor positions: the sum of the steps taken.
    pub motors: [i64; 2],
    /// Timed moves executed, and how many of them with the pen down.
    pub moves: usize,
    /// Moves with the pen down.
    pub pen_down_moves: usize,
    /// The highest step rate of each motor, steps/s.
    pub max_rate: [f64; 2],
    /// The highest acceleration of each motor between consecutive moves along one line, steps/s²,
    /// net of the rounding of each move to whole steps and milliseconds.
    pub max_accel: [f64; 2],
    /// The largest change of a motor's rate at a change of direction, steps/s, net of rounding and
    /// of the acceleration the two moves' averaging allows.
    pub max_jump: [f64; 2],
    /// Moves over the motor speed limit, pairs over the acceleration limit, corners over the
    /// junction bound (with limits).
    pub over_speed: usize,
    /// See `over_speed`.
    pub over_accel: usize,
    /// See `over_speed`.
    pub over_jump: usize,
    /// Commands refused, with the reply.
    pub refused: Vec<String>,
    /// Whether the pen was down when the link ended.
    pub down: bool,
    /// Moves made with the pen lowered while its servo was still on its way down: the part of
    /// each before the pen arrives is not drawn.
    pub undrawn_moves: usize,
    /// The motion time of those parts, ms.
    pub undrawn_ms: u64,
}

/// The last move, for acceleration: its rates, duration (s) and steps.
#[derive(Clone, Copy)]
struct Last {
    rate: [f64; 2],
    d: f64,
    steps: [i64; 2],
}

impl EbbSim {
    /// The simulated EBB of `profile`, checking its limits.
    pub fn of(profile: &crate::profile::Profile) -> EbbSim {
        EbbSim { limits: EbbLimits::of(profile), ..EbbSim::default() }
    }

    /// Carries out one line; returns the reply (`None`: the board drops off USB). `busy` is what
    /// `QM` reports (bit 3 a command executing, 2 and 1 the motors, 0 the FIFO).
    fn execute(
        &self,
        line: &str,
        it: &mut lang::Interpreter,
        r: &mut EbbSimReport,
        last: &mut Option<Last>,
        busy: u8,
    ) -> Option<String> {
        let c = match lang::parse(line) {
            Ok(c) => c,
            Err(e) => {
                r.refused.push(format!("{line}: {}", e.reply()));
                return Some(format!("{}\r\n", e.reply()));
            }
        };
        let t0 = it.clock_ms;
        let moving = match c {
            Command::Sm { ms, steps } | Command::Xm { ms, steps } => Some((steps, ms as u64)),
            Command::Lm { .. } | Command::Lt { .. } | Command::Hm { .. } => Some(it.low_level(&c)),
            _ => None,
        };
        if let Some((steps, ms)) = moving.filter(|&(_, ms)| ms > 0) {
            // Of a move with the pen lowered, the part before the servo arrives is not drawn.
            if let Some(touch) = it.touches_ms() {
                if touch > t0 {
                    r.undrawn_moves += 1;
                    r.undrawn_ms += (touch - t0).min(ms);
                }
            }
            self.step(ms.clamp(1, u32::MAX as u64) as u32, steps, it, r, last);
        } else if matches!(c, Command::Sp { .. } | Command::Tp { .. } | Command::S2 { .. }) {
            *last = None;
        }
        let reply = lang::reply(&c, it, SIM_VERSION, self.supply, busy);
        r.motors = it.motors;
        r.executed_ms = it.clock_ms;
        r.down = it.down;
        r.executed.extend_from_slice(line.as_bytes());
        r.executed.push(b'\r');
        reply
    }

    /// One timed move: its steps by the DDA, its rates and accelerations checked.
    fn step(
        &self,
        ms: u32,
        steps: [i64; 2],
        it: &lang::Interpreter,
        r: &mut EbbSimReport,
        last: &mut Option<Last>,
    ) {
        let mut pos = r.motors;
        for s in Dda::new(steps[0], steps[1]) {
            for i in 0..2 {
                if s[i] != 0 {
                    pos[i] += s[i] as i64;
                    r.steps[i] += 1;
                }
            }
        }
        r.motors = pos;
        r.moves += 1;
        if it.down {
            r.pen_down_moves += 1;
        }
        let d = ms as f64 / 1000.0;
        let rate = [steps[0] as f64 / d, steps[1] as f64 / d];
        let prev = last.unwrap_or(Last { rate: [0.0; 2], d: 0.0, steps: [0; 2] });
        // Rounding: each end of a move is within half a step per axis (one motor step) and half a
        // millisecond of the plan.
        let err =
            |rt: [f64; 2], d: f64, i: usize| if d > 0.0 { (2.0 + rt[i].abs() * 0.001) / d } else { 0.0 };
        let cross =
            (prev.steps[0] as i128 * steps[1] as i128 - prev.steps[1] as i128 * steps[0] as i128).abs();
        let size = |s: [i64; 2]| s[0].abs().max(s[1].abs()) as i128;
        let dot = prev.steps[0] as i128 * steps[0] as i128 + prev.steps[1] as i128 * steps[1] as i128;
        let collinear = last.is_none() || (dot >= 0 && cross <= 2 * (size(prev.steps) + size(steps)) + 4);
        let mean = (prev.d + d) / 2.0;
        for i in 0..2 {
            r.max_rate[i] = r.max_rate[i].max(rate[i].abs());
            let delta = (rate[i] - prev.rate[i]).abs();
            let net = (delta - err(prev.rate, prev.d, i) - err(rate, d, i)).max(0.0);
            if let Some(l) = &self.limits {
                let spm = l.steps_per_mm;
                if rate[i].abs() > l.motor_mm_s[i] * spm * (1.0 + 1e-9) + 1e-9 {
                    r.over_speed += 1;
                }
                if collinear {
                    let a = net / mean;
                    r.max_accel[i] = r.max_accel[i].max(a);
                    if a > l.motor_accel_mm_s2[i] * spm * (1.0 + 1e-6) {
                        r.over_accel += 1;
                    }
                } else {
                    // The junction bound: √(8√2·δ·A) per motor, plus what averaging allows.
                    let am = l.motor_accel_mm_s2[i] * spm;
                    let bound = (8.0 * 2f64.sqrt() * l.junction_deviation_mm * spm * am).sqrt();
                    let jump = (net - am * mean).max(0.0);
                    r.max_jump[i] = r.max_jump[i].max(jump);
                    if jump > bound * (1.0 + 1e-6) {
                        r.over_jump += 1;
                    }
                }
            }
        }
        *last = Some(Last { rate, d, steps });
    }

    /// Runs on `port` until the link closes or `stop()` (polled while idle) says so.
    pub fn run(&self, port: &mut (impl Read + Write), stop: impl Fn() -> bool) -> EbbSimReport {
        let mut r = EbbSimReport::default();
        let mut it = lang::Interpreter::new();
        let mut last: Option<Last> = None;
        let mut line: Vec<u8> = Vec::new();
        let mut buf = [0u8; 1024];
        let mut received = 0usize;
        let f = &self.faults;
        let began = Instant::now();
        let mut ahead = 0u64;
        'serve: loop {
            let n = match crate::device::sim::read_some(port, &mut buf) {
                None => break,
                Some(0) => {
                    if stop() {
                        break;
                    }
                    continue;
                }
                Some(n) => n,
            };
            for &b in &buf[..n] {
                if b != b'\r' && b != b'\n' {
                    if line.len() < 256 {
                        line.push(b);
                    }
                    continue;
                }
                if line.is_empty() {
                    continue;
                }
                let l = String::from_utf8_lossy(&std::mem::take(&mut line)).trim().to_string();
                received += 1;
                if f.close_at.is_some_and(|c| received >= c) {
                    break 'serve;
                }
                if f.silent_from.is_some_and(|s| received >= s) {
                    continue;
                }
                if f.reset_at == Some(received) {
                    it = lang::Interpreter {
                        clock_ms: it.clock_ms,
                        motors: it.motors,
                        ..lang::Interpreter::new()
                    };
                    last = None;
                    let _ = port.write_all(format!("{SIM_VERSION}\r\n").as_bytes());
                    continue;
                }
                if f.error_at == Some(received) {
                    let e = "!0 Err: motor power lost (below 5 V)";
                    r.refused.push(format!("{l}: {e}"));
                    let _ = port.write_all(format!("{e}\r\n").as_bytes());
                    continue;
                }
                let before = it.clock_ms;
                let paced = self.pace.filter(|s| s.is_finite() && *s > 0.0);
                let at = |ms: u64, speed: f64| began + Duration::from_secs_f64(ms as f64 / 1000.0 / speed);
                // Paced, the motors run until the motion clock has run out.
                let busy = match paced {
                    Some(speed) if Instant::now() < at(it.clock_ms, speed) => 0b1110,
                    _ => 0,
                };
                let Some(reply) = self.execute(&l, &mut it, &mut r, &mut last, busy) else {
                    // `RB`, `BL`: the board drops off USB.
                    break 'serve;
                };
                if let Some(speed) = paced {
                    if it.clock_ms > before {
                        // Taken once the move ahead of it has begun (it is then in the queue).
                        let due = at(ahead, speed);
                        ahead = before;
                        while Instant::now() < due {
                            std::thread::sleep((due - Instant::now()).min(Duration::from_millis(20)));
                        }
                    }
                }
                if port.write_all(reply.as_bytes()).and_then(|_| port.flush()).is_err() {
                    break 'serve;
                }
            }
        }
        r
    }
}

impl EbbSimReport {
    /// The simulated EBB's measurements in one line, for the user.
    pub fn summary(&self, profile: &crate::profile::Profile) -> String {
        let r = self;
        let spm = profile.ebb.as_ref().map_or(1.0, |e| e.steps_per_mm);
        let over = r.over_speed + r.over_accel + r.over_jump;
        format!(
        "the simulated EBB executed {:.3} s of motion ({} moves, {} with the pen down); motors' top speeds {:.1} / {:.1} mm/s, accelerations {:.0} / {:.0} mm/s²{}{}{}",
        r.executed_ms as f64 / 1000.0,
        r.moves,
        r.pen_down_moves,
        r.max_rate[0] / spm,
        r.max_rate[1] / spm,
        r.max_accel[0] / spm,
        r.max_accel[1] / spm,
        if over > 0 { format!("; OVER the profile's limits {over} times") } else { String::new() },
        if r.refused.is_empty() { String::new() } else { format!("; {} commands refused", r.refused.len()) },
        if r.undrawn_moves == 0 {
            String::new()
        } else {
            format!(
                "; {} moves ({:.3} s) began before the lowered pen reached the paper: their start is not drawn",
                r.undrawn_moves,
                r.undrawn_ms as f64 / 1000.0
            )
        }
    )
    }
}
