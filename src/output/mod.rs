//! Emitters: SVG and PNG previews, HP-GL, and the page → plotter mapping; plus atomic file writing
//! so that no half-written output is ever left behind.

pub mod ebb;
pub mod gcode;
pub mod hpgl;
pub mod pe;
pub mod png;
pub mod svg;

pub use crate::profile::PlotterMap;
pub use gcode::write_gcode;
pub use hpgl::{write_hpgl, HpglReport};
pub use pe::{write_hpgl2, PeBase};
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
        if path == "-" {
            return Ok(Format::Svg);
        }
        let ext = Path::new(path).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "svg" => Ok(Format::Svg),
            "png" => Ok(Format::Png),
            "hpgl" | "plt" | "hpg" | "hp" => Ok(Format::Hpgl),
            "gcode" | "nc" | "ngc" => Ok(Format::Gcode),
            "" => Err(Error::usage(format!(
                "{path}: no extension to pick the output format: name it .svg, .png, .hpgl/.plt or .gcode (or - for SVG on standard output)"
            ))),
            _ => Err(Error::usage(format!(
                "{path}: unknown output format `.{ext}`: use .svg, .png, .hpgl/.plt or .gcode (or - for SVG on standard output)"
            ))),
        }
    }
}

/// Temporary files being written by [`write_atomic`], so that a program stopped by a signal can
/// remove them ([`remove_partial_files`]) instead of leaving `.tmp` files behind.
static PARTIAL_FILES: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A temporary file's entry in [`PARTIAL_FILES`], removed when the write ends either way.
struct Partial(std::path::PathBuf);

impl Partial {
    fn register(path: &Path) -> Partial {
        if let Ok(mut v) = PARTIAL_FILES.lock() {
            v.push(path.to_path_buf());
        }
        Partial(path.to_path_buf())
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if let Ok(mut v) = PARTIAL_FILES.lock() {
            v.retain(|p| p != &self.0);
        }
    }
}

/// Removes the temporary files of writes still under way: for a signal handler that is about to
/// end the program (the library itself never exits). Finished outputs are never touched.
pub fn remove_partial_files() {
    let paths = match PARTIAL_FILES.lock() {
        Ok(mut v) => std::mem::take(&mut *v),
        Err(_) => return,
    };
    for p in paths {
        let _ = std::fs::remove_file(p);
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
    // The temporary file's own name is no business of the user's: the message names the folder.
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound if !dir.is_dir() => Error::input(format!(
            "{path}: the folder {} does not exist (create it, or write elsewhere)",
            dir.display()
        )),
        kind => Error::io(&dir.display().to_string(), &std::io::Error::from(kind)),
    })?;
    let _partial = Partial::register(tmp.path());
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_files_are_removed_on_request_and_finished_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        // A write under way: its temporary file is registered until the write ends.
        let tmp = tempfile::NamedTempFile::new_in(dir.path()).unwrap();
        let (_, path) = tmp.keep().unwrap();
        let guard = Partial::register(&path);
        write_atomic(dir.path().join("done.svg").to_str().unwrap(), b"<svg/>").unwrap();
        remove_partial_files();
        assert!(!path.exists(), "the partial file is gone");
        assert_eq!(std::fs::read(dir.path().join("done.svg")).unwrap(), b"<svg/>");
        drop(guard);
        assert!(PARTIAL_FILES.lock().unwrap().iter().all(|p| p != &path));
    }
}
