//! The HP-GL reader: the project's one HP-GL interpreter (previews of `.hpgl` files and reading back
//! what the writer produced both go through it).
//!
//! It reads IN, SP, PU, PD, PA, PR (with the separators real files use: commas, spaces, `;`, new
//! lines, optional terminators, any letter case), skips device-control escapes (`ESC.X…:`) and labels
//! (`LB…ETX`), and reports other instructions as unsupported with their counts rather than failing.

use crate::geom::{Drawing, PageSize, Point, Polyline};
use crate::output::PlotterMap;
use std::collections::BTreeMap;

/// What an HP-GL program drew, in plotter units (y up as the plotter has it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HpglPlot {
    /// Strokes per pen, in plot order, in plotter units.
    pub strokes: Vec<(u32, Vec<Point>)>,
    /// Instructions that were not understood, with how often they occurred.
    pub unsupported: BTreeMap<String, usize>,
}

struct State {
    pos: Point,
    absolute: bool,
    down: bool,
    pen: u32,
    current: Vec<Point>,
}

impl State {
    fn flush(&mut self, plot: &mut HpglPlot) {
        if self.current.len() >= 2 {
            plot.strokes.push((self.pen.max(1), std::mem::take(&mut self.current)));
        }
        self.current.clear();
    }
    fn move_to(&mut self, p: Point, plot: &mut HpglPlot) {
        if self.down {
            if self.current.is_empty() {
                self.current.push(self.pos);
            }
            self.current.push(p);
        } else {
            self.flush(plot);
        }
        self.pos = p;
    }
}

/// Parses HP-GL text (bytes, as files may hold any byte) into strokes.
pub fn parse_hpgl(data: &[u8]) -> HpglPlot {
    let mut plot = HpglPlot::default();
    let mut st = State { pos: Point::ZERO, absolute: true, down: false, pen: 1, current: Vec::new() };
    let mut label_end = 0x03u8;
    let n = data.len();
    let mut i = 0;
    while i < n {
        let c = data[i];
        if c == 0x1b {
            // Device control: ESC . X [params] [:]
            i += 1;
            if i < n && data[i] == b'.' {
                i += 2;
                while i < n && (data[i].is_ascii_digit() || data[i] == b';' || data[i] == b',') {
                    i += 1;
                }
                if i < n && data[i] == b':' {
                    i += 1;
                }
            }
            continue;
        }
        if !c.is_ascii_alphabetic() {
            i += 1;
            continue;
        }
        if i + 1 >= n || !data[i + 1].is_ascii_alphabetic() {
            i += 1;
            continue;
        }
        let mnemonic = [c.to_ascii_uppercase(), data[i + 1].to_ascii_uppercase()];
        i += 2;
        if &mnemonic == b"LB" {
            while i < n && data[i] != label_end {
                i += 1;
            }
            i += 1;
            continue;
        }
        if &mnemonic == b"DT" {
            if i < n && data[i] != b';' {
                label_end = data[i];
                i += 1;
            }
            continue;
        }
        // Parameters: everything up to the next letter or `;`.
        let start = i;
        while i < n && !data[i].is_ascii_alphabetic() && data[i] != b';' && data[i] != 0x1b {
            i += 1;
        }
        let params = parse_numbers(&data[start..i]);
        match &mnemonic {
            b"IN" | b"DF" => {
                st.flush(&mut plot);
                st.absolute = true;
                st.down = false;
                if &mnemonic == b"IN" {
                    st.pos = Point::ZERO;
                }
            }
            b"SP" => {
                st.flush(&mut plot);
                st.pen = params.first().map(|v| v.max(0.0) as u32).unwrap_or(0);
                if !st.current.is_empty() {
                    st.current.clear();
                }
            }
            b"PU" | b"PD" | b"PA" | b"PR" => {
                match &mnemonic {
                    b"PU" => {
                        st.down = false;
                        st.flush(&mut plot);
                    }
                    b"PD" => st.down = true,
                    b"PA" => st.absolute = true,
                    _ => st.absolute = false,
                }
                for pair in params.chunks_exact(2) {
                    let p = Point::new(pair[0], pair[1]);
                    let target = if st.absolute { p } else { st.pos + p };
                    st.move_to(target, &mut plot);
                }
            }
            _ => {
                let name = String::from_utf8_lossy(&mnemonic).into_owned();
                *plot.unsupported.entry(name).or_insert(0) += 1;
            }
        }
    }
    st.flush(&mut plot);
    plot
}

fn parse_numbers(bytes: &[u8]) -> Vec<f64> {
    let text = String::from_utf8_lossy(bytes);
    text.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .filter_map(|s| s.trim_start_matches('+').parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .collect()
}

impl HpglPlot {
    /// The strokes on a page: through `map` when the device and paper are known, else with the
    /// plotter unit `unit_mm`, y flipped, on a page that fits the strokes with a 10 mm margin.
    pub fn to_drawing(&self, map: Option<(&PlotterMap, PageSize)>, unit_mm: f64) -> Drawing {
        let mut d;
        match map {
            Some((m, page)) => {
                d = Drawing::new(page);
                for (pen, pts) in &self.strokes {
                    d.add(*pen, Polyline::new(pts.iter().map(|&p| m.to_page(p)).collect()));
                }
            }
            None => {
                let mut b = crate::geom::Rect::EMPTY;
                for (_, pts) in &self.strokes {
                    for &p in pts {
                        b.include(p);
                    }
                }
                if b.is_empty() {
                    b = crate::geom::Rect::from_corners(Point::ZERO, Point::ZERO);
                }
                let margin = 10.0;
                let page =
                    PageSize::new(b.width() * unit_mm + 2.0 * margin, b.height() * unit_mm + 2.0 * margin);
                d = Drawing::new(page);
                for (pen, pts) in &self.strokes {
                    let mapped = pts
                        .iter()
                        .map(|p| {
                            Point::new((p.x - b.min.x) * unit_mm + margin, (b.max.y - p.y) * unit_mm + margin)
                        })
                        .collect();
                    d.add(*pen, Polyline::new(mapped));
                }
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
        assert_eq!(p.strokes.len(), 3);
        assert_eq!(
            p.strokes[0],
            (2, vec![Point::new(100.0, 100.0), Point::new(200.0, 100.0), Point::new(200.0, 200.0)])
        );
        assert_eq!(
            p.strokes[1],
            (2, vec![Point::new(210.0, 200.0), Point::new(210.0, 210.0), Point::new(220.0, 210.0)])
        );
        assert_eq!(p.strokes[2], (1, vec![Point::new(220.0, 210.0), Point::new(0.0, 0.0)]));
        assert!(p.unsupported.is_empty());
        let q = parse_hpgl(b"IN;XX1;CI50;");
        assert_eq!(q.unsupported.get("CI"), Some(&1));
    }
}
