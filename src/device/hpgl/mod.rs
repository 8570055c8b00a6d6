//! HP-GL streaming over RS-232 with any of the plotters' flow controls, one loop per flow around one
//! link reader:
//!
//! - **buffer query**: ask `ESC.B` for the free space, send at most `free − reserve` bytes cut at
//!   instruction ends, ask again. What the plotter has taken off its buffer — sent minus
//!   (size − free) — is what it has certainly plotted, so every answer is a checkpoint.
//! - **Xon/Xoff**: configure the thresholds (`ESC.I`/`ESC.N`), then send at the line's byte rate in
//!   small writes, holding while the plotter's last word was XOFF (DC3) and going on at XON (DC1). The
//!   bytes are read by the streamer itself rather than left to the serial driver, because many
//!   USB-serial adapters ignore them; pacing keeps the data in flight — what XOFF cannot hold back —
//!   to a few bytes. A lost XON is recovered by asking `ESC.B` after a quiet spell.
//! - **hardware** (RTS/CTS): configure `ESC.@;1:`; the driver holds writes while CTS is low, and a
//!   write that times out then is a pause, not an error.
//! - **ENQ/ACK**: configure `ESC.H` (block size, ENQ, ACK); before each block send ENQ and wait
//!   for the ACK the plotter sends once a block fits; each ACK confirms all but a buffer's worth.
//!
//! Xon/Xoff and hardware flow say nothing about what was plotted, so those streams ask `ESC.B` every
//! quarter buffer sent (and every [`StreamOptions::poll`] while held): the answer confirms, and a
//! plotter that does not answer (unplugged, switched off) stops the stream before more is sent into
//! the void.
//!
//! Every flow measures a stall from the last sign of progress (free space changing, XON, ACK, a write
//! going through), not from the start of the wait, so a slow plot is not a stall; and a long
//! instruction is not one either: the limit is [`StreamOptions::stall`] plus the motion the plotter
//! holds — the instruction it is carrying out and those still in its buffer, estimated from the
//! job's bytes with the profile's speeds ([`StreamOptions::pace`], see [`crate::device::hpgl::pace`]). A 2 m `PD`
//! keeps the buffer full for seconds without anything wrong. A plotter that stops answering is found
//! all the same, because `ESC.B` and `ESC.O` are still asked and must be answered within
//! [`StreamOptions::reply_timeout`] (with hardware flow, where a full plotter takes nothing, not even
//! a query, within that plus the motion it holds). On a stall it reads `ESC.O`: VIEW pressed means
//! wait, the paper lever up means stop. `ESC.E` is checked every few kilobytes and at the end.
//! Replies that do not parse are asked again (a corrupted byte is not a failure). Whatever ends a
//! stream early — a cancel (Ctrl-C), a device error, a stall — discards the plotter's buffer
//! (`ESC.K`), lifts the pen and puts it away (`PU;SP0;`), as far as the link still carries them.

pub mod pace;
pub mod sim;

use crate::device::control::Monitor;
use crate::device::transport::{flush, is_wait, ReadWrite};
use crate::error::{Error, Result};
use pace::{Pace, Timeline};
use std::time::{Duration, Instant};

use crate::device::Flow;

/// Streaming settings.
#[derive(Clone, Debug)]
pub struct StreamOptions {
    /// The flow control (an HP-GL one: buffer query, Xon/Xoff, hardware, ENQ/ACK).
    pub flow: Flow,
    /// Bytes kept free in the plotter's buffer (buffer query, ENQ/ACK).
    pub reserve: usize,
    /// Longest instruction sent in one piece (longer `PD`/`PU`/`PA`/`PR` are re-issued in parts).
    pub max_instruction: usize,
    /// How long the plotter may show no progress, with data waiting, before it is stalled — beyond
    /// the motion it holds (see [`StreamOptions::pace`]).
    pub stall: Duration,
    /// How long to wait for a reply line.
    pub reply_timeout: Duration,
    /// Bytes per second of the line (baud / 10 for 8N1), for pacing Xon/Xoff and hardware flow.
    pub line_rate: f64,
    /// Xon/Xoff: the plotter sends XOFF when fewer bytes than this are free.
    pub xoff_threshold: usize,
    /// The model the profile expects `OI` to answer (a mismatch is a warning).
    pub model: Option<String>,
    /// Xon/Xoff and hardware flow: ask `ESC.B` at least this often (besides every quarter buffer
    /// sent); its answer confirms what was plotted and shows the plotter is still there.
    pub poll: Duration,
    /// The plotter's speeds ([`Pace::of`] the profile), to estimate the motion of the instructions
    /// it holds: the stall limit is never shorter than that motion. The default is slow, so a stream
    /// without it waits long rather than too little.
    pub pace: Pace,
    /// The profile's buffer size, bytes: the plotter's own `ESC.L` answer is not believed beyond
    /// it (a plotter that lies about its buffer would be overrun, and every byte of the overrun
    /// counted as plotted). `None`: the answer is taken as it comes.
    pub buffer: Option<usize>,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            flow: Flow::BufferQuery,
            reserve: 128,
            max_instruction: 512,
            stall: Duration::from_secs(30),
            reply_timeout: Duration::from_secs(3),
            line_rate: 960.0,
            xoff_threshold: 81,
            model: None,
            poll: Duration::from_millis(250),
            pace: Pace::default(),
            buffer: None,
        }
    }
}

