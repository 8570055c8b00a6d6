//! HP-GL streaming by buffer query: ask `ESC.B` for the free buffer space, send at most
//! `free − reserve` bytes cut at instruction ends, ask again. A stall is measured from the last
//! change of the free space (a slow plot is not a stall).

use crate::error::{Error, Result};
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// Streaming settings.
#[derive(Clone, Debug)]
pub struct StreamOptions {
    /// Bytes kept free in the plotter's buffer.
    pub reserve: usize,
    /// Longest instruction sent in one piece (longer `PD`/`PU`/`PA`/`PR` are re-issued in parts).
    pub max_instruction: usize,
    /// How long the free space may stay unchanged, with data waiting, before the plotter is
    /// considered stalled.
    pub stall: Duration,
    /// How long to wait for a reply line.
    pub reply_timeout: Duration,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            reserve: 128,
            max_instruction: 512,
            stall: Duration::from_secs(30),
            reply_timeout: Duration::from_secs(3),
        }
    }
}

/// What a finished stream reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StreamReport {
    /// Plot bytes sent (device-control queries not counted).
    pub bytes: usize,
    /// `ESC.B` queries made.
    pub queries: usize,
    /// The smallest free space the plotter reported.
    pub min_free: usize,
}

/// Splits HP-GL into instructions that can be sent separately: each mnemonic with its parameters
/// (and terminator), with coordinate lists longer than `max` bytes re-issued under the same mnemonic
/// in parts of whole coordinate pairs.
pub fn split_instructions(data: &[u8], max: usize) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let n = data.len();
    let mut i = 0;
    while i < n {
        let start = i;
        // Mnemonic (two letters), then everything up to the next letter or after a `;`.
        i += 2.min(n - i);
        while i < n && !data[i].is_ascii_alphabetic() {
            if data[i] == b';' {
                i += 1;
                break;
            }
            i += 1;
        }
        let ins = &data[start..i];
        if ins.len() <= max || ins.len() < 3 {
            out.push(ins.to_vec());
            continue;
        }
        // Re-issue long coordinate lists in pairs: "PD1,2,3,4" → "PD1,2" "PD3,4".
        let (mn, rest) = ins.split_at(2);
        let text = String::from_utf8_lossy(rest);
        let nums: Vec<&str> = text.trim_end_matches(';').split(',').collect();
        let mut part = mn.to_vec();
        for pair in nums.chunks(2) {
            let s = pair.join(",");
            if part.len() > 2 && part.len() + s.len() + 1 > max {
                out.push(std::mem::replace(&mut part, mn.to_vec()));
            }
            if part.len() > 2 {
                part.push(b',');
            }
            part.extend_from_slice(s.as_bytes());
        }
        if part.len() > 2 {
            out.push(part);
        }
    }
    out
}

fn read_line(port: &mut dyn ReadWrite, timeout: Duration) -> Result<String> {
    let deadline = Instant::now() + timeout;
    let mut line = Vec::new();
    let mut b = [0u8; 1];
    while Instant::now() < deadline {
        match port.read(&mut b) {
            Ok(1) => {
                if b[0] == b'\r' || b[0] == b'\n' {
                    if line.is_empty() {
                        continue;
                    }
                    return Ok(String::from_utf8_lossy(&line).into_owned());
                }
                line.push(b[0]);
                if line.len() > 64 {
                    return Err(Error::device(format!(
                        "garbled reply from the plotter: {:?}",
                        String::from_utf8_lossy(&line)
                    )));
                }
            }
            Ok(_) => {}
            Err(e)
                if e.kind() == std::io::ErrorKind::TimedOut || e.kind() == std::io::ErrorKind::WouldBlock => {
            }
            Err(e) => return Err(Error::device(format!("reading from the plotter failed: {e}"))),
        }
    }
    Err(Error::device(format!(
        "the plotter did not answer within {:.1} s (check the cable, the baud rate and that it is on)",
        timeout.as_secs_f64()
    )))
}

/// A serial link: anything that reads and writes bytes (with a read timeout set).
pub trait ReadWrite: Read + Write {}
impl<T: Read + Write> ReadWrite for T {}

