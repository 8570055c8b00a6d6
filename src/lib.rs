//! penplot: a pen-plotter driver and vector toolpath generator.
//!
//! The modules follow the pipeline (DESIGN §1): [`geom`] and [`profile`] at the bottom; [`curve`]
//! generates and flattens; [`ops`] optimises; [`input`] reads SVG/HP-GL; [`output`] emits previews and
//! plotter languages; [`scene`] reads scene files into drawings. The library never prints and never
//! exits: it returns values and [`Error`]s, and the binary talks to the terminal.

#![warn(missing_docs)]

pub mod curve;
pub mod error;
pub mod geom;

pub use error::{Error, ErrorKind, Result};
