//! A simulated HP-GL plotter: a buffer of the profile's size that fills as bytes arrive and empties
//! at the plotting rate, with the flow control of the profile (answering `ESC.B`, sending XOFF/XON at
//! its thresholds, holding CTS low when full, answering ENQ with ACK when a block fits), the
//! device-control queries (`ESC.A` identification, `ESC.L` size, `ESC.E` error, `ESC.O` status,
//! `ESC.K` abort) and the HP 7475A's output instructions (`OA`, `OC`, `OD`, `OE`, `OF`, `OH`,
//! `OI`, `OO`, `OP`, `OS`, `OW`), each answered in the 7475A manual's format once what precedes it
//! is plotted, in order, however many arrive at once; it keeps the HP-GL error `OE` reports (set by
//! the interpreter's [`Event::Error`] and by instructions outside the model's set) and the status
//! bits `OS` reports, cleared as the manual says. It records an overflow when abused, and can inject faults ([`Faults`]): reply delays,
//! stalls, XOFF storms, corrupted replies and lost XONs, an RS-232 error, an unplugged cable, a
//! power cycle, a plotter that hangs (silent, or answering but taking nothing).
//!
//! With [`SimConfig::motors`] set, the plotter moves motors ([`Carriage`]): each move it takes off
//! its buffer becomes whole steps of its two motors, distributed by a DDA ([`crate::motion::Dda`]),
//! each step at its moment on the move's rest-to-rest velocity profile
//! ([`crate::motion::Trapezoid`]) with the profile's speeds and accelerations (per axis where the
//! profile gives them), the pen taking its lift and change times. It carries each move out on
//! the wall clock (divided by [`Motors::speedup`]) before taking anything more — a long stroke keeps
//! the buffer full while the plotter answers queries — and [`SimReport`] gives its own clock, the
//! steps and top step rates of each motor, and what the pen drew, made from the steps.

use crate::device::sim::{power_off, read_some, steps_of, Carriage, Faults, Motors, QUIET_BEFORE_STOP};
use crate::device::Flow;
use crate::geom::Point;
use crate::lang::hpgl::{Control, DeviceControl, Event, Interpreter, PlotterState};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// How the simulated plotter behaves.
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// Buffer size in bytes.
    pub buffer: usize,
    /// Bytes plotted per second (the buffer drains at this rate); 0 plots instantly.
    pub rate: f64,
    /// The model name `OI` answers.
    pub model: String,
    /// The flow control it uses.
    pub flow: Flow,
    /// What `OH` answers: `[x_min, y_min, x_max, y_max]`.
    pub hard_clip: [i64; 4],
    /// Faults to inject.
    pub faults: Faults,
    /// The plotter's motors (`None`: moves take no time). The buffer drains at
    /// [`SimConfig::rate`] between moves and not at all during one.
    pub motors: Option<Motors>,
    /// What is already on the sheet (an earlier run of the same job): the plotter carries on from
    /// it, including an instruction cut off by an unplugged cable, and [`SimReport::plotted`] holds it
    /// all.
    pub sheet: Vec<u8>,
    /// The instructions the model knows (`None`: all that the interpreter reads); any other sets
    /// `OE` error 1. [`SimConfig::new`] gives model `7475A` [`HP7475A_INSTRUCTIONS`].
    pub instructions: Option<&'static [[u8; 2]]>,
    /// The plotter's own scaling points P1 and P2 (`[p1x, p1y, p2x, p2y]`, plotter units), where
    /// it starts and `IN` puts them (`None`: the interpreter's (0, 0) and (10000, 7500)).
    pub scaling_points: Option<[i64; 4]>,
}

impl SimConfig {
    /// A plotter with `buffer` bytes plotting `rate` bytes a second, by buffer query, fault-free.
    pub fn new(buffer: usize, rate: f64, model: &str) -> SimConfig {
        SimConfig {
            buffer,
            rate,
            model: model.into(),
            flow: Flow::BufferQuery,
            hard_clip: [0, 0, 10365, 7962],
            faults: Faults::default(),
            motors: None,
            sheet: Vec::new(),
            instructions: (model == "7475A").then_some(HP7475A_INSTRUCTIONS),
            scaling_points: None,
        }
    }
}

