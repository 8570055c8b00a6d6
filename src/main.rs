//! The `penplot` command line: parses arguments, calls the library, prints results and one-line
//! errors. Exit codes (DESIGN §7): 1 bad input, 2 usage, 3 device or link failure.

use clap::{Parser, Subcommand};
use penplot::job::{self, Options};
use penplot::profile::Profile;
use penplot::{Error, Result};
use std::process::ExitCode;

/// penplot — pen-plotter toolpaths: curves and drawings to HP-GL, with SVG/PNG previews.
#[derive(Parser)]
#[command(name = "penplot", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file to a plotter file or a preview (the extension of -o picks the format).
    Render {
        /// The scene (.toml), or - for standard input.
        scene: String,
        /// Output: .svg, .png or .hpgl/.plt; - writes to standard output (SVG).
        #[arg(short, long)]
        output: String,
        #[command(flatten)]
        dev: DeviceArgs,
        /// Flattening tolerance in mm on the page (default: the scene's, else 0.05).
        #[arg(long, value_name = "MM")]
        tolerance: Option<f64>,
        /// Keep the items in file order and direction (no stroke sorting).
        #[arg(long)]
        no_optimize: bool,
        /// PNG resolution in dots per inch.
        #[arg(long, default_value_t = 150.0, value_name = "N")]
        dpi: f64,
    },
    /// Preview a scene or an HP-GL file as SVG or PNG.
    Preview {
        /// A scene (.toml) or HP-GL file (.hpgl, .plt, .hp, .hpg).
        input: String,
        /// Output .svg or .png.
        #[arg(short, long)]
        output: String,
        /// Also draw the pen-up moves (SVG: in a group id="travel").
        #[arg(long)]
        travel: bool,
        /// PNG resolution in dots per inch.
        #[arg(long, default_value_t = 150.0, value_name = "N")]
        dpi: f64,
        #[command(flatten)]
        dev: DeviceArgs,
    },
    /// Print statistics: strokes, segments, pen-down and pen-up lengths, bounds; with --device also
    /// the estimated plot time and the plotter file's size.
    Stats {
        /// A scene (.toml) or HP-GL file.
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
    },
    /// List the device profiles (shipped and your own) with their papers.
    Devices,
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

fn options(dev: DeviceArgs, tolerance: Option<f64>, no_optimize: bool) -> Options {
    Options { device: dev.device, paper: dev.paper, tolerance, optimize: !no_optimize }
}

fn warn(warnings: &[String]) {
    for w in warnings {
        eprintln!("penplot: warning: {w}");
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render { scene, output, dev, tolerance, no_optimize, dpi } => {
            if penplot::job::input_kind(&scene)? != penplot::job::InputKind::Scene {
                return Err(Error::usage(format!(
                    "{scene}: `render` takes a scene (.toml); use `preview` for HP-GL files"
                )));
            }
            let opts = options(dev, tolerance, no_optimize);
            let (drawing, w) = job::load(&scene, &opts)?;
            warn(&w);
            let out = if output == "-" { "-.svg" } else { output.as_str() };
            let (bytes, w) = job::emit(&drawing, out, &opts, false, dpi)?;
            warn(&w);
            penplot::output::write_atomic(&output, &bytes)
        }
        Command::Preview { input, output, travel, dpi, dev } => {
            let opts = options(dev, None, false);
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
        Command::Stats { input, dev, json, no_optimize, dimension } => {
            let opts = options(dev, None, no_optimize);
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
                println!("{}", serde_json::to_string(&s).map_err(|e| Error::input(e.to_string()))?);
            } else {
                println!("paths        {}", s.paths);
                println!("segments     {}", s.segments);
                println!("pen down     {:.3} mm", s.pen_down_mm);
                println!("pen up       {:.3} mm", s.pen_up_mm);
                println!("pen lifts    {}", s.pen_lifts);
                println!("pen changes  {}", s.pen_changes);
                let b = s.bounds_mm;
                println!("bounds       [{:.3}, {:.3}] – [{:.3}, {:.3}] mm", b[0], b[1], b[2], b[3]);
                if let Some(t) = s.plot_time_s {
                    println!("plot time    {:.1} s ({:.1} min)", t, t / 60.0);
                }
                if let Some(n) = s.bytes {
                    println!("plotter file {n} bytes");
                }
                for d in &s.similarity_dimensions {
                    println!("dimension    {:.4}  (similarity, {})", d.dimension, d.item);
                }
                if let Some(d) = s.box_dimension {
                    println!("dimension    {d:.4}  (box counting, whole drawing)");
                }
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
                        println!("{:<12} {:?}  {}", p.name, p.language, p.description);
                        println!("{:<12} papers: {}   [{origin}]", "", papers.join(", "));
                    }
                    Err(e) => eprintln!("penplot: warning: {origin}: {e}"),
                }
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("penplot: error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
