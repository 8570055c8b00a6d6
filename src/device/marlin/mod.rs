//! Marlin streaming: every line numbered and checksummed (`N<n> <cmd>*<xor>`), `M110 N0` to reset
//! the counter, `Resend: N` answered by sending again from line N, `echo:busy: processing` taken as a
//! keep-alive, one line in flight at a time (Marlin acknowledges each with `ok`). The simulated
//! Marlin checks the checksums and line numbers and, seeded, corrupts bytes on the way in so that the
//! resend path is exercised.

use crate::error::{Error, Result};
use crate::geom::Point;
use crate::lang::gcode::Event as GcodeEvent;
use std::time::{Duration, Instant};

mod sim;

pub use crate::lang::marlin::numbered;
pub use sim::{MarlinCarriage, MarlinMotors, MarlinSim, MARLIN_PLANNER};

fn read_line(
    port: &mut dyn crate::device::transport::ReadWrite,
    pending: &mut Vec<u8>,
    deadline: Instant,
) -> Result<Option<String>> {
    crate::device::transport::read_protocol_line(port, pending, deadline, "Marlin")
}

/// Streaming settings for Marlin.
#[derive(Clone, Debug)]
pub struct MarlinOptions {
    /// How long Marlin may stay silent beyond the motion its queue holds (no reply, no `busy`
    /// keep-alive) before the link is given up.
    pub timeout: Duration,
    /// The dialect's pen-up lines, sent after a stop.
    pub pen_up: Vec<String>,
    /// Pen changes (before job unit `.0`, pen `.1`; see [`crate::device::PlotJob::pen_changes`]):
    /// the stream asks [`crate::device::Monitor::pen_change`] once every line before is answered.
    pub pen_changes: Vec<(usize, u32)>,
}

impl Default for MarlinOptions {
    fn default() -> Self {
        MarlinOptions { timeout: Duration::from_secs(10), pen_up: Vec::new(), pen_changes: Vec::new() }
    }
}

/// What a Marlin stream reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MarlinReport {
    /// Lines acknowledged.
    pub lines: usize,
    /// Lines sent again after `Resend:`.
    pub resent: usize,
}

/// Lines Marlin may have acknowledged but not yet carried out (its command queue and planner).
pub const MARLIN_QUEUE: usize = 20;

