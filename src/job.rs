//! The jobs behind the commands: load an input into a drawing, optimise it, emit it. The binary only
//! parses arguments and prints; tests call these functions directly.

use crate::error::{Error, Result};
use crate::geom::Drawing;
use crate::input::parse_hpgl;
use crate::ops::{self, Stats};
use crate::output::{self, Format, PlotterMap};
use crate::profile::{Language, Profile};
use crate::scene::Scene;
use std::path::Path;

/// The device used when HP-GL is written without `--device`.
pub const DEFAULT_DEVICE: &str = "hp7475a";

/// Options shared by the commands.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// `--device`: a profile name or path.
    pub device: Option<String>,
    /// `--paper`: one of the device's papers.
    pub paper: Option<String>,
    /// `--tolerance` in mm (scenes only).
    pub tolerance: Option<f64>,
    /// Whether to reorder strokes (on by default; `--no-optimize` turns it off).
    pub optimize: bool,
}

/// The kinds of input, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// A scene (`.toml`).
    Scene,
    /// HP-GL (`.hpgl`, `.plt`, `.hp`, `.hpg`).
    Hpgl,
}

/// The input kind of a path.
pub fn input_kind(path: &str) -> Result<InputKind> {
    let ext = Path::new(path).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "toml" => Ok(InputKind::Scene),
        "hpgl" | "plt" | "hp" | "hpg" => Ok(InputKind::Hpgl),
        _ if path == "-" => Ok(InputKind::Scene),
        "svg" | "gcode" | "nc" => Err(Error::usage(format!(
            "{path}: reading .{ext} files is not supported by this version yet: give a scene (.toml) or HP-GL (.hpgl, .plt)"
        ))),
        _ => Err(Error::usage(format!("{path}: unknown input type `.{ext}`: give a scene (.toml) or HP-GL (.hpgl, .plt)"))),
    }
}

/// The device profile named in the options, if any.
pub fn device(opts: &Options) -> Result<Option<Profile>> {
    opts.device.as_deref().map(Profile::find).transpose()
}

fn read_input(path: &str) -> Result<Vec<u8>> {
    if path == "-" {
        let mut buf = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin(), &mut buf).map_err(|e| Error::io("<stdin>", &e))?;
        return Ok(buf);
    }
    std::fs::read(path).map_err(|e| Error::io(path, &e))
}

/// What loading an input gives.
#[derive(Clone, Debug, Default)]
pub struct Loaded {
    /// The drawing, in page millimetres.
    pub drawing: Drawing,
    /// Warnings for the user (unsupported instructions and the like).
    pub warnings: Vec<String>,
    /// Similarity dimensions of the scene's self-similar items: `(item, D)`.
    pub dimensions: Vec<(String, f64)>,
}

/// Loads an input into a drawing in page millimetres, optimised unless the options say not.
/// Warnings (such as unsupported HP-GL instructions) are returned for the caller to show.
pub fn load(path: &str, opts: &Options) -> Result<(Drawing, Vec<String>)> {
    load_full(path, opts).map(|l| (l.drawing, l.warnings))
}

/// [`load`], with the scene's similarity dimensions.
pub fn load_full(path: &str, opts: &Options) -> Result<Loaded> {
    let kind = input_kind(path)?;
    let bytes = read_input(path)?;
    let mut warnings = Vec::new();
    let mut dimensions = Vec::new();
    let mut drawing = match kind {
        InputKind::Scene => {
            let text = String::from_utf8(bytes)
                .map_err(|_| Error::input(format!("{path}: not a text file (a scene is UTF-8 TOML)")))?;
            let scene = Scene::parse(&text, path)?;
            dimensions = scene.items.iter().filter_map(|i| i.dimension.map(|d| (i.label.clone(), d))).collect();
            scene.render(opts.tolerance)?
        }
        InputKind::Hpgl => {
            let plot = parse_hpgl(&bytes);
            if !plot.unsupported.is_empty() {
                let list: Vec<String> = plot.unsupported.iter().map(|(k, n)| format!("{k}×{n}")).collect();
                warnings.push(format!(
                    "{path}: skipped HP-GL instructions this reader does not draw: {}",
                    list.join(", ")
                ));
            }
            match device(opts)? {
                Some(p) => {
                    let paper = p.paper(opts.paper.as_deref())?;
                    let page = crate::geom::PageSize::new(
                        (paper.x_range[1] - paper.x_range[0]) as f64 * p.unit_mm,
                        (paper.y_range[1] - paper.y_range[0]) as f64 * p.unit_mm,
                    );
                    let map = PlotterMap::new(&p, paper, page);
                    plot.to_drawing(Some((&map, page)), p.unit_mm)
                }
                None => plot.to_drawing(None, Profile::find(DEFAULT_DEVICE)?.unit_mm),
            }
        }
    };
    if opts.optimize && kind == InputKind::Scene {
        ops::sort_drawing(&mut drawing);
    }
    Ok(Loaded { drawing, warnings, dimensions })
}

/// HP-GL for a drawing on a device (default [`DEFAULT_DEVICE`]), with warnings about clipping.
pub fn to_hpgl(drawing: &Drawing, opts: &Options) -> Result<(String, Vec<String>)> {
    let profile = match device(opts)? {
        Some(p) => p,
        None => Profile::find(DEFAULT_DEVICE)?,
    };
    if profile.language == Language::Gcode {
        return Err(Error::usage(format!("device `{}` speaks G-code: write a .gcode file", profile.name)));
    }
    let paper = profile.paper(opts.paper.as_deref())?;
    let map = PlotterMap::new(&profile, paper, drawing.page);
    let (text, report) = output::write_hpgl(drawing, &profile, &map);
    let mut warnings = Vec::new();
    if report.clipped_segments > 0 {
        warnings.push(format!(
            "{} segment(s) lie outside the {} paper's plottable area of {} and were clipped",
            report.clipped_segments, paper.name, profile.name
        ));
    }
    Ok((text, warnings))
}

/// Renders a drawing into the bytes of the format `out` names.
pub fn emit(
    drawing: &Drawing,
    out: &str,
    opts: &Options,
    travel: bool,
    dpi: f64,
) -> Result<(Vec<u8>, Vec<String>)> {
    match Format::from_path(out)? {
        Format::Svg => Ok((output::write_svg(drawing, travel).into_bytes(), Vec::new())),
        Format::Png => Ok((output::write_png(drawing, dpi, travel)?, Vec::new())),
        Format::Hpgl => to_hpgl(drawing, opts).map(|(t, w)| (t.into_bytes(), w)),
        Format::Gcode => Err(Error::usage(format!(
            "{out}: G-code output is not supported by this version yet: write .hpgl, .svg or .png"
        ))),
    }
}

/// Statistics of a drawing; with a device, the plot-time estimate and the size of its plotter file.
pub fn stats(drawing: &Drawing, opts: &Options) -> Result<Stats> {
    let mut s = Stats::of(drawing);
    if let Some(p) = device(opts)? {
        s.plot_time_s = Some(ops::plot_time(drawing, &p.speed));
        let (text, _) = to_hpgl(drawing, opts)?;
        s.bytes = Some(text.len());
    }
    Ok(s)
}
