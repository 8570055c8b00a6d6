//! The simulated Marlin 2 (a pen-plotter build with `EMERGENCY_PARSER`, no heaters, no SD card,
//! no EEPROM): its command queue's line checks ([`crate::lang::marlin`]), a planner of
//! [`MARLIN_PLANNER`] lines on motors that take the machine's time, and the reports such a build
//! answers.

use crate::geom::Point;
use crate::lang::gcode::Event as GcodeEvent;
use crate::lang::marlin;
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// A simulated Marlin: checks line numbers and checksums, asks for resends, optionally corrupting
/// one incoming byte in `corrupt_every` lines (seeded), and records the commands it executed.
pub struct MarlinSim {
    /// Corrupt a byte of about one line in this many (0: never).
    pub corrupt_every: u64,
    /// Seed for the corruption.
    pub seed: u64,
    /// Other faults (positions in bytes received): stalls answered with `busy` keep-alives, a
    /// halting error, an unplugged cable, a power cycle.
    pub faults: crate::device::Faults,
    /// Motors ([`MarlinMotors`]); `None`: every line is carried out the moment it arrives.
    pub motors: Option<MarlinMotors>,
}

/// The motors of a simulated Marlin: a queue of [`MARLIN_PLANNER`] lines (a line is acknowledged
/// once it is in the queue; with the queue full the acknowledgement waits for the first line to
/// be carried out), each move planned when it starts over the moves queued behind it to end at
/// rest ([`crate::motion::front_of_queue`], junction deviation and per-axis limits from the
/// profile), stepped by the DDA on the wall clock divided by the speed-up, pen commands and dwells
/// waiting for the queue to empty first.
#[derive(Clone, Debug)]
pub struct MarlinMotors {
    /// Steps (µm for the `marlin` profile), speeds, speed-up.
    pub motors: crate::device::Motors,
    /// The machine's limits for the planner.
    pub limits: crate::motion::Limits,
    /// The dialect's pen commands.
    pub dialect: Option<crate::profile::GcodeDialect>,
    /// Motor steps per mm (`M92`; the profile's `resolution_mm` inverted, else Marlin's 80).
    pub steps_per_mm: f64,
}

impl MarlinMotors {
    /// The motors of `profile`, `speedup` times faster than the machine on the wall clock.
    pub fn of(profile: &crate::profile::Profile, speedup: f64) -> MarlinMotors {
        MarlinMotors {
            motors: crate::device::Motors { unit_mm: profile.unit_mm, speed: profile.speed.clone(), speedup },
            limits: crate::motion::Limits::of(profile),
            dialect: profile.gcode.clone(),
            steps_per_mm: profile.resolution_mm.filter(|r| *r > 0.0).map_or(80.0, |r| 1.0 / r),
        }
    }
}

/// Lines a simulated Marlin plans ahead (Marlin's `BLOCK_BUFFER_SIZE` on 8-bit boards; its command
/// queue in front of the planner is not simulated, so fewer than [`super::MARLIN_QUEUE`] are held).
pub const MARLIN_PLANNER: usize = 16;

/// Marlin's longest command line, with its terminator (`MAX_CMD_SIZE`).
const MAX_CMD_SIZE: usize = 96;

/// What a simulated Marlin did with its motors.
#[derive(Clone, Debug, Default)]
pub struct MarlinCarriage {
    /// The carriage, moved step by step.
    pub carriage: crate::device::Carriage,
    /// The lines carried out, in order.
    pub executed: Vec<String>,
}

/// A queued line: its text and what it asks of the machine.
struct Queued {
    text: String,
    actions: Vec<Action>,
}

#[derive(Clone, Copy)]
enum Action {
    /// A move to a point (mm) at a speed (mm/s; infinite for a rapid), drawing if the pen is
    /// down when it runs.
    Move(Point, f64),
    /// Wait for the queue to empty, then change the pen (a pen command Marlin synchronises, such
    /// as `M3`/`M5`; `M280` is not one: see [`Machine::servo_now`]).
    Pen(bool),
    /// Wait for the queue to empty, then wait this long.
    Dwell(f64),
}