/// Streams G-code `units` to Marlin with line numbers and checksums (from
/// [`crate::device::PlotJob::from_unit`]: `preamble` of them replay the state, the rest start at job unit
/// `first`), reporting to `monitor`. A `start` message in mid-stream (the board restarted) or a
/// halting error stops it; Ctrl-C sends `M410` (quick stop) and the pen-up lines.
///
/// Marlin acknowledges a move once it is in its planner and says nothing while the planner is full,
/// so the wait for a reply is `timeout` plus the motion Marlin holds (the lines of its queue, by
/// [`crate::device::grbl::motion_seconds`] at its conservative default rates); `echo:busy` keep-alives
/// restart the wait. The job ends with `M400` (wait for the moves to finish), answered once the
/// last move is drawn, with keep-alives meanwhile. Every way out of a failed stream sends the quick
/// stop and the pen lift where the link allows, and the error says so.
pub fn stream_marlin_units(
    port: &mut dyn crate::device::transport::ReadWrite,
    units: &[Vec<u8>],
    preamble: usize,
    first: usize,
    opts: &MarlinOptions,
    monitor: &mut dyn crate::device::Monitor,
) -> Result<MarlinReport> {
    let (timeout, pen_up, pen_changes) = (opts.timeout, &opts.pen_up, &opts.pen_changes);
    let mut lines: Vec<String> = vec!["M110 N0".into()];
    lines.extend(
        units.iter().map(|u| String::from_utf8_lossy(u).trim().to_string()).filter(|l| !l.is_empty()),
    );
    let job_lines = lines.len();
    // The last line waits for the moves to finish: the job is done when it is answered.
    lines.push("M400".into());
    let mut pending = Vec::new();
    let mut rep = MarlinReport::default();
    let mut i = 0usize;
    let mut awaiting = false;
    // The pen changes ahead, as indices into `lines` (after `M110` and the preamble).
    let changes: Vec<(usize, u32)> =
        crate::device::job::pen_changes_in_stream(pen_changes, first, preamble, job_lines - 1)
            .into_iter()
            .map(|(k, pen)| (k + 1, pen))
            .collect();
    let r = stream_lines(
        port,
        &lines,
        job_lines,
        preamble,
        first,
        timeout,
        &changes,
        monitor,
        &mut pending,
        &mut rep,
        (&mut i, &mut awaiting),
    );
    match r {
        Ok(()) => {
            monitor.confirmed(first + (job_lines - 1).saturating_sub(preamble));
            Ok(rep)
        }
        Err(mut e) => {
            // Quick stop ahead of the queue: an unnumbered `M410`, which Marlin's emergency
            // parser (EMERGENCY_PARSER, on in most plotter builds) acts on as it arrives, dropping
            // the moves planned; a firmware without one runs it after the lines it holds (at most
            // MARLIN_QUEUE). Then the pen lift, numbered after the last line sent, and `M114`:
            // where the machine stopped tells which line it was carrying out.
            let next = if awaiting { i + 1 } else { i };
            // Only a stop asked for leaves a machine whose position says what it did; after a
            // failure (a restart, a halt) it is not asked.
            let interrupted = e.kind == crate::error::ErrorKind::Interrupted;
            let ask = interrupted.then_some("M114");
            let mut sent = port.write_all(b"M410\n").is_ok();
            for (k, cmd) in (next..).zip(pen_up.iter().map(String::as_str).chain(ask)) {
                sent &= port.write_all(numbered(k, cmd).as_bytes()).is_ok();
            }
            sent &= crate::device::transport::flush(port).is_ok();
            if sent && interrupted {
                // Where it stopped, within the motion of its queue (a firmware without the
                // emergency parser first finishes what it holds).
                let held = crate::device::grbl::motion_seconds(
                    &lines[i.saturating_sub(MARLIN_QUEUE)..=i.min(lines.len() - 1)],
                    1000.0,
                    100.0,
                )
                .iter()
                .sum::<f64>();
                let wait = Instant::now() + timeout + Duration::from_secs_f64(held.min(600.0));
                if let Some(at) = stopped_at(port, &mut pending, wait) {
                    if let Some(k) = line_at(&lines, i, at) {
                        // Lines before `k` are done; `k` was under way.
                        monitor.confirmed(first + k.saturating_sub(1).saturating_sub(preamble));
                    }
                }
            }
            if e.kind == crate::error::ErrorKind::Interrupted {
                if !sent {
                    e = Error::device(format!(
                        "{}; the pen lift could not be sent: the link is down",
                        e.message
                    ));
                }
            } else if sent {
                e.message.push_str("; quick stop (M410) and pen lift sent");
            } else {
                e.message.push_str("; the pen lift could not be sent: the link is down");
            }
            Err(e)
        }
    }
}

/// The position an `M114` reports (`X:10.00 Y:20.00 Z:0.00 E:0.00 Count …`), read until its `ok`.
fn stopped_at(
    port: &mut dyn crate::device::transport::ReadWrite,
    pending: &mut Vec<u8>,
    deadline: Instant,
) -> Option<Point> {
    let mut at = None;
    while let Ok(Some(l)) = read_line(port, pending, deadline) {
        if l.starts_with("X:") {
            let num = |k: &str| {
                l.split_whitespace().find_map(|w| w.strip_prefix(k)).and_then(|v| v.parse::<f64>().ok())
            };
            if let (Some(x), Some(y)) = (num("X:"), num("Y:")) {
                at = Some(Point::new(x, y));
            }
        } else if l.starts_with("ok") && at.is_some() {
            break;
        }
    }
    at
}

