//! The HP-GL reader: strokes from the pen moves of [`crate::lang::hpgl`] (previews of `.hpgl` files
//! and reading back what the writer produced both go through it).
//!
//! Labels (`LB`) are drawn by the interpreter's character generator in a single-stroke face;
//! instructions it does not carry out are reported with their counts rather than failing.

use crate::geom::{Drawing, PageSize, Point, Polyline};
use crate::lang::hpgl::{Event, Interpreter};

use crate::profile::PlotterMap;
use std::collections::BTreeMap;

/// What an HP-GL program drew, in plotter units (y up as the plotter has it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HpglPlot {
    /// Strokes per pen, in plot order, in plotter units.
    pub strokes: Vec<(u32, Vec<Point>)>,
    /// Instructions that were not understood, with how often they occurred.
    pub unsupported: BTreeMap<String, usize>,
    /// Set when reading stopped at [`MAX_POINTS`]: the byte offset it stopped at.
    pub over_budget: Option<usize>,
}

/// The most points one HP-GL program may produce (arcs and circles multiply a few bytes into many
/// points): 20 million, a few hundred megabytes, far beyond a real plot. Reading stops there.
pub const MAX_POINTS: usize = 20_000_000;

/// Reads HP-GL (and HP-GL/2) bytes into strokes in plotter units, through the one
/// [`crate::lang::hpgl::Interpreter`]: a stroke is a run of pen-down moves, broken by a pen-up move,
/// a pen change or a jump.
///
/// ```
/// // A square in absolute moves, then one relative stroke on pen 2.
/// let p = penplot::input::parse_hpgl(b"IN;SP1;PU0,0;PD100,0,100,100,0,100,0,0;PU;SP2;PR10,10;PD50,0;");
/// assert_eq!(p.strokes.len(), 2);
/// assert_eq!(p.strokes[0].1.len(), 5);
/// assert_eq!(p.strokes[1].0, 2);
/// assert_eq!(p.strokes[1].1.last().map(|q| (q.x, q.y)), Some((60.0, 10.0)));
/// ```
pub fn parse_hpgl(data: &[u8]) -> HpglPlot {
    let mut plot = HpglPlot::default();
    let mut pen = 1u32;
    let mut cur: Vec<Point> = Vec::new();
    let flush = |cur: &mut Vec<Point>, pen: u32, plot: &mut HpglPlot| {
        if cur.len() >= 2 {
            plot.strokes.push((pen, std::mem::take(cur)));
        }
        cur.clear();
    };
    let mut on = |e: Event<'_>| match e {
        Event::Move { from, to, down: true } => {
            if cur.last() != Some(&from) {
                flush(&mut cur, pen, &mut plot);
                cur.push(from);
            }
            cur.push(to);
        }
        Event::Move { down: false, .. } => flush(&mut cur, pen, &mut plot),
        Event::SelectPen(p) => {
            flush(&mut cur, pen, &mut plot);
            pen = p.max(1);
        }
        Event::Unsupported(m) => *plot.unsupported.entry(m.to_string()).or_insert(0) += 1,
        _ => {}
    };
    let mut hp = Interpreter::new();
    let mut over = None;
    for (i, &b) in data.iter().enumerate() {
        if hp.moves() > MAX_POINTS {
            over = Some(i);
            break;
        }
        hp.feed(b, &mut on);
    }
    if over.is_none() {
        hp.finish(&mut on);
    }
    flush(&mut cur, pen, &mut plot);
    plot.over_budget = over;
    plot
}

impl HpglPlot {
    /// [`HpglPlot::to_drawing_in`] with the plotter's origin as the only fixed point.
    pub fn to_drawing(&self, map: Option<(&PlotterMap, PageSize)>, unit_mm: f64) -> Drawing {
        self.to_drawing_in(map, unit_mm, Point::ZERO)
    }

    /// The strokes on a page: through `map` when the device and paper are known, else with the
    /// plotter unit `unit_mm`, y flipped, on a page that fits the strokes with a 10 mm margin.
    /// Without a map, `frame` (mm) is the plotter area kept on the page whatever the drawing covers
    /// (see [`crate::input::unmapped_drawing`]).
    pub fn to_drawing_in(&self, map: Option<(&PlotterMap, PageSize)>, unit_mm: f64, frame: Point) -> Drawing {
        let mut d;
        match map {
            Some((m, page)) => {
                d = Drawing::new(page);
                for (pen, pts) in &self.strokes {
                    d.add(*pen, Polyline::new(pts.iter().map(|&p| m.to_page(p)).collect()));
                }
            }
            None => {
                let mm: Vec<(u32, Vec<Point>)> = self
                    .strokes
                    .iter()
                    .map(|(pen, pts)| (*pen, pts.iter().map(|&p| p * unit_mm).collect()))
                    .collect();
                d = crate::input::unmapped_drawing(mm.iter().map(|(pen, pts)| (*pen, &pts[..])), frame);
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_relative_absolute_and_odd_separators() {
        let p = parse_hpgl(b"in;sp2;pa100,100;pd200 100 200,200;pu;PR10,0;PD0,10,+10,0;\x1b.I81;;17:SP1;PD;PA0,0;LBhello PD1,1\x03PU;");
        assert!(p.strokes.len() > 3 + 10, "the label's strokes follow");
        assert_eq!(
            p.strokes[0],
            (2, vec![Point::new(100.0, 100.0), Point::new(200.0, 100.0), Point::new(200.0, 200.0)])
        );
        assert_eq!(
            p.strokes[1],
            (2, vec![Point::new(210.0, 200.0), Point::new(210.0, 210.0), Point::new(220.0, 210.0)])
        );
        assert_eq!(p.strokes[2], (1, vec![Point::new(220.0, 210.0), Point::new(0.0, 0.0)]));
        // The label "hello PD1,1" is drawn, not read as instructions; nothing was unknown.
        assert!(p.unsupported.is_empty(), "{:?}", p.unsupported);
        let q = parse_hpgl(b"IN;XX1;PA100,0;CI50;");
        assert_eq!(q.unsupported.get("XX"), Some(&1));
        // CI draws a closed circle of 5° chords about the current point and returns there.
        assert_eq!(q.strokes.len(), 1);
        assert_eq!(q.strokes[0].1.len(), 73);
        assert!(q.strokes[0].1.iter().all(|p| (p.distance(Point::new(100.0, 0.0)) - 50.0).abs() < 1e-9));
    }
}
