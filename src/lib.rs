//! penplot: a pen-plotter driver and vector toolpath generator.
//!
//! The modules follow the pipeline (DESIGN §1): [`geom`] and [`profile`] at the bottom; [`curve`]
//! generates and flattens; [`ops`] optimises; [`input`] reads HP-GL; [`output`] emits previews and
//! plotter languages; [`scene`] reads scene files into drawings; [`job`] ties them together for the
//! command line. The library never prints and never exits: it returns values and [`Error`]s, and the
//! binary talks to the terminal.

#![warn(missing_docs)]

pub mod curve;
pub mod error;
pub mod fractal;
pub mod geom;
pub mod input;
pub mod job;
pub mod ops;
pub mod output;
pub mod profile;
pub mod scene;
pub mod wire;

pub use error::{Error, ErrorKind, Result};
