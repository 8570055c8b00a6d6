//! The plotter languages, each interpreted in one place.
//!
//! [`hpgl`] (HP-GL and HP-GL/2, with [`pe`]'s number code) and [`gcode`] turn a plotter program into
//! what it does — pen moves with their state — incrementally, as a plotter reads it. Everything that
//! needs to know what a program means is built on them: the readers in [`crate::input`], the job
//! splitter and resume preamble in [`crate::device`], the host's motion estimate, and the simulated
//! plotters. [`grbl`] is the Grbl 1.1h firmware's own reading of a line (its parser's rules, error
//! codes, `$` commands and reply formats), on which the simulated Grbl runs.

pub mod ebb;
pub mod gcode;
pub mod grbl;
pub mod hpgl;
pub mod marlin;
pub mod pe;
