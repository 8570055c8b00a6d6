//! Emitters: SVG and PNG previews, HP-GL, and the page → plotter mapping; plus atomic file writing
//! so that no half-written output is ever left behind.

pub mod gcode;
pub mod hpgl;
pub mod pe;
mod plotter_map;
pub mod png;
pub mod svg;

pub use gcode::write_gcode;
pub use hpgl::{write_hpgl, HpglReport};
pub use pe::{write_hpgl2, PeBase};
pub use plotter_map::PlotterMap;
pub use png::write_png;
pub use svg::write_svg;

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// The output formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// SVG preview.
    Svg,
    /// PNG preview.
    Png,
    /// HP-GL for the device.
    Hpgl,
    /// G-code for the device.
    Gcode,
}

impl Format {
    /// The format of a path by its extension (`.svg`, `.png`, `.hpgl`/`.plt`/`.hpg`/`.hp`, `.gcode`/`.nc`).
    pub fn from_path(path: &str) -> Result<Format> {
        let ext = Path::new(path).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "svg" => Ok(Format::Svg),
            "png" => Ok(Format::Png),
            "hpgl" | "plt" | "hpg" | "hp" => Ok(Format::Hpgl),
            "gcode" | "nc" => Ok(Format::Gcode),
            _ => Err(Error::usage(format!(
                "{path}: unknown output format `.{ext}`: use .svg, .png, .hpgl/.plt or .gcode"
            ))),
        }
    }
}

/// Writes `bytes` to `path` atomically: into a temporary file in the same directory, then renamed,
/// so a failure never leaves a half-written file. `-` writes to standard output.
pub fn write_atomic(path: &str, bytes: &[u8]) -> Result<()> {
    if path == "-" {
        let mut out = std::io::stdout().lock();
        return out.write_all(bytes).and_then(|_| out.flush()).map_err(|e| Error::io("<stdout>", &e));
    }
    let target = Path::new(path);
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp =
        tempfile::NamedTempFile::new_in(dir).map_err(|e| Error::io(&dir.display().to_string(), &e))?;
    tmp.write_all(bytes).and_then(|_| tmp.flush()).map_err(|e| Error::io(path, &e))?;
    // Temporary files are private (0600); the output gets the usual mode, or the mode of the file
    // it replaces.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(target).map(|m| m.permissions().mode() & 0o7777).unwrap_or(0o644);
        let _ = std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(mode));
    }
    tmp.persist(target).map_err(|e| Error::io(path, &e.error))?;
    Ok(())
}
