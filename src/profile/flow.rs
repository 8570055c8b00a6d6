//! The flow control of a device's serial line: how the device paces the host.

use crate::error::{Error, Result};
use serde::Deserialize;

/// How the plotter paces the host. A profile's `serial.flow` and `--flow` name it.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub enum Flow {
    /// `ESC.B` buffer queries.
    #[serde(rename = "buffer-query", alias = "buffer")]
    BufferQuery,
    /// Xon/Xoff (DC1/DC3) from the plotter.
    #[serde(rename = "xonxoff", alias = "xon-xoff", alias = "software")]
    XonXoff,
    /// RTS/CTS lines.
    #[serde(rename = "hardware", alias = "rts-cts", alias = "rtscts")]
    Hardware,
    /// ENQ/ACK handshake.
    #[serde(rename = "enq-ack", alias = "enqack")]
    EnqAck,
    /// Grbl character counting.
    #[serde(rename = "grbl")]
    Grbl,
    /// Marlin line numbers and checksums, one line at a time.
    #[serde(rename = "marlin")]
    Marlin,
    /// EiBotBoard: one command at a time, each answered `OK` once queued.
    #[serde(rename = "ebb")]
    Ebb,
}

impl Flow {
    /// The flow named as in profiles and `--flow`: `buffer-query`, `xonxoff`, `hardware`, `enq-ack`,
    /// `grbl`, `marlin` (any case, with the aliases `buffer`, `xon-xoff`, `software`, `rts-cts`,
    /// `enqack`).
    ///
    /// ```
    /// use penplot::profile::Flow;
    /// assert_eq!(Flow::parse("XON-XOFF").unwrap(), Flow::XonXoff);
    /// assert!(Flow::parse("carrier-pigeon").is_err());
    /// ```
    pub fn parse(name: &str) -> Result<Flow> {
        Ok(match name.to_ascii_lowercase().as_str() {
            "buffer-query" | "buffer" => Flow::BufferQuery,
            "xonxoff" | "xon-xoff" | "software" => Flow::XonXoff,
            "hardware" | "rts-cts" | "rtscts" => Flow::Hardware,
            "enq-ack" | "enqack" => Flow::EnqAck,
            "grbl" => Flow::Grbl,
            "marlin" => Flow::Marlin,
            "ebb" => Flow::Ebb,
            other => {
                return Err(Error::usage(format!(
                    "unknown flow control `{other}`: use buffer-query, xonxoff, hardware, enq-ack, grbl, marlin or ebb"
                )))
            }
        })
    }

    /// The profile name of the flow.
    pub fn name(self) -> &'static str {
        match self {
            Flow::BufferQuery => "buffer-query",
            Flow::XonXoff => "xonxoff",
            Flow::Hardware => "hardware",
            Flow::EnqAck => "enq-ack",
            Flow::Grbl => "grbl",
            Flow::Marlin => "marlin",
            Flow::Ebb => "ebb",
        }
    }

    /// Whether the flow is a G-code controller's (Grbl, Marlin) rather than an HP-GL plotter's.
    pub fn is_gcode(self) -> bool {
        matches!(self, Flow::Grbl | Flow::Marlin)
    }
}
