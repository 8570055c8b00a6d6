//! One function per command: each reads its flags, calls the library, and says what it did.

use super::terminal::*;
use super::*;

fn options(dev: DeviceArgs, tolerance: Option<f64>, no_optimize: bool) -> Options {
    Options {
        device: dev.device,
        paper: dev.paper,
        clip: dev.clip,
        fold_pens: dev.fold_pens,
        tolerance,
        optimize: !no_optimize,
        allow_outside_files: ALLOW_OUTSIDE_FILES.load(std::sync::atomic::Ordering::Relaxed),
        ..Options::default()
    }
}

/// Binds the viewer of `input` at `listen`, loads the drawing once (a bad input is refused here),
/// says if the port moved, prints the page's address and opens it unless `no_open`.
fn start_viewer(listen: &str, input: &str, opts: Options, no_open: bool) -> Result<penplot::view::Viewer> {
    let viewer = penplot::view::Viewer::bind(listen, input, opts)?;
    viewer.check()?;
    if let Some(n) = viewer.note() {
        say!("penplot: {n}");
    }
    let url = viewer.url();
    out!("{url}");
    if !no_open {
        open_browser(&url);
    }
    Ok(viewer)
}

pub(super) fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render { scene, output, dev, tolerance, no_optimize, fit, dpi, fmt, ops } => {
            if penplot::job::input_kind(&scene)? != penplot::job::InputKind::Scene {
                return Err(Error::usage(format!(
                    "{scene}: `render` takes a scene (.toml); use `convert` for SVG, HP-GL and G-code files (`preview` to look at one)"
                )));
            }
            let mut opts = options(dev, tolerance, no_optimize);
            fit.apply(&mut opts);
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
        Command::Preview { input, output, travel, tolerance, dpi, dev, fit, svg } => {
            let mut opts = options(dev, tolerance, false);
            fit.apply(&mut opts);
            svg.apply(&mut opts)?;
            let (drawing, w) = job::load(&input, &opts)?;
            warn(&w);
            match penplot::output::Format::from_path(&output)? {
                penplot::output::Format::Svg | penplot::output::Format::Png => {}
                _ => {
                    return Err(Error::usage(format!(
                        "{output}: a preview is .svg or .png; write plotter files with `convert` (or `render` for a scene)"
                    )))
                }
            }
            let (bytes, _) = job::emit(&drawing, &output, &opts, travel, dpi)?;
            penplot::output::write_atomic(&output, &bytes)
        }
        Command::Stats {
            input,
            dev,
            json,
            no_optimize,
            fit,
            dimension,
            tsplib,
            tour_bound,
            tolerance,
            ops,
            svg,
        } => {
            let mut opts = options(dev, tolerance, no_optimize);
            fit.apply(&mut opts);
            ops.apply(&mut opts)?;
            svg.apply(&mut opts)?;
            let loaded = job::load_full(&input, &opts)?;
            warn(&loaded.warnings);
            let (mut s, w) = job::stats_with_warnings(&loaded.drawing, &opts)?;
            warn(&w);
            s.similarity_dimensions = loaded
                .dimensions
                .iter()
                .map(|(item, d)| penplot::ops::stats::ItemDimension { item: item.clone(), dimension: *d })
                .collect();
            if dimension {
                s.box_dimension = penplot::ops::dimension::box_counting_dimension(&loaded.drawing);
            }
            let strokes: Vec<penplot::geom::Polyline> = loaded.drawing.paths().cloned().collect();
            if let Some(file) = &tsplib {
                let name = std::path::Path::new(&input).file_stem().map(|s| s.to_string_lossy().into_owned());
                let text = penplot::ops::tour::tsplib(
                    &strokes,
                    penplot::geom::Point::ZERO,
                    name.as_deref().unwrap_or(""),
                );
                penplot::output::write_atomic(file, text.as_bytes())?;
            }
            let bound = if tour_bound {
                if loaded.drawing.layers.len() > 1 {
                    return Err(Error::usage(format!(
                        "--tour-bound: {input} has {} layers; the bound is for one layer's strokes",
                        loaded.drawing.layers.len()
                    )));
                }
                // The bound is for the travel between strokes, as `pen up` counts it; the closed
                // tour adds the moves from home and back, as a TSPLIB solver's tour has them.
                let home = penplot::geom::Point::ZERO;
                let closed = s.pen_up_mm
                    + strokes.first().and_then(|p| p.start()).map_or(0.0, |e| e.distance(home))
                    + strokes.last().and_then(|p| p.end()).map_or(0.0, |e| e.distance(home));
                Some((penplot::ops::tour::lower_bound(&strokes, None, s.pen_up_mm), closed))
            } else {
                None
            };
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
                if let Some((b, closed)) = bound {
                    out!(
                        "tour bound   {b:.3} mm  (Held–Karp 1-tree; pen up is {:.4}× it)",
                        s.pen_up_mm / b.max(1e-12)
                    );
                    out!("closed tour  {closed:.3} mm  (pen up with the moves from home and back, to compare with a TSPLIB solver's tour)");
                }
            }
            Ok(())
        }
        Command::Plot(args) => plot(args),
        Command::Text(args) => text(args),
        Command::Fonts { json, sample } => fonts(json, sample.as_deref()),
        Command::View { input, dev, tolerance, no_optimize, fit, margin, listen, no_open, ops, svg } => {
            let mut opts = options(dev, tolerance, no_optimize);
            ops.apply(&mut opts)?;
            svg.apply(&mut opts)?;
            opts.fit = fit;
            opts.margin = margin;
            let viewer = start_viewer(&listen, &input, opts, no_open)?;
            say!("penplot: viewing {input} at {} (Ctrl-C to stop)", viewer.url());
            viewer.serve()
        }
        Command::Simulate { dev, pty, render, idle, speed } => {
            simulate(dev, pty.as_deref(), &render, idle, speed)
        }
        Command::Pen { state, dev, port } => {
            use penplot::device::ebb::EbbAction;
            let a = match state.as_str() {
                "up" => EbbAction::PenUp,
                "down" => EbbAction::PenDown,
                _ => EbbAction::PenToggle,
            };
            control(dev, &port, a)
        }
        Command::Frame { input, dev, port, fit, margin } => {
            let mut opts = options(dev, None, false);
            opts.fit = fit;
            opts.margin = margin;
            let profile = job::device(&opts)?.ok_or_else(|| Error::usage("frame needs --device"))?;
            let paper = profile.paper(opts.paper.as_deref())?.name.clone();
            let (drawing, w) = job::load(&input, &opts)?;
            warn(&w);
            let said = penplot::session::frame(&profile, &paper, &drawing, &port)?;
            out!("{said}");
            Ok(())
        }
        Command::Home { dev, port } => control(dev, &port, penplot::device::ebb::EbbAction::Home),
        Command::Motors { dev, port, .. } => control(dev, &port, penplot::device::ebb::EbbAction::MotorsOff),
        Command::Status { dev, port } => control(dev, &port, penplot::device::ebb::EbbAction::Status),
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
            let all = Profile::all();
            // The name column as wide as the longest name (a user's profile may be longer).
            let w = all
                .iter()
                .filter_map(|(_, p)| p.as_ref().ok())
                .map(|p| p.name.chars().count())
                .max()
                .unwrap_or(12);
            for (origin, p) in all {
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
                        out!("{:<w$} {:<8} {}", p.name, p.language.to_string(), p.description);
                        out!("{:<w$} papers: {}   [{origin}]", "", papers.join(", "));
                    }
                    Err(e) => say!("penplot: warning: {origin}: {e}"),
                }
            }
            Ok(())
        }
    }
}

