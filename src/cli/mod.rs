//! The command line's flags, every one in this file, and the program's entry: clap's types for
//! each command's arguments, with their value parsers (each number checked once, before any work).

#[macro_use]
mod terminal;
mod commands;

use clap::{Parser, Subcommand};
use penplot::job::{self, Options};
use penplot::profile::Profile;
use penplot::{Error, Result};
use std::process::ExitCode;

/// penplot — pen-plotter toolpaths: scenes of curves, fractals and 3D wireframes, SVG, HP-GL and
/// G-code to HP-GL, HP-GL/2 or G-code (with SVG/PNG previews), streamed to a plotter or a simulator.
#[derive(Parser)]
#[command(name = "penplot", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Let scene items name files (models, SVG) outside the scene's folder.
    #[arg(long, global = true)]
    allow_outside_files: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file to a plotter file or a preview (the extension of -o picks the format).
    Render {
        /// The scene (.toml), or - for standard input.
        scene: String,
        /// Output: .svg, .png, .hpgl/.plt or .gcode; - writes SVG to standard output.
        #[arg(short, long)]
        output: String,
        #[command(flatten)]
        dev: DeviceArgs,
        /// Flattening tolerance in mm on the page, for every item (default: the scene's, else 0.05).
        #[arg(long, value_name = "MM", value_parser = tolerance_mm, allow_negative_numbers = true)]
        tolerance: Option<f64>,
        /// Keep the items in file order and direction (no stroke sorting).
        #[arg(long)]
        no_optimize: bool,
        #[command(flatten)]
        fit: FitArgs,
        /// PNG resolution in dots per inch.
        #[arg(long, default_value_t = 150.0, value_name = "N", value_parser = dpi, allow_negative_numbers = true)]
        dpi: f64,
        #[command(flatten)]
        fmt: RenderFormatArgs,
        #[command(flatten)]
        ops: OpsArgs,
    },
    /// Convert SVG, HP-GL, G-code or scene files into plotter files or previews; many inputs go
    /// into a directory, converted in parallel.
    Convert {
        /// Input files: .svg/.svgz, .hpgl/.plt/.hp/.hpg, .gcode/.nc/.ngc, .toml scenes.
        #[arg(required = true)]
        inputs: Vec<String>,
        /// Output file (.svg, .png, .hpgl/.plt, .gcode; - for SVG on standard output), or a
        /// directory (ending in / or existing), which several inputs need.
        #[arg(short, long)]
        output: String,
        #[command(flatten)]
        dev: DeviceArgs,
        /// Output format in directory mode: svg, png, hpgl, gcode (default: the device's language).
        #[arg(long, value_name = "F")]
        format: Option<String>,
        /// Scale and centre each drawing onto the paper of the device it is for (the default device
        /// of the output's language when none is given; an SVG or PNG without --device: its own page).
        #[arg(long)]
        fit: bool,
        /// Margin for --fit, mm.
        #[arg(long, default_value_t = penplot::job::DEFAULT_MARGIN_MM, value_name = "MM", value_parser = non_negative, allow_negative_numbers = true)]
        margin: f64,
        /// Parallel conversions (default: one per core).
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// Keep strokes in input order and direction.
        #[arg(long)]
        no_optimize: bool,
        #[command(flatten)]
        fmt: FormatArgs,
        #[command(flatten)]
        ops: OpsArgs,
    },
    /// Preview a scene, SVG, HP-GL or G-code file as SVG or PNG.
    Preview {
        /// A scene (.toml), SVG (.svg, .svgz), HP-GL (.hpgl, .plt, .hp, .hpg) or G-code (.gcode, .nc).
        input: String,
        /// Output .svg or .png; - writes SVG to standard output.
        #[arg(short, long)]
        output: String,
        /// Also draw the pen-up moves (SVG: in a group id="travel").
        #[arg(long)]
        travel: bool,
        /// Flattening tolerance in mm on the page, for every item (default: the scene's, else 0.05).
        #[arg(long, value_name = "MM", value_parser = tolerance_mm, allow_negative_numbers = true)]
        tolerance: Option<f64>,
        /// PNG resolution in dots per inch.
        #[arg(long, default_value_t = 150.0, value_name = "N", value_parser = dpi, allow_negative_numbers = true)]
        dpi: f64,
        #[command(flatten)]
        dev: DeviceArgs,
        #[command(flatten)]
        fit: FitArgs,
        #[command(flatten)]
        svg: SvgArgs,
    },
    /// Print statistics: strokes, segments, pen-down and pen-up lengths, bounds; with --device also
    /// the estimated plot time and the plotter file's size.
    Stats {
        /// A scene (.toml), SVG, HP-GL or G-code file.
        input: String,
        #[command(flatten)]
        dev: DeviceArgs,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Keep the items in file order (as `render --no-optimize`).
        #[arg(long)]
        no_optimize: bool,
        #[command(flatten)]
        fit: FitArgs,
        /// Also estimate the drawing's box-counting dimension.
        #[arg(long)]
        dimension: bool,
        /// Also write the optimised drawing's strokes (all layers as one set) as a TSPLIB problem (EUC_2D in µm, each stroke a fixed edge, node 1 the pen's home; the tour a solver finds returns home) to FILE, for checking the order with a solver such as LKH.
        #[arg(long, value_name = "FILE")]
        tsplib: Option<String>,
        /// Also compute the Held–Karp 1-tree lower bound on the pen-up travel between strokes of any order of them (one layer only; O(n²) time, meant for checking) and print it with the travel's ratio to it.
        #[arg(long, conflicts_with = "json")]
        tour_bound: bool,
        /// Flattening tolerance in mm on the page, for every item (default: the scene's, else 0.05).
        #[arg(long, value_name = "MM", value_parser = tolerance_mm, allow_negative_numbers = true)]
        tolerance: Option<f64>,
        #[command(flatten)]
        ops: OpsArgs,
        #[command(flatten)]
        svg: SvgArgs,
    },
    /// Plot on a plotter over a serial port, or on the simulated one (`--simulate OUT.svg`), with the
    /// device's flow control, a progress bar, Ctrl-C that stops safely and `--resume`.
    Plot(PlotArgs),
    /// Run a simulated device (the profile's HP-GL plotter, Grbl, Marlin or EBB) on a pseudo-terminal: prints the port to plot to (or links it at
    /// --pty), plots what arrives, and writes the drawing --idle s after the host has closed the port.
    Simulate {
        #[command(flatten)]
        dev: DeviceArgs,
        /// Also make a symbolic link to the port at this path.
        #[arg(long, value_name = "LINK")]
        pty: Option<String>,
        /// Where to write what was plotted (SVG).
        #[arg(long, value_name = "OUT.svg")]
        render: String,
        /// Seconds after the host has closed the port that end the session (never while it holds it open).
        #[arg(long, default_value_t = 5.0, value_name = "S", value_parser = idle_seconds, allow_negative_numbers = true)]
        idle: f64,
        /// Speed-up over the real byte rate.
        #[arg(long, default_value_t = 1.0, value_name = "X", value_parser = speed_up, allow_negative_numbers = true)]
        speed: f64,
    },
    /// Look at a drawing in the browser before plotting: zoom, pan, layers, pen-up moves, the plot
    /// order played back; options live, and a reload when the input changes. Serves 127.0.0.1 only
    /// and prints the page's address.
    View {
        /// A scene (.toml), SVG, HP-GL or G-code file.
        input: String,
        #[command(flatten)]
        dev: DeviceArgs,
        /// Flattening tolerance in mm on the page, for every item (default: the scene's, else 0.05).
        #[arg(long, value_name = "MM", value_parser = tolerance_mm, allow_negative_numbers = true)]
        tolerance: Option<f64>,
        /// Keep strokes in input order and direction.
        #[arg(long)]
        no_optimize: bool,
        /// Scale and centre the drawing onto the device's paper (or its own page).
        #[arg(long)]
        fit: bool,
        /// Margin for --fit, mm.
        #[arg(long, default_value_t = penplot::job::DEFAULT_MARGIN_MM, value_name = "MM", value_parser = non_negative, allow_negative_numbers = true)]
        margin: f64,
        /// Where to listen: a loopback address and port (a taken port moves to the next free one).
        #[arg(long, default_value = "127.0.0.1:7878", value_name = "ADDR")]
        listen: String,
        /// Do not open the page in the browser; only print its address.
        #[arg(long)]
        no_open: bool,
        #[command(flatten)]
        ops: OpsArgs,
        #[command(flatten)]
        svg: SvgArgs,
    },
    /// Set a quick label in a single-stroke font (the extension of -o picks the format).
    Text(TextArgs),
    /// List the single-stroke fonts (`--sample OUT` draws each with a sample line).
    Fonts {
        /// Print one JSON array of the faces instead of a table.
        #[arg(long)]
        json: bool,
        /// Write a specimen sheet, every face's name and a sample line set in it (.svg, .png,
        /// .hpgl, .gcode).
        #[arg(long, value_name = "OUT")]
        sample: Option<String>,
    },
    /// Raise, lower or toggle the pen (EBB devices: AxiDraw).
    Pen {
        /// up, down or toggle.
        #[arg(value_parser = ["up", "down", "toggle"])]
        state: String,
        #[command(flatten)]
        dev: DeviceArgs,
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: String,
    },
    /// Drive the carriage home with the pen up (EBB devices).
    Home {
        #[command(flatten)]
        dev: DeviceArgs,
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: String,
    },
    /// `motors off`: the carriage moves by hand (EBB devices).
    Motors {
        /// off.
        #[arg(value_parser = ["off"])]
        state: String,
        #[command(flatten)]
        dev: DeviceArgs,
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: String,
    },
    /// Trace the drawing's bounding box with the pen up (EBB devices), to check the paper.
    Frame {
        /// The drawing (scene, SVG, HP-GL, G-code).
        input: String,
        #[command(flatten)]
        dev: DeviceArgs,
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: String,
        /// Scale and centre the drawing onto the paper, as `plot --fit` does.
        #[arg(long)]
        fit: bool,
        /// Margin for --fit, mm.
        #[arg(long, default_value_t = penplot::job::DEFAULT_MARGIN_MM, value_name = "MM", value_parser = non_negative, allow_negative_numbers = true)]
        margin: f64,
    },
    /// The device's state (EBB: version, motors, pen, step counters).
    Status {
        #[command(flatten)]
        dev: DeviceArgs,
        /// The serial port.
        #[arg(long, value_name = "PATH")]
        port: String,
    },
    /// List serial ports.
    Ports,
    /// List the device profiles (shipped and your own) with their papers.
    Devices,
}

