//! The jobs behind the commands: load an input into a drawing, optimise it, emit it. The binary only
//! parses arguments and prints; tests call these functions directly.

use crate::error::{Error, Result};
use crate::geom::Drawing;
use crate::input::parse_hpgl;
use crate::ops::{self, Stats};
use crate::output::{self, Format, PlotterMap};
use crate::profile::{Language, Profile};
use crate::scene::Scene;
use std::collections::BTreeMap;
use std::path::Path;

/// The device used when HP-GL is written without `--device`.
pub const DEFAULT_DEVICE: &str = "hp7475a";

/// The margin `--fit` keeps by default, mm.
pub const DEFAULT_MARGIN_MM: f64 = 10.0;

/// Options shared by the commands. The defaults are the command line's: strokes reordered, a
/// 10 mm margin for `fit`, the default device of the output's language.
///
/// ```
/// let o = penplot::job::Options::default();
/// assert!(o.optimize && !o.fit && o.margin == penplot::job::DEFAULT_MARGIN_MM);
/// ```
#[derive(Clone, Debug)]
pub struct Options {
    /// `--device`: a profile name or path.
    pub device: Option<String>,
    /// `--paper`: one of the device's papers.
    pub paper: Option<String>,
    /// `--tolerance` in mm (scenes only).
    pub tolerance: Option<f64>,
    /// Whether to reorder strokes (on by default; `--no-optimize` turns it off).
    pub optimize: bool,
    /// How SVG input is sorted into layers.
    pub layers: crate::input::LayerMode,
    /// Fit the drawing to the device's paper (or the page) within `margin`.
    pub fit: bool,
    /// Margin in mm for `fit`.
    pub margin: f64,
    /// Fit G2/G3 arcs in G-code where the dialect allows.
    pub arcs: bool,
    /// Write HP-GL/2 `PE` in base 32 (7-bit) rather than base 64.
    pub pe_base32: bool,
    /// Which optimisations run when `optimize` is set.
    pub ops: ops::Optimize,
    /// Hatch the filled shapes of SVG input with these settings (`--fill hatch`).
    pub fill_hatch: Option<ops::hatch::Hatch>,
    /// Let scene items read files outside the scene's folder (`--allow-outside-files`).
    pub allow_outside_files: bool,
    /// How SVG text is drawn (`--text`): single-stroke faces (the default) or outlines.
    pub text: crate::input::svg::TextMode,
    /// How SVG dashes are drawn (`--dashes pattern|solid`).
    pub dashes: crate::input::DashMode,
    /// Filled SVG shapes hide what they cover, in paint order (`--occlude`); for a scene, the
    /// default of its `[[svg]]` items.
    pub occlude: bool,
    /// Cut what lies beyond the paper's plottable area (`--clip`); without it such a drawing is
    /// refused, on every device, with the ways to make it fit.
    pub clip: bool,
    /// Fold the drawing's layers onto the pens the device has (`--fold-pens`, see
    /// [`ops::fold`]); without it a drawing with more pens than an HP-GL device's is refused.
    pub fold_pens: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            device: None,
            paper: None,
            tolerance: None,
            optimize: true,
            layers: Default::default(),
            fit: false,
            margin: DEFAULT_MARGIN_MM,
            arcs: false,
            pe_base32: false,
            ops: Default::default(),
            fill_hatch: None,
            allow_outside_files: false,
            text: Default::default(),
            dashes: Default::default(),
            occlude: false,
            clip: false,
            fold_pens: false,
        }
    }
}

impl Options {
    /// Names the device that will be used for `format` when none is named: [`DEFAULT_DEVICE`] for
    /// HP-GL, [`DEFAULT_GCODE_DEVICE`] for G-code. Everything that depends on the device — `--fit`
    /// onto its paper, the sort by its speeds, its pens — then sees the device the output is for.
    pub fn resolve_device_for(&mut self, format: Format) {
        if self.device.is_none() {
            self.device = match format {
                Format::Hpgl => Some(DEFAULT_DEVICE.to_string()),
                Format::Gcode => Some(DEFAULT_GCODE_DEVICE.to_string()),
                Format::Svg | Format::Png => None,
            };
        }
    }
}

/// The default device for G-code output.
pub const DEFAULT_GCODE_DEVICE: &str = "grbl-servo";