/// The machine behind a simulated Marlin's queue.
struct Machine {
    m: MarlinMotors,
    g: crate::lang::gcode::Interpreter,
    queue: VecDeque<Queued>,
    at: Point,
    speed: f64,
    prev: Option<(Point, f64)>,
    out: MarlinCarriage,
    /// After a quick stop, Marlin drops the moves planned for a second (its planner's
    /// `cleaning_buffer_counter`): until then, a line's moves are discarded.
    cleaning_until: Option<Instant>,
    /// Where the pen is now (the servo's side of its two angles).
    pen_down: bool,
}

impl Machine {
    fn new(m: MarlinMotors) -> Machine {
        let g = crate::lang::gcode::Interpreter::new(m.dialect.as_ref());
        Machine {
            m,
            g,
            queue: VecDeque::new(),
            at: Point::ZERO,
            speed: 0.0,
            prev: None,
            out: MarlinCarriage::default(),
            cleaning_until: None,
            pen_down: false,
        }
    }

    fn push(&mut self, text: &str) {
        let feed = self.g.state().feed;
        let mut actions = Vec::new();
        let mut events = Vec::new();
        let kind = self.g.line(text, &mut |e| events.push(e));
        let st = self.g.state();
        let feed = st.feed.or(feed).map(|f| f * st.mm_per_unit / 60.0);
        let cleaning = self.cleaning_until.is_some_and(|t| Instant::now() < t);
        for e in events {
            match e {
                GcodeEvent::Move { .. } if cleaning => {}
                GcodeEvent::Move { to, rapid, .. } => {
                    actions.push(Action::Move(to, if rapid { f64::INFINITY } else { feed.unwrap_or(0.0) }))
                }
                GcodeEvent::PenState(d) => actions.push(Action::Pen(d)),
                GcodeEvent::Dwell(s) => actions.push(Action::Dwell(s)),
                GcodeEvent::Z { .. } => {}
            }
        }
        if let crate::lang::gcode::LineKind::Pen(d) = kind {
            if !actions.iter().any(|a| matches!(a, Action::Pen(_))) {
                actions.push(Action::Pen(d));
            }
        }
        self.queue.push_back(Queued { text: text.to_string(), actions });
    }

    /// Carries out the first queued line, `wait(s)` taking each action's `s` seconds of the
    /// machine's clock and returning the part of them that passed before a quick stop (1 without
    /// one). A quick stop ends the move where the carriage is and drops every line queued.
    fn step_front(&mut self, wait: &mut dyn FnMut(f64) -> f64) {
        let Some(line) = self.queue.pop_front() else { return };
        for (k, a) in line.actions.iter().enumerate() {
            match *a {
                Action::Move(to, _) => {
                    let down = self.pen_down;
                    // The moves queued behind this one, up to the next wait.
                    let ahead = line.actions[k..]
                        .iter()
                        .chain(self.queue.iter().flat_map(|q| q.actions.iter()))
                        .map_while(|a| if let Action::Move(p, v) = *a { Some((p, v)) } else { None });
                    let moves: Vec<(Point, f64)> = ahead.take(4 * MARLIN_PLANNER).collect();
                    let planned =
                        crate::motion::front_of_queue(&self.m.limits, self.at, self.speed, self.prev, &moves);
                    let unit = self.m.motors.unit_mm.max(1e-9);
                    let target = [
                        crate::device::sim::steps_of(to.x / unit),
                        crate::device::sim::steps_of(to.y / unit),
                    ];
                    let t = planned.map_or(0.0, |p| p.0);
                    let done = wait(t).clamp(0.0, 1.0);
                    let c = &mut self.out.carriage;
                    let d = [target[0] - c.position[0], target[1] - c.position[1]];
                    if done < 1.0 {
                        // Stopped in mid-move: as far as it got (steps along the line).
                        let part = [(d[0] as f64 * done).round() as i64, (d[1] as f64 * done).round() as i64];
                        c.travel(part, down, t * done);
                        self.at = self.at + (to - self.at) * done;
                        self.quick_stop();
                        return;
                    }
                    c.travel(d, down, t);
                    if let Some((_, exit, prev)) = planned {
                        self.speed = exit;
                        self.prev = Some(prev);
                    }
                    self.at = to;
                }
                Action::Pen(d) => {
                    self.rest();
                    self.out.carriage.pen(d);
                    self.pen_down = d;
                }
                Action::Dwell(s) => {
                    self.rest();
                    if s.is_finite() && s > 0.0 {
                        let done = wait(s).clamp(0.0, 1.0);
                        self.out.carriage.seconds += s * done;
                        if done < 1.0 {
                            self.quick_stop();
                            return;
                        }
                    }
                }
            }
        }
        self.out.executed.push(line.text);
    }

