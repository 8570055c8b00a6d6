//! HP-GL and HP-GL/2: the project's one interpreter of the language.
//!
//! [`Interpreter`] takes bytes one at a time, as a plotter's parser does, and reports what they do
//! as [`Event`]s: pen moves in plotter units (with the pen up or down, after `IP`/`SC` scaling and
//! `IW` clipping), pen selection and lifts, velocity, labels, output instructions the plotter
//! answers, and the end of every instruction with its byte span. The reader of `.hpgl` files, the
//! job splitter and its resume preamble, the host's motion estimate and the simulated plotter are
//! all built on it, so they cannot disagree about what a byte stream means.
//!
//! Parsing follows the plotters (HP 7475A Interfacing and Programming Manual; HP-GL/2 Reference
//! Guide): a mnemonic is two letters in either case; parameters run to a `;` or the next letter;
//! numbers are separated by commas, spaces or signs; coordinate pairs of `PA`/`PR`/`PU`/`PD` are
//! carried out as each completes (a plotter draws a long `PD` as it reads it); `LB` text runs to the
//! label terminator (`DT`, ETX by default); `PE` data is self-terminating and runs to its `;`.
//! Device-control sequences (`ESC . X …`) are taken out of the stream wherever they occur, as the
//! plotter's interface does before the parser sees the bytes.

mod control;
mod resume;

pub use control::{control_params, Control, DeviceControl};
pub use resume::resume_preamble;

use super::pe::{self, PeBase, PeByte, PeNumber};
use crate::geom::{Point, Rect};

/// The longest label text kept for [`Event::Label`]; longer labels are cut there (their bytes are
/// still consumed).
pub const MAX_LABEL: usize = 65_536;

/// What ends every interrupted plot: the pen lifted and put away (`PU;SP0;`).
pub const PUT_PEN_AWAY: &[u8] = b"PU;SP0;";
/// The output instruction asking the plotter's model (`OI`).
pub const ASK_MODEL: &[u8] = b"OI;";
/// The output instruction asking the hard-clip limits (`OH`).
pub const ASK_HARD_CLIP: &[u8] = b"OH;";

/// What the bytes fed to an [`Interpreter`] do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event<'a> {
    /// The pen moved from `from` to `to` (plotter units), drawing when `down`.
    Move {
        /// Where the move starts.
        from: Point,
        /// Where it ends.
        to: Point,
        /// Whether the pen is on the paper (inside the input window).
        down: bool,
    },
    /// The pen was lowered (`true`) or lifted.
    PenState(bool),
    /// A pen was selected (`SP`, `PE :`); 0 puts the pen away.
    SelectPen(u32),
    /// `VS`: a pen-down velocity, cm/s.
    Velocity(f64),
    /// `RA`/`RR`: the rectangle between two corners is filled (after its outline's moves).
    Fill(Point, Point),
    /// `LB`: the text of a label, up to its terminator (at most [`MAX_LABEL`] bytes).
    Label(&'a [u8]),
    /// An output instruction (`OI`, `OH`, `OS`, …) was carried out: the plotter answers now.
    Output([u8; 2]),
    /// A device-control sequence `ESC . command params :` (or a two-byte one) arrived.
    DeviceControl {
        /// The command letter (`B`, `I`, `K`, …).
        command: u8,
        /// Its parameters as sent, without the `:`.
        params: &'a [u8],
    },
    /// One step of a coordinate list (`PA`/`PR`/`PU`/`PD` pair, `PE` point) was carried out; its
    /// bytes end at `end` (exclusive). `pe` gives the `PE` number mode in force (base 32, fraction
    /// bits) for a `PE` step, so a list can be re-issued in parts.
    Step {
        /// Byte offset after the step.
        end: usize,
        /// `PE` mode: `(base32, fraction_bits)`.
        pe: Option<(bool, i64)>,
    },
    /// An instruction ended; its bytes are `start..end` of the stream.
    End {
        /// Its upper-case mnemonic.
        mnemonic: [u8; 2],
        /// Offset of its first mnemonic letter.
        start: usize,
        /// Offset after its last byte.
        end: usize,
    },
    /// An instruction the interpreter does not carry out and does not know to be harmless to skip
    /// (`PE!` for malformed `PE` data).
    Unsupported(&'a str),
    /// The HP-GL error an instruction sets, by the HP 7475A Interfacing and Programming Manual's
    /// numbers (what `OE` reports): 1 instruction not recognized, 2 wrong number of parameters,
    /// 3 parameter out of range, 5 unknown character set, 6 position overflow. Reported just
    /// before the instruction's [`Event::End`]; the interpreter still carries out what it can.
    Error(u8),
}

/// `OE`'s number for an instruction the plotter does not know.
pub const ERR_UNKNOWN: u8 = 1;
/// `OE`'s number for a wrong number of parameters.
pub const ERR_PARAMETER_COUNT: u8 = 2;
/// `OE`'s number for a parameter out of range.
pub const ERR_OUT_OF_RANGE: u8 = 3;
/// `OE`'s number for a character set the plotter does not have (`CS`, `CA`).
pub const ERR_CHARACTER_SET: u8 = 5;
/// `OE`'s number for a pen moved past the plotter's coordinate range by a label or `CP`.
pub const ERR_POSITION_OVERFLOW: u8 = 6;

/// The integer range of a plotter-unit parameter on the 7475A.
const UNIT_RANGE: std::ops::RangeInclusive<f64> = -32768.0..=32767.0;

/// The HP-GL error set by the parameters of an instruction that ended with `nums` (and, for a
/// coordinate list, an `x` left without its `y`), without scaling when `unscaled`: a wrong count
/// (2), a value out of range (3) or an unknown character set (5), by the 7475A manual's syntax.
fn parameter_error(mn: &[u8; 2], nums: &[f64], odd: bool, unscaled: bool) -> Option<u8> {
    let n = nums.len();
    let count_ok = match mn {
        b"PA" | b"PR" | b"PU" | b"PD" => !odd,
        b"SP" | b"SL" | b"CS" | b"CA" | b"PT" | b"RO" => n <= 1,
        b"VS" | b"LT" | b"TL" => n <= 2,
        b"IP" => matches!(n, 0 | 2 | 4),
        b"IW" => matches!(n, 0 | 4),
        b"SC" => matches!(n, 0 | 4 | 5 | 7),
        b"SI" | b"SR" | b"DI" | b"DR" | b"CP" => matches!(n, 0 | 2),
        b"CI" => matches!(n, 1 | 2),
        b"AA" | b"AR" | b"EW" | b"WG" => matches!(n, 3 | 4),
        b"EA" | b"ER" | b"RA" | b"RR" => n == 2,
        b"XT" | b"YT" => n == 0,
        b"FT" | b"IM" => n <= 3,
        _ => true,
    };
    if !count_ok {
        return Some(ERR_PARAMETER_COUNT);
    }
    let units = |v: &[f64]| v.iter().all(|x| UNIT_RANGE.contains(x));
    let in_range = match mn {
        b"IP" | b"IW" => units(nums),
        b"SC" => units(nums) && !(n >= 4 && (nums[0] == nums[1] || nums[2] == nums[3])),
        b"CI" if unscaled => units(&nums[..1]),
        b"DI" | b"DR" => !(n == 2 && nums[0] == 0.0 && nums[1] == 0.0),
        b"LT" => {
            nums.first().is_none_or(|&p| (0.0..=6.0).contains(&p))
                && nums.get(1).is_none_or(|&l| (0.0..128.0).contains(&l))
        }
        b"SI" | b"SR" | b"SL" => nums.iter().all(|v| v.abs() < 128.0),
        _ => true,
    };
    if !in_range {
        return Some(ERR_OUT_OF_RANGE);
    }
    if matches!(mn, b"CS" | b"CA") && nums.first().is_some_and(|&c| !(0.0..=4.0).contains(&c)) {
        return Some(ERR_CHARACTER_SET);
    }
    None
}

/// The plotter's state between instructions.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotterState {
    /// The pen's position, plotter units.
    pub pos: Point,
    /// Absolute (`PA`) or relative (`PR`) coordinates.
    pub absolute: bool,
    /// Whether the pen is down.
    pub down: bool,
    /// The pen selected by the last `SP`/`PE :`, if any.
    pub pen: Option<u32>,
    /// User-unit scaling from `IP`/`SC`: plotter = offset + scale · user.
    pub scale: Option<(Point, Point)>,
    /// The scaling points P1 and P2, plotter units.
    pub p1p2: (Point, Point),
    /// The input window (`IW`), plotter units.
    pub window: Option<(Point, Point)>,
    /// The chord angle of circles and arcs when the instruction gives none, degrees.
    pub chord_deg: f64,
    /// The label terminator (`DT`).
    pub label_end: u8,
    /// Whether the terminator is drawn as the label's last character (`DT t,0`; `DT t,1` and
    /// `DT;`, the default, end the label without it).
    pub label_end_drawn: bool,
    /// Character width and cap height, plotter units (`SI`, `SR`; 0.19 × 0.27 cm after `IN`).
    pub char_size: Point,
    /// The size `SR` gave, in per cent of P2 − P1 (`None` after `SI` or `IN`): while it holds, a
    /// change of P1 and P2 (`IP`) resizes the characters with them, as the HP manuals say.
    pub relative_size: Option<Point>,
    /// The direction labels run in, a unit vector (`DI`, `DR`).
    pub label_direction: Point,
    /// The slant of characters, tan θ (`SL`).
    pub slant: f64,
    /// Where a label stands relative to the pen (`LO`, 1–9: left/centre/right × bottom/middle/top;
    /// 11–19 the same, half a character width and half its height further from the pen).
    pub label_origin: u8,
    /// Extra space between characters and lines, in cells (`ES`).
    pub extra_space: Point,
    /// Labels stacked downward, a character a line (`DV 1`), rather than along their direction.
    pub vertical: bool,
    /// Where the current line of labels began (a carriage return goes back to it).
    pub label_start: Point,
    /// The coordinate system's rotation on the paper (`RO`: 0, 90, 180 or 270 degrees
    /// counter-clockwise): moves are reported on the paper, turned by it.
    pub rotation: u16,
    /// The plot's length and width, plotter units (`PS`; the rotation turns about it).
    pub plot_size: Option<Point>,
    /// Tick lengths (`TL`), per cent of P2 − P1 across the axis ticked: the positive part and
    /// the negative part (0.5 and 0.5 after `IN`).
    pub tick: Point,
}

