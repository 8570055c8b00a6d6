//! A simulated HP-GL plotter: a buffer of the profile's size that fills as bytes arrive and empties
//! at the plotting rate, answers the device-control queries (`ESC.B` free space, `ESC.L` size, `ESC.E`
//! error, `ESC.O` status) and `OI`, records an overflow when abused, and at the end interprets what it
//! plotted with the project's own HP-GL reader.

use std::collections::VecDeque;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// How the simulated plotter behaves.
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// Buffer size in bytes.
    pub buffer: usize,
    /// Bytes plotted per second (the buffer drains at this rate); 0 plots instantly.
    pub rate: f64,
    /// The model name `OI` answers.
    pub model: String,
}

/// What the simulator saw.
#[derive(Clone, Debug, Default)]
pub struct SimReport {
    /// Every plot byte, in the order plotted.
    pub plotted: Vec<u8>,
    /// Whether the buffer ever overflowed.
    pub overflowed: bool,
    /// The largest buffer fill seen.
    pub max_fill: usize,
}

/// A simulated plotter on one end of a link.
pub struct Simulator {
    config: SimConfig,
}

impl Simulator {
    /// A simulator with `config`.
    pub fn new(config: SimConfig) -> Simulator {
        Simulator { config }
    }

    /// Serves `port` until `stop()` returns true and the buffer is empty, or the link closes.
    pub fn run(&self, port: &mut (impl Read + Write), stop: impl Fn() -> bool) -> SimReport {
        let mut rep = SimReport::default();
        let mut buf: VecDeque<u8> = VecDeque::with_capacity(self.config.buffer);
        let mut error = 0u32;
        let mut esc: Option<Vec<u8>> = None;
        let mut tail = [0u8; 2];
        let mut credit = 0.0f64;
        let mut last = Instant::now();
        let mut inbuf = [0u8; 4096];
        while let Some(n) = read_some(port, &mut inbuf) {
            let mut replies: Vec<u8> = Vec::new();
            for &b in &inbuf[..n] {
                if let Some(seq) = esc.as_mut() {
                    seq.push(b);
                    if seq.len() == 2 {
                        let cmd = seq[1];
                        let reply = match cmd {
                            b'B' => Some(self.config.buffer - buf.len()),
                            b'L' => Some(self.config.buffer),
                            b'E' => {
                                let e = error as usize;
                                error = 0;
                                Some(e)
                            }
                            b'O' => Some(if buf.is_empty() { 8 } else { 0 }),
                            b'K' => {
                                buf.clear();
                                None
                            }
                            _ => None,
                        };
                        if let Some(v) = reply {
                            replies.extend_from_slice(format!("{v}\r").as_bytes());
                        }
                        // Instructions with parameters run to ':'; the queries end here.
                        if matches!(cmd, b'B' | b'L' | b'E' | b'O' | b'K' | b'R' | b'(' | b')') {
                            esc = None;
                        }
                    } else if b == b':' || seq.len() > 32 {
                        esc = None;
                    }
                    continue;
                }
                if b == 0x1b {
                    esc = Some(Vec::new());
                    continue;
                }
                if buf.len() >= self.config.buffer {
                    rep.overflowed = true;
                    error = 16;
                    continue;
                }
                buf.push_back(b);
                rep.max_fill = rep.max_fill.max(buf.len());
            }
            if !replies.is_empty() {
                let _ = port.write_all(&replies);
                let _ = port.flush();
            }
            // Plot: drain the buffer at the rate.
            let now = Instant::now();
            credit += if self.config.rate > 0.0 {
                now.duration_since(last).as_secs_f64() * self.config.rate
            } else {
                f64::INFINITY
            };
            last = now;
            let mut model_reply = false;
            while credit >= 1.0 && !buf.is_empty() {
                let b = buf.pop_front().unwrap_or(b';');
                credit -= 1.0;
                rep.plotted.push(b);
                if tail == [b'O', b'I'] && (b == b';' || b.is_ascii_alphabetic()) {
                    model_reply = true;
                }
                tail = [tail[1], b.to_ascii_uppercase()];
            }
            if credit.is_infinite() || buf.is_empty() {
                credit = credit.min(self.config.rate.max(1.0));
            }
            if model_reply {
                let _ = port.write_all(format!("{}\r", self.config.model).as_bytes());
            }
            if buf.is_empty() && stop() {
                break;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        rep
    }
}

/// Reads what the link has: `Some(0)` when nothing arrived before the port's timeout (or it would
/// block), `None` when the link is closed or failed, so a simulator's loop stops.
pub(crate) fn read_some(port: &mut impl Read, buf: &mut [u8]) -> Option<usize> {
    match port.read(buf) {
        Ok(n) => Some(n),
        Err(e) if e.kind() == std::io::ErrorKind::TimedOut || e.kind() == std::io::ErrorKind::WouldBlock => {
            Some(0)
        }
        Err(_) => None,
    }
}
