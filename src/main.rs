//! The `penplot` command line: parses arguments, calls the library, prints results and one-line
//! errors. Exit codes (DESIGN §7): 1 bad input, 2 usage, 3 device or link failure.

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
        #[arg(long, value_name = "MM", value_parser = tolerance_mm)]
        tolerance: Option<f64>,
        /// Keep the items in file order and direction (no stroke sorting).
        #[arg(long)]
        no_optimize: bool,
        /// PNG resolution in dots per inch.
        #[arg(long, default_value_t = 150.0, value_name = "N", value_parser = dpi)]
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
        #[arg(long, default_value_t = 10.0, value_name = "MM", value_parser = non_negative)]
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
        #[arg(long, value_name = "MM", value_parser = tolerance_mm)]
        tolerance: Option<f64>,
        /// PNG resolution in dots per inch.
        #[arg(long, default_value_t = 150.0, value_name = "N", value_parser = dpi)]
        dpi: f64,
        #[command(flatten)]
        dev: DeviceArgs,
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
        /// Also estimate the drawing's box-counting dimension.
        #[arg(long)]
        dimension: bool,
        /// Flattening tolerance in mm on the page, for every item (default: the scene's, else 0.05).
        #[arg(long, value_name = "MM", value_parser = tolerance_mm)]
        tolerance: Option<f64>,
        #[command(flatten)]
        ops: OpsArgs,
    },
    /// Plot on a plotter over a serial port, or on the simulated one (`--simulate OUT.svg`), with the
    /// device's flow control, a progress bar, Ctrl-C that stops safely and `--resume`.
    Plot(PlotArgs),
    /// Run a simulated device (the profile's HP-GL plotter, Grbl or Marlin) on a pseudo-terminal: prints the port to plot to (or links it at
    /// --pty), plots what arrives, and writes the drawing when the link has been idle for --idle s.
    Simulate {
        #[command(flatten)]
        dev: DeviceArgs,
        /// Also make a symbolic link to the port at this path.
        #[arg(long, value_name = "LINK")]
        pty: Option<String>,
        /// Where to write what was plotted (SVG).
        #[arg(long, value_name = "OUT.svg")]
        render: String,
        /// Seconds without data, after the first byte, that end the session.
        #[arg(long, default_value_t = 5.0, value_name = "S", value_parser = idle_seconds)]
        idle: f64,
        /// Speed-up over the real byte rate.
        #[arg(long, default_value_t = 1.0, value_name = "X", value_parser = speed_up)]
        speed: f64,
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
    let v: u32 = s.trim().parse().map_err(|_| format!("`{s}` is not a whole number"))?;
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
    /// Simplify strokes (Douglas–Peucker) within this many mm.
    #[arg(long, value_name = "MM", value_parser = positive)]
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
    /// Cap height, mm.
    #[arg(long, default_value_t = 5.0, value_name = "MM", value_parser = positive)]
    size: f64,
    /// Line alignment: left, center or right.
    #[arg(long, default_value = "left", value_name = "A")]
    align: String,
    /// Distance between baselines, in cap heights.
    #[arg(long, default_value_t = 1.6, value_name = "N", value_parser = finite)]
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
    #[arg(long, default_value_t = 150.0, value_name = "N", value_parser = dpi)]
    dpi: f64,
    /// Keep the strokes in reading order.
    #[arg(long)]
    no_optimize: bool,
}

/// `--text`: how SVG text is drawn.
fn text_mode(s: &str) -> Result<penplot::input::svg::TextMode> {
    match penplot::input::svg::TextMode::parse(s) {
        Some(m) => Ok(m),
        None if s == "native" => {
            Err(Error::usage("--text native (HP-GL LB labels) is not in this version: use stroke or outline"))
        }
        None => Err(Error::usage(format!("--text {s}: use stroke (single-stroke fonts) or outline"))),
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
    /// Text of [[svg]] items: stroke (single-stroke fonts) or outline (system fonts' outlines).
    #[arg(long, default_value = "stroke", value_name = "MODE")]
    text: String,
}

impl RenderFormatArgs {
    fn apply(&self, o: &mut Options) -> Result<()> {
        o.arcs = self.arcs;
        o.pe_base32 = self.pe_base32;
        o.text = text_mode(&self.text)?;
        Ok(())
    }
}

#[derive(clap::Args)]
struct FormatArgs {
    /// SVG layers: inkscape (top-level Inkscape layers), color (by stroke colour), single.
    #[arg(long, default_value = "inkscape", value_name = "MODE")]
    layers: String,
    /// Flattening tolerance for SVG and scene curves, mm.
    #[arg(long, value_name = "MM", value_parser = tolerance_mm)]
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
    #[arg(long, default_value_t = 0.5, value_name = "MM", value_parser = hatch_spacing)]
    hatch_spacing: f64,
    /// Hatch angle, degrees.
    #[arg(long, default_value_t = 45.0, value_name = "DEG", value_parser = finite)]
    hatch_angle: f64,
    /// Cross-hatch (a second set at +90°).
    #[arg(long)]
    cross_hatch: bool,
    /// Fill rule for hatching: evenodd or nonzero.
    #[arg(long, default_value = "evenodd", value_name = "RULE")]
    fill_rule: String,
    /// SVG text: stroke (set in single-stroke fonts) or outline (system fonts' outlines).
    #[arg(long, default_value = "stroke", value_name = "MODE")]
    text: String,
}

impl FormatArgs {
    fn apply(&self, o: &mut Options) -> Result<()> {
        o.layers = match self.layers.as_str() {
            "inkscape" => penplot::input::LayerMode::Inkscape,
            "color" | "colour" => penplot::input::LayerMode::Color,
            "single" => penplot::input::LayerMode::Single,
            other => return Err(Error::usage(format!("--layers {other}: use inkscape, color or single"))),
        };
        o.tolerance = self.tolerance;
        o.arcs = self.arcs;
        o.pe_base32 = self.pe_base32;
        o.text = text_mode(&self.text)?;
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
    /// Paper of the device (default: the profile's first).
    #[arg(long, value_name = "P")]
    paper: Option<String>,
}

/// `--allow-outside-files`, a global flag, set once by `main`.
static ALLOW_OUTSIDE_FILES: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn options(dev: DeviceArgs, tolerance: Option<f64>, no_optimize: bool) -> Options {
    Options {
        device: dev.device,
        paper: dev.paper,
        tolerance,
        optimize: !no_optimize,
        allow_outside_files: ALLOW_OUTSIDE_FILES.load(std::sync::atomic::Ordering::Relaxed),
        ..Options::default()
    }
}

/// Prints a line on standard output; a closed pipe (`penplot stats … | head`) ends quietly instead
/// of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout(), $($arg)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
        }
    }};
}