/// `penplot text`: a label on a page of its own, written as `render` writes.
fn text(a: TextArgs) -> Result<()> {
    use penplot::text::{Align, Face, TextStyle};
    let face = Face::find(&a.font).map_err(|e| {
        let message = match penplot::input::svg::text::nearest_face(&a.font) {
            Some(f) => format!(
                "unknown font `{}`: the nearest is `{}` (what SVG text in {} is set in); or {}",
                a.font,
                f.name,
                a.font,
                e.message.split_once(": ").map_or(e.message.as_str(), |(_, rest)| rest)
            ),
            None => e.message,
        };
        Error::usage(format!("--font: {message}"))
    })?;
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
    opts.text = match a.mode.as_str() {
        "stroke" => penplot::input::svg::TextMode::Stroke,
        "native" => penplot::input::svg::TextMode::Native,
        "outline" => return Err(Error::usage("--text outline is for SVG text: use stroke or native")),
        m => {
            return Err(Error::usage(format!(
                "--text {m}: use stroke (set in --font) or native (an HP-GL plotter's own font)"
            )))
        }
    };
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
        let mut opts =
            options(DeviceArgs { device: None, paper: None, clip: false, fold_pens: false }, None, true);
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

/// `penplot plot`: streams a drawing to a plotter (or the simulated one) with the profile's flow
/// control, a progress bar, Ctrl-C that stops safely, and a checkpoint that `--resume` continues from
/// ([`penplot::session::plot`]).
fn plot(a: PlotArgs) -> Result<()> {
    use penplot::session::{PlotRequest, Target};
    use std::sync::atomic::Ordering;
    if a.dev.device.is_none() {
        return Err(Error::usage("plot needs --device (see `penplot devices`)"));
    }
    if a.port.is_none() && a.simulate.is_none() {
        return Err(Error::usage(
            "plot needs a plotter: give --port PATH (see `penplot ports`), or --simulate OUT.svg to plot on a simulated one",
        ));
    }
    // Ctrl-C, SIGTERM and SIGHUP all ask for the same safe stop (buffer discarded, pen lifted,
    // checkpoint kept). A second signal does not cut it short: leaving now could leave the pen
    // down on the paper, and the stop is bounded by its own time-outs.
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) && !STOP_NOTED.swap(true, Ordering::SeqCst) {
            say!("penplot: stopping safely: lifting the pen, one moment");
        }
    });
    let mut opts = options(a.dev, a.tolerance, false);
    a.svg.apply(&mut opts)?;
    opts.fit = a.fit;
    opts.margin = a.margin;
    let profile = job::device(&opts)?.ok_or_else(|| Error::usage("plot needs --device"))?;
    let flow = a.flow.as_deref().map(penplot::device::Flow::parse).transpose()?;
    let (drawing, w) = job::load(&a.input, &opts)?;
    warn(&w);
    // The page following the plot: the same input and options, so the same strokes in the same order.
    let live = if a.view {
        let viewer = start_viewer(&a.listen, &a.input, opts.clone(), a.no_open)?;
        let live = viewer.live();
        std::thread::spawn(move || viewer.serve());
        Some(live)
    } else {
        None
    };
    let target = match (a.port, a.simulate) {
        (Some(path), _) => Target::Port(path),
        (None, Some(sheet)) => Target::Simulator { sheet: svg_sheet(&sheet, "--simulate")?, speed: a.speed },
        (None, None) => {
            return Err(Error::usage(
                "plot needs a plotter: give --port PATH (see `penplot ports`), or --simulate OUT.svg to plot on a simulated one",
            ))
        }
    };
    let paper = profile.paper_for_page(opts.paper.as_deref(), drawing.page)?.name.clone();
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {bytes}/{total_bytes}  {elapsed} elapsed, {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let pen_names = drawing.layers.iter().filter_map(|l| Some((l.pen, l.name.clone()?))).collect();
    let mut term = Terminal { bar, live: live.clone(), pen_names };
    let name = profile.name.clone();
    let sheet = match &target {
        Target::Simulator { sheet, .. } => Some(sheet.clone()),
        Target::Port(_) => None,
    };
    let req = PlotRequest {
        input: a.input,
        drawing,
        profile,
        paper,
        options: opts,
        target,
        baud: a.baud,
        flow,
        checkpoint: a.checkpoint,
        resume: a.resume,
    };
    let result = penplot::session::plot(req, &mut term);
    term.bar.finish_and_clear();
    if let Some(l) = &live {
        match &result {
            Ok(_) => l.end("the plot is done"),
            Err(e) => l.end(&format!("the plot stopped: {e}")),
        }
        // A page following the plot (or opening late) is told how it ended before the server goes.
        l.wait_told(std::time::Duration::from_secs(5));
    }
    let done = result?;
    if let (Some(out), Some(n)) = (sheet, done.sheet_strokes) {
        say!("penplot: {out}: the simulated {name} has plotted {n} strokes on its sheet");
    }
    say!("penplot: sent {} to {}", done.summary, done.port);
    Ok(())
}