/// The kinds of input, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// A scene (`.toml`).
    Scene,
    /// HP-GL (`.hpgl`, `.plt`, `.hp`, `.hpg`).
    Hpgl,
    /// SVG (`.svg`, `.svgz`).
    Svg,
    /// G-code (`.gcode`, `.nc`).
    Gcode,
}

/// The input kind of a path.
pub fn input_kind(path: &str) -> Result<InputKind> {
    let ext = Path::new(path).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "toml" => Ok(InputKind::Scene),
        "hpgl" | "plt" | "hp" | "hpg" => Ok(InputKind::Hpgl),
        "svg" | "svgz" => Ok(InputKind::Svg),
        "gcode" | "nc" | "ngc" => Ok(InputKind::Gcode),
        _ if path == "-" => Ok(InputKind::Scene),
        _ if Path::new(path).is_dir() => Err(Error::usage(format!(
            "{path}: a folder: give the files in it (`{}/*.svg`)",
            path.trim_end_matches('/')
        ))),
        _ => Err(Error::usage(format!(
            "{path}: unknown input type `.{ext}`: give a scene (.toml), SVG (.svg, .svgz), HP-GL (.hpgl, .plt, .hp, .hpg) or G-code (.gcode, .nc, .ngc)"
        ))),
    }
}

/// The device profile named in the options, if any.
pub fn device(opts: &Options) -> Result<Option<Profile>> {
    opts.device.as_deref().map(Profile::find).transpose()
}