/// Value parsers for the numeric flags: every number is checked here, once, before any work, so
/// `NaN`, infinities and out-of-range values end as a usage error (exit 2) naming the flag's rule.
fn number(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{s}` is not a finite number"))
    }
}

fn in_range(s: &str, lo: f64, hi: f64, what: &str) -> std::result::Result<f64, String> {
    let v = number(s)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is out of range: give {what} from {lo} to {hi}"))
    }
}

/// A cap height: above 0 and at most [`penplot::text::MAX_SIZE_MM`], as scene text.
fn cap_height(s: &str) -> std::result::Result<f64, String> {
    let max = penplot::text::MAX_SIZE_MM;
    match number(s)? {
        v if v > 0.0 && v <= max => Ok(v),
        v => Err(format!("{v} mm: give a cap height above 0 and up to {max} mm")),
    }
}

fn finite(s: &str) -> std::result::Result<f64, String> {
    number(s)
}

fn non_negative(s: &str) -> std::result::Result<f64, String> {
    in_range(s, 0.0, 1e5, "mm")
}

fn positive(s: &str) -> std::result::Result<f64, String> {
    let v = in_range(s, 0.0, 1e5, "mm")?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err("give a positive number of mm".into())
    }
}

fn tolerance_mm(s: &str) -> std::result::Result<f64, String> {
    let (lo, hi) = penplot::scene::TOLERANCE_RANGE;
    in_range(s, lo, hi, "a tolerance in mm")
}

fn hatch_spacing(s: &str) -> std::result::Result<f64, String> {
    in_range(s, 0.05, 1e4, "a spacing in mm")
}

fn dpi(s: &str) -> std::result::Result<f64, String> {
    in_range(s, 1.0, 2400.0, "dots per inch")
}

fn speed_up(s: &str) -> std::result::Result<f64, String> {
    in_range(s, 0.01, 1e6, "a speed-up factor")
}

fn idle_seconds(s: &str) -> std::result::Result<f64, String> {
    in_range(s, 0.01, 86_400.0, "seconds")
}

fn baud(s: &str) -> std::result::Result<u32, String> {
    let v: u32 = s.trim().parse().map_err(|_| match s.trim().parse::<u128>() {
        Ok(_) => format!("{s} is out of range: give a baud rate from 50 to 4000000"),
        Err(_) => format!("`{s}` is not a whole number"),
    })?;
    if (50..=4_000_000).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is out of range: give a baud rate from 50 to 4000000"))
    }
}

/// The toolpath operations (all but the last three on by default).
#[derive(clap::Args, Clone)]
struct OpsArgs {
    /// Do not join strokes whose ends are within 0.05 mm.
    #[arg(long)]
    no_merge: bool,
    /// Do not reorder strokes (keep file order; directions may still change by merging).
    #[arg(long)]
    no_sort: bool,
    /// Do not move the seams of closed strokes.
    #[arg(long)]
    no_reloop: bool,
    /// Improvement budget of the sort, in examinations per stroke (2-opt and Or-opt rounds stop early once a round gains under 0.1 %; default 30); 0 keeps the greedy order.
    #[arg(long, value_name = "N")]
    passes: Option<usize>,
    /// Work of the sort's iterated local search after 2-opt and Or-opt, in kicks per 100 strokes (each kick swaps two short stretches of the order at random, repairs, and is kept only if the pen-up travel got shorter; kicks count at least 2,000 and at most 10,000 strokes); 0 stops after the local search; default 100.
    #[arg(long, value_name = "N")]
    effort: Option<usize>,
    /// Seed of the kicks' random choices (default 1): the same input, effort and seed give the same order.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// Simplify strokes (Douglas–Peucker) within this many mm.
    #[arg(long, value_name = "MM", value_parser = positive, allow_negative_numbers = true)]
    simplify: Option<f64>,
    /// Draw overlapping collinear segments only once.
    #[arg(long)]
    dedupe: bool,
    /// Draw every stroke N times, alternating direction.
    #[arg(long, value_name = "N")]
    multipass: Option<usize>,
    /// Plot back to front: strokes in reverse order, each reversed.
    #[arg(long)]
    reverse: bool,
}

impl OpsArgs {
    fn apply(&self, o: &mut Options) -> Result<()> {
        o.ops.merge = !self.no_merge;
        o.ops.sort = !self.no_sort;
        o.ops.reloop = !self.no_reloop;
        if let Some(p) = self.passes {
            o.ops.passes = p;
        }
        if let Some(e) = self.effort {
            o.ops.effort = e;
        }
        if let Some(s) = self.seed {
            o.ops.seed = s;
        }
        if let Some(t) = self.simplify {
            if !(t.is_finite() && t > 0.0) {
                return Err(Error::usage(format!("--simplify {t}: give a positive number of mm")));
            }
            o.ops.simplify = Some(t);
        }
        o.ops.dedupe = self.dedupe;
        o.ops.reverse = self.reverse;
        if let Some(n) = self.multipass {
            if n == 0 || n > 100 {
                return Err(Error::usage(format!("--multipass {n}: give 1 to 100 passes")));
            }
            o.ops.multipass = n;
        }
        Ok(())
    }
}

/// What `penplot text` was asked.
#[derive(clap::Args)]
struct TextArgs {
    /// The text (newlines break lines), or - to read it from standard input.
    text: String,
    /// Output: .svg, .png, .hpgl/.plt or .gcode; - writes SVG to standard output.
    #[arg(short, long)]
    output: String,
    /// Font: a name from `penplot fonts` (or an alias such as sans, serif, script, gothic).
    #[arg(long, default_value = "hershey-sans", value_name = "F")]
    font: String,
    /// Cap height, mm (above 0, up to a kilometre).
    #[arg(long, default_value_t = 5.0, value_name = "MM", value_parser = cap_height, allow_negative_numbers = true)]
    size: f64,
    /// Line alignment: left, center or right.
    #[arg(long, default_value = "left", value_name = "A")]
    align: String,
    /// Distance between baselines, in cap heights.
    #[arg(long, default_value_t = 1.6, value_name = "N", value_parser = finite, allow_negative_numbers = true)]
    line_spacing: f64,
    /// Slant, degrees (tops to the right).
    #[arg(long, default_value_t = 0.0, value_name = "DEG", value_parser = finite, allow_negative_numbers = true)]
    slant: f64,
    /// Extra space after each character, mm.
    #[arg(long, default_value_t = 0.0, value_name = "MM", value_parser = finite, allow_negative_numbers = true)]
    letter_spacing: f64,
    /// Rotation, degrees clockwise.
    #[arg(long, default_value_t = 0.0, value_name = "DEG", value_parser = finite, allow_negative_numbers = true)]
    rotate: f64,
    #[command(flatten)]
    dev: DeviceArgs,
    /// PNG resolution in dots per inch.
    #[arg(long, default_value_t = 150.0, value_name = "N", value_parser = dpi, allow_negative_numbers = true)]
    dpi: f64,
    /// Keep the strokes in reading order.
    #[arg(long)]
    no_optimize: bool,
    /// stroke (set in --font) or native (HP-GL labels in the plotter's own font; a preview
    /// shows that font).
    #[arg(long = "text", default_value = "stroke", value_name = "MODE")]
    mode: String,
}

/// `--text`: how SVG text is drawn.
fn text_mode(s: &str) -> Result<penplot::input::svg::TextMode> {
    match penplot::input::svg::TextMode::parse(s) {
        Some(m) => Ok(m),
        None => Err(Error::usage(format!(
            "--text {s}: use stroke (single-stroke fonts), outline or native (an HP-GL plotter's own font)"
        ))),
    }
}

#[derive(clap::Args)]
struct RenderFormatArgs {
    /// G-code: fit G2/G3 arcs where the device's dialect understands them.
    #[arg(long)]
    arcs: bool,
    /// HP-GL/2: encode PE in base 32 (7-bit safe) instead of base 64.
    #[arg(long)]
    pe_base32: bool,
    #[command(flatten)]
    svg: SvgArgs,
}

impl RenderFormatArgs {
    fn apply(&self, o: &mut Options) -> Result<()> {
        o.arcs = self.arcs;
        o.pe_base32 = self.pe_base32;
        self.svg.apply(o)
    }
}

/// How SVG input is painted (issue #18): dashes, occlusion by fills; and how text is drawn.
#[derive(clap::Args)]
struct SvgArgs {
    /// SVG layers: inkscape (top-level Inkscape layers), color (by stroke colour), single.
    #[arg(long, default_value = "inkscape", value_name = "MODE")]
    layers: String,
    /// SVG dashed strokes: `pattern` (default, the dashes as a browser draws them) or `solid`.
    #[arg(long, default_value = "pattern", value_name = "MODE")]
    dashes: String,
    /// Filled SVG shapes hide what they cover, in paint order, as a browser shows it (scenes:
    /// every `[[svg]]` item that does not say `occlude = false`).
    #[arg(long)]
    occlude: bool,
    /// Text: stroke (single-stroke fonts), outline (system fonts' outlines, SVG text only) or
    /// native ([[text]] items as HP-GL labels, drawn by the plotter's own font).
    #[arg(long, default_value = "stroke", value_name = "MODE")]
    text: String,
}

impl SvgArgs {
    fn apply(&self, o: &mut Options) -> Result<()> {
        o.layers = match self.layers.as_str() {
            "inkscape" => penplot::input::LayerMode::Inkscape,
            "color" | "colour" => penplot::input::LayerMode::Color,
            "single" => penplot::input::LayerMode::Single,
            other => return Err(Error::usage(format!("--layers {other}: use inkscape, color or single"))),
        };
        o.text = text_mode(&self.text)?;
        o.dashes = match self.dashes.as_str() {
            "pattern" => penplot::input::DashMode::Pattern,
            "solid" => penplot::input::DashMode::Solid,
            other => return Err(Error::usage(format!("--dashes {other}: use pattern or solid"))),
        };
        o.occlude = self.occlude;
        Ok(())
    }
}

#[derive(clap::Args)]
struct FormatArgs {
    /// Flattening tolerance for SVG and scene curves, mm.
    #[arg(long, value_name = "MM", value_parser = tolerance_mm, allow_negative_numbers = true)]
    tolerance: Option<f64>,
    /// G-code: fit G2/G3 arcs where the device's dialect understands them.
    #[arg(long)]
    arcs: bool,
    /// HP-GL/2: encode PE in base 32 (7-bit safe) instead of base 64.
    #[arg(long)]
    pe_base32: bool,
    /// SVG filled shapes: `outline` (default, as vpype) or `hatch` (outline and hatch lines).
    #[arg(long, default_value = "outline", value_name = "MODE")]
    fill: String,
    /// Hatch line spacing, mm.
    #[arg(long, default_value_t = penplot::ops::hatch::DEFAULT_SPACING_MM, value_name = "MM", value_parser = hatch_spacing, allow_negative_numbers = true)]
    hatch_spacing: f64,
    /// Hatch angle, degrees.
    #[arg(long, default_value_t = 45.0, value_name = "DEG", value_parser = finite, allow_negative_numbers = true)]
    hatch_angle: f64,
    /// Cross-hatch (a second set at +90°).
    #[arg(long)]
    cross_hatch: bool,
    /// Fill rule for hatching: evenodd or nonzero.
    #[arg(long, default_value = "evenodd", value_name = "RULE")]
    fill_rule: String,
    #[command(flatten)]
    svg: SvgArgs,
}

impl FormatArgs {
    fn apply(&self, o: &mut Options) -> Result<()> {
        o.tolerance = self.tolerance;
        o.arcs = self.arcs;
        o.pe_base32 = self.pe_base32;
        self.svg.apply(o)?;
        let rule = match self.fill_rule.as_str() {
            "evenodd" | "even-odd" => penplot::ops::hatch::FillRule::EvenOdd,
            "nonzero" | "non-zero" => penplot::ops::hatch::FillRule::NonZero,
            other => return Err(Error::usage(format!("--fill-rule {other}: use evenodd or nonzero"))),
        };
        o.fill_hatch = match self.fill.as_str() {
            "outline" => None,
            "hatch" => {
                if !(self.hatch_spacing.is_finite() && self.hatch_spacing >= 0.05) {
                    return Err(Error::usage(format!(
                        "--hatch-spacing {}: give at least 0.05 mm",
                        self.hatch_spacing
                    )));
                }
                Some(penplot::ops::hatch::Hatch {
                    spacing: self.hatch_spacing,
                    angle: self.hatch_angle,
                    cross: self.cross_hatch,
                    rule,
                    link: true,
                })
            }
            other => return Err(Error::usage(format!("--fill {other}: use outline or hatch"))),
        };
        Ok(())
    }
}

#[derive(clap::Args)]
struct DeviceArgs {
    /// Device profile: a name from `penplot devices` or a path to a .toml profile.
    #[arg(long, short = 'd', value_name = "D")]
    device: Option<String>,
    /// Paper of the device (default: the one the size of the drawing's page, else the profile's first).
    #[arg(long, value_name = "P")]
    paper: Option<String>,
    /// Cut what lies beyond the paper's plottable area (without it, such a drawing is refused).
    #[arg(long)]
    clip: bool,
    /// Fold the drawing's layers onto the pens the device has (nearest colours together).
    #[arg(long)]
    fold_pens: bool,
}

/// `--fit` and `--margin` for the commands that have no fit of their own (`render`, `stats`).
#[derive(clap::Args)]
struct FitArgs {
    /// Scale and centre the drawing onto the device's paper (its plottable area), within --margin.
    #[arg(long)]
    fit: bool,
    /// Margin for --fit, mm.
    #[arg(long, default_value_t = penplot::job::DEFAULT_MARGIN_MM, value_name = "MM", value_parser = non_negative, allow_negative_numbers = true)]
    margin: f64,
}

impl FitArgs {
    fn apply(&self, o: &mut Options) {
        o.fit = self.fit;
        o.margin = self.margin;
    }
}

/// `--allow-outside-files`, a global flag, set once by `main`.
static ALLOW_OUTSIDE_FILES: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// What `penplot plot` was asked.
#[derive(clap::Args)]
struct PlotArgs {
    /// A scene, SVG, HP-GL or G-code file.
    input: String,
    /// Serial port of the plotter (see `penplot ports`).
    #[arg(long, value_name = "PATH", conflicts_with = "simulate")]
    port: Option<String>,
    /// Stream to a simulated plotter on a pseudo-terminal instead, and write what it plotted.
    #[arg(long, value_name = "OUT.svg")]
    simulate: Option<String>,
    #[command(flatten)]
    dev: DeviceArgs,
    /// Baud rate (default: the profile's).
    #[arg(long, value_name = "N", value_parser = baud, allow_negative_numbers = true)]
    baud: Option<u32>,
    /// Simulator speed-up over the real byte rate (1 = as fast as the plotter would take it).
    #[arg(long, default_value_t = 1.0, value_name = "X", value_parser = speed_up, allow_negative_numbers = true)]
    speed: f64,
    /// Flow control: buffer-query, xonxoff, hardware, enq-ack (HP-GL plotters), grbl, marlin, ebb
    /// (default: the profile's).
    #[arg(long, value_name = "FLOW")]
    flow: Option<String>,
    /// Continue an interrupted plot (Ctrl-C, an unplugged cable, a power cycle, a plotter error)
    /// from its checkpoint: nothing is lost, at most what was in the plotter's buffer is drawn again.
    #[arg(long)]
    resume: bool,
    /// Where the checkpoint is kept while plotting (default: the input's file name +
    /// `.checkpoint`, in the current directory); removed when the plot completes.
    #[arg(long, value_name = "PATH")]
    checkpoint: Option<String>,
    /// Scale and centre the drawing onto the device's paper within --margin (as `convert --fit`).
    #[arg(long)]
    fit: bool,
    /// Margin for --fit, mm.
    #[arg(long, default_value_t = penplot::job::DEFAULT_MARGIN_MM, value_name = "MM", value_parser = non_negative, allow_negative_numbers = true)]
    margin: f64,
    /// Flattening tolerance in mm on the page, for every item (default: the scene's, else 0.05).
    #[arg(long, value_name = "MM", value_parser = tolerance_mm, allow_negative_numbers = true)]
    tolerance: Option<f64>,
    /// Follow the plot in the browser (the `view` page, live): what the plotter has drawn, the
    /// time left, and Pause / Resume / Stop (a stop is the same safe stop as Ctrl-C).
    #[arg(long)]
    view: bool,
    /// With --view: where to listen (a loopback address and port).
    #[arg(long, default_value = "127.0.0.1:7878", value_name = "ADDR", requires = "view")]
    listen: String,
    /// With --view: do not open the page in the browser; only print its address.
    #[arg(long, requires = "view")]
    no_open: bool,
    #[command(flatten)]
    svg: SvgArgs,
}

/// Prints clap's help and version as clap does; a usage error as one line (docs/commands.md), exit 2.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind as K;
    if matches!(e.kind(), K::DisplayHelp | K::DisplayVersion | K::DisplayHelpOnMissingArgumentOrSubcommand) {
        let _ = e.print();
        return if e.kind() == K::DisplayHelpOnMissingArgumentOrSubcommand {
            ExitCode::from(2)
        } else {
            ExitCode::SUCCESS
        };
    }
    let text = e.render().to_string();
    // The message and the lines that continue it (the missing arguments), up to the first blank.
    let first: Vec<&str> = text
        .lines()
        .skip_while(|l| l.trim().is_empty())
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let first = first.join(" ");
    let first = first.trim_start_matches("error: ");
    // clap's suggestion for a misspelt command or flag (`tip: a similar argument exists: '--device'`).
    let tips: Vec<&str> = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("tip: "))
        .filter(|t| t.contains("similar"))
        .collect();
    let tip = if tips.is_empty() { String::new() } else { format!("; {}", tips.join("; ")) };
    say!("penplot: error: {first}{tip} (see `penplot --help`)");
    ExitCode::from(2)
}

/// Parses the arguments, runs the command, turns its error into one line and an exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    ALLOW_OUTSIDE_FILES.store(cli.allow_outside_files, std::sync::atomic::Ordering::Relaxed);
    // `plot` installs its own handler (a safe stop of the plotter); elsewhere Ctrl-C ends the
    // program at once, removing the temporary file of any output being written.
    if !matches!(cli.command, Command::Plot(_) | Command::Simulate { .. }) {
        let _ = ctrlc::set_handler(|| {
            penplot::output::remove_partial_files();
            std::process::exit(130);
        });
    }
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            say!("penplot: error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
