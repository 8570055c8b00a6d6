//! G-code: the project's one interpreter of it.
//!
//! [`Interpreter`] reads a program a line at a time, as a controller's parser does, keeps the modal
//! state (position, distance mode, units, motion mode, feed, pen) and reports what each line does
//! as [`Event`]s: moves in millimetres with the pen up or down, `Z` moves, pen lifts, dwells. The
//! reader of `.gcode` files, the job splitter and its resume preamble, and the host's motion
//! estimate for Grbl and Marlin are built on it.
//!
//! Lines are read as Grbl's parser reads them: words in any order and case, with or without
//! spaces (`M3S30`, `s30 m3`, `M03`, `G00`), modal motion without a G word, comments (`;…` and
//! `(…)`), `N` line numbers and `*` checksums, `%` tape marks and a block-delete `/` removed by
//! [`strip`].
//!
//! The pen follows a [`PenModel`], taken from the dialect's own pen lines: a spindle (`M3`/`M4`
//! lower, `M5` lifts, and with `S` a laser's power: `S0` lifts), a servo (`M280 P0 S…`, the angle
//! nearer the dialect's pen-down angle lowers), or a Z axis (the dialect's pen-down height and
//! its side of the midpoint to the pen-up one). A line whose words are one of the dialect's pen
//! lines, in any order or spelling, is that pen command. Without a dialect `M3`/`M4` lower and
//! `M5` lifts, a `Z` at or below 0 lowers and above 0 lifts (the file reader infers the Z levels
//! of programs that use others, [`crate::input::parse_gcode`]), and where nothing says, `G1`–`G3`
//! draw and `G0` travels. Arcs (`G2`/`G3`, by `I J` or `R`) are flattened into chords whose
//! sagitta is at most 5 µm.

use crate::geom::Point;
use crate::profile::GcodeDialect;

/// What a line did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// A move in the plane, mm, drawing when `down`; `rapid` for `G0`.
    Move {
        /// Where it starts.
        from: Point,
        /// Where it ends.
        to: Point,
        /// Whether the pen is on the paper.
        down: bool,
        /// Whether it is a `G0` rapid.
        rapid: bool,
    },
    /// A move of the `Z` axis, mm.
    Z {
        /// From.
        from: f64,
        /// To.
        to: f64,
    },
    /// The pen was lowered (`true`) or lifted.
    PenState(bool),
    /// A dwell (`G4`), seconds.
    Dwell(f64),
}

/// How a line reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineKind {
    /// Nothing but comments or blanks.
    Empty,
    /// One of the dialect's pen commands (`true` lowers).
    Pen(bool),
    /// A line that could not be read (not letter–number words, or a move to no machine's place).
    Bad,
    /// Words.
    Words {
        /// It moves in X or Y.
        moves: bool,
        /// It has `G`, `M` or `$` words and no X/Y: modal set-up (units, distance mode, a feed).
        modal: bool,
        /// It is a dwell (`G4`).
        dwell: bool,
    },
}

/// The controller's modal state.
#[derive(Clone, Debug, PartialEq)]
pub struct GcodeState {
    /// Position, mm.
    pub pos: Point,
    /// `Z`, mm (NaN until a line sets it).
    pub z: f64,
    /// Absolute (`G90`) or relative (`G91`) distances.
    pub absolute: bool,
    /// Millimetres per program unit (`G21` 1, `G20` 25.4).
    pub mm_per_unit: f64,
    /// The modal motion: 0–3 for `G0`–`G3`.
    pub motion: u32,
    /// The pen, where a command said.
    pub pen: Option<bool>,
    /// The last feed (`F`), program units per minute.
    pub feed: Option<f64>,
}

impl Default for GcodeState {
    fn default() -> Self {
        GcodeState {
            pos: Point::ZERO,
            z: f64::NAN,
            absolute: true,
            mm_per_unit: 1.0,
            motion: 0,
            pen: None,
            feed: None,
        }
    }
}

