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
    /// Set when reading stopped at [`MAX_POINTS`]: the byte offset it stopped at.
    pub over_budget: Option<usize>,
}

struct State {
    pos: Point,
    absolute: bool,
    down: bool,
    pen: u32,
    current: Vec<Point>,
    /// User-unit scaling from `IP`/`SC`: plotter = offset + scale · user.
    scale: Option<(Point, Point)>,
    p1p2: (Point, Point),
    /// Input window (`IW`), plotter units.
    window: Option<(Point, Point)>,
    /// Polygon mode: strokes collected until `EP`/`FP`.
    polygon: Option<Vec<Vec<Point>>>,
    chord_deg: f64,
    /// Points produced so far, against [`MAX_POINTS`].
    points: usize,
}

/// The most points one HP-GL program may produce (arcs and circles multiply a few bytes into many
/// points): 20 million, a few hundred megabytes, far beyond a real plot. Reading stops there.
pub const MAX_POINTS: usize = 20_000_000;

impl State {
    fn new() -> State {
        State {
            pos: Point::ZERO,
            absolute: true,
            down: false,
            pen: 1,
            current: Vec::new(),
            scale: None,
            p1p2: (Point::ZERO, Point::new(10000.0, 7500.0)),
            window: None,
            polygon: None,
            chord_deg: 5.0,
            points: 0,
        }
    }

    fn flush(&mut self, plot: &mut HpglPlot) {
        if self.current.len() >= 2 {
            let stroke = std::mem::take(&mut self.current);
            match &mut self.polygon {
                Some(poly) => poly.push(stroke),
                None => self.emit(stroke, plot),
            }
        }
        self.current.clear();
    }

    fn emit(&self, stroke: Vec<Point>, plot: &mut HpglPlot) {
        match self.window {
            None => plot.strokes.push((self.pen.max(1), stroke)),
            Some((lo, hi)) => {
                let r = crate::geom::Rect::from_corners(lo, hi);
                let mut pieces = Vec::new();
                crate::ops::clip::clip_polyline(&Polyline::new(stroke), &r, &mut pieces);
                for p in pieces {
                    plot.strokes.push((self.pen.max(1), p.points));
                }
            }
        }
    }

    /// User units to plotter units.
    fn to_plotter(&self, p: Point) -> Point {
        match self.scale {
            Some((off, k)) => off + p * k,
            None => p,
        }
    }

    /// A relative step in user units to plotter units.
    fn step(&self, d: Point) -> Point {
        match self.scale {
            Some((_, k)) => d * k,
            None => d,
        }
    }

