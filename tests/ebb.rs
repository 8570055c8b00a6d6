//! AxiDraw-class plotters (EBB protocol, issue #20): the host plan streamed over a real
//! pseudo-terminal to the simulated EBB, which steps every move through a DDA on its own motion
//! clock. Every check is on what the simulator executed (its steps, its clock), never on wall time:
//!
//! - every segment of the drawing is drawn within one step of its place (from the sheet the
//!   simulator drew), in order, and nothing else is drawn (the pen is up on every travel);
//! - the carriage ends at home exactly (the sum of all steps taken is zero);
//! - no motor ever exceeds the profile's speed or acceleration (rates recomputed here from the
//!   executed moves' steps and durations, accelerations measured by the simulator);
//! - `stats`' plot time equals the sum of the planned durations, and the simulator's clock agrees;
//! - faults (silence, an `!` error, a reset board, a closed link, a drawing beyond the travel)
//!   end in one-line errors of the right kind, with the pen raised where the link allows;
//! - Ctrl-C stops with the pen up and the carriage home, and a resume finishes without a gap.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

use penplot::device::{
    stream_ebb_units, EbbFaults, EbbOptions, EbbReport, EbbSim, EbbSimReport, Monitor, PlotJob,
};
use penplot::geom::{Drawing, Point};
use penplot::job::{self, Options};
use penplot::lang::ebb::{parse, Command};
use penplot::motion::ebb::EbbLimits;
use penplot::profile::{PlotterMap, Profile};
use penplot::{Error, ErrorKind};
use serialport::{SerialPort, TTYPort};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