/// How a program moves the pen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PenModel {
    /// A spindle or laser output: `M3`/`M4` lower (unless `S0`), `M5` lifts, and an `S` word while
    /// it is on lowers (`S` > 0) or lifts (`S0`), as Grbl's laser mode has it.
    Spindle,
    /// A servo on `M280 P<index> S<angle>`: the angle nearer `down` lowers.
    Servo {
        /// The servo's index (`P`).
        index: f64,
        /// The pen-down angle.
        down: f64,
        /// The pen-up angle.
        up: f64,
    },
    /// A Z axis: the pen is down on `down`'s side of `threshold`.
    Z {
        /// The height between pen up and pen down, program mm.
        threshold: f64,
        /// Whether heights below the threshold are down (else above).
        below: bool,
    },
    /// A Z axis read by the direction of each move: a move toward the paper lowers, one away
    /// lifts (for programs whose heights drift, as relative Z moves do).
    ZDirection {
        /// Whether a move up the Z axis (to a larger Z) lowers the pen.
        down_is_up: bool,
    },
}

impl PenModel {
    /// The model of a dialect's pen lines (its first pen-down and pen-up lines); `None` where they
    /// are neither spindle, servo nor Z commands (custom lines, matched by their words alone).
    ///
    /// ```
    /// use penplot::lang::gcode::PenModel;
    /// let z = PenModel::of_lines("G1 Z0 F500", "G0 Z5");
    /// assert_eq!(z, Some(PenModel::Z { threshold: 2.5, below: true }));
    /// let servo = PenModel::of_lines("M280 P0 S30", "M280 P0 S90");
    /// assert_eq!(servo, Some(PenModel::Servo { index: 0.0, down: 30.0, up: 90.0 }));
    /// assert_eq!(PenModel::of_lines("M3S30", "M5"), Some(PenModel::Spindle));
    /// ```
    pub fn of_lines(down: &str, up: &str) -> Option<PenModel> {
        let d = words(&strip(down))?;
        let u = words(&strip(up)).unwrap_or_default();
        let get =
            |w: &[(char, f64)], k: char| w.iter().find(|x| x.0 == k).map(|x| x.1).filter(|v| v.is_finite());
        let has = |w: &[(char, f64)], k: char, n: f64| w.iter().any(|x| x.0 == k && x.1 == n);
        if has(&d, 'M', 280.0) {
            let down = get(&d, 'S')?;
            let up = get(&u, 'S').unwrap_or(if down < 90.0 { 90.0 } else { 0.0 });
            return Some(PenModel::Servo { index: get(&d, 'P').unwrap_or(0.0), down, up });
        }
        if let Some(zd) = get(&d, 'Z') {
            let zu = get(&u, 'Z').unwrap_or(zd + 5.0);
            if zu != zd {
                return Some(PenModel::Z { threshold: (zd + zu) / 2.0, below: zd < zu });
            }
        }
        if has(&d, 'M', 3.0) || has(&d, 'M', 4.0) {
            return Some(PenModel::Spindle);
        }
        None
    }

    fn z_down(&self, from: f64, z: f64) -> Option<bool> {
        match *self {
            PenModel::Z { threshold, below } => Some(if below { z <= threshold } else { z >= threshold }),
            // From a height not yet known, the direction is not known either.
            PenModel::ZDirection { down_is_up } => {
                (from.is_finite() && z != from).then_some((z > from) == down_is_up)
            }
            _ => None,
        }
    }
}

/// A line without its comments, line number and checksum, trimmed (`%` lines are empty, a leading
/// block-delete `/` goes, the line is carried out).
///
/// ```
/// assert_eq!(penplot::lang::gcode::strip("N10 G1 X5 (to the right) Y2 ; draw *71"), "G1 X5  Y2");
/// assert_eq!(penplot::lang::gcode::strip("/n20m3s30"), "m3s30");
/// ```
pub fn strip(raw: &str) -> String {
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
    let line = line.split('*').next().unwrap_or("").trim();
    if line.starts_with('%') {
        return String::new();
    }
    let line = line.strip_prefix('/').unwrap_or(line).trim_start();
    // A line number is not part of the command.
    let rest = match line.strip_prefix(['N', 'n']) {
        Some(r) if r.starts_with(|c: char| c.is_ascii_digit()) => {
            r.trim_start_matches(|c: char| c.is_ascii_digit())
        }
        _ => line,
    };
    rest.trim().to_string()
}