fn read_input(path: &str) -> Result<Vec<u8>> {
    use crate::input::file::{read_file, read_limited, MAX_INPUT_BYTES};
    if path == "-" {
        return read_limited(std::io::stdin(), "<stdin>", MAX_INPUT_BYTES);
    }
    read_file(Path::new(path), path, MAX_INPUT_BYTES)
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

/// Refuses `--text native` for a device that does not speak HP-GL (labels are drawn by an HP
/// plotter's own font; without a device, a preview draws that font).
fn check_text_mode(opts: &Options) -> Result<()> {
    if opts.text == crate::input::svg::TextMode::Native {
        if let Some(p) = device(opts)?.filter(|p| !matches!(p.language, Language::Hpgl | Language::Hpgl2)) {
            return Err(Error::usage(format!(
                "--text native: labels are drawn by an HP-GL plotter's own font, and `{}` does not speak HP-GL: use --text stroke",
                p.name
            )));
        }
    }
    Ok(())
}

/// [`load`], with the scene's similarity dimensions.
pub fn load_full(path: &str, opts: &Options) -> Result<Loaded> {
    let kind = input_kind(path)?;
    check_text_mode(opts)?;
    let bytes = read_input(path)?;
    let mut warnings = Vec::new();
    let mut dimensions = Vec::new();
    let mut drawing = match kind {
        InputKind::Scene => {
            let text = String::from_utf8(bytes)
                .map_err(|_| Error::input(format!("{path}: not a text file (a scene is UTF-8 TOML)")))?;
            let scene_opts = crate::scene::SceneOptions {
                allow_outside_files: opts.allow_outside_files,
                svg_dashes: opts.dashes,
                svg_occlude: opts.occlude,
            };
            let mut scene = Scene::parse_with(&text, path, &scene_opts)?;
            scene.set_text_mode(opts.text);
            warnings.extend(scene.warnings.iter().cloned());
            dimensions =
                scene.items.iter().filter_map(|i| i.dimension.map(|d| (i.label.clone(), d))).collect();
            scene.render(opts.tolerance)?
        }
        InputKind::Svg => {
            let tol = match opts.tolerance {
                Some(t) => {
                    crate::scene::check_tolerance(t).map_err(|m| Error::usage(format!("--tolerance: {m}")))?
                }
                None => crate::scene::DEFAULT_TOLERANCE,
            };
            let svg_opts = crate::input::SvgOptions {
                tolerance: tol,
                layers: opts.layers,
                text: opts.text,
                dashes: opts.dashes,
                occlude: opts.occlude,
                hatch: opts.fill_hatch,
                text_widths: crate::input::svg::text::TextWidths::Font,
            };
            let base = Path::new(path).parent();
            let (d, report) = crate::input::read_svg(&bytes, path, base, &svg_opts)?;
            warnings.extend(report.warnings);
            d
        }
        InputKind::Gcode => {
            let text = String::from_utf8_lossy(&bytes);
            let profile = device(opts)?;
            let plot = crate::input::parse_gcode(&text, profile.as_ref().and_then(|p| p.gcode.as_ref()));
            if let Some(ln) = plot.over_budget {
                return Err(Error::input(format!(
                    "{path}:{ln}: the program draws more than {} points (arcs of tiny chords?), more than penplot reads",
                    crate::input::gcode::MAX_POINTS
                )));
            }
            if plot.bad_count > 0 {
                let (ln, l) = &plot.bad_lines[0];
                warnings.push(format!(
                    "{path}:{ln}: {} line(s) could not be read, the first: `{}`",
                    plot.bad_count,
                    l.trim()
                ));
            }
            gcode_drawing(&plot, profile.as_ref(), opts)?
        }
        InputKind::Hpgl => {
            let plot = parse_hpgl(&bytes);
            if let Some(at) = plot.over_budget {
                return Err(Error::input(format!(
                    "{path}: stopped at byte {at}: the file draws more than {} points (arcs and circles of tiny chords?), more than penplot reads",
                    crate::input::hpgl::MAX_POINTS
                )));
            }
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
                None => {
                    let p = Profile::find(DEFAULT_DEVICE)?;
                    plot.to_drawing_in(None, p.unit_mm, paper_mm(&p))
                }
            }
        }
    };
    drawing
        .check_range(crate::scene::COORDINATE_LIMIT)
        .map_err(|m| Error::input(format!("{path}: {m}: the file holds a number too large to plot")))?;
    if opts.fit {
        // On a device, the drawing is fitted into the paper's plottable (hard-clip) area, on a
        // page the size of that paper, so the writer finds the same paper again and nothing
        // fitted is cut.
        let (area, page) = match device(opts)? {
            Some(p) => {
                let paper = p.paper_for_page(opts.paper.as_deref(), drawing.page)?;
                let page = crate::geom::PageSize::new(paper.size_mm[0], paper.size_mm[1]);
                (PlotterMap::new(&p, paper, page).clip_rect(), page)
            }
            None => (
                crate::geom::Rect::from_corners(
                    crate::geom::Point::ZERO,
                    crate::geom::Point::new(drawing.page.width, drawing.page.height),
                ),
                drawing.page,
            ),
        };
        let (w, h) = (area.max.x - area.min.x, area.max.y - area.min.y);
        if 2.0 * opts.margin >= w.min(h) || opts.margin < 0.0 {
            return Err(Error::usage(format!(
                "--margin {} mm does not fit the {w:.1} × {h:.1} mm plottable area",
                opts.margin
            )));
        }
        ops::layout::fit(&mut drawing, crate::geom::PageSize::new(w, h), opts.margin, true);
        drawing.transform(&crate::geom::Affine::from_translation(area.min));
        drawing.page = page;
    }
    if opts.optimize && !matches!(kind, InputKind::Hpgl | InputKind::Gcode) {
        let mut o = opts.ops.clone();
        // With a device, sort by what the plotter spends: the time of the pen-up moves.
        if o.speed.is_none() {
            o.speed = device(opts)?.map(|p| p.speed);
        }
        ops::optimize(&mut drawing, &o);
    }
    let warnings = name_warnings(path, warnings);
    Ok(Loaded { drawing, warnings, dimensions })
}

/// The plottable area of a profile's first paper, mm.
fn paper_mm(p: &Profile) -> crate::geom::Point {
    let paper = &p.papers[0];
    crate::geom::Point::new(
        (paper.x_range[1] - paper.x_range[0]) as f64 * p.unit_mm,
        (paper.y_range[1] - paper.y_range[0]) as f64 * p.unit_mm,
    )
}

