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
const SKULL: &str = "/work/shared/corpus/svg/vpype/benchmark/multi_skull.svg";

fn skull() -> Option<String> {
    let alt = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/corpus/svg/vpype/benchmark/multi_skull.svg");
    for p in [alt, SKULL] {
        if std::path::Path::new(p).exists() {
            return Some(p.to_string());
        }
    }
    eprintln!("skipped: multi_skull.svg is not in ../shared/corpus (the corpus is not vendored)");
    None
}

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
    if let Some(p) = skull() {
        full_run(&p, "axidraw-se-a3");
    }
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
    let Some(p) = skull() else { return };
    // multi_skull is an A3 page; the AxiDraw V3 travels 300 × 218 mm.
    let opts = options("axidraw-v3");
    let (d, _) = job::load(&p, &opts).unwrap();
    let e = job::to_ebb_for(&d, &Profile::find("axidraw-v3").unwrap(), &opts).unwrap_err();
    assert_eq!(e.exit_code(), 1);
    one_line(&e);
    assert!(e.message.contains("beyond") && e.message.contains("--fit"), "{}", e.message);
    // And through the command line: exit code 1, one line on stderr, no sheet written.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.svg");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", &p, "--device", "axidraw-v3", "--simulate"])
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
    assert!(e.message.contains("step rate too high") && e.exit_code() == 3, "{}", e.message);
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