/// The words of a stripped line: a letter and a number each (`G28 X` style words without a number
/// carry NaN). `None` when the line is not words.
pub fn words(line: &str) -> Option<Vec<(char, f64)>> {
    let mut words = Vec::new();
    let chars: Vec<char> = line.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i].to_ascii_uppercase();
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        if !c.is_ascii_alphabetic() && c != '$' {
            return None;
        }
        i += 1;
        let start = i;
        while i < chars.len() && (chars[i].is_ascii_digit() || matches!(chars[i], '.' | '-' | '+' | ' ')) {
            // A space ends the number once it has a digit ("X 10" is one word).
            if chars[i] == ' ' && chars[start..i].iter().any(|c| c.is_ascii_digit()) {
                break;
            }
            i += 1;
        }
        let num: String = chars[start..i].iter().filter(|c| !c.is_whitespace()).collect();
        match num.parse::<f64>() {
            Ok(v) if v.is_finite() => words.push((c, v)),
            _ if num.is_empty() => words.push((c, f64::NAN)),
            _ => return None,
        }
    }
    Some(words)
}

/// A line's words as a set: sorted, `N` numbers left out, so that spellings of one command compare
/// equal (`M3 S30`, `S30M3`, `m03 s30.0`).
fn word_set(line: &str) -> Option<Vec<(char, u64)>> {
    let mut w: Vec<(char, u64)> =
        words(&strip(line))?.into_iter().filter(|w| w.0 != 'N').map(|(c, v)| (c, v.to_bits())).collect();
    w.sort_unstable();
    Some(w)
}

/// The G-code interpreter. See the [module documentation](self).
///
/// ```
/// use penplot::lang::gcode::{Event, Interpreter};
/// let mut g = Interpreter::new(None);
/// let mut drawn = 0.0;
/// for line in ["G21", "G90", "G0 X10 Y10", "M3", "G1 X20 Y10", "G91", "G1 Y10", "M5"] {
///     g.line(line, &mut |e| {
///         if let Event::Move { from, to, down: true, .. } = e {
///             drawn += from.distance(to);
///         }
///     });
/// }
/// assert_eq!(drawn, 20.0);
/// assert_eq!(g.state().pos.y, 20.0);
/// ```
#[derive(Clone, Debug)]
pub struct Interpreter {
    state: GcodeState,
    /// The dialect's pen lines as word sets, and whether each lowers.
    pens: Vec<(Vec<(char, u64)>, bool)>,
    /// How the pen moves (`None`: by the dialect's lines alone, or the generic rules).
    model: Option<PenModel>,
    dialect: bool,
    dwell_in_ms: bool,
    points: usize,
    /// A spindle model's output is on (`M3`/`M4` given, no `M5` since).
    spindle_on: bool,
}

impl Interpreter {
    /// A controller at its origin, with the pen commands of `dialect` (or the generic rules).
    pub fn new(dialect: Option<&GcodeDialect>) -> Interpreter {
        // A line in both lists (Marlin's `M400`, which waits for the moves before the servo
        // turns) moves no pen: the pen lines are those of one list only.
        let mut pens = Vec::new();
        let mut model = None;
        if let Some(d) = dialect {
            let sets = |lines: &[String]| -> Vec<Vec<(char, u64)>> {
                lines.iter().filter_map(|l| word_set(l)).collect()
            };
            let (down, up) = (sets(&d.pen_down), sets(&d.pen_up));
            pens.extend(down.iter().filter(|w| !up.contains(w)).cloned().map(|w| (w, true)));
            pens.extend(up.iter().filter(|w| !down.contains(w)).cloned().map(|w| (w, false)));
            let own = |lines: &[String], other: &[Vec<(char, u64)>]| {
                lines.iter().find(|l| word_set(l).is_some_and(|w| !other.contains(&w))).cloned()
            };
            if let (Some(dl), Some(ul)) = (own(&d.pen_down, &up), own(&d.pen_up, &down)) {
                model = PenModel::of_lines(&dl, &ul);
            }
        }
        Interpreter {
            state: GcodeState::default(),
            pens,
            model,
            dialect: dialect.is_some(),
            dwell_in_ms: dialect.is_some_and(|d| d.dwell_in_ms),
            points: 0,
            spindle_on: false,
        }
    }