fn warn(warnings: &[String]) {
    for w in warnings {
        eprintln!("penplot: warning: {w}");
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render { scene, output, dev, tolerance, no_optimize, dpi, fmt, ops } => {
            if penplot::job::input_kind(&scene)? != penplot::job::InputKind::Scene {
                return Err(Error::usage(format!(
                    "{scene}: `render` takes a scene (.toml); use `preview` for HP-GL files"
                )));
            }
            let mut opts = options(dev, tolerance, no_optimize);
            fmt.apply(&mut opts)?;
            ops.apply(&mut opts)?;
            let out = if output == "-" { "-.svg" } else { output.as_str() };
            opts.resolve_device_for(penplot::output::Format::from_path(out)?);
            let (drawing, w) = job::load(&scene, &opts)?;
            warn(&w);
            let (bytes, w) = job::emit(&drawing, out, &opts, false, dpi)?;
            warn(&w);
            penplot::output::write_atomic(&output, &bytes)
        }
        Command::Convert { inputs, output, dev, format, fit, margin, jobs, no_optimize, fmt, ops } => {
            let mut opts = options(dev, None, no_optimize);
            fmt.apply(&mut opts)?;
            ops.apply(&mut opts)?;
            opts.fit = fit;
            opts.margin = margin;
            convert(&inputs, &output, &opts, format.as_deref(), jobs)
        }
        Command::Preview { input, output, travel, tolerance, dpi, dev } => {
            let opts = options(dev, tolerance, false);
            let (drawing, w) = job::load(&input, &opts)?;
            warn(&w);
            match penplot::output::Format::from_path(&output)? {
                penplot::output::Format::Svg | penplot::output::Format::Png => {}
                _ => {
                    return Err(Error::usage(format!(
                        "{output}: a preview is .svg or .png; use `render` for plotter files"
                    )))
                }
            }
            let (bytes, _) = job::emit(&drawing, &output, &opts, travel, dpi)?;
            penplot::output::write_atomic(&output, &bytes)
        }
        Command::Stats { input, dev, json, no_optimize, dimension, tolerance, ops } => {
            let mut opts = options(dev, tolerance, no_optimize);
            ops.apply(&mut opts)?;
            let loaded = job::load_full(&input, &opts)?;
            warn(&loaded.warnings);
            let mut s = job::stats(&loaded.drawing, &opts)?;
            s.similarity_dimensions = loaded
                .dimensions
                .iter()
                .map(|(item, d)| penplot::ops::stats::ItemDimension { item: item.clone(), dimension: *d })
                .collect();
            if dimension {
                s.box_dimension = penplot::ops::dimension::box_counting_dimension(&loaded.drawing);
            }
            if json {
                out!("{}", serde_json::to_string(&s).map_err(|e| Error::input(e.to_string()))?);
            } else {
                out!("paths        {}", s.paths);
                out!("segments     {}", s.segments);
                out!("pen down     {:.3} mm", s.pen_down_mm);
                out!("pen up       {:.3} mm", s.pen_up_mm);
                out!("pen lifts    {}", s.pen_lifts);
                out!("pen changes  {}", s.pen_changes);
                let b = s.bounds_mm;
                out!("bounds       [{:.3}, {:.3}] – [{:.3}, {:.3}] mm", b[0], b[1], b[2], b[3]);
                if let Some(t) = s.plot_time_s {
                    out!("plot time    {:.1} s ({:.1} min)", t, t / 60.0);
                }
                if let Some(n) = s.bytes {
                    out!("plotter file {n} bytes");
                }
                for d in &s.similarity_dimensions {
                    out!("dimension    {:.4}  (similarity, {})", d.dimension, d.item);
                }
                if let Some(d) = s.box_dimension {
                    out!("dimension    {d:.4}  (box counting, whole drawing)");
                }
            }
            Ok(())
        }
        Command::Plot(args) => plot(args),
        Command::Text(args) => text(args),
        Command::Fonts { json, sample } => fonts(json, sample.as_deref()),
        Command::Simulate { dev, pty, render, idle, speed } => {
            simulate(dev, pty.as_deref(), &render, idle, speed)
        }
        Command::Ports => {
            let ports = serialport::available_ports()
                .map_err(|e| Error::device(format!("cannot list serial ports: {e}")))?;
            if ports.is_empty() {
                out!("no serial ports found");
            }
            for p in ports {
                let kind = match p.port_type {
                    serialport::SerialPortType::UsbPort(u) => {
                        format!("USB {:04x}:{:04x} {}", u.vid, u.pid, u.product.unwrap_or_default())
                    }
                    serialport::SerialPortType::PciPort => "PCI".into(),
                    serialport::SerialPortType::BluetoothPort => "Bluetooth".into(),
                    serialport::SerialPortType::Unknown => "unknown".into(),
                };
                out!("{:<24} {kind}", p.port_name);
            }
            Ok(())
        }
        Command::Devices => {
            for (origin, p) in Profile::all() {
                match p {
                    Ok(p) => {
                        let papers: Vec<String> = p
                            .papers
                            .iter()
                            .map(|x| {
                                format!(
                                    "{} ({}–{} × {}–{})",
                                    x.name, x.x_range[0], x.x_range[1], x.y_range[0], x.y_range[1]
                                )
                            })
                            .collect();
                        out!("{:<12} {:?}  {}", p.name, p.language, p.description);
                        out!("{:<12} papers: {}   [{origin}]", "", papers.join(", "));
                    }
                    Err(e) => eprintln!("penplot: warning: {origin}: {e}"),
                }
            }
            Ok(())
        }
    }
}

