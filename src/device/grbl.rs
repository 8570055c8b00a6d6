//! Grbl streaming by character counting, and a simulated Grbl controller.
//!
//! Grbl answers every line with `ok` or `error:N` once it has taken the line out of its 128-byte
//! receive buffer into its planner; `ALARM:N`, `[MSG:…]`, `<…>` status reports and the banner are
//! pushed messages, not replies. The streamer keeps the byte count of every unanswered line (with its
//! `\n`) and sends the next line only while the total stays within the buffer, so the buffer never
//! overflows and the link stays busy. An `ok` means planned, not drawn: the planner holds up to
//! [`GRBL_PLANNER`] lines, so a line is certainly drawn once that many later lines are acknowledged,
//! and that is what the checkpoint records.
//!
//! Real-time bytes bypass the buffer: `!` holds the motion (sent while the monitor holds), `~`
//! resumes it, 0x18 resets (discarding buffer and planner; after a hold Grbl keeps its position).
//! Ctrl-C holds, resets, waits for the banner and lifts the pen.

use super::control::Monitor;
use super::sim::Faults;
use super::stream::ReadWrite;
use crate::error::{Error, ErrorKind, Result};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// Grbl's receive buffer.
pub const GRBL_RX: usize = 128;
/// Lines Grbl's planner holds after acknowledging them (Grbl 1.1 on an ATmega328p: 16 blocks).
pub const GRBL_PLANNER: usize = 16;

/// What a Grbl stream reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GrblReport {
    /// Lines sent and acknowledged.
    pub lines: usize,
    /// Bytes sent.
    pub bytes: usize,
    /// Replies that did not parse (taken as a corrupted `ok`).
    pub garbled: usize,
}

/// The meaning of Grbl 1.1 error codes (the common ones).
pub fn grbl_error(code: u32) -> &'static str {
    match code {
        1 => "G-code words consist of a letter and a value; letter was not found",
        2 => "numeric value format is not valid or missing an expected value",
        3 => "Grbl '$' system command was not recognised or supported",
        9 => "G-code locked out during alarm or jog state",
        15 => "jog target exceeds machine travel",
        20 => "unsupported or invalid g-code command found in block",
        22 => "feed rate has not yet been set or is undefined",
        33 => "motion command target is invalid",
        _ => "see the Grbl error table",
    }
}

/// The meaning of Grbl 1.1 alarm codes.
pub fn grbl_alarm(code: u32) -> &'static str {
    match code {
        1 => "hard limit triggered",
        2 => "soft limit: the motion target exceeds machine travel",
        3 => "reset while in motion: the position may be lost, re-home",
        4 => "probe fail",
        5 => "probe fail",
        6 => "homing fail: reset during the homing cycle",
        7 => "homing fail: safety door opened during homing",
        8 => "homing fail: pull-off travel failed to clear the limit switch",
        9 => "homing fail: could not find the limit switch",
        _ => "see the Grbl alarm table",
    }
}

/// Streaming settings for Grbl.
#[derive(Clone, Debug)]
pub struct GrblOptions {
    /// How long Grbl may stay silent (no banner, no reply) before the link is given up.
    pub timeout: Duration,
    /// The dialect's pen-up lines, sent after a stop.
    pub pen_up: Vec<String>,
}

impl Default for GrblOptions {
    fn default() -> Self {
        GrblOptions { timeout: Duration::from_secs(10), pen_up: vec!["M5".into()] }
    }
}

fn read_line(port: &mut dyn ReadWrite, pending: &mut Vec<u8>, deadline: Instant) -> Result<Option<String>> {
    super::stream::read_protocol_line(port, pending, deadline, "Grbl")
}