fn query(port: &mut dyn ReadWrite, q: &[u8], timeout: Duration) -> Result<usize> {
    port.write_all(q)
        .and_then(|_| port.flush())
        .map_err(|e| Error::device(format!("writing to the plotter failed: {e}")))?;
    let line = read_line(port, timeout)?;
    line.trim()
        .parse::<usize>()
        .map_err(|_| Error::device(format!("unexpected reply `{}` to a buffer query", line.trim())))
}

/// Streams HP-GL by buffer query, calling `progress(sent, total)` as bytes go out. Checks `ESC.E`
/// (RS-232 errors, 16 = buffer overflow) after the stream.
pub fn stream_hpgl(
    port: &mut dyn ReadWrite,
    data: &[u8],
    opts: &StreamOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<StreamReport> {
    // The buffer size from the plotter itself (ESC.L), rather than trusting the profile.
    let size = query(port, b"\x1b.L", opts.reply_timeout)?;
    if size <= opts.reserve + 16 {
        return Err(Error::device(format!(
            "the plotter's buffer ({size} bytes) is smaller than the reserve of {} bytes",
            opts.reserve
        )));
    }
    let chunks = split_instructions(data, opts.max_instruction.min(size - opts.reserve).max(16));
    let total: usize = chunks.iter().map(|c| c.len()).sum();
    let mut report = StreamReport { min_free: size, ..StreamReport::default() };
    let mut next = 0;
    let mut last_free = usize::MAX;
    let mut last_change = Instant::now();
    while next < chunks.len() {
        let free = query(port, b"\x1b.B", opts.reply_timeout)?;
        report.queries += 1;
        report.min_free = report.min_free.min(free);
        if free != last_free {
            last_free = free;
            last_change = Instant::now();
        }
        let mut budget = free.saturating_sub(opts.reserve);
        let mut batch = Vec::new();
        while next < chunks.len() && chunks[next].len() <= budget {
            budget -= chunks[next].len();
            batch.extend_from_slice(&chunks[next]);
            next += 1;
        }
        if batch.is_empty() {
            if last_change.elapsed() > opts.stall {
                return Err(Error::device(format!(
                    "the plotter stopped taking data ({} bytes free for {:.0} s): is the paper lever up or VIEW pressed?",
                    free,
                    last_change.elapsed().as_secs_f64()
                )));
            }
            std::thread::sleep(Duration::from_millis(10));
            continue;
        }
        port.write_all(&batch)
            .and_then(|_| port.flush())
            .map_err(|e| Error::device(format!("writing to the plotter failed: {e}")))?;
        report.bytes += batch.len();
        progress(report.bytes, total);
    }
    let err = query(port, b"\x1b.E", opts.reply_timeout)?;
    if err != 0 {
        return Err(Error::device(format!(
            "the plotter reports RS-232 error {err}{}",
            if err == 16 { " (input buffer overflow)" } else { "" }
        )));
    }
    Ok(report)
}

/// Reads one `\n`-terminated line for a line-based protocol (Grbl, Marlin), keeping any bytes past it
/// in `pending`; `None` when `deadline` passes first. `who` names the device in errors.
pub(crate) fn read_protocol_line(
    port: &mut dyn ReadWrite,
    pending: &mut Vec<u8>,
    deadline: Instant,
    who: &str,
) -> Result<Option<String>> {
    let mut b = [0u8; 64];
    loop {
        if let Some(i) = pending.iter().position(|&c| c == b'\n') {
            let line: Vec<u8> = pending.drain(..=i).collect();
            return Ok(Some(String::from_utf8_lossy(&line).trim().to_string()));
        }
        if Instant::now() >= deadline {
            return Ok(None);
        }
        match port.read(&mut b) {
            Ok(n) => pending.extend_from_slice(&b[..n]),
            Err(e)
                if e.kind() == std::io::ErrorKind::TimedOut || e.kind() == std::io::ErrorKind::WouldBlock => {
            }
            Err(e) => return Err(Error::device(format!("reading from {who} failed: {e}"))),
        }
    }
}