/// `penplot pen|home|motors off|status`: one direct command to the device on `port`
/// ([`penplot::session::control`]).
fn control(dev: DeviceArgs, port: &str, action: penplot::device::ebb::EbbAction) -> Result<()> {
    let opts = options(dev, None, false);
    let profile = job::device(&opts)?.ok_or_else(|| Error::usage("give --device (see `penplot devices`)"))?;
    let said = penplot::session::control(&profile, port, action)?;
    out!("{said}");
    Ok(())
}

/// `penplot simulate`: a simulated plotter on a pseudo-terminal for other programs to plot to
/// ([`penplot::session::serve`]).
#[cfg(unix)]
fn simulate(dev: DeviceArgs, link: Option<&str>, out: &str, idle: f64, speed: f64) -> Result<()> {
    let out = &svg_sheet(out, "--render")?;
    let opts = options(dev, None, false);
    let profile =
        job::device(&opts)?.ok_or_else(|| Error::usage("simulate needs --device (see `penplot devices`)"))?;
    let paper = profile.paper(opts.paper.as_deref())?.name.clone();
    let req = penplot::session::ServeRequest {
        profile,
        paper,
        link: link.map(str::to_string),
        idle_s: idle,
        speed,
    };
    let served = penplot::session::serve(&req, |name| {
        say!(
            "penplot: simulated {} listening on {name}{} (ends {idle} s after the host closes the port)",
            req.profile.name,
            link.map(|l| format!(" (linked at {l})")).unwrap_or_default()
        )
    })?;
    penplot::output::write_atomic(out, penplot::output::write_svg(&served.sheet, false).as_bytes())?;
    say!(
        "penplot: plotted {} strokes from {} bytes{}",
        served.sheet.path_count(),
        served.drawn.bytes.len(),
        if served.drawn.overflowed { " (the buffer OVERFLOWED)" } else { "" }
    );
    if let Some(n) = &served.drawn.note {
        say!("penplot: {n}");
    }
    Ok(())
}

#[cfg(not(unix))]
fn simulate(_: DeviceArgs, _: Option<&str>, _: &str, _: f64, _: f64) -> Result<()> {
    Err(Error::usage("`simulate` needs pseudo-terminals, which this system does not have"))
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
                        bar.suspend(|| say!("penplot: error: {msg}"));
                        true
                    }
                }
            })
            .count()
    });
    bar.finish_and_clear();
    let n = plan.jobs.len();
    if failures == 0 {
        say!("penplot: converted {n} of {n} files");
        Ok(())
    } else {
        Err(Error::input(format!(
            "converted {} of {n} files; {failures} could not be (see above)",
            n - failures
        )))
    }
}

/// The simulated sheet's file: an SVG, so a name that says otherwise (`out.png`) is refused
/// rather than filled with SVG.
fn svg_sheet(path: &str, flag: &str) -> Result<String> {
    match penplot::output::Format::from_path(path) {
        Ok(penplot::output::Format::Svg) => Ok(path.to_string()),
        _ if path == "/dev/null" => Ok(path.to_string()),
        _ => Err(Error::usage(format!(
            "{flag} {path}: the simulated sheet is written as SVG: give a name ending in .svg (then `penplot preview` it to PNG)"
        ))),
    }
}
