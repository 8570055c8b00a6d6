//! penplot: a pen-plotter driver and vector toolpath generator.
//!
//! The modules follow the pipeline (DESIGN §1): [`geom`] and [`profile`] at the bottom; [`curve`]
//! generates and flattens; [`ops`] optimises; [`input`] reads HP-GL; [`output`] emits previews and
//! plotter languages; [`text`] sets single-stroke text (scenes, SVG, labels); [`scene`] reads scene
//! files into drawings; [`job`] ties them together for the command line. The library never prints
//! and never exits: it returns values and [`Error`]s, and the binary talks to the terminal.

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