/// What the simulator saw.
#[derive(Clone, Debug, Default)]
pub struct SimReport {
    /// Every plot byte, in the order plotted.
    pub plotted: Vec<u8>,
    /// Whether the buffer ever overflowed.
    pub overflowed: bool,
    /// The largest buffer fill seen.
    pub max_fill: usize,
    /// Bytes received (plot data and device control).
    pub received: usize,
    /// Bytes lost in a power cycle (buffered but never plotted).
    pub lost: usize,
    /// Whether the cable was pulled.
    pub unplugged: bool,
    /// What arrived after the plotter went silent ([`Faults::silent_at`]).
    pub ignored: Vec<u8>,
    /// What its motors did (with [`SimConfig::motors`]).
    pub carriage: Carriage,
}

/// A simulated plotter on one end of a link.
pub struct Simulator {
    config: SimConfig,
}

const XON: u8 = 0x11;
const XOFF: u8 = 0x13;

/// The HP 7475A's instruction set (its Interfacing and Programming Manual): any other mnemonic
/// sets `OE` error 1, as the plotter does (the simulator still draws what its interpreter reads).
pub const HP7475A_INSTRUCTIONS: &[[u8; 2]] = &[
    *b"AA", *b"AR", *b"CA", *b"CI", *b"CP", *b"CS", *b"DC", *b"DF", *b"DI", *b"DP", *b"DR", *b"DT", *b"EA",
    *b"ER", *b"EW", *b"FT", *b"IM", *b"IN", *b"IP", *b"IW", *b"LB", *b"LT", *b"OA", *b"OC", *b"OD", *b"OE",
    *b"OF", *b"OH", *b"OI", *b"OO", *b"OP", *b"OS", *b"OW", *b"PA", *b"PD", *b"PR", *b"PS", *b"PT", *b"PU",
    *b"RA", *b"RO", *b"RR", *b"SA", *b"SC", *b"SI", *b"SL", *b"SM", *b"SP", *b"SR", *b"SS", *b"TL", *b"UC",
    *b"VS", *b"WG", *b"XT", *b"YT",
];

/// The 7475A's own scaling points P1 and P2 for a paper (`[p1x, p1y, p2x, p2y]`, plotter units,
/// by the profile's paper names `a4`, `a3`, `letter`, `b`), where `IN` and `IP;` put them.
pub fn hp7475a_scaling_points(paper: &str) -> Option<[i64; 4]> {
    match paper {
        "a4" => Some([603, 521, 10603, 7721]),
        "a3" => Some([170, 602, 15370, 10602]),
        "letter" => Some([250, 596, 10250, 7796]),
        "b" => Some([522, 259, 15722, 10259]),
        _ => None,
    }
}

/// What the plotter keeps for its output instructions beyond the interpreter's state: the HP-GL
/// error (`OE`), the status bits that reading clears (`OS`), the last digitized point (`OD`).
#[derive(Clone, Debug)]
struct Outputs {
    /// The HP-GL error number (0: none), cleared when `OE` reports it and by `IN`.
    error: u8,
    /// `OS` bit 3: set at power-on and by `IN`, cleared when `OS` reports it.
    initialized: bool,
    /// `OS` bit 1: P1 or P2 changed, cleared when `OP` reports them.
    p1p2_changed: bool,
    /// The last digitized point and its pen (`OD`); nothing is digitized without a front panel.
    digitized: Option<[i64; 3]>,
    /// P1 and P2 as the last instruction left them (to see a change).
    p1p2: (Point, Point),
}

/// Something the interpreter reported that the output instructions care about, in order.
#[derive(Clone, Copy, Debug)]
enum Note {
    Output([u8; 2]),
    Error(u8),
    End([u8; 2]),
}

impl Outputs {
    fn new(hp: &Interpreter) -> Outputs {
        Outputs { error: 0, initialized: true, p1p2_changed: false, digitized: None, p1p2: hp.state().p1p2 }
    }