/// One policy for every device: a drawing with segments beyond the paper's plottable area is
/// refused with the ways to make it fit (`--fit`, a larger `--paper`), or, with `--clip`, cut to
/// it and said so. Segments within half a plotter unit of the edge are inside (the writers round
/// to units).
fn within_paper<'a>(
    drawing: &'a Drawing,
    map: &PlotterMap,
    paper: &str,
    profile: &Profile,
    opts: &Options,
    warnings: &mut Vec<String>,
) -> Result<std::borrow::Cow<'a, Drawing>> {
    let rect = map.clip_rect();
    let outside = ops::clip::count_outside(drawing, &rect, 0.5 * profile.unit_mm);
    if outside == 0 {
        return Ok(std::borrow::Cow::Borrowed(drawing));
    }
    let (w, h) = (rect.max.x - rect.min.x, rect.max.y - rect.min.y);
    if !opts.clip {
        return Err(Error::input(format!(
            "{outside} segment(s) lie beyond the {paper} paper's plottable area of {} ({w:.0} × {h:.0} mm): give --fit to scale the drawing onto it, a larger --paper (see `penplot devices`), or --clip to cut what lies beyond",
            profile.name
        )));
    }
    let mut cut = drawing.clone();
    ops::clip::clip_drawing(&mut cut, &rect);
    warnings.push(format!(
        "{outside} segment(s) beyond the {paper} paper's plottable area of {} were cut (--clip)",
        profile.name
    ));
    Ok(std::borrow::Cow::Owned(cut))
}

/// What a writer's report says to the user: segments clipped at the paper's hard-clip area.
/// (Strokes left out as smaller than one step of the device are counted in the report but not
/// warned about: they draw nothing a pen could show, and saying so for every drawing is noise.)
fn writer_warnings(clipped: usize, _dropped: usize, paper: &str, profile: &Profile) -> Vec<String> {
    let mut w = Vec::new();
    if clipped > 0 {
        w.push(format!(
            "{clipped} segment(s) lie outside the {paper} paper's plottable area of {} and were clipped: give --fit to scale the drawing onto the paper, or a larger --paper (see `penplot devices`)",
            profile.name
        ));
    }
    w
}

/// What to say of labels an HP-GL writer drew as strokes ([`output::HpglReport::labels_as_strokes`]).
fn label_warning(as_strokes: usize, paper: &str) -> Option<String> {
    (as_strokes > 0).then(|| {
        format!(
            "{as_strokes} label(s) reach beyond the {paper} paper's plottable area (or would be drawn mirrored): drawn as strokes of the plotter's font and clipped, not sent as labels"
        )
    })
}

/// A G-code plot on a page: through the device's mapping when one is given, else flipped (machine y
/// up, page y down) on a page that fits it with a 10 mm margin.
fn gcode_drawing(
    plot: &crate::input::GcodePlot,
    profile: Option<&Profile>,
    opts: &Options,
) -> Result<Drawing> {
    use crate::geom::Polyline;
    match profile {
        Some(p) => {
            let paper = p.paper(opts.paper.as_deref())?;
            let page = crate::geom::PageSize::new(
                (paper.x_range[1] - paper.x_range[0]) as f64 * p.unit_mm,
                (paper.y_range[1] - paper.y_range[0]) as f64 * p.unit_mm,
            );
            let map = PlotterMap::new(p, paper, page);
            let mut d = Drawing::new(page);
            for s in &plot.strokes {
                d.add(1, Polyline::new(s.iter().map(|q| map.to_page(*q / p.unit_mm)).collect()));
            }
            Ok(d)
        }
        None => {
            let frame = paper_mm(&Profile::find(DEFAULT_GCODE_DEVICE)?);
            Ok(crate::input::unmapped_drawing(plot.strokes.iter().map(|s| (1, &s[..])), frame))
        }
    }
}

/// HP-GL (HP-GL/2 with `PE` for HP-GL/2 devices) for a drawing on a device (default
/// [`DEFAULT_DEVICE`]), with warnings about clipping.
///
/// ```
/// use penplot::geom::{Drawing, PageSize, Point, Polyline};
/// let mut d = Drawing::new(PageSize::named("a4").unwrap().landscape());
/// d.add(2, Polyline::new(vec![Point::new(100.0, 100.0), Point::new(150.0, 100.0)]));
/// let (hpgl, warnings) = penplot::job::to_hpgl(&d, &penplot::job::Options::default())?;
/// let text = String::from_utf8(hpgl).unwrap();
/// assert!(text.starts_with("IN;") && text.contains("SP2;") && text.ends_with("PU;SP0;"));
/// assert!(warnings.is_empty());
/// // Read back with the HP-GL reader: one stroke of 50 mm in plotter units (±½ unit).
/// let back = penplot::input::parse_hpgl(text.as_bytes());
/// let s = &back.strokes[0].1;
/// let unit = penplot::profile::Profile::find("hp7475a")?.unit_mm;
/// assert!(((s[1].x - s[0].x) * unit - 50.0).abs() < unit);
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn to_hpgl(drawing: &Drawing, opts: &Options) -> Result<(Vec<u8>, Vec<String>)> {
    let profile = match device(opts)? {
        Some(p) => p,
        None => Profile::find(DEFAULT_DEVICE)?,
    };
    to_hpgl_for(drawing, &profile, opts)
}