impl Default for PlotterState {
    fn default() -> Self {
        PlotterState {
            pos: Point::ZERO,
            absolute: true,
            down: false,
            pen: None,
            scale: None,
            p1p2: (Point::ZERO, Point::new(10000.0, 7500.0)),
            window: None,
            chord_deg: 5.0,
            label_end: 0x03,
            label_end_drawn: false,
            char_size: Point::new(0.19 * CM, 0.27 * CM),
            relative_size: None,
            label_direction: Point::new(1.0, 0.0),
            slant: 0.0,
            label_origin: 1,
            extra_space: Point::ZERO,
            vertical: false,
            rotation: 0,
            plot_size: None,
            label_start: Point::ZERO,
            tick: Point::new(0.5, 0.5),
        }
    }
}

/// Plotter units per centimetre (the HP unit of 0.025 mm), by which `SI` sizes become units.
pub const UNITS_PER_CM: f64 = 400.0;
const CM: f64 = UNITS_PER_CM;

/// The relative character size of `SR;`: 0.75 % of P2 − P1's width by 1.5 % of its height.
const DEFAULT_RELATIVE_SIZE: Point = Point::new(0.75, 1.5);

/// The character size `SR w,h` gives: `w` and `h` per cent of P2 − P1's width and height.
fn relative_char_size(r: Point, (p1, p2): (Point, Point)) -> Point {
    let d = p2 - p1;
    Point::new(r.x * d.x.abs(), r.y * d.y.abs()) / 100.0
}

impl PlotterState {
    /// A character cell: 1.5 character widths across, 2 cap heights up (7475A manual, "Character
    /// plot cell"), with the extra space of `ES` — whole spaces and lines, the units `CP` counts in
    /// (HP-GL/2 Reference, ES: "one extra space", "two extra lines").
    pub fn cell(&self) -> Point {
        Point::new(
            self.char_size.x * 1.5 * (1.0 + self.extra_space.x),
            self.char_size.y * 2.0 * (1.0 + self.extra_space.y),
        )
    }

    /// A point of the (rotated) coordinate system on the paper: turned by [`PlotterState::rotation`]
    /// within the plot (`RO 90` puts the origin at the lower right, its x axis up the paper).
    pub fn on_paper(&self, p: Point) -> Point {
        // The frame the rotation turns: the plot size, or P1–P2's extent from the origin.
        let size = self
            .plot_size
            .unwrap_or(Point::new(self.p1p2.1.x.max(self.p1p2.0.x), self.p1p2.1.y.max(self.p1p2.0.y)));
        let (l, w) = (size.x.max(size.y), size.x.min(size.y));
        match self.rotation {
            90 => Point::new(l - p.y, p.x),
            180 => Point::new(l - p.x, w - p.y),
            270 => Point::new(p.y, w - p.x),
            _ => p,
        }
    }

    /// User units to plotter units.
    pub fn to_plotter(&self, p: Point) -> Point {
        match self.scale {
            Some((off, k)) => off + p * k,
            None => p,
        }
    }

    /// A relative step in user units to plotter units.
    pub fn step(&self, d: Point) -> Point {
        match self.scale {
            Some((_, k)) => d * k,
            None => d,
        }
    }
}

/// Instructions that change nothing a pen drawing shows (line types, character sizes, status and
/// configuration…): carried out silently.
const IGNORED: &[&[u8; 2]] = &[
    b"FS", b"LT", b"PT", b"FT", b"CS", b"CA", b"SS", b"SA", b"PW", b"WU", b"NP", b"BP", b"AS", b"CT", b"CV",
    b"MC", b"PC", b"PG", b"QL", b"UL", b"LA", b"TR", b"SM", b"AF", b"AH", b"CC", b"CM", b"DC", b"DP", b"DL",
    b"DS", b"DV", b"GC", b"GM", b"IM", b"KY", b"NR", b"SG", b"TB", b"EC", b"FR", b"MG", b"MT", b"RF", b"SV",
    b"CF", b"LM", b"PP", b"SB", b"FN", b"BF", b"WD",
];

/// Output instructions: the plotter answers them.
const OUTPUT: &[&[u8; 2]] = &[
    b"OA", b"OC", b"OD", b"OE", b"OF", b"OG", b"OH", b"OI", b"OK", b"OL", b"OO", b"OP", b"OS", b"OT", b"OW",
];

/// Instructions whose parameters are not numbers: text to the label terminator.
const TEXT: &[&[u8; 2]] = &[b"LB", b"BL", b"WD"];

/// Where the lexer is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Lex {
    /// Between instructions.
    Idle,
    /// After the first letter of a mnemonic (at offset `.1`).
    Letter(u8, usize),
    /// In the parameters of the current instruction.
    Params,
    /// In label text.
    Text,
    /// After `DT`: the next byte is the terminator.
    Terminator,
    /// In `PE` data.
    Pe,
    /// In malformed data, skipping to the `;`.
    Skip,
}

/// The pen-moving parts of an `IN` or `DF`, and what `abort` restores.
#[derive(Clone, Copy, Debug)]
struct Snapshot {
    down: bool,
    absolute: bool,
    /// Where the pen stood.
    pos: Point,
}

