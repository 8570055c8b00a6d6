//! The G-code reader: G0 G1 G2 G3, G20 G21, G90 G91, G92, with the pen state from the dialect's pen
//! commands (or, without a dialect, from M3/M5, Z height, and G0 as travel).

use crate::geom::Point;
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

fn normalise(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ").to_ascii_uppercase()
}

/// Reads G-code text. With a dialect, a line equal to one of its pen-down (pen-up) commands lowers
/// (lifts) the pen; without one, `M3`/`M4` lower and `M5` lifts, a `Z` at or below 0 lowers and above 0
/// lifts, and where nothing says, `G1`–`G3` draw and `G0` travels.
///
/// ```
/// let p = penplot::input::parse_gcode("G21\nG90\nG0 X10 Y10\nM3\nG1 X20 Y10\nG1 X20 Y20\nM5\nG0 X0 Y0\n", None);
/// assert_eq!(p.strokes.len(), 1);
/// assert_eq!(p.strokes[0].len(), 3);
/// assert_eq!(p.bad_count, 0);
/// ```
pub fn parse_gcode(text: &str, dialect: Option<&GcodeDialect>) -> GcodePlot {
    let mut plot = GcodePlot::default();
    let downs: Vec<String> =
        dialect.map(|d| d.pen_down.iter().map(|s| normalise(s)).collect()).unwrap_or_default();
    let ups: Vec<String> =
        dialect.map(|d| d.pen_up.iter().map(|s| normalise(s)).collect()).unwrap_or_default();
    let mut pos = Point::ZERO;
    let mut z = f64::NAN;
    let mut pen: Option<bool> = None; // explicit pen state, if any command set it
    let mut absolute = true;
    let mut scale = 1.0; // mm per program unit
    let mut motion = 0u32;
    let mut cur: Vec<Point> = Vec::new();
    let mut points = 0usize;
    let flush = |cur: &mut Vec<Point>, plot: &mut GcodePlot| {
        if cur.len() >= 2 {
            plot.strokes.push(std::mem::take(cur));
        }
        cur.clear();
    };
    for (ln, raw) in text.lines().enumerate() {
        // Strip comments: `;…` and `(…)`; line numbers and checksums (Marlin `N12 … *34`).
        let mut line = String::with_capacity(raw.len());
        let mut depth = 0;
        for ch in raw.chars() {
            match ch {
                ';' if depth == 0 => break,
                '(' => depth += 1,
                ')' if depth > 0 => depth -= 1,
                _ if depth == 0 => line.push(ch),
                _ => {}
            }
        }
        let line = line.split('*').next().unwrap_or("").trim().to_string();
        if line.is_empty() || line.starts_with('%') {
            continue;
        }
        let norm = normalise(&line);
        if downs.contains(&norm) {
            pen = Some(true);
            continue;
        }
        if ups.contains(&norm) {
            pen = Some(false);
            flush(&mut cur, &mut plot);
            continue;
        }
        // Words: a letter and a number.
        let mut words: Vec<(char, f64)> = Vec::new();
        let bytes: Vec<char> = line.chars().collect();
        let mut i = 0;
        let mut bad = false;
        while i < bytes.len() {
            let c = bytes[i].to_ascii_uppercase();
            if c.is_whitespace() {
                i += 1;
                continue;
            }
            if !c.is_ascii_alphabetic() {
                bad = true;
                break;
            }
            i += 1;
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || matches!(bytes[i], '.' | '-' | '+' | ' '))
            {
                if bytes[i] == ' ' && i > start && !bytes[i - 1].is_ascii_digit() && bytes[i - 1] != '.' {
                    // allow "X 10"
                }
                if bytes[i] == ' ' {
                    // a space ends the number unless nothing was read yet
                    if i > start && bytes[start..i].iter().any(|c| c.is_ascii_digit()) {
                        break;
                    }
                }
                i += 1;
            }
            let num: String = bytes[start..i].iter().filter(|c| !c.is_whitespace()).collect();
            match num.parse::<f64>() {
                Ok(v) if v.is_finite() => words.push((c, v)),
                _ if num.is_empty() && c == 'N' => {}
                _ => {
                    // `G28 X Y` style words without numbers are fine for homing; others are bad.
                    if num.is_empty() {
                        words.push((c, f64::NAN));
                    } else {
                        bad = true;
                        break;
                    }
                }
            }
        }
        if bad {
            plot.bad_count += 1;
            if plot.bad_lines.len() < 100 {
                plot.bad_lines.push((ln + 1, raw.to_string()));
            }
            continue;
        }
        let get = |k: char| words.iter().find(|w| w.0 == k).map(|w| w.1).filter(|v| v.is_finite());
        let mut moved = false;
        for &(c, v) in &words {
            match (c, v as i64, v.fract() == 0.0) {
                ('G', 0..=3, true) => motion = v as u32,
                ('G', 20, true) => scale = 25.4,
                ('G', 21, true) => scale = 1.0,
                ('G', 90, true) => absolute = true,
                ('G', 91, true) => absolute = false,
                ('G', 92, true) => {
                    if let Some(x) = get('X') {
                        pos.x = x * scale;
                    }
                    if let Some(y) = get('Y') {
                        pos.y = y * scale;
                    }
                    moved = true; // no motion
                }
                ('G', 28, true) => {
                    flush(&mut cur, &mut plot);
                    pos = Point::ZERO;
                    moved = true;
                }
                ('M', 3 | 4, true) if dialect.is_none() => pen = Some(true),
                ('M', 5, true) if dialect.is_none() => {
                    pen = Some(false);
                    flush(&mut cur, &mut plot);
                }
                _ => {}
            }
        }
        if let Some(nz) = get('Z') {
            let nz = if absolute { nz * scale } else { z.max(0.0) + nz * scale };
            z = nz;
            if dialect.is_none() || !downs.is_empty() {
                let down = nz <= 0.0;
                if !down {
                    flush(&mut cur, &mut plot);
                }
                if dialect.is_none() {
                    pen = Some(down);
                }
            }
        }
        if moved {
            continue;
        }
        let (gx, gy) = (get('X'), get('Y'));
        if gx.is_none() && gy.is_none() {
            continue;
        }
        let target = if absolute {
            Point::new(gx.map(|v| v * scale).unwrap_or(pos.x), gy.map(|v| v * scale).unwrap_or(pos.y))
        } else {
            pos + Point::new(gx.unwrap_or(0.0), gy.unwrap_or(0.0)) * scale
        };
        // A move to a place no machine has (a number that overflows once converted from inches,
        // or sums past the range) is a bad line, never a point.
        if !(target.is_finite() && target.abs().max_element() <= crate::scene::COORDINATE_LIMIT) {
            plot.bad_count += 1;
            if plot.bad_lines.len() < 100 {
                plot.bad_lines.push((ln + 1, raw.to_string()));
            }
            continue;
        }
        if points > MAX_POINTS {
            plot.over_budget = Some(ln + 1);
            break;
        }
        let drawing = match pen {
            Some(d) => d && (motion != 0 || dialect.is_some()),
            None => motion != 0,
        };
        if !drawing {
            flush(&mut cur, &mut plot);
            pos = target;
            continue;
        }
        if cur.is_empty() {
            cur.push(pos);
        }
        if motion == 2 || motion == 3 {
            // Arc about pos + (I, J), or by radius R.
            let centre = match (get('I'), get('J'), get('R')) {
                (i, j, _) if i.is_some() || j.is_some() => {
                    Some(pos + Point::new(i.unwrap_or(0.0), j.unwrap_or(0.0)) * scale)
                }
                (_, _, Some(r)) => arc_centre(pos, target, r * scale, motion == 2),
                _ => None,
            };
            if let Some(c) = centre {
                let r = pos.distance(c);
                let a0 = (pos - c).to_angle();
                let mut a1 = (target - c).to_angle();
                if motion == 2 {
                    while a1 >= a0 {
                        a1 -= std::f64::consts::TAU;
                    }
                } else {
                    while a1 <= a0 {
                        a1 += std::f64::consts::TAU;
                    }
                }
                let steps = ((a1 - a0).abs()
                    / (2.0 * (1.0 - 0.005 / r.max(0.01)).clamp(-1.0, 1.0).acos()).max(1e-3))
                .ceil()
                .clamp(1.0, 100_000.0) as usize;
                points += steps;
                for k in 1..steps {
                    let a = a0 + (a1 - a0) * k as f64 / steps as f64;
                    cur.push(c + Point::new(a.cos(), a.sin()) * r);
                }
            }
        }
        cur.push(target);
        points += 1;
        pos = target;
    }
    flush(&mut cur, &mut plot);
    plot
}

/// Centre of the arc of radius `r` from `a` to `b` (negative `r`: the long way), as G2/G3 with `R`.
fn arc_centre(a: Point, b: Point, r: f64, clockwise: bool) -> Option<Point> {
    let d = b - a;
    let l = d.length();
    if l == 0.0 || l > 2.0 * r.abs() + 1e-9 {
        return None;
    }
    let h = (r * r - l * l / 4.0).max(0.0).sqrt();
    let mid = (a + b) * 0.5;
    let n = Point::new(-d.y, d.x) / l;
    let left = (r > 0.0) != clockwise;
    Some(if left { mid + n * h } else { mid - n * h })
}
