//! Marlin streaming: every line numbered and checksummed (`N<n> <cmd>*<xor>`), `M110 N0` to reset
//! the counter, `Resend: N` answered by sending again from line N, `echo:busy: processing` taken as a
//! keep-alive, one line in flight at a time (Marlin acknowledges each with `ok`). The simulated
//! Marlin checks the checksums and line numbers and, seeded, corrupts bytes on the way in so that the
//! resend path is exercised.

use crate::error::{Error, Result};
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// `N<n> <cmd>*<checksum>`, the checksum being the XOR of every byte before `*`.
pub fn numbered(n: usize, cmd: &str) -> String {
    let body = format!("N{n} {cmd}");
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("{body}*{sum}\n")
}

fn read_line(
    port: &mut dyn super::stream::ReadWrite,
    pending: &mut Vec<u8>,
    deadline: Instant,
) -> Result<Option<String>> {
    super::stream::read_protocol_line(port, pending, deadline, "Marlin")
}

/// What a Marlin stream reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MarlinReport {
    /// Lines acknowledged.
    pub lines: usize,
    /// Lines sent again after `Resend:`.
    pub resent: usize,
}

/// Streams G-code to Marlin with line numbers and checksums.
pub fn stream_marlin(
    port: &mut dyn super::stream::ReadWrite,
    text: &str,
    timeout: Duration,
    mut progress: impl FnMut(usize, usize),
) -> Result<MarlinReport> {
    let mut lines: Vec<String> = vec!["M110 N0".into()];
    lines.extend(
        text.lines().map(|l| l.split(';').next().unwrap_or("").trim().to_string()).filter(|l| !l.is_empty()),
    );
    let mut pending = Vec::new();
    let mut rep = MarlinReport::default();
    let mut i = 0usize; // index into `lines`; line number N = i (M110 N0 is line 0)
    let total = lines.len();
    while i < lines.len() {
        // Line 0 is `N0 M110 N0*…`: it resets Marlin's counter, checksummed like the rest.
        let msg = numbered(i, &lines[i]);
        port.write_all(msg.as_bytes())
            .and_then(|_| port.flush())
            .map_err(|e| Error::device(format!("writing to Marlin failed: {e}")))?;
        let mut deadline = Instant::now() + timeout;
        loop {
            match read_line(port, &mut pending, deadline)? {
                Some(r) if r.starts_with("ok") => {
                    i += 1;
                    rep.lines += 1;
                    progress(i, total);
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
                        .unwrap_or(i);
                    if n > i {
                        return Err(Error::device(format!(
                            "Marlin asked to resend line {n}, but line {i} was the last sent"
                        )));
                    }
                    // Marlin follows a resend request with an `ok` for the bad line: skip it.
                    let _ = read_line(port, &mut pending, Instant::now() + Duration::from_millis(200))?;
                    i = n;
                    rep.resent += 1;
                    break;
                }
                Some(r) if r.contains("busy") => deadline = Instant::now() + timeout, // keep-alive
                Some(r) if r.starts_with("Error") || r.starts_with("error") => {
                    if r.contains("checksum") || r.contains("Line Number") || r.contains("line number") {
                        continue; // the Resend that follows handles it
                    }
                    return Err(Error::device(format!("Marlin reported `{r}` at line {i} (`{}`)", lines[i])));
                }
                Some(_) => {} // echo:, start banners
                None => {
                    return Err(Error::device(format!(
                        "Marlin did not answer line {i} within {:.0} s",
                        timeout.as_secs_f64()
                    )))
                }
            }
        }
    }
    Ok(rep)
}

/// A simulated Marlin: checks line numbers and checksums, asks for resends, optionally corrupting
/// one incoming byte in `corrupt_every` lines (seeded), and records the commands it executed.
pub struct MarlinSim {
    /// Corrupt a byte of about one line in this many (0: never).
    pub corrupt_every: u64,
    /// Seed for the corruption.
    pub seed: u64,
}

impl MarlinSim {
    /// Serves `port` until `stop()`.
    pub fn run(&self, port: &mut (impl Read + Write), stop: impl Fn() -> bool) -> Vec<String> {
        let mut executed = Vec::new();
        let mut expected = 0usize;
        let mut rng = crate::fractal::Rng(self.seed);
        let mut line = Vec::new();
        let mut inbuf = [0u8; 1024];
        let _ = port.write_all(b"start\necho: External Reset\n");
        while let Some(n) = super::sim::read_some(port, &mut inbuf) {
            for &b0 in &inbuf[..n] {
                if b0 != b'\n' {
                    line.push(b0);
                    continue;
                }
                let mut l = std::mem::take(&mut line);
                if self.corrupt_every > 0 && (rng.next_f64() * self.corrupt_every as f64) < 1.0 && l.len() > 3
                {
                    let k = (rng.next_f64() * (l.len() - 1) as f64) as usize;
                    l[k] ^= 0x04;
                }
                let text = String::from_utf8_lossy(&l).into_owned();
                let reply = if let Some((body, sum)) = text.rsplit_once('*') {
                    let ok_sum = sum.trim().parse::<u8>().ok() == Some(body.bytes().fold(0u8, |a, b| a ^ b));
                    let num = body
                        .strip_prefix('N')
                        .and_then(|r| r.split_whitespace().next())
                        .and_then(|s| s.parse::<usize>().ok());
                    let cmd = body.split_once(' ').map(|x| x.1).unwrap_or("");
                    match (ok_sum, num) {
                        (true, Some(_)) if cmd.starts_with("M110") => {
                            expected = 1;
                            "ok\n".to_string()
                        }
                        (true, Some(nn)) if nn == expected => {
                            executed.push(body.split_once(' ').map(|x| x.1).unwrap_or("").to_string());
                            expected += 1;
                            "ok\n".to_string()
                        }
                        (true, Some(nn)) if nn < expected => "ok\n".to_string(), // a duplicate: already done
                        _ => format!(
                            "Error:checksum mismatch, Last Line: {}\nResend: {expected}\nok\n",
                            expected.saturating_sub(1)
                        ),
                    }
                } else {
                    format!(
                        "Error:No Checksum with line number, Last Line: {}\nResend: {expected}\nok\n",
                        expected.saturating_sub(1)
                    )
                };
                let _ = port.write_all(reply.as_bytes());
                let _ = port.flush();
            }
            if stop() {
                break;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        executed
    }
}