/// `penplot text`: a label on a page of its own, written as `render` writes.
fn text(a: TextArgs) -> Result<()> {
    use penplot::text::{Align, Face, TextStyle};
    let face = Face::find(&a.font).map_err(|e| Error::usage(format!("--font: {}", e.message)))?;
    let mut style = TextStyle::new(face, a.size);
    style.align = Align::parse(&a.align)
        .ok_or_else(|| Error::usage(format!("--align {}: use left, center or right", a.align)))?;
    (style.line_spacing, style.slant_deg, style.letter_spacing, style.rotate_deg) =
        (a.line_spacing, a.slant, a.letter_spacing, a.rotate);
    style.check().map_err(|e| Error::usage(e.message))?;
    let label = if a.text == "-" {
        let bytes = penplot::input::file::read_limited(std::io::stdin(), "<stdin>", 4 << 20)?;
        String::from_utf8(bytes).map_err(|_| Error::input("<stdin>: the text is not UTF-8"))?
    } else {
        a.text.clone()
    };
    let mut opts = options(a.dev, None, a.no_optimize);
    let out = if a.output == "-" { "-.svg" } else { a.output.as_str() };
    opts.resolve_device_for(penplot::output::Format::from_path(out)?);
    let (drawing, w) = job::label(&label, &style, &opts)?;
    warn(&w);
    let (bytes, w) = job::emit(&drawing, out, &opts, false, a.dpi)?;
    warn(&w);
    penplot::output::write_atomic(&a.output, &bytes)
}

/// `penplot fonts`: the faces, as a table or JSON; with `--sample`, a specimen sheet.
fn fonts(json: bool, sample: Option<&str>) -> Result<()> {
    let faces = penplot::text::faces();
    if let Some(out) = sample {
        let all: Vec<&penplot::text::Face> = faces.iter().collect();
        let (d, w) = penplot::text::specimen(&all, None)?;
        warn(&w);
        let path = if out == "-" { "-.svg" } else { out };
        let mut opts = options(DeviceArgs { device: None, paper: None }, None, true);
        opts.resolve_device_for(penplot::output::Format::from_path(path)?);
        let (bytes, w) = job::emit(&d, path, &opts, false, 150.0)?;
        warn(&w);
        return penplot::output::write_atomic(out, &bytes);
    }
    if json {
        let list: Vec<serde_json::Value> = faces
            .iter()
            .map(|f| {
                serde_json::json!({
                    "name": f.name,
                    "aliases": f.aliases,
                    "description": f.description,
                    "file": f.file,
                    "sample": f.sample(),
                })
            })
            .collect();
        out!("{}", serde_json::Value::Array(list));
        return Ok(());
    }
    for f in faces {
        let aliases =
            if f.aliases.is_empty() { String::new() } else { format!("  (also {})", f.aliases.join(", ")) };
        out!("{:<28} {}{aliases}", f.name, f.description);
    }
    Ok(())
}

