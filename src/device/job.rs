//! A plot job as the streamers see it: the plotter file cut into units that can be resumed from
//! (HP-GL instructions, G-code lines), what to send first to continue from any unit, and the
//! checkpoint file that remembers how far the plotter got.
//!
//! Resuming works from the plotter's own state: before unit `k` the pen stands at a position, with a
//! pen selected, up or down, in absolute or relative mode, after some set-up (velocity, force, units,
//! feed). [`PlotJob::preamble`] replays that state from the units before `k` — HP-GL: `ESC.K` (to
//! drop an instruction the interruption cut off), `IN;`, the
//! set-up instructions, `SP`, an absolute pen-up move, `PR;` when the job was relative; G-code: the
//! set-up lines, pen up, a rapid move, pen down when it was down, the feed — so unit `k` and
//! everything after it plot exactly as they would have in one go.

use crate::error::{Error, Result};
use crate::lang::{gcode, hpgl};
use crate::profile::GcodeDialect;
use serde::{Deserialize, Serialize};

/// What language a job's units are in.
#[derive(Clone, Debug, PartialEq)]
pub enum JobLanguage {
    /// HP-GL instructions.
    Hpgl,
    /// G-code lines, with the dialect's pen commands (to know when the pen is down).
    Gcode {
        /// Lines that lift the pen.
        pen_up: Vec<String>,
        /// Lines that lower the pen.
        pen_down: Vec<String>,
    },
    /// EBB commands (relative timed moves), with the planner's limits (a resume drives from home
    /// to where the job was, pen up).
    Ebb {
        /// The limits.
        limits: crate::motion::ebb::EbbLimits,
    },
}

/// A plotter file cut into resumable units.
#[derive(Clone, Debug)]
pub struct PlotJob {
    /// The units, each sent whole (G-code lines end with `\n`).
    pub units: Vec<Vec<u8>>,
    /// Their language.
    pub language: JobLanguage,
    /// Where the user changes pens on a one-pen machine: before unit `.0`, load pen `.1`. G-code
    /// marks them with a `; pen N` comment line after the first (as penplot writes it, after the
    /// carriage is parked and a `G4 P0` has waited for the moves); the EBB writer gives its own.
    pub pen_changes: Vec<(usize, u32)>,
}

/// A job's pen changes (before job unit `.0`, pen `.1`) as indices into the units streamed from
/// unit `first` on — its `preamble` units first, `count` units in all — in order; those before
/// `first` are behind the stream.
pub(crate) fn pen_changes_in_stream(
    changes: &[(usize, u32)],
    first: usize,
    preamble: usize,
    count: usize,
) -> Vec<(usize, u32)> {
    changes
        .iter()
        .filter(|c| c.0 >= first)
        .map(|&(u, pen)| (preamble + (u - first), pen))
        .filter(|c| c.0 < count)
        .collect()
}

impl PlotJob {
    /// HP-GL cut at instruction ends (coordinate lists longer than `max_instruction` bytes are
    /// re-issued in parts, see [`crate::lang::hpgl::split`]).
    pub fn hpgl(data: &[u8], max_instruction: usize) -> PlotJob {
        PlotJob {
            units: hpgl::split(data, max_instruction),
            language: JobLanguage::Hpgl,
            pen_changes: Vec::new(),
        }
    }