/// [`to_hpgl`] for a given profile (for example one whose paper limits were read from the plotter).
pub fn to_hpgl_for(drawing: &Drawing, profile: &Profile, opts: &Options) -> Result<(Vec<u8>, Vec<String>)> {
    let profile = profile.clone();
    let paper = profile.paper_for_page(opts.paper.as_deref(), drawing.page)?;
    let map = PlotterMap::new(&profile, paper, drawing.page);
    match profile.language {
        Language::Gcode => {
            Err(Error::usage(format!("device `{}` speaks G-code: write a .gcode file", profile.name)))
        }
        Language::Ebb => Err(Error::usage(format!(
            "device `{}` speaks EBB commands, planned on the host: plot to it (`penplot plot`)",
            profile.name
        ))),
        Language::Hpgl | Language::Hpgl2 => {
            let mut policy = Vec::new();
            let drawing = &*on_pens(drawing, &profile, opts, &mut policy)?;
            let drawing = &*within_paper(drawing, &map, &paper.name, &profile, opts, &mut policy)?;
            // (bytes, clipped segments, dropped strokes, labels drawn as strokes)
            let (bytes, clipped, dropped, as_strokes) = if profile.language == Language::Hpgl2 {
                let base = if opts.pe_base32 { output::PeBase::B32 } else { output::PeBase::B64 };
                let (bytes, r) = output::pe::write_hpgl2_report(drawing, &map, base, profile.resolution());
                (bytes, r.clipped_segments, r.dropped_strokes, r.labels_as_strokes)
            } else {
                let (text, r) = output::write_hpgl(drawing, &profile, &map);
                (text.into_bytes(), r.clipped_segments, r.dropped_strokes, r.labels_as_strokes)
            };
            let mut w = policy;
            w.extend(writer_warnings(clipped, dropped, &paper.name, &profile));
            w.extend(label_warning(as_strokes, &paper.name));
            Ok((bytes, w))
        }
    }
}

/// The drawing on the pens the device has. With `--fold-pens` its layers are folded onto them
/// ([`ops::fold::fold_pens`]) and the warnings say which went where. Without it, an HP-GL
/// drawing with a pen the carousel lacks is refused ([`check_pens`]); on a one-pen machine the
/// layers are drawn one after another, pausing for each pen: the AxiDraw's plan parks for it, and
/// the G-code parks and waits where `penplot plot` asks for the pen (a G-code file says so in a
/// warning, as another sender would not ask).
fn on_pens<'a>(
    drawing: &'a Drawing,
    profile: &Profile,
    opts: &Options,
    warnings: &mut Vec<String>,
) -> Result<std::borrow::Cow<'a, Drawing>> {
    let used: Vec<u32> = drawing.layers.iter().filter(|l| !l.is_empty()).map(|l| l.pen).collect();
    let fits = used.iter().all(|&p| p >= 1 && p <= profile.pens);
    if opts.fold_pens && (!fits || (profile.pens == 1 && used.len() > 1)) {
        let mut folded = drawing.clone();
        let moves = ops::fold::fold_pens(&mut folded, profile.pens.max(1));
        let mut by_pen: BTreeMap<u32, Vec<String>> = BTreeMap::new();
        for m in &moves {
            by_pen.entry(m.to).or_default().push(m.name.clone().unwrap_or_else(|| format!("pen {}", m.from)));
        }
        let list: Vec<String> =
            by_pen.iter().map(|(p, names)| format!("pen {p}: {}", names.join(", "))).collect();
        warnings.push(format!(
            "{} layers folded onto the {} of `{}` (--fold-pens): {}",
            moves.len(),
            if profile.pens <= 1 { "one pen".to_string() } else { format!("{} pens", profile.pens) },
            profile.name,
            list.join("; ")
        ));
        return Ok(std::borrow::Cow::Owned(folded));
    }
    if matches!(profile.language, Language::Hpgl | Language::Hpgl2) {
        check_pens(drawing, profile)?;
    }
    Ok(std::borrow::Cow::Borrowed(drawing))
}