    /// `M280 P… S…` as Marlin carries it out: the servo turns as the command is read
    /// (Marlin/src/gcode/control/M280.cpp synchronises with the planner only in POLARGRAPH
    /// builds), while the moves queued before it are still to run — they then draw, or not, with
    /// the pen where the servo put it. A host that wants the pen to follow its moves sends `M400`
    /// first.
    fn servo_now(&mut self, text: &str) {
        let mut events = Vec::new();
        self.g.line(text, &mut |e| events.push(e));
        for e in events {
            if let GcodeEvent::PenState(d) = e {
                self.out.carriage.pen(d);
                self.pen_down = d;
            }
        }
        self.out.executed.push(text.to_string());
    }

    /// `M410`: the steppers stop where they are and the planned moves are dropped.
    fn quick_stop(&mut self) {
        self.queue.clear();
        self.rest();
        self.cleaning_until = Some(Instant::now() + Duration::from_secs(1));
    }

    fn rest(&mut self) {
        self.speed = 0.0;
        self.prev = None;
    }

    /// Whether the first line may start: the queue is full, or holds a wait, or `all` (nothing
    /// more is coming for now).
    fn ready(&self, all: bool) -> bool {
        !self.queue.is_empty()
            && (all
                || self.queue.len() >= MARLIN_PLANNER
                || self.queue.iter().any(|q| q.actions.iter().any(|a| !matches!(a, Action::Move(..))))
                || self.queue.front().is_some_and(|q| q.actions.is_empty()))
    }
}

impl MarlinSim {
    /// Serves `port` until `stop()`: the lines carried out, in order.
    pub fn run(&self, port: &mut (impl Read + Write), stop: impl Fn() -> bool) -> Vec<String> {
        let (executed, carriage) = self.serve(port, stop);
        carriage.map_or(executed, |c| c.executed)
    }

    /// Serves `port` until `stop()`, with [`MarlinSim::motors`]: what the motors did (`None`
    /// without motors).
    pub fn run_motors(
        &self,
        port: &mut (impl Read + Write),
        stop: impl Fn() -> bool,
    ) -> Option<MarlinCarriage> {
        self.serve(port, stop).1
    }

