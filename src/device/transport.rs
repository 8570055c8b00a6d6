//! The link to a device, shared by every protocol: a serial port or pseudo-terminal that reads with
//! a timeout and writes ([`ReadWrite`]), and the reading of reply lines.

use crate::error::{Error, Result};
use std::io::{Read, Write};
use std::time::Instant;

/// A serial link: reads (with a timeout set) and writes bytes, and can say whether input is waiting,
/// so a streamer that must keep sending never sits in a read timeout.
pub trait ReadWrite: Read + Write {
    /// Bytes waiting to be read, if the link can tell without blocking.
    fn waiting(&mut self) -> Option<usize> {
        None
    }
}

#[cfg(unix)]
impl ReadWrite for serialport::TTYPort {
    fn waiting(&mut self) -> Option<usize> {
        serialport::SerialPort::bytes_to_read(self).ok().map(|n| n as usize)
    }
}

impl ReadWrite for Box<dyn serialport::SerialPort> {
    fn waiting(&mut self) -> Option<usize> {
        self.bytes_to_read().ok().map(|n| n as usize)
    }
}

/// Flushes (drains) `port`, going on when a signal interrupts the wait.
pub(crate) fn flush(port: &mut dyn ReadWrite) -> std::io::Result<()> {
    loop {
        match port.flush() {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            r => return r,
        }
    }
}

/// Whether an I/O error only means "nothing yet": a timeout, a would-block, or a signal (Ctrl-C)
/// interrupting the call — the caller then looks at its cancel flag and carries on.
pub(crate) fn is_wait(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted
    )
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
            Ok(0) => {
                return Err(Error::device(format!("the link to {who} was closed (is the cable unplugged?)")))
            }
            Ok(n) => pending.extend_from_slice(&b[..n]),
            Err(e) if is_wait(&e) => {}
            Err(e) => return Err(Error::device(format!("reading from {who} failed: {e}"))),
        }
    }
}