thread_local! {
    /// The pen changes of the job being streamed on this thread.
    static PEN_CHANGES: std::cell::RefCell<Vec<(usize, u32)>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The AxiDraw V3's travel in steps (300 × 218 mm).
const TRAVEL: [i64; 2] = [24000, 17440];

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml");
/// vpype's multi_skull.svg, vendored (tests/data/README.md).
const SKULL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/vpype/multi_skull.svg");

fn options(device: &str) -> Options {
    Options { device: Some(device.into()), optimize: true, ..Options::default() }
}

fn load(path: &str, device: &str) -> (Drawing, Profile, Options) {
    let opts = options(device);
    let (d, _) = job::load(path, &opts).unwrap();
    (d, Profile::find(device).unwrap(), opts)
}

/// A monitor that stops the plot once `at` units are confirmed.
#[derive(Default)]
struct StopAt {
    at: Option<usize>,
    confirmed: usize,
    /// The pen changes asked for, and a pen to refuse (stop at).
    pens: Vec<u32>,
    refuse: Option<u32>,
}

impl Monitor for StopAt {
    fn cancelled(&self) -> bool {
        self.at.is_some_and(|a| self.confirmed >= a)
    }
    fn confirmed(&mut self, units: usize) {
        self.confirmed = self.confirmed.max(units);
    }
    fn pen_change(&mut self, pen: u32) -> bool {
        self.pens.push(pen);
        self.refuse != Some(pen)
    }
}

/// Streams `units` to a simulated EBB (with `faults`) over a pseudo-terminal.
fn stream(
    profile: &Profile,
    units: &[Vec<u8>],
    preamble: usize,
    first: usize,
    faults: EbbFaults,
    mon: &mut StopAt,
) -> (penplot::Result<EbbReport>, EbbSimReport) {
    let (mut master, mut slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = EbbSim { faults, ..EbbSim::of(profile) };
    let t = std::thread::spawn(move || sim.run(&mut master, move || d2.load(Ordering::SeqCst)));
    let opts = EbbOptions {
        reply_timeout: Duration::from_millis(300),
        limits: EbbLimits::of(profile),
        pen_changes: PEN_CHANGES.with(|c| c.borrow().clone()),
    };
    let r = stream_ebb_units(&mut slave, units, preamble, first, &opts, mon);
    done.store(true, Ordering::SeqCst);
    drop(slave);
    (r, t.join().unwrap())
}

fn plan(drawing: &Drawing, profile: &Profile, opts: &Options) -> (penplot::output::ebb::EbbJob, PlotJob) {
    let j = job::to_ebb_for(drawing, profile, opts).unwrap();
    let pj = PlotJob::ebb(&j.text, EbbLimits::of(profile).unwrap());
    PEN_CHANGES.with(|c| *c.borrow_mut() = j.pen_changes.clone());
    (j, pj)
}

/// Distance from `p` to segment `a`–`b`.
fn seg_dist(p: Point, a: Point, b: Point) -> f64 {
    let ab = b - a;
    let t =
        if ab.length_squared() > 0.0 { ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * t - p).length()
}

fn poly_dist(p: Point, poly: &[Point]) -> f64 {
    if poly.len() == 1 {
        return (p - poly[0]).length();
    }
    poly.windows(2).map(|w| seg_dist(p, w[0], w[1])).fold(f64::INFINITY, f64::min)
}

/// The sheet the simulator drew matches the drawing: stroke for stroke, in order, every vertex of
/// each within one step of the other's polyline, both ends within one step; strokes dropped are
/// below one step. Returns the strokes drawn.
fn check_sheet(drawing: &Drawing, profile: &Profile, paper: &str, executed: &[u8]) -> usize {
    let step = profile.unit_mm;
    let p = profile.paper(Some(paper)).unwrap();
    let map = PlotterMap::new(profile, p, drawing.page);
    let sheet = penplot::session::drawn_sheet(profile, &map, drawing.page, executed);
    let drawn: Vec<&Vec<Point>> = sheet.paths().map(|s| &s.points).collect();
    let mut k = 0;
    for path in drawing.paths() {
        let pts = &path.points;
        let extent = pts.iter().map(|q| (*q - pts[0]).length()).fold(0.0, f64::max);
        let s = match drawn.get(k) {
            Some(s) if (s[0] - pts[0]).length() <= step => s,
            _ => {
                assert!(extent < 1.5 * step, "stroke {k} (extent {extent} mm) was not drawn where it starts");
                continue;
            }
        };
        k += 1;
        assert!((s[s.len() - 1] - pts[pts.len() - 1]).length() <= step, "stroke {k} ends off its place");
        for q in pts {
            let d = poly_dist(*q, s);
            assert!(d <= step, "stroke {k}: the drawing's point {q:?} is {d} mm from what was drawn");
        }
        for q in s.iter() {
            let d = poly_dist(*q, pts);
            assert!(d <= step, "stroke {k}: the pen drew {q:?}, {d} mm from the drawing");
        }
    }
    assert_eq!(k, drawn.len(), "the sheet holds strokes the drawing has not");
    k
}

/// The motors never exceed the profile's limits: rates recomputed from the executed moves, and
/// the simulator's accelerations (from the same steps and durations).
#[allow(clippy::needless_range_loop)]
fn check_motion(profile: &Profile, sim: &EbbSimReport) {
    let l = EbbLimits::of(profile).unwrap();
    let mut max = [0f64; 2];
    let mut sum = [0i64; 2];
    let mut ms = 0u64;
    for line in sim.executed.split(|&b| b == b'\r') {
        match parse(&String::from_utf8_lossy(line)) {
            Ok(Command::Sm { ms: d, steps }) => {
                for i in 0..2 {
                    max[i] = max[i].max(steps[i].abs() as f64 * 1000.0 / d as f64);
                    sum[i] += steps[i];
                }
                ms += d as u64;
            }
            Ok(Command::Sp { ms: d, .. }) => ms += d as u64,
            _ => {}
        }
    }
    assert_eq!(ms, sim.executed_ms, "the simulator's clock is the sum of what it executed");
    assert_eq!(sum, sim.motors, "the DDA took exactly the steps the moves asked for");
    for i in 0..2 {
        assert!((max[i] - sim.max_rate[i]).abs() < 1e-6);
        let limit = l.motor_mm_s[i] * l.steps_per_mm;
        assert!(max[i] <= limit, "motor {}: {} steps/s over {limit}", i + 1, max[i]);
        let accel = l.motor_accel_mm_s2[i] * l.steps_per_mm;
        assert!(
            sim.max_accel[i] <= accel * (1.0 + 1e-6),
            "motor {}: {} steps/s² over {accel}",
            i + 1,
            sim.max_accel[i]
        );
    }
    assert_eq!((sim.over_speed, sim.over_accel, sim.over_jump), (0, 0, 0), "{sim:?}");
    assert!(sim.refused.is_empty(), "refused: {:?}", sim.refused);
}

/// The pen is down only between a stroke's first and last point: at every `SP,0` the carriage
/// stands at the start of the next stroke, at every `SP,1` at the end of the last.
fn check_pen(drawing: &Drawing, profile: &Profile, paper: &str, executed: &[u8]) {
    let p = profile.paper(Some(paper)).unwrap();
    let map = PlotterMap::new(profile, p, drawing.page);
    let mut strokes = drawing.paths().filter_map(|s| {
        let a = map.to_device(s.points[0]);
        let b = map.to_device(s.points[s.points.len() - 1]);
        let r = |q: Point| [q.x.round() as i64, q.y.round() as i64];
        let all: Vec<[i64; 2]> = s.points.iter().map(|q| r(map.to_device(*q))).collect();
        (all.iter().any(|q| *q != all[0])).then(|| (r(a), r(b)))
    });
    let mut it = penplot::lang::ebb::Interpreter::new();
    let mut current = None;
    for line in executed.split(|&b| b == b'\r') {
        let Ok(c) = parse(&String::from_utf8_lossy(line)) else { continue };
        let was = it.down;
        it.apply(&c);
        let at = it.xy();
        let at = [at.x as i64, at.y as i64];
        if !was && it.down {
            let (a, b) = strokes.next().expect("the pen went down more often than there are strokes");
            assert_eq!(at, a, "the pen went down away from the stroke's start");
            current = Some(b);
        } else if was && !it.down {
            assert_eq!(Some(at), current, "the pen went up away from the stroke's end");
        }
    }
    assert!(strokes.next().is_none(), "a stroke was never drawn");
    assert!(!it.down, "the pen is left down");
}

fn full_run(path: &str, device: &str) {
    let (drawing, profile, opts) = load(path, device);
    let paper = profile.paper(None).unwrap().name.clone();
    let (ej, pj) = plan(&drawing, &profile, &opts);
    let mut mon = StopAt::default();
    let (r, sim) = stream(&profile, &pj.units, 0, 0, EbbFaults::default(), &mut mon);
    let r = r.unwrap();
    assert_eq!(r.commands, pj.units.len());
    assert_eq!(mon.confirmed, pj.units.len());
    let strokes = check_sheet(&drawing, &profile, &paper, &sim.executed);
    assert_eq!(strokes, ej.strokes);
    check_pen(&drawing, &profile, &paper, &sim.executed);
    check_motion(&profile, &sim);
    // Every stroke is drawn from its first point (check_sheet): no move is made with the pen
    // lowered while its servo is still on its way down.
    assert_eq!((sim.undrawn_moves, sim.undrawn_ms), (0, 0), "moves made before the pen was down");
    assert_eq!(sim.motors, [0, 0], "the carriage ends home, exactly");
    // The plot time of `stats --device` is the plan's, which is the sum of its durations and
    // delays; the simulator's clock agrees (within 1 %; here exactly).
    let stats = job::stats(&drawing, &opts).unwrap();
    let t = stats.plot_time_s.unwrap();
    assert_eq!(t, ej.seconds);
    let executed = sim.executed_ms as f64 / 1000.0;
    assert!((executed - t).abs() <= 0.01 * t, "{executed} vs {t}");
    assert_eq!(executed, t);
    eprintln!(
        "{path} on {device}: {} strokes, {} moves, plan {t:.3} s, executed {executed:.3} s, max rate {:?} steps/s, max accel {:?} steps/s²",
        strokes, ej.moves, sim.max_rate, sim.max_accel
    );
}

#[test]
fn the_demo_is_drawn_in_place_within_the_limits_and_in_the_planned_time() {
    full_run(DEMO, "axidraw-v3");
}

#[test]
fn multi_skull_is_drawn_in_place_within_the_limits_and_in_the_planned_time() {
    full_run(SKULL, "axidraw-se-a3");
}

fn one_line(e: &Error) {
    assert!(!e.message.contains('\n'), "{}", e.message);
}

fn demo_fault(faults: EbbFaults) -> (Error, EbbSimReport) {
    let (drawing, profile, opts) = load(DEMO, "axidraw-v3");
    let (_, pj) = plan(&drawing, &profile, &opts);
    let mut mon = StopAt::default();
    let (r, sim) = stream(&profile, &pj.units, 0, 0, faults, &mut mon);
    let e = r.unwrap_err();
    one_line(&e);
    (e, sim)
}

#[test]
fn a_board_that_stops_answering_is_a_device_error_and_the_pen_is_not_claimed_raised() {
    let (e, _) = demo_fault(EbbFaults { silent_from: Some(200), ..Default::default() });
    assert_eq!(e.kind, ErrorKind::Device);
    assert_eq!(e.exit_code(), 3);
    assert!(e.message.contains("no `OK`") && e.message.contains("could not be raised"), "{}", e.message);
}

#[test]
fn an_error_reply_is_explained_and_the_pen_raised() {
    let (e, sim) = demo_fault(EbbFaults { error_at: Some(300), ..Default::default() });
    assert_eq!(e.exit_code(), 3);
    assert!(e.message.contains("refused") && e.message.contains("motor power lost"), "{}", e.message);
    assert!(e.message.contains("the pen was raised"), "{}", e.message);
    assert!(!sim.down, "the simulator's pen is up");
}

#[test]
fn a_version_banner_mid_plot_is_a_reset_board() {
    let (e, _) = demo_fault(EbbFaults { reset_at: Some(400), ..Default::default() });
    assert_eq!(e.exit_code(), 3);
    assert!(e.message.contains("reset"), "{}", e.message);
}

#[test]
fn a_closed_link_is_a_device_error() {
    let (e, _) = demo_fault(EbbFaults { close_at: Some(500), ..Default::default() });
    assert_eq!(e.exit_code(), 3);
    assert!(e.message.contains("closed") || e.message.contains("unplugged"), "{}", e.message);
}

#[test]
fn a_drawing_beyond_the_travel_is_refused_before_anything_is_sent() {
    let p = SKULL;
    // multi_skull is an A3 page; the AxiDraw V3 travels 300 × 218 mm.
    let opts = options("axidraw-v3");
    let (d, _) = job::load(p, &opts).unwrap();
    let e = job::to_ebb_for(&d, &Profile::find("axidraw-v3").unwrap(), &opts).unwrap_err();
    assert_eq!(e.exit_code(), 1);
    one_line(&e);
    assert!(e.message.contains("beyond") && e.message.contains("--fit"), "{}", e.message);
    // And through the command line: exit code 1, one line on stderr, no sheet written.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.svg");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", p, "--device", "axidraw-v3", "--simulate"])
        .arg(&out)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!out.exists());
}

#[test]
fn a_port_that_cannot_be_opened_is_named() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", DEMO, "--device", "axidraw-v3", "--port", "/dev/penplot-no-such-port"])
        .current_dir(std::env::temp_dir())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    let errors: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
    assert!(errors.len() == 1 && errors[0].contains("/dev/penplot-no-such-port"), "{err}");
}

