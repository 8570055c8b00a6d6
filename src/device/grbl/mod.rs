//! Grbl streaming by character counting, and a simulated Grbl controller.
//!
//! Grbl answers every line with `ok` or `error:N` once it has taken the line out of its 128-byte
//! receive buffer into its planner; `ALARM:N`, `[MSG:…]`, `<…>` status reports and the banner are
//! pushed messages, not replies. The streamer keeps the byte count of every unanswered line (with its
//! `\n`) and sends the next line only while the total stays within the buffer, so the buffer never
//! overflows and the link stays busy. An `ok` means planned, not drawn: the planner holds up to
//! [`GRBL_PLANNER`] lines, and the stepper's segment buffer up to [`GRBL_SEGMENTS`] more that the
//! planner has already let go of (short blocks of one segment each), so a line is certainly drawn
//! once that many later lines are acknowledged, and that is what the checkpoint records.
//!
//! Real-time bytes bypass the buffer: `!` holds the motion (sent while the monitor holds), `~`
//! resumes it, 0x18 resets (discarding buffer and planner; after a hold Grbl keeps its position).
//! Ctrl-C holds, resets, waits for the banner and lifts the pen.

use crate::device::control::Monitor;
pub mod sim;

use crate::device::transport::ReadWrite;
use crate::error::{Error, ErrorKind, Result};
use crate::lang::gcode::Event as GcodeEvent;
pub use sim::{GrblSim, GrblSimReport, StateLog};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Grbl's receive buffer.
pub const GRBL_RX: usize = 128;
/// Lines Grbl's planner holds after acknowledging them (Grbl 1.1 on an ATmega328p: 16 blocks).
pub const GRBL_PLANNER: usize = 16;
/// Blocks Grbl's stepper may still have to step after the planner has let them go: its segment
/// buffer prepares up to 5 segments (50 ms) ahead, and a short block is one segment
/// (`SEGMENT_BUFFER_SIZE` − 1). A line acknowledged is certainly drawn once [`GRBL_PLANNER`] +
/// this many later lines are.
pub const GRBL_SEGMENTS: usize = 5;

/// What a Grbl stream reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GrblReport {
    /// Lines sent and acknowledged.
    pub lines: usize,
    /// Bytes sent.
    pub bytes: usize,
    /// Replies that did not parse (taken as a corrupted `ok`).
    pub garbled: usize,
    /// Things the user should know that did not stop the plot (an Alarm unlocked on resume).
    pub notes: Vec<String>,
}

/// The meaning of a Grbl 1.1 error code (Grbl's own table, [`crate::lang::grbl::error_meaning`]).
pub fn grbl_error(code: u32) -> &'static str {
    crate::lang::grbl::error_meaning(code)
}

/// The meaning of a Grbl 1.1 alarm code (Grbl's own table, [`crate::lang::grbl::alarm_meaning`]).
pub fn grbl_alarm(code: u32) -> &'static str {
    crate::lang::grbl::alarm_meaning(code)
}

fn read_line(port: &mut dyn ReadWrite, pending: &mut Vec<u8>, deadline: Instant) -> Result<Option<String>> {
    crate::device::transport::read_protocol_line(port, pending, deadline, "Grbl")
}

/// Streaming settings for Grbl.
#[derive(Clone, Debug)]
pub struct GrblOptions {
    /// How long Grbl may stay silent — no reply and no status report, though it is asked `?` every
    /// [`GrblOptions::poll`] — before the link is given up. A Grbl that never answers `?` is given
    /// this plus the time of the motion it holds (see [`motion_seconds`]).
    pub timeout: Duration,
    /// The dialect's pen-up lines, sent after a stop.
    pub pen_up: Vec<String>,
    /// How often to ask `?` (a status report) while lines are in flight.
    pub poll: Duration,
    /// Longest wait, after a feed hold, for the machine to come to rest (`Hold:0`) before the reset.
    pub hold_timeout: Duration,
    /// Rapid (`G0`) rate in mm/min for the motion estimate: no faster than the machine's.
    pub rapid_mm_min: f64,
    /// Acceleration in mm/s² for the motion estimate: no higher than the machine's.
    pub accel_mm_s2: f64,
    /// Pen changes (before job unit `.0`, pen `.1`; see [`crate::device::PlotJob::pen_changes`]):
    /// the stream waits there until Grbl has answered every line and is at rest, then asks
    /// [`Monitor::pen_change`].
    pub pen_changes: Vec<(usize, u32)>,
}

