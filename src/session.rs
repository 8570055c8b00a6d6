//! A plot session: everything `penplot plot` does between reading the drawing and the last byte,
//! as a library a program can drive.
//!
//! [`plot`] opens the link — a serial port, or a simulated device of the profile's kind on the other
//! end of a real pseudo-terminal — builds the job in the device's language ([`PlotJob`]), checks
//! where its checkpoint goes, continues from the checkpoint when resuming, streams the job with the
//! profile's flow control while an [`Observer`] shows progress (the stroke being drawn, the time
//! left) and may cancel, keeps the checkpoint up to date as the device confirms, and on a simulator
//! records what the device drew on its sheet. [`serve`] is the other side alone: a simulated device
//! on a pseudo-terminal for other programs to plot to.
//!
//! Pseudo-terminals are a Unix facility: the simulator parts are built on Unix only; plotting to a
//! serial port works everywhere `serialport` does.

use crate::device::{Checkpoint, Flow, Monitor, PlotJob, ReadWrite};
use crate::error::{Error, ErrorKind, Result};
use crate::geom::{Drawing, PageSize, Point, Polyline};
use crate::job::{self, Options};
use crate::profile::PlotterMap;
use crate::profile::{Language, Origin, Profile};
use std::time::{Duration, Instant};

/// Where a plot goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// A serial port (`/dev/ttyUSB0`, `COM3`).
    Port(String),
    /// A simulated device on a pseudo-terminal; what it draws is written to this SVG file (and
    /// the bytes it took to `FILE.sheet`, which a resumed plot adds to).
    Simulator {
        /// The SVG of the simulated sheet.
        sheet: String,
        /// How many times faster than the real line the simulated link runs.
        speed: f64,
    },
}

/// What to plot and how.
#[derive(Clone, Debug)]
pub struct PlotRequest {
    /// The input's name (for the checkpoint and messages).
    pub input: String,
    /// The drawing, on its page.
    pub drawing: Drawing,
    /// The device.
    pub profile: Profile,
    /// The paper's name in the profile.
    pub paper: String,
    /// Writer options (`--pe-base32`, arcs…).
    pub options: Options,
    /// The link.
    pub target: Target,
    /// The line speed (default: the profile's).
    pub baud: Option<u32>,
    /// The flow control (default: the profile's).
    pub flow: Option<Flow>,
    /// The checkpoint file (default: the input's file name + `.checkpoint`).
    pub checkpoint: Option<String>,
    /// Continue from the checkpoint.
    pub resume: bool,
}

/// Where a plot is, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Bytes sent of this stream.
    pub sent: usize,
    /// Bytes in this stream.
    pub total: usize,
    /// The stroke being drawn (strokes of the whole job begun by what was sent; a resumed plot
    /// counts those before its resume point too).
    pub stroke: usize,
    /// Strokes in the whole job.
    pub strokes: usize,
    /// Seconds left, estimated ([`crate::ops::eta::TimeLeft`]).
    pub time_left_s: f64,
    /// Strokes the device has begun to draw: by what an HP-GL plotter took off its buffer, else
    /// by what was sent less a full buffer (at most [`Progress::stroke`]).
    pub drawn: usize,
}

/// What a session tells the program running it, and asks it.
pub trait Observer {
    /// Whether the user asked to stop: the device is stopped safely, the pen lifted, and the plot
    /// ends with [`ErrorKind::Interrupted`] and its checkpoint kept.
    fn cancelled(&self) -> bool {
        false
    }
    /// Where the plot is.
    fn progress(&mut self, _progress: &Progress) {}
    /// Something the user should know now (a resume, a warning).
    fn note(&mut self, _message: &str) {}
    /// Whether the plot should hold for now (a pause): no more is sent while it does (Grbl is
    /// also feed-held), and it goes on once this is false again.
    fn hold(&self) -> bool {
        false
    }
    /// The plot has paused for a pen change (pen up, carriage parked): return once `pen` is
    /// loaded, or `false` to stop there. By default it goes on at once.
    fn pen_change(&mut self, _pen: u32) -> bool {
        true
    }
}

/// How a plot ended well.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotOutcome {
    /// What was sent (`5120 bytes (12 buffer queries, 0 pauses)`, `840 lines`).
    pub summary: String,
    /// The port's name (the pseudo-terminal's for a simulator).
    pub port: String,
    /// Strokes on the simulated sheet, all runs of the job together.
    pub sheet_strokes: Option<usize>,
}