/// Set by Ctrl-C; a plot in progress stops safely when it sees it.
static CANCEL: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// What `penplot plot` was asked.
#[derive(clap::Args)]
struct PlotArgs {
    /// A scene, SVG, HP-GL or G-code file.
    input: String,
    /// Serial port of the plotter (see `penplot ports`).
    #[arg(long, value_name = "PATH", conflicts_with = "simulate", required_unless_present = "simulate")]
    port: Option<String>,
    /// Stream to a simulated plotter on a pseudo-terminal instead, and write what it plotted.
    #[arg(long, value_name = "OUT.svg")]
    simulate: Option<String>,
    #[command(flatten)]
    dev: DeviceArgs,
    /// Baud rate (default: the profile's).
    #[arg(long, value_name = "N", value_parser = baud)]
    baud: Option<u32>,
    /// Simulator speed-up over the real byte rate (1 = as fast as the plotter would take it).
    #[arg(long, default_value_t = 1.0, value_name = "X", value_parser = speed_up)]
    speed: f64,
    /// Flow control: buffer-query, xonxoff, hardware, enq-ack (HP-GL plotters), grbl, marlin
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
    #[arg(long, default_value_t = 10.0, value_name = "MM", value_parser = non_negative)]
    margin: f64,
    /// Flattening tolerance in mm on the page, for every item (default: the scene's, else 0.05).
    #[arg(long, value_name = "MM", value_parser = tolerance_mm)]
    tolerance: Option<f64>,
}

/// The program's [`Monitor`]: a progress bar with the time left from the plot-time model, Ctrl-C,
/// and the checkpoint file kept up to date as the plotter confirms.
struct CliMonitor {
    bar: indicatif::ProgressBar,
    eta: penplot::ops::eta::TimeLeft,
    began: std::time::Instant,
    /// Byte offset where each unit of the stream ends, and the strokes begun up to it.
    ends: Vec<(usize, usize)>,
    strokes: usize,
    checkpoint: penplot::device::Checkpoint,
    path: String,
    saved: std::time::Instant,
    start: usize,
}

impl CliMonitor {
    fn save(&mut self) {
        // Only once something was confirmed: a plot that never started leaves nothing behind.
        if self.checkpoint.confirmed > self.start || self.start > 0 {
            let _ = self.checkpoint.save(&self.path);
        }
        self.saved = std::time::Instant::now();
    }
}

impl penplot::device::Monitor for CliMonitor {
    fn cancelled(&self) -> bool {
        CANCEL.load(std::sync::atomic::Ordering::SeqCst)
    }
    fn progress(&mut self, sent: usize, total: usize) {
        self.bar.set_length(total as u64);
        self.bar.set_position(sent as u64);
        self.eta.total_bytes = total;
        let left = self.eta.left(sent, self.began.elapsed().as_secs_f64());
        let k = self.ends.partition_point(|e| e.0 < sent).min(self.ends.len().saturating_sub(1));
        let done = self.ends.get(k).map_or(0, |e| e.1);
        self.bar.set_message(format!("stroke {done} of {}, about {} left", self.strokes, human_time(left)));
    }
    fn confirmed(&mut self, units: usize) {
        if units > self.checkpoint.confirmed {
            self.checkpoint.confirmed = units;
            if self.saved.elapsed() > std::time::Duration::from_millis(500) {
                self.save();
            }
        }
    }
}

fn human_time(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{} h {:02} min", s / 3600, s / 60 % 60)
    } else if s >= 60 {
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        format!("{s} s")
    }
}

/// The simulated device running on the other end of the pseudo-terminal.
enum SimThread {
    Hp(std::thread::JoinHandle<penplot::device::SimReport>),
    Grbl(std::thread::JoinHandle<penplot::device::GrblSimReport>),
    Marlin(std::thread::JoinHandle<Vec<String>>),
}