impl Default for GrblOptions {
    fn default() -> Self {
        GrblOptions {
            timeout: Duration::from_secs(10),
            pen_up: vec!["M5".into()],
            poll: Duration::from_millis(250),
            hold_timeout: Duration::from_secs(10),
            rapid_mm_min: 1000.0,
            accel_mm_s2: 100.0,
            pen_changes: Vec::new(),
        }
    }
}

/// Grbl's machine state, from a status report (`<Idle|MPos:…>` in 1.1, `<Idle,MPos:…>` in 0.9).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GrblState {
    /// At rest, nothing to do.
    Idle,
    /// Moving (`Run`, also `Jog` and `Home`).
    Run,
    /// A feed hold; `complete` once the machine has come to rest (`Hold:0`, 0.9's `Queue`).
    Hold {
        /// Whether the deceleration is over.
        complete: bool,
    },
    /// In Alarm: G-code is locked out until `$X` or `$H`.
    Alarm,
    /// The safety door is open (`Door:N`).
    Door,
    /// Any other state (`Check`, `Sleep`, or one this version does not know).
    Other,
}

/// A parsed status report: the state and, when the report has them, the free planner blocks
/// (`Bf:`) and the position (`MPos:` or `WPos:`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrblStatus {
    /// The machine state.
    pub state: GrblState,
    /// Free planner blocks (`Bf:<blocks>,<bytes>`), if reported.
    pub free_blocks: Option<u32>,
    /// The position in machine or work coordinates (whichever `$10` asks for), if reported: it
    /// changes with every step, so a machine in Run whose position stays put has stopped moving.
    pub position: Option<[f64; 3]>,
}

/// Parses a status report line (`<…>`); `None` for any other line.
pub fn parse_status(line: &str) -> Option<GrblStatus> {
    let body = line.trim().strip_prefix('<')?.strip_suffix('>')?;
    let mut fields = body.split('|');
    let first = fields.next()?;
    let name = first.split(',').next().unwrap_or(first);
    let (word, sub) = name.split_once(':').unwrap_or((name, ""));
    let state = match word {
        "Idle" => GrblState::Idle,
        "Run" | "Jog" | "Home" => GrblState::Run,
        "Hold" => GrblState::Hold { complete: sub == "0" },
        "Queue" => GrblState::Hold { complete: true },
        "Alarm" => GrblState::Alarm,
        "Door" => GrblState::Door,
        _ => GrblState::Other,
    };
    let free_blocks = body
        .split('|')
        .find_map(|f| f.strip_prefix("Bf:"))
        .and_then(|b| b.split(',').next())
        .and_then(|b| b.trim().parse().ok());
    // 1.1 separates fields with `|`, 0.9 with `,` as well: the three numbers after the tag.
    let position = ["MPos:", "WPos:"].iter().find_map(|tag| {
        let at = body.find(tag)? + tag.len();
        let mut n = body[at..].split([',', '|']).map(|v| v.trim().parse::<f64>().ok());
        Some([n.next()??, n.next()??, n.next().flatten().unwrap_or(0.0)])
    });
    Some(GrblStatus { state, free_blocks, position })
}

/// Seconds each G-code line keeps the machine busy, by a simple model that errs long: the length of
/// its moves as [`crate::lang::gcode::Interpreter`] reads them (arcs as their chords, `Z` added) at
/// the line's feed (`G0` at `rapid_mm_min`), plus a stop and a start at `accel_mm_s2` per line, plus
/// `G4` dwells.
pub fn motion_seconds(lines: &[String], rapid_mm_min: f64, accel_mm_s2: f64) -> Vec<f64> {
    let rapid = rapid_mm_min.max(1.0) / 60.0;
    let accel = accel_mm_s2.max(1.0);
    let mut g = crate::lang::gcode::Interpreter::new(None);
    lines
        .iter()
        .map(|line| {
            let (mut d, mut dwell, mut rapid_move) = (0.0f64, 0.0f64, false);
            g.line(line, &mut |e| match e {
                GcodeEvent::Move { from, to, rapid, .. } => {
                    d += from.distance(to);
                    rapid_move |= rapid;
                }
                GcodeEvent::Z { from, to } if from.is_finite() => d += (to - from).abs(),
                GcodeEvent::Dwell(s) => dwell += s,
                _ => {}
            });
            if dwell > 0.0 {
                return dwell;
            }
            if d <= 0.0 {
                return 0.0;
            }
            let feed = g.state().feed.unwrap_or(0.0);
            let v = if rapid_move || feed <= 0.0 { rapid } else { feed / 60.0 };
            d / v + v / accel
        })
        .collect()
}