#[test]
fn ctrl_c_stops_pen_up_at_home_and_the_resume_finishes_without_a_gap() {
    let (drawing, profile, opts) = load(DEMO, "axidraw-v3");
    let paper = profile.paper(None).unwrap().name.clone();
    let (_, pj) = plan(&drawing, &profile, &opts);
    let stop = pj.units.len() / 3;
    let mut mon = StopAt { at: Some(stop), ..StopAt::default() };
    let (r, first) = stream(&profile, &pj.units, 0, 0, EbbFaults::default(), &mut mon);
    let e = r.unwrap_err();
    assert_eq!(e.kind, ErrorKind::Interrupted);
    assert!(!first.down, "the pen is up after Ctrl-C");
    assert_eq!(first.motors, [0, 0], "the carriage went home");
    check_motion(&profile, &first);
    // Resume from what was confirmed, on a fresh board.
    let k = mon.confirmed;
    assert!(k >= stop && k < pj.units.len());
    let (units, pre) = pj.from_unit(k);
    let mut mon2 = StopAt::default();
    let (r, second) = stream(&profile, &units, pre, k, EbbFaults::default(), &mut mon2);
    r.unwrap();
    assert_eq!(mon2.confirmed, pj.units.len());
    check_motion(&profile, &second);
    assert_eq!(second.motors, [0, 0]);
    // Together the two sheets hold every point of the drawing, within one step.
    let p = profile.paper(Some(&paper)).unwrap();
    let map = PlotterMap::new(&profile, p, drawing.page);
    let mut sheet: Vec<Vec<Point>> = Vec::new();
    for run in [&first, &second] {
        let d = penplot::session::drawn_sheet(&profile, &map, drawing.page, &run.executed);
        sheet.extend(d.paths().map(|s| s.points.clone()));
    }
    for path in drawing.paths() {
        for q in &path.points {
            let d = sheet.iter().map(|s| poly_dist(*q, s)).fold(f64::INFINITY, f64::min);
            assert!(d <= profile.unit_mm, "{q:?} is {d} mm from anything drawn: a gap");
        }
    }
}