/// Plots `req`, telling `obs` how it goes. See the [module documentation](self).
///
/// Errors carry the port's name; a stopped or failed plot names its checkpoint, and an interrupted
/// one says that `--resume` continues it.
pub fn plot(req: PlotRequest, obs: &mut dyn Observer) -> Result<PlotOutcome> {
    let PlotRequest { input, drawing, mut profile, paper, options, target, baud, flow, checkpoint, resume } =
        req;
    let flow = match flow {
        Some(f) => f,
        None => profile.serial.flow,
    };
    let gcode = profile.language == Language::Gcode;
    let ebb = profile.language == Language::Ebb;
    if ebb != (flow == Flow::Ebb) {
        return Err(Error::usage(format!(
            "--flow {} does not fit {}: EBB devices (AxiDraw) take `ebb`, and only they do",
            flow.name(),
            profile.name
        )));
    }
    if !ebb && gcode != matches!(flow, Flow::Grbl | Flow::Marlin) {
        return Err(Error::usage(format!(
            "--flow {} does not fit {} ({}): HP-GL plotters take buffer-query, xonxoff, hardware or enq-ack; G-code controllers grbl or marlin",
            flow.name(),
            profile.name,
            if gcode { "G-code" } else { "HP-GL" }
        )));
    }
    let baud = baud.unwrap_or(profile.serial.baud);
    let speed = match &target {
        Target::Simulator { speed, .. } => speed.max(0.01),
        Target::Port(_) => 1.0,
    };
    let line_rate = baud as f64 / 10.0 * speed;
    let cp_path = checkpoint.unwrap_or_else(|| default_checkpoint(&input));
    check_writable(&cp_path)?;
    if let Target::Simulator { sheet, .. } = &target {
        for out in [sheet.clone(), format!("{sheet}.sheet")] {
            crate::output::check_target(&out).map_err(|e| e.context("--simulate"))?;
        }
    }
    // Two plots never share a checkpoint: the second is refused while the first holds it.
    let _lock = CheckpointLock::take(&cp_path)?;
    // The paper is the profile's (a request built by a program may name any).
    profile.paper(Some(&paper))?;
    // An EBB job is planned before the port opens: a drawing beyond the travel never reaches it.
    let ebb_job = if ebb {
        let j =
            job::to_ebb_for(&drawing, &profile, &Options { paper: Some(paper.clone()), ..options.clone() })?;
        j.warnings.iter().for_each(|w| obs.note(&format!("warning: {w}")));
        Some(j)
    } else {
        None
    };

    let (mut port, device, port_name) = open(&target, &profile, &paper, flow, baud, line_rate)?;
    // Drum plotters report the sheet actually loaded.
    if profile.origin == Origin::Center && !gcode && !ebb {
        if let Err(e) = crate::device::query_hard_clip(&mut *port, Duration::from_secs(3))
            .and_then(|(x, y)| profile.set_hard_clip(&paper, x, y))
        {
            // A simulated device that stopped on its own says why better than the link does.
            if let Some(Err(why)) = device.map(SimulatedDevice::finish) {
                return Err(why);
            }
            return Err(e.context(&port_name));
        }
    }
    let (job, total_s) =
        if let (Some(j), Some(limits)) = (&ebb_job, crate::motion::ebb::EbbLimits::of(&profile)) {
            (PlotJob::ebb(&j.text, limits), j.seconds)
        } else if gcode {
            let (code, w) = job::to_gcode(&drawing, &options)?;
            w.iter().for_each(|w| obs.note(&format!("warning: {w}")));
            let t = job::plot_time(&drawing, &code, &profile);
            (PlotJob::gcode(&String::from_utf8_lossy(&code), profile.gcode.as_ref()), t)
        } else {
            let (data, w) = job::to_hpgl_for(&drawing, &profile, &options)?;
            w.iter().for_each(|w| obs.note(&format!("warning: {w}")));
            // Instructions fit an ENQ/ACK block (≤ 256 bytes) whatever the flow, so a checkpoint fits
            // the job under any flow.
            let max = 256.min(profile.serial.buffer.saturating_sub(profile.serial.reserve).max(16));
            let t = job::plot_time(&drawing, &data, &profile);
            (PlotJob::hpgl(&data, max), t)
        };
    let start = if resume {
        let c = Checkpoint::load(&cp_path, &job)?;
        obs.note(&format!(
            "resuming {input} from unit {} of {} (what the plotter had confirmed)",
            c.confirmed, c.units
        ));
        c.confirmed
    } else {
        if std::path::Path::new(&cp_path).exists() {
            obs.note(&format!(
                "warning: {cp_path} holds an interrupted plot; this plot starts afresh (use --resume to continue it, or --checkpoint to keep this plot's elsewhere)"
            ));
        }
        0
    };
    let (units, preamble) = job.from_unit(start);
    let (ends, before) = stream_ends(&job, &units, preamble, start);
    let mut mon = SessionMonitor {
        obs,
        eta: crate::ops::eta::TimeLeft {
            // A simulated HP-GL plotter moves its motors, `speed` times faster than the plotter.
            motion_s: total_s * (1.0 - start as f64 / job.units.len().max(1) as f64) / speed,
            total_bytes: 0,
            byte_rate: line_rate,
            // Every simulated device moves its motors (the simulated Grbl on Grbl's own planner).
            link_only: false,
            start_bytes: 0,
            // What the device holds ahead of the pen: an HP-GL buffer less its reserve, Grbl's
            // receive buffer (its planner is not counted: lines, not bytes).
            buffered: profile.serial.buffer.saturating_sub(profile.serial.reserve),
            motion_by_byte: if gcode {
                Vec::new()
            } else {
                let left = total_s * (1.0 - start as f64 / job.units.len().max(1) as f64) / speed;
                crate::device::hpgl::pace::Timeline::new(&units, &crate::device::Pace::of(&profile))
                    .by_byte(left)
            },
        },
        began: Instant::now(),
        strokes: ends.last().map_or(0, |e| e.1),
        ends,
        before,
        checkpoint: Checkpoint {
            input: input.clone(),
            device: profile.name.clone(),
            fingerprint: job.fingerprint(),
            units: job.units.len(),
            confirmed: start,
        },
        path: cp_path.clone(),
        saved: Instant::now(),
        start,
        sent: 0,
        total: 0,
        plotted: None,
    };
    // A one-pen machine pauses for each pen (a carousel changes its own).
    let pen_changes = match &ebb_job {
        Some(j) => j.pen_changes.clone(),
        None if gcode && profile.pens <= 1 => job.pen_changes.clone(),
        None => Vec::new(),
    };
    let result =
        stream(&mut *port, &units, preamble, start, flow, &profile, line_rate, &pen_changes, &mut mon);
    let drawn = device.map(SimulatedDevice::finish).transpose()?;
    drop(port);
    let mut sheet_strokes = None;
    if let (Target::Simulator { sheet, .. }, Some(drawn)) = (&target, drawn) {
        if drawn.overflowed {
            mon.obs.note("warning: the simulated device's buffer OVERFLOWED");
        }
        if let Some(n) = &drawn.note {
            mon.obs.note(n);
        }
        let sheet_file = format!("{sheet}.sheet");
        let mut all = if resume && std::path::Path::new(&sheet_file).exists() {
            crate::input::file::read_own_file(
                sheet_file.as_ref(),
                &sheet_file,
                crate::input::file::MAX_INPUT_BYTES,
            )?
        } else {
            Vec::new()
        };
        all.extend_from_slice(&drawn.bytes);
        crate::output::write_atomic(&sheet_file, &all)?;
        let map = PlotterMap::new(&profile, profile.paper(Some(&paper))?, drawing.page);
        let d = drawn_sheet(&profile, &map, drawing.page, &all);
        crate::output::write_atomic(sheet, crate::output::write_svg(&d, false).as_bytes())?;
        sheet_strokes = Some(d.path_count());
    }
    match result {
        Ok(summary) => {
            // The job is done: its checkpoint goes (one left by a different job stays).
            if Checkpoint::load(&cp_path, &job).is_ok() {
                let _ = std::fs::remove_file(&cp_path);
            }
            Ok(PlotOutcome { summary, port: port_name, sheet_strokes })
        }
        Err(e) => {
            mon.save();
            let hint = if mon.checkpoint.confirmed > start || start > 0 {
                format!(
                    " [{} of {} units confirmed, kept in {cp_path}]",
                    mon.checkpoint.confirmed,
                    job.units.len()
                )
            } else {
                String::new()
            };
            let mut e = e.context(&port_name);
            if hint.is_empty() {
                // Nothing was confirmed, so no checkpoint is kept: a resume would find none.
                e.message = e
                    .message
                    .replace("plot again with --resume", "plot again")
                    .replace(
                        "plot again (it homes the machine with $H where homing is on, else unlocks it with $X)",
                        "home it with $H (or unlock it with $X), then plot again",
                    )
                    .replace("`--resume` unlocks it", "`$X` unlocks it");
                if e.kind == ErrorKind::Interrupted {
                    e.message.push_str(
                        ": the pen is up; nothing was confirmed drawn, so plot again from the start",
                    );
                }
            } else if e.kind == ErrorKind::Interrupted {
                e.message = format!("{}: the pen is up; `--resume` continues{hint}", e.message);
            } else {
                e.message.push_str(&hint);
            }
            Err(e)
        }
    }
}