/// What a finished stream reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StreamReport {
    /// Plot bytes sent (device-control instructions not counted).
    pub bytes: usize,
    /// `ESC.B` queries made.
    pub queries: usize,
    /// The smallest free space the plotter reported.
    pub min_free: usize,
    /// Times the stream held (XOFF, CTS low, waiting for ACK).
    pub pauses: usize,
    /// Replies that did not parse and were asked again.
    pub retries: usize,
    /// What `OI` answered.
    pub model: Option<String>,
    /// Things the user should know that did not stop the plot.
    pub warnings: Vec<String>,
}

/// Splits HP-GL into instructions that can be sent separately: [`crate::lang::hpgl::split`] (each
/// instruction whole, coordinate lists and `PE` data longer than `max` bytes re-issued in parts).
pub fn split_instructions(data: &[u8], max: usize) -> Vec<Vec<u8>> {
    crate::lang::hpgl::split(data, max)
}

const XON: u8 = 0x11;
const XOFF: u8 = 0x13;
const ENQ: u8 = 0x05;
const ACK: u8 = 0x06;

/// The host's side of an HP-GL link: reads what the plotter sends, separating flow-control bytes
/// (XON, XOFF, ACK) from reply lines.
struct HpLink<'a> {
    port: &'a mut dyn ReadWrite,
    text: Vec<u8>,
    lines: std::collections::VecDeque<String>,
    held: bool,
    acks: usize,
    /// Last time the plotter said anything (XON, ACK, a reply).
    heard: Instant,
    /// How long a write may stay held (CTS low) before it is an error.
    patience: Duration,
    /// The buffer's size once known (0 before): an `ESC.B` answer beyond it is refused.
    size: usize,
}