/// The line (of `lines`, at most `last`, no further back than the queue holds) whose move passes
/// through `at`: the one Marlin was carrying out when it stopped. Where several do (a shape that
/// comes back to its start), the earliest: a resume then draws a little again rather than lose.
fn line_at(lines: &[String], last: usize, at: Point) -> Option<usize> {
    let mut g = crate::lang::gcode::Interpreter::new(None);
    let mut moves: Vec<Vec<(Point, Point)>> = Vec::with_capacity(last + 1);
    for l in lines.iter().take(last + 1) {
        let mut m = Vec::new();
        g.line(l, &mut |e| {
            if let GcodeEvent::Move { from, to, .. } = e {
                m.push((from, to));
            }
        });
        moves.push(m);
    }
    let near = |(a, b): (Point, Point)| {
        let d = b - a;
        let t = if d.length_squared() > 0.0 {
            ((at - a).dot(d) / d.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (a + d * t).distance(at) < 0.05
    };
    (last.saturating_sub(MARLIN_QUEUE + 2)..=last.min(moves.len().saturating_sub(1)))
        .find(|&k| moves[k].iter().any(|&m| near(m)))
}

#[allow(clippy::too_many_arguments)]
fn stream_lines(
    port: &mut dyn crate::device::transport::ReadWrite,
    lines: &[String],
    job_lines: usize,
    preamble: usize,
    first: usize,
    timeout: Duration,
    changes: &[(usize, u32)],
    monitor: &mut dyn crate::device::Monitor,
    pending: &mut Vec<u8>,
    rep: &mut MarlinReport,
    (i, awaiting): (&mut usize, &mut bool),
) -> Result<()> {
    // Progress in bytes of the job's lines (their newlines counted, the `M110` not), as the
    // progress bar and the session's stroke count read it.
    let mut bytes_to = vec![0usize];
    for (k, l) in lines.iter().enumerate().take(job_lines) {
        bytes_to.push(bytes_to[k] + if k == 0 { 0 } else { l.len() + 1 });
    }
    let total = bytes_to[job_lines];
    // Job units certainly carried out once line `i` is acknowledged (line 0 is M110).
    let confirmed = |acked: usize| first + acked.saturating_sub(1 + MARLIN_QUEUE).saturating_sub(preamble);
    // Motion up to each line, for the wait: Marlin holds up to its queue's worth of acknowledged lines.
    let mut ends = vec![0.0f64];
    for s in crate::device::grbl::motion_seconds(lines, 1000.0, 100.0) {
        ends.push(ends[ends.len() - 1] + s);
    }
    // Opening the port resets most boards: wait for their `start` (not every board resets).
    let wait = Instant::now() + timeout.min(Duration::from_millis(1500));
    while let Some(l) = read_line(port, pending, wait)? {
        if l == "start" {
            // Let the rest of the start-up chatter arrive and drop it.
            while read_line(port, pending, Instant::now() + Duration::from_millis(100))?.is_some() {}
            break;
        }
    }
    // A Marlin that asks for the same line again and again (a broken cable, a wrong baud rate, a
    // firmware bug) must not keep the plot in a loop: the streak of resends without progress is
    // bounded.
    let (mut furthest, mut streak) = (0usize, 0usize);
    let mut changed = 0usize;
    while *i < lines.len() {
        *awaiting = false;
        if monitor.cancelled() {
            return Err(Error::interrupted("stopped by Ctrl-C"));
        }
        // A pen change: every line before it answered, the `G4 P0` before it only once the moves
        // were done (Marlin's dwell waits for the planner first), so the pen is up and parked.
        if let Some(&(_, pen)) = changes.get(changed).filter(|c| c.0 == *i) {
            monitor.confirmed(first + (*i - 1).saturating_sub(preamble));
            if !monitor.pen_change(pen) {
                return Err(Error::interrupted(format!("stopped at the change to pen {pen}")));
            }
            changed += 1;
        }
        // Line 0 is `N0 M110 N0*…`: it resets Marlin's counter, checksummed like the rest.
        let msg = numbered(*i, &lines[*i]);
        port.write_all(msg.as_bytes())
            .and_then(|_| crate::device::transport::flush(port))
            .map_err(|e| Error::device(format!("writing to Marlin failed: {e}")))?;
        let held = ends[*i + 1] - ends[(*i).saturating_sub(MARLIN_QUEUE)];
        let patience = timeout + Duration::from_secs_f64(held);
        let written = Instant::now();
        let mut deadline = written + patience;
        // `busy` keep-alives renew the wait, but not past twice the motion Marlin holds plus five
        // minutes: a firmware that says busy forever is a hang too.
        let busy_limit = written + patience + Duration::from_secs_f64(held) + Duration::from_secs(300);
        *awaiting = true;
        loop {
            // A stop is not kept waiting for Marlin's answer: asked every 50 ms.
            let step = deadline.min(Instant::now() + Duration::from_millis(50));
            let got = read_line(port, pending, step)?;
            if got.is_none() && Instant::now() < deadline {
                if monitor.cancelled() {
                    return Err(Error::interrupted("stopped by Ctrl-C"));
                }
                continue;
            }
            match got {
                Some(r) if r.starts_with("ok") => {
                    *i += 1;
                    if *i > furthest {
                        furthest = *i;
                        streak = 0;
                    }
                    if *i <= job_lines {
                        rep.lines += 1;
                        monitor.progress(bytes_to[(*i).min(job_lines)], total);
                        monitor.confirmed(confirmed(*i));
                    }
                    break;
                }
                Some(r)
                    if r.to_ascii_lowercase().starts_with("resend:")
                        || r.to_ascii_lowercase().starts_with("rs") =>
                {
                    let n: usize = r
                        .split(|c: char| !c.is_ascii_digit())
                        .find(|s| !s.is_empty())
                        .and_then(|s| s.parse().ok())
                        .unwrap_or(*i);
                    // Before the line-number reset (line 0, `M110`) is confirmed, Marlin's count
                    // is its own (a garbled `M110` is refused by number): send the reset again.
                    let n = if *i == 0 { 0 } else { n };
                    if n > *i {
                        return Err(Error::device(format!(
                            "Marlin asked to resend line {n}, but line {} was the last sent",
                            *i
                        )));
                    }
                    streak += 1;
                    if streak > MAX_RESEND_STREAK {
                        return Err(Error::device(format!(
                            "Marlin asked to resend line {n} {streak} times without progress: check the cable and the baud rate, then plot again with --resume"
                        )));
                    }
                    // Marlin follows a resend request with an `ok` for the bad line: skip it.
                    let _ = read_line(port, pending, Instant::now() + Duration::from_millis(200))?;
                    *i = n;
                    rep.resent += 1;
                    break;
                }
                Some(r) if r.contains("busy") => {
                    // keep-alive
                    deadline = (Instant::now() + patience).min(busy_limit);
                }
                Some(r) if r == "start" => {
                    return Err(Error::device(
                        "Marlin restarted in mid-plot (a reset or a power cycle): check the pen, then plot again with --resume",
                    ));
                }
                Some(r) if r.starts_with("Error") || r.starts_with("error") => {
                    if r.contains("checksum") || r.contains("Line Number") || r.contains("line number") {
                        continue; // the Resend that follows handles it
                    }
                    return Err(Error::device(format!(
                        "Marlin reported `{r}` at line {} (`{}`); fix it, then plot again with --resume",
                        *i, lines[*i]
                    )));
                }
                Some(_) => {} // echo:, start banners
                None => {
                    return Err(Error::device(format!(
                        "Marlin did not answer line {} within {:.0} s (no reply, no busy keep-alive)",
                        *i,
                        patience.as_secs_f64()
                    )))
                }
            }
        }
    }
    Ok(())
}

/// Streams a whole G-code text to Marlin (no resume), calling `progress(lines done, total)`.
pub fn stream_marlin(
    port: &mut dyn crate::device::transport::ReadWrite,
    text: &str,
    timeout: Duration,
    progress: impl FnMut(usize, usize),
) -> Result<MarlinReport> {
    let job = crate::device::PlotJob::gcode(text, None);
    let opts = MarlinOptions { timeout, pen_up: Vec::new(), pen_changes: job.pen_changes.clone() };
    stream_marlin_units(port, &job.units, 0, 0, &opts, &mut crate::device::control::OnProgress(progress))
}

/// The most resend requests in a row without a new line confirmed before the stream gives up.
pub const MAX_RESEND_STREAK: usize = 20;

/// Marlin 2 as a [`crate::device::Protocol`]: [`stream_marlin_units`] and [`MarlinSim`].
#[derive(Clone, Copy, Debug)]
pub struct Marlin;

impl crate::device::Protocol for Marlin {
    fn name(&self) -> &'static str {
        "Marlin"
    }

    fn stream(
        &self,
        port: &mut dyn crate::device::ReadWrite,
        units: &[Vec<u8>],
        preamble: usize,
        start: usize,
        setup: &crate::device::StreamSetup<'_>,
        monitor: &mut dyn crate::device::Monitor,
    ) -> Result<crate::device::Streamed> {
        let pen_up = setup.profile.gcode.as_ref().map(|d| d.pen_up.clone()).unwrap_or_default();
        let opts = MarlinOptions { pen_up, pen_changes: setup.pen_changes.to_vec(), ..Default::default() };
        let r = stream_marlin_units(port, units, preamble, start, &opts, monitor)?;
        Ok(crate::device::Streamed { summary: format!("{} lines", r.lines), notes: Vec::new() })
    }

    fn simulate(
        &self,
        mut port: &mut dyn crate::device::ReadWrite,
        setup: &crate::device::SimSetup<'_>,
        stop: &dyn Fn() -> bool,
    ) -> Result<crate::device::Drawn> {
        let motors = MarlinMotors::of(setup.profile, setup.speedup);
        let r = MarlinSim { corrupt_every: 0, seed: 0, faults: Default::default(), motors: Some(motors) }
            .run(&mut port, stop);
        Ok(crate::device::Drawn {
            bytes: crate::device::protocol::lines_bytes(&r),
            overflowed: false,
            note: None,
        })
    }
}
