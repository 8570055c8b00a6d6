//! Marlin's serial line protocol: line numbers and checksums, read as Marlin 2's command queue
//! reads them (`GCodeQueue::get_serial_commands`), and the messages it answers with.
//!
//! A numbered line is `N<n> <command>*<checksum>`, the checksum being the XOR of every byte before
//! the `*`. Marlin checks, in this order: that `n` is one more than the last line number it took
//! (except for `M110`, which sets the number: its own `N` word is the new last number); that a
//! checksum is present; that it matches. A line without `N` is taken as it is, outside the count.
//! A failed check answers `Error:<message><last>`, `Resend: <last + 1>` and `ok`, and drops what
//! was waiting in the receive buffer.

/// The XOR of every byte of `text`: Marlin's line checksum.
///
/// ```
/// assert_eq!(penplot::lang::marlin::checksum("N1 G28"), b"N1 G28".iter().fold(0, |a, b| a ^ b));
/// ```
pub fn checksum(text: &str) -> u8 {
    text.bytes().fold(0u8, |a, b| a ^ b)
}

/// `N<n> <command>*<checksum>` and its newline, as a host sends a line to Marlin.
///
/// ```
/// let line = penplot::lang::marlin::numbered(3, "G1 X1");
/// assert!(line.starts_with("N3 G1 X1*") && line.ends_with('\n'));
/// ```
pub fn numbered(n: usize, command: &str) -> String {
    let body = format!("N{n} {command}");
    format!("{body}*{}\n", checksum(&body))
}

/// Why Marlin refused a numbered line (and asked for it again).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineError {
    /// The number is not one more than the last line's.
    LineNumber,
    /// The checksum does not match.
    Checksum,
    /// A numbered line without a checksum.
    NoChecksum,
}

impl LineError {
    /// Marlin's message for it (`STR_ERR_*`), which the last good line's number follows.
    pub fn message(self) -> &'static str {
        match self {
            LineError::LineNumber => "Line Number is not Last Line Number+1, Last Line: ",
            LineError::Checksum => "checksum mismatch, Last Line: ",
            LineError::NoChecksum => "No Checksum with line number, Last Line: ",
        }
    }

    /// The whole answer: the error, the resend request and the `ok` Marlin sends after it.
    ///
    /// ```
    /// use penplot::lang::marlin::LineError;
    /// assert_eq!(
    ///     LineError::Checksum.reply(4),
    ///     "Error:checksum mismatch, Last Line: 4\nResend: 5\nok\n"
    /// );
    /// ```
    pub fn reply(self, last: i64) -> String {
        format!("Error:{}{last}\nResend: {}\nok\n", self.message(), last + 1)
    }
}

/// A line as Marlin's queue takes it: its command (number and checksum removed) and the line
/// number it carried, which becomes the last line number.
#[derive(Clone, Debug, PartialEq)]
pub struct Received<'a> {
    /// The command, trimmed: `G1 X10`.
    pub command: &'a str,
    /// The new last line number (`None`: an unnumbered line leaves it).
    pub number: Option<i64>,
}

/// Reads one received line (comments already removed) against the last line number, as Marlin
/// does.
///
/// ```
/// use penplot::lang::marlin::{numbered, receive, LineError};
/// let l = numbered(1, "G1 X5");
/// let r = receive(l.trim_end(), 0).unwrap();
/// assert_eq!((r.command, r.number), ("G1 X5", Some(1)));
/// assert_eq!(receive(l.trim_end(), 1), Err(LineError::LineNumber));
/// assert_eq!(receive("N1 G1 X5*0", 0), Err(LineError::Checksum));
/// // M110 sets the number, whatever the last one was: its own N word is the new last number.
/// assert_eq!(receive(numbered(7, "M110 N-1").trim_end(), 3).unwrap().number, Some(-1));
/// assert_eq!(receive("G28", 5).unwrap().number, None);
/// ```
pub fn receive(line: &str, last: i64) -> Result<Received<'_>, LineError> {
    let line = line.trim_start_matches(' ').trim_end();
    if !line.starts_with('N') {
        return Ok(Received { command: line, number: None });
    }
    let is_m110 = line.contains("M110");
    // For M110 the number is its own N word (the first `N` after the line number's).
    let n_at = if is_m110 { line.get(4..).and_then(|r| r.find('N')).map_or(0, |k| k + 4) } else { 0 };
    let n = leading_long(&line[n_at + 1..]);
    if n != last + 1 && !is_m110 {
        return Err(LineError::LineNumber);
    }
    let Some(star) = line.rfind('*') else { return Err(LineError::NoChecksum) };
    if leading_long(&line[star + 1..]) != i64::from(checksum(&line[..star])) {
        return Err(LineError::Checksum);
    }
    // The command follows the line number's digits.
    let body = &line[1..star];
    let digits = body.find(|c: char| !(c.is_ascii_digit() || c == '-' || c == '+')).unwrap_or(body.len());
    Ok(Received { command: body[digits..].trim(), number: Some(n) })
}

/// C's `strtol(s, nullptr, 10)`: leading blanks, a sign, digits; 0 when there are none.
fn leading_long(s: &str) -> i64 {
    let s = s.trim_start();
    let (neg, rest) = match s.as_bytes().first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let mut v: i64 = 0;
    for b in rest.bytes().take_while(u8::is_ascii_digit) {
        v = v.saturating_mul(10).saturating_add(i64::from(b - b'0'));
    }
    if neg {
        -v
    } else {
        v
    }
}

/// A command's letter and number (`G1 X5` → `('G', 1)`, `M280 P0` → `('M', 280)`), as Marlin's
/// parser finds the code to run; `None` when it does not start with a letter and a number.
///
/// ```
/// assert_eq!(penplot::lang::marlin::code("m105"), Some(('M', 105)));
/// assert_eq!(penplot::lang::marlin::code("G01 X1"), Some(('G', 1)));
/// assert_eq!(penplot::lang::marlin::code("hello"), None);
/// ```
pub fn code(command: &str) -> Option<(char, u32)> {
    let mut chars = command.trim_start().chars();
    let letter = chars.next()?.to_ascii_uppercase();
    let rest = chars.as_str().trim_start();
    let digits: &str = &rest[..rest.find(|c: char| !c.is_ascii_digit()).unwrap_or(rest.len())];
    if !letter.is_ascii_alphabetic() || digits.is_empty() {
        return None;
    }
    Some((letter, digits.parse().ok()?))
}

/// The number after `letter` among a command's words (`M280 P0 S90`, `'S'` → 90), if any.
///
/// ```
/// assert_eq!(penplot::lang::marlin::word("M280 P0 S90", 'S'), Some(90.0));
/// assert_eq!(penplot::lang::marlin::word("M280 P0", 'S'), None);
/// ```
pub fn word(command: &str, letter: char) -> Option<f64> {
    command
        .split_whitespace()
        .skip(1)
        .find_map(|w| w.strip_prefix(letter).or_else(|| w.strip_prefix(letter.to_ascii_lowercase())))
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|v| v.is_finite())
}

/// Removes a `;` comment, as Marlin's reader does before it looks at the line.
pub fn strip_comment(line: &str) -> &str {
    line.split(';').next().unwrap_or("")
}
