//! Direct commands to an EBB: the pen, the motors, status, the drawing's frame.

use super::{await_ok, motion_ms, send};
use crate::error::{Error, Result};
use crate::geom::Point;
use crate::lang::ebb::{self as lang};
use crate::motion::ebb::{EbbLimits, EbbMove, EbbPlan};
use std::time::{Duration, Instant};

/// A direct command to an EBB device (`penplot pen`, `home`, `motors off`, `status`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EbbAction {
    /// `SP,1`.
    PenUp,
    /// `SP,0`.
    PenDown,
    /// The pen to the other state (`QP`, then `SP` with the servo's pin).
    PenToggle,
    /// `EM,0,0`: the carriage moves freely by hand.
    MotorsOff,
    /// Pen up, then a planned pen-up drive from where the step counters (`QS`) say back to 0, 0.
    Home,
    /// `V`, `QM`, `QP`, `QS`.
    Status,
}

/// Sends `cmd` and collects the lines before its `OK` (or, for `V` and `QM`, which answer one line
/// and no `OK`, that line).
fn query(
    port: &mut dyn crate::device::ReadWrite,
    pending: &mut Vec<u8>,
    cmd: &str,
    timeout: Duration,
) -> Result<Vec<String>> {
    send(port, cmd)?;
    let deadline = Instant::now() + timeout;
    let one = matches!(cmd.trim(), "V" | "QM");
    let mut out = Vec::new();
    loop {
        match crate::device::transport::read_protocol_line(port, pending, deadline, "the EBB")? {
            None => return Err(Error::device(format!("no answer from the EBB to `{}`", cmd.trim()))),
            Some(l) if l.is_empty() => {}
            Some(l) if l.starts_with("OK") => return Ok(out),
            Some(l) if l.starts_with('!') || l.contains("Err:") => {
                return Err(Error::device(format!(
                    "the EBB refused `{}`: {} (`{l}`)",
                    cmd.trim(),
                    lang::error_meaning(&l)
                )))
            }
            Some(l) => {
                out.push(l);
                if one {
                    return Ok(out);
                }
            }
        }
    }
}

/// Where the step counters (`QS`) put the carriage, XY steps; refused beyond the machine's
/// `travel` (XY steps; a margin of one travel each way), so that a board's bad answer never sends
/// the carriage on a journey.
fn counted_position(
    port: &mut dyn crate::device::ReadWrite,
    pending: &mut Vec<u8>,
    travel: [i64; 2],
    timeout: Duration,
) -> Result<[i64; 2]> {
    let m = parse_qs(&query(port, pending, "QS\r", timeout)?)?;
    let at = crate::motion::ebb::xy_steps(m);
    let at = [at.x.round() as i64, at.y.round() as i64];
    if (0..2).any(|i| at[i] < -travel[i] || at[i] > 2 * travel[i]) {
        return Err(Error::device(format!(
            "the EBB's step counters ({}, {}) put the carriage far outside its travel: they were not cleared at home; put the carriage home by hand (`penplot motors off`) and power the board off and on",
            m[0], m[1]
        )));
    }
    Ok(at)
}