/// Streams `units` with the protocol of `flow`; a one-line summary of what was sent.
#[allow(clippy::too_many_arguments)]
fn stream(
    port: &mut dyn ReadWrite,
    units: &[Vec<u8>],
    preamble: usize,
    start: usize,
    flow: Flow,
    profile: &Profile,
    line_rate: f64,
    pen_changes: &[(usize, u32)],
    mon: &mut SessionMonitor<'_>,
) -> Result<String> {
    let setup = crate::device::StreamSetup { profile, line_rate, pen_changes };
    let r = crate::device::protocol(flow).stream(port, units, preamble, start, &setup, mon)?;
    r.notes.iter().for_each(|n| mon.obs.note(n));
    Ok(r.summary)
}

/// The checkpoint is what makes an interrupted plot resumable: checked before the pen moves, that
/// its folder exists and takes files, rather than claimed later to be kept.
/// The default checkpoint of `input`: its file name and a digest of its full path, in the current
/// folder — so plots of `d1/job.hpgl` and `d2/job.hpgl` from one folder keep checkpoints apart.
///
/// ```
/// let a = penplot::session::default_checkpoint("d1/job.hpgl");
/// assert!(a.starts_with("job.hpgl-") && a.ends_with(".checkpoint"), "{a}");
/// assert_ne!(a, penplot::session::default_checkpoint("d2/job.hpgl"));
/// assert_eq!(a, penplot::session::default_checkpoint("d1/job.hpgl"));
/// ```
pub fn default_checkpoint(input: &str) -> String {
    let path = std::path::Path::new(input);
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("plot");
    // The full path where it exists (the same file by any relative name), else as given.
    let full =
        std::fs::canonicalize(path).map(|p| p.display().to_string()).unwrap_or_else(|_| input.to_string());
    // FNV-1a: stable across runs and platforms, unlike std's randomly keyed hasher.
    let digest =
        full.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3));
    format!("{name}-{:08x}.checkpoint", digest >> 32)
}

