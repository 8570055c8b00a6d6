//! Grbl streaming by character counting, and a simulated Grbl controller.
//!
//! Grbl answers every line with `ok` or `error:N` once it has taken the line out of its 128-byte
//! receive buffer; `ALARM:N`, `[MSG:…]`, `<…>` status reports and the banner are pushed messages, not
//! replies. The streamer keeps the byte count of every unanswered line (with its `\n`) and sends the
//! next line only while the total stays within the buffer, so the buffer never overflows and the link
//! stays busy.

use crate::error::{Error, Result};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// Grbl's receive buffer.
pub const GRBL_RX: usize = 128;

/// What a Grbl stream reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GrblReport {
    /// Lines sent and acknowledged.
    pub lines: usize,
    /// Bytes sent.
    pub bytes: usize,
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

fn read_line(
    port: &mut dyn super::stream::ReadWrite,
    pending: &mut Vec<u8>,
    deadline: Instant,
) -> Result<Option<String>> {
    super::stream::read_protocol_line(port, pending, deadline, "Grbl")
}

/// Streams G-code `text` to Grbl: waits for the banner (opening the port resets many boards),
/// then sends by character counting. An `error:N` or `ALARM:N` stops the stream with the line and
/// what the code means.
pub fn stream_grbl(
    port: &mut dyn super::stream::ReadWrite,
    text: &str,
    timeout: Duration,
    mut progress: impl FnMut(usize, usize),
) -> Result<GrblReport> {
    let lines: Vec<String> = text
        .lines()
        .map(|l| l.split(';').next().unwrap_or("").trim().to_string())
        .filter(|l| !l.is_empty())
        .collect();
    let total: usize = lines.iter().map(|l| l.len() + 1).sum();
    let mut pending = Vec::new();
    // The banner.
    let deadline = Instant::now() + timeout;
    loop {
        match read_line(port, &mut pending, deadline)? {
            Some(l) if l.starts_with("Grbl") => break,
            Some(_) => continue,
            None => {
                return Err(Error::device(format!(
                    "no Grbl banner within {:.0} s: is it a Grbl board, at the right baud rate?",
                    timeout.as_secs_f64()
                )))
            }
        }
    }
    let mut inflight: VecDeque<(usize, usize)> = VecDeque::new(); // (line index, bytes)
    let mut used = 0usize;
    let mut next = 0usize;
    let mut rep = GrblReport::default();
    let mut last_reply = Instant::now();
    while next < lines.len() || !inflight.is_empty() {
        // The line and its newline must fit in the buffer, one byte kept spare: ≤ 127 bytes in flight.
        while next < lines.len() && used + lines[next].len() < GRBL_RX - 1 {
            let l = format!("{}\n", lines[next]);
            port.write_all(l.as_bytes())
                .map_err(|e| Error::device(format!("writing to Grbl failed: {e}")))?;
            used += l.len();
            rep.bytes += l.len();
            inflight.push_back((next, l.len()));
            next += 1;
        }
        let _ = port.flush();
        match read_line(port, &mut pending, Instant::now() + Duration::from_millis(50))? {
            Some(r) if r == "ok" => {
                if let Some((_, n)) = inflight.pop_front() {
                    used -= n;
                    rep.lines += 1;
                    progress(rep.bytes - used, total);
                }
                last_reply = Instant::now();
            }
            Some(r) if r.starts_with("error:") => {
                let code: u32 = r[6..].trim().parse().unwrap_or(0);
                let line = inflight.front().map(|(i, _)| lines[*i].clone()).unwrap_or_default();
                return Err(Error::device(format!(
                    "Grbl refused line `{line}`: error {code} ({})",
                    grbl_error(code)
                )));
            }
            Some(r) if r.starts_with("ALARM:") => {
                return Err(Error::device(format!(
                    "Grbl raised {r}: the machine stopped (clear it with $X after checking)"
                )));
            }
            Some(_) => {} // [MSG:…], <status>, banners
            None => {
                if last_reply.elapsed() > timeout {
                    return Err(Error::device(format!(
                        "Grbl stopped answering for {:.0} s",
                        timeout.as_secs_f64()
                    )));
                }
            }
        }
    }
    Ok(rep)
}

/// A simulated Grbl controller: banner on start, a 128-byte receive buffer, lines executed at `rate`
/// bytes per second (each answered `ok` as it is taken), overflow recorded.
pub struct GrblSim {
    /// Bytes per second.
    pub rate: f64,
}

/// What the Grbl simulator saw.
#[derive(Clone, Debug, Default)]
pub struct GrblSimReport {
    /// The executed lines, in order.
    pub executed: Vec<String>,
    /// Whether the receive buffer overflowed.
    pub overflowed: bool,
}

impl GrblSim {
    /// Serves `port` until `stop()` and nothing is left.
    pub fn run(&self, port: &mut (impl Read + Write), stop: impl Fn() -> bool) -> GrblSimReport {
        let mut rep = GrblSimReport::default();
        let _ = port.write_all(b"\r\nGrbl 1.1h ['$' for help]\r\n");
        let mut rx: VecDeque<u8> = VecDeque::new();
        let mut inbuf = [0u8; 1024];
        let mut credit = 0.0f64;
        let mut last = Instant::now();
        let mut line = Vec::new();
        while let Some(n) = super::sim::read_some(port, &mut inbuf) {
            for &b in &inbuf[..n] {
                if b == b'?' || b == b'!' || b == b'~' || b == 0x18 {
                    continue; // real-time bytes never enter the buffer
                }
                if rx.len() >= GRBL_RX {
                    rep.overflowed = true;
                    continue;
                }
                rx.push_back(b);
            }
            let now = Instant::now();
            credit += now.duration_since(last).as_secs_f64() * self.rate;
            last = now;
            let mut out = Vec::new();
            while credit >= 1.0 {
                let Some(b) = rx.pop_front() else { break };
                credit -= 1.0;
                if b == b'\n' {
                    rep.executed.push(String::from_utf8_lossy(&line).into_owned());
                    line.clear();
                    out.extend_from_slice(b"ok\r\n");
                } else {
                    line.push(b);
                }
            }
            if rx.is_empty() {
                credit = credit.min(1.0);
            }
            if !out.is_empty() {
                let _ = port.write_all(&out);
                let _ = port.flush();
            }
            if rx.is_empty() && stop() {
                break;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        rep
    }
}