/// Polyline Encoded state within one `PE`.
#[derive(Clone, Copy, Debug, Default)]
struct PeState {
    base32: bool,
    frac: i64,
    number: PeNumber,
    /// The flag waiting for its value (`:` or `>`).
    value_flag: Option<u8>,
    pen_up_next: bool,
    absolute_next: bool,
    x: Option<f64>,
}

/// The HP-GL interpreter. See the [module documentation](self).
///
/// ```
/// use penplot::lang::hpgl::{Event, Interpreter};
/// let mut hp = Interpreter::new();
/// let mut drawn = 0.0;
/// hp.run(b"IN;SP1;PU0,0;PD100,0,100,100;PU;", &mut |e| {
///     if let Event::Move { from, to, down: true } = e {
///         drawn += from.distance(to);
///     }
/// });
/// assert_eq!(drawn, 200.0);
/// assert_eq!(hp.state().pen, Some(1));
/// assert!(!hp.state().down);
/// ```
#[derive(Clone, Debug)]
pub struct Interpreter {
    state: PlotterState,
    lex: Lex,
    mn: [u8; 2],
    start: usize,
    at: usize,
    num: String,
    nums: Vec<f64>,
    pair: Option<f64>,
    text: Vec<u8>,
    /// Whether the label being read has run past [`MAX_LABEL`].
    text_cut: bool,
    pe: PeState,
    control: DeviceControl,
    committed: usize,
    snapshot: Snapshot,
    /// Polygon mode: recording (`PM0` to `PM2`), the closed subpaths and the open one.
    recording: bool,
    polygon: Vec<Vec<Point>>,
    moves: usize,
    /// The label `BL` kept for `PB`.
    buffered: Vec<u8>,
    /// Where `IN` and `IP;` put P1 and P2: the plotter's own scaling points.
    default_p1p2: (Point, Point),
}

impl Default for Interpreter {
    fn default() -> Self {
        Interpreter::new()
    }
}

impl Interpreter {
    /// A plotter just switched on: pen up at the origin, absolute coordinates, no scaling.
    pub fn new() -> Interpreter {
        Interpreter {
            state: PlotterState::default(),
            lex: Lex::Idle,
            mn: [0, 0],
            start: 0,
            at: 0,
            num: String::new(),
            nums: Vec::new(),
            pair: None,
            text: Vec::new(),
            text_cut: false,
            pe: PeState::default(),
            control: DeviceControl::new(),
            committed: 0,
            snapshot: Snapshot { down: false, absolute: true, pos: Point::ZERO },
            recording: false,
            polygon: Vec::new(),
            moves: 0,
            default_p1p2: PlotterState::default().p1p2,
            buffered: Vec::new(),
        }
    }

    /// A plotter whose scaling points P1 and P2 default to `p1` and `p2` (plotter units), as a
    /// plotter sets them from its paper: `IN` and `IP;` go back to them. [`Interpreter::new`] takes
    /// (0, 0) and (10000, 7500).
    ///
    /// ```
    /// use penplot::lang::hpgl::Interpreter;
    /// use penplot::geom::Point;
    /// let mut hp = Interpreter::with_scaling_points(Point::ZERO, Point::new(33600.0, 47520.0));
    /// hp.run(b"IN;IP0,0,100,100;SR1,1;IP;", &mut |_| {});
    /// // The relative size follows P1 and P2 back to the plotter's own.
    /// assert_eq!(hp.state().char_size, Point::new(336.0, 475.2));
    /// ```
    pub fn with_scaling_points(p1: Point, p2: Point) -> Interpreter {
        let mut hp = Interpreter::new();
        if p1.is_finite() && p2.is_finite() && p1 != p2 {
            hp.default_p1p2 = (p1, p2);
            hp.state.p1p2 = (p1, p2);
        }
        hp
    }

    /// The plotter's state now.
    pub fn state(&self) -> &PlotterState {
        &self.state
    }

    /// Bytes fed so far.
    pub fn offset(&self) -> usize {
        self.at
    }

    /// Moves reported so far (arcs and circles count a move per chord): a budget for readers.
    pub fn moves(&self) -> usize {
        self.moves
    }

    /// Whether an instruction is in progress (the bytes fed so far end inside one).
    pub fn in_instruction(&self) -> bool {
        !matches!(self.lex, Lex::Idle) || self.control.active()
    }