/// `penplot plot`: streams a drawing to a plotter (or the simulated one) with the profile's flow
/// control, a progress bar, Ctrl-C that stops safely, and a checkpoint that `--resume` continues from.
fn plot(a: PlotArgs) -> Result<()> {
    use penplot::device::{Checkpoint, Flow, PlotJob, StreamOptions};
    use penplot::profile::Language;
    use serialport::SerialPort;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    use std::time::Duration;
    if a.dev.device.is_none() {
        return Err(Error::usage("plot needs --device (see `penplot devices`)"));
    }
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            // A second Ctrl-C: the user wants out now.
            std::process::exit(130);
        }
    });
    let mut opts = options(a.dev, a.tolerance, false);
    opts.fit = a.fit;
    opts.margin = a.margin;
    let mut profile = job::device(&opts)?.ok_or_else(|| Error::usage("plot needs --device"))?;
    let flow = Flow::parse(a.flow.as_deref().unwrap_or(&profile.serial.flow))?;
    let gcode = profile.language == Language::Gcode;
    if gcode != matches!(flow, Flow::Grbl | Flow::Marlin) {
        return Err(Error::usage(format!(
            "--flow {} does not fit {} ({}): HP-GL plotters take buffer-query, xonxoff, hardware or enq-ack; G-code controllers grbl or marlin",
            flow.name(),
            profile.name,
            if gcode { "G-code" } else { "HP-GL" }
        )));
    }
    let (drawing, w) = job::load(&a.input, &opts)?;
    warn(&w);
    let baud = a.baud.unwrap_or(profile.serial.baud);
    let speed = if a.simulate.is_some() { a.speed.max(0.01) } else { 1.0 };
    let line_rate = baud as f64 / 10.0 * speed;
    let paper_name = profile.paper(opts.paper.as_deref())?.name.clone();

    // The link: the real port, or a pseudo-terminal with the simulated device on its other end.
    let done = Arc::new(AtomicBool::new(false));
    let (mut port, sim, port_name) = match (&a.port, &a.simulate) {
        (Some(path), _) => {
            let p = serialport::new(path, baud)
                .timeout(Duration::from_millis(100))
                .flow_control(if flow == Flow::Hardware {
                    serialport::FlowControl::Hardware
                } else {
                    serialport::FlowControl::None
                })
                .open_native()
                .map_err(|e| {
                    Error::device(format!("{path}: cannot open the port: {e} (see `penplot ports`)"))
                })?;
            (p, None, path.clone())
        }
        (None, Some(_)) => {
            let (mut master, mut slave) = serialport::TTYPort::pair()
                .map_err(|e| Error::device(format!("cannot open a pseudo-terminal: {e}")))?;
            master.set_timeout(Duration::from_millis(2)).map_err(|e| Error::device(e.to_string()))?;
            slave.set_timeout(Duration::from_millis(20)).map_err(|e| Error::device(e.to_string()))?;
            let d2 = done.clone();
            let stop = move || d2.load(Ordering::SeqCst);
            let sim = match flow {
                Flow::Grbl => SimThread::Grbl(std::thread::spawn(move || {
                    penplot::device::GrblSim::new(line_rate).run(&mut master, stop)
                })),
                Flow::Marlin => SimThread::Marlin(std::thread::spawn(move || {
                    penplot::device::MarlinSim { corrupt_every: 0, seed: 0, faults: Default::default() }
                        .run(&mut master, stop)
                })),
                _ => {
                    let paper = profile.paper(Some(&paper_name))?;
                    let mut cfg = penplot::device::SimConfig::new(
                        profile.serial.buffer,
                        line_rate,
                        &model_of(&profile),
                    );
                    cfg.flow = flow;
                    cfg.hard_clip = [paper.x_range[0], paper.y_range[0], paper.x_range[1], paper.y_range[1]];
                    SimThread::Hp(std::thread::spawn(move || {
                        penplot::device::Simulator::new(cfg).run(&mut master, stop)
                    }))
                }
            };
            let name = slave.name().unwrap_or_else(|| "the simulated plotter".into());
            (slave, Some(sim), name)
        }
        (None, None) => return Err(Error::usage("give --port PATH or --simulate OUT.svg")),
    };
    let finish_sim = |done: &AtomicBool, sim: Option<SimThread>| -> Result<Option<Vec<u8>>> {
        done.store(true, Ordering::SeqCst);
        Ok(match sim {
            None => None,
            Some(SimThread::Hp(h)) => {
                let r = h.join().map_err(|_| Error::device("the simulated plotter failed"))?;
                if r.overflowed {
                    eprintln!("penplot: warning: the simulated plotter's buffer OVERFLOWED");
                }
                Some(r.plotted)
            }
            Some(SimThread::Grbl(h)) => {
                let r = h.join().map_err(|_| Error::device("the simulated controller failed"))?;
                if r.overflowed {
                    eprintln!("penplot: warning: the simulated controller's buffer OVERFLOWED");
                }
                Some(lines_bytes(&r.executed))
            }
            Some(SimThread::Marlin(h)) => {
                let r = h.join().map_err(|_| Error::device("the simulated controller failed"))?;
                Some(lines_bytes(&r))
            }
        })
    };

    // Drum plotters report the sheet actually loaded.
    if profile.origin == penplot::profile::Origin::Center && !gcode {
        match penplot::device::query_hard_clip(&mut port, Duration::from_secs(3)) {
            Ok((x, y)) => profile.set_hard_clip(&paper_name, x, y)?,
            Err(e) => {
                let _ = finish_sim(&done, sim);
                return Err(e.context(&port_name));
            }
        }
    }
    let (job, total_s) = {
        let model = penplot::ops::plot_time(&drawing, &profile.speed);
        if gcode {
            let (code, w) = job::to_gcode(&drawing, &opts)?;
            warn(&w);
            (PlotJob::gcode(&String::from_utf8_lossy(&code), profile.gcode.as_ref()), model)
        } else {
            let (data, w) = job::to_hpgl_for(&drawing, &profile, &opts)?;
            warn(&w);
            // Instructions fit an ENQ/ACK block (≤ 256 bytes) whatever the flow, so a checkpoint
            // fits the job under any flow.
            let max = 256.min(profile.serial.buffer.saturating_sub(profile.serial.reserve).max(16));
            (PlotJob::hpgl(&data, max), model)
        }
    };
    let cp_path = a.checkpoint.clone().unwrap_or_else(|| {
        let name = std::path::Path::new(&a.input).file_name().and_then(|n| n.to_str()).unwrap_or("plot");
        format!("{name}.checkpoint")
    });
    // The checkpoint is what makes an interrupted plot resumable: check now, before the pen
    // moves, that its folder exists and takes files, rather than claim later that it was kept.
    {
        let dir = match std::path::Path::new(&cp_path).parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => std::path::Path::new("."),
        };
        if let Err(e) = tempfile::NamedTempFile::new_in(dir) {
            return Err(Error::usage(format!(
                "--checkpoint {cp_path}: cannot write in {}: {e}; give a folder that exists and is writable",
                dir.display()
            )));
        }
    }
    let start = if a.resume {
        if profile.language == Language::Hpgl2 {
            return Err(Error::usage(
                "resuming HP-GL/2 (PE-encoded) plots is not supported by this version: plot again without --resume",
            ));
        }
        let c = Checkpoint::load(&cp_path, &job)?;
        eprintln!(
            "penplot: resuming {} from unit {} of {} (what the plotter had confirmed)",
            a.input, c.confirmed, c.units
        );
        c.confirmed
    } else {
        if std::path::Path::new(&cp_path).exists() {
            eprintln!(
                "penplot: warning: {cp_path} holds an interrupted plot; this plot starts afresh (use --resume to continue it, or --checkpoint to keep this plot's elsewhere)"
            );
        }
        0
    };
    let (units, preamble) = job.from_unit(start);
    let total: usize = units.iter().map(Vec::len).sum();
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {bytes}/{total_bytes}  {elapsed} elapsed, {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let left = total_s * (1.0 - start as f64 / job.units.len().max(1) as f64);
    // Strokes begun by the end of each unit: a pen-down unit after one that was not.
    let pen_down = |u: &[u8]| -> bool {
        if gcode {
            let l = String::from_utf8_lossy(u);
            profile.gcode.as_ref().is_some_and(|d| d.pen_down.iter().any(|p| p == l.trim()))
        } else {
            u.len() >= 2 && u[..2].eq_ignore_ascii_case(b"PD")
        }
    };
    let mut ends = Vec::with_capacity(units.len());
    let (mut at, mut begun, mut was_down) = (0usize, 0usize, false);
    for u in &units {
        at += u.len();
        let down = pen_down(u);
        if down && (gcode || !was_down) {
            begun += 1;
        }
        was_down = down;
        ends.push((at, begun));
    }
    let mut mon = CliMonitor {
        bar,
        eta: penplot::ops::eta::TimeLeft {
            motion_s: left,
            total_bytes: 0,
            byte_rate: line_rate,
            link_only: a.simulate.is_some(),
            start_bytes: 0,
            // What the device holds ahead of the pen: an HP-GL buffer less its reserve, Grbl's
            // 128-byte receive buffer (its planner is not counted: lines, not bytes).
            buffered: profile.serial.buffer.saturating_sub(profile.serial.reserve),
        },
        began: std::time::Instant::now(),
        strokes: begun,
        ends,
        checkpoint: Checkpoint {
            input: a.input.clone(),
            device: profile.name.clone(),
            fingerprint: job.fingerprint(),
            units: job.units.len(),
            confirmed: start,
        },
        path: cp_path.clone(),
        saved: std::time::Instant::now(),
        start,
    };
    let result: Result<String> = match flow {
        Flow::Grbl => {
            let pen_up = profile.gcode.as_ref().map(|d| d.pen_up.clone()).unwrap_or_default();
            let o = penplot::device::grbl::GrblOptions { pen_up, ..Default::default() };
            penplot::device::grbl::stream_grbl_units(&mut port, &units, preamble, start, &o, &mut mon).map(
                |r| {
                    r.notes.iter().for_each(|n| eprintln!("penplot: note: {n}"));
                    format!("{} lines", r.lines)
                },
            )
        }
        Flow::Marlin => {
            let pen_up = profile.gcode.as_ref().map(|d| d.pen_up.clone()).unwrap_or_default();
            penplot::device::marlin::stream_marlin_units(
                &mut port,
                &units,
                preamble,
                start,
                Duration::from_secs(10),
                &pen_up,
                &mut mon,
            )
            .map(|r| format!("{} lines", r.lines))
        }
        _ => {
            let so = StreamOptions {
                flow,
                reserve: profile.serial.reserve,
                line_rate,
                model: Some(model_of(&profile)),
                pace: penplot::device::Pace::of(&profile),
                ..StreamOptions::default()
            };
            penplot::device::stream_units(&mut port, &units, preamble, start, &so, &mut mon).map(|r| {
                warn(&r.warnings);
                format!("{} bytes ({} buffer queries, {} pauses)", r.bytes, r.queries, r.pauses)
            })
        }
    };
    mon.bar.finish_and_clear();
    let plotted = finish_sim(&done, sim)?;
    drop(port);
    // The simulated sheet: what every run of this job has plotted on it.
    if let (Some(out), Some(bytes)) = (&a.simulate, plotted) {
        let sheet = format!("{out}.sheet");
        let mut all = if a.resume { std::fs::read(&sheet).unwrap_or_default() } else { Vec::new() };
        all.extend_from_slice(&bytes);
        penplot::output::write_atomic(&sheet, &all)?;
        let paper = profile.paper(Some(&paper_name))?;
        let map = penplot::output::PlotterMap::new(&profile, paper, drawing.page);
        let d = drawn_sheet(&profile, &map, drawing.page, &all);
        penplot::output::write_atomic(out, penplot::output::write_svg(&d, false).as_bytes())?;
        eprintln!(
            "penplot: {out}: the simulated {} has plotted {} strokes on its sheet",
            profile.name,
            d.path_count()
        );
    }
    match result {
        Ok(what) => {
            // The job is done: its checkpoint goes (one left by a different job stays).
            if Checkpoint::load(&cp_path, &job).is_ok() {
                let _ = std::fs::remove_file(&cp_path);
            }
            eprintln!("penplot: sent {what} to {port_name}");
            Ok(())
        }
        Err(e) => {
            mon.save();
            let hint = if mon.checkpoint.confirmed > start || start > 0 {
                format!(
                    " [{} of {} units confirmed, kept in {cp_path}]",
                    mon.checkpoint.confirmed,
                    job.units.len()
                )
            } else {
                String::new()
            };
            let mut e = e.context(&port_name);
            if e.kind == penplot::ErrorKind::Interrupted {
                e.message = format!("{}: the pen is up; `--resume` continues{hint}", e.message);
            } else {
                e.message.push_str(&hint);
            }
            Err(e)
        }
    }
}