/// How a stream ended badly, and what it takes to leave the machine safe.
enum Stop {
    /// Still moving (or may be): feed hold, wait for rest, reset, pen up.
    HoldReset,
    /// Grbl stopped on its own (an alarm, a restart): pen up only.
    PenUp,
    /// The link itself failed: try the pen lift, expecting it to fail.
    LinkDown,
}

/// The host's side of a Grbl link: reads lines, remembers when Grbl last spoke and the last status.
struct Link<'a> {
    port: &'a mut dyn ReadWrite,
    pending: Vec<u8>,
    /// When Grbl last sent anything (a reply, a status report, a message).
    heard: Instant,
    /// The last status report, and how many there were.
    status: Option<GrblStatus>,
    reports: usize,
    /// Idle reports in a row.
    idle_reports: usize,
    polled: Option<Instant>,
    /// Since when the reports have said Run at one and the same position (`None`: moving, or not
    /// in Run, or no position reported).
    still_since: Option<Instant>,
}

impl<'a> Link<'a> {
    fn new(port: &'a mut dyn ReadWrite) -> Link<'a> {
        Link {
            port,
            pending: Vec::new(),
            heard: Instant::now(),
            status: None,
            reports: 0,
            idle_reports: 0,
            polled: None,
            still_since: None,
        }
    }

    fn write(&mut self, bytes: &[u8]) -> Result<()> {
        self.port
            .write_all(bytes)
            .and_then(|_| crate::device::transport::flush(self.port))
            .map_err(|e| Error::device(format!("writing to Grbl failed: {e}")))
    }

    /// Asks `?` when the last ask is `every` old (or there was none).
    fn poll(&mut self, every: Duration) -> Result<()> {
        if self.polled.is_none_or(|t| t.elapsed() >= every) {
            self.polled = Some(Instant::now());
            self.write(b"?")?;
        }
        Ok(())
    }

    /// The next line before `deadline`; a status report is recorded on the way.
    fn line(&mut self, deadline: Instant) -> Result<Option<String>> {
        let l = read_line(self.port, &mut self.pending, deadline)?;
        if let Some(l) = &l {
            self.heard = Instant::now();
            if let Some(s) = parse_status(l) {
                self.idle_reports = if s.state == GrblState::Idle { self.idle_reports + 1 } else { 0 };
                let still = s.state == GrblState::Run
                    && s.position.is_some()
                    && self.status.is_some_and(|p| p.state == GrblState::Run && p.position == s.position);
                self.still_since = if still { self.still_since.or(Some(Instant::now())) } else { None };
                self.status = Some(s);
                self.reports += 1;
            }
        }
        Ok(l)
    }

    fn state(&self) -> Option<GrblState> {
        self.status.map(|s| s.state)
    }

    /// Whether the last report says the machine has nothing left to do: idle with an empty planner
    /// (or, without `Bf:`, idle twice in a row).
    fn at_rest(&self) -> bool {
        self.state() == Some(GrblState::Idle)
            && match self.status.and_then(|s| s.free_blocks) {
                Some(free) => free as usize >= GRBL_PLANNER - 1,
                None => self.idle_reports >= 2,
            }
    }

    fn wait_banner(&mut self, timeout: Duration) -> Result<()> {
        let deadline = Instant::now() + timeout;
        loop {
            match self.line(deadline)? {
                Some(l) if l.starts_with("Grbl") => {
                    self.status = None;
                    self.idle_reports = 0;
                    return Ok(());
                }
                Some(_) => continue,
                None => {
                    return Err(Error::device(format!(
                        "no Grbl banner within {:.0} s: is it a Grbl board, at the right baud rate?",
                        timeout.as_secs_f64()
                    )))
                }
            }
        }
    }

    /// Asks for a status report and waits up to `timeout` for one (`None`: Grbl does not answer `?`).
    fn query(&mut self, timeout: Duration) -> Result<Option<GrblStatus>> {
        self.polled = None;
        self.poll(Duration::ZERO)?;
        let deadline = Instant::now() + timeout;
        while let Some(l) = self.line(deadline)? {
            if let Some(s) = parse_status(&l) {
                return Ok(Some(s));
            }
        }
        Ok(None)
    }

    /// Sends lines one at a time, each waiting for its reply; whether every one was acknowledged.
    fn send_and_wait(&mut self, lines: &[String], timeout: Duration) -> bool {
        for l in lines {
            if self.write(format!("{l}\n").as_bytes()).is_err() {
                return false;
            }
            let deadline = Instant::now() + timeout;
            loop {
                match self.line(deadline) {
                    Ok(Some(r)) if r == "ok" => break,
                    Ok(Some(r)) if r.starts_with("error") => return false,
                    Ok(Some(_)) => {}
                    _ => return false,
                }
            }
        }
        true
    }

    /// Sends one system command and waits for its end: `Ok(Ok(replies))` on `ok` (with the lines
    /// before it, such as `$$`'s settings), `Ok(Err(reply))` on an `error:N` or `ALARM:N`.
    fn command(&mut self, line: &str, timeout: Duration) -> Result<std::result::Result<Vec<String>, String>> {
        self.write(format!("{line}\n").as_bytes())?;
        let deadline = Instant::now() + timeout;
        let mut replies = Vec::new();
        loop {
            match self.line(deadline)? {
                Some(r) if r == "ok" => return Ok(Ok(replies)),
                Some(r) if r.starts_with("error") || r.starts_with("ALARM:") => return Ok(Err(r)),
                Some(r) => replies.push(r),
                None => {
                    return Err(Error::device(format!(
                        "Grbl did not finish `{line}` within {:.0} s",
                        timeout.as_secs_f64()
                    )))
                }
            }
        }
    }

    /// After a feed hold: polls until the machine is at rest (`Hold:0`, or idle twice, or stopped by
    /// an alarm), at most `limit`. Whether it came to rest.
    fn wait_rest(&mut self, limit: Duration) -> Result<bool> {
        let until = Instant::now() + limit;
        self.polled = None;
        self.idle_reports = 0;
        loop {
            self.poll(Duration::from_millis(50))?;
            if let Some(l) = self.line(Instant::now() + Duration::from_millis(50))? {
                if parse_status(&l).is_some() {
                    match self.state() {
                        Some(GrblState::Hold { complete: true } | GrblState::Alarm) => return Ok(true),
                        Some(GrblState::Idle) if self.idle_reports >= 2 => return Ok(true),
                        _ => {}
                    }
                }
            }
            if Instant::now() >= until {
                return Ok(false);
            }
        }
    }

    /// Leaves the machine safe after `e`, as `how` says, and returns the error with what became of
    /// the pen.
    fn stop(&mut self, mut e: Error, how: Stop, opts: &GrblOptions) -> Error {
        let interrupted = e.kind == ErrorKind::Interrupted;
        let outcome: std::result::Result<(), String> = match how {
            Stop::HoldReset => {
                // Hold, wait until the machine is at rest (a reset in motion is ALARM:3), reset
                // (discarding what is buffered and planned; Grbl keeps its position after a
                // completed hold), lift the pen.
                let rested = self.write(b"!").and_then(|_| self.wait_rest(opts.hold_timeout));
                match rested {
                    Err(_) => Err("the pen lift could not be sent: the link is down".into()),
                    Ok(rested) => {
                        let reset =
                            self.write(&[0x18]).and_then(|_| self.wait_banner(Duration::from_secs(3)));
                        match (reset, rested) {
                            (Err(_), _) => Err("Grbl did not come back from the reset: check the pen".into()),
                            (Ok(()), rested) => {
                                let up = self.send_and_wait(&opts.pen_up, Duration::from_secs(3));
                                match (up, rested) {
                                    (true, true) => Ok(()),
                                    (true, false) => Err(format!(
                                        "the pen is up, but the machine did not come to rest within {:.0} s of the hold and was reset anyway: it may be in Alarm (`--resume` unlocks it)",
                                        opts.hold_timeout.as_secs_f64()
                                    )),
                                    (false, _) => Err(
                                        "Grbl refused the pen lift (in Alarm?): lift the pen by hand; `--resume` unlocks it".into(),
                                    ),
                                }
                            }
                        }
                    }
                }
            }
            Stop::PenUp => {
                if self.send_and_wait(&opts.pen_up, Duration::from_secs(3)) {
                    Ok(())
                } else {
                    Err("Grbl did not take the pen lift (in Alarm it refuses G-code): check the pen".into())
                }
            }
            Stop::LinkDown => {
                if self.send_and_wait(&opts.pen_up, Duration::from_secs(1)) {
                    Ok(())
                } else {
                    Err("the pen lift could not be sent: the link is down".into())
                }
            }
        };
        match (interrupted, outcome) {
            (true, Ok(())) => e,
            (true, Err(why)) => Error::device(format!("{}; {why}", e.message)),
            (false, Ok(())) => {
                e.message.push_str("; the pen is up");
                e
            }
            (false, Err(why)) => {
                e.message.push_str(&format!("; {why}"));
                e
            }
        }
    }
}

/// Streams G-code `units` to Grbl (from [`crate::device::PlotJob::from_unit`]: `preamble` of them replay the
/// state, the rest start at job unit `first`).
///
/// Waits for the banner (opening the port resets many boards; one that stays silent gets a soft
/// reset) and asks the machine's state: a resumed job (`first > 0` or a preamble) in Alarm — after
/// a reset in motion Grbl cannot vouch for its position — homes a machine with homing (`$22=1`,
/// read with `$$`) with `$H` and unlocks one without with `$X`; the preamble then moves to where the
/// job stopped. A new job in Alarm stops with what to do. Then it sends by character counting, asking `?` every [`GrblOptions::poll`] while lines are in
/// flight: a status report is a sign of life, so a long move (Grbl answers nothing while its planner
/// is full, and `M3`/`M5`/`G4` only once the motion before them is done) never looks like a dead
/// link, and Grbl idle with lines unanswered for longer than the motion it holds is a stall. At the
/// end it waits until the machine is idle.
///
/// An `error:N` or `ALARM:N` stops the stream with the line and what the code means; a banner in
/// mid-stream (the board restarted) stops it too. Every way out leaves the machine safe where the
/// link allows: while it may be moving, feed hold, wait for `Hold:0`, reset, pen up; after an alarm
/// or a restart, pen up; the error says what became of the pen.
pub fn stream_grbl_units(
    port: &mut dyn ReadWrite,
    units: &[Vec<u8>],
    preamble: usize,
    first: usize,
    opts: &GrblOptions,
    monitor: &mut dyn Monitor,
) -> Result<GrblReport> {
    let lines: Vec<String> = units
        .iter()
        .map(|u| String::from_utf8_lossy(u).trim().to_string())
        .filter(|l| !l.is_empty())
        .collect();
    let mut link = Link::new(port);
    let mut rep = GrblReport::default();
    connect(&mut link, opts, first > 0 || preamble > 0, &mut rep)?;
    match stream_lines(&mut link, &lines, preamble, first, opts, monitor, &mut rep) {
        Ok(()) => {
            monitor.confirmed(first + lines.len().saturating_sub(preamble));
            Ok(rep)
        }
        Err((e, how)) => Err(link.stop(e, how, opts)),
    }
}

/// The banner, then the machine's state; an Alarm is unlocked when `resuming`, refused otherwise.
fn connect(link: &mut Link, opts: &GrblOptions, resuming: bool, rep: &mut GrblReport) -> Result<()> {
    // Opening the port resets most boards, which then print the banner; one that does not reset is
    // asked with a soft reset (harmless while idle).
    if link.wait_banner(opts.timeout.min(Duration::from_secs(2))).is_err() {
        link.write(&[0x18])?;
        link.wait_banner(opts.timeout)?;
    }
    let Some(status) = link.query(Duration::from_secs(2))? else {
        rep.notes.push("Grbl does not answer status requests (`?`): long moves are timed by estimate".into());
        return Ok(());
    };
    if status.state != GrblState::Alarm {
        return Ok(());
    }
    if !resuming {
        return Err(Error::device(
            "Grbl is in Alarm: home it with $H (or, after checking the machine, unlock it with $X), then plot again",
        ));
    }
    // A resume after a stop that left the machine in Alarm (a reset in motion, ALARM:3, after
    // which Grbl cannot vouch for its position). A machine with homing ($22=1) is homed, which
    // finds its position again; one without has nothing to home against and is unlocked. Then the
    // resume preamble lifts the pen and moves to where the job stopped.
    let homing = match link.command("$$", Duration::from_secs(3))? {
        Ok(settings) => settings.iter().any(|l| l.trim().starts_with("$22=1")),
        Err(_) => false,
    };
    if homing {
        return match link.command("$H", HOMING_TIMEOUT)? {
            Ok(_) => {
                rep.notes
                    .push("Grbl was in Alarm (reset while moving?); homed it with $H before resuming".into());
                Ok(())
            }
            Err(reply) => {
                let why = reply
                    .strip_prefix("ALARM:")
                    .and_then(|c| c.trim().parse().ok())
                    .map_or_else(|| reply.clone(), |c| format!("{reply}, {}", grbl_alarm(c)));
                Err(Error::device(format!(
                    "Grbl is in Alarm and homing ($H) failed ({why}): check the limit switches and the path to them, then plot again with --resume"
                )))
            }
        };
    }
    if !link.send_and_wait(&["$X".to_string()], Duration::from_secs(3)) {
        return Err(Error::device(
            "Grbl is in Alarm and did not unlock with $X: home it with $H, then plot again with --resume",
        ));
    }
    rep.notes.push(
        "Grbl was in Alarm (reset while moving?); unlocked it with $X — if the machine was moved by hand since, home it and plot afresh"
            .into(),
    );
    Ok(())
}

/// How long a homing cycle may take: Grbl seeks up to 1.5 × each axis's travel at its seek rate
/// (a 400 mm axis at 500 mm/min is 72 s), then locates the switch slowly.
const HOMING_TIMEOUT: Duration = Duration::from_secs(120);

type Failure = (Error, Stop);

/// Garbled replies taken as line noise before the link is given up as wrong (a baud rate).
const MAX_GARBLED: usize = 16;

/// An `ok` with one of its two bytes damaged on the line (a flipped bit): still the reply Grbl
/// sends to every line, so it frees the line's buffer space. Anything else garbled confirms nothing.
fn damaged_ok(r: &str) -> bool {
    let b = r.as_bytes();
    b.len() == 2 && (b[0] == b'o') != (b[1] == b'k')
}

fn stream_lines(
    link: &mut Link,
    lines: &[String],
    preamble: usize,
    first: usize,
    opts: &GrblOptions,
    monitor: &mut dyn Monitor,
    rep: &mut GrblReport,
) -> std::result::Result<(), Failure> {
    let total: usize = lines.iter().map(|l| l.len() + 1).sum();
    let link_down = |e: Error| (e, Stop::LinkDown);
    let in_flight = GRBL_PLANNER + GRBL_SEGMENTS;
    let confirmed = |acked: usize| first + acked.saturating_sub(in_flight).saturating_sub(preamble);
    // Motion time up to each line: what Grbl holds is the lines sent minus those certainly done.
    let mut ends = vec![0.0f64];
    for s in motion_seconds(lines, opts.rapid_mm_min, opts.accel_mm_s2) {
        ends.push(ends[ends.len() - 1] + s);
    }
    let mut inflight: VecDeque<(usize, usize)> = VecDeque::new(); // (line index, bytes)
    let mut used = 0usize;
    let mut next = 0usize;
    let mut acked_at = Instant::now();
    let mut holding = false;
    // The pen changes ahead, as indices into `lines` (past the preamble), in order.
    let mut changes: VecDeque<(usize, u32)> =
        crate::device::job::pen_changes_in_stream(&opts.pen_changes, first, preamble, lines.len()).into();
    loop {
        let change_next = changes.front().filter(|c| c.0 == next).map(|c| c.1);
        if let Some(pen) = change_next {
            // Every line before the change answered: the `G4 P0` before it is answered only
            // once the moves are done (Grbl's dwell synchronises first), so the pen is up and
            // parked — no status report needs to say so.
            if inflight.is_empty() {
                monitor.confirmed(first + next.saturating_sub(preamble));
                if !monitor.pen_change(pen) {
                    return Err((
                        Error::interrupted(format!("stopped at the change to pen {pen}")),
                        Stop::PenUp,
                    ));
                }
                changes.pop_front();
                acked_at = Instant::now();
                continue;
            }
        }
        let given = Duration::from_secs_f64(ends[next] - ends[rep.lines.saturating_sub(in_flight)]);
        if next >= lines.len() && inflight.is_empty() && (link.reports == 0 || link.at_rest()) {
            return Ok(());
        }
        if monitor.cancelled() {
            return Err((Error::interrupted("stopped by Ctrl-C"), Stop::HoldReset));
        }
        if !holding && !inflight.is_empty() && acked_at.elapsed() > opts.timeout + given {
            // Status reports are signs of life, not answers: a Grbl that reports (even a
            // moving position) but answers no line for longer than the motion it holds
            // has lost the lines.
            let line = inflight.front().map(|(i, _)| lines[*i].clone()).unwrap_or_default();
            let state = if link.state() == Some(GrblState::Idle) { "is idle but " } else { "" };
            return Err((
                Error::device(format!(
                    "Grbl {state}has not answered line `{line}` for {:.0} s, longer than the motion it holds: check the machine, then plot again with --resume",
                    acked_at.elapsed().as_secs_f64()
                )),
                Stop::HoldReset,
            ));
        }
        let hold = monitor.hold();
        if hold != holding {
            link.write(if hold { b"!" } else { b"~" }).map_err(link_down)?;
            holding = hold;
            // A hold answers nothing: the wait for the next `ok` starts again after it.
            acked_at = Instant::now();
        }
        // The line and its newline must fit in the buffer, one byte kept spare: ≤ 127 bytes in flight.
        let mut batch = Vec::new();
        while !holding
            && next < lines.len()
            && used + lines[next].len() < GRBL_RX - 1
            && changes.front().is_none_or(|c| c.0 != next)
        {
            let n = lines[next].len() + 1;
            batch.extend_from_slice(lines[next].as_bytes());
            batch.push(b'\n');
            used += n;
            rep.bytes += n;
            inflight.push_back((next, n));
            next += 1;
        }
        if !batch.is_empty() {
            link.write(&batch).map_err(link_down)?;
        }
        if link.reports > 0
            && (!inflight.is_empty() || next >= lines.len() || holding || change_next.is_some())
        {
            link.poll(opts.poll).map_err(link_down)?;
        }
        let r = link.line(Instant::now() + Duration::from_millis(50)).map_err(link_down)?;
        match r {
            Some(r) if r.starts_with("error:") => {
                let code: u32 = r[6..].trim().parse().unwrap_or(0);
                let line = inflight.front().map(|(i, _)| lines[*i].clone()).unwrap_or_default();
                monitor.confirmed(confirmed(rep.lines));
                let e = if code == 9 {
                    Error::device(format!(
                        "Grbl is in Alarm and refused line `{line}` (error 9): check the machine, then plot again with --resume (it homes the machine with $H where homing is on, else unlocks it with $X)"
                    ))
                } else {
                    Error::device(format!(
                        "Grbl refused line `{line}`: error {code} ({}); fix it, then plot again with --resume",
                        grbl_error(code)
                    ))
                };
                return Err((e, Stop::HoldReset));
            }
            Some(r) if r.starts_with("ALARM:") => {
                let code: u32 = r[6..].trim().parse().unwrap_or(0);
                // The oldest line not acknowledged is the one Grbl was taking: for a soft limit
                // (ALARM:2) the line whose target is outside the travel.
                let at = inflight.front().map_or(String::new(), |(i, _)| format!(" at line `{}`", lines[*i]));
                let what = if code == 2 {
                    // Grbl's travel runs from home toward negative machine coordinates.
                    "the drawing reaches outside the machine's travel ($130/$131 from home, toward negative coordinates): set a work origin at the paper's corner (e.g. `G10 L20 P1 X0 Y0` there) or fix the travel settings, then plot again with --resume"
                } else {
                    "the machine stopped; check it, then plot again with --resume (it homes the machine with $H where homing is on, else unlocks it with $X)"
                };
                return Err((
                    Error::device(format!("Grbl raised {r} ({}){at}: {what}", grbl_alarm(code))),
                    Stop::PenUp,
                ));
            }
            Some(r) if r.starts_with("Grbl") => {
                return Err((
                    Error::device(
                        "Grbl restarted in mid-plot (a reset or a power cycle): check the pen, then plot again with --resume",
                    ),
                    Stop::PenUp,
                ));
            }
            Some(r) if r.starts_with('<') => {
                if link.state() == Some(GrblState::Alarm) {
                    return Err((
                        Error::device(
                            "Grbl went into Alarm: the machine stopped; check it, then plot again with --resume (it homes the machine with $H where homing is on, else unlocks it with $X)",
                        ),
                        Stop::PenUp,
                    ));
                }
                // A stepper that stopped in mid-move (a firmware fault, a driver that lost its
                // enable): Run, answering, and never a step, for longer than any move takes to
                // show one (a position changes with every step; dwells and holds are not Run).
                if let Some(still) = link.still_since.map(|t| t.elapsed()).filter(|t| *t > opts.timeout) {
                    return Err((
                        Error::device(format!(
                            "Grbl says Run but has not moved for {:.0} s: its motion stopped (a firmware or driver fault): check the machine, then plot again with --resume",
                            still.as_secs_f64()
                        )),
                        Stop::HoldReset,
                    ));
                }
            }
            Some(r) if r.starts_with('[') || r.starts_with('$') || r.is_empty() => {}
            Some(r) if r != "ok" && !damaged_ok(&r) => {
                // Neither ok nor error:N: garbled on the way. It confirms nothing (only a reply
                // the protocol defines does); a few are line noise, many a wrong baud rate.
                rep.garbled += 1;
                if rep.garbled > MAX_GARBLED {
                    monitor.confirmed(confirmed(rep.lines));
                    return Err((
                        Error::device(format!(
                            "Grbl's replies are garbled ({} lines that are neither `ok` nor `error:N`): check the baud rate and the cable, then plot again with --resume",
                            rep.garbled
                        )),
                        Stop::HoldReset,
                    ));
                }
            }
            Some(r) => {
                if r != "ok" {
                    rep.garbled += 1;
                }
                if let Some((_, n)) = inflight.pop_front() {
                    used -= n;
                    rep.lines += 1;
                    monitor.progress(rep.bytes - used, total);
                    monitor.confirmed(confirmed(rep.lines));
                    acked_at = Instant::now();
                    // The status from before this line is stale: ask again before calling it done.
                    link.idle_reports = 0;
                    link.status = link.status.map(|s| GrblStatus { state: GrblState::Run, ..s });
                }
            }
            None => {
                let silent = link.heard.elapsed();
                // Without status reports, silence is normal for as long as the motion Grbl holds.
                let limit = if link.reports > 0 { opts.timeout } else { opts.timeout + given };
                if silent > limit && (link.reports > 0 || !holding) {
                    return Err((
                        Error::device(format!(
                            "Grbl stopped answering for {:.0} s (no reply, no status report)",
                            silent.as_secs_f64()
                        )),
                        Stop::HoldReset,
                    ));
                }
            }
        }
    }
}

/// Streams a whole G-code text to Grbl (no resume), calling `progress(acknowledged bytes, total)`.
pub fn stream_grbl(
    port: &mut dyn ReadWrite,
    text: &str,
    timeout: Duration,
    progress: impl FnMut(usize, usize),
) -> Result<GrblReport> {
    let job = crate::device::PlotJob::gcode(text, None);
    let opts = GrblOptions { timeout, ..GrblOptions::default() };
    stream_grbl_units(port, &job.units, 0, 0, &opts, &mut crate::device::control::OnProgress(progress))
}

/// Grbl 1.1 as a [`crate::device::Protocol`]: [`stream_grbl_units`] and [`GrblSim`].
#[derive(Clone, Copy, Debug)]
pub struct Grbl;

impl crate::device::Protocol for Grbl {
    fn name(&self) -> &'static str {
        "Grbl"
    }