    /// Feeds all of `data`, then ends the instruction in progress as the end of a file does.
    pub fn run(&mut self, data: &[u8], sink: &mut impl FnMut(Event<'_>)) {
        for &b in data {
            self.feed(b, sink);
        }
        self.finish(sink);
    }

    /// Ends the instruction in progress as a `;` would (the end of a file or of a job unit); the
    /// interpreter reads on afterwards.
    pub fn finish(&mut self, sink: &mut impl FnMut(Event<'_>)) {
        match self.lex {
            Lex::Params => {
                self.end_number(sink);
                self.end_instruction(self.at, sink);
            }
            Lex::Text => {
                self.label(sink);
                self.end_instruction(self.at, sink);
            }
            Lex::Pe => {
                if self.pe.number.pending() || self.pe.x.is_some() || self.pe.value_flag.is_some() {
                    sink(Event::Unsupported("PE!"));
                }
                self.end_instruction(self.at, sink);
            }
            Lex::Terminator | Lex::Skip => self.end_instruction(self.at, sink),
            Lex::Idle | Lex::Letter(..) => {}
        }
        self.lex = Lex::Idle;
    }

    /// Forgets the instruction in progress, as a plotter does on `ESC.K` or at power-on: what was
    /// carried out stays (the pairs of a coordinate list already complete), the rest is dropped.
    /// Returns the length of the carried-out prefix of the stream; the interpreter goes on as if
    /// the stream had been cut there and a `;` followed (the caller's copy of it should be too).
    pub fn abort(&mut self) -> usize {
        let keep = self.committed;
        if !matches!(self.lex, Lex::Idle) && self.committed <= self.start {
            // Nothing of it was carried out: PU/PD/PA/PR change the state only when they do.
            self.state.down = self.snapshot.down;
            self.state.absolute = self.snapshot.absolute;
        }
        self.lex = Lex::Idle;
        self.control.reset();
        self.num.clear();
        self.nums.clear();
        self.pair = None;
        self.at = keep + 1;
        self.committed = self.at;
        keep
    }

    /// Feeds one byte.
    pub fn feed(&mut self, b: u8, sink: &mut impl FnMut(Event<'_>)) {
        match self.control.feed(b) {
            Control::Pass => {}
            Control::Pending => {
                self.at += 1;
                return;
            }
            Control::Complete(command, params) => {
                self.at += 1;
                if self.lex == Lex::Idle {
                    self.committed = self.at;
                }
                sink(Event::DeviceControl { command, params: &params });
                return;
            }
        }
        self.byte(b, sink);
        self.at += 1;
    }

    fn byte(&mut self, b: u8, sink: &mut impl FnMut(Event<'_>)) {
        let at = self.at;
        match self.lex {
            Lex::Idle => {
                if b.is_ascii_alphabetic() {
                    self.lex = Lex::Letter(b.to_ascii_uppercase(), at);
                } else if self.committed == at {
                    self.committed = at + 1;
                }
            }
            Lex::Letter(a, start) => {
                if b.is_ascii_alphabetic() {
                    self.begin([a, b.to_ascii_uppercase()], start, sink);
                } else if !matches!(b, b' ' | b'\n' | b'\r' | b'\t') {
                    // A letter alone means nothing: read on from this byte.
                    self.lex = Lex::Idle;
                    self.byte(b, sink);
                }
            }
            Lex::Params => {
                if b.is_ascii_digit() || b == b'.' {
                    self.push_digit(b);
                } else if b == b'+' || b == b'-' {
                    self.end_number(sink);
                    self.push_digit(b);
                } else if b == b';' {
                    self.end_number(sink);
                    self.end_instruction(at + 1, sink);
                } else if b.is_ascii_alphabetic() {
                    self.end_number(sink);
                    self.end_instruction(at, sink);
                    self.byte(b, sink);
                } else {
                    self.end_number(sink);
                }
            }
            Lex::Text => {
                if b == self.state.label_end {
                    self.label(sink);
                    self.end_instruction(at + 1, sink);
                } else if self.text.len() < MAX_LABEL {
                    self.text.push(b);
                } else if !self.text_cut {
                    // Said once a label: the rest of its text is not drawn.
                    self.text_cut = true;
                    sink(Event::Unsupported("LB text beyond 65,536 bytes"));
                }
            }
            Lex::Terminator => {
                if b == b';' {
                    self.state.label_end = 0x03;
                    self.state.label_end_drawn = false;
                    self.end_instruction(at + 1, sink);
                } else {
                    self.state.label_end = b;
                    // The mode parameter, if any, runs to the `;` or the next letter.
                    self.lex = Lex::Params;
                }
            }
            Lex::Skip => {
                if b == b';' {
                    self.end_instruction(at + 1, sink);
                }
            }
            Lex::Pe => self.pe_byte(b, sink),
        }
    }

    fn push_digit(&mut self, b: u8) {
        // A number longer than any plotter reads is kept to its first 40 characters.
        if self.num.len() < 40 {
            self.num.push(b as char);
        }
    }

    fn begin(&mut self, mn: [u8; 2], start: usize, sink: &mut impl FnMut(Event<'_>)) {
        self.mn = mn;
        self.start = start;
        self.num.clear();
        self.nums.clear();
        self.pair = None;
        self.snapshot =
            Snapshot { down: self.state.down, absolute: self.state.absolute, pos: self.state.pos };
        self.lex = Lex::Params;
        match &mn {
            b"PA" => self.state.absolute = true,
            b"PR" => self.state.absolute = false,
            b"PU" => self.set_down(false, sink),
            b"PD" => self.set_down(true, sink),
            b"DT" => self.lex = Lex::Terminator,
            b"PE" => {
                self.lex = Lex::Pe;
                self.pe = PeState::default();
            }
            m if TEXT.contains(&m) => {
                self.lex = Lex::Text;
                self.text.clear();
                self.text_cut = false;
            }
            _ => {}
        }
    }

    fn set_down(&mut self, down: bool, sink: &mut impl FnMut(Event<'_>)) {
        if self.state.down != down {
            self.state.down = down;
            if !self.recording {
                sink(Event::PenState(down));
            }
        }
    }

    /// The text of `LB` is drawn now; that of `BL` is kept for `PB`; that of `WD` goes to the
    /// front panel, not the paper.
    fn label(&mut self, sink: &mut impl FnMut(Event<'_>)) {
        let mut text = std::mem::take(&mut self.text);
        let end = self.state.label_end;
        if self.state.label_end_drawn && end >= 32 && text.len() < MAX_LABEL {
            text.push(end);
        }
        match &self.mn {
            b"LB" => {
                sink(Event::Label(&text));
                self.draw_label(&text, false, sink);
            }
            b"BL" => {
                self.buffered.clear();
                self.buffered.extend_from_slice(&text);
            }
            _ => {}
        }
        self.text = text;
        self.text.clear();
    }

    /// `PB`: draws the text `BL` kept.
    fn print_buffered(&mut self, sink: &mut impl FnMut(Event<'_>)) {
        let text = std::mem::take(&mut self.buffered);
        sink(Event::Label(&text));
        self.draw_label(&text, true, sink);
        self.buffered = text;
    }

    /// Draws label text with the pen as the plotter's character generator does: each character in
    /// its cell (1.5 widths across, its capitals one cap height tall and one width wide, centred in
    /// the first width), the cells along the label direction from the label origin, slanted by
    /// `SL`; CR returns to the line's start, LF goes down a line, BS back a cell. The stroke font is
    /// penplot's single-stroke sans ([`crate::text`]), the Hershey face closest to HP's. The pen
    /// ends after the last cell, as after `CP`, where a next label continues the text — unless the
    /// origin centres or right-justifies the label (`LO` 4–9, 14–19), which the next would not
    /// continue: then it goes back to where it was before the label (HP-GL/2 Reference, LO). It is
    /// up or down as it was.
    ///
    /// The label origin (`LO`) places each line of a label given directly (`LB`) by that line's
    /// own length — the plotter justifies a line at a time, as it receives it; a buffered label
    /// (`BL`, then `PB`) is placed as a block, by its longest line and its number of lines.
    fn draw_label(&mut self, text: &[u8], buffered: bool, sink: &mut impl FnMut(Event<'_>)) {
        let face = crate::text::Face::default_face();
        let st = &self.state;
        let (w, h) = (st.char_size.x, st.char_size.y);
        let cell = st.cell();
        let (ux, uy) = (st.label_direction, Point::new(-st.label_direction.y, st.label_direction.x));
        let slant = st.slant;
        let vertical = st.vertical;
        let start = st.pos;
        // A line's extent for the origin: its cells (a backspace takes one back) less the trailing
        // half width; a line ends at a carriage return.
        let cells_of = |line: &[u8]| {
            line.iter().fold(0.0f64, |n, &c| match c {
                0x08 => n - 1.0,
                c if c >= 32 => n + 1.0,
                _ => n,
            })
        };
        let rows: Vec<&[u8]> = text.split(|&c| c == b'\r').collect();
        let longest = rows.iter().map(|l| cells_of(l)).fold(0.0, f64::max);
        let feeds = text.iter().filter(|&&c| c == b'\n').count() as f64;
        // A character's advance and a line feed: along the direction and down from it, or, stacked
        // (`DV 1`), down a line a character and a column to the left a line.
        let (advance, feed) =
            if vertical { (-uy * cell.y, -ux * cell.x) } else { (ux * cell.x, -uy * cell.y) };
        let extent = |cells: f64| {
            if vertical {
                (cells * cell.y - (cell.y - h)).max(0.0)
            } else {
                (cells * cell.x - (cell.x - w)).max(0.0)
            }
        };
        let lo = st.label_origin;
        let k = (if lo > 10 { lo - 10 } else { lo }).clamp(1, 9) - 1;
        let (sx0, sy0) = ([0.0, -0.5, -1.0][(k / 3) as usize], [0.0, -0.5, -1.0][(k % 3) as usize]);
        // LO 11–19: away from the pen by half a character width and half its height (not along an axis
        // the label is centred on).
        let away = if lo > 10 {
            let (ax, ay) = ([1.0, 0.0, -1.0][(k / 3) as usize], [1.0, 0.0, -1.0][(k % 3) as usize]);
            ux * (ax * 0.5 * w) + uy * (ay * 0.5 * h)
        } else {
            Point::ZERO
        };
        // Stacked, the first character stands on the pen, the rest below it (as hp2xx draws it;
        // the origin moves it across by its own width only).
        let shift_of = |line: &[u8]| {
            if vertical {
                sx0 * w
            } else {
                sx0 * extent(if buffered { longest } else { cells_of(line) })
            }
        };
        let mut shift_x = shift_of(rows.first().copied().unwrap_or(&[]));
        // A buffered block stands with its last line where a one-line label would: raised by its
        // line feeds for a bottom origin, by half of them for a middle one.
        let block = if buffered && !vertical { [feeds, feeds / 2.0, 0.0][(k % 3) as usize] } else { 0.0 };
        let shift_y = if vertical { 0.0 } else { sy0 * h + block * cell.y };
        // Where the current line begins before the origin's shift along it.
        let mut base = st.pos + uy * shift_y + away;
        let down = st.down;
        let mut at = base + ux * shift_x;
        let mut rest = text;
        // Glyph units (cap height 1) to cell units: a capital H is 14/21 cap wide in the face.
        let sx = w / (14.0 / 21.0);
        while let Some((&c, after)) = rest.split_first() {
            rest = after;
            match c {
                b'\r' => {
                    let line = rest.split(|&c| c == b'\r').next().unwrap_or(&[]);
                    shift_x = shift_of(line);
                    at = base + ux * shift_x;
                }
                b'\n' => {
                    base += feed;
                    at += feed;
                }
                0x08 => at -= advance,
                c if c < 32 => {}
                c => {
                    if let Some((g, _)) = face.glyph_ref(c as char) {
                        let mid = (g.left + g.right) / 2.0;
                        for stroke in &g.strokes {
                            let place = |q: &Point| {
                                let (x, y) = ((q.x - mid) * sx + w / 2.0 + q.y * h * slant, q.y * h);
                                at + ux * x + uy * y
                            };
                            let Some(first) = stroke.first() else { continue };
                            self.set_down(false, sink);
                            self.move_to(place(first), sink);
                            self.set_down(true, sink);
                            for q in &stroke[1..] {
                                self.move_to(place(q), sink);
                            }
                        }
                    }
                    at += advance;
                }
            }
        }
        // The pen ends where the next label would begin, offset back by the origin's shift; a
        // label centred or right of the pen does not concatenate (stacked ones are laid out as
        // hp2xx lays them, downward from the pen, and always continue).
        let end = if vertical || k / 3 == 0 { at - ux * shift_x - uy * shift_y - away } else { start };
        self.set_down(false, sink);
        self.move_to(end, sink);
        self.set_down(down, sink);
        self.state.label_start = base - uy * shift_y - away;
    }

    fn end_number(&mut self, sink: &mut impl FnMut(Event<'_>)) {
        if self.num.is_empty() {
            return;
        }
        let v = self.num.parse::<f64>().ok().filter(|v| v.is_finite());
        self.num.clear();
        let Some(v) = v else { return };
        if matches!(&self.mn, b"PA" | b"PR" | b"PU" | b"PD") {
            if self.state.scale.is_none() && !UNIT_RANGE.contains(&v) {
                sink(Event::Error(ERR_OUT_OF_RANGE));
            }
            match self.pair.take() {
                None => self.pair = Some(v),
                Some(x) => {
                    let p = Point::new(x, v);
                    let target = if self.state.absolute {
                        self.state.to_plotter(p)
                    } else {
                        self.state.pos + self.state.step(p)
                    };
                    self.move_to(target, sink);
                    self.committed = self.at;
                    sink(Event::Step { end: self.at, pe: None });
                }
            }
        } else if self.nums.len() < 64 {
            self.nums.push(v);
        }
    }

    /// Moves the pen to `to` with its current state: recorded in polygon mode, clipped by the
    /// input window.
    fn move_to(&mut self, to: Point, sink: &mut impl FnMut(Event<'_>)) {
        let from = self.state.pos;
        self.state.pos = to;
        self.moves += 1;
        if self.recording {
            if self.state.down {
                match self.polygon.last_mut() {
                    Some(open) if open.last() == Some(&from) => open.push(to),
                    _ => self.polygon.push(vec![from, to]),
                }
            }
            return;
        }
        let down = self.state.down;
        let st = &self.state;
        let mut emit = |from: Point, to: Point, down: bool| {
            sink(Event::Move { from: st.on_paper(from), to: st.on_paper(to), down })
        };
        match (down, st.window) {
            (true, Some((lo, hi))) => {
                let r = Rect::from_corners(lo, hi);
                match crate::ops::clip::clip_segment(from, to, &r) {
                    None => emit(from, to, false),
                    Some((a, b, _)) => {
                        if a != from {
                            emit(from, a, false);
                        }
                        emit(a, b, true);
                        if b != to {
                            emit(b, to, false);
                        }
                    }
                }
            }
            _ => emit(from, to, down),
        }
    }

    /// Draws `points` with the pen down from a pen-up move to the first, then returns to where the
    /// pen was with its state (circles, edges of rectangles and polygons).
    fn figure(&mut self, points: &[Point], sink: &mut impl FnMut(Event<'_>)) {
        let (pos, down) = (self.state.pos, self.state.down);
        let Some(&first) = points.first() else { return };
        self.set_down(false, sink);
        self.move_to(first, sink);
        self.set_down(true, sink);
        for &p in &points[1..] {
            self.move_to(p, sink);
        }
        self.set_down(false, sink);
        self.move_to(pos, sink);
        self.set_down(down, sink);
    }

    /// An arc about `c` from the pen over `sweep` degrees (counter-clockwise positive), in chords of
    /// `chord` degrees, with the pen as it is.
    fn arc(&mut self, c: Point, sweep: f64, chord: f64, sink: &mut impl FnMut(Event<'_>)) {
        let r = self.state.pos.distance(c);
        let a0 = (self.state.pos - c).to_angle();
        let chord = if chord.abs() < 0.5 { 0.5 } else { chord.abs().min(180.0) };
        let n = ((sweep.abs() / chord).ceil() as usize).clamp(1, 100_000);
        for i in 1..=n {
            let a = a0 + (sweep * i as f64 / n as f64).to_radians();
            self.move_to(c + Point::new(a.cos(), a.sin()) * r, sink);
        }
    }

    fn end_instruction(&mut self, end: usize, sink: &mut impl FnMut(Event<'_>)) {
        self.lex = Lex::Idle;
        let mn = self.mn;
        let nums = std::mem::take(&mut self.nums);
        let odd = self.pair.take().is_some();
        if let Some(e) = parameter_error(&mn, &nums, odd, self.state.scale.is_none()) {
            sink(Event::Error(e));
        }
        let pt = |k: usize| Point::new(nums[k], nums[k + 1]);
        let st = &mut self.state;
        match &mn {
            b"IN" | b"DF" => {
                let (pos, down, pen, mut p1p2, plot_size) = (st.pos, st.down, st.pen, st.p1p2, st.plot_size);
                // `IN` puts P1 and P2 back where the plotter keeps them; `DF` leaves them.
                if &mn == b"IN" {
                    p1p2 = self.default_p1p2;
                }
                *st = PlotterState { pos, down, pen, p1p2, plot_size, ..PlotterState::default() };
                self.recording = false;
                self.polygon.clear();
                if &mn == b"IN" {
                    self.set_down(false, sink);
                    self.state.pos = Point::ZERO;
                }
            }
            b"SP" => {
                let pen = nums.first().map(|v| v.clamp(0.0, 1e6) as u32).unwrap_or(0);
                st.pen = Some(pen);
                sink(Event::SelectPen(pen));
            }
            b"VS" => {
                if let Some(&v) = nums.first().filter(|v| **v > 0.0) {
                    sink(Event::Velocity(v));
                }
            }
            b"IP" => {
                if nums.len() >= 4 {
                    st.p1p2 = (pt(0), pt(2));
                } else if nums.len() >= 2 {
                    let d = st.p1p2.1 - st.p1p2.0;
                    st.p1p2 = (pt(0), pt(0) + d);
                } else {
                    st.p1p2 = self.default_p1p2;
                }
                if let Some(r) = st.relative_size {
                    st.char_size = relative_char_size(r, st.p1p2);
                }
            }
            b"SC" => {
                if nums.len() >= 4 {
                    let (xmin, xmax, ymin, ymax) = (nums[0], nums[1], nums[2], nums[3]);
                    let (p1, p2) = st.p1p2;
                    if xmax != xmin && ymax != ymin {
                        let k = Point::new((p2.x - p1.x) / (xmax - xmin), (p2.y - p1.y) / (ymax - ymin));
                        st.scale = Some((p1 - Point::new(xmin, ymin) * k, k));
                    }
                } else {
                    st.scale = None;
                }
            }
            b"IW" => st.window = if nums.len() >= 4 { Some((pt(0), pt(2))) } else { None },
            b"DV" => st.vertical = nums.first().is_some_and(|&v| v == 1.0),
            b"RO" => {
                let a = nums.first().copied().unwrap_or(0.0);
                st.rotation =
                    if a.is_finite() { ((a.round() as i64).rem_euclid(360) / 90 * 90) as u16 } else { 0 };
            }
            b"PS" => {
                st.plot_size = match nums.len() {
                    0 => None,
                    1 => Some(Point::new(nums[0], nums[0])),
                    _ => Some(pt(0)),
                }
                .filter(|p| p.x.is_finite() && p.y.is_finite() && p.x > 0.0 && p.y > 0.0);
                // A new paper size puts P1 and P2 back at the plotter's own (HP-GL/2 Reference, PS).
                st.p1p2 = self.default_p1p2;
                if let Some(r) = st.relative_size {
                    st.char_size = relative_char_size(r, st.p1p2);
                }
            }
            b"CI" => {
                if let Some(&r) = nums.first() {
                    let r = st.step(Point::new(r, 0.0)).x.abs();
                    let chord = nums.get(1).copied().unwrap_or(st.chord_deg);
                    let c = st.pos;
                    let steps = ((360.0 / chord.abs().clamp(0.5, 180.0)).ceil() as usize).clamp(4, 100_000);
                    let pts: Vec<Point> = (0..=steps)
                        .map(|k| {
                            let a = (k as f64 / steps as f64) * std::f64::consts::TAU;
                            c + Point::new(a.cos(), a.sin()) * r
                        })
                        .collect();
                    self.figure(&pts, sink);
                }
            }
            b"AA" | b"AR" => {
                if nums.len() >= 3 {
                    let c = if &mn == b"AA" { st.to_plotter(pt(0)) } else { st.pos + st.step(pt(0)) };
                    let chord = nums.get(3).copied().unwrap_or(st.chord_deg);
                    self.arc(c, nums[2], chord, sink);
                }
            }
            b"EA" | b"ER" | b"RA" | b"RR" => {
                if nums.len() >= 2 {
                    let o = st.pos;
                    let q = if mn[1] == b'A' { st.to_plotter(pt(0)) } else { o + st.step(pt(0)) };
                    self.figure(&[o, Point::new(q.x, o.y), q, Point::new(o.x, q.y), o], sink);
                    if mn[0] == b'R' {
                        sink(Event::Fill(o, q));
                    }
                }
            }
            b"PM" => match nums.first().map(|v| *v as i64).unwrap_or(0) {
                0 => {
                    self.polygon.clear();
                    self.recording = true;
                }
                1 => {}
                _ => self.recording = false,
            },
            b"EP" | b"FP" => {
                self.recording = false;
                for mut path in std::mem::take(&mut self.polygon) {
                    if path.first() != path.last() {
                        if let Some(&f) = path.first() {
                            path.push(f);
                        }
                    }
                    self.figure(&path, sink);
                }
            }
            b"SI" => {
                let size = match nums[..] {
                    [w, h, ..] => Point::new(w, h) * CM,
                    _ => PlotterState::default().char_size,
                };
                // Beyond a plotter's reach (a 250 m character) is no size: the one before stays.
                if size.abs().max_element() <= 1e8 {
                    st.char_size = size;
                    st.relative_size = None;
                } else {
                    sink(Event::Unsupported("SI/SR beyond a 250 m character"));
                }
            }
            b"SR" => {
                let r = match nums[..] {
                    [w, h, ..] => Point::new(w, h),
                    _ => DEFAULT_RELATIVE_SIZE,
                };
                let size = relative_char_size(r, st.p1p2);
                if size.abs().max_element() <= 1e8 {
                    st.char_size = size;
                    st.relative_size = Some(r);
                } else {
                    sink(Event::Unsupported("SI/SR beyond a 250 m character"));
                }
            }
            b"DI" | b"DR" => {
                let mut v = match nums[..] {
                    [run, rise, ..] => Point::new(run, rise),
                    _ => Point::new(1.0, 0.0),
                };
                if &mn == b"DR" {
                    v *= st.p1p2.1 - st.p1p2.0;
                }
                if v.length() > 0.0 && v.is_finite() {
                    st.label_direction = v / v.length();
                }
            }
            b"SL" => st.slant = nums.first().copied().filter(|t| t.abs() <= 100.0).unwrap_or(0.0),
            b"LO" => {
                let n = nums.first().map_or(1, |v| *v as i64);
                st.label_origin = match n {
                    1..=9 | 11..=19 => n as u8,
                    _ => 1,
                };
            }
            b"ES" => {
                st.extra_space =
                    Point::new(nums.first().copied().unwrap_or(0.0), nums.get(1).copied().unwrap_or(0.0))
            }
            b"CP" => {
                let (cells, lines) = match nums[..] {
                    [c, l, ..] => (c, l),
                    // `CP;` is a carriage return and line feed.
                    _ => (f64::NAN, -1.0),
                };
                let cell = st.cell();
                let (ux, uy) = (st.label_direction, Point::new(-st.label_direction.y, st.label_direction.x));
                let target = if cells.is_nan() {
                    st.label_start + uy * (lines * cell.y)
                } else {
                    st.pos + ux * (cells * cell.x) + uy * (lines * cell.y)
                };
                if target.is_finite() {
                    let down = st.down;
                    self.set_down(false, sink);
                    self.move_to(target, sink);
                    self.set_down(down, sink);
                    if cells.is_nan() || lines != 0.0 {
                        self.state.label_start = target;
                    }
                }
            }
            b"TL" => {
                let ok = |v: f64| v.is_finite() && v.abs() <= 100.0;
                st.tick = match nums[..] {
                    [] => Point::new(0.5, 0.5),
                    [tp] if ok(tp) => Point::new(tp, 0.0),
                    [tp, tn, ..] if ok(tp) && ok(tn) => Point::new(tp, tn),
                    _ => st.tick,
                };
            }
            b"XT" | b"YT" => {
                // A tick through the pen: up and down the paper for `XT` (a tick on an x axis),
                // across it for `YT`, its parts `TL` per cent of P2 − P1 that way; the pen comes
                // back and is up or down as it was.
                let d = st.p1p2.1 - st.p1p2.0;
                let (along, size) = if &mn == b"XT" { (Point::Y, d.y.abs()) } else { (Point::X, d.x.abs()) };
                let (pos, down) = (st.pos, st.down);
                let (plus, minus) =
                    (pos + along * (st.tick.x * size / 100.0), pos - along * (st.tick.y * size / 100.0));
                self.set_down(true, sink);
                for p in [plus, minus, pos] {
                    self.move_to(p, sink);
                }
                self.set_down(down, sink);
            }
            b"PB" => self.print_buffered(sink),
            // `DT t,mode`: the terminator was taken as it came; mode 0 draws it too.
            b"DT" => st.label_end_drawn = nums.first() == Some(&0.0),
            b"PA" | b"PR" | b"PU" | b"PD" | b"PE" | b"LB" | b"BL" => {}
            m if OUTPUT.contains(&m) => sink(Event::Output(mn)),
            m if IGNORED.contains(&m) => {}
            m => {
                sink(Event::Error(ERR_UNKNOWN));
                sink(Event::Unsupported(std::str::from_utf8(m).unwrap_or("??")));
            }
        }
        // The carriage-return point, where a CR in a label (or `CP;`) returns, follows every pen
        // move but a label's and `CP`'s own (HP-GL/2 Reference, LB and CP).
        if !matches!(&mn, b"LB" | b"CP" | b"PB") && self.state.pos != self.snapshot.pos {
            self.state.label_start = self.state.pos;
        }
        let pos = self.state.pos;
        if matches!(&mn, b"LB" | b"CP" | b"PB")
            && !(UNIT_RANGE.contains(&pos.x) && UNIT_RANGE.contains(&pos.y))
        {
            sink(Event::Error(ERR_POSITION_OVERFLOW));
        }
        self.committed = end;
        sink(Event::End { mnemonic: mn, start: self.start, end });
    }

    fn pe_byte(&mut self, b: u8, sink: &mut impl FnMut(Event<'_>)) {
        let base = if self.pe.base32 { PeBase::B32 } else { PeBase::B64 };
        if b == b';' {
            if self.pe.number.pending() || self.pe.x.is_some() {
                sink(Event::Unsupported("PE!"));
            }
            self.end_instruction(self.at + 1, sink);
            return;
        }
        match pe::classify(b, base) {
            PeByte::Ignored => {}
            PeByte::Other => {
                // Not PE data: the instruction ended without its terminator.
                self.end_instruction(self.at, sink);
                self.byte(b, sink);
            }
            PeByte::Flag(f) => match f {
                b'7' => self.pe.base32 = true,
                b'<' => self.pe.pen_up_next = true,
                b'=' => self.pe.absolute_next = true,
                _ => self.pe.value_flag = Some(f),
            },
            PeByte::Digit(d) | PeByte::Final(d) => {
                let last = matches!(pe::classify(b, base), PeByte::Final(_));
                match self.pe.number.push(d, last, base) {
                    Err(pe::Overlong) => {
                        sink(Event::Unsupported("PE!"));
                        self.pe.number = PeNumber::default();
                        self.lex = Lex::Skip;
                    }
                    Ok(None) => {}
                    Ok(Some(v)) => self.pe_value(v, sink),
                }
            }
        }
    }

    fn pe_value(&mut self, v: i64, sink: &mut impl FnMut(Event<'_>)) {
        match self.pe.value_flag.take() {
            Some(b':') => {
                let pen = v.clamp(0, 1_000_000) as u32;
                self.state.pen = Some(pen);
                sink(Event::SelectPen(pen));
                return;
            }
            Some(_) => {
                self.pe.frac = v.clamp(0, 52);
                return;
            }
            None => {}
        }
        let scaled = v as f64 * 0.5f64.powi(self.pe.frac as i32);
        let Some(x) = self.pe.x.take() else {
            self.pe.x = Some(scaled);
            return;
        };
        let p = Point::new(x, scaled);
        let st = &self.state;
        let target = if self.pe.absolute_next { st.to_plotter(p) } else { st.pos + st.step(p) };
        // Every point is a pen-down move unless `<` precedes it; the pen stays as the last left it.
        self.set_down(!self.pe.pen_up_next, sink);
        self.move_to(target, sink);
        self.pe.pen_up_next = false;
        self.pe.absolute_next = false;
        self.committed = self.at + 1;
        sink(Event::Step { end: self.at + 1, pe: Some((self.pe.base32, self.pe.frac)) });
    }
}

/// Cuts HP-GL into units that can each be sent whole and resumed from: the bytes of one
/// instruction each (with the separators before it), coordinate lists longer than `max` bytes
/// re-issued in parts at pair boundaries (`PD1,2,3,4` → `PD1,2` `PD3,4`; a `PE` in several `PE`s
/// carrying its base and fraction flags). Without such parts the units concatenate to `data`.
///
/// ```
/// let units = penplot::lang::hpgl::split(b"IN;SP1;PD1,2,3,4,5,6;", 8);
/// let text: Vec<String> = units.iter().map(|u| String::from_utf8_lossy(u).into_owned()).collect();
/// assert_eq!(text, ["IN;", "SP1;", "PD1,2", "PD3,4", "PD5,6;"]);
/// ```
pub fn split(data: &[u8], max: usize) -> Vec<Vec<u8>> {
    let mut units: Vec<Vec<u8>> = Vec::new();
    let mut from = 0usize;
    let mut steps: Vec<(usize, Option<(bool, i64)>)> = Vec::new();
    let mut on = |e: Event<'_>| match e {
        Event::Step { end, pe } => steps.push((end, pe)),
        Event::End { mnemonic: mn, start, end } => {
            let whole = &data[from..end];
            if whole.len() <= max || steps.is_empty() {
                units.push(whole.to_vec());
            } else {
                reissue(data, from, start, end, mn, &steps, max, &mut units);
            }
            steps.clear();
            from = end;
        }
        _ => {}
    };
    let mut hp = Interpreter::new();
    hp.run(data, &mut on);
    if from < data.len() {
        match units.last_mut() {
            Some(last) => last.extend_from_slice(&data[from..]),
            None => units.push(data[from..].to_vec()),
        }
    }
    units
}

/// Re-issues a long coordinate list (bytes `from..end`, mnemonic at `start`) in parts of at most
/// `max` bytes where its steps allow.
#[allow(clippy::too_many_arguments)]
fn reissue(
    data: &[u8],
    from: usize,
    start: usize,
    end: usize,
    mn: [u8; 2],
    steps: &[(usize, Option<(bool, i64)>)],
    max: usize,
    units: &mut Vec<Vec<u8>>,
) {
    let is_pe = &mn == b"PE";
    let mut part: Vec<u8> = data[from..start + 2].to_vec();
    let mut fresh = true;
    let mut prev = start + 2;
    let prefix = |pe: Option<(bool, i64)>| -> Vec<u8> {
        let mut p = mn.to_vec();
        if let Some((b32, frac)) = pe {
            if b32 {
                p.push(b'7');
            }
            if frac != 0 {
                p.push(b'>');
                pe::encode_number(frac, if b32 { PeBase::B32 } else { PeBase::B64 }, &mut p);
            }
        }
        p
    };
    for &(step_end, pe) in steps {
        let mut piece = &data[prev..step_end];
        if !is_pe {
            while let [b',' | b' ' | b'\n' | b'\r' | b'\t', rest @ ..] = piece {
                piece = rest;
            }
        }
        if !fresh && part.len() + piece.len() + 2 > max {
            if is_pe {
                part.push(b';');
            }
            units.push(std::mem::replace(&mut part, prefix(pe)));
            fresh = true;
        }
        if !fresh && !is_pe {
            part.push(b',');
        }
        part.extend_from_slice(piece);
        fresh = false;
        prev = step_end;
    }
    part.extend_from_slice(&data[prev..end]);
    units.push(part);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moves(data: &[u8]) -> Vec<(Point, Point, bool)> {
        let mut v = Vec::new();
        Interpreter::new().run(data, &mut |e| {
            if let Event::Move { from, to, down } = e {
                v.push((from, to, down));
            }
        });
        v
    }

    /// A pen move sets the carriage-return point: `CP;` after a move goes a line below the pen,
    /// not below the last label's start.
    #[test]
    fn a_move_sets_the_carriage_return_point() {
        let m = moves(b"IN;SP1;SI0.5,1;PA1000,1000;LBAB\x03PA3000,3000;CP;PD;PR0,0;");
        // CP; is a carriage return and a line feed: a cell (2 × 400 units) below the pen.
        let after_cp = m.iter().rev().find(|m| !m.2).map(|m| m.1).unwrap();
        assert_eq!(after_cp, Point::new(3000.0, 2200.0));
        // Within a label a CR returns to the label's start.
        let m = moves(b"IN;SP1;SI0.5,1;PA1000,1000;LBAB\r\nC\x03");
        let c = m.iter().filter(|m| m.2).map(|m| m.0.x).fold(f64::INFINITY, f64::min);
        assert!((950.0..1200.0).contains(&c), "{c}");
    }

    /// `DT t,0` draws the terminator as the label's last character; `DT t,1`, `DT t` and `DT;`
    /// end the label without it (HP-GL/2 Reference, DT).
    #[test]
    fn dt_mode_zero_draws_the_terminator() {
        let labels = |data: &[u8]| {
            let mut v: Vec<String> = Vec::new();
            Interpreter::new().run(data, &mut |e| {
                if let Event::Label(t) = e {
                    v.push(String::from_utf8_lossy(t).into_owned());
                }
            });
            v
        };
        assert_eq!(
            labels(b"IN;SP1;DT#,0;LBAB#DT#,1;LBCD#DT#;LBEF#DT;LBGH\x03DT#,0;DT;LBIJ\x03"),
            ["AB#", "CD", "EF", "GH", "IJ"]
        );
        let width =
            |data: &[u8]| moves(data).iter().filter(|m| m.2).fold(f64::NEG_INFINITY, |x, m| x.max(m.1.x));
        // The drawn `#` takes a cell of its own: 1.5 widths of 0.19 cm further.
        assert!(width(b"IN;SP1;DT#,0;LBAB#") - width(b"IN;SP1;DT#,1;LBAB#") > 100.0);
    }

    /// `XT`/`YT` draw a tick through the pen, `TL` per cent of P2 − P1 each way (0.5 % after
    /// `IN`), and leave the pen where it was, up as it was.
    #[test]
    fn ticks_are_tl_per_cent_of_p1_p2_each_way() {
        let p = |x: f64, y: f64| Point::new(x, y);
        let m = moves(b"IN;IP0,0,10000,8000;SP1;PA1000,1000;XT;TL2,1;YT;PA3000,3000;");
        let down: Vec<(Point, Point)> = m.iter().filter(|m| m.2).map(|m| (m.0, m.1)).collect();
        assert_eq!(
            down,
            [
                (p(1000.0, 1000.0), p(1000.0, 1040.0)),
                (p(1000.0, 1040.0), p(1000.0, 960.0)),
                (p(1000.0, 960.0), p(1000.0, 1000.0)),
                (p(1000.0, 1000.0), p(1200.0, 1000.0)),
                (p(1200.0, 1000.0), p(900.0, 1000.0)),
                (p(900.0, 1000.0), p(1000.0, 1000.0)),
            ]
        );
        // The pen is up again: the last move draws nothing.
        assert_eq!(m.last().map(|m| (m.1, m.2)), Some((p(3000.0, 3000.0), false)));
    }

    /// A bad instruction reports the 7475A manual's error number (what `OE` answers) before its
    /// end; good ones report none.
    #[test]
    fn bad_instructions_report_the_manuals_error_numbers() {
        let errors = |data: &[u8]| {
            let mut v = Vec::new();
            Interpreter::new().run(data, &mut |e| {
                if let Event::Error(n) = e {
                    v.push(n);
                }
            });
            v
        };
        let none: [u8; 0] = [];
        assert_eq!(
            errors(b"IN;SP1;PA1,2;PD3,4,5,6;PU;CI5;AA0,0,90;SC0,1,0,1;PA1,1;SC;IP;IW;SI;LBAB\x03;CS0;"),
            none
        );
        for (data, want) in [
            (&b"ZZ;"[..], ERR_UNKNOWN),
            (b"PA1,2,3;", ERR_PARAMETER_COUNT),
            (b"PD1;", ERR_PARAMETER_COUNT),
            (b"SP1,2;", ERR_PARAMETER_COUNT),
            (b"IW1,2;", ERR_PARAMETER_COUNT),
            (b"EA1;", ERR_PARAMETER_COUNT),
            (b"PA40000,0;", ERR_OUT_OF_RANGE),
            (b"IP0,0,99999,1;", ERR_OUT_OF_RANGE),
            (b"SC0,0,0,1;", ERR_OUT_OF_RANGE),
            (b"DR0,0;", ERR_OUT_OF_RANGE),
            (b"CA5;", ERR_CHARACTER_SET),
            (b"PA32700,0;LBABC\x03", ERR_POSITION_OVERFLOW),
            (b"PA32700,0;CP5,0;", ERR_POSITION_OVERFLOW),
        ] {
            assert_eq!(errors(data), [want], "{}", String::from_utf8_lossy(data));
        }
        // With scaling on, coordinates are user units: any size.
        assert_eq!(errors(b"SC0,1,0,1;PA40000,0;"), none);
    }

    #[test]
    fn pairs_are_carried_out_as_they_complete() {
        let mut hp = Interpreter::new();
        let mut n = 0;
        for &b in b"PD10,0,10,10" {
            hp.feed(b, &mut |e| {
                if matches!(e, Event::Move { .. }) {
                    n += 1;
                }
            });
        }
        // The second pair waits for its terminator.
        assert_eq!(n, 1);
        hp.finish(&mut |e| {
            if matches!(e, Event::Move { .. }) {
                n += 1;
            }
        });
        assert_eq!(n, 2);
    }

    #[test]
    fn pe_leaves_the_pen_as_its_last_point_and_keeps_the_mode() {
        let mut data = b"PR;PE".to_vec();
        data.extend_from_slice(b"<=");
        pe::encode_number(100, PeBase::B64, &mut data);
        pe::encode_number(200, PeBase::B64, &mut data);
        pe::encode_number(10, PeBase::B64, &mut data);
        pe::encode_number(0, PeBase::B64, &mut data);
        data.push(b'<');
        pe::encode_number(5, PeBase::B64, &mut data);
        pe::encode_number(5, PeBase::B64, &mut data);
        data.push(b';');
        let mut hp = Interpreter::new();
        hp.run(&data, &mut |_| {});
        assert_eq!(hp.state().pos, Point::new(115.0, 205.0));
        assert!(!hp.state().down, "the last point was a pen-up move");
        assert!(!hp.state().absolute, "PE restores the mode it found");
        let m = moves(&data);
        assert_eq!(m[1], (Point::new(100.0, 200.0), Point::new(110.0, 200.0), true));
    }

    #[test]
    fn the_window_clips_moves_and_device_control_is_transparent() {
        let m = moves(b"IW0,0,10,10;PU-10,5;PD\x1b.B20,5;");
        assert_eq!(
            m,
            [
                (Point::ZERO, Point::new(-10.0, 5.0), false),
                (Point::new(-10.0, 5.0), Point::new(0.0, 5.0), false),
                (Point::new(0.0, 5.0), Point::new(10.0, 5.0), true),
                (Point::new(10.0, 5.0), Point::new(20.0, 5.0), false),
            ]
        );
    }

    #[test]
    fn abort_keeps_what_was_carried_out() {
        for (stream, kept) in [
            (&b"PU1,2;PD1,2,3,4"[..], &b"PU1,2;PD1,2"[..]),
            (b"PD1,2,3,4P", b"PD1,2,3,4"),
            (b"PD1,2,3,4;", b"PD1,2,3,4;"),
            (b"SP1;PD", b"SP1;"),
        ] {
            let mut hp = Interpreter::new();
            for &b in stream {
                hp.feed(b, &mut |_| {});
            }
            let keep = hp.abort();
            assert_eq!(&stream[..keep], kept, "{}", String::from_utf8_lossy(stream));
            // What the interpreter carried out is what the kept bytes say.
            let mut again = Interpreter::new();
            let mut cut = kept.to_vec();
            cut.push(b';');
            again.run(&cut, &mut |_| {});
            assert_eq!(again.state(), hp.state());
        }
    }

    #[test]
    fn split_tiles_the_stream_and_reissues_long_lists() {
        let data = b"\nIN;\x1b.I81;;17:SP1 PA0,0;PD1,2,3,4,5,6,7,8PU;LBa;b\x03";
        let units = split(data, 512);
        assert_eq!(units.concat(), data.to_vec());
        assert_eq!(units.len(), 6);
        let parts = split(b"PD10,20 30,40,50,60;", 10);
        assert_eq!(parts, [b"PD10,20".to_vec(), b"PD30,40".to_vec(), b"PD50,60;".to_vec()]);
    }

    #[test]
    fn a_long_pe_is_reissued_with_its_flags() {
        let mut data = b"PE7>".to_vec();
        pe::encode_number(1, PeBase::B32, &mut data);
        data.extend_from_slice(b"<=");
        for k in 0..200 {
            pe::encode_number(k * 3, PeBase::B32, &mut data);
            pe::encode_number(-k, PeBase::B32, &mut data);
        }
        data.push(b';');
        let units = split(&data, 64);
        assert!(units.len() > 5);
        assert!(units.iter().all(|u| u.len() <= 64 && u.starts_with(b"PE") && u.ends_with(b";")));
        assert!(units[1].starts_with(b"PE7>"));
        assert_eq!(moves(&units.concat()), moves(&data));
    }
}