/// Carries out `action` on the EBB on `port` (after checking with `V` that one is there); returns
/// what to tell the user. `setup` are the profile's set-up commands (motors enabled with its
/// microstepping, the servo's positions and rates), sent before the pen or the motors move;
/// `travel` is the machine's travel in XY steps (step counters beyond it are refused).
pub fn ebb_control(
    port: &mut dyn crate::device::ReadWrite,
    action: EbbAction,
    limits: &EbbLimits,
    setup: &[String],
    travel: [i64; 2],
    timeout: Duration,
) -> Result<String> {
    let mut pending = Vec::new();
    let version = query(port, &mut pending, "V\r", timeout)?.join(" ");
    if !version.contains("EBB") {
        return Err(Error::device(format!("the device answered `V` with `{version}`: not an EBB")));
    }
    fn run(
        port: &mut dyn crate::device::ReadWrite,
        cmds: &[String],
        pending: &mut Vec<u8>,
        timeout: Duration,
    ) -> Result<()> {
        for c in cmds {
            send(port, c)?;
            let wait = timeout + Duration::from_millis(motion_ms(c) * 2);
            await_ok(port, pending, c, Instant::now() + wait)?;
        }
        Ok(())
    }
    let servo: Vec<String> = setup.iter().filter(|c| c.starts_with("SC")).cloned().collect();
    Ok(match action {
        EbbAction::PenUp | EbbAction::PenDown | EbbAction::PenToggle => {
            let c = match action {
                EbbAction::PenUp => limits.pen_command(false),
                EbbAction::PenDown => limits.pen_command(true),
                _ => {
                    // Not `TP`: it moves the servo on the pin the board last used, and a servo
                    // off pin B1 (narrow-band) is named in every `SP`.
                    let p = query(port, &mut pending, "QP\r", timeout)?;
                    limits.pen_command(p.first().is_some_and(|l| l.trim() == "1"))
                }
            };
            run(port, &[servo, vec![c]].concat(), &mut pending, timeout)?;
            let p = query(port, &mut pending, "QP\r", timeout)?;
            let up = p.first().is_some_and(|l| l.trim() == "1");
            format!("the pen is {}", if up { "up" } else { "down" })
        }
        EbbAction::MotorsOff => {
            run(port, &["EM,0,0\r".to_string()], &mut pending, timeout)?;
            "the motors are off: the carriage moves by hand (put it home, top left, before plotting)".into()
        }
        EbbAction::Home => {
            let here = counted_position(port, &mut pending, travel, timeout)?;
            let at = Point::new(here[0] as f64, here[1] as f64);
            let mut plan = EbbPlan::at(*limits, here);
            plan.travel_to([0, 0]);
            let mut cmds = setup.to_vec();
            cmds.extend(plan.moves().iter().map(EbbMove::command));
            run(port, &cmds, &mut pending, timeout)?;
            format!(
                "home: moved from ({:.2}, {:.2}) mm with the pen up in {:.2} s",
                at.x / limits.steps_per_mm,
                at.y / limits.steps_per_mm,
                plan.seconds()
            )
        }
        EbbAction::Status => {
            let qm = query(port, &mut pending, "QM\r", timeout)?.join(" ");
            let moving = !qm.split(',').skip(1).all(|f| f.trim() == "0");
            let qp = query(port, &mut pending, "QP\r", timeout)?;
            let up = qp.first().is_some_and(|l| l.trim() == "1");
            let m = parse_qs(&query(port, &mut pending, "QS\r", timeout)?)?;
            let at = crate::motion::ebb::xy_steps(m);
            format!(
                "{version}; motors {}; pen {}; step counters {}, {} ({:.2}, {:.2}) mm from where they were cleared",
                if moving { "moving" } else { "idle" },
                if up { "up" } else { "down" },
                m[0],
                m[1],
                at.x / limits.steps_per_mm,
                at.y / limits.steps_per_mm
            )
        }
    })
}

fn parse_qs(lines: &[String]) -> Result<[i64; 2]> {
    let l = lines.first().map(String::as_str).unwrap_or("");
    let mut it = l.split(',').map(|v| v.trim().parse::<i64>());
    match (it.next(), it.next()) {
        (Some(Ok(a)), Some(Ok(b))) => Ok([a, b]),
        _ => Err(Error::device(format!("the EBB's `QS` answer `{l}` is not two step counts"))),
    }
}

/// Traces the rectangle `corners` (XY steps, in order) with the pen up, from where the step
/// counters (`QS`) say the carriage is, and back home (`penplot frame`: does the drawing fit the
/// paper?). Returns what to tell the user.
pub fn ebb_frame(
    port: &mut dyn crate::device::ReadWrite,
    corners: [[i64; 2]; 4],
    limits: &EbbLimits,
    setup: &[String],
    travel: [i64; 2],
    timeout: Duration,
) -> Result<String> {
    let mut pending = Vec::new();
    let version = query(port, &mut pending, "V\r", timeout)?.join(" ");
    if !version.contains("EBB") {
        return Err(Error::device(format!("the device answered `V` with `{version}`: not an EBB")));
    }
    let at = counted_position(port, &mut pending, travel, timeout)?;
    let mut plan = EbbPlan::at(*limits, at);
    plan.pen(false);
    plan.path(&[corners[0]]);
    plan.path(&[corners[1], corners[2], corners[3], corners[0]]);
    plan.path(&[[0, 0]]);
    let mut cmds = setup.to_vec();
    cmds.extend(plan.moves().iter().map(EbbMove::command));
    for c in &cmds {
        send(port, c)?;
        let wait = timeout + Duration::from_millis(motion_ms(c) * 2);
        await_ok(port, &mut pending, c, Instant::now() + wait)?;
    }
    let mm = |q: [i64; 2]| (q[0] as f64 / limits.steps_per_mm, q[1] as f64 / limits.steps_per_mm);
    let (a, b) = (mm(corners[0]), mm(corners[2]));
    Ok(format!(
        "framed ({:.1}, {:.1}) – ({:.1}, {:.1}) mm from home with the pen up in {:.1} s; the carriage is home",
        a.0,
        a.1,
        b.0,
        b.1,
        plan.seconds()
    ))
}