/// What to say of a G-code *file* for a one-pen machine with several layers: `penplot plot`
/// asks for each pen itself, but another sender does not (see [`on_pens`]).
fn one_pen_file_warning(drawing: &Drawing, profile: &Profile, opts: &Options) -> Option<String> {
    let used = drawing.layers.iter().filter(|l| !l.is_empty()).count();
    (profile.language == Language::Gcode && profile.pens <= 1 && used > 1 && !opts.fold_pens).then(|| format!(
        "the drawing has {used} layers (pens) and `{}` holds one pen: before each new pen the G-code parks the carriage at the origin and waits for it (`; pen N` marks the change); `penplot plot` asks for the pen there, another sender goes straight on (--fold-pens draws every layer with the one pen)",
        profile.name,
    ))
}

/// Refuses a drawing that uses a pen the HP-GL device does not have: `SP7` on a six-pen carousel
/// would fail on the plotter, so it never reaches it. (Dashed hidden lines of a wireframe go on
/// the item's pen + 1, and an SVG's layers on consecutive pens.)
pub fn check_pens(drawing: &Drawing, profile: &Profile) -> Result<()> {
    if let Some(l) = drawing.layers.iter().find(|l| !l.is_empty() && (l.pen == 0 || l.pen > profile.pens)) {
        return Err(Error::input(format!(
            "the drawing uses pen {} ({} in all) but `{}` has pens 1–{}: give --fold-pens to fold the layers onto its pens (nearest colours together), --layers single to draw all with pen 1, or a device with more pens; in a scene, an item's `pen` chooses it (dashed hidden lines use pen + 1)",
            drawing.layers.iter().filter(|l| !l.is_empty()).map(|l| l.pen).max().unwrap_or(l.pen),
            match drawing.layers.iter().filter(|l| !l.is_empty()).count() {
                1 => "1 layer".to_string(),
                n => format!("{n} layers"),
            },
            profile.name,
            profile.pens
        )));
    }
    Ok(())
}

/// G-code for a drawing on a G-code device (default [`DEFAULT_GCODE_DEVICE`]).
///
/// ```
/// use penplot::geom::{Drawing, PageSize, Point, Polyline};
/// let mut d = Drawing::new(PageSize::named("a4").unwrap());
/// d.add(1, Polyline::new(vec![Point::new(50.0, 50.0), Point::new(60.0, 50.0), Point::new(60.0, 60.0)]));
/// let (code, _) = penplot::job::to_gcode(&d, &penplot::job::Options::default())?;
/// let back = penplot::input::parse_gcode(&String::from_utf8(code).unwrap(), None);
/// assert_eq!(back.strokes.len(), 1);
/// assert_eq!(back.strokes[0].len(), 3);
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn to_gcode(drawing: &Drawing, opts: &Options) -> Result<(Vec<u8>, Vec<String>)> {
    let profile = match device(opts)? {
        Some(p) => p,
        None => Profile::find(DEFAULT_GCODE_DEVICE)?,
    };
    match profile.language {
        Language::Gcode => {}
        Language::Ebb => {
            return Err(Error::usage(format!(
                "device `{}` speaks EBB commands, planned on the host: plot to it (`penplot plot`)",
                profile.name
            )))
        }
        Language::Hpgl | Language::Hpgl2 => {
            return Err(Error::usage(format!(
                "device `{}` speaks {}: write a .hpgl file",
                profile.name,
                if profile.language == Language::Hpgl2 { "HP-GL/2" } else { "HP-GL" }
            )))
        }
    }
    let paper = profile.paper_for_page(opts.paper.as_deref(), drawing.page)?;
    let map = PlotterMap::new(&profile, paper, drawing.page);
    let mut w = Vec::new();
    let drawing = &*on_pens(drawing, &profile, opts, &mut w)?;
    let drawing = &*within_paper(drawing, &map, &paper.name, &profile, opts, &mut w)?;
    let (text, r) = output::gcode::write_gcode_report(drawing, &profile, &map, opts.arcs);
    w.extend(writer_warnings(r.clipped_segments, r.dropped_strokes, &paper.name, &profile));
    Ok((text.into_bytes(), w))
}