    fn stream(
        &self,
        port: &mut dyn ReadWrite,
        units: &[Vec<u8>],
        preamble: usize,
        start: usize,
        setup: &crate::device::StreamSetup<'_>,
        monitor: &mut dyn Monitor,
    ) -> Result<crate::device::Streamed> {
        let pen_up = setup.profile.gcode.as_ref().map(|d| d.pen_up.clone()).unwrap_or_default();
        let o = GrblOptions { pen_up, pen_changes: setup.pen_changes.to_vec(), ..Default::default() };
        let r = stream_grbl_units(port, units, preamble, start, &o, monitor)?;
        Ok(crate::device::Streamed {
            summary: format!("{} lines", r.lines),
            notes: r.notes.iter().map(|n| format!("note: {n}")).collect(),
        })
    }

    fn simulate(
        &self,
        mut port: &mut dyn ReadWrite,
        setup: &crate::device::SimSetup<'_>,
        stop: &dyn Fn() -> bool,
    ) -> Result<crate::device::Drawn> {
        // Grbl 1.1h on its own clock, `speedup` times faster than real time, the line at the
        // session's baud rate (`rate` is its bytes a second, sped up).
        let baud = (setup.rate * 10.0 / setup.speedup).round().clamp(300.0, 4e6) as u32;
        let r = GrblSim { baud, ..GrblSim::of(setup.profile, setup.speedup) }.run(&mut port, stop);
        let note = format!(
            "the simulated Grbl 1.1h took {:.3} s on its clock from the first move to rest ({} planner blocks, {} lines executed{}{})",
            r.job_s,
            r.blocks,
            r.executed.len(),
            if r.errors > 0 { format!(", {} lines refused with error:N", r.errors) } else { String::new() },
            if r.resets > 0 { format!(", {} resets", r.resets) } else { String::new() }
        );
        Ok(crate::device::Drawn {
            bytes: crate::device::protocol::lines_bytes(&r.executed),
            overflowed: r.overflowed,
            note: Some(note),
        })
    }
}
