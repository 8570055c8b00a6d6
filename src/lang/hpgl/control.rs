//! HP-GL device control: the `ESC . X params :` sequences (and `ESC %…`, `ESC E`) a plotter's serial
//! interface takes out of the stream before its buffer, and their parameters.

/// Device-control commands that take parameters, ended by `:`.
const ESC_WITH_PARAMS: &[u8] = b"@HIMNPST";

/// The device-control sequence in progress.
#[derive(Clone, Debug, Default)]
struct Escape {
    /// Bytes after ESC.
    seq: Vec<u8>,
}

/// What [`DeviceControl::feed`] made of a byte.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Control {
    /// The byte is not part of a device-control sequence.
    Pass,
    /// The byte belongs to a sequence still in progress.
    Pending,
    /// A sequence is complete: its command letter (0 for other escapes) and parameters.
    Complete(u8, Vec<u8>),
}

/// The device-control layer alone (`ESC . X params :`, `ESC %…`, `ESC E`): what a plotter's serial
/// interface takes out of the stream before its buffer. The simulated plotter uses it on received
/// bytes; [`super::Interpreter`] uses it on the bytes it reads.
#[derive(Clone, Debug, Default)]
pub struct DeviceControl {
    esc: Option<Escape>,
}

impl DeviceControl {
    /// A new layer, outside any sequence.
    pub fn new() -> DeviceControl {
        DeviceControl::default()
    }

    /// Whether a sequence is in progress.
    pub fn active(&self) -> bool {
        self.esc.is_some()
    }

    /// Forgets a sequence in progress (a power cycle).
    pub fn reset(&mut self) {
        self.esc = None;
    }

    /// Takes one byte.
    ///
    /// ```
    /// use penplot::lang::hpgl::{Control, DeviceControl};
    /// let mut dc = DeviceControl::new();
    /// let got: Vec<Control> = b"\x1b.I81;;17:P".iter().map(|&b| dc.feed(b)).collect();
    /// assert_eq!(got[9], Control::Complete(b'I', b"81;;17".to_vec()));
    /// assert_eq!(got[10], Control::Pass);
    /// ```
    pub fn feed(&mut self, b: u8) -> Control {
        let Some(e) = self.esc.as_mut() else {
            if b == 0x1b {
                self.esc = Some(Escape::default());
                return Control::Pending;
            }
            return Control::Pass;
        };
        e.seq.push(b);
        let seq = &e.seq;
        let done = match seq[0] {
            b'.' if seq.len() == 1 => None,
            b'.' if seq.len() == 2 && !ESC_WITH_PARAMS.contains(&seq[1].to_ascii_uppercase()) => {
                Some((seq[1].to_ascii_uppercase(), Vec::new()))
            }
            b'.' if seq.len() == 2 => None,
            b'.' if b == b':' || seq.len() > 40 => {
                let end = if b == b':' { seq.len() - 1 } else { seq.len() };
                Some((seq[1].to_ascii_uppercase(), seq[2..end].to_vec()))
            }
            b'.' => None,
            // PCL: `ESC % [-]digits letter`, `ESC E` and other two-byte escapes.
            b'%' if seq.len() == 1 || b.is_ascii_digit() || b == b'-' => {
                if seq.len() > 12 {
                    Some((0, Vec::new()))
                } else {
                    None
                }
            }
            _ => Some((0, Vec::new())),
        };
        match done {
            Some((cmd, params)) => {
                self.esc = None;
                Control::Complete(cmd, params)
            }
            None => Control::Pending,
        }
    }
}

/// A device-control instruction's parameters (`ESC.I81;;17:` → `[Some(81), None, Some(17)]`):
/// separated by `;`, an empty one the plotter's default, one that is not a whole number `None`.
///
/// ```
/// use penplot::lang::hpgl::control_params;
/// assert_eq!(control_params(b"81;;17"), [Some(81), None, Some(17)]);
/// assert_eq!(control_params(b""), [None]);
/// ```
pub fn control_params(params: &[u8]) -> Vec<Option<i64>> {
    String::from_utf8_lossy(params).split(';').map(|p| p.trim().parse().ok()).collect()
}