    /// G-code cut into lines, comments (`;…`, `(…)`), line numbers and blank lines dropped; each
    /// `; pen N` comment line after the first is a pen change before the next line.
    ///
    /// ```
    /// let job = penplot::device::PlotJob::gcode("; pen 1\nG1 X1\nG4 P0\n; pen 2\nG1 X2\n", None);
    /// assert_eq!(job.units.len(), 3);
    /// assert_eq!(job.pen_changes, [(2, 2)]);
    /// ```
    pub fn gcode(text: &str, dialect: Option<&GcodeDialect>) -> PlotJob {
        let mut units = Vec::new();
        let mut pen_changes = Vec::new();
        // A change needs something drawn since the last mark (a layer with nothing is no pen).
        let (mut marked, mut drawn) = (false, false);
        for line in text.lines() {
            let pen = line.trim().strip_prefix(';').and_then(|c| c.trim().strip_prefix("pen "));
            if let Some(pen) = pen.and_then(|p| p.trim().parse::<u32>().ok()) {
                if marked && drawn {
                    pen_changes.push((units.len(), pen));
                }
                (marked, drawn) = (true, false);
                continue;
            }
            let l = gcode::strip(line);
            if !l.is_empty() {
                units.push(format!("{l}\n").into_bytes());
                drawn = true;
            }
        }
        let (pen_up, pen_down) = dialect.map(|d| (d.pen_up.clone(), d.pen_down.clone())).unwrap_or_default();
        PlotJob { units, language: JobLanguage::Gcode { pen_up, pen_down }, pen_changes }
    }

    /// EBB commands cut at their `\r` ends.
    pub fn ebb(text: &str, limits: crate::motion::ebb::EbbLimits) -> PlotJob {
        let units = text
            .split(['\r', '\n'])
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .map(|l| format!("{l}\r").into_bytes())
            .collect();
        PlotJob { units, language: JobLanguage::Ebb { limits }, pen_changes: Vec::new() }
    }

    /// Total bytes of the units.
    pub fn bytes(&self) -> usize {
        self.units.iter().map(Vec::len).sum()
    }

    /// A fingerprint of the job (FNV-1a over the units), so a checkpoint is only used for the job it
    /// was written for.
    pub fn fingerprint(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for u in &self.units {
            for &b in u.iter().chain(std::iter::once(&0u8)) {
                h ^= b as u64;
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
        format!("{h:016x}")
    }

    /// The units to send before unit `k` so that unit `k` onwards plots as in one go (nothing for
    /// `k = 0`). See the [module documentation](self).
    pub fn preamble(&self, k: usize) -> Vec<Vec<u8>> {
        if k == 0 {
            return Vec::new();
        }
        let k = k.min(self.units.len());
        match &self.language {
            JobLanguage::Hpgl => hpgl::resume_preamble(&self.units[..k].concat()),
            JobLanguage::Gcode { pen_up, pen_down } => {
                let before: Vec<String> =
                    self.units[..k].iter().map(|u| String::from_utf8_lossy(u).into_owned()).collect();
                gcode::resume_preamble(&before, &GcodeDialect::with_pens(pen_up, pen_down))
                    .into_iter()
                    .map(|l| format!("{l}\n").into_bytes())
                    .collect()
            }
            JobLanguage::Ebb { limits } => ebb_preamble(&self.units[..k], limits),
        }
    }

    /// What to stream to continue from unit `k`: the preamble, then units `k..`. Returns the units and
    /// how many of them are preamble.
    pub fn from_unit(&self, k: usize) -> (Vec<Vec<u8>>, usize) {
        let mut v = self.preamble(k);
        let pre = v.len();
        v.extend(self.units[k.min(self.units.len())..].iter().cloned());
        (v, pre)
    }

    /// For each of `units` (in this job's language), how many strokes have begun by its end: a
    /// pen-down move that follows a pen-up one, or none, as the interpreter of the language reads
    /// them.
    pub fn strokes_begun(&self, units: &[Vec<u8>]) -> Vec<usize> {
        use std::cell::Cell;
        let (begun, was_down) = (Cell::new(0usize), Cell::new(false));
        let count = |down: bool| {
            if down && !was_down.get() {
                begun.set(begun.get() + 1);
            }
            was_down.set(down);
        };
        let mut out = Vec::with_capacity(units.len());
        match &self.language {
            JobLanguage::Hpgl => {
                let mut hp = hpgl::Interpreter::new();
                let mut on = |e: hpgl::Event<'_>| {
                    if let hpgl::Event::Move { down, .. } = e {
                        count(down);
                    }
                };
                for u in units {
                    for &b in u {
                        hp.feed(b, &mut on);
                    }
                    hp.finish(&mut on);
                    out.push(begun.get());
                }
            }
            JobLanguage::Ebb { .. } => {
                let mut it = crate::lang::ebb::Interpreter::new();
                for u in units {
                    if let Ok(c) = crate::lang::ebb::parse(&String::from_utf8_lossy(u)) {
                        it.apply(&c);
                        count(it.down);
                    }
                    out.push(begun.get());
                }
            }
            JobLanguage::Gcode { pen_up, pen_down } => {
                let dialect = GcodeDialect::with_pens(pen_up, pen_down);
                let mut g = gcode::Interpreter::new(Some(&dialect));
                for u in units {
                    g.line(&String::from_utf8_lossy(u), &mut |e| {
                        if let gcode::Event::Move { down, .. } = e {
                            count(down);
                        }
                    });
                    out.push(begun.get());
                }
            }
        }
        out
    }
}

/// The EBB preamble before unit `k` (whose units are `done`): the set-up commands (`EM`, `SC`),
/// pen up, a planned pen-up drive from home (where a stopped EBB plot leaves the carriage) to where
/// the job stood, and the pen down if it was.
fn ebb_preamble(done: &[Vec<u8>], limits: &crate::motion::ebb::EbbLimits) -> Vec<Vec<u8>> {
    use crate::lang::ebb::{parse, Command, Interpreter};
    let mut it = Interpreter::new();
    let mut out: Vec<Vec<u8>> = Vec::new();
    for u in done {
        if let Ok(c) = parse(&String::from_utf8_lossy(u)) {
            if matches!(c, Command::Em { .. } | Command::Sc { .. }) {
                out.push(u.clone());
            }
            it.apply(&c);
        }
    }
    let at = it.xy();
    let mut plan = crate::motion::ebb::EbbPlan::new(*limits);
    plan.travel_to([at.x.round() as i64, at.y.round() as i64]);
    if it.down {
        plan.pen(true);
    }
    out.extend(plan.moves().iter().map(|m| m.command().into_bytes()));
    out
}

/// How far a plot got: written beside the job while it streams, read by `--resume`.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    /// The input file the job was made from.
    pub input: String,
    /// The device profile.
    pub device: String,
    /// The job's [`PlotJob::fingerprint`].
    pub fingerprint: String,
    /// Units in the job.
    pub units: usize,
    /// Units the plotter has certainly carried out.
    pub confirmed: usize,
}