    /// Takes one note; an output instruction's reply (without its terminator) goes to `reply`.
    fn note(&mut self, n: Note, st: &PlotterState, cfg: &SimConfig, reply: &mut Vec<u8>) {
        match n {
            Note::Error(e) => self.error = e,
            Note::End(mn) => {
                if cfg.instructions.is_some_and(|set| !set.contains(&mn)) {
                    self.error = crate::lang::hpgl::ERR_UNKNOWN;
                }
                if &mn == b"IN" {
                    self.initialized = true;
                    self.error = 0;
                }
                if &mn == b"IP" || st.p1p2 != self.p1p2 {
                    self.p1p2_changed = true;
                }
                self.p1p2 = st.p1p2;
            }
            Note::Output(mn) => {
                if let Some(text) = self.answer(mn, st, cfg) {
                    reply.extend_from_slice(text.as_bytes());
                    reply.push(b'\r');
                }
            }
        }
    }

    /// The reply to output instruction `mn`, in the 7475A manual's format (no terminator), and
    /// what reading it clears; `None` for one the simulator does not answer.
    fn answer(&mut self, mn: [u8; 2], st: &PlotterState, cfg: &SimConfig) -> Option<String> {
        let h = cfg.hard_clip;
        let int = |v: f64| steps_of(v);
        let pen = u8::from(st.down);
        Some(match &mn {
            b"OI" => cfg.model.clone(),
            b"OH" => format!("{},{},{},{}", h[0], h[1], h[2], h[3]),
            b"OA" => {
                // Where the pen is: the commanded point, held within the hard-clip limits.
                let (mut x, mut y) = (int(st.pos.x), int(st.pos.y));
                if st.rotation == 0 {
                    x = x.clamp(h[0].min(h[2]), h[0].max(h[2]));
                    y = y.clamp(h[1].min(h[3]), h[1].max(h[3]));
                }
                format!("{x},{y},{pen}")
            }
            b"OC" => {
                // In user units while scaling is on.
                let p = match st.scale {
                    Some((off, k)) if k.x != 0.0 && k.y != 0.0 => {
                        Point::new((st.pos.x - off.x) / k.x, (st.pos.y - off.y) / k.y)
                    }
                    _ => st.pos,
                };
                format!("{},{},{pen}", decimal(p.x), decimal(p.y))
            }
            b"OD" => {
                let [x, y, p] = self.digitized.take().unwrap_or([0, 0, 0]);
                format!("{x},{y},{p}")
            }
            b"OE" => std::mem::take(&mut self.error).to_string(),
            b"OF" => "40,40".to_string(),
            b"OO" => "0,1,0,0,1,0,0,0".to_string(),
            b"OP" => {
                self.p1p2_changed = false;
                let (p1, p2) = st.p1p2;
                format!("{},{},{},{}", int(p1.x), int(p1.y), int(p2.x), int(p2.y))
            }
            b"OS" => {
                let status = self.status(st);
                self.initialized = false;
                status.to_string()
            }
            b"OW" => {
                // The window in force, within the hard-clip limits (the limits without `IW`).
                let (lo, hi) = (h[0].min(h[2]), h[0].max(h[2]));
                let (blo, bhi) = (h[1].min(h[3]), h[1].max(h[3]));
                let w = match st.window {
                    Some((a, b)) => [
                        int(a.x.min(b.x)).clamp(lo, hi),
                        int(a.y.min(b.y)).clamp(blo, bhi),
                        int(a.x.max(b.x)).clamp(lo, hi),
                        int(a.y.max(b.y)).clamp(blo, bhi),
                    ],
                    None => [lo, blo, hi, bhi],
                };
                format!("{},{},{},{}", w[0], w[1], w[2], w[3])
            }
            _ => return None,
        })
    }

    /// `OS`'s status byte without reading it (nothing is cleared).
    fn status(&self, st: &PlotterState) -> u8 {
        u8::from(st.down)
            | u8::from(self.p1p2_changed) << 1
            | u8::from(self.digitized.is_some()) << 2
            | u8::from(self.initialized) << 3
            | 16
            | u8::from(self.error != 0) << 5
    }
}