/// An exclusive lock on a checkpoint for the length of a plot (`CHECKPOINT.lock`, an advisory
/// lock the system releases if the process dies), removed when the plot ends.
struct CheckpointLock {
    path: std::path::PathBuf,
    _file: std::fs::File,
}

impl CheckpointLock {
    fn take(cp_path: &str) -> Result<CheckpointLock> {
        let path = std::path::PathBuf::from(format!("{cp_path}.lock"));
        if crate::output::check_target(cp_path)? == crate::output::Target::Null {
            // No checkpoint is kept, so there is nothing to share.
            let file = std::fs::File::open(cp_path).map_err(|e| Error::io(cp_path, &e))?;
            return Ok(CheckpointLock { path: std::path::PathBuf::new(), _file: file });
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(|e| Error::io(&path.display().to_string(), &e))?;
        match file.try_lock() {
            Ok(()) => Ok(CheckpointLock { path, _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => Err(Error::usage(format!(
                "--checkpoint {cp_path}: another penplot plot is using it; wait for it, or give this plot another --checkpoint"
            ))),
            Err(std::fs::TryLockError::Error(e)) => Err(Error::io(&path.display().to_string(), &e)),
        }
    }
}

impl Drop for CheckpointLock {
    fn drop(&mut self) {
        if !self.path.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

fn check_writable(cp_path: &str) -> Result<()> {
    crate::output::check_target(cp_path).map_err(|e| e.context("--checkpoint"))?;
    if crate::output::check_target(cp_path)? == crate::output::Target::Null {
        return Ok(());
    }
    let dir = match std::path::Path::new(cp_path).parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => std::path::Path::new("."),
    };
    tempfile::NamedTempFile::new_in(dir).map(drop).map_err(|e| {
        Error::usage(format!(
            "--checkpoint {cp_path}: cannot write in {}: {e}; give a folder that exists and is writable",
            dir.display()
        ))
    })
}

/// Where each unit of a stream (`units`, the job from unit `start` after `preamble` units of
/// resume preamble) ends in bytes, with the strokes of the whole job begun up to it. Counted in
/// the whole job, so that a resumed plot's progress — and the viewer's page — counts the strokes
/// drawn before it; the preamble begins none of its own (a stroke it lowers the pen on again was
/// begun before the resume point).
/// Also returns the strokes begun before the resume point.
fn stream_ends(
    job: &PlotJob,
    units: &[Vec<u8>],
    preamble: usize,
    start: usize,
) -> (Vec<(usize, usize)>, usize) {
    let whole = job.strokes_begun(&job.units);
    let before = start.checked_sub(1).and_then(|k| whole.get(k)).copied().unwrap_or(0);
    let mut at = 0usize;
    let ends = units
        .iter()
        .enumerate()
        .map(|(p, u)| {
            at += u.len();
            let begun = if p < preamble {
                before
            } else {
                whole.get(start + p - preamble).copied().unwrap_or(before)
            };
            (at, begun)
        })
        .collect();
    (ends, before)
}

/// Turns the streamers' [`Monitor`] calls into the session's [`Observer`] calls, and keeps the
/// checkpoint (at most every 0.5 s, and when the plot stops).
struct SessionMonitor<'a> {
    obs: &'a mut dyn Observer,
    eta: crate::ops::eta::TimeLeft,
    began: Instant,
    /// Byte offset where each unit of the stream ends, and the strokes begun up to it.
    ends: Vec<(usize, usize)>,
    strokes: usize,
    /// Strokes begun before the resume point (drawn before this stream).
    before: usize,
    checkpoint: Checkpoint,
    path: String,
    saved: Instant,
    start: usize,
    /// The last progress: bytes sent, of the total; and what the device said it has taken from
    /// its buffer.
    sent: usize,
    total: usize,
    plotted: Option<usize>,
}

impl SessionMonitor<'_> {
    /// Tells the observer where the plot is, with the time left.
    fn report(&mut self) {
        let (sent, total) = (self.sent, self.total);
        self.eta.total_bytes = total;
        let time_left_s = self.eta.left_plotted(sent, self.plotted, self.began.elapsed().as_secs_f64());
        let strokes_by = |bytes: usize| {
            let k = self.ends.partition_point(|e| e.0 < bytes).min(self.ends.len().saturating_sub(1));
            self.ends.get(k).map_or(0, |e| e.1)
        };
        let stroke = strokes_by(sent);
        let drawn_bytes = self.plotted.unwrap_or(sent.saturating_sub(self.eta.buffered)).min(sent);
        let drawn = if drawn_bytes == 0 { self.before } else { strokes_by(drawn_bytes).min(stroke) };
        self.obs.progress(&Progress { sent, total, stroke, strokes: self.strokes, time_left_s, drawn });
    }

    fn save(&mut self) {
        // Only once something was confirmed: a plot that never started leaves nothing behind.
        if self.checkpoint.confirmed > self.start || self.start > 0 {
            let _ = self.checkpoint.save(&self.path);
        }
        self.saved = Instant::now();
    }
}

impl Monitor for SessionMonitor<'_> {
    fn cancelled(&self) -> bool {
        self.obs.cancelled()
    }
    fn hold(&self) -> bool {
        self.obs.hold()
    }
    fn progress(&mut self, sent: usize, total: usize) {
        (self.sent, self.total) = (sent, total);
        self.report();
    }
    fn plotted(&mut self, bytes: usize) {
        if self.total > 0 && self.plotted != Some(bytes) {
            self.plotted = Some(bytes);
            self.report();
        }
    }
    fn pen_change(&mut self, pen: u32) -> bool {
        self.save();
        self.obs.pen_change(pen)
    }
    fn confirmed(&mut self, units: usize) {
        if units > self.checkpoint.confirmed {
            self.checkpoint.confirmed = units;
            if self.saved.elapsed() > Duration::from_millis(500) {
                self.save();
            }
        }
    }
}

/// What a simulated device drew, as a drawing on `page`: its HP-GL bytes, or the G-code lines a
/// controller executed, read by the language's interpreter.
pub fn drawn_sheet(profile: &Profile, map: &PlotterMap, page: PageSize, drawn: &[u8]) -> Drawing {
    if profile.language == Language::Ebb {
        // The EBB's steps from home, XY steps = plotter units.
        let mut d = Drawing::new(page);
        for s in crate::lang::ebb::strokes(drawn) {
            d.add(1, Polyline::new(s.iter().map(|q| map.to_page(*q)).collect()));
        }
        return d;
    }
    if profile.language != Language::Gcode {
        return crate::input::parse_hpgl(drawn).to_drawing(Some((map, page)), profile.unit_mm);
    }
    let plot = crate::input::parse_gcode(&String::from_utf8_lossy(drawn), profile.gcode.as_ref());
    let mut d = Drawing::new(page);
    for s in &plot.strokes {
        d.add(1, Polyline::new(s.iter().map(|q| map.to_page(*q / profile.unit_mm)).collect()));
    }
    d
}

pub use crate::device::hpgl::model_of;

pub use crate::device::Drawn;

/// Runs the simulated device of `profile`'s kind (HP-GL plotter, Grbl, Marlin or EBB controller) on
/// `port` at `rate` bytes per second until `stop()`, `speedup` times faster than the machine.
fn run_device(
    profile: &Profile,
    paper: &str,
    flow: Flow,
    rate: f64,
    speedup: f64,
    port: &mut dyn ReadWrite,
    stop: impl Fn() -> bool,
) -> Result<Drawn> {
    let setup = crate::device::SimSetup { profile, paper, rate, speedup };
    crate::device::protocol(flow).simulate(port, &setup, &stop)
}

/// A simulated device running on its own thread at the far end of a pseudo-terminal.
struct SimulatedDevice {
    done: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: std::thread::JoinHandle<Result<Drawn>>,
}

impl SimulatedDevice {
    /// Tells the device the host is done, and waits for it to finish what it holds.
    fn finish(self) -> Result<Drawn> {
        self.done.store(true, std::sync::atomic::Ordering::SeqCst);
        self.thread.join().map_err(|_| Error::device("the simulated device failed"))?
    }
}

/// Opens the link of `target`: the port, or a pseudo-terminal with the simulated device started on
/// its other end.
fn open(
    target: &Target,
    profile: &Profile,
    paper: &str,
    flow: Flow,
    baud: u32,
    line_rate: f64,
) -> Result<(Box<dyn ReadWrite>, Option<SimulatedDevice>, String)> {
    let speedup = match target {
        Target::Simulator { speed, .. } => speed.max(0.01),
        Target::Port(_) => 1.0,
    };
    match target {
        Target::Port(path) => {
            let p = serialport::new(path, baud)
                .timeout(Duration::from_millis(100))
                .flow_control(if flow == Flow::Hardware {
                    serialport::FlowControl::Hardware
                } else {
                    serialport::FlowControl::None
                })
                .open()
                .map_err(|e| {
                    Error::device(format!("{path}: cannot open the port: {e} (see `penplot ports`)"))
                })?;
            Ok((Box::new(p), None, path.clone()))
        }
        #[cfg(unix)]
        Target::Simulator { .. } => {
            use serialport::SerialPort;
            use std::sync::atomic::{AtomicBool, Ordering};
            let (mut master, mut slave) = serialport::TTYPort::pair()
                .map_err(|e| Error::device(format!("cannot open a pseudo-terminal: {e}")))?;
            master.set_timeout(Duration::from_millis(2)).map_err(|e| Error::device(e.to_string()))?;
            slave.set_timeout(Duration::from_millis(20)).map_err(|e| Error::device(e.to_string()))?;
            let done = std::sync::Arc::new(AtomicBool::new(false));
            let d2 = done.clone();
            let (profile, paper) = (profile.clone(), paper.to_string());
            let thread = std::thread::spawn(move || {
                let stop = move || d2.load(Ordering::SeqCst);
                run_device(&profile, &paper, flow, line_rate, speedup, &mut master, stop)
            });
            let name = slave.name().unwrap_or_else(|| "the simulated plotter".into());
            Ok((Box::new(slave), Some(SimulatedDevice { done, thread }), name))
        }
        #[cfg(not(unix))]
        Target::Simulator { .. } => {
            let _ = (profile, paper, line_rate, speedup);
            Err(Error::usage("the simulated plotter needs pseudo-terminals, which this system does not have"))
        }
    }
}

/// A direct command to a device on a serial port (`penplot pen up|down|toggle`, `home`,
/// `motors off`, `status`): done for EBB devices (AxiDraw); other languages are refused with a
/// usage error for now. Returns what to tell the user; errors name the port.
pub fn control(profile: &Profile, port: &str, action: crate::device::ebb::EbbAction) -> Result<String> {
    let Some(limits) = crate::motion::ebb::EbbLimits::of(profile) else {
        return Err(Error::usage(format!(
            "this command is done for EBB devices (AxiDraw) in this version; `{}` speaks {:?}",
            profile.name, profile.language
        )));
    };
    let target = Target::Port(port.to_string());
    let (mut link, _, name) = open(&target, profile, "", Flow::Ebb, profile.serial.baud, 0.0)?;
    let setup = crate::output::ebb::setup(profile);
    crate::device::ebb::ebb_control(
        &mut *link,
        action,
        &limits,
        &setup,
        travel(profile),
        Duration::from_secs(3),
    )
    .map_err(|e| e.context(&name))
}

/// The largest range of the profile's papers, plotter units (an EBB's travel, in XY steps).
fn travel(profile: &Profile) -> [i64; 2] {
    profile.papers.iter().fold([1, 1], |t, p| [t[0].max(p.x_range[1]), t[1].max(p.y_range[1])])
}

/// `penplot frame`: traces the bounding box of `drawing` (as it would be plotted on `paper`) with
/// the pen up, on the EBB device on `port`. A drawing beyond the paper is refused (as `plot` would).
pub fn frame(profile: &Profile, paper: &str, drawing: &Drawing, port: &str) -> Result<String> {
    let Some(limits) = crate::motion::ebb::EbbLimits::of(profile) else {
        return Err(Error::usage(format!(
            "`frame` is done for EBB devices (AxiDraw) in this version; `{}` speaks {:?}",
            profile.name, profile.language
        )));
    };
    let p = profile.paper(Some(paper))?;
    let map = PlotterMap::new(profile, p, drawing.page);
    let b = drawing.bounds();
    if b.is_empty() {
        return Err(Error::input("the drawing is empty: nothing to frame"));
    }
    let mut corners = [[0i64; 2]; 4];
    for (k, q) in
        [b.min, Point::new(b.max.x, b.min.y), b.max, Point::new(b.min.x, b.max.y)].iter().enumerate()
    {
        let d = map.to_device(*q);
        let r = [d.x.round() as i64, d.y.round() as i64];
        if !d.x.is_finite()
            || !d.y.is_finite()
            || r[0] < p.x_range[0]
            || r[0] > p.x_range[1]
            || r[1] < p.y_range[0]
            || r[1] > p.y_range[1]
        {
            return Err(Error::input(format!(
                "the drawing's corner ({:.1}, {:.1}) mm lies beyond `{}` paper `{}`: scale it with --fit, or give a larger --paper",
                q.x, q.y, profile.name, p.name
            )));
        }
        corners[k] = r;
    }
    let (mut link, _, name) =
        open(&Target::Port(port.to_string()), profile, "", Flow::Ebb, profile.serial.baud, 0.0)?;
    let setup = crate::output::ebb::setup(profile);
    crate::device::ebb::ebb_frame(
        &mut *link,
        corners,
        &limits,
        &setup,
        travel(profile),
        Duration::from_secs(3),
    )
    .map_err(|e| e.context(&name))
}

/// A simulated device served on a pseudo-terminal for other programs ([`serve`]).
#[derive(Clone, Debug)]
pub struct ServeRequest {
    /// The device.
    pub profile: Profile,
    /// The paper's name in the profile.
    pub paper: String,
    /// A symbolic link to make to the pseudo-terminal (an earlier simulator's link is replaced;
    /// any other file is refused).
    pub link: Option<String>,
    /// Stop this long after the last byte, s.
    pub idle_s: f64,
    /// How many times faster than the profile's line to run.
    pub speed: f64,
}

/// What a served simulator drew.
#[derive(Clone, Debug)]
pub struct Served {
    /// The sheet, on the paper.
    pub sheet: Drawing,
    /// What the device took.
    pub drawn: Drawn,
}

/// Serves the simulated device of `req.profile` on a new pseudo-terminal until the host that
/// talked to it has closed the port and `req.idle_s` have passed with no host holding it open:
/// never while a host holds it open, however long it is silent (a person at a pen change, a
/// client between jobs). `ready(name)` is called with the terminal's name once it listens.
///
/// The simulator does not hold the terminal's other side itself, so that reading it fails (the
/// pseudo-terminal hangs up) exactly while no host has the port open ([`Hold`]).
#[cfg(unix)]
pub fn serve(req: &ServeRequest, ready: impl FnOnce(&str)) -> Result<Served> {
    use serialport::SerialPort;
    use std::sync::{Arc, Mutex};
    let flow = req.profile.serial.flow;
    let (mut master, slave) = serialport::TTYPort::pair()
        .map_err(|e| Error::device(format!("cannot open a pseudo-terminal: {e}")))?;
    master.set_timeout(Duration::from_millis(5)).map_err(|e| Error::device(e.to_string()))?;
    let name = slave.name().unwrap_or_default();
    if let Some(l) = &req.link {
        // Only a link left by an earlier simulator is replaced; any other file is the user's.
        match std::fs::symlink_metadata(l) {
            Ok(m) if !m.file_type().is_symlink() => {
                return Err(Error::usage(format!("{l} exists and is not a link: give --pty a new path")));
            }
            Ok(_) => {
                // A link to a pseudo-terminal is one a simulator left; a link to anything else
                // is the user's, and stays.
                let to = std::fs::read_link(l).unwrap_or_default();
                let pty = ["/dev/pts/", "/dev/ttys", "/dev/pty"]
                    .iter()
                    .any(|p| to.to_string_lossy().starts_with(p));
                if !pty {
                    return Err(Error::usage(format!(
                        "{l} is a link to {}, not to a simulator's port: give --pty a new path",
                        to.display()
                    )));
                }
                let _ = std::fs::remove_file(l);
            }
            Err(_) => {}
        }
        std::os::unix::fs::symlink(&name, l)
            .map_err(|e| Error::device(format!("{l}: cannot link the port: {e}")))?;
    }
    // The terminal stays (the simulator holds its master side); its other side is the hosts' alone.
    drop(slave);
    ready(&name);
    let start = Instant::now();
    let hold = Arc::new(Mutex::new(Hold::default()));
    let mut watched = Watch { inner: &mut master, hold: hold.clone(), start };
    let idle_ms = (req.idle_s.max(0.0) * 1000.0) as u64;
    let idle_over = || {
        let now = start.elapsed().as_millis() as u64;
        hold.lock().is_ok_and(|h| h.over(now, idle_ms))
    };
    let rate = req.profile.serial.baud as f64 / 10.0 * req.speed.max(0.01);
    let drawn =
        run_device(&req.profile, &req.paper, flow, rate, req.speed.max(0.01), &mut watched, idle_over);
    if let Some(l) = &req.link {
        if std::fs::read_link(l).is_ok_and(|t| t == std::path::Path::new(&name)) {
            let _ = std::fs::remove_file(l);
        }
    }
    let drawn = drawn?;
    let paper = req.profile.paper(Some(&req.paper))?;
    let page = PageSize::new(paper.size_mm[0], paper.size_mm[1]);
    let map = PlotterMap::new(&req.profile, paper, page);
    Ok(Served { sheet: drawn_sheet(&req.profile, &map, page, &drawn.bytes), drawn })
}

/// Whether a served simulator's port is held by a host, and since when it is not: the rule by
/// which [`serve`] ends, on any clock (ms).
///
/// ```
/// use penplot::session::Hold;
/// let mut h = Hold::default();
/// h.heard();
/// // A host holds the port open and says nothing for a minute (a pen change): it goes on.
/// h.held();
/// assert!(!h.over(60_000, 5_000));
/// // The host closes the port: five seconds later it ends.
/// h.hung_up(61_000);
/// assert!(!h.over(65_000, 5_000) && h.over(66_000, 5_000));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Hold {
    /// A host has sent something.
    pub spoken: bool,
    /// Since when no host holds the port open, ms (`None` while one does).
    pub closed_since: Option<u64>,
}