fn wait_banner(port: &mut dyn ReadWrite, pending: &mut Vec<u8>, timeout: Duration) -> Result<()> {
    let deadline = Instant::now() + timeout;
    loop {
        match read_line(port, pending, deadline)? {
            Some(l) if l.starts_with("Grbl") => return Ok(()),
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

/// Sends lines one at a time, each waiting for its reply (set-up and the pen lift after a stop).
fn send_and_wait(port: &mut dyn ReadWrite, pending: &mut Vec<u8>, lines: &[String], timeout: Duration) {
    for l in lines {
        if port.write_all(format!("{l}\n").as_bytes()).is_err() {
            return;
        }
        let _ = port.flush();
        let deadline = Instant::now() + timeout;
        while let Ok(Some(r)) = read_line(port, pending, deadline) {
            if r == "ok" || r.starts_with("error") {
                break;
            }
        }
    }
}

/// Streams G-code `units` to Grbl (from [`super::PlotJob::from_unit`]: `preamble` of them replay the
/// state, the rest start at job unit `first`): waits for the banner (opening the port resets many
/// boards; one that stays silent gets a soft reset), then sends by character counting. An `error:N` or `ALARM:N` stops the stream with the
/// line and what the code means; a banner in mid-stream (the board restarted) stops it too.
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
    let total: usize = lines.iter().map(|l| l.len() + 1).sum();
    let mut pending = Vec::new();
    // Opening the port resets most boards, which then print the banner; one that does not reset is
    // asked with a soft reset (harmless while idle).
    if wait_banner(port, &mut pending, opts.timeout.min(Duration::from_secs(2))).is_err() {
        let _ = port.write_all(&[0x18]);
        let _ = port.flush();
        wait_banner(port, &mut pending, opts.timeout)?;
    }
    let confirmed = |acked: usize| first + acked.saturating_sub(GRBL_PLANNER).saturating_sub(preamble);
    let mut inflight: VecDeque<(usize, usize)> = VecDeque::new(); // (line index, bytes)
    let mut used = 0usize;
    let mut next = 0usize;
    let mut rep = GrblReport::default();
    let mut last_reply = Instant::now();
    let mut holding = false;
    let result: Result<()> = loop {
        if next >= lines.len() && inflight.is_empty() {
            break Ok(());
        }
        if monitor.cancelled() {
            break Err(Error::interrupted("stopped by Ctrl-C"));
        }
        let hold = monitor.hold();
        if hold != holding {
            let _ = port.write_all(if hold { b"!" } else { b"~" });
            let _ = port.flush();
            holding = hold;
        }
        // The line and its newline must fit in the buffer, one byte kept spare: ≤ 127 bytes in flight.
        while !holding && next < lines.len() && used + lines[next].len() < GRBL_RX - 1 {
            let l = format!("{}\n", lines[next]);
            if let Err(e) = port.write_all(l.as_bytes()) {
                return Err(Error::device(format!("writing to Grbl failed: {e}")));
            }
            used += l.len();
            rep.bytes += l.len();
            inflight.push_back((next, l.len()));
            next += 1;
        }
        let _ = port.flush();
        let r = read_line(port, &mut pending, Instant::now() + Duration::from_millis(50))?;
        match r {
            Some(r) if r.starts_with("error:") => {
                let code: u32 = r[6..].trim().parse().unwrap_or(0);
                let line = inflight.front().map(|(i, _)| lines[*i].clone()).unwrap_or_default();
                monitor.confirmed(confirmed(rep.lines));
                break Err(Error::device(format!(
                    "Grbl refused line `{line}`: error {code} ({}); fix it, then plot again with --resume",
                    grbl_error(code)
                )));
            }
            Some(r) if r.starts_with("ALARM:") => {
                let code: u32 = r[6..].trim().parse().unwrap_or(0);
                return Err(Error::device(format!(
                    "Grbl raised {r} ({}): the machine stopped; clear it with $X after checking, then plot again with --resume",
                    grbl_alarm(code)
                )));
            }
            Some(r) if r.starts_with("Grbl") => {
                return Err(Error::device(
                    "Grbl restarted in mid-plot (a reset or a power cycle): check the pen, then plot again with --resume",
                ));
            }
            Some(r) if r.starts_with('<') || r.starts_with('[') || r.starts_with('$') || r.is_empty() => {}
            Some(r) => {
                // `ok`, or a reply garbled on the way (Grbl's only replies are ok and error:N).
                if r != "ok" {
                    rep.garbled += 1;
                }
                if let Some((_, n)) = inflight.pop_front() {
                    used -= n;
                    rep.lines += 1;
                    monitor.progress(rep.bytes - used, total);
                    monitor.confirmed(confirmed(rep.lines));
                }
                last_reply = Instant::now();
            }
            None => {
                if !holding && last_reply.elapsed() > opts.timeout {
                    return Err(Error::device(format!(
                        "Grbl stopped answering for {:.0} s",
                        opts.timeout.as_secs_f64()
                    )));
                }
            }
        }
    };
    match result {
        Ok(()) => {
            monitor.confirmed(first + lines.len().saturating_sub(preamble));
            Ok(rep)
        }
        Err(e) if e.kind == ErrorKind::Interrupted || e.message.starts_with("Grbl refused") => {
            // Hold, reset (Grbl keeps its position after a hold; the reset discards the lines
            // behind a refused one, which would otherwise run on), lift the pen.
            let _ = port.write_all(b"!");
            let _ = port.flush();
            std::thread::sleep(Duration::from_millis(200));
            let _ = port.write_all(&[0x18]);
            let _ = port.flush();
            if wait_banner(port, &mut pending, Duration::from_secs(3)).is_ok() {
                send_and_wait(port, &mut pending, &opts.pen_up, Duration::from_secs(2));
            }
            Err(e)
        }
        Err(e) => {
            send_and_wait(port, &mut pending, &opts.pen_up, Duration::from_secs(2));
            Err(e)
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
    let job = super::PlotJob::gcode(text, None);
    let opts = GrblOptions { timeout, ..GrblOptions::default() };
    stream_grbl_units(port, &job.units, 0, 0, &opts, &mut super::control::OnProgress(progress))
}

/// A simulated Grbl controller: banner on start, a 128-byte receive buffer, a planner of
/// [`GRBL_PLANNER`] lines (a line is acknowledged `ok` when it moves into the planner), lines executed
/// at `rate` bytes per second, real-time hold/resume/reset, overflow recorded, faults injected.
pub struct GrblSim {
    /// Bytes per second.
    pub rate: f64,
    /// Faults to inject (positions in bytes received). An RS-232 error here is an `error:20` reply
    /// for the line (not executed).
    pub faults: Faults,
}

/// What the Grbl simulator saw.
#[derive(Clone, Debug, Default)]
pub struct GrblSimReport {
    /// The executed lines, in order.
    pub executed: Vec<String>,
    /// Whether the receive buffer overflowed.
    pub overflowed: bool,
    /// Resets received.
    pub resets: usize,
    /// Holds received.
    pub holds: usize,
}

impl GrblSim {
    /// A fault-free controller executing `rate` bytes per second.
    pub fn new(rate: f64) -> GrblSim {
        GrblSim { rate, faults: Faults::default() }
    }

    /// Serves `port` until `stop()` and nothing is left, or the link closes.
    pub fn run(&self, port: &mut (impl Read + Write), stop: impl Fn() -> bool) -> GrblSimReport {
        const BANNER: &[u8] = b"\r\nGrbl 1.1h ['$' for help]\r\n";
        let f = &self.faults;
        let mut rng = crate::fractal::Rng(f.seed ^ 0x6B1);
        let mut rep = GrblSimReport::default();
        let _ = port.write_all(BANNER);
        let mut rx: VecDeque<u8> = VecDeque::new();
        let mut planner: VecDeque<String> = VecDeque::new();
        let mut inbuf = [0u8; 1024];
        let mut credit = 0.0f64;
        let mut last = Instant::now();
        let mut held = false;
        let mut received = 0usize;
        let mut stalled_until: Option<Instant> = None;
        let (mut error_done, mut power_done) = (false, false);
        let mut stalls = f.stall_at.clone();
        let mut refuse_next = false;
        let mut refused_at: Option<Instant> = None;
        loop {
            let Some(n) = super::sim::read_some(port, &mut inbuf) else {
                // The link is gone: the machine finishes what it planned.
                rep.executed.extend(planner.drain(..));
                break;
            };
            let mut out = Vec::new();
            let mut unplug = false;
            for &b in &inbuf[..n] {
                received += 1;
                if f.unplug_at.is_some_and(|u| received >= u) {
                    unplug = true;
                    break;
                }
                if !power_done && f.power_cycle_at.is_some_and(|p| received >= p) {
                    power_done = true;
                    rx.clear();
                    planner.clear();
                    held = false;
                    super::sim::power_off(port, f.off_ms);
                    out.extend_from_slice(BANNER);
                    last = Instant::now();
                    break;
                }
                if !error_done && f.error_at.is_some_and(|e| received >= e) {
                    error_done = true;
                    refuse_next = true;
                }
                if let Some(k) = stalls.iter().position(|&s| received >= s) {
                    stalls.remove(k);
                    stalled_until = Some(Instant::now() + Duration::from_millis(f.stall_ms));
                }
                match b {
                    b'?' => out.extend_from_slice(
                        format!(
                            "<{}|MPos:0,0,0|Bf:{},{}>\r\n",
                            if held { "Hold:0" } else { "Run" },
                            16 - planner.len().min(16),
                            GRBL_RX - rx.len()
                        )
                        .as_bytes(),
                    ),
                    b'!' => {
                        held = true;
                        rep.holds += 1;
                    }
                    b'~' => held = false,
                    0x18 => {
                        rx.clear();
                        planner.clear();
                        held = false;
                        rep.resets += 1;
                        out.extend_from_slice(BANNER);
                    }
                    _ => {
                        if rx.len() >= GRBL_RX {
                            rep.overflowed = true;
                            continue;
                        }
                        rx.push_back(b);
                    }
                }
            }
            // Lines move from the receive buffer into the planner (acknowledged) while it has room.
            // After a refused line the parser waits a little before the next: a real machine is
            // still drawing its planned lines long after the host has heard the error and reset it,
            // which a simulator running many times faster than real time would otherwise not be.
            let pausing = refused_at.is_some_and(|t| t.elapsed() < Duration::from_millis(200));
            while planner.len() < GRBL_PLANNER && !pausing {
                let Some(end) = rx.iter().position(|&c| c == b'\n') else { break };
                let line: Vec<u8> = rx.drain(..=end).collect();
                let text = String::from_utf8_lossy(&line[..line.len() - 1]).trim().to_string();
                if refuse_next {
                    refuse_next = false;
                    refused_at = Some(Instant::now());
                    out.extend_from_slice(b"error:20\r\n");
                    break;
                }
                planner.push_back(text);
                let mut ok = b"ok\r\n".to_vec();
                if f.corrupt_every > 0 && (rng.next_f64() * f.corrupt_every as f64) < 1.0 {
                    ok[1] = b'#';
                }
                out.extend_from_slice(&ok);
            }
            if unplug {
                // The machine finishes what it planned; the host sees the link close.
                rep.executed.extend(planner.drain(..));
                break;
            }
            // Execute at the rate, unless held or stalled.
            let now = Instant::now();
            if stalled_until.is_some_and(|t| now >= t) {
                stalled_until = None;
            }
            if !held && stalled_until.is_none() {
                credit += now.duration_since(last).as_secs_f64() * self.rate;
            }
            last = now;
            while let Some(front) = planner.front() {
                let cost = front.len() as f64 + 1.0;
                if credit < cost {
                    break;
                }
                credit -= cost;
                if let Some(l) = planner.pop_front() {
                    rep.executed.push(l);
                }
            }
            if planner.is_empty() {
                credit = credit.min(1.0);
            }
            if !out.is_empty() {
                if f.reply_delay_ms > 0 {
                    std::thread::sleep(Duration::from_millis(
                        (rng.next_f64() * f.reply_delay_ms as f64) as u64,
                    ));
                }
                if port.write_all(&out).and_then(|_| port.flush()).is_err() {
                    break;
                }
            }
            if rx.is_empty() && planner.is_empty() && stop() {
                break;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        rep
    }
}