/// EBB commands for a drawing on an EBB device (AxiDraw), planned on the host
/// ([`crate::motion::ebb`]); a drawing beyond the paper (the travel) is refused.
pub fn to_ebb_for(drawing: &Drawing, profile: &Profile, opts: &Options) -> Result<output::ebb::EbbJob> {
    if profile.language != Language::Ebb {
        return Err(Error::usage(format!("device `{}` is not an EBB device", profile.name)));
    }
    let paper = profile.paper_for_page(opts.paper.as_deref(), drawing.page)?;
    let map = PlotterMap::new(profile, paper, drawing.page);
    let mut w = Vec::new();
    let drawing = &*on_pens(drawing, profile, opts, &mut w)?;
    let drawing = &*within_paper(drawing, &map, &paper.name, profile, opts, &mut w)?;
    let mut job = output::ebb::write_ebb(drawing, profile, paper, &map)?;
    w.append(&mut job.warnings);
    job.warnings = w;
    Ok(job)
}

/// Renders a drawing into the bytes of the format `out` names.
pub fn emit(
    drawing: &Drawing,
    out: &str,
    opts: &Options,
    travel: bool,
    dpi: f64,
) -> Result<(Vec<u8>, Vec<String>)> {
    emit_format(drawing, Format::from_path(out)?, opts, travel, dpi)
}

/// Renders a drawing into the bytes of `format`.
pub fn emit_format(
    drawing: &Drawing,
    format: Format,
    opts: &Options,
    travel: bool,
    dpi: f64,
) -> Result<(Vec<u8>, Vec<String>)> {
    drawing.check_range(crate::scene::COORDINATE_LIMIT).map_err(Error::input)?;
    let (bytes, mut warnings) = match format {
        Format::Svg => (output::write_svg(drawing, travel).into_bytes(), Vec::new()),
        Format::Png => (output::write_png(drawing, dpi, travel)?, Vec::new()),
        Format::Hpgl => to_hpgl(drawing, opts)?,
        Format::Gcode => to_gcode_file(drawing, opts)?,
    };
    if drawing.path_count() == 0 && drawing.label_count() == 0 {
        warnings.push("nothing to draw: the drawing has no strokes (the file holds only the set-up)".into());
    }
    Ok((bytes, warnings))
}

/// [`to_gcode`] for a file, which another sender may stream: with what it says of a one-pen
/// machine's pen changes ([`one_pen_file_warning`]).
fn to_gcode_file(drawing: &Drawing, opts: &Options) -> Result<(Vec<u8>, Vec<String>)> {
    let (bytes, mut w) = to_gcode(drawing, opts)?;
    if let Some(p) = device(opts)? {
        w.extend(one_pen_file_warning(drawing, &p, opts));
    }
    Ok((bytes, w))
}

/// Statistics of a drawing; with a device, the plot-time estimate and the size of its plotter file.
pub fn stats(drawing: &Drawing, opts: &Options) -> Result<Stats> {
    stats_with_warnings(drawing, opts).map(|(s, _)| s)
}

/// [`stats`], with what writing the plotter file warns of (segments beyond the paper, labels as
/// strokes), as `render` would say it: `stats` and `render` of one input warn alike.
pub fn stats_with_warnings(drawing: &Drawing, opts: &Options) -> Result<(Stats, Vec<String>)> {
    let mut s = Stats::of(drawing);
    let mut warnings = Vec::new();
    if let Some(p) = device(opts)? {
        let (bytes, w) = match p.language {
            Language::Gcode => to_gcode_file(drawing, opts)?,
            Language::Ebb => {
                let j = to_ebb_for(drawing, &p, opts)?;
                (j.text.into_bytes(), j.warnings)
            }
            _ => to_hpgl(drawing, opts)?,
        };
        s.plot_time_s = Some(plot_time(drawing, &bytes, &p));
        s.bytes = Some(bytes.len());
        warnings = w;
    }
    Ok((s, warnings))
}