/// What a simulated device drew, as a drawing on `page`: its HP-GL bytes, or the G-code lines a
/// controller executed.
fn drawn_sheet(
    profile: &penplot::profile::Profile,
    map: &penplot::output::PlotterMap,
    page: penplot::geom::PageSize,
    drawn: &[u8],
) -> penplot::geom::Drawing {
    if profile.language != penplot::profile::Language::Gcode {
        return penplot::input::parse_hpgl(drawn).to_drawing(Some((map, page)), profile.unit_mm);
    }
    let plot = penplot::input::parse_gcode(&String::from_utf8_lossy(drawn), profile.gcode.as_ref());
    let mut d = penplot::geom::Drawing::new(page);
    for s in &plot.strokes {
        d.add(1, penplot::geom::Polyline::new(s.iter().map(|q| map.to_page(*q / profile.unit_mm)).collect()));
    }
    d
}

/// Executed G-code lines as the bytes of a sheet.
fn lines_bytes(lines: &[String]) -> Vec<u8> {
    lines.iter().flat_map(|l| [l.as_bytes(), b"\n"]).flatten().copied().collect()
}

/// The model name the plotter answers to `OI` for a profile (`hp7475a` → `7475A`).
fn model_of(profile: &penplot::profile::Profile) -> String {
    let n = profile.name.to_ascii_uppercase();
    n.trim_start_matches("HP").trim_start_matches("ROLAND-").to_string()
}