impl<'a> HpLink<'a> {
    fn new(port: &'a mut dyn ReadWrite) -> HpLink<'a> {
        HpLink {
            port,
            text: Vec::new(),
            lines: Default::default(),
            held: false,
            acks: 0,
            heard: Instant::now(),
            patience: Duration::from_secs(30),
            size: 0,
        }
    }

    /// Reads what has arrived without waiting (when the link can tell that nothing has).
    fn pump_now(&mut self) -> Result<()> {
        if self.port.waiting() == Some(0) {
            return Ok(());
        }
        self.pump()
    }

    /// Reads what has arrived (waiting at most the port's timeout).
    fn pump(&mut self) -> Result<()> {
        let mut b = [0u8; 256];
        let n = match self.port.read(&mut b) {
            Ok(0) => return Err(Error::device("the link was closed (is the cable unplugged?)")),
            Ok(n) => n,
            Err(e) if is_wait(&e) => 0,
            Err(e) => return Err(Error::device(format!("reading from the plotter failed: {e}"))),
        };
        for &c in &b[..n] {
            match c {
                XON => {
                    self.held = false;
                    self.heard = Instant::now();
                }
                XOFF => self.held = true,
                ACK => {
                    self.acks += 1;
                    self.heard = Instant::now();
                }
                b'\r' | b'\n' => {
                    if !self.text.is_empty() {
                        let l = String::from_utf8_lossy(&self.text).into_owned();
                        self.text.clear();
                        self.lines.push_back(l);
                        self.heard = Instant::now();
                    }
                }
                _ => {
                    self.text.push(c);
                    if self.text.len() > 64 {
                        // Garbage without an end: keep the link usable.
                        self.text.clear();
                    }
                }
            }
        }
        Ok(())
    }

    /// Writes all of `bytes`; a write held up by hardware flow control waits (up to `patience`).
    fn send(&mut self, bytes: &[u8]) -> Result<()> {
        let start = Instant::now();
        let mut done = 0;
        while done < bytes.len() {
            match self.port.write(&bytes[done..]) {
                Ok(0) => return Err(Error::device("the link was closed (is the cable unplugged?)")),
                Ok(n) => done += n,
                Err(e) if is_wait(&e) => {
                    if start.elapsed() > self.patience {
                        return Err(Error::device(format!(
                            "the plotter has held the line for {:.0} s (CTS low): check it, then plot again with --resume",
                            start.elapsed().as_secs_f64()
                        )));
                    }
                }
                Err(e) => return Err(Error::device(format!("writing to the plotter failed: {e}"))),
            }
        }
        flush(self.port).map_err(|e| Error::device(format!("writing to the plotter failed: {e}")))
    }

    /// The next reply line within `timeout`.
    fn line(&mut self, timeout: Duration) -> Result<String> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(l) = self.lines.pop_front() {
                return Ok(l);
            }
            if Instant::now() >= deadline {
                return Err(Error::device(format!(
                    "the plotter did not answer within {:.1} s (check the cable, the baud rate and that it is on)",
                    timeout.as_secs_f64()
                )));
            }
            self.pump()?;
        }
    }

    /// Sends a query and parses its numeric reply, asking again (up to three times) when the reply
    /// does not parse.
    fn query(&mut self, q: &[u8], timeout: Duration, retries: &mut usize) -> Result<usize> {
        let mut last = String::new();
        for _ in 0..4 {
            self.lines.clear();
            self.send(q)?;
            let line = self.line(timeout)?;
            match line.trim().parse::<usize>() {
                // Free space beyond the buffer is not an answer a plotter can give: only what
                // the protocol defines confirms anything.
                Ok(v) if q == b"\x1b.B" && self.size > 0 && v > self.size => {
                    return Err(Error::device(format!(
                        "the plotter says {v} bytes of its {}-byte buffer are free, which cannot be: \
                         stopped so that nothing unconfirmed counts as plotted (check --device and the baud rate)",
                        self.size
                    )))
                }
                Ok(v) => return Ok(v),
                Err(_) => {
                    *retries += 1;
                    last = line;
                    // Let any rest of the garbled reply arrive, then drop it.
                    std::thread::sleep(Duration::from_millis(20));
                    let _ = self.pump();
                    self.lines.clear();
                    self.text.clear();
                }
            }
        }
        Err(Error::device(format!(
            "garbled replies from the plotter (last: `{}`): check the baud rate",
            last.trim()
        )))
    }
}

/// The job being streamed: units (instructions), how many of them are a resume preamble, and the
/// job index of the first unit after the preamble.
struct Units<'a> {
    units: &'a [Vec<u8>],
    preamble: usize,
    first: usize,
    /// `ends[i]` = bytes of units `0..i`.
    ends: Vec<usize>,
    /// The motion of the units, by byte.
    timeline: Timeline,
}