    /// The same interpreter with the pen moved by `model` (a program's own Z levels, say), the
    /// pen drawn only where a command lowered it, as with a dialect.
    pub fn with_pen(mut self, model: PenModel) -> Interpreter {
        self.model = Some(model);
        self.dialect = true;
        self
    }

    /// The modal state now.
    pub fn state(&self) -> &GcodeState {
        &self.state
    }

    /// Moves reported so far (an arc counts a move per chord): a budget for readers.
    pub fn moves(&self) -> usize {
        self.points
    }

    fn set_pen(&mut self, down: bool, sink: &mut impl FnMut(Event)) {
        if self.state.pen != Some(down) {
            self.state.pen = Some(down);
            sink(Event::PenState(down));
        }
    }

    /// Carries out one line (comments and all).
    pub fn line(&mut self, raw: &str, sink: &mut impl FnMut(Event)) -> LineKind {
        let line = strip(raw);
        if line.is_empty() {
            return LineKind::Empty;
        }
        let Some(words) = words(&line) else { return LineKind::Bad };
        if let Some(set) = word_set(&line) {
            if let Some(&(_, down)) = self.pens.iter().find(|(w, _)| *w == set) {
                // The dialect's own pen line, however spelt: its Z (if any) is the pen's.
                if let Some(z) = words.iter().find(|w| w.0 == 'Z').map(|w| w.1).filter(|v| v.is_finite()) {
                    let from = self.state.z;
                    self.state.z = z * self.state.mm_per_unit;
                    sink(Event::Z { from, to: self.state.z });
                }
                if self.spindle_on != down && self.model == Some(PenModel::Spindle) {
                    self.spindle_on = down;
                }
                self.set_pen(down, sink);
                return LineKind::Pen(down);
            }
        }
        let get = |k: char| words.iter().find(|w| w.0 == k).map(|w| w.1).filter(|v| v.is_finite());
        let has = |c: char| words.iter().any(|w| w.0 == c);
        let (spindle, servo) = match self.model {
            None => (!self.dialect, None),
            Some(PenModel::Spindle) => (true, None),
            Some(PenModel::Servo { index, down, up }) => (false, Some((index, down, up))),
            Some(PenModel::Z { .. } | PenModel::ZDirection { .. }) => (false, None),
        };
        let st = &mut self.state;
        let (mut placed, mut dwell) = (false, false);
        let mut pen: Option<bool> = None;
        let mut pen_only = true;
        for &(c, v) in &words {
            match (c, v as i64, v.fract() == 0.0) {
                ('G', 0..=3, true) => st.motion = v as u32,
                ('G', 4, true) => dwell = true,
                ('G', 20, true) => st.mm_per_unit = 25.4,
                ('G', 21, true) => st.mm_per_unit = 1.0,
                ('G', 90, true) => st.absolute = true,
                ('G', 91, true) => st.absolute = false,
                ('G', 92, true) => {
                    if let Some(x) = get('X') {
                        st.pos.x = x * st.mm_per_unit;
                    }
                    if let Some(y) = get('Y') {
                        st.pos.y = y * st.mm_per_unit;
                    }
                    placed = true;
                }
                ('G', 28, true) => {
                    let from = st.pos;
                    st.pos = Point::ZERO;
                    sink(Event::Move { from, to: Point::ZERO, down: false, rapid: true });
                    placed = true;
                }
                ('M', 3 | 4, true) if spindle => {
                    self.spindle_on = true;
                    pen = Some(get('S').is_none_or(|s| s > 0.0));
                }
                ('M', 5, true) if spindle => {
                    self.spindle_on = false;
                    pen = Some(false);
                }
                ('M', 280, true) => {
                    if let (Some((index, down, up)), Some(a)) = (servo, get('S')) {
                        if get('P').unwrap_or(0.0) == index {
                            pen = Some((a - down).abs() < (a - up).abs());
                        }
                    }
                }
                // Laser mode: the power alone, while the output is on, raises or lowers.
                ('S', _, _) if spindle && self.spindle_on && !has('M') && v.is_finite() => {
                    pen = Some(v > 0.0)
                }
                ('F', _, _) if v.is_finite() => st.feed = Some(v),
                ('M' | 'S' | 'P' | 'F', _, _) => {}
                _ => pen_only = false,
            }
        }
        let moves = has('X') || has('Y');
        let kind = LineKind::Words {
            moves,
            modal: !moves && (has('G') || has('M') || has('$')) && !line.starts_with('$'),
            dwell,
        };
        if let Some(p) = pen {
            self.set_pen(p, sink);
            if pen_only && !moves {
                return LineKind::Pen(p);
            }
        }
        if dwell {
            let s = match (get('S'), get('P')) {
                (Some(s), _) => s,
                (None, Some(p)) if self.dwell_in_ms => p / 1000.0,
                (None, Some(p)) => p,
                _ => 0.0,
            };
            sink(Event::Dwell(s.max(0.0)));
            return kind;
        }
        let st = &mut self.state;
        if let Some(nz) = get('Z') {
            let here = if st.z.is_finite() { st.z } else { 0.0 };
            let z = if st.absolute { nz * st.mm_per_unit } else { here + nz * st.mm_per_unit };
            let from = st.z;
            st.z = z;
            sink(Event::Z { from, to: z });
            match self.model.as_ref().and_then(|m| m.z_down(from, z)) {
                Some(down) => self.set_pen(down, sink),
                None if !self.dialect => self.set_pen(z <= 0.0, sink),
                None => {}
            }
        }
        let st = &mut self.state;
        if placed {
            return kind;
        }
        let (gx, gy) = (get('X'), get('Y'));
        if gx.is_none() && gy.is_none() {
            return kind;
        }
        let k = st.mm_per_unit;
        let target = if st.absolute {
            Point::new(gx.map(|v| v * k).unwrap_or(st.pos.x), gy.map(|v| v * k).unwrap_or(st.pos.y))
        } else {
            st.pos + Point::new(gx.unwrap_or(0.0), gy.unwrap_or(0.0)) * k
        };
        // A move to a place no machine has (a number that overflows once converted from inches, or
        // sums past the range) is a bad line, never a point.
        if !(target.is_finite() && target.abs().max_element() <= crate::geom::COORDINATE_LIMIT) {
            return LineKind::Bad;
        }
        let down = match st.pen {
            Some(d) => d && (st.motion != 0 || self.dialect),
            None => st.motion != 0,
        };
        let rapid = st.motion == 0;
        let from = st.pos;
        let mut at = from;
        if st.motion == 2 || st.motion == 3 {
            let centre = match (get('I'), get('J'), get('R')) {
                (i, j, _) if i.is_some() || j.is_some() => {
                    Some(from + Point::new(i.unwrap_or(0.0), j.unwrap_or(0.0)) * k)
                }
                (_, _, Some(r)) => arc_centre(from, target, r * k, st.motion == 2),
                _ => None,
            };
            if let Some(c) = centre {
                let r = from.distance(c);
                let a0 = (from - c).to_angle();
                let mut a1 = (target - c).to_angle();
                if st.motion == 2 {
                    while a1 >= a0 {
                        a1 -= std::f64::consts::TAU;
                    }
                } else {
                    while a1 <= a0 {
                        a1 += std::f64::consts::TAU;
                    }
                }
                // Chords of sagitta ≤ 5 µm: half-angle θ with r(1 − cos θ) = 0.005.
                let steps = ((a1 - a0).abs()
                    / (2.0 * (1.0 - 0.005 / r.max(0.01)).clamp(-1.0, 1.0).acos()).max(1e-3))
                .ceil()
                .clamp(1.0, 100_000.0) as usize;
                for i in 1..steps {
                    let a = a0 + (a1 - a0) * i as f64 / steps as f64;
                    let p = c + Point::new(a.cos(), a.sin()) * r;
                    sink(Event::Move { from: at, to: p, down, rapid });
                    at = p;
                }
                self.points += steps - 1;
            }
        }
        sink(Event::Move { from: at, to: target, down, rapid });
        self.points += 1;
        self.state.pos = target;
        kind
    }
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

/// The lines to send before the rest of a job whose lines `before` were carried out: the modal
/// set-up lines in force (units, distance mode…), the pen up, an absolute rapid to where the job
/// stood and its distance mode back, the pen down (with its dwell) if it was, the feed.
///
/// ```
/// use penplot::lang::gcode::resume_preamble;
/// let d = penplot::profile::GcodeDialect::with_pens(&["M5".into()], &["M3 S30".into()]);
/// let before: Vec<String> = ["G21", "G90", "G0 X1 Y2", "M3 S30", "G1 X5 Y2 F3000"].map(String::from).to_vec();
/// assert_eq!(resume_preamble(&before, &d), ["G21", "G90", "M5", "G90", "G0 X5 Y2", "M3 S30", "G1 F3000"]);
/// ```
pub fn resume_preamble(before: &[String], dialect: &GcodeDialect) -> Vec<String> {
    let (pen_up, pen_down) = (&dialect.pen_up, &dialect.pen_down);
    let mut g = Interpreter::new(Some(dialect));
    let mut down = false;
    let mut dwell: Option<String> = None;
    let mut setup: Vec<String> = Vec::new();
    for u in before {
        let line = strip(u);
        match g.line(&line, &mut |_| {}) {
            LineKind::Pen(d) => down = d,
            LineKind::Words { dwell: true, .. } => dwell = Some(line),
            LineKind::Words { modal: true, .. } => setup.push(line),
            _ => {}
        }
    }
    let st = g.state();
    let k = st.mm_per_unit;
    let mut out: Vec<String> = setup;
    out.extend(pen_up.iter().cloned());
    // The rapid in absolute terms, whatever the job's distance mode, then the mode back.
    out.push("G90".into());
    out.push(format!("G0 X{} Y{}", fmt_g(st.pos.x / k), fmt_g(st.pos.y / k)));
    if !st.absolute {
        out.push("G91".into());
    }
    if down {
        out.extend(pen_down.iter().cloned());
        if let Some(d) = dwell {
            out.push(d);
        }
    }
    if let Some(f) = st.feed {
        out.push(format!("G1 F{}", fmt_g(f)));
    }
    out
}

fn fmt_g(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arcs_are_chords_within_five_microns() {
        let mut g = Interpreter::new(None);
        let mut pts = vec![];
        for l in ["G0 X10 Y0", "G3 X-10 Y0 I-10 J0"] {
            g.line(l, &mut |e| {
                if let Event::Move { to, down: true, .. } = e {
                    pts.push(to);
                }
            });
        }
        assert!(pts.len() > 20);
        for w in pts.windows(2) {
            let mid = (w[0] + w[1]) * 0.5;
            assert!(10.0 - mid.length() <= 0.005 + 1e-9);
            assert!(w[1].y >= 0.0, "G3 from (10,0) to (-10,0) goes through the top half");
        }
    }

    #[test]
    fn lines_classify() {
        let mut g = Interpreter::new(None);
        let mut none = |_: Event| {};
        assert_eq!(g.line("(only a comment)", &mut none), LineKind::Empty);
        assert_eq!(g.line("G1 X1 Y\u{0}", &mut none), LineKind::Bad);
        assert_eq!(g.line("G21 G90", &mut none), LineKind::Words { moves: false, modal: true, dwell: false });
        assert_eq!(g.line("G4 P0.5", &mut none), LineKind::Words { moves: false, modal: true, dwell: true });
        assert_eq!(g.line("G20", &mut none), LineKind::Words { moves: false, modal: true, dwell: false });
        g.line("G1 X1", &mut none);
        assert_eq!(g.state().pos.x, 25.4);
    }
}