/// `penplot simulate`: a simulated HP-GL plotter on a pseudo-terminal for other programs to plot to.
fn simulate(dev: DeviceArgs, link: Option<&str>, out: &str, idle: f64, speed: f64) -> Result<()> {
    use penplot::device::{SimConfig, Simulator};
    use serialport::SerialPort;
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::sync::Arc;
    use std::time::{Duration, Instant};
    let opts = options(dev, None, false);
    let profile =
        job::device(&opts)?.ok_or_else(|| Error::usage("simulate needs --device (see `penplot devices`)"))?;
    let flow = penplot::device::Flow::parse(&profile.serial.flow)?;
    let (mut master, slave) = serialport::TTYPort::pair()
        .map_err(|e| Error::device(format!("cannot open a pseudo-terminal: {e}")))?;
    master.set_timeout(Duration::from_millis(5)).map_err(|e| Error::device(e.to_string()))?;
    let name = slave.name().unwrap_or_default();
    if let Some(l) = link {
        // Only a link left by an earlier simulator is replaced; any other file is the user's.
        match std::fs::symlink_metadata(l) {
            Ok(m) if !m.file_type().is_symlink() => {
                return Err(Error::usage(format!("{l} exists and is not a link: give --pty a new path")));
            }
            Ok(_) => {
                let _ = std::fs::remove_file(l);
            }
            Err(_) => {}
        }
        std::os::unix::fs::symlink(&name, l)
            .map_err(|e| Error::device(format!("{l}: cannot link the port: {e}")))?;
    }
    eprintln!(
        "penplot: simulated {} listening on {name}{} (ends {idle} s after the last byte)",
        profile.name,
        link.map(|l| format!(" (linked at {l})")).unwrap_or_default()
    );
    let start = Instant::now();
    let last = Arc::new(AtomicU64::new(0));
    let mut cfg = SimConfig::new(
        profile.serial.buffer,
        profile.serial.baud as f64 / 10.0 * speed.max(0.01),
        &model_of(&profile),
    );
    cfg.flow = penplot::device::Flow::parse(&profile.serial.flow)?;
    let paper = profile.paper(opts.paper.as_deref())?;
    cfg.hard_clip = [paper.x_range[0], paper.y_range[0], paper.x_range[1], paper.y_range[1]];
    // Keep the slave open so the pty stays alive between clients.
    let _keep = slave;
    struct Watch<'a, P> {
        inner: &'a mut P,
        last: Arc<AtomicU64>,
        start: Instant,
    }
    impl<P: std::io::Read> std::io::Read for Watch<'_, P> {
        fn read(&mut self, b: &mut [u8]) -> std::io::Result<usize> {
            let n = self.inner.read(b)?;
            if n > 0 {
                self.last.store(self.start.elapsed().as_millis() as u64 + 1, Ordering::SeqCst);
            }
            Ok(n)
        }
    }
    impl<P: std::io::Write> std::io::Write for Watch<'_, P> {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.inner.write(b)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            self.inner.flush()
        }
    }
    let mut w = Watch { inner: &mut master, last: last.clone(), start };
    let idle_over = || {
        let l = last.load(Ordering::SeqCst);
        l > 0 && start.elapsed().as_millis() as u64 > l + (idle * 1000.0) as u64
    };
    let rate = cfg.rate;
    // What the device drew: HP-GL bytes, or the G-code lines a controller executed.
    let (drawn, overflowed) = match flow {
        penplot::device::Flow::Grbl => {
            let r = penplot::device::GrblSim::new(rate).run(&mut w, idle_over);
            (lines_bytes(&r.executed), r.overflowed)
        }
        penplot::device::Flow::Marlin => {
            let r = penplot::device::MarlinSim { corrupt_every: 0, seed: 0, faults: Default::default() }
                .run(&mut w, idle_over);
            (lines_bytes(&r), false)
        }
        _ => {
            let r = Simulator::new(cfg).run(&mut w, idle_over);
            (r.plotted, r.overflowed)
        }
    };
    if let Some(l) = link {
        if std::fs::read_link(l).is_ok_and(|t| t == std::path::Path::new(&name)) {
            let _ = std::fs::remove_file(l);
        }
    }
    let paper = profile.paper(opts.paper.as_deref())?;
    let page = penplot::geom::PageSize::new(paper.size_mm[0], paper.size_mm[1]);
    let map = penplot::output::PlotterMap::new(&profile, paper, page);
    let plotted = drawn_sheet(&profile, &map, page, &drawn);
    penplot::output::write_atomic(out, penplot::output::write_svg(&plotted, false).as_bytes())?;
    eprintln!(
        "penplot: plotted {} strokes from {} bytes{}",
        plotted.path_count(),
        drawn.len(),
        if overflowed { " (the buffer OVERFLOWED)" } else { "" }
    );
    Ok(())
}