impl Hold {
    /// Bytes came: a host holds the port.
    pub fn heard(&mut self) {
        self.spoken = true;
        self.closed_since = None;
    }

    /// Nothing came, but a host holds the port open.
    pub fn held(&mut self) {
        self.closed_since = None;
    }

    /// The port is closed on the hosts' side (the terminal hung up) at `now`.
    pub fn hung_up(&mut self, now: u64) {
        self.closed_since.get_or_insert(now);
    }

    /// Whether the simulator ends at `now`: a host has spoken, and no host has held the port for
    /// `idle_ms`.
    pub fn over(&self, now: u64, idle_ms: u64) -> bool {
        self.spoken && self.closed_since.is_some_and(|c| now >= c + idle_ms)
    }
}

/// A port that tells the [`Hold`] what it sees: bytes, silence with the port held open, or the
/// terminal hung up (no host holds it). A hung-up terminal reads as silence, and what is written
/// to it then is dropped, so that the simulator waits for the next host.
struct Watch<'a, P> {
    inner: &'a mut P,
    hold: std::sync::Arc<std::sync::Mutex<Hold>>,
    start: Instant,
}

impl<P: std::io::Read + std::io::Write> ReadWrite for Watch<'_, P> {}

impl<P> Watch<'_, P> {
    fn note(&self, f: impl FnOnce(&mut Hold, u64)) {
        let now = self.start.elapsed().as_millis() as u64;
        if let Ok(mut h) = self.hold.lock() {
            f(&mut h, now);
        }
    }

    fn open(&self) -> bool {
        self.hold.lock().is_ok_and(|h| h.closed_since.is_none())
    }
}

