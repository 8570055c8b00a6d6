//! EiBotBoard (EBB) streaming, and a simulated EBB.
//!
//! The EBB answers every command with `OK` (queries first with their data) once it has taken it:
//! a motion command (`SM`, `SP` with its delay) goes into the firmware's one-deep motion queue
//! behind the move being executed, and the `OK` is withheld while that queue is full. Sending the
//! next command as soon as the last `OK` arrives therefore keeps the queue full (the motors never
//! wait on the host while a move is queued) and can never overrun it. Errors come back as
//! `!<code> Err: <message>`; a board that resets sends its version banner unasked.
//!
//! [`stream_ebb_units`] asks `V` first (is an EBB there?), then sends the job one command at a time,
//! checking every reply; the wait for an `OK` is the reply timeout plus the motion already queued
//! ahead of it. The plot ends when `QM` reports the motors idle. Ctrl-C finishes the stroke being
//! drawn (a carriage at speed cannot stop dead), raises the pen and drives home with the pen up, so
//! that `--resume` starts where every plot starts; the checkpoint only ever holds points of rest
//! (after a pen lift), so a resume never starts a move at speed. Between layers the carriage parks
//! at home and the plot waits for [`crate::device::Monitor::pen_change`]. Any other way out raises the pen
//! where the link still carries it, and the one-line error says so.
//!
//! [`EbbSim`] executes the commands as the firmware does: each timed move's steps distributed over
//! its duration by [`crate::motion::Dda`], positions as the sum of the steps taken, the motion clock
//! as the sum of the durations and pen delays. It stands for firmware 2.8.1: it answers every
//! command of that firmware's reference as the board does ([`crate::lang::ebb::reply`]), refuses
//! what the firmware refuses ([`crate::lang::ebb::parse`]), moves the pen servo at the firmware's
//! rate per servo cycle and reports the moves made before a lowered pen arrived (their start is not
//! drawn), measures every motor's speed and acceleration from the steps and their timing, and can
//! be made to fail (silence, an error, a reset, a closed link).

use crate::error::{Error, ErrorKind, Result};
use crate::lang::ebb::{self as lang, Command};
use crate::motion::ebb::{EbbLimits, EbbMove, EbbPlan};
use std::time::{Duration, Instant};

mod control;
mod sim;

pub use control::{ebb_control, ebb_frame, EbbAction};
pub use sim::{EbbFaults, EbbSim, EbbSimReport};

/// The version the simulated EBB reports.
pub const SIM_VERSION: &str = "EBBv13_and_above EB Firmware Version 2.8.1";

/// Streaming options.
#[derive(Clone, Debug)]
pub struct EbbOptions {
    /// The wait for a reply beyond the motion queued ahead of the command.
    pub reply_timeout: Duration,
    /// The planner's limits (for the pen-up drive home after Ctrl-C).
    pub limits: Option<EbbLimits>,
    /// Pen changes: before job unit `.0` (the carriage parked, the pen up), the plot waits for the
    /// motion to finish and asks the monitor to have pen `.1` loaded ([`crate::device::Monitor::pen_change`]).
    pub pen_changes: Vec<(usize, u32)>,
}

impl Default for EbbOptions {
    fn default() -> Self {
        EbbOptions { reply_timeout: Duration::from_secs(3), limits: None, pen_changes: Vec::new() }
    }
}

/// What a stream did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EbbReport {
    /// Commands acknowledged.
    pub commands: usize,
    /// The firmware's version line.
    pub version: String,
    /// The motion sent, ms (durations and delays).
    pub motion_ms: u64,
}

pub(super) fn send(port: &mut dyn crate::device::ReadWrite, cmd: &str) -> Result<()> {
    port.write_all(cmd.as_bytes())
        .and_then(|_| port.flush())
        .map_err(|e| Error::device(format!("writing to the EBB failed: {e} (is the cable unplugged?)")))
}

/// Waits for the `OK` of `cmd` until `deadline`: an `!` error, the version banner (a reset board),
/// silence or a closed link are errors.
pub(super) fn await_ok(
    port: &mut dyn crate::device::ReadWrite,
    pending: &mut Vec<u8>,
    cmd: &str,
    deadline: Instant,
) -> Result<()> {
    let shown = cmd.trim();
    loop {
        let line = crate::device::transport::read_protocol_line(port, pending, deadline, "the EBB").map_err(
            |e| {
                if e.message.contains("closed") {
                    e
                } else {
                    Error::device(format!(
                        "{}: the link to the EBB was lost (is the cable unplugged?)",
                        e.message
                    ))
                }
            },
        )?;
        match line {
            None => {
                return Err(Error::device(format!(
                    "no `OK` from the EBB for `{shown}`: is the board powered and is this its port?"
                )))
            }
            Some(l) if l.is_empty() => {}
            Some(l) if l.starts_with("OK") => return Ok(()),
            Some(l) if l.starts_with('!') || l.contains("Err:") => {
                return Err(Error::device(format!(
                    "the EBB refused `{shown}`: {} (`{l}`)",
                    lang::error_meaning(&l)
                )))
            }
            Some(l) if lang::is_banner(&l) => {
                return Err(Error::device(format!(
                    "the EBB sent its version banner in mid-plot (`{l}`): the board was reset and its position is lost; put the carriage home by hand before --resume"
                )))
            }
            Some(_) => {} // a query's data line
        }
    }
}