/// `penplot convert`: one output file, or a directory of them converted in parallel with a progress
/// bar; in a batch each file's error is reported as it happens and the batch goes on.
fn convert(
    inputs: &[String],
    output: &str,
    opts: &Options,
    format: Option<&str>,
    jobs: Option<usize>,
) -> Result<()> {
    use indicatif::{ProgressBar, ProgressStyle};
    use rayon::prelude::*;
    let plan = penplot::convert::plan(inputs, output, format, opts)?;
    if let Some(dir) = &plan.dir {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, &e))?;
    }
    if let [(input, out)] = &plan.jobs[..] {
        warn(&penplot::convert::convert_one(input, out, plan.format, opts)?);
        return Ok(());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(|e| Error::usage(format!("--jobs: {e}")))?;
    let bar = ProgressBar::new(plan.jobs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} files  {elapsed} elapsed, {eta} left  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let failures = pool.install(|| {
        plan.jobs
            .par_iter()
            .filter(|(input, out)| {
                let result = penplot::convert::convert_one(input, out, plan.format, opts);
                bar.inc(1);
                match result {
                    Ok(w) => {
                        bar.suspend(|| warn(&w));
                        false
                    }
                    Err(e) => {
                        let msg = if e.message.contains(input.as_str()) {
                            e.message.clone()
                        } else {
                            format!("{input}: {}", e.message)
                        };
                        bar.suspend(|| eprintln!("penplot: error: {msg}"));
                        true
                    }
                }
            })
            .count()
    });
    bar.finish_and_clear();
    let n = plan.jobs.len();
    eprintln!(
        "penplot: converted {} of {n} files{}",
        n - failures,
        if failures == 0 { String::new() } else { format!(", {failures} failed") }
    );
    if failures == 0 {
        Ok(())
    } else {
        Err(Error::input(format!("{failures} of {n} files could not be converted (see above)")))
    }
}

/// Prints clap's help and version as clap does; a usage error as one line (DESIGN §7), exit 2.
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
    eprintln!("penplot: error: {first} (see `penplot --help`)");
    ExitCode::from(2)
}

fn main() -> ExitCode {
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
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("penplot: error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