/// The plot-time model for `drawing` on `profile`, whose plotter file is `code`: for a G-code
/// controller, its firmware's planner run on the host over the program ([`crate::motion`]: junction
/// speeds, look-ahead, stops at pen commands and dwells); for an HP plotter, which plans no
/// look-ahead, every move from rest to rest ([`ops::plot_time`]).
pub fn plot_time(drawing: &Drawing, code: &[u8], profile: &Profile) -> f64 {
    if profile.language == Language::Ebb {
        // The host planned it all: the commands' own durations and delays.
        return output::ebb::ebb_time(code);
    }
    if profile.language == Language::Gcode {
        let limits = crate::motion::Limits::of(profile);
        crate::motion::gcode_time(&String::from_utf8_lossy(code), profile.gcode.as_ref(), &limits)
    } else {
        ops::plot_time(drawing, &profile.speed)
    }
}

/// The margin around a label's text on its own page (`penplot text`), mm.
pub const LABEL_MARGIN_MM: f64 = 10.0;

/// `penplot text`: `text` set in `style` on a page of its own, as large as the text and a
/// [`LABEL_MARGIN_MM`] margin all round its ink; optimised unless
/// the options say not, as scenes are. Returns the drawing and the layout's warnings.
///
/// ```
/// use penplot::text::{Face, TextStyle};
/// let style = TextStyle::new(Face::by_name("serif").unwrap(), 7.0);
/// let (d, warnings) = penplot::job::label("Label\nline two", &style, &penplot::job::Options::default())?;
/// let b = d.bounds();
/// // The ink fills the page but for its margin.
/// assert!((b.min.x - 10.0).abs() < 1e-9 && (b.min.y - 10.0).abs() < 1e-9);
/// assert!((d.page.width - b.max.x - 10.0).abs() < 1e-9 && (d.page.height - b.max.y - 10.0).abs() < 1e-9);
/// assert!(warnings.is_empty());
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn label(text: &str, style: &crate::text::TextStyle, opts: &Options) -> Result<(Drawing, Vec<String>)> {
    use crate::geom::{PageSize, Point, Rect};
    check_text_mode(opts)?;
    let mut st = *style;
    st.anchor = crate::text::Anchor::Top;
    let mut drawing = Drawing::new(PageSize::new(1.0, 1.0));
    let (strokes, labels, warnings) = if opts.text == crate::input::svg::TextMode::Native {
        let set = crate::text::native::layout_native(text, Point::ZERO, &st)?;
        (set.strokes, set.labels, set.warnings)
    } else {
        let set = crate::text::layout(text, Point::ZERO, &st)?;
        (set.strokes, Vec::new(), set.warnings)
    };
    for s in strokes {
        drawing.add(1, s);
    }
    if !labels.is_empty() {
        drawing.layer_mut(1).labels.extend(labels);
    }
    // The ink as drawn (labels in the plotter's font, not their cells' room).
    let ink = crate::text::native::lower(&drawing).bounds();
    let ink = if ink.is_empty() { Rect::from_corners(Point::ZERO, Point::splat(st.size)) } else { ink };
    let m = LABEL_MARGIN_MM;
    let (mut w, mut h) = (ink.width() + 2.0 * m, ink.height() + 2.0 * m);
    // On a device, the page takes its paper's orientation, widened or heightened about the ink,
    // so that the label is not turned a quarter onto the paper (as a page of the other
    // orientation is, to fit).
    if let Some(p) = device(opts)? {
        let paper = p.paper(opts.paper.as_deref())?;
        let landscape = paper.x_range[1] - paper.x_range[0] >= paper.y_range[1] - paper.y_range[0];
        if landscape && h > w {
            w = h;
        } else if !landscape && w > h {
            h = w;
        }
    }
    drawing.page = PageSize::new(w, h);
    let corner = Point::new((w - ink.width()) / 2.0, (h - ink.height()) / 2.0);
    drawing.transform(&crate::geom::Affine::from_translation(corner - ink.min));
    drawing
        .check_range(crate::scene::COORDINATE_LIMIT)
        .map_err(|e| Error::input(format!("the label: {e}")))?;
    if opts.optimize {
        let mut o = opts.ops.clone();
        if o.speed.is_none() {
            o.speed = device(opts)?.map(|p| p.speed);
        }
        ops::optimize(&mut drawing, &o);
    }
    Ok((drawing, warnings))
}

/// Puts the file's name in front of each warning that does not already name it, so every line a
/// batch prints says which file it is about.
pub fn name_warnings(input: &str, warnings: Vec<String>) -> Vec<String> {
    warnings.into_iter().map(|w| if w.contains(input) { w } else { format!("{input}: {w}") }).collect()
}