    fn move_to(&mut self, p: Point, plot: &mut HpglPlot) {
        self.points += 1;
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

    /// Draws (or moves along) an arc about `c` from the current position over `sweep` degrees
    /// (counter-clockwise positive, as HP-GL has it), in chords of `chord` degrees.
    fn arc(&mut self, c: Point, sweep: f64, chord: f64, plot: &mut HpglPlot) {
        let r = self.pos.distance(c);
        let a0 = (self.pos - c).to_angle();
        let chord = if chord.abs() < 0.5 { 0.5 } else { chord.abs().min(180.0) };
        let n = ((sweep.abs() / chord).ceil() as usize).clamp(1, 100_000);
        for i in 1..=n {
            let a = a0 + (sweep * i as f64 / n as f64).to_radians();
            let p = c + Point::new(a.cos(), a.sin()) * r;
            self.move_to(p, plot);
        }
    }

    /// Draws a closed outline through `corners` with the pen down, then restores the pen and position.
    fn outline(&mut self, corners: &[Point], plot: &mut HpglPlot) {
        let (pos, down) = (self.pos, self.down);
        self.flush(plot);
        self.down = true;
        for &c in corners {
            self.move_to(c, plot);
        }
        self.move_to(pos, plot);
        self.flush(plot);
        self.down = down;
        self.pos = pos;
    }
}

/// Instructions that change nothing a pen drawing shows (line types, character sizes, status
/// queries…): read and passed over silently.
const IGNORED: &[&str] = &[
    "VS", "FS", "LT", "PT", "FT", "SI", "SR", "SL", "DI", "DR", "CS", "CA", "SS", "SA", "PW", "WU", "NP",
    "BP", "PS", "OI", "OS", "OE", "OH", "OA", "OD", "OF", "OC", "OP", "OW", "OT", "OL", "OG", "OK", "OO",
    "AS", "CT", "CV", "ES", "MC", "PC", "PG", "QL", "RO", "TL", "UL", "LA", "LO", "CP", "TR", "SM", "AF",
    "AH", "CC", "CM", "DC", "DP", "DL", "DS", "DV", "GC", "GM", "IM", "KY", "NR", "PB", "SG", "TB", "EC",
    "FR", "MG", "MT", "RF", "SV", "CF", "LM", "BL", "PP", "SB", "FN", "BF", "DF",
];

/// Parses HP-GL (and HP-GL/2) bytes into strokes in plotter units.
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
    let mut st = State::new();
    let mut label_end = 0x03u8;
    let n = data.len();
    let mut i = 0;
    while i < n {
        if st.points > MAX_POINTS {
            plot.over_budget = Some(i);
            break;
        }
        let c = data[i];
        if c == 0x1b {
            // Device control: ESC . X [params] [:]; PCL escapes (ESC E, ESC % …) too.
            i += 1;
            if i < n && data[i] == b'.' {
                i += 2;
                while i < n && (data[i].is_ascii_digit() || data[i] == b';' || data[i] == b',') {
                    i += 1;
                }
                if i < n && data[i] == b':' {
                    i += 1;
                }
            } else if i < n && data[i] == b'%' {
                i += 1;
                while i < n && (data[i].is_ascii_digit() || data[i] == b'-') {
                    i += 1;
                }
                i += 1;
            } else {
                i += 1;
            }
            continue;
        }
        if !c.is_ascii_alphabetic() || i + 1 >= n || !data[i + 1].is_ascii_alphabetic() {
            i += 1;
            continue;
        }
        let mnemonic = [c.to_ascii_uppercase(), data[i + 1].to_ascii_uppercase()];
        i += 2;
        match &mnemonic {
            b"LB" => {
                while i < n && data[i] != label_end {
                    i += 1;
                }
                i += 1;
                *plot.unsupported.entry("LB".into()).or_insert(0) += 1;
                continue;
            }
            b"DT" => {
                if i < n && data[i] != b';' {
                    label_end = data[i];
                    i += 1;
                }
                continue;
            }
            b"PE" => {
                i = parse_pe(data, i, &mut st, &mut plot);
                continue;
            }
            _ => {}
        }
        // Parameters: everything up to the next letter or `;`.
        let start = i;
        while i < n && !data[i].is_ascii_alphabetic() && data[i] != b';' && data[i] != 0x1b {
            i += 1;
        }
        let params = parse_numbers(&data[start..i]);
        let pt = |k: usize| Point::new(params[k], params[k + 1]);
        match &mnemonic {
            b"IN" | b"DF" => {
                st.flush(&mut plot);
                st.absolute = true;
                st.scale = None;
                st.window = None;
                st.polygon = None;
                if &mnemonic == b"IN" {
                    st.down = false;
                    st.pos = Point::ZERO;
                }
            }
            b"SP" => {
                st.flush(&mut plot);
                st.pen = params.first().map(|v| v.max(0.0) as u32).unwrap_or(0);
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
                    let target = if st.absolute { st.to_plotter(p) } else { st.pos + st.step(p) };
                    st.move_to(target, &mut plot);
                }
            }
            b"IP" => {
                if params.len() >= 4 {
                    st.p1p2 = (pt(0), pt(2));
                } else if params.len() >= 2 {
                    let d = st.p1p2.1 - st.p1p2.0;
                    st.p1p2 = (pt(0), pt(0) + d);
                }
            }
            b"SC" => {
                if params.len() >= 4 {
                    let (xmin, xmax, ymin, ymax) = (params[0], params[1], params[2], params[3]);
                    let (p1, p2) = st.p1p2;
                    if xmax != xmin && ymax != ymin {
                        let k = Point::new((p2.x - p1.x) / (xmax - xmin), (p2.y - p1.y) / (ymax - ymin));
                        st.scale = Some((p1 - Point::new(xmin, ymin) * k, k));
                    }
                } else {
                    st.scale = None;
                }
            }
            b"IW" => {
                st.flush(&mut plot);
                st.window = if params.len() >= 4 { Some((pt(0), pt(2))) } else { None };
            }
            b"CI" => {
                if let Some(&r) = params.first() {
                    let r = st.step(Point::new(r, 0.0)).x.abs();
                    let chord = params.get(1).copied().unwrap_or(st.chord_deg);
                    let c = st.pos;
                    let steps = ((360.0 / chord.abs().clamp(0.5, 180.0)).ceil() as usize).clamp(4, 100_000);
                    let pts: Vec<Point> = (0..=steps)
                        .map(|k| {
                            let a = (k as f64 / steps as f64) * std::f64::consts::TAU;
                            c + Point::new(a.cos(), a.sin()) * r
                        })
                        .collect();
                    let (pos, down) = (st.pos, st.down);
                    st.flush(&mut plot);
                    st.pos = pts[0];
                    st.down = true;
                    for p in &pts[1..] {
                        st.move_to(*p, &mut plot);
                    }
                    st.flush(&mut plot);
                    st.pos = pos;
                    st.down = down;
                }
            }
            b"AA" | b"AR" => {
                if params.len() >= 3 {
                    let c = if &mnemonic == b"AA" { st.to_plotter(pt(0)) } else { st.pos + st.step(pt(0)) };
                    let chord = params.get(3).copied().unwrap_or(st.chord_deg);
                    st.arc(c, params[2], chord, &mut plot);
                }
            }
            b"EA" | b"ER" | b"RA" | b"RR" => {
                if params.len() >= 2 {
                    let o = st.pos;
                    let q = if mnemonic[1] == b'A' { st.to_plotter(pt(0)) } else { o + st.step(pt(0)) };
                    st.outline(&[Point::new(q.x, o.y), q, Point::new(o.x, q.y)], &mut plot);
                }
            }
            b"PM" => match params.first().map(|v| *v as i64).unwrap_or(0) {
                0 => {
                    st.flush(&mut plot);
                    st.polygon = Some(Vec::new());
                }
                1 => st.flush(&mut plot),
                _ => {
                    st.flush(&mut plot);
                    if let Some(poly) = st.polygon.take() {
                        st.polygon = Some(poly);
                    }
                }
            },
            b"EP" | b"FP" => {
                if let Some(poly) = st.polygon.take() {
                    for stroke in poly {
                        let mut s2 = stroke;
                        if s2.first() != s2.last() {
                            if let Some(&f) = s2.first() {
                                s2.push(f);
                            }
                        }
                        st.emit(s2, &mut plot);
                    }
                    st.polygon = Some(Vec::new());
                    if &mnemonic == b"EP" || &mnemonic == b"FP" {
                        // Polygon buffer stays available until PM0 or IN; drawing it twice is
                        // what the plotter would do too, so leave it empty after drawing.
                        st.polygon = None;
                    }
                }
            }
            m => {
                let name = String::from_utf8_lossy(m).into_owned();
                if !IGNORED.contains(&name.as_str()) {
                    *plot.unsupported.entry(name).or_insert(0) += 1;
                }
            }
        }
    }
    st.flush(&mut plot);
    plot.strokes.retain(|(_, s)| s.len() >= 2);
    plot
}