impl<'a> Units<'a> {
    fn new(units: &'a [Vec<u8>], preamble: usize, first: usize, pace: &Pace) -> Units<'a> {
        let mut ends = vec![0];
        for u in units {
            ends.push(ends[ends.len() - 1] + u.len());
        }
        Units { units, preamble, first, ends, timeline: Timeline::new(units, pace) }
    }
    /// How long the plotter may be busy without taking data when it has certainly consumed
    /// `consumed` of the `sent` bytes: the motion it holds, with half again as a margin (a plotter
    /// slower than its profile).
    fn held(&self, consumed: usize, sent: usize) -> Duration {
        let s = self.timeline.held(consumed.min(sent), sent) * 1.5;
        if s.is_finite() && s > 0.0 {
            Duration::from_secs_f64(s.min(86_400.0))
        } else {
            Duration::ZERO
        }
    }
    fn total(&self) -> usize {
        self.ends[self.ends.len() - 1]
    }
    /// The job units certainly carried out when the plotter has consumed `bytes` of the stream: those
    /// followed by at least one consumed byte, since an instruction without `;` is carried out only
    /// when the next one begins.
    fn confirmed(&self, bytes: usize) -> usize {
        let whole = self.ends.partition_point(|&e| e < bytes).saturating_sub(1);
        self.first + whole.saturating_sub(self.preamble)
    }
}

/// What `ESC.O` says about a stalled plotter.
fn stall_error(
    link: &mut HpLink,
    opts: &StreamOptions,
    retries: &mut usize,
    waited: Duration,
) -> Result<bool> {
    let status = link.query(b"\x1b.O", opts.reply_timeout, retries).unwrap_or(0);
    if status & 16 != 0 {
        return Ok(true); // VIEW pressed: the user is looking at the plot; wait.
    }
    let why = if status & 32 != 0 {
        "the paper lever is raised: load the paper, lower the lever and plot again with --resume".to_string()
    } else {
        format!(
            "the plotter stopped taking data for {:.0} s (status {status}): check it, then plot again with --resume",
            waited.as_secs_f64()
        )
    };
    Err(Error::device(why))
}

/// Streams HP-GL `units` (from [`crate::device::PlotJob::from_unit`]: `preamble` of them replay the state,
/// the rest start at job unit `first`) with the flow of `opts`, reporting to `monitor`. See the
/// [module documentation](self).
pub fn stream_units(
    port: &mut dyn ReadWrite,
    units: &[Vec<u8>],
    preamble: usize,
    first: usize,
    opts: &StreamOptions,
    monitor: &mut dyn Monitor,
) -> Result<StreamReport> {
    let mut link = HpLink::new(port);
    link.patience = opts.stall;
    let mut rep = StreamReport::default();
    // Leading device-control units (a resume's ESC.K) go before anything else, even OI.
    let lead = units.iter().take(preamble).take_while(|u| u.first() == Some(&0x1b)).count();
    for u in &units[..lead] {
        link.send(u)?;
    }
    let (units, preamble) = (&units[lead..], preamble - lead);
    // The buffer size from the plotter itself (ESC.L), rather than trusting the profile.
    let reported = link.query(b"\x1b.L", opts.reply_timeout, &mut rep.retries)?;
    let size = match opts.buffer {
        Some(most) if reported > most => {
            rep.warnings.push(format!(
                "the plotter says its buffer is {reported} bytes, more than the profile's {most}: using {most}"
            ));
            most
        }
        _ => reported,
    };
    link.size = size;
    if size <= opts.reserve + 16 {
        return Err(Error::device(format!(
            "the plotter's buffer ({size} bytes) is smaller than the reserve of {} bytes",
            opts.reserve
        )));
    }
    rep.min_free = size;
    // The model, before any plot data is buffered (OI answers only after what precedes it).
    link.send(crate::lang::hpgl::ASK_MODEL)?;
    match link.line(opts.reply_timeout) {
        Ok(m) => {
            let m = m.trim().to_string();
            if let Some(want) = &opts.model {
                if !m.to_ascii_lowercase().contains(&want.to_ascii_lowercase()) {
                    rep.warnings.push(format!(
                        "the plotter says it is a `{m}`, the profile is for a {want}: check --device"
                    ));
                }
            }
            rep.model = Some(m);
        }
        Err(_) => rep.warnings.push("the plotter did not answer OI (its model): continuing".into()),
    }
    let job = Units::new(units, preamble, first, &opts.pace);
    let result = match opts.flow {
        Flow::BufferQuery => buffer_query(&mut link, &job, size, opts, monitor, &mut rep),
        Flow::XonXoff | Flow::Hardware => paced(&mut link, &job, size, opts, monitor, &mut rep),
        Flow::EnqAck => enq_ack(&mut link, &job, size, opts, monitor, &mut rep),
        Flow::Grbl | Flow::Marlin | Flow::Ebb => {
            return Err(Error::usage(format!("{} flow control is not for HP-GL plotters", opts.flow.name())))
        }
    };
    if let Err(e) = result {
        // Stop safely, whatever ended the stream (Ctrl-C, a device error, a stall), as far as the
        // link still carries it: discard what is buffered and the instruction in progress (ESC.K,
        // which a pen lift would otherwise complete), lift the pen and put it away. What was
        // discarded is not confirmed, so `--resume` plots it.
        link.patience = opts.reply_timeout;
        let _ = link.send(b"\x1b.K");
        std::thread::sleep(Duration::from_millis(50));
        let _ = link.send(crate::lang::hpgl::PUT_PEN_AWAY);
        return Err(e);
    }
    monitor.confirmed(first + units.len().saturating_sub(preamble));
    Ok(rep)
}

fn rs232_error(err: usize) -> Error {
    let what = match err {
        10 => " (output instruction received while another output was due)",
        11 => " (invalid byte after ESC.)",
        12 => " (invalid byte in a device-control instruction)",
        13 => " (a device-control parameter out of range)",
        14 => " (too many parameters)",
        15 => " (framing, parity or overrun error: check the baud rate and the cable)",
        16 => " (input buffer overflow)",
        _ => "",
    };
    Error::device(format!("the plotter reports RS-232 error {err}{what}: plot again with --resume"))
}

/// Checks `ESC.E` (a plotter error stops the stream; `--resume` continues). Reading the error clears
/// it, so a garbled answer cannot be asked again: it stops the stream too, to be safe.
/// `wait` is how long the answer may take.
fn check_error(link: &mut HpLink, wait: Duration) -> Result<()> {
    link.lines.clear();
    link.send(b"\x1b.E")?;
    let line = link.line(wait)?;
    match line.trim().parse::<usize>() {
        Ok(0) => Ok(()),
        Ok(err) => Err(rs232_error(err)),
        Err(_) => Err(Error::device(format!(
            "garbled answer `{}` to the error query (ESC.E): plot again with --resume",
            line.trim()
        ))),
    }
}

const ERROR_CHECK_BYTES: usize = 4096;

fn buffer_query(
    link: &mut HpLink,
    job: &Units,
    size: usize,
    opts: &StreamOptions,
    monitor: &mut dyn Monitor,
    rep: &mut StreamReport,
) -> Result<()> {
    let mut next = 0;
    let mut offset = 0usize;
    let mut sent = 0usize;
    let mut last_free = usize::MAX;
    let mut last_change = Instant::now();
    let mut checked_at = 0usize;
    let mut empty_free: Option<usize> = None;
    let total = job.total();
    loop {
        if monitor.cancelled() {
            return Err(Error::interrupted("stopped by Ctrl-C"));
        }
        let free = link.query(b"\x1b.B", opts.reply_timeout, &mut rep.retries)?;
        rep.queries += 1;
        rep.min_free = rep.min_free.min(free);
        let consumed = sent.saturating_sub(size.saturating_sub(free));
        monitor.confirmed(job.confirmed(consumed));
        monitor.plotted(consumed);
        // The free space before anything was sent is the empty buffer's.
        let empty = *empty_free.get_or_insert(free);
        let limit = opts.stall + job.held(consumed, sent);
        link.patience = limit;
        if free != last_free {
            last_free = free;
            last_change = Instant::now();
        }
        if next >= job.units.len() {
            // All sent: wait while the plotter draws what its buffer holds (the time left counts
            // down, the checkpoint fills), until the buffer is as empty as it was at the start —
            // or it has not moved for as long as its moves could take, which ends the wait, not
            // the plot (a plotter that never reports its whole buffer free).
            if free >= empty || last_change.elapsed() > limit {
                break;
            }
            let idle = last_change.elapsed().as_millis() as u64;
            std::thread::sleep(Duration::from_millis(idle.clamp(10, 160)));
            continue;
        }
        if sent - checked_at >= ERROR_CHECK_BYTES {
            check_error(link, opts.reply_timeout)?;
            checked_at = sent;
        }
        if monitor.hold() {
            std::thread::sleep(Duration::from_millis(10));
            last_change = Instant::now();
            continue;
        }
        let mut budget = free.saturating_sub(opts.reserve);
        let mut batch = Vec::new();
        while next < job.units.len() {
            let rest = &job.units[next][offset..];
            if rest.len() <= budget {
                budget -= rest.len();
                batch.extend_from_slice(rest);
                next += 1;
                offset = 0;
            } else if offset > 0 || job.units[next].len() > size.saturating_sub(opts.reserve) {
                // An instruction longer than the buffer can hold (a long `PE`): it goes in pieces.
                batch.extend_from_slice(&rest[..budget]);
                offset += budget;
                break;
            } else {
                break;
            }
        }
        if batch.is_empty() {
            if last_change.elapsed() > limit {
                if stall_error(link, opts, &mut rep.retries, last_change.elapsed())? {
                    last_change = Instant::now();
                }
                continue;
            }
            // No room yet: ask again soon after the buffer last moved, less often the longer it
            // has not (a long move), so that queries do not crowd a slow line: as long as it has
            // been still, from 10 ms up to 160 ms.
            let idle = last_change.elapsed().as_millis() as u64;
            std::thread::sleep(Duration::from_millis(idle.clamp(10, 160)));
            continue;
        }
        link.send(&batch)?;
        sent += batch.len();
        rep.bytes += batch.len();
        monitor.progress(sent, total);
    }
    check_error(link, opts.reply_timeout)
}

/// Xon/Xoff and hardware flow: small paced writes.
fn paced(
    link: &mut HpLink,
    job: &Units,
    size: usize,
    opts: &StreamOptions,
    monitor: &mut dyn Monitor,
    rep: &mut StreamReport,
) -> Result<()> {
    const PIECE: usize = 16;
    match opts.flow {
        Flow::XonXoff => link.send(format!("\x1b.I{};;17:\x1b.N;19:", opts.xoff_threshold).as_bytes())?,
        _ => link.send(b"\x1b.@;1:")?,
    }
    let data: Vec<u8> = job.units.concat();
    let total = data.len();
    let rate = if opts.line_rate > 0.0 { opts.line_rate } else { f64::INFINITY };
    // A token bucket of one piece: never more than a piece ahead of the line, even after a pause.
    let mut tokens = PIECE as f64;
    let mut last = Instant::now();
    let mut sent = 0usize;
    let mut progress_at = Instant::now();
    let mut checked_at = 0usize;
    let mut was_held = false;
    let mut polled = Instant::now();
    let mut polled_bytes = 0usize;
    let mut last_free = usize::MAX;
    // What the plotter has certainly consumed, as of its last answer to ESC.B.
    let mut consumed = 0usize;
    // How long an answer may take: with hardware flow a full plotter takes nothing, not even a
    // query, until the motion it holds frees room.
    let answer_wait = |consumed: usize, sent: usize| match opts.flow {
        Flow::Hardware => opts.reply_timeout + job.held(consumed, sent),
        _ => opts.reply_timeout,
    };
    while sent < total {
        if monitor.cancelled() {
            return Err(Error::interrupted("stopped by Ctrl-C"));
        }
        link.pump_now()?;
        if polled.elapsed() > opts.poll || sent - polled_bytes >= size / 4 {
            // What the plotter has taken off its buffer is plotted; a plotter that does not answer
            // (unplugged, switched off) stops the stream here, before more is sent into the void.
            let _ = link.port.flush();
            link.patience = opts.stall + job.held(consumed, sent);
            let free = link.query(b"\x1b.B", answer_wait(consumed, sent), &mut rep.retries)?;
            rep.queries += 1;
            rep.min_free = rep.min_free.min(free);
            consumed = consumed.max(sent.saturating_sub(size.saturating_sub(free)));
            monitor.confirmed(job.confirmed(consumed));
            monitor.plotted(consumed);
            // A lost XON: there is room again.
            if link.held && (free >= 2 * opts.xoff_threshold.max(1) || free * 2 >= size) {
                link.held = false;
            }
            if free != last_free {
                last_free = free;
                progress_at = Instant::now();
            }
            polled = Instant::now();
            polled_bytes = sent;
        }
        if link.held || monitor.hold() {
            if !was_held {
                rep.pauses += 1;
                was_held = true;
            }
            if progress_at.elapsed() > opts.stall + job.held(consumed, sent)
                && stall_error(link, opts, &mut rep.retries, progress_at.elapsed())?
            {
                progress_at = Instant::now();
            }
            std::thread::sleep(Duration::from_micros(500));
            continue;
        }
        was_held = false;
        let now = Instant::now();
        tokens = (tokens + now.duration_since(last).as_secs_f64() * rate).min(PIECE as f64);
        last = now;
        if tokens < 1.0 {
            std::thread::sleep(Duration::from_micros(500));
            continue;
        }
        let end = (sent + tokens as usize).min(total);
        match link.port.write(&data[sent..end]) {
            Ok(n) if n > 0 => {
                tokens -= n as f64;
                sent += n;
                rep.bytes += n;
                progress_at = Instant::now();
                monitor.progress(sent, total);
            }
            Ok(_) => {}
            Err(e) if is_wait(&e) => {
                // Held by CTS (or the driver's own Xon/Xoff): a pause, not an error.
                rep.pauses += 1;
                if progress_at.elapsed() > opts.stall + job.held(consumed, sent)
                    && stall_error(link, opts, &mut rep.retries, progress_at.elapsed())?
                {
                    progress_at = Instant::now();
                }
            }
            Err(e) => return Err(Error::device(format!("writing to the plotter failed: {e}"))),
        }
        if sent - checked_at >= ERROR_CHECK_BYTES && !link.held {
            let _ = link.port.flush();
            check_error(link, answer_wait(consumed, sent))?;
            checked_at = sent;
        }
    }
    let _ = link.port.flush();
    check_error(link, answer_wait(consumed, sent))
}

fn enq_ack(
    link: &mut HpLink,
    job: &Units,
    size: usize,
    opts: &StreamOptions,
    monitor: &mut dyn Monitor,
    rep: &mut StreamReport,
) -> Result<()> {
    let block = size.saturating_sub(opts.reserve).clamp(16, 256);
    link.send(format!("\x1b.H{block};5;6:").as_bytes())?;
    let total = job.total();
    let mut next = 0;
    let mut sent = 0usize;
    let mut checked_at = 0usize;
    // What the plotter has certainly consumed (by its last ACK or answer to ESC.B).
    let mut consumed = 0usize;
    while next < job.units.len() {
        if monitor.cancelled() {
            return Err(Error::interrupted("stopped by Ctrl-C"));
        }
        if monitor.hold() {
            std::thread::sleep(Duration::from_millis(10));
            continue;
        }
        link.acks = 0;
        link.send(&[ENQ])?;
        let asked = Instant::now();
        let mut resent = Instant::now();
        let mut unanswered = 0;
        // The last sign of progress while no ACK comes: the ENQ, or the plotter's free space
        // changing (it is taking data, only not a block's worth yet).
        let mut progress_at = Instant::now();
        let mut last_free = usize::MAX;
        while link.acks == 0 {
            if monitor.cancelled() {
                return Err(Error::interrupted("stopped by Ctrl-C"));
            }
            link.pump()?;
            if progress_at.elapsed() > opts.stall + job.held(consumed, sent) {
                if stall_error(link, opts, &mut rep.retries, progress_at.elapsed())? {
                    progress_at = Instant::now();
                }
            } else if resent.elapsed() > opts.reply_timeout {
                // No ACK: is the plotter there, and has it room? Room without an ACK means it has
                // forgotten the handshake — it was switched off and on, and lost its buffer.
                let free = link.query(b"\x1b.B", opts.reply_timeout, &mut rep.retries)?;
                rep.queries += 1;
                consumed = consumed.max(sent.saturating_sub(size.saturating_sub(free)));
                monitor.plotted(consumed);
                if free != last_free {
                    if last_free != usize::MAX {
                        progress_at = Instant::now();
                    }
                    last_free = free;
                }
                if link.acks > 0 {
                    break;
                }
                // One lost ACK is a garbled byte; two in a row with room, a forgotten handshake.
                unanswered += if free >= block && free * 2 >= size { 1 } else { 0 };
                if unanswered >= 2 {
                    return Err(Error::device(
                        "the plotter has room but no longer answers ENQ (was it switched off and on?): plot again with --resume",
                    ));
                }
                rep.retries += 1;
                link.send(&[ENQ])?;
                resent = Instant::now();
            }
        }
        if asked.elapsed() > Duration::from_millis(20) {
            rep.pauses += 1;
        }
        // The ACK says a block fits: all but (size − block) of what was sent before is plotted. (A
        // plotter that lost power has forgotten the handshake and sends no ACK.) Only the ACK
        // confirms: a plotter that lost power and its buffer reports it empty to ESC.B.
        let acked = sent.saturating_sub(size - block);
        consumed = consumed.max(acked);
        monitor.confirmed(job.confirmed(acked));
        let mut budget = block;
        let mut batch = Vec::new();
        while next < job.units.len() && (job.units[next].len() <= budget || batch.is_empty()) {
            budget = budget.saturating_sub(job.units[next].len());
            batch.extend_from_slice(&job.units[next]);
            next += 1;
        }
        link.send(&batch)?;
        sent += batch.len();
        rep.bytes += batch.len();
        monitor.progress(sent, total);
        if sent - checked_at >= ERROR_CHECK_BYTES {
            check_error(link, opts.reply_timeout)?;
            checked_at = sent;
        }
    }
    check_error(link, opts.reply_timeout)
}

/// Streams a whole HP-GL file by buffer query (no resume), calling `progress(sent, total)`.
pub fn stream_hpgl(
    port: &mut dyn ReadWrite,
    data: &[u8],
    opts: &StreamOptions,
    progress: impl FnMut(usize, usize),
) -> Result<StreamReport> {
    // Cut to what fits the plotter's buffer beside the reserve.
    let size = HpLink::new(port).query(b"\x1b.L", opts.reply_timeout, &mut 0)?;
    let max = opts.max_instruction.min(size.saturating_sub(opts.reserve)).max(16);
    let units = split_instructions(data, max);
    stream_units(port, &units, 0, 0, opts, &mut crate::device::control::OnProgress(progress))
}

/// Asks the plotter its hard-clip limits (`OH`): `([x_min, x_max], [y_min, y_max])` in plotter
/// units. Drum plotters such as the 7585B report the sheet actually loaded.
pub fn query_hard_clip(port: &mut dyn ReadWrite, timeout: Duration) -> Result<([i64; 2], [i64; 2])> {
    let mut link = HpLink::new(port);
    link.send(crate::lang::hpgl::ASK_HARD_CLIP)?;
    let line = link.line(timeout)?;
    let v: Vec<i64> = line.split(',').filter_map(|s| s.trim().parse().ok()).collect();
    if v.len() != 4 || v[0] >= v[2] || v[1] >= v[3] {
        return Err(Error::device(format!("unexpected reply `{}` to OH (hard-clip limits)", line.trim())));
    }
    Ok(([v[0], v[2]], [v[1], v[3]]))
}

/// The name a profile's plotter answers `OI` with (`hp7475a` → `7475A`).
///
/// ```
/// let p = penplot::profile::Profile::find("hp7475a").unwrap();
/// assert_eq!(penplot::device::hpgl::model_of(&p), "7475A");
/// ```
pub fn model_of(profile: &crate::profile::Profile) -> String {
    let n = profile.name.to_ascii_uppercase();
    n.trim_start_matches("HP").trim_start_matches("ROLAND-").to_string()
}

/// HP-GL over RS-232 as a [`crate::device::Protocol`], with one of the plotters' flow controls:
/// [`stream_units`] and [`sim::Simulator`].
#[derive(Clone, Copy, Debug)]
pub struct Hpgl {
    /// The flow control (buffer queries, Xon/Xoff, hardware, ENQ/ACK).
    pub flow: Flow,
}

impl crate::device::Protocol for Hpgl {
    fn name(&self) -> &'static str {
        "HP-GL"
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
        let profile = setup.profile;
        let so = StreamOptions {
            flow: self.flow,
            reserve: profile.serial.reserve,
            line_rate: setup.line_rate,
            model: Some(model_of(profile)),
            pace: Pace::of(profile),
            buffer: Some(profile.serial.buffer),
            ..StreamOptions::default()
        };
        let r = stream_units(port, units, preamble, start, &so, monitor)?;
        Ok(crate::device::Streamed {
            summary: format!("{} bytes ({} buffer queries, {} pauses)", r.bytes, r.queries, r.pauses),
            notes: r.warnings.iter().map(|w| format!("warning: {w}")).collect(),
        })
    }

    fn simulate(
        &self,
        mut port: &mut dyn ReadWrite,
        setup: &crate::device::SimSetup<'_>,
        stop: &dyn Fn() -> bool,
    ) -> Result<crate::device::Drawn> {
        let profile = setup.profile;
        let p = profile.paper(Some(setup.paper))?;
        let mut cfg = sim::SimConfig::new(profile.serial.buffer, setup.rate, &model_of(profile));
        cfg.flow = self.flow;
        cfg.hard_clip = [p.x_range[0], p.y_range[0], p.x_range[1], p.y_range[1]];
        if cfg.model == "7475A" {
            cfg.scaling_points = sim::hp7475a_scaling_points(&p.name);
        }
        cfg.motors = Some(crate::device::Motors {
            unit_mm: profile.unit_mm,
            speed: profile.speed.clone(),
            speedup: setup.speedup,
        });
        let r = sim::Simulator::new(cfg).run(&mut port, stop);
        Ok(crate::device::Drawn { bytes: r.carriage.drawn, overflowed: r.overflowed, note: None })
    }
}