#[test]
fn pen_home_motors_off_and_status_talk_to_the_board() {
    use penplot::device::ebb::{ebb_control, EbbAction};
    use std::io::{Read, Write};
    let profile = Profile::find("axidraw-v3").unwrap();
    let l = EbbLimits::of(&profile).unwrap();
    let setup = penplot::output::ebb::setup(&profile);
    let (mut master, mut slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = EbbSim::of(&profile);
    let t = std::thread::spawn(move || sim.run(&mut master, move || d2.load(Ordering::SeqCst)));
    let timeout = Duration::from_secs(2);
    let said = ebb_control(&mut slave, EbbAction::PenDown, &l, &setup, TRAVEL, timeout).unwrap();
    assert_eq!(said, "the pen is down");
    for want in ["the pen is up", "the pen is down"] {
        let said = ebb_control(&mut slave, EbbAction::PenToggle, &l, &setup, TRAVEL, timeout).unwrap();
        assert_eq!(said, want);
    }
    let said = ebb_control(&mut slave, EbbAction::Status, &l, &setup, TRAVEL, timeout).unwrap();
    assert!(said.contains("pen down") && said.contains("EBB"), "{said}");
    // Move the carriage 50 mm along x and 25 mm along y by hand-written moves (motor 1 = x + y).
    slave.write_all(b"SP,1,0\rSM,1000,6000,2000\r").unwrap();
    let mut got = Vec::new();
    let mut b = [0u8; 64];
    while got.windows(2).filter(|w| w == b"OK").count() < 2 {
        if let Ok(n) = slave.read(&mut b) {
            got.extend_from_slice(&b[..n]);
        }
    }
    let said = ebb_control(&mut slave, EbbAction::Status, &l, &setup, TRAVEL, timeout).unwrap();
    assert!(said.contains("(50.00, 25.00) mm"), "{said}");
    let said = ebb_control(&mut slave, EbbAction::Home, &l, &setup, TRAVEL, timeout).unwrap();
    assert!(said.starts_with("home: moved from (50.00, 25.00) mm"), "{said}");
    let said = ebb_control(&mut slave, EbbAction::MotorsOff, &l, &setup, TRAVEL, timeout).unwrap();
    assert!(said.contains("motors are off"), "{said}");
    done.store(true, Ordering::SeqCst);
    drop(slave);
    let sim = t.join().unwrap();
    assert_eq!(sim.motors, [0, 0], "home is where the steps sum to nothing");
    assert!(!sim.down);
    assert!(sim.executed.ends_with(b"EM,0,0\r"));
    check_motion(&profile, &sim);
}

#[test]
fn layers_pause_for_their_pen_parked_at_home_and_a_refused_pen_stops_resumably() {
    let (drawing, profile, opts) = load(DEMO, "axidraw-v3");
    let (ej, pj) = plan(&drawing, &profile, &opts);
    // The demo's three layers: two pen changes, each with the pen up and the carriage home.
    assert_eq!(ej.pen_changes.iter().map(|c| c.1).collect::<Vec<_>>(), vec![2, 3]);
    for &(u, _) in &ej.pen_changes {
        let mut it = penplot::lang::ebb::Interpreter::new();
        for unit in &pj.units[..u] {
            it.apply(&parse(&String::from_utf8_lossy(unit)).unwrap());
        }
        assert!(!it.down && it.motors == [0, 0], "unit {u}: {it:?}");
    }
    // The user stops at pen 3; the resume asks for it again and finishes.
    let mut mon = StopAt { refuse: Some(3), ..StopAt::default() };
    let (r, first) = stream(&profile, &pj.units, 0, 0, EbbFaults::default(), &mut mon);
    assert_eq!(r.unwrap_err().kind, ErrorKind::Interrupted);
    assert_eq!(mon.pens, vec![2, 3]);
    assert_eq!(mon.confirmed, ej.pen_changes[1].0);
    assert!(!first.down && first.motors == [0, 0]);
    let (units, pre) = pj.from_unit(mon.confirmed);
    let mut again = StopAt::default();
    let (r, second) = stream(&profile, &units, pre, mon.confirmed, EbbFaults::default(), &mut again);
    r.unwrap();
    assert_eq!(again.pens, vec![3]);
    // The two runs drew every stroke once: together they are the whole sheet.
    let mut all = first.executed.clone();
    all.extend_from_slice(&second.executed);
    let paper = profile.paper(None).unwrap().name.clone();
    assert_eq!(check_sheet(&drawing, &profile, &paper, &all), ej.strokes);
    check_motion(&profile, &second);
}

#[test]
fn frame_traces_the_bounding_box_with_the_pen_up_and_returns_home() {
    use penplot::device::ebb::ebb_frame;
    let profile = Profile::find("axidraw-v3").unwrap();
    let l = EbbLimits::of(&profile).unwrap();
    let (mut master, mut slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = EbbSim::of(&profile);
    let t = std::thread::spawn(move || sim.run(&mut master, move || d2.load(Ordering::SeqCst)));
    let corners = [[1200, 1200], [22560, 1200], [22560, 15600], [1200, 15600]];
    let said = ebb_frame(
        &mut slave,
        corners,
        &l,
        &penplot::output::ebb::setup(&profile),
        TRAVEL,
        Duration::from_secs(2),
    )
    .unwrap();
    assert!(said.starts_with("framed (15.0, 15.0) – (282.0, 195.0) mm"), "{said}");
    done.store(true, Ordering::SeqCst);
    drop(slave);
    let sim = t.join().unwrap();
    // Every corner visited, in order, with the pen up all the way; home at the end.
    let mut it = penplot::lang::ebb::Interpreter::new();
    let mut next = 0;
    for line in sim.executed.split(|&b| b == b'\r') {
        let Ok(c) = parse(&String::from_utf8_lossy(line)) else { continue };
        it.apply(&c);
        assert!(!it.down, "the pen went down while framing");
        let p = it.xy();
        if next < 5 && [p.x as i64, p.y as i64] == corners[next % 4] {
            next += 1;
        }
    }
    assert_eq!(next, 5, "the frame's corners and its close");
    assert_eq!(sim.motors, [0, 0]);
    assert_eq!(sim.pen_down_moves, 0);
    check_motion(&profile, &sim);
}

#[test]
fn step_counters_far_outside_the_travel_are_refused_not_driven_home() {
    use penplot::device::ebb::{ebb_control, EbbAction};
    use std::io::{Read, Write};
    let profile = Profile::find("axidraw-v3").unwrap();
    let l = EbbLimits::of(&profile).unwrap();
    let (mut master, mut slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = EbbSim::of(&profile);
    let t = std::thread::spawn(move || sim.run(&mut master, move || d2.load(Ordering::SeqCst)));
    // 3 m along x: no AxiDraw's travel.
    slave.write_all(b"SM,10000,240000,240000\r").unwrap();
    let mut got = Vec::new();
    let mut b = [0u8; 64];
    while !got.windows(2).any(|w| w == b"OK") {
        if let Ok(n) = slave.read(&mut b) {
            got.extend_from_slice(&b[..n]);
        }
    }
    let e = ebb_control(&mut slave, EbbAction::Home, &l, &[], TRAVEL, Duration::from_secs(2)).unwrap_err();
    assert_eq!(e.exit_code(), 3);
    assert!(e.message.contains("outside its travel"), "{}", e.message);
    done.store(true, Ordering::SeqCst);
    drop(slave);
    let sim = t.join().unwrap();
    assert_eq!(sim.moves, 1, "nothing was sent after the refusal");
}

#[test]
fn the_simulator_catches_what_breaks_the_limits_and_refuses_what_the_firmware_refuses() {
    let profile = Profile::find("axidraw-v3").unwrap();
    PEN_CHANGES.with(|c| c.borrow_mut().clear());
    let units = |v: &[&str]| v.iter().map(|s| format!("{s}\r").into_bytes()).collect::<Vec<_>>();
    // From rest to 20,000 steps/s in 25 ms: 1.6·10⁶ steps/s², over the 172,400 allowed.
    let (r, sim) = stream(
        &profile,
        &units(&["SM,25,500,500", "SM,25,-500,-500"]),
        0,
        0,
        EbbFaults::default(),
        &mut StopAt::default(),
    );
    r.unwrap();
    assert!(sim.over_accel > 0 && sim.max_accel[0] > 172_400.0, "{sim:?}");
    // A right-angle turn at 160 mm/s (motor 1: +12,800 steps/s to −12,800): over the junction bound.
    let ramp: Vec<String> = (1..=40).map(|k| format!("SM,10,{},{}", k * 3, k * 3)).collect();
    let mut v: Vec<&str> = ramp.iter().map(String::as_str).collect();
    v.push("SM,10,128,-128");
    let (r, sim) = stream(&profile, &units(&v), 0, 0, EbbFaults::default(), &mut StopAt::default());
    r.unwrap();
    assert!(sim.over_jump > 0, "{sim:?}");
    // 100 kHz: the firmware refuses it, and so the stream fails with the reason.
    let (r, sim) =
        stream(&profile, &units(&["SM,1,100,0"]), 0, 0, EbbFaults::default(), &mut StopAt::default());
    let e = r.unwrap_err();
    assert!(e.message.contains("step rate > 25K") && e.exit_code() == 3, "{}", e.message);
    assert_eq!(sim.moves, 0);
    assert_eq!(sim.refused.len(), 1);
}

/// A faulty simulated EBB on a pseudo-terminal that `session::plot` opens by its name, as a user
/// gives `--port`: the error names the port.
fn session_fault(faults: EbbFaults) -> (Error, String) {
    let (drawing, profile, opts) = load(DEMO, "axidraw-v3");
    let (mut master, slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    let name = slave.name().unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = EbbSim { faults, ..EbbSim::of(&profile) };
    let t = std::thread::spawn(move || sim.run(&mut master, move || d2.load(Ordering::SeqCst)));
    let dir = tempfile::tempdir().unwrap();
    let req = penplot::session::PlotRequest {
        input: DEMO.into(),
        drawing,
        paper: profile.paper(None).unwrap().name.clone(),
        profile,
        options: opts,
        target: penplot::session::Target::Port(name.clone()),
        baud: None,
        flow: None,
        checkpoint: Some(dir.path().join("demo.checkpoint").to_string_lossy().into_owned()),
        resume: false,
    };
    struct Quiet;
    impl penplot::session::Observer for Quiet {}
    let e = penplot::session::plot(req, &mut Quiet).unwrap_err();
    done.store(true, Ordering::SeqCst);
    drop(slave);
    let _ = t.join();
    one_line(&e);
    (e, name)
}

#[test]
fn faults_through_a_plot_session_name_the_port() {
    for faults in [
        EbbFaults { error_at: Some(100), ..Default::default() },
        EbbFaults { reset_at: Some(150), ..Default::default() },
    ] {
        let (e, port) = session_fault(faults);
        assert_eq!(e.exit_code(), 3, "{}", e.message);
        assert!(e.message.starts_with(&format!("{port}: ")), "{}", e.message);
        assert!(e.message.contains("pen was raised"), "{}", e.message);
    }
}

// --- The pen servo (issue #31) ---

/// The maker's servo formulas (pen_handling.py `servo_init` and `PenLiftTiming.update`), written
/// out here independently of penplot's model: positions, rates per firmware cycle, and waits.
fn makers_servo(min: f64, max: f64, cycle_ms: f64, sweep_ms: f64, slope: f64, least: f64) -> [u32; 6] {
    let (up, down, raise, lower) = (60.0, 30.0, 75.0, 50.0);
    let range = max - min;
    let scale = range * (cycle_ms / 100.0) / sweep_ms;
    let d: f64 = up - down;
    let wait = |rate: f64| ((slope * d + least).powi(4) + (sweep_ms * d / rate).powi(4)).powf(0.25) as u32;
    [
        (min + range / 100.0 * up).round() as u32,
        (min + range / 100.0 * down).round() as u32,
        (scale * raise).round() as u32,
        (scale * lower).round() as u32,
        wait(raise),
        wait(lower),
    ]
}

fn profile_text(name: &str) -> String {
    let path = format!("{}/profiles/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn the_servo_model_gives_the_makers_rates_and_waits_for_both_servos() {
    use penplot::motion::servo::PenServo;
    // Standard servo: 9855–27831, a 24 ms firmware cycle, a 200 ms sweep, 2.69 ms/% + 45 ms.
    let standard = makers_servo(9855.0, 27831.0, 24.0, 200.0, 2.69, 45.0);
    assert_eq!(standard, [20641, 15248, 1618, 1079, 130, 146]);
    // Narrow-band brushless servo: 5400–12600, a 3 ms cycle, a 70 ms sweep, 1.28 ms/% + 20 ms.
    let narrow = makers_servo(5400.0, 12600.0, 3.0, 70.0, 1.28, 20.0);
    assert_eq!(narrow, [9720, 7560, 231, 154, 59, 61]);
    for name in ["axidraw-v3", "axidraw-se-a3", "axidraw-minikit"] {
        let p = Profile::find(name).unwrap();
        let s = PenServo::of(p.ebb.as_ref().unwrap());
        assert_eq!([s.up, s.down, s.rate_up, s.rate_down, s.raise_ms, s.lower_ms], standard, "{name}");
        assert_eq!((s.channels, s.pin), (8, None), "{name}: 8 channels of 3 ms, pin B1");
        // What is sent: the set-up and every pen move.
        let setup = penplot::output::ebb::setup(&p);
        for c in ["SC,4,20641\r", "SC,5,15248\r", "SC,8,8\r", "SC,11,1618\r", "SC,12,1079\r"] {
            assert!(setup.contains(&c.to_string()), "{name}: {setup:?}");
        }
        let l = EbbLimits::of(&p).unwrap();
        assert_eq!((l.pen_command(true), l.pen_command(false)), ("SP,0,146\r".into(), "SP,1,130\r".into()));
        // The narrow-band servo: its own range, cycle (SC,8,1) and pin (B2, on every SP).
        let text = profile_text(name).replace("servo = \"standard\"", "servo = \"narrow-band\"");
        let nb = Profile::parse(&text, "nb.toml").unwrap();
        let s = PenServo::of(nb.ebb.as_ref().unwrap());
        assert_eq!([s.up, s.down, s.rate_up, s.rate_down, s.raise_ms, s.lower_ms], narrow, "{name}");
        assert_eq!((s.channels, s.pin), (1, Some(2)));
        let l = EbbLimits::of(&nb).unwrap();
        assert_eq!(l.pen_command(true), "SP,0,61,2\r");
        assert!(penplot::output::ebb::setup(&nb).contains(&"SC,8,1\r".to_string()));
    }
    // Older profiles name the values themselves: they still parse, and what they give is sent.
    let old = profile_text("axidraw-v3").replace(
        "pen_pos_up = 60\n",
        "servo_up = 20641\nservo_down = 15248\nservo_rate_up = 202\nservo_rate_down = 135\npen_up_ms = 130\npen_down_ms = 146\n",
    );
    let p = Profile::parse(&old, "old.toml").unwrap();
    let s = PenServo::of(p.ebb.as_ref().unwrap());
    assert_eq!(
        [s.up, s.down, s.rate_up, s.rate_down, s.raise_ms, s.lower_ms],
        [20641, 15248, 202, 135, 130, 146]
    );
    // Rates overridden without the waits: the wait covers the firmware's sweep (5393 units at
    // 135 a 24 ms cycle: 40 cycles, 960 ms).
    let slow =
        profile_text("axidraw-v3").replace("pen_pos_up = 60\n", "servo_rate_down = 135\npen_pos_up = 60\n");
    let s = PenServo::of(Profile::parse(&slow, "slow.toml").unwrap().ebb.as_ref().unwrap());
    assert_eq!(s.lower_ms, 960);
    // Heights and rates out of range are refused, naming the key.
    for (k, v) in [("pen_pos_up = 60", "pen_pos_up = 160"), ("pen_rate_lower = 50", "pen_rate_lower = 0")] {
        let e = Profile::parse(&profile_text("axidraw-v3").replace(k, v), "bad.toml").unwrap_err();
        assert!(e.message.contains(v.split(' ').next().unwrap()), "{}", e.message);
    }
}

/// Streams EBB command lines (each without its `\r`) to the simulated EBB.
fn sim_lines(profile: &Profile, lines: &[String]) -> EbbSimReport {
    PEN_CHANGES.with(|c| c.borrow_mut().clear());
    let units: Vec<Vec<u8>> = lines.iter().map(|s| format!("{s}\r").into_bytes()).collect();
    let (r, sim) = stream(profile, &units, 0, 0, EbbFaults::default(), &mut StopAt::default());
    r.unwrap();
    sim
}

/// A host that lowers the pen with the old rates (135 a 24 ms cycle: 960 ms for the 5393 units)
/// and waits only 146 ms, then draws a 100 mm line in 2 s: the simulated sheet lacks its start.
/// penplot's own set-up and waits draw it whole.
#[test]
fn a_host_that_waits_too_little_for_the_servo_loses_the_start_of_the_stroke() {
    let profile = Profile::find("axidraw-v3").unwrap();
    let line = |setup: &[String], down: &str| {
        let mut v: Vec<String> = setup.iter().map(|s| s.trim_end().to_string()).collect();
        v.push("SP,1,130".into());
        v.push("SM,200,800,800".into()); // to (10, 0) mm
        v.push(down.into());
        for _ in 0..80 {
            v.push("SM,25,100,100".into()); // 100 mm along x at 50 mm/s
        }
        v.push("SP,1,130".into());
        v
    };
    let old: Vec<String> =
        ["EM,1,1", "SC,4,20641", "SC,5,15248", "SC,11,202", "SC,12,135"].map(String::from).into();
    let sim = sim_lines(&profile, &line(&old, "SP,0,146"));
    let drawn = penplot::lang::ebb::strokes(&sim.executed);
    assert_eq!(drawn.len(), 1);
    let start_mm = drawn[0][0].x / 80.0;
    // SP,0 comes at 330 ms (130 + 200); the pulse moves at the 40 cycle boundaries from 336 ms
    // on, the last at 336 + 39 × 24 = 1272 ms: 1272 − 330 − 146 = 796 ms into the line, 39.8 mm.
    assert!((start_mm - 49.8).abs() < 0.05, "the line was drawn from {start_mm} mm, not from 10 mm");
    assert_eq!(sim.undrawn_ms, 796);
    assert!(sim.undrawn_moves > 30);
    // penplot's set-up (the maker's rates) with its wait: drawn from its first point.
    let ours = penplot::output::ebb::setup(&profile);
    let sim = sim_lines(&profile, &line(&ours, "SP,0,146"));
    let drawn = penplot::lang::ebb::strokes(&sim.executed);
    assert_eq!(drawn.len(), 1);
    assert_eq!(drawn[0][0], Point::new(800.0, 0.0));
    assert_eq!((sim.undrawn_moves, sim.undrawn_ms), (0, 0));
    // The same rates with too short a wait lose the start again (5 cycles of 24 ms > 40 ms).
    let sim = sim_lines(&profile, &line(&ours, "SP,0,40"));
    let drawn = penplot::lang::ebb::strokes(&sim.executed);
    assert!(drawn[0][0].x > 800.0 + 2.0 * 80.0 * 50.0 / 1000.0, "{:?}", drawn[0][0]);
    assert!(sim.undrawn_ms > 0);
}

/// The fraction of the drawing's strokes whose drawn line starts within a step of the stroke's
/// first point, plotting `path` on `profile`.
fn drawn_from_first_point(path: &str, profile: &Profile, device: &str) -> (usize, usize) {
    let opts = options(device);
    let (drawing, _) = job::load(path, &opts).unwrap();
    let (_, pj) = plan(&drawing, profile, &opts);
    let mut mon = StopAt::default();
    let (r, sim) = stream(profile, &pj.units, 0, 0, EbbFaults::default(), &mut mon);
    r.unwrap();
    let paper = profile.paper(None).unwrap();
    let map = PlotterMap::new(profile, paper, drawing.page);
    let sheet = penplot::session::drawn_sheet(profile, &map, drawing.page, &sim.executed);
    let drawn: Vec<Point> = sheet.paths().map(|s| s.points[0]).collect();
    // The strokes plotted: those that do not round to a single step.
    let r = |q: Point| {
        let d = map.to_device(q);
        [d.x.round() as i64, d.y.round() as i64]
    };
    let strokes: Vec<Point> = drawing
        .paths()
        .filter(|p| p.points.iter().any(|q| r(*q) != r(p.points[0])))
        .map(|p| p.points[0])
        .collect();
    let first =
        strokes.iter().filter(|q| drawn.iter().any(|d| (*d - **q).length() <= profile.unit_mm)).count();
    (first, strokes.len())
}

#[test]
fn the_demo_and_multi_skull_are_drawn_from_every_strokes_first_point_and_the_old_rates_were_not() {
    for (path, device) in [(DEMO, "axidraw-v3"), (SKULL, "axidraw-se-a3")] {
        let profile = Profile::find(device).unwrap();
        let (first, all) = drawn_from_first_point(path, &profile, device);
        assert_eq!(first, all, "{path}: {first} of {all} strokes drawn from their first point");
        // The rates of the narrow-band cycle on the standard servo (penplot before issue #31).
        let old = profile_text(device)
            .replace("pen_pos_up = 60\n", "servo_rate_up = 202\nservo_rate_down = 135\npen_up_ms = 130\npen_down_ms = 146\npen_pos_up = 60\n");
        let old = Profile::parse(&old, "old.toml").unwrap();
        let (before, all) = drawn_from_first_point(path, &old, device);
        eprintln!(
            "{path}: drawn from the first point: {before} of {all} strokes with the old rates, {first} now"
        );
        assert!(
            before * 10 < all,
            "{path}: {before} of {all} drawn from their first point with the old rates"
        );
    }
    // The narrow-band servo (its own range, a 3 ms cycle on pin B2): drawn whole too.
    let text = profile_text("axidraw-v3").replace("servo = \"standard\"", "servo = \"narrow-band\"");
    let nb = Profile::parse(&text, "nb.toml").unwrap();
    let (first, all) = drawn_from_first_point(DEMO, &nb, "axidraw-v3");
    assert_eq!(first, all, "narrow-band: {first} of {all}");
}

/// `stats --device axidraw-v3` is what the machine takes: the moves and every pen wait.
#[test]
fn stats_on_an_axidraw_count_every_pen_wait() {
    let (drawing, profile, opts) = load(DEMO, "axidraw-v3");
    let ej = job::to_ebb_for(&drawing, &profile, &opts).unwrap();
    let (mut moves_ms, mut lowered, mut raised) = (0u64, 0u64, 0u64);
    for line in ej.text.split('\r') {
        match parse(line) {
            Ok(Command::Sm { ms, .. }) => moves_ms += ms as u64,
            Ok(Command::Sp { up: false, ms, .. }) => {
                assert_eq!(ms, 146);
                lowered += 1;
            }
            Ok(Command::Sp { up: true, ms, .. }) => {
                assert_eq!(ms, 130);
                raised += 1;
            }
            _ => {}
        }
    }
    assert_eq!(lowered, ej.strokes as u64);
    let t = job::stats(&drawing, &opts).unwrap().plot_time_s.unwrap();
    let expected = (moves_ms + lowered * 146 + raised * 130) as f64 / 1000.0;
    assert!((t - expected).abs() < 1e-9, "stats {t} s, moves and waits {expected} s");
    // A slower pen (lowering at 25 %) waits longer on every stroke, and stats says so.
    let dir = tempfile::tempdir().unwrap();
    let slow = dir.path().join("slow.toml");
    std::fs::write(&slow, profile_text("axidraw-v3").replace("pen_rate_lower = 50", "pen_rate_lower = 25"))
        .unwrap();
    let opts = Options { device: Some(slow.to_string_lossy().into_owned()), ..opts };
    let t2 = job::stats(&drawing, &opts).unwrap().plot_time_s.unwrap();
    // The maker's wait at 25 %: (125.7⁴ + 240⁴)^¼ = 244.4, 244 ms; but the rate, 21.5712 × 25 =
    // 539 a cycle, sweeps the 5393 units in 11 cycles of 24 ms: 264 ms, the wait penplot takes.
    let makers = ((2.69f64 * 30.0 + 45.0).powi(4) + (200.0f64 * 30.0 / 25.0).powi(4)).powf(0.25) as u64;
    assert_eq!(makers, 244);
    let rate = (17976.0f64 * 0.24 / 200.0 * 25.0).round() as u64;
    let wait = makers.max(5393u64.div_ceil(rate) * 24);
    assert_eq!(wait, 264);
    assert!((t2 - t - lowered as f64 * (wait - 146) as f64 / 1000.0).abs() < 1e-9, "{t2} vs {t}");
}

// --- The simulator a client cannot tell from the board (issue #32) ---

/// Reads from `port` until `want` lines have come (each ended by `\n`), or fails after 5 s.
fn read_lines(port: &mut TTYPort, want: usize) -> String {
    let mut got = Vec::new();
    let limit = std::time::Instant::now() + Duration::from_secs(5);
    let mut b = [0u8; 256];
    while got.iter().filter(|&&c| c == b'\n').count() < want {
        assert!(std::time::Instant::now() < limit, "no answer: {:?}", String::from_utf8_lossy(&got));
        match std::io::Read::read(port, &mut b) {
            Ok(n) => got.extend_from_slice(&b[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("{e}"),
        }
    }
    String::from_utf8_lossy(&got).into_owned()
}

/// `penplot simulate` (session::serve) goes on while a host holds the port open, however long it
/// is silent, and ends `--idle` after the host closes it. The rule itself is checked over a
/// minute of simulated time in `Hold`'s own test; here a real pseudo-terminal: a host that holds
/// the port through a pause ten times the idle time is still answered, and once it closes the
/// port the simulator ends.
#[test]
fn the_served_simulator_stays_up_while_the_port_is_held_open_and_ends_once_it_is_closed() {
    let profile = Profile::find("axidraw-v3").unwrap();
    let req = penplot::session::ServeRequest {
        paper: profile.paper(None).unwrap().name.clone(),
        profile,
        link: None,
        idle_s: 0.05,
        speed: 1000.0,
    };
    let (tx, rx) = std::sync::mpsc::channel();
    let server =
        std::thread::spawn(move || penplot::session::serve(&req, |name| tx.send(name.to_string()).unwrap()));
    let name = rx.recv().unwrap();
    let mut port =
        TTYPort::open(&serialport::new(&name, 115_200).timeout(Duration::from_millis(20))).unwrap();
    std::io::Write::write_all(&mut port, b"V\r").unwrap();
    assert!(read_lines(&mut port, 1).contains("Firmware Version 2.8.1"));
    // A person at a pen change: the port held open, nothing sent for 10 × the idle time (the
    // scenario itself, not a wait for the simulator; the rule over a minute is `Hold`'s test).
    std::thread::sleep(Duration::from_millis(500));
    assert!(!server.is_finished(), "the simulator ended while the port was held open");
    std::io::Write::write_all(&mut port, b"QM\r").unwrap();
    assert!(read_lines(&mut port, 1).contains("QM,0,0,0,0"));
    // The host closes the port: the simulator ends (after --idle), with what it was sent.
    drop(port);
    let served = server.join().unwrap().unwrap();
    let executed = String::from_utf8_lossy(&served.drawn.bytes).into_owned();
    assert!(executed.contains("V\r") && executed.contains("QM\r"), "{executed:?}");
}

/// The Python with plotink 1.14.3 and pyserial: `$PLOTINK_PYTHON`, else the venv `.ci/run` makes
/// in `target/plotink-venv`.
fn plotink_python() -> String {
    if let Ok(p) = std::env::var("PLOTINK_PYTHON") {
        return p;
    }
    let venv = concat!(env!("CARGO_MANIFEST_DIR"), "/target/plotink-venv/bin/python");
    assert!(
        std::path::Path::new(venv).exists(),
        "no Python with plotink: make one (python3 -m venv target/plotink-venv && target/plotink-venv/bin/pip install plotink==1.14.3 pyserial) or set PLOTINK_PYTHON"
    );
    venv.to_string()
}

/// Evil Mad Scientist's own library, plotink 1.14.3, drives the simulated EBB as the AxiDraw
/// software does (tests/clients/plotink_client.py): version, voltage, nickname, layer variable,
/// motor enables through PI, QE, QG, QR, QB, I, A, MR, PO/PD/PI, SE, S2, the servo set-up, pen
/// up and down, XM, LM, SM, HM, QS, QM, ES: nothing refused, every answer as the board gives it,
/// and the square it draws lands at 80 steps/mm on the simulated sheet.
#[test]
#[ignore = "needs python3 with plotink 1.14.3 and pyserial from PyPI; run by .ci/run"]
fn plotink_drives_the_simulated_ebb_as_the_axidraw_software_does() {
    let python = plotink_python();
    let profile = Profile::find("axidraw-v3").unwrap();
    let (mut master, slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    let name = slave.name().unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = EbbSim::of(&profile);
    let t = std::thread::spawn(move || sim.run(&mut master, move || d2.load(Ordering::SeqCst)));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/clients/plotink_client.py");
    let out = std::process::Command::new(&python).args([script, &name]).output().unwrap();
    done.store(true, Ordering::SeqCst);
    drop(slave);
    let sim = t.join().unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{said}{}", String::from_utf8_lossy(&out.stderr));
    assert!(said.contains("every call answered"), "{said}");
    eprintln!("{said}");
    let checks = said.lines().filter(|l| l.starts_with("ok ")).count();
    assert!(checks >= 34, "only {checks} checks ran: {said}");
    assert!(sim.refused.is_empty(), "refused: {:?}", sim.refused);
    // The square: (10, 10) → (30, 10) → (30, 30) → (10, 30) → (10, 10) mm at 80 steps/mm.
    let drawn = penplot::lang::ebb::strokes(&sim.executed);
    let mm: Vec<Vec<(f64, f64)>> =
        drawn.iter().map(|s| s.iter().map(|p| (p.x / 80.0, p.y / 80.0)).collect()).collect();
    assert_eq!(mm, vec![vec![(10.0, 10.0), (30.0, 10.0), (30.0, 30.0), (10.0, 30.0), (10.0, 10.0)]]);
    assert_eq!((sim.undrawn_moves, sim.motors), (0, [0, 0]));
}
