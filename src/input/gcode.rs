//! The G-code reader: strokes from the moves of [`crate::lang::gcode`] (G0 G1 G2 G3, G20 G21, G90
//! G91, G92, G28, with the pen state from the dialect's pen commands or, without a dialect, from
//! M3/M5, Z height, and G0 as travel).

use crate::geom::Point;
use crate::lang::gcode::{Event, Interpreter, LineKind};
use crate::profile::GcodeDialect;

/// What a G-code program drew, in mm (machine axes, y up).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GcodePlot {
    /// Strokes in plot order, mm.
    pub strokes: Vec<Vec<Point>>,
    /// Lines that could not be read (number, text), at most 100 kept.
    pub bad_lines: Vec<(usize, String)>,
    /// How many lines could not be read.
    pub bad_count: usize,
    /// Set when reading stopped at [`MAX_POINTS`]: the line it stopped at.
    pub over_budget: Option<usize>,
}

/// The most points one G-code program may produce (arcs multiply one line into many points).
pub const MAX_POINTS: usize = 20_000_000;

/// Reads G-code text through the one [`crate::lang::gcode::Interpreter`]. With a dialect, a line
/// equal to one of its pen-down (pen-up) commands lowers (lifts) the pen; without one, `M3`/`M4`
/// lower and `M5` lifts, a `Z` at or below 0 lowers and above 0 lifts, and where nothing says,
/// `G1`–`G3` draw and `G0` travels. A stroke is a run of pen-down moves.
///
/// ```
/// let p = penplot::input::parse_gcode("G21\nG90\nG0 X10 Y10\nM3\nG1 X20 Y10\nG1 X20 Y20\nM5\nG0 X0 Y0\n", None);
/// assert_eq!(p.strokes.len(), 1);
/// assert_eq!(p.strokes[0].len(), 3);
/// assert_eq!(p.bad_count, 0);
/// ```
pub fn parse_gcode(text: &str, dialect: Option<&GcodeDialect>) -> GcodePlot {
    let mut plot = GcodePlot::default();
    let mut cur: Vec<Point> = Vec::new();
    let mut strokes: Vec<Vec<Point>> = Vec::new();
    let flush = |cur: &mut Vec<Point>, strokes: &mut Vec<Vec<Point>>| {
        if cur.len() >= 2 {
            strokes.push(std::mem::take(cur));
        }
        cur.clear();
    };
    let mut on = |e: Event| match e {
        Event::Move { from, to, down: true, .. } => {
            if cur.last() != Some(&from) {
                flush(&mut cur, &mut strokes);
                cur.push(from);
            }
            cur.push(to);
        }
        Event::Move { down: false, .. } | Event::PenState(false) => flush(&mut cur, &mut strokes),
        Event::Z { to, .. } if to > 0.0 => flush(&mut cur, &mut strokes),
        _ => {}
    };
    let mut g = Interpreter::new(dialect);
    for (ln, raw) in text.lines().enumerate() {
        if g.moves() > MAX_POINTS {
            plot.over_budget = Some(ln + 1);
            break;
        }
        if g.line(raw, &mut on) == LineKind::Bad {
            plot.bad_count += 1;
            if plot.bad_lines.len() < 100 {
                plot.bad_lines.push((ln + 1, raw.to_string()));
            }
        }
    }
    flush(&mut cur, &mut strokes);
    plot.strokes = strokes;
    plot
}
