//! penplot: a pen-plotter driver and vector toolpath generator.
//!
//! The modules follow the pipeline — generate, flatten, optimise, emit, stream:
//!
//! - **generate**: [`curve`] (every spline family), [`fractal`], [`wire`] (meshes, projections,
//!   hidden lines, shading as hatching), [`text`] (single-stroke fonts), [`scene`] (scene files into
//!   drawings); [`input`] reads SVG, HP-GL and G-code;
//! - **flatten**: [`curve::flatten`] within a guaranteed tolerance, into a [`geom::Drawing`];
//! - **optimise**: [`ops`] (merge, the pen-up tour, simplify, clip, hatch, folding layers onto pens, stats);
//! - **emit**: [`output`] writes SVG, PNG, HP-GL, HP-GL/2 and G-code; [`lang`] is each plotter
//!   language's one interpreter; [`motion`] the machines' time models;
//! - **stream**: [`device`] (one folder per protocol: HP-GL, Grbl, Marlin, EBB, each with its
//!   simulator), [`session`] (a plot with checkpoints and resume, or a simulator served on a
//!   pseudo-terminal), [`view`] (the browser viewer).
//!
//! [`profile`] describes the devices; [`job`] ties load → optimise → emit together with the command
//! line's defaults ([`job::Options::default`]); [`convert`] converts files and folders. The library
//! never prints and never exits: it returns values and [`Error`]s, and the binary talks to the
//! terminal.
//!
//! ```
//! // A scene with a circle of radius 30 mm, flattened within 0.05 mm and written as an SVG preview.
//! let scene = penplot::scene::Scene::parse(
//!     "[[curve]]\ntype = \"circle\"\ncenter = [100, 100]\nradius = 30\n",
//!     "example.toml",
//! )?;
//! let drawing = scene.render(None)?;
//! let stats = penplot::ops::Stats::of(&drawing);
//! assert!((stats.pen_down_mm - 60.0 * std::f64::consts::PI).abs() < 0.06 * 2.0 * std::f64::consts::PI);
//! let svg = penplot::output::write_svg(&drawing, false);
//! assert!(svg.contains("<polyline"));
//! # Ok::<(), penplot::Error>(())
//! ```
//!
//! The small pipeline the command line runs — load a file, optimise, write for a device, and plot
//! it on the simulated device:
//!
//! ```
//! use penplot::job::{self, Options};
//! let dir = tempfile::tempdir()?;
//! let scene = dir.path().join("circle.toml");
//! std::fs::write(&scene, "[[curve]]\ntype = \"circle\"\ncenter = [100, 100]\nradius = 30\n")?;
//! // The command line's defaults: strokes reordered, the device's first paper.
//! let opts = Options { device: Some("hp7475a".into()), ..Options::default() };
//! let (drawing, _warnings) = job::load(scene.to_str().unwrap(), &opts)?;
//! let (hpgl, _) = job::emit_format(&drawing, penplot::output::Format::Hpgl, &opts, false, 150.0)?;
//! assert!(hpgl.starts_with(b"IN;") && hpgl.windows(2).any(|w| w == b"PD"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod convert;
pub mod curve;
pub mod device;
pub mod error;
pub mod fractal;
pub mod geom;
pub mod input;
pub mod job;
pub mod lang;
pub mod motion;
pub mod ops;
pub mod output;
pub mod profile;
pub mod rng;
pub mod scene;
pub mod session;
pub mod text;
#[cfg(feature = "view")]
pub mod view;
pub mod wire;

pub use error::{Error, ErrorKind, Result};
