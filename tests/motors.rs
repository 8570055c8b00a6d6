//! The simulated HP-GL plotter moves motors: the demo streamed to it, over a real pseudo-terminal,
//! is carried out step by step (Bresenham's DDA, each step timed on the move's velocity profile),
//! and what its steps drew, how long its own clock says it took and how fast each motor stepped
//! are checked against the job, the plot-time model and the profile.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

use penplot::device::{stream_units, Motors, PlotJob, SimConfig, SimReport, Simulator, StreamOptions};
use penplot::input::parse_hpgl;
use penplot::profile::Profile;
use serialport::{SerialPort, TTYPort};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The demo as HP-GL for `device`, with the model's plot time for it.
fn demo(device: &str) -> (Vec<u8>, f64, Profile) {
    let profile = Profile::find(device).unwrap();
    let opts = penplot::job::Options { optimize: true, device: Some(device.into()), ..Default::default() };
    let (d, _) =
        penplot::job::load(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml"), &opts).unwrap();
    let (data, _) = penplot::job::to_hpgl_for(&d, &profile, &opts).unwrap();
    let t = penplot::job::plot_time(&d, &data, &profile);
    (data, t, profile)
}

/// Streams `data` to a simulated plotter with `profile`'s motors, `speedup` times faster than it.
fn plot(data: &[u8], profile: &Profile, speedup: f64) -> SimReport {
    let (mut master, mut slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(2)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let mut cfg = SimConfig::new(profile.serial.buffer, 1e6, "7475A");
    cfg.motors = Some(Motors { unit_mm: profile.unit_mm, speed: profile.speed.clone(), speedup });
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = std::thread::spawn(move || Simulator::new(cfg).run(&mut master, || d2.load(Ordering::SeqCst)));
    let job = PlotJob::hpgl(data, 256);
    let opts = StreamOptions { reserve: profile.serial.reserve, ..StreamOptions::default() };
    stream_units(&mut slave, &job.units, 0, 0, &opts, &mut penplot::device::Quiet).unwrap();
    done.store(true, Ordering::SeqCst);
    sim.join().unwrap()
}

#[test]
fn the_demo_is_drawn_by_the_steps_in_the_models_time_within_the_profiles_speeds() {
    for device in ["hp7475a", "draftmaster"] {
        let (data, model_s, profile) = demo(device);
        // The plotter's own clock does not depend on how fast the wall clock lets it run.
        let rep = plot(&data, &profile, 500.0);
        let c = &rep.carriage;
        assert!(!rep.overflowed, "{device}");
        // What the steps drew is the job, to the step (the job's coordinates are whole units).
        let want = parse_hpgl(&data).strokes;
        let got = parse_hpgl(&c.drawn).strokes;
        assert_eq!(got.len(), want.len(), "{device}: strokes");
        for ((gp, g), (wp, w)) in got.iter().zip(&want) {
            assert_eq!((gp, g.len()), (wp, w.len()), "{device}: pen and points");
            for (p, q) in g.iter().zip(w) {
                assert!((p.x - q.x).abs() <= 1.0 && (p.y - q.y).abs() <= 1.0, "{device}: {p:?} vs {q:?}");
            }
        }
        // Every step was taken: each motor's count is the sum of its moves' lengths in units.
        let mut hp = penplot::lang::hpgl::Interpreter::new();
        let mut expect = [0u64; 2];
        let mut at = [0i64; 2];
        for &b in &data {
            hp.feed(b, &mut |e| {
                if let penplot::lang::hpgl::Event::Move { to, .. } = e {
                    let t = [to.x.round() as i64, to.y.round() as i64];
                    expect[0] += (t[0] - at[0]).unsigned_abs();
                    expect[1] += (t[1] - at[1]).unsigned_abs();
                    at = t;
                }
            });
        }
        assert_eq!(c.steps, expect, "{device}");
        assert_eq!(c.position, at, "{device}: the carriage ends where the job does");
        // No motor ever stepped faster than the fastest the profile allows along its axis.
        let sp = &profile.speed;
        for i in 0..2 {
            let mut v = sp.pen_down_mm_s.max(sp.pen_up_mm_s);
            if let Some(ax) = sp.axis_mm_s {
                v = v.min(ax[i]);
            }
            let limit = v / profile.unit_mm;
            assert!(
                c.max_step_rate[i] <= limit * (1.0 + 1e-9),
                "{device}: motor {i}: {} > {limit}",
                c.max_step_rate[i]
            );
            assert!(c.max_step_rate[i] > 0.5 * limit, "{device}: motor {i} reached {}", c.max_step_rate[i]);
        }
        // The plotter's clock agrees with the plot-time model.
        let diff = c.seconds / model_s - 1.0;
        println!("{device}: plotter {:.2} s, model {model_s:.2} s ({:+.2} %)", c.seconds, 100.0 * diff);
        assert!(
            diff.abs() < 0.02,
            "{device}: the plotter took {:.2} s, the model says {model_s:.2} s",
            c.seconds
        );
    }
}

/// The demo streamed to the simulated Marlin with motors (its queue planned ahead as the firmware
/// plans it): every line carried out in order, the carriage where the job ends to the step, and
/// the machine's clock against the plot-time model.
#[test]
fn marlin_carries_the_demo_out_in_the_models_time() {
    // The profile's corners are stops; at a junction deviation of 0.02 mm the queue's look-ahead
    // decides the speed through them, planned again as each move starts.
    let mut cornering = Profile::find("marlin").unwrap();
    cornering.speed.junction_deviation_mm = Some(0.02);
    for profile in [Profile::find("marlin").unwrap(), cornering] {
        marlin_demo(&profile);
    }
}

fn marlin_demo(profile: &Profile) {
    use penplot::device::{stream_marlin, MarlinMotors, MarlinSim};
    let opts = penplot::job::Options { optimize: true, device: Some("marlin".into()), ..Default::default() };
    let (d, _) =
        penplot::job::load(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml"), &opts).unwrap();
    let (code, _) = penplot::job::to_gcode(&d, &opts).unwrap();
    let model_s = penplot::job::plot_time(&d, &code, profile);
    let text = String::from_utf8(code).unwrap();
    let (mut master, mut slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(2)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let motors = MarlinMotors::of(profile, 500.0);
    let sim = MarlinSim { corrupt_every: 0, seed: 0, faults: Default::default(), motors: Some(motors) };
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let th = std::thread::spawn(move || sim.run_motors(&mut master, || d2.load(Ordering::SeqCst)));
    stream_marlin(&mut slave, &text, Duration::from_secs(10), |_, _| {}).unwrap();
    done.store(true, Ordering::SeqCst);
    let out = th.join().unwrap().unwrap();
    let mut lines: Vec<&str> =
        text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with(';')).collect();
    // The stream ends with its own `M400`: done once the last move is.
    lines.push("M400");
    assert!(out.executed == lines, "every line, once, in order");
    // The carriage is where the job's last move ends, in whole steps (µm).
    let plot = penplot::input::parse_gcode(&text, profile.gcode.as_ref());
    let last = plot.strokes.iter().flat_map(|s| s.iter()).last().copied();
    assert!(last.is_some());
    let home = [0i64, 0]; // the demo's G-code ends with `G0 X0 Y0`
    assert_eq!(out.carriage.position, home);
    let diff = out.carriage.seconds / model_s - 1.0;
    let jd = profile.speed.junction_deviation_mm.unwrap_or(0.0);
    println!(
        "marlin (junction deviation {jd} mm): machine {:.2} s, model {model_s:.2} s ({:+.2} %)",
        out.carriage.seconds,
        100.0 * diff
    );
    assert!(
        diff.abs() < 0.02,
        "the machine took {:.2} s, the model says {model_s:.2} s",
        out.carriage.seconds
    );
}

/// What a Marlin's motors draw of `program`, sent in one write as a host that does not wait
/// would, the strokes in micrometres.
fn marlin_draws(program: &str) -> Vec<Vec<(i64, i64)>> {
    use penplot::device::{MarlinMotors, MarlinSim};
    use std::io::{Read, Write};
    let profile = Profile::find("marlin").unwrap();
    let (mut master, mut slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(2)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let sim = MarlinSim {
        corrupt_every: 0,
        seed: 0,
        faults: Default::default(),
        motors: Some(MarlinMotors::of(&profile, 100.0)),
    };
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let th = std::thread::spawn(move || sim.run_motors(&mut master, || d2.load(Ordering::SeqCst)));
    slave.write_all(program.as_bytes()).unwrap();
    // Every line answered (the last, M400, once the moves are done).
    let lines = program.lines().filter(|l| !l.trim().is_empty()).count();
    let (mut got, mut oks, mut buf) = (Vec::new(), 0, [0u8; 256]);
    while oks < lines {
        match slave.read(&mut buf) {
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("{e}"),
        }
        oks = String::from_utf8_lossy(&got).lines().filter(|l| l.starts_with("ok")).count();
    }
    done.store(true, Ordering::SeqCst);
    let out = th.join().unwrap().unwrap();
    parse_hpgl(&out.carriage.drawn)
        .strokes
        .iter()
        .map(|(_, pts)| pts.iter().map(|p| (p.x.round() as i64, p.y.round() as i64)).collect())
        .collect()
}

/// Marlin turns the servo as it reads `M280` (Marlin/src/gcode/control/M280.cpp: no
/// `planner.synchronize()` outside POLARGRAPH builds), not after the moves before it: the
/// simulated Marlin does the same, so a program that lowers the pen straight after a travel
/// inks the travel; the profile's pen lines wait with `M400` first, and its G-code draws
/// exactly its strokes.
#[test]
fn marlin_turns_the_servo_as_it_reads_m280_so_the_profiles_pen_lines_wait_with_m400() {
    let unsynced =
        "G21\nG90\nG0 X10 Y10\nM280 P0 S30\nG4 P200\nG1 X100 Y10 F3000\nM280 P0 S90\nG4 P200\nM400\n";
    assert_eq!(
        marlin_draws(unsynced),
        vec![vec![(0, 0), (10_000, 10_000)]],
        "the travel is inked, the stroke is not"
    );
    let synced = "G21\nG90\nG0 X10 Y10\nM400\nM280 P0 S30\nG4 P200\nG1 X100 Y10 F3000\nM400\nM280 P0 S90\nG4 P200\nM400\n";
    assert_eq!(marlin_draws(synced), vec![vec![(10_000, 10_000), (100_000, 10_000)]]);
    let profile = Profile::find("marlin").unwrap();
    let dialect = profile.gcode.as_ref().unwrap();
    assert_eq!(dialect.pen_down, ["M400", "M280 P0 S30"]);
    assert_eq!(dialect.pen_up, ["M400", "M280 P0 S90"]);
}