/// Asks `QM` until the motors are idle, within `within`.
fn wait_idle(port: &mut dyn crate::device::ReadWrite, pending: &mut Vec<u8>, within: Duration) -> Result<()> {
    let deadline = Instant::now() + within;
    loop {
        send(port, "QM\r")?;
        let mut idle = None;
        while idle.is_none() {
            match crate::device::transport::read_protocol_line(port, pending, deadline, "the EBB")? {
                None => return Err(Error::device("the EBB did not report its motors idle (`QM`)")),
                Some(l) if l.starts_with("QM,") => {
                    idle = Some(l.split(',').skip(1).all(|f| f.trim() == "0"));
                }
                Some(l) if lang::is_banner(&l) => {
                    return Err(Error::device("the EBB was reset (its version banner came)"))
                }
                Some(_) => {}
            }
        }
        if idle == Some(true) {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The motion a command queues, ms.
pub(super) fn motion_ms(cmd: &str) -> u64 {
    match lang::parse(cmd.trim()) {
        Ok(Command::Sm { ms, .. }) | Ok(Command::Xm { ms, .. }) => ms as u64,
        Ok(Command::Sp { ms, .. }) | Ok(Command::Tp { ms }) => ms as u64,
        _ => 0,
    }
}

/// Streams EBB `units` (from [`crate::device::PlotJob::from_unit`]: `preamble` of them replay the state,
/// the rest start at job unit `first`). See the [module documentation](self).
pub fn stream_ebb_units(
    port: &mut dyn crate::device::ReadWrite,
    units: &[Vec<u8>],
    preamble: usize,
    first: usize,
    opts: &EbbOptions,
    monitor: &mut dyn crate::device::Monitor,
) -> Result<EbbReport> {
    let mut pending = Vec::new();
    let mut rep = EbbReport::default();
    // Is an EBB there?
    send(port, "V\r")?;
    let deadline = Instant::now() + opts.reply_timeout;
    loop {
        match crate::device::transport::read_protocol_line(port, &mut pending, deadline, "the EBB")? {
            None => {
                return Err(Error::device(
                    "no EBB answered `V` (its version): is it an AxiDraw/EBB, powered, on this port?",
                ))
            }
            Some(l) if l.contains("EBB") => {
                rep.version = l;
                break;
            }
            Some(_) => {}
        }
    }
    // Some firmware sends `OK` after the version; take it if it comes.
    let total: usize = units.iter().map(Vec::len).sum();
    let mut sent = 0usize;
    let mut motors = [0i64; 2];
    let mut queued: [u64; 2] = [0, 0];
    let mut last_rest: Option<usize> = None;
    let last_rest = &mut last_rest;
    let result = (|| -> Result<()> {
        let mut down = false;
        let mut rests: Vec<usize> = Vec::new();
        for (j, u) in units.iter().enumerate() {
            let cmd = String::from_utf8_lossy(u).to_string();
            let parsed = lang::parse(cmd.trim());
            // Stop only with the pen up and the carriage at rest: a stroke being drawn is finished
            // (its last moves decelerate to rest; stopping dead at speed would lose steps).
            if !down && monitor.cancelled() {
                return Err(Error::interrupted("stopped"));
            }
            if j >= preamble {
                let unit = first + (j - preamble);
                if let Some(&(_, pen)) = opts.pen_changes.iter().find(|c| c.0 == unit) {
                    // A point of rest: wait for the motors, then for the user.
                    let within = opts.reply_timeout + Duration::from_millis(queued[0] + queued[1]) * 2;
                    wait_idle(port, &mut pending, within)?;
                    monitor.confirmed(unit);
                    *last_rest = Some(unit);
                    if !monitor.pen_change(pen) {
                        return Err(Error::interrupted(format!("stopped at the change to pen {pen}")));
                    }
                }
            }
            match parsed {
                Ok(Command::Sp { up, .. }) => down = !up,
                Ok(Command::Tp { .. }) => down = !down,
                _ => {}
            }
            send(port, &cmd)?;
            let m = motion_ms(&cmd);
            let wait = opts.reply_timeout + Duration::from_millis(queued[0] + queued[1]);
            await_ok(port, &mut pending, &cmd, Instant::now() + wait)?;
            queued = [queued[1], m];
            rep.motion_ms += m;
            if let Ok(Command::Sm { steps, .. }) | Ok(Command::Xm { steps, .. }) = lang::parse(cmd.trim()) {
                motors = [motors[0] + steps[0], motors[1] + steps[1]];
            }
            rep.commands += 1;
            sent += u.len();
            monitor.progress(sent, total);
            if j >= preamble {
                // Acknowledged means queued: the two moves the board may hold are not yet done.
                // Only points of rest (after a pen lift) are confirmed, so a resume never starts
                // in the middle of a stroke at speed: it redraws at most the stroke in progress.
                let acked = first + (j - preamble) + 1;
                if matches!(parsed, Ok(Command::Sp { up: true, .. })) {
                    rests.push(acked);
                }
                if let Some(&r) = rests.iter().rev().find(|&&r| r + 2 <= acked) {
                    monitor.confirmed(r);
                }
                *last_rest = rests.last().copied();
            }
        }
        // Wait for the motors to stop.
        wait_idle(port, &mut pending, opts.reply_timeout + Duration::from_millis(queued[0] + queued[1]) * 2)?;
        if let Some(f) = units.len().checked_sub(preamble) {
            monitor.confirmed(first + f);
        }
        Ok(())
    })();
    match result {
        Ok(()) => Ok(rep),
        Err(e) if e.kind == ErrorKind::Interrupted => {
            // The queued moves finish; then the pen goes up and the carriage home, pen up.
            let raise = opts.limits.map_or_else(|| "SP,1\r".to_string(), |l| l.pen_command(false));
            let mut cmds = vec![raise];
            if let Some(l) = opts.limits {
                let here = crate::motion::ebb::xy_steps(motors);
                let mut plan = EbbPlan::at(l, [here.x.round() as i64, here.y.round() as i64]);
                plan.travel_to([0, 0]);
                cmds = plan.moves().iter().map(EbbMove::command).collect();
            }
            for c in &cmds {
                let wait = opts.reply_timeout + Duration::from_millis(motion_ms(c) * 2);
                if let Err(f) =
                    send(port, c).and_then(|_| await_ok(port, &mut pending, c, Instant::now() + wait))
                {
                    return Err(Error::device(format!(
                        "stopped, but the pen could not be raised: {}",
                        f.message
                    )));
                }
            }
            // Everything sent has now been carried out: up to the last pen lift.
            if let Some(r) = *last_rest {
                monitor.confirmed(r);
            }
            Err(Error::interrupted("stopped: the carriage is home"))
        }
        Err(e) => {
            // Raise the pen where the link still carries it.
            let raise = opts.limits.map_or_else(|| "SP,1\r".to_string(), |l| l.pen_command(false));
            let up = send(port, &raise)
                .and_then(|_| await_ok(port, &mut pending, &raise, Instant::now() + Duration::from_secs(1)));
            let pen = if up.is_ok() { "the pen was raised" } else { "the pen could not be raised" };
            Err(Error { kind: e.kind, message: format!("{}; {pen}", e.message) })
        }
    }
}

/// The EBB as a [`crate::device::Protocol`]: [`stream_ebb_units`] and [`EbbSim`].
#[derive(Clone, Copy, Debug)]
pub struct Ebb;

impl crate::device::Protocol for Ebb {
    fn name(&self) -> &'static str {
        "EBB"
    }

    fn stream(
        &self,
        port: &mut dyn crate::device::ReadWrite,
        units: &[Vec<u8>],
        preamble: usize,
        start: usize,
        setup: &crate::device::StreamSetup<'_>,
        monitor: &mut dyn crate::device::Monitor,
    ) -> Result<crate::device::Streamed> {
        let o = EbbOptions {
            limits: EbbLimits::of(setup.profile),
            pen_changes: setup.pen_changes.to_vec(),
            ..Default::default()
        };
        let r = stream_ebb_units(port, units, preamble, start, &o, monitor)?;
        Ok(crate::device::Streamed {
            summary: format!(
                "{} commands, {:.1} s of motion ({})",
                r.commands,
                r.motion_ms as f64 / 1000.0,
                r.version
            ),
            notes: Vec::new(),
        })
    }

    fn simulate(
        &self,
        mut port: &mut dyn crate::device::ReadWrite,
        setup: &crate::device::SimSetup<'_>,
        stop: &dyn Fn() -> bool,
    ) -> Result<crate::device::Drawn> {
        // In real time at `rate` over the profile's byte rate (the `--speed` factor).
        let speed = setup.rate / (setup.profile.serial.baud as f64 / 10.0);
        let r = EbbSim { pace: Some(speed), ..EbbSim::of(setup.profile) }.run(&mut port, stop);
        let note = r.summary(setup.profile);
        Ok(crate::device::Drawn { bytes: r.executed, overflowed: false, note: Some(note) })
    }
}