    fn serve<P: Read + Write>(
        &self,
        port: &mut P,
        stop: impl Fn() -> bool,
    ) -> (Vec<String>, Option<MarlinCarriage>) {
        let mut machine = self.motors.clone().map(Machine::new);
        // Bytes that arrived while the machine moved, for the parser once the move is done; and
        // the quick stops the emergency parser already carried out from them.
        let mut early: Vec<u8> = Vec::new();
        let mut stops_done = 0usize;
        // Carries out the first queued line on the wall clock (the machine's time over the
        // speed-up), reading the port meanwhile as Marlin's serial interrupt does: its emergency
        // parser acts on an `M410` at once.
        // While a command waits in its handler (the planner full, `M400`), Marlin's host keep-alive
        // says `echo:busy: processing` every 2 s of its clock (here at most 20 a second of the wall
        // clock); the next one is due at this instant.
        let keep_alive = std::cell::Cell::new(None::<Instant>);
        let keep_alive_wall =
            |m: &Machine| Duration::from_secs_f64((2.0 / m.m.motors.speedup.max(1e-6)).max(0.05));
        let carry_out = |m: &mut Machine, port: &mut P, early: &mut Vec<u8>, stops: &mut usize| {
            let speedup = m.m.motors.speedup.max(1e-6);
            let every = keep_alive_wall(m);
            let mut wait = |secs: f64| -> f64 {
                let wall = (secs / speedup).min(3600.0);
                if wall.is_nan() || wall <= 0.0 {
                    return 1.0;
                }
                let start = Instant::now();
                let mut buf = [0u8; 256];
                loop {
                    let scanned = early.len().saturating_sub(3);
                    match crate::device::sim::read_some(port, &mut buf) {
                        Some(n) => early.extend_from_slice(&buf[..n]),
                        // The link is gone: the machine finishes the move.
                        None => return 1.0,
                    }
                    if let Some(due) = keep_alive.get().filter(|due| Instant::now() >= *due) {
                        let _ = port.write_all(b"echo:busy: processing\n");
                        keep_alive.set(Some(due.max(Instant::now() - every) + every));
                    }
                    if early[scanned..].windows(4).any(|w| w == b"M410") {
                        *stops += 1;
                        return start.elapsed().as_secs_f64() / wall;
                    }
                    let left = wall - start.elapsed().as_secs_f64();
                    if left <= 0.0 {
                        return 1.0;
                    }
                    std::thread::sleep(Duration::from_secs_f64(left.min(0.005)));
                }
            };
            m.step_front(&mut wait);
        };
        let mut quiet_since = Instant::now();
        let mut executed = Vec::new();
        // Marlin's last line number (0 at start: the first numbered line is N1 or an M110).
        let mut last_n: i64 = 0;
        let (mut halted, mut flush_rest) = (false, false);
        // The pen servo's angle (M280 P0 without S reports it) and the reports' state.
        let mut servo = 90.0f64;
        let mut state = Reports::default();
        let mut rng = crate::rng::Rng(self.seed);
        let mut line = Vec::new();
        let mut inbuf = [0u8; 1024];
        let f = &self.faults;
        let mut received = 0usize;
        let (mut error_done, mut power_done) = (false, false);
        let mut stalls = f.stall_at.clone();
        let _ = port.write_all(b"start\necho: External Reset\n");
        loop {
            // What arrived during the last move first, then the port.
            let chunk: Vec<u8> = if early.is_empty() {
                match crate::device::sim::read_some(port, &mut inbuf) {
                    Some(n) => inbuf[..n].to_vec(),
                    None => break,
                }
            } else {
                std::mem::take(&mut early)
            };
            let n = chunk.len();
            let mut gone = false;
            'bytes: for &b0 in &chunk {
                received += 1;
                if f.unplug_at.is_some_and(|u| received >= u) {
                    gone = true;
                    break 'bytes;
                }
                if !power_done && f.power_cycle_at.is_some_and(|p| received >= p) {
                    power_done = true;
                    line.clear();
                    early.clear();
                    if !crate::device::sim::power_off(port, f.off_ms) {
                        gone = true;
                        break 'bytes;
                    }
                    (last_n, halted, state) = (0, false, Reports::default());
                    let _ = port.write_all(b"start\n");
                    break;
                }
                if let Some(k) = stalls.iter().position(|&s| received >= s) {
                    stalls.remove(k);
                    // Busy for a while: keep-alives instead of replies.
                    let until = Instant::now() + Duration::from_millis(f.stall_ms);
                    while Instant::now() < until {
                        let _ = port.write_all(b"echo:busy: processing\n");
                        std::thread::sleep(Duration::from_millis(20.min(f.stall_ms.max(1))));
                    }
                }
                if b0 != b'\n' && b0 != b'\r' {
                    // Marlin keeps MAX_CMD_SIZE − 1 bytes of a line and skips the rest.
                    if line.len() < MAX_CMD_SIZE - 1 {
                        line.push(b0);
                    }
                    continue;
                }
                let mut l = std::mem::take(&mut line);
                if self.corrupt_every > 0 && (rng.next_f64() * self.corrupt_every as f64) < 1.0 && l.len() > 3
                {
                    let k = (rng.next_f64() * (l.len() - 1) as f64) as usize;
                    l[k] ^= 0x04;
                }
                let text = String::from_utf8_lossy(&l).into_owned();
                if halted {
                    // Killed (M112): nothing answers until the board is reset.
                    continue;
                }
                let reply = match marlin::receive(marlin::strip_comment(&text), last_n) {
                    Err(e) => {
                        // Marlin empties its receive buffer after a refused line.
                        flush_rest = true;
                        e.reply(last_n)
                    }
                    Ok(rx) if rx.command.is_empty() => {
                        if let Some(n) = rx.number {
                            last_n = n;
                        }
                        String::new()
                    }
                    Ok(rx) => {
                        if let Some(n) = rx.number {
                            last_n = n;
                        }
                        let cmd = rx.command;
                        let code = marlin::code(cmd);
                        if rx.number.is_some() && !error_done && f.error_at.is_some_and(|e| received >= e) {
                            error_done = true;
                            "Error:Printer halted. kill() called!\n".to_string()
                        } else {
                            match code {
                                Some(('M', 110)) => {
                                    if let Some(n) = marlin::word(cmd, 'N') {
                                        last_n = n as i64;
                                    }
                                    "ok\n".into()
                                }
                                Some(('M', 410)) => {
                                    if stops_done > 0 {
                                        // The emergency parser has already stopped the machine for it.
                                        stops_done -= 1;
                                    } else if let Some(m) = machine.as_mut() {
                                        m.quick_stop();
                                    }
                                    "ok\n".into()
                                }
                                Some(('M', 112)) => {
                                    halted = true;
                                    "Error:Printer halted. kill() called!\n".into()
                                }
                                Some(('M', 400)) | Some(('M', 114)) => {
                                    // M400 waits for the moves to finish; this build's M114 too (as
                                    // with M114_LEGACY), then says where the carriage is.
                                    if let Some(m) = machine.as_mut() {
                                        keep_alive.set(Some(Instant::now() + keep_alive_wall(m)));
                                        while !m.queue.is_empty() {
                                            carry_out(m, port, &mut early, &mut stops_done);
                                        }
                                        keep_alive.set(None);
                                        if code == Some(('M', 400)) {
                                            m.out.executed.push(cmd.to_string());
                                        }
                                    }
                                    if code == Some(('M', 114)) {
                                        let (pos, count) = match machine.as_ref() {
                                            Some(m) => {
                                                let c = &m.out.carriage.position;
                                                let u = m.m.motors.unit_mm;
                                                ([c[0] as f64 * u, c[1] as f64 * u], *c)
                                            }
                                            None => ([0.0; 2], [0; 2]),
                                        };
                                        format!(
                                            "X:{:.2} Y:{:.2} Z:0.00 E:0.00 Count X:{} Y:{} Z:0\nok\n",
                                            pos[0], pos[1], count[0], count[1]
                                        )
                                    } else {
                                        "ok\n".into()
                                    }
                                }
                                Some(c) if is_queued(c) => {
                                    if let Some(('M', 280)) = code {
                                        match marlin::word(cmd, 'S') {
                                            Some(s) => servo = s,
                                            None => {
                                                let _ = port.write_all(
                                                    format!("echo: Servo 0: {}\nok\n", servo.round())
                                                        .as_bytes(),
                                                );
                                                continue;
                                            }
                                        }
                                    }
                                    match machine.as_mut() {
                                        Some(m) if code == Some(('M', 280)) => m.servo_now(cmd),
                                        Some(m) => {
                                            // Into the queue; with it full, the first line goes first.
                                            keep_alive.set(Some(Instant::now() + keep_alive_wall(m)));
                                            while m.queue.len() >= MARLIN_PLANNER {
                                                carry_out(m, port, &mut early, &mut stops_done);
                                            }
                                            keep_alive.set(None);
                                            m.push(cmd);
                                            if code == Some(('G', 4)) {
                                                // G4's handler waits for the planner to empty
                                                // (`planner.synchronize()`), then dwells: it is
                                                // answered once both are done.
                                                keep_alive.set(Some(Instant::now() + keep_alive_wall(m)));
                                                while !m.queue.is_empty() {
                                                    carry_out(m, port, &mut early, &mut stops_done);
                                                }
                                                keep_alive.set(None);
                                            }
                                        }
                                        None => executed.push(cmd.to_string()),
                                    }
                                    "ok\n".into()
                                }
                                Some(c) => {
                                    let clock = machine.as_ref().map_or(0.0, |m| m.out.carriage.seconds);
                                    match report(c, cmd, &mut state, clock, self.motors.as_ref()) {
                                        Some(r) => r,
                                        None => format!("echo:Unknown command: \"{cmd}\"\nok\n"),
                                    }
                                }
                                None => format!("echo:Unknown command: \"{cmd}\"\nok\n"),
                            }
                        }
                    }
                };
                let _ = port.write_all(reply.as_bytes());
                let _ = port.flush();
                if flush_rest {
                    flush_rest = false;
                    line.clear();
                    early.clear();
                    break 'bytes;
                }
            }
            if n > 0 {
                quiet_since = Instant::now();
            }
            if gone {
                break;
            }
            if let Some(m) = machine.as_mut() {
                // Nothing more for a moment: the queue's first line may start though not full.
                if early.is_empty() && m.ready(quiet_since.elapsed() >= Duration::from_millis(20)) {
                    carry_out(m, port, &mut early, &mut stops_done);
                }
            }
            if stop() && machine.as_ref().is_none_or(|m| m.queue.is_empty()) {
                break;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        if let Some(m) = machine.as_mut() {
            // The link is gone or the host is done: the machine finishes what it queued.
            while !m.queue.is_empty() {
                carry_out(m, port, &mut early, &mut stops_done);
            }
            m.out.carriage.finish();
        }
        (executed, machine.map(|m| m.out))
    }
}

/// Whether a command goes through the planner queue (motion, waits, pen, motors) rather than being
/// answered where it stands.
fn is_queued(code: (char, u32)) -> bool {
    matches!(code, ('G', 0..=4 | 20 | 21 | 28 | 90 | 91 | 92) | ('M', 17 | 18 | 84 | 280))
}

/// What the reports of a simulated Marlin remember between commands.
#[derive(Clone, Debug, Default)]
struct Reports {
    /// The print job timer (M75/M76/M77): seconds counted before the last pause, and the machine
    /// clock at the last start.
    timer: (f64, Option<f64>),
    /// Debug flags (M111).
    debug: u8,
    /// Feed rate percentage (M220), `None` for 100.
    feed_percent: Option<f64>,
}

/// Marlin's `duration_t::toString`: `1h 2m 3s`, larger units left out while zero.
fn duration(s: f64) -> String {
    let t = s.max(0.0) as u64;
    let (y, d, h, m, s) = (t / 31_536_000, t / 86_400 % 365, t / 3600 % 24, t / 60 % 60, t % 60);
    if y > 0 {
        format!("{y}y {d}d {h}h {m}m {s}s")
    } else if d > 0 {
        format!("{d}d {h}h {m}m {s}s")
    } else if h > 0 {
        format!("{h}h {m}m {s}s")
    } else if m > 0 {
        format!("{m}m {s}s")
    } else {
        format!("{s}s")
    }
}

/// The capability report of `M115` (after the firmware line), as `EXTENDED_CAPABILITIES_REPORT`
/// prints it for this build.
const CAPABILITIES: &[(&str, bool)] = &[
    ("SERIAL_XON_XOFF", false),
    ("BINARY_FILE_TRANSFER", false),
    ("EEPROM", false),
    ("VOLUMETRIC", false),
    ("AUTOREPORT_POS", false),
    ("AUTOREPORT_TEMP", false),
    ("PROGRESS", false),
    ("PRINT_JOB", true),
    ("AUTOLEVEL", false),
    ("RUNOUT", false),
    ("Z_PROBE", false),
    ("LEVELING_DATA", false),
    ("BUILD_PERCENT", false),
    ("SOFTWARE_POWER", false),
    ("TOGGLE_LIGHTS", false),
    ("CASE_LIGHT_BRIGHTNESS", false),
    ("EMERGENCY_PARSER", true),
    ("HOST_ACTION_COMMANDS", false),
    ("PROMPT_SUPPORT", false),
    ("SDCARD", false),
    ("REPEAT", false),
    ("SD_WRITE", false),
    ("AUTOREPORT_SD_STATUS", false),
    ("LONG_FILENAME", false),
    ("THERMAL_PROTECTION", true),
    ("MOTION_MODES", false),
    ("ARCS", true),
    ("BABYSTEPPING", false),
    ("CHAMBER_TEMPERATURE", false),
    ("COOLER_TEMPERATURE", false),
    ("MEATPACK", false),
];

/// The answer to a command that is neither queued nor a wait, as this Marlin build gives it (its
/// `ok` included); `None` for a command the build does not have (`Unknown command`).
fn report(
    code: (char, u32),
    cmd: &str,
    st: &mut Reports,
    clock: f64,
    motors: Option<&MarlinMotors>,
) -> Option<String> {
    let seen = |c: char| marlin::word(cmd, c);
    let no_args = cmd.split_whitespace().count() == 1;
    let steps = motors.map_or(80.0, |m| m.steps_per_mm);
    let (rate, accel, jd) = motors.map_or(([300.0; 2], [3000.0; 2], 0.013), |m| {
        (m.limits.max_rate_mm_s, m.limits.accel_mm_s2, m.limits.junction_deviation_mm)
    });
    let m92 = format!("echo:; Steps per unit:\necho:  M92 X{steps:.2} Y{steps:.2} Z400.00\n");
    let m203 =
        format!("echo:; Max feedrates (units/s):\necho:  M203 X{:.2} Y{:.2} Z5.00\n", rate[0], rate[1]);
    let m201 = format!(
        "echo:; Max Acceleration (units/s2):\necho:  M201 X{:.2} Y{:.2} Z100.00\n",
        accel[0], accel[1]
    );
    let a = accel[0].min(accel[1]);
    let m204 = format!(
        "echo:; Acceleration (units/s2) (P<print-accel> R<retract-accel> T<travel-accel>):\necho:  M204 P{a:.2} R{a:.2} T{a:.2}\n"
    );
    let m205 = format!(
        "echo:; Advanced (B<min_segment_time_us> S<min_feedrate> T<min_travel_feedrate> J<junc_dev>):\necho:  M205 B20000.00 S0.00 T0.00 J{jd:.3}\n"
    );
    let m206 = "echo:; Home offset:\necho:  M206 X0.00 Y0.00 Z0.00\n".to_string();
    let elapsed = st.timer.0 + st.timer.1.map_or(0.0, |t0| clock - t0);
    let body = match code {
        ('M', 105) => return Some("ok T:0\n".into()),
        ('M', 115) => {
            let mut r = String::from(
                "FIRMWARE_NAME:Marlin 2.1.2.5 (Jan  1 2025 00:00:00) SOURCE_CODE_URL:github.com/MarlinFirmware/Marlin \
                 PROTOCOL_VERSION:1.0 MACHINE_TYPE:Pen Plotter EXTRUDER_COUNT:0 UUID:cede2a2f-41a2-4748-9b12-c55c62f367ff\n",
            );
            for (name, on) in CAPABILITIES {
                r.push_str(&format!("Cap:{name}:{}\n", u8::from(*on)));
            }
            r
        }
        ('M', 119) => "Reporting endstop status\nx_min: open\ny_min: open\nz_min: open\n".into(),
        ('M', 31) => format!("echo:Print time: {}\n", duration(elapsed)),
        ('M', 75) => {
            st.timer.1.get_or_insert(clock);
            String::new()
        }
        ('M', 76) => {
            st.timer = (elapsed, None);
            String::new()
        }
        ('M', 77) => {
            if st.timer.1.is_some() {
                // Marlin says how long the job took when its timer stops.
                st.timer = (0.0, None);
            }
            String::new()
        }
        ('M', 92) if no_args => m92,
        ('M', 203) if no_args => m203,
        ('M', 201) if no_args => m201,
        ('M', 204) if no_args => m204,
        ('M', 205) if no_args => m205,
        ('M', 206) if no_args => m206,
        // Settings changed with words are taken (this simulation's motors keep the profile's).
        ('M', 92 | 201 | 203 | 204 | 205 | 206) => String::new(),
        ('M', 503) => format!("echo:; Linear Units:\necho:  G21 ; (mm)\n{m92}{m203}{m201}{m204}{m205}{m206}"),
        ('M', 108 | 117 | 999) | ('T', 0) => String::new(),
        ('M', 111) => {
            if let Some(s) = seen('S') {
                st.debug = s.clamp(0.0, 255.0) as u8;
            }
            const NAMES: [(u8, &str); 6] = [
                (1, "ECHO"),
                (2, "INFO"),
                (4, "ERRORS"),
                (8, "DRYRUN"),
                (16, "COMMUNICATION"),
                (128, "LEVELING"),
            ];
            let on: Vec<&str> = NAMES.iter().filter(|(b, _)| st.debug & b != 0).map(|(_, n)| *n).collect();
            format!("echo:DEBUG:{}\n", if on.is_empty() { "off".to_string() } else { on.join(",") })
        }
        ('M', 118) => {
            // The text after the code and its A1/E1/Pn flags.
            let mut rest = cmd.trim_start().get(4..).unwrap_or("").trim_start();
            let mut prefix = "";
            while let Some(w) = rest.split_whitespace().next() {
                match w {
                    "A1" => prefix = "//",
                    "E1" => prefix = "echo:",
                    w if w.len() == 2 && w.starts_with(['A', 'E', 'P']) => {}
                    _ => break,
                }
                rest = rest[w.len()..].trim_start();
            }
            format!("{prefix}{rest}\n")
        }
        ('M', 220) => match seen('S') {
            Some(s) if no_args.eq(&false) => {
                st.feed_percent = Some(s.clamp(10.0, 999.0));
                String::new()
            }
            _ => format!("FR:{}%\n", st.feed_percent.unwrap_or(100.0).round()),
        },
        _ => return None,
    };
    Some(format!("{body}ok\n"))
}