/// A number as `OC` gives it: an integer when whole, else a decimal of at most four places.
fn decimal(v: f64) -> String {
    if !v.is_finite() {
        return "0".into();
    }
    let r = (v * 1e4).round() / 1e4;
    if r.fract() == 0.0 && r.abs() < 1e15 {
        return format!("{}", r as i64);
    }
    let s = format!("{r:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// What a received byte led to.
enum Taken {
    /// Go on with the next byte.
    Next,
    /// The cable came out: the link closes.
    Unplug,
    /// The power failed: the rest of what arrived is lost, the plotter is off a while.
    PowerCycle,
}

/// One run of the simulator: everything the plotter and its interface keep between turns of the
/// loop that reads the link, plots and answers.
struct Run<'c> {
    cfg: &'c SimConfig,
    rng: crate::rng::Rng,
    rep: SimReport,
    /// The plotter's buffer.
    buf: VecDeque<u8>,
    /// The RS-232 error `ESC.E` reports (0 none, 15 framing, 16 overflow).
    io_error: u32,
    control: DeviceControl,
    /// What the plotter makes of what it has taken off its buffer (the sheet so far first).
    hp: Interpreter,
    outputs: Outputs,
    /// Bytes the plotter may take off its buffer now.
    credit: f64,
    last: Instant,
    stalled_until: Option<Instant>,
    quiet_since: Instant,
    xoff_sent: bool,
    xoff_threshold: usize,
    block: usize,
    enq_pending: bool,
    /// Xon/Xoff and ENQ/ACK answer only once configured (ESC.I, ESC.N, ESC.H); a power cycle
    /// forgets it, as a real plotter does.
    handshake: bool,
    error_done: bool,
    power_done: bool,
    storms: Vec<usize>,
    stalls: Vec<usize>,
    replies_made: u64,
    silent: bool,
    wedged: bool,
    moving_until: Option<Instant>,
    /// With motors, the line is modelled as a real one is: bytes reach the plotter at `rate`
    /// while it draws (`wire` holds what is still on its way), it takes them off its buffer as
    /// fast as it parses, and each move starts when the one before ends on the carriage's own
    /// clock (`clock`) — or when its bytes arrive, if later (`arrived`: when each buffered byte
    /// came in) — not when the loop next looks.
    wire: VecDeque<u8>,
    wire_credit: f64,
    wire_last: Instant,
    arrived: VecDeque<Instant>,
    clock: Option<Instant>,
    /// What the plotter sends at the end of this turn, in order.
    replies: Vec<u8>,
    /// What the interpreter reported while taking one byte.
    notes: Vec<Note>,
}

impl<'c> Run<'c> {
    fn new(cfg: &'c SimConfig) -> Run<'c> {
        let f = &cfg.faults;
        let mut rep = SimReport { plotted: cfg.sheet.clone(), ..SimReport::default() };
        let mut hp = match cfg.scaling_points {
            Some([a, b, c, d]) => Interpreter::with_scaling_points(
                Point::new(a as f64, b as f64),
                Point::new(c as f64, d as f64),
            ),
            None => Interpreter::new(),
        };
        // What the plotter makes of the sheet so far.
        for &b in &rep.plotted {
            hp.feed(b, &mut |_| {});
        }
        let at = hp.state().pos;
        rep.carriage.position = [steps_of(at.x), steps_of(at.y)];
        let outputs = Outputs::new(&hp);
        let now = Instant::now();
        Run {
            cfg,
            rng: crate::rng::Rng(f.seed ^ 0xC0FF_EE00),
            rep,
            buf: VecDeque::with_capacity(cfg.buffer),
            io_error: 0,
            control: DeviceControl::new(),
            hp,
            outputs,
            credit: 0.0,
            last: now,
            stalled_until: None,
            quiet_since: now,
            xoff_sent: false,
            xoff_threshold: 81,
            block: 80,
            enq_pending: false,
            handshake: false,
            error_done: false,
            power_done: false,
            storms: f.storm_at.clone(),
            stalls: f.stall_at.clone(),
            replies_made: 0,
            silent: false,
            wedged: false,
            moving_until: None,
            wire: VecDeque::new(),
            wire_credit: 0.0,
            wire_last: now,
            arrived: VecDeque::new(),
            clock: None,
            replies: Vec::new(),
            notes: Vec::new(),
        }
    }

    fn motors(&self) -> bool {
        self.cfg.motors.is_some()
    }

    /// Whether this reply (or XON, or ACK) is to be corrupted or lost.
    fn corrupt(&mut self) -> bool {
        self.replies_made += 1;
        let every = self.cfg.faults.corrupt_every;
        every > 0 && (self.rng.next_f64() * every as f64) < 1.0
    }

    /// How many bytes to read from the link now.
    fn want(&self, room: usize) -> usize {
        let cfg = self.cfg;
        let free = (cfg.buffer - self.buf.len()).saturating_sub(self.wire.len());
        // Hardware flow: CTS is low while the buffer is full, so nothing arrives.
        let want = if cfg.flow == Flow::Hardware { free.min(room) } else { room };
        // On the wire, at most what the line carries in a second or two.
        if self.motors() {
            want.min(((2.0 * cfg.rate.max(64.0)) as usize).saturating_sub(self.wire.len()))
        } else {
            want
        }
    }

    /// The bytes read this turn that reach the plotter now (with motors, what the line has
    /// carried so far of what is on its way).
    fn arriving(&mut self, read: &[u8], out: &mut Vec<u8>) {
        out.clear();
        if !self.motors() {
            out.extend_from_slice(read);
            return;
        }
        self.wire.extend(read);
        let now = Instant::now();
        self.wire_credit += now.duration_since(self.wire_last).as_secs_f64() * self.cfg.rate;
        self.wire_last = now;
        let k = (self.wire_credit.max(0.0) as usize).min(self.wire.len());
        self.wire_credit -= k as f64;
        if self.wire.is_empty() {
            self.wire_credit = self.wire_credit.min(1.0);
        }
        out.extend(self.wire.drain(..k));
    }

    /// Takes one byte off the line: the interface's faults, device control, the buffer.
    fn receive(&mut self, b: u8) -> Taken {
        let f = &self.cfg.faults;
        self.rep.received += 1;
        let at = self.rep.received;
        if self.silent || f.silent_at.is_some_and(|s| at >= s) {
            self.silent = true;
            self.rep.ignored.push(b);
            return Taken::Next;
        }
        if f.wedged_at.is_some_and(|w| at >= w) {
            self.wedged = true;
        }
        if f.unplug_at.is_some_and(|u| at >= u) {
            return Taken::Unplug;
        }
        if !self.power_done && f.power_cycle_at.is_some_and(|p| at >= p) {
            self.power_done = true;
            self.rep.lost += self.buf.len();
            self.buf.clear();
            cut_off(&mut self.hp, &mut self.rep.plotted);
            self.io_error = 0;
            self.outputs = Outputs::new(&self.hp);
            self.control.reset();
            self.handshake = false;
            self.xoff_sent = false;
            self.enq_pending = false;
            self.moving_until = None;
            return Taken::PowerCycle;
        }
        if !self.error_done && f.error_at.is_some_and(|e| at >= e) {
            self.error_done = true;
            self.io_error = 15;
        }
        if let Some(k) = self.stalls.iter().position(|&s| at >= s) {
            self.stalls.remove(k);
            self.stalled_until = Some(Instant::now() + Duration::from_millis(f.stall_ms));
        }
        if let Some(k) = self.storms.iter().position(|&s| at >= s) {
            self.storms.remove(k);
            if self.cfg.flow == Flow::XonXoff {
                for _ in 0..10 {
                    self.replies.extend_from_slice(&[XOFF, XON]);
                }
                if self.xoff_sent {
                    self.replies.push(XOFF);
                }
            }
        }
        match self.control.feed(b) {
            Control::Pass => {}
            Control::Pending => return Taken::Next,
            Control::Complete(cmd, params) => {
                self.device_control(cmd, &params);
                return Taken::Next;
            }
        }
        if b == 0x05 && self.cfg.flow == Flow::EnqAck && self.handshake {
            self.enq_pending = true;
            return Taken::Next;
        }
        if self.buf.len() >= self.cfg.buffer {
            self.rep.overflowed = true;
            self.io_error = 16;
            return Taken::Next;
        }
        self.buf.push_back(b);
        if self.motors() {
            self.arrived.push_back(Instant::now());
        }
        self.rep.max_fill = self.rep.max_fill.max(self.buf.len());
        Taken::Next
    }

    /// A device-control instruction, carried out (and answered) as it arrives.
    fn device_control(&mut self, cmd: u8, params: &[u8]) {
        let cfg = self.cfg;
        let reply = match cmd {
            b'A' => Some(format!("{},0", cfg.model)),
            b'B' => Some((cfg.buffer - self.buf.len()).to_string()),
            b'L' => Some(cfg.buffer.to_string()),
            b'E' => Some(std::mem::take(&mut self.io_error).to_string()),
            b'O' => {
                let stalled = self.stalled_until.is_some_and(|t| Instant::now() < t);
                Some((if self.buf.is_empty() { 8 } else { 0 } + if stalled { 16 } else { 0 }).to_string())
            }
            b'K' => {
                self.buf.clear();
                self.arrived.clear();
                cut_off(&mut self.hp, &mut self.rep.plotted);
                None
            }
            _ => None,
        };
        if let Some(v) = reply {
            let mut v = v.into_bytes();
            if self.corrupt() && !v.is_empty() {
                v[0] = b'#';
            }
            v.push(b'\r');
            self.replies.extend_from_slice(&v);
        }
        if matches!(cmd, b'I' | b'H' | b'N' | b'@') {
            self.handshake = true;
        }
        let first = crate::lang::hpgl::control_params(params).first().copied().flatten();
        match (cmd, first.and_then(|t| usize::try_from(t).ok())) {
            (b'I', Some(t)) => self.xoff_threshold = t,
            (b'H', Some(t)) => self.block = t,
            _ => {}
        }
    }

    /// Plots: takes bytes off the buffer at the rate (with motors, one move at a time, each
    /// carried out on the wall clock), answering each output instruction as it is reached.
    fn plot(&mut self) {
        let cfg = self.cfg;
        let now = Instant::now();
        if self.stalled_until.is_some_and(|t| now >= t) {
            self.stalled_until = None;
        }
        if self.moving_until.is_some_and(|t| now >= t) {
            self.moving_until = None;
        }
        let stalled =
            self.stalled_until.is_some() || self.moving_until.is_some() || self.silent || self.wedged;
        self.credit += if stalled {
            0.0
        } else if self.motors() {
            // Parsing takes no time next to the motion and the line.
            f64::INFINITY
        } else if cfg.rate > 0.0 {
            now.duration_since(self.last).as_secs_f64() * cfg.rate
        } else {
            f64::INFINITY
        };
        self.last = now;
        while self.credit >= 1.0 {
            let Some(b) = self.buf.pop_front() else { break };
            let came = self.arrived.pop_front();
            self.credit -= 1.0;
            self.rep.plotted.push(b);
            let mut secs = 0.0;
            let carriage = &mut self.rep.carriage;
            let notes = &mut self.notes;
            self.hp.feed(b, &mut |e| match e {
                Event::Output(mn) => notes.push(Note::Output(mn)),
                Event::Error(n) => notes.push(Note::Error(n)),
                Event::End { mnemonic, .. } => notes.push(Note::End(mnemonic)),
                e => {
                    if let Some(m) = &cfg.motors {
                        secs += carriage.execute(&e, m);
                    }
                }
            });
            for n in self.notes.drain(..) {
                self.outputs.note(n, self.hp.state(), cfg, &mut self.replies);
            }
            if let Some(m) = cfg.motors.as_ref().filter(|_| secs > 0.0) {
                // Carry the move out before taking anything more: from the end of the one
                // before, or from when its last byte came, whichever is later.
                let wall = (secs / m.speedup.max(1e-6)).min(3600.0);
                let start = match (self.clock, came) {
                    (Some(c), Some(a)) => c.max(a),
                    (Some(c), None) => c,
                    (None, a) => a.unwrap_or(now),
                };
                let end = start + Duration::from_secs_f64(wall);
                self.clock = Some(end);
                self.moving_until = Some(end);
                self.credit = 0.0;
                break;
            }
        }
        if self.credit.is_infinite() || self.buf.is_empty() {
            self.credit = self.credit.min(cfg.rate.max(1.0));
        }
    }

    /// The flow control's own signals (XOFF, XON, ACK) after this turn's plotting.
    fn flow(&mut self) {
        let cfg = self.cfg;
        let free = cfg.buffer - self.buf.len();
        match cfg.flow {
            _ if self.silent => {}
            Flow::XonXoff if self.handshake => {
                if !self.xoff_sent && free < self.xoff_threshold {
                    self.replies.push(XOFF);
                    self.xoff_sent = true;
                } else if self.xoff_sent && free >= (2 * self.xoff_threshold).min(cfg.buffer) {
                    self.xoff_sent = false;
                    // A lost XON: the host must find out by itself.
                    if !self.corrupt() {
                        self.replies.push(XON);
                    }
                }
            }
            Flow::EnqAck if self.enq_pending && free >= self.block => {
                self.enq_pending = false;
                if !self.corrupt() {
                    self.replies.push(0x06);
                }
            }
            _ => {}
        }
    }

    /// Sends this turn's replies (after the injected delay); false when the link failed.
    fn send(&mut self, port: &mut impl Write) -> bool {
        if self.replies.is_empty() {
            return true;
        }
        let delay = self.cfg.faults.reply_delay_ms;
        if delay > 0 {
            let ms = (self.rng.next_f64() * delay as f64) as u64;
            std::thread::sleep(Duration::from_millis(ms));
        }
        let ok = port.write_all(&self.replies).and_then(|_| port.flush()).is_ok();
        self.replies.clear();
        ok
    }

    /// Whether the plotter has nothing left to do.
    fn idle(&self) -> bool {
        self.buf.is_empty() && self.wire.is_empty() && self.moving_until.is_none()
            || self.silent
            || self.wedged
    }

    fn serve(mut self, port: &mut (impl Read + Write), stop: impl Fn() -> bool) -> SimReport {
        let mut inbuf = [0u8; 4096];
        let mut incoming: Vec<u8> = Vec::new();
        loop {
            let want = self.want(inbuf.len());
            let n = if want == 0 {
                std::thread::sleep(Duration::from_millis(1));
                0
            } else {
                match read_some(port, &mut inbuf[..want]) {
                    Some(n) => n,
                    None => {
                        // The link is gone; a plotter goes on plotting what it has (unless hung).
                        if !self.silent && !self.wedged {
                            self.rep.plotted.extend(self.buf.drain(..));
                        }
                        break;
                    }
                }
            };
            self.arriving(&inbuf[..n], &mut incoming);
            let mut unplug = false;
            for &b in &incoming {
                match self.receive(b) {
                    Taken::Next => {}
                    Taken::Unplug => {
                        unplug = true;
                        break;
                    }
                    Taken::PowerCycle => {
                        power_off(port, self.cfg.faults.off_ms);
                        self.last = Instant::now();
                        break;
                    }
                }
            }
            if unplug {
                // The plotter goes on plotting what it has; the host sees the link close.
                self.rep.unplugged = true;
                self.rep.plotted.extend(self.buf.drain(..));
                break;
            }
            self.plot();
            if self.silent {
                self.replies.clear();
            }
            self.flow();
            if !self.send(port) {
                break;
            }
            // Stop once told to, the buffer is empty and the link has been quiet for a while: bytes
            // the host wrote last (the pen lift after a Ctrl-C) may reach the pseudo-terminal's
            // other end a moment after the host's write returned, on a busy machine.
            if n > 0 {
                self.quiet_since = Instant::now();
            }
            if self.idle() && stop() && self.quiet_since.elapsed() >= QUIET_BEFORE_STOP {
                break;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        self.rep.carriage.finish();
        self.rep
    }
}

impl Simulator {
    /// A simulator with `config`.
    pub fn new(config: SimConfig) -> Simulator {
        Simulator { config }
    }

    /// Serves `port` until `stop()` returns true, the buffer is empty and nothing has arrived for
    /// [`QUIET_BEFORE_STOP`], or the link closes (or the simulated cable is pulled).
    pub fn run(&self, port: &mut (impl Read + Write), stop: impl Fn() -> bool) -> SimReport {
        Run::new(&self.config).serve(port, stop)
    }
}

/// Forgets an instruction cut off in mid-parameters, as a plotter does on `ESC.K` or at power-on:
/// of the plotted bytes only what the interpreter carried out stays (the pairs of a coordinate list
/// already complete), followed by a `;`.
fn cut_off(hp: &mut Interpreter, plotted: &mut Vec<u8>) {
    let keep = hp.abort();
    plotted.truncate(keep);
    plotted.push(b';');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oc_numbers_are_integers_when_whole_else_short_decimals() {
        for (v, want) in
            [(0.0, "0"), (100.0, "100"), (-3.0, "-3"), (12.5, "12.5"), (1.0 / 3.0, "0.3333"), (-0.00001, "0")]
        {
            assert_eq!(decimal(v), want, "{v}");
        }
        assert_eq!(decimal(f64::NAN), "0");
    }

    /// The status byte's bits, and what reading each output clears.
    #[test]
    fn outputs_keep_the_status_bits_until_read() {
        let cfg = SimConfig::new(1024, 0.0, "7475A");
        let mut hp = Interpreter::new();
        let mut o = Outputs::new(&hp);
        let ask = |o: &mut Outputs, hp: &mut Interpreter, data: &[u8]| {
            let mut notes = Vec::new();
            hp.run(data, &mut |e| match e {
                Event::Output(mn) => notes.push(Note::Output(mn)),
                Event::Error(n) => notes.push(Note::Error(n)),
                Event::End { mnemonic, .. } => notes.push(Note::End(mnemonic)),
                _ => {}
            });
            let mut reply = Vec::new();
            for n in notes {
                o.note(n, hp.state(), &cfg, &mut reply);
            }
            String::from_utf8(reply).unwrap()
        };
        assert_eq!(o.status(hp.state()), 24);
        assert_eq!(ask(&mut o, &mut hp, b"OS;OS;"), "24\r16\r");
        // PE is not a 7475A instruction; IP changes P1/P2; PD puts the pen down.
        assert_eq!(ask(&mut o, &mut hp, b"PE;IP0,0,1,1;PD;OS;OE;OP;OS;"), "51\r1\r0,0,1,1\r17\r");
        assert_eq!(ask(&mut o, &mut hp, b"PU;IN;OS;"), "26\r");
    }

    #[test]
    fn a_cut_off_instruction_keeps_only_what_the_plotter_carried_out() {
        let cases: [(&[u8], &[u8]); 5] = [
            (b"PU1,2;PD1,2,3,4", b"PU1,2;PD1,2;"),
            (b"PD1,2,3,4P", b"PD1,2,3,4;"),
            (b"PD1,2,3,4;", b"PD1,2,3,4;;"),
            (b"PD1,2,3", b"PD1,2;"),
            (b"SP1;PD", b"SP1;;"),
        ];
        for (before, after) in cases {
            let mut hp = Interpreter::new();
            for &b in before {
                hp.feed(b, &mut |_| {});
            }
            let mut v = before.to_vec();
            cut_off(&mut hp, &mut v);
            assert_eq!(v, after, "{}", String::from_utf8_lossy(before));
            // The stream goes on where the interpreter thinks it does.
            assert_eq!(hp.offset(), v.len());
        }
    }
}