impl Checkpoint {
    /// Writes the checkpoint to `path` atomically (a temporary file renamed into place).
    pub fn save(&self, path: &str) -> Result<()> {
        let text = toml::to_string(self).map_err(|e| Error::device(format!("{path}: {e}")))?;
        crate::output::write_atomic(path, text.as_bytes())
    }

    /// Reads a checkpoint, checking that it belongs to `job`.
    pub fn load(path: &str, job: &PlotJob) -> Result<Checkpoint> {
        if crate::output::check_target(path)? == crate::output::Target::Null {
            return Err(Error::input(format!(
                "{path}: no checkpoint is kept there, so there is none to resume from"
            )));
        }
        if !std::path::Path::new(path).exists() {
            return Err(Error::input(format!(
                "{path}: no checkpoint to resume from (the job finished, or never started)"
            )));
        }
        // A checkpoint is a few hundred bytes; a megabyte is not one.
        let text = crate::input::file::read_own_text(path.as_ref(), path, 1 << 20)?;
        let c: Checkpoint = toml::from_str(&text).map_err(|e| {
            // toml's message quotes the offending line; the terminal gets one line, escaped.
            let first = e.message().lines().next().unwrap_or("").chars().take(80).collect::<String>();
            let line = e.span().map(|s| crate::profile::line_of(&text, s.start));
            Error::input(format!(
                "{path}{}: not a penplot checkpoint ({}); plot again without --resume",
                line.map(|l| format!(":{l}")).unwrap_or_default(),
                first.escape_debug()
            ))
        })?;
        if c.fingerprint != job.fingerprint() || c.units != job.units.len() {
            return Err(Error::input(format!(
                "{path}: the checkpoint is for a different job (the input, the device or the options changed); \
                 plot again without --resume"
            )));
        }
        if c.confirmed > c.units {
            return Err(Error::input(format!("{path}: the checkpoint is damaged (confirmed > units)")));
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hpgl_preamble_restores_position_pen_and_mode() {
        let job = PlotJob::hpgl(b"IN;VS20;SP2;PU100,200;PR;PD10,0,0,10PU5,5PD1,1;", 512);
        // Units: IN; VS20; SP2; PU100,200; PR; PD10,0,0,10 PU5,5 PD1,1;
        assert_eq!(job.units.len(), 8);
        let pre: Vec<String> = job.preamble(7).into_iter().map(|u| String::from_utf8(u).unwrap()).collect();
        assert_eq!(pre, ["\x1b.K", "IN;", "SP2;", "PA;PU115,215;", "VS20;", "PR;"]);
        // The resumed stream draws the same last stroke.
        let (units, _) = job.from_unit(7);
        let resumed: Vec<u8> = units.concat();
        let a = crate::input::parse_hpgl(&job.units.concat());
        let b = crate::input::parse_hpgl(&resumed);
        assert_eq!(a.strokes.last(), b.strokes.last());
    }

    /// A resume inside a rotated plot (`RO`) draws where the whole job does: the rotation (and the
    /// plot size it turns within) is in force before the preamble moves to the position.
    #[test]
    fn hpgl_preamble_keeps_the_rotation_of_the_plot() {
        let data = b"IN;PS10000,7000;RO90;SP1;PA100,100;PD200,100;PU;PA500,500;PD600,500;PU;";
        let job = PlotJob::hpgl(data, 512);
        let whole = crate::input::parse_hpgl(data).strokes;
        for k in 1..job.units.len() {
            let (units, _) = job.from_unit(k);
            let resumed = crate::input::parse_hpgl(&units.concat()).strokes;
            let before = crate::input::parse_hpgl(&job.units[..k].concat()).strokes.len();
            assert_eq!(resumed, whole[before.min(whole.len())..], "resumed from unit {k}");
        }
    }

    #[test]
    fn gcode_preamble_restores_position_pen_and_feed() {
        let d = GcodeDialect {
            pen_up: vec!["M5".into()],
            pen_down: vec!["M3 S30".into()],
            dwell_s: 0.15,
            dwell_in_ms: false,
            header: vec![],
            footer: vec![],
            arcs: false,
            decimals: 3,
        };
        let text = "G21\nG90\nF3000\nG0 X1 Y2 F6000\nM3 S30\nG4 P0.15\nG1 X5 Y2 F3000\nG1 X5 Y7\nM5\n";
        let job = PlotJob::gcode(text, Some(&d));
        let pre: Vec<String> =
            job.preamble(7).into_iter().map(|u| String::from_utf8(u).unwrap().trim().to_string()).collect();
        // A bare `F3000` is not replayed on its own: the last feed is restored at the end.
        assert_eq!(pre, ["G21", "G90", "M5", "G90", "G0 X5 Y2", "M3 S30", "G4 P0.15", "G1 F3000"]);
    }

    #[test]
    fn checkpoints_round_trip_and_refuse_other_jobs() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        let path = path.to_str().unwrap();
        let job = PlotJob::hpgl(b"IN;SP1;PU0,0;PD10,10;", 512);
        let c = Checkpoint {
            input: "x.toml".into(),
            device: "hp7475a".into(),
            fingerprint: job.fingerprint(),
            units: job.units.len(),
            confirmed: 2,
        };
        c.save(path).unwrap();
        assert_eq!(Checkpoint::load(path, &job).unwrap(), c);
        let other = PlotJob::hpgl(b"IN;SP1;PU0,0;PD10,11;", 512);
        assert!(Checkpoint::load(path, &other).unwrap_err().message.contains("different job"));
    }
}