impl<P: std::io::Read> std::io::Read for Watch<'_, P> {
    fn read(&mut self, b: &mut [u8]) -> std::io::Result<usize> {
        match self.inner.read(b) {
            Ok(n) if n > 0 => {
                self.note(|h, _| h.heard());
                Ok(n)
            }
            Ok(n) => Ok(n),
            Err(e) if crate::device::transport::is_wait(&e) => {
                self.note(|h, _| h.held());
                Err(e)
            }
            Err(_) => {
                // Hung up: no host has the port open. Poll again shortly, as a silent port would.
                self.note(Hold::hung_up);
                std::thread::sleep(Duration::from_millis(5));
                Err(std::io::Error::new(std::io::ErrorKind::TimedOut, "no host holds the port"))
            }
        }
    }
}

impl<P: std::io::Write> std::io::Write for Watch<'_, P> {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        match self.inner.write(b) {
            Err(_) if !self.open() => Ok(b.len()),
            r => r,
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self.inner.flush() {
            Err(_) if !self.open() => Ok(()),
            r => r,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A host plots, then holds the port through a 60 s pen change (the simulator polling every
    /// 5 ms of simulated time and seeing silence), then plots on and closes: the simulator never
    /// ends while the port is held, and ends `--idle` (5 s) after the close, not before.
    #[test]
    fn a_served_simulator_outlasts_a_minute_of_silence_on_a_held_port() {
        let idle = 5_000;
        let mut h = Hold::default();
        assert!(!h.over(0, idle));
        h.hung_up(0); // no host yet: waits for one, however long
        assert!(!h.over(600_000, idle));
        h.heard();
        for t in (0..60_000).step_by(5) {
            h.held();
            assert!(!h.over(t, idle), "ended at {t} ms while the port was held open");
        }
        h.heard();
        h.hung_up(61_000);
        h.hung_up(62_000); // still closed: counted from the first hang-up
        assert!(!h.over(65_999, idle));
        assert!(h.over(66_000, idle));
        // A host that opens the port again within --idle keeps it going.
        let mut h = Hold { spoken: true, closed_since: Some(0) };
        h.held();
        assert!(!h.over(10_000, idle));
    }

    /// A plot resumed inside its third stroke counts the whole job's strokes: the preamble (which
    /// lowers the pen on the third again) begins none, the rest carry on from three to four.
    #[test]
    fn a_resumed_stream_counts_the_strokes_of_the_whole_job() {
        let data = b"IN;SP1;PA0,0;PD100,0;PU;PA0,100;PD100,100;PU;PA0,200;PD50,200;PD100,200;PU;PA0,300;PD100,300;PU;";
        let job = PlotJob::hpgl(data, 512);
        let whole = job.strokes_begun(&job.units);
        assert_eq!(whole.last(), Some(&4));
        // The unit after the third stroke's first PD: the pen is down there.
        let k = (1..job.units.len()).find(|&k| whole[k - 1] == 3 && job.units[k].starts_with(b"PD")).unwrap();
        let (units, preamble) = job.from_unit(k);
        assert!(preamble > 0);
        let (ends, before) = stream_ends(&job, &units, preamble, k);
        assert_eq!(before, 3);
        let begun: Vec<usize> = ends.iter().map(|e| e.1).collect();
        assert!(begun[..preamble].iter().all(|&b| b == 3), "{begun:?}");
        assert_eq!(begun.last(), Some(&4));
        assert!(begun.windows(2).all(|w| w[0] <= w[1]), "{begun:?}");
        // The bytes add up to the stream's.
        assert_eq!(ends.last().map(|e| e.0), Some(units.iter().map(Vec::len).sum()));
        // From the start, the same as the whole job.
        let (units, preamble) = job.from_unit(0);
        let (ends, before) = stream_ends(&job, &units, preamble, 0);
        assert_eq!((ends.iter().map(|e| e.1).collect::<Vec<_>>(), before), (whole, 0));
    }
}