/// Decodes a `PE` (Polyline Encoded) instruction starting after its mnemonic; returns the index after
/// it. Truncated or malformed data ends the instruction where it breaks (recorded as `PE!`).
fn parse_pe(data: &[u8], mut i: usize, st: &mut State, plot: &mut HpglPlot) -> usize {
    let n = data.len();
    let mut b32 = false;
    let mut frac = 1.0f64;
    let mut pen_up_next = false;
    let mut absolute_next = false;
    st.down = true;
    // Reads one number; None at the end of the data or a terminator.
    let read = |i: &mut usize, b32: bool| -> Option<i64> {
        let mut v: u64 = 0;
        let mut shift = 0u32;
        while *i < n {
            let c = data[*i];
            if c == b';' {
                return None;
            }
            *i += 1;
            let (digit, last) = if b32 {
                let c7 = c & 0x7f;
                if (95..=126).contains(&c7) {
                    (c7 - 95, true)
                } else if (63..=94).contains(&c7) {
                    (c7 - 63, false)
                } else {
                    continue;
                }
            } else if (191..=254).contains(&c) {
                (c - 191, true)
            } else if (63..=126).contains(&c) {
                (c - 63, false)
            } else {
                continue;
            };
            if shift > 60 {
                return None;
            }
            v |= (digit as u64) << shift;
            shift += if b32 { 5 } else { 6 };
            if last {
                let mag = (v >> 1) as i64;
                return Some(if v & 1 == 1 { -mag } else { mag });
            }
        }
        None
    };
    while i < n && st.points <= MAX_POINTS {
        let c = data[i];
        match c {
            b';' => {
                i += 1;
                break;
            }
            b'7' => {
                b32 = true;
                i += 1;
            }
            b'<' => {
                pen_up_next = true;
                i += 1;
            }
            b'=' => {
                absolute_next = true;
                i += 1;
            }
            b':' => {
                i += 1;
                match read(&mut i, b32) {
                    Some(p) => {
                        st.flush(plot);
                        st.pen = p.max(0) as u32;
                    }
                    None => break,
                }
            }
            b'>' => {
                i += 1;
                match read(&mut i, b32) {
                    Some(bits) => frac = 0.5f64.powi(bits.clamp(0, 52) as i32),
                    None => break,
                }
            }
            c if c.is_ascii_whitespace() => i += 1,
            c if c < 63 => {
                // Not part of PE: the instruction ended without its terminator.
                break;
            }
            _ => {
                let x = read(&mut i, b32);
                let y = x.and_then(|_| read(&mut i, b32));
                let (Some(x), Some(y)) = (x, y) else {
                    *plot.unsupported.entry("PE!".into()).or_insert(0) += 1;
                    break;
                };
                let p = Point::new(x as f64 * frac, y as f64 * frac);
                let target = if absolute_next { st.to_plotter(p) } else { st.pos + st.step(p) };
                st.down = !pen_up_next;
                st.move_to(target, plot);
                st.down = true;
                pen_up_next = false;
                absolute_next = false;
            }
        }
    }
    st.flush(plot);
    i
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
        // Labels are skipped and reported; nothing else was unknown.
        assert_eq!(p.unsupported.keys().collect::<Vec<_>>(), vec!["LB"]);
        let q = parse_hpgl(b"IN;XX1;PA100,0;CI50;");
        assert_eq!(q.unsupported.get("XX"), Some(&1));
        // CI draws a closed circle of 5° chords about the current point and returns there.
        assert_eq!(q.strokes.len(), 1);
        assert_eq!(q.strokes[0].1.len(), 73);
        assert!(q.strokes[0].1.iter().all(|p| (p.distance(Point::new(100.0, 0.0)) - 50.0).abs() < 1e-9));
    }
}
