//! Streaming HP-GL over a real pseudo-terminal to the simulated plotter.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

mod common;

use penplot::device::{stream_hpgl, SimConfig, Simulator, StreamOptions};
use penplot::input::parse_hpgl;
use serialport::{SerialPort, TTYPort};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// A pseudo-terminal pair: the device's end (2 ms read timeout) and the host's (5 ms).
fn pty() -> (TTYPort, TTYPort) {
    let (mut master, mut slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(2)).unwrap();
    slave.set_timeout(Duration::from_millis(5)).unwrap();
    (master, slave)
}

fn demo_hpgl() -> Vec<u8> {
    let opts = penplot::job::Options { optimize: true, ..Default::default() };
    let (d, _) =
        penplot::job::load(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml"), &opts).unwrap();
    penplot::job::to_hpgl(&d, &opts).unwrap().0
}

fn run(
    data: &[u8],
    buffer: usize,
    rate: f64,
    reserve: usize,
) -> (penplot::device::StreamReport, penplot::device::SimReport) {
    let (mut master, mut slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(5)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = std::thread::spawn(move || {
        Simulator::new(SimConfig::new(buffer, rate, "7475A")).run(&mut master, || d2.load(Ordering::SeqCst))
    });
    let opts = StreamOptions { reserve, ..StreamOptions::default() };
    let rep = stream_hpgl(&mut slave, data, &opts, |_, _| {}).unwrap();
    done.store(true, Ordering::SeqCst);
    let simrep = sim.join().unwrap();
    (rep, simrep)
}

#[test]
fn buffer_query_streaming_draws_exactly_what_was_sent() {
    let data = demo_hpgl();
    // A plotter consuming 20 kB/s (fast, for the test) with the 7475A's 1024-byte buffer.
    let (rep, sim) = run(&data, 1024, 20_000.0, 128);
    assert!(!sim.overflowed);
    assert!(sim.max_fill <= 1024 - 128 + 1, "{}", sim.max_fill);
    assert!(rep.queries > 1);
    let sent = parse_hpgl(&data);
    let plotted = parse_hpgl(&sim.plotted);
    assert_eq!(sent.strokes, plotted.strokes);
}

#[test]
fn long_instructions_are_split_at_coordinate_pairs() {
    let mut data = b"IN;SP1;PU0,0;PR;PD".to_vec();
    for i in 0..2000 {
        data.extend_from_slice(format!("{},{},", i % 7, -(i % 5)).as_bytes());
    }
    data.extend_from_slice(b"1,1PU;SP0;");
    let (_, sim) = run(&data, 256, 50_000.0, 64);
    assert!(!sim.overflowed);
    assert_eq!(parse_hpgl(&data).strokes, parse_hpgl(&sim.plotted).strokes);
}

#[test]
fn plot_to_the_simulator_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plotted.svg");
    let root = env!("CARGO_MANIFEST_DIR");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args([
            "plot",
            "examples/demo.toml",
            "--device",
            "hp7475a",
            "--simulate",
            out.to_str().unwrap(),
            "--speed",
            "50",
        ])
        .current_dir(root)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(&out).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 15);
    // A wrong port is a device failure: one line naming the port, exit code 3.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", "examples/demo.toml", "--device", "hp7475a", "--port", "/dev/penplot-no-such-port"])
        .current_dir(root)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/dev/penplot-no-such-port") && err.trim_end().lines().count() == 1, "{err}");
}

#[test]
fn grbl_character_counting_never_overflows_and_draws_what_was_sent() {
    use penplot::device::{stream_grbl, GrblSim};
    let opts =
        penplot::job::Options { optimize: true, device: Some("grbl-servo".into()), ..Default::default() };
    let (d, _) =
        penplot::job::load(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml"), &opts).unwrap();
    let code = String::from_utf8(penplot::job::to_gcode(&d, &opts).unwrap().0).unwrap();
    let (mut master, mut slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    slave.set_timeout(Duration::from_millis(10)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    // Grbl 1.1h with the profile's settings, its clock 100 times faster than real time.
    let grbl = GrblSim::of(&penplot::profile::Profile::find("grbl-servo").unwrap(), 100.0);
    let sim = std::thread::spawn(move || grbl.run(&mut master, || d2.load(Ordering::SeqCst)));
    let rep = stream_grbl(&mut slave, &code, Duration::from_secs(5), |_, _| {}).unwrap();
    done.store(true, Ordering::SeqCst);
    let s = sim.join().unwrap();
    assert!(!s.overflowed);
    let sent: Vec<&str> =
        code.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with(';')).collect();
    assert_eq!(s.executed, sent);
    assert_eq!(rep.lines, sent.len());
    let profile = penplot::profile::Profile::find("grbl-servo").unwrap();
    let a = penplot::input::parse_gcode(&code, profile.gcode.as_ref());
    let b = penplot::input::parse_gcode(&s.executed.join("\n"), profile.gcode.as_ref());
    assert_eq!(a.strokes, b.strokes);
}

#[test]
fn marlin_resends_corrupted_lines_over_fifty_seeded_runs() {
    use penplot::device::{numbered, stream_marlin, MarlinSim};
    // The checksum is the XOR of every byte before `*`.
    assert_eq!(numbered(3, "G1 X1"), format!("N3 G1 X1*{}\n", b"N3 G1 X1".iter().fold(0u8, |a, b| a ^ b)));
    let code: String = (0..60).map(|i| format!("G1 X{} Y{}\n", i, i * 2)).collect();
    let expect: Vec<String> = code.lines().map(str::to_string).collect();
    let mut resent_total = 0;
    for seed in 0..50u64 {
        let (mut master, mut slave) = pty();
        let done = Arc::new(AtomicBool::new(false));
        let d2 = done.clone();
        let sim = std::thread::spawn(move || {
            MarlinSim { corrupt_every: 8, seed, faults: Default::default(), motors: None }
                .run(&mut master, || d2.load(Ordering::SeqCst))
        });
        let rep = stream_marlin(&mut slave, &code, Duration::from_secs(5), |_, _| {}).unwrap();
        done.store(true, Ordering::SeqCst);
        let executed = sim.join().unwrap();
        // Nothing lost, nothing done twice.
        assert_eq!(executed, expect, "seed {seed}");
        resent_total += rep.resent;
    }
    assert!(resent_total > 50, "corruption exercised the resend path ({resent_total} resends)");
}

#[test]
fn marlin_that_always_asks_to_resend_ends_the_stream() {
    use penplot::device::{stream_marlin, MarlinSim};
    // Every line corrupted: Marlin asks for the same line for ever. The streamer gives up after a
    // bounded streak, with a device error naming the line.
    let code: String = (0..10).map(|i| format!("G1 X{i} Y{i}\n")).collect();
    let (mut master, mut slave) = pty();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = std::thread::spawn(move || {
        MarlinSim { corrupt_every: 1, seed: 7, faults: Default::default(), motors: None }
            .run(&mut master, || d2.load(Ordering::SeqCst))
    });
    let e = stream_marlin(&mut slave, &code, Duration::from_secs(5), |_, _| {}).unwrap_err();
    done.store(true, Ordering::SeqCst);
    let executed = sim.join().unwrap();
    assert!(executed.is_empty(), "{executed:?}");
    assert_eq!(e.exit_code(), 3);
    assert!(
        e.message.contains("resend line") && e.message.contains("times without progress"),
        "{}",
        e.message
    );
}

#[test]
fn simulate_command_serves_a_real_port_that_plot_opens() {
    for device in ["hp7475a", "grbl-servo", "marlin"] {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("plotter");
        let out = dir.path().join("sim.svg");
        let root = env!("CARGO_MANIFEST_DIR");
        let mut sim = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
            .args([
                "simulate",
                "--device",
                device,
                "--pty",
                link.to_str().unwrap(),
                "--render",
                out.to_str().unwrap(),
                "--idle",
                "1",
                "--speed",
                "50",
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // The simulator says it listens once its link is made: wait for that line.
        let mut said = String::new();
        let mut err = std::io::BufReader::new(sim.stderr.take().unwrap());
        std::io::BufRead::read_line(&mut err, &mut said).unwrap();
        assert!(said.contains("listening") && link.exists(), "{device}: {said}");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
            .args(["plot", "examples/demo.toml", "--device", device, "--port", link.to_str().unwrap()])
            .current_dir(root)
            .output()
            .unwrap();
        assert!(o.status.success(), "{device}: {}", String::from_utf8_lossy(&o.stderr));
        let status = sim.wait().unwrap();
        assert!(status.success(), "{device}");
        let svg = std::fs::read_to_string(&out).unwrap();
        assert_eq!(svg.matches("<polyline").count(), 15, "{device}");
    }
}

/// Waits until `path` exists: the event a plot's checkpoint marks (polling the file system, which
/// has no notification here; bounded so a plot that never confirms fails the test, and failing at
/// once when `child`, the plot, ends first).
fn wait_for_file(path: &std::path::Path, child: &mut std::process::Child) {
    let limit = std::time::Instant::now() + Duration::from_secs(60);
    while !path.exists() {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut e, &mut err);
            }
            panic!("the plot ended ({status}) before {} appeared: {err}", path.display());
        }
        assert!(std::time::Instant::now() < limit, "{} never appeared", path.display());
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Runs `penplot` with `args` in the crate's root.
fn penplot(args: &[&str], cwd: &std::path::Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_penplot")).args(args).current_dir(cwd).output().unwrap()
}

#[test]
fn ctrl_c_stops_cleanly_and_resume_finishes_the_drawing() {
    interrupt_and_resume("hp7475a", "9600", None);
}

#[test]
fn an_interrupted_hpgl2_pe_plot_resumes_to_the_whole_drawing() {
    // The DraftMaster takes PE-encoded HP-GL/2: a third of the bytes, so a slower line keeps the
    // plot long enough to interrupt, and a small buffer (its profile with 512 bytes, as a file) has
    // the plotter confirm as it goes rather than take the whole job at once.
    let profile = include_str!("../profiles/draftmaster.toml")
        .replace("buffer = 25600", "buffer = 512")
        .replace("reserve = 512", "reserve = 128");
    assert!(profile.contains("buffer = 512"));
    interrupt_and_resume("draftmaster", "2400", Some(profile));
}

/// Plots the demo on a simulated `device` (or its `profile` text, written to a file) at `baud`,
/// interrupts it with SIGINT once the plotter has confirmed something, resumes, and checks the sheet
/// holds every segment of the drawing.
fn interrupt_and_resume(device: &str, baud: &str, profile: Option<String>) {
    let dir = tempfile::tempdir().unwrap();
    let device = match profile {
        Some(text) => {
            let path = dir.path().join(format!("{device}.toml"));
            std::fs::write(&path, text).unwrap();
            path.to_str().unwrap().to_string()
        }
        None => device.to_string(),
    };
    let device = device.as_str();
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml");
    let out = dir.path().join("plotted.svg");
    // Interrupt it once the plotter has confirmed something (the checkpoint appears; it is
    // written at most every 0.5 s).
    let checkpoint = dir.path().join(penplot::session::default_checkpoint(demo));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", demo, "--device", device, "--baud", baud, "--simulate", out.to_str().unwrap()])
        // The simulated plotter moves its motors: four times its speed puts a few strokes on the
        // sheet by the time the first checkpoint is written (half a second in), not all of them.
        .args(["--speed", "4"])
        .current_dir(dir.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_file(&checkpoint, &mut child);
    let killed = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{device}: {err}");
    assert!(err.contains("stopped by Ctrl-C") && err.contains("--resume"), "{err}");
    let cp = std::fs::read_to_string(&checkpoint).unwrap();
    assert!(cp.contains("confirmed = ") && !cp.contains("confirmed = 0\n"), "{cp}");
    // The pen was put away after the abort (the sheet is what the plotter's motors and pen did,
    // and a pen goes back to its stall only lifted): it ends with SP0.
    let sheet = std::fs::read(dir.path().join("plotted.svg.sheet")).unwrap();
    assert!(
        sheet.ends_with(b";SP0;"),
        "{}",
        String::from_utf8_lossy(&sheet[sheet.len().saturating_sub(40)..])
    );
    let first = std::fs::read_to_string(&out).unwrap().matches("<polyline").count();
    assert!(first > 0 && first < 15, "{first} strokes before the interruption");
    // Resume: the sheet then holds every segment of the demo.
    let o = penplot(
        &[
            "plot",
            demo,
            "--device",
            device,
            "--baud",
            baud,
            "--simulate",
            out.to_str().unwrap(),
            "--resume",
            "--speed",
            "20",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{device}: {}", String::from_utf8_lossy(&o.stderr));
    assert!(!checkpoint.exists(), "a finished plot leaves no checkpoint");
    let opts = penplot::job::Options { optimize: true, device: Some(device.into()), ..Default::default() };
    let (d, _) = penplot::job::load(demo, &opts).unwrap();
    let sent = penplot::job::to_hpgl(&d, &opts).unwrap().0;
    let seg = |data: &[u8]| -> std::collections::HashSet<[i64; 4]> {
        parse_hpgl(data)
            .strokes
            .iter()
            .flat_map(|s| {
                s.1.windows(2)
                    .map(|w| {
                        let (a, b) = ([w[0].x as i64, w[0].y as i64], [w[1].x as i64, w[1].y as i64]);
                        if a <= b {
                            [a[0], a[1], b[0], b[1]]
                        } else {
                            [b[0], b[1], a[0], a[1]]
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let sheet = std::fs::read(dir.path().join("plotted.svg.sheet")).unwrap();
    assert_eq!(seg(&sheet), seg(&sent), "{device}: the resumed sheet is the drawing");
    // Resuming a finished job is a clear error.
    let o = penplot(
        &["plot", demo, "--device", device, "--baud", baud, "--simulate", out.to_str().unwrap(), "--resume"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no checkpoint"));
}

/// A fake device on the master side of a pty: answers with `reply` to whatever it reads, and records
/// everything it received.
fn fake_device(
    reply: impl Fn(&[u8]) -> Vec<u8> + Send + 'static,
) -> (String, std::thread::JoinHandle<Vec<u8>>, Arc<AtomicBool>) {
    let (master, slave) = TTYPort::pair().unwrap();
    // penplot opens the port by name, exclusively: the pair's own end must be closed.
    let name = slave.name().unwrap();
    drop(slave);
    // Plain reads of the master: unlike a serial port's, they still return what the other end
    // wrote just before it closed.
    use std::os::fd::{FromRawFd, IntoRawFd};
    // SAFETY: the descriptor comes from `into_raw_fd`, so this File is its only owner.
    let mut master = unsafe { std::fs::File::from_raw_fd(master.into_raw_fd()) };
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let h = std::thread::spawn(move || {
        let mut got = Vec::new();
        let mut b = [0u8; 256];
        loop {
            match std::io::Read::read(&mut master, &mut b) {
                Ok(n) => {
                    got.extend_from_slice(&b[..n]);
                    let r = reply(&b[..n]);
                    let _ = std::io::Write::write_all(&mut master, &r);
                }
                // The other end is closed: once the test says penplot has exited, everything it
                // wrote has been read.
                Err(_) if s2.load(Ordering::SeqCst) => break,
                // Nobody has the other end open yet: the device's own wait for a host.
                Err(_) => std::thread::sleep(Duration::from_millis(2)),
            }
        }
        got
    });
    (name, h, stop)
}

#[test]
fn device_faults_give_one_line_exit_3_and_leave_the_pen_up() {
    let dir = tempfile::tempdir().unwrap();
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml");
    let check = |o: &std::process::Output, port: &str, needle: &str| {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert!(err.contains(port) && err.contains(needle), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    };
    // A plotter that never answers.
    let (port, h, stop) = fake_device(|_| Vec::new());
    let o = penplot(&["plot", demo, "--device", "hp7475a", "--port", &port], dir.path());
    stop.store(true, Ordering::SeqCst);
    h.join().unwrap();
    check(&o, &port, "did not answer");
    // Garbage replies.
    let (port, h, stop) = fake_device(|b| if b.contains(&0x1b) { b"?x!\r".to_vec() } else { Vec::new() });
    let o = penplot(&["plot", demo, "--device", "hp7475a", "--port", &port], dir.path());
    stop.store(true, Ordering::SeqCst);
    h.join().unwrap();
    check(&o, &port, "garbled");
    // A plotter that reports an RS-232 error: the stream stops, and the pen is lifted.
    let (port, h, stop) = fake_device(|b| {
        let mut r = Vec::new();
        for w in b.windows(3) {
            match w {
                [0x1b, b'.', b'L'] => r.extend_from_slice(b"1024\r"),
                [0x1b, b'.', b'B'] => r.extend_from_slice(b"1000\r"),
                [0x1b, b'.', b'E'] => r.extend_from_slice(b"15\r"),
                [b'O', b'I', b';'] => r.extend_from_slice(b"7475A\r"),
                _ => {}
            }
        }
        r
    });
    let o = penplot(&["plot", demo, "--device", "hp7475a", "--port", &port], dir.path());
    stop.store(true, Ordering::SeqCst);
    let got = h.join().unwrap();
    check(&o, &port, "RS-232 error 15");
    let tail = String::from_utf8_lossy(&got[got.len().saturating_sub(20)..]).into_owned();
    assert!(
        got.ends_with(b"\x1b.KPU;SP0;"),
        "the buffer is discarded, the pen lifted and put away last: {tail:?}"
    );
    // A port in use.
    let (master, mut slave) = TTYPort::pair().unwrap();
    slave.set_exclusive(true).unwrap();
    let port = slave.name().unwrap();
    let o = penplot(&["plot", demo, "--device", "hp7475a", "--port", &port], dir.path());
    check(&o, &port, "cannot open the port");
    drop((master, slave));
}

#[test]
fn a_drum_plotter_reports_its_sheet_with_oh_and_the_plot_stays_inside() {
    use penplot::device::query_hard_clip;
    let mut profile = penplot::profile::Profile::find("hp7585b").unwrap();
    // The sheet actually loaded is smaller than the profile's nominal A3 range.
    let loaded = [-6000i64, -4000, 6000, 4000];
    let (mut master, mut slave) = pty();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = std::thread::spawn(move || {
        let mut cfg = SimConfig::new(1024, 50_000.0, "7585B");
        cfg.hard_clip = loaded;
        Simulator::new(cfg).run(&mut master, || d2.load(Ordering::SeqCst))
    });
    let (x, y) = query_hard_clip(&mut slave, Duration::from_secs(2)).unwrap();
    assert_eq!((x, y), ([loaded[0], loaded[2]], [loaded[1], loaded[3]]));
    profile.set_hard_clip("a3", x, y).unwrap();
    // An A3 page fitted to that sheet: every coordinate lands within what the plotter reported.
    let opts = penplot::job::Options { paper: Some("a3".into()), fit: true, ..Default::default() };
    let (d, _) =
        penplot::job::load(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml"), &opts).unwrap();
    let (hpgl, _) = penplot::job::to_hpgl_for(&d, &profile, &opts).unwrap();
    let rep = stream_hpgl(&mut slave, &hpgl, &StreamOptions::default(), |_, _| {}).unwrap();
    assert!(rep.bytes > 0);
    done.store(true, Ordering::SeqCst);
    let plotted = parse_hpgl(&sim.join().unwrap().plotted);
    let pts: Vec<_> = plotted.strokes.iter().flat_map(|s| s.1.iter()).collect();
    assert!(!pts.is_empty());
    for p in pts {
        assert!(
            p.x >= x[0] as f64 && p.x <= x[1] as f64 && p.y >= y[0] as f64 && p.y <= y[1] as f64,
            "{p:?}"
        );
    }
    // Empty limits (no sheet) are a clear error.
    assert!(profile.set_hard_clip("a3", [0, 0], [0, 10]).is_err());
}

/// `n` lines of 1 mm moves (and a return every 50), the first setting the feed as Grbl needs.
fn grbl_lines(n: usize) -> String {
    (0..n).map(|i| format!("G1 X{} Y{}{}\n", i % 50, i / 50, if i == 0 { " F3000" } else { "" })).collect()
}

#[test]
fn grbl_feed_hold_and_resume_in_mid_stream() {
    use penplot::device::grbl::{stream_grbl_units, GrblOptions};
    use penplot::device::{GrblSim, Monitor, PlotJob};
    let code = grbl_lines(200);
    let job = PlotJob::gcode(&code, None);
    let (mut master, mut slave) = pty();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let grbl = GrblSim::of(&penplot::profile::Profile::find("grbl-servo").unwrap(), 5.0);
    let sim = std::thread::spawn(move || grbl.run(&mut master, || d2.load(Ordering::SeqCst)));
    /// Holds once, for 100 ms, after 1,000 bytes are acknowledged.
    struct HoldOnce {
        sent: usize,
        held_at: Option<std::time::Instant>,
    }
    impl Monitor for HoldOnce {
        fn hold(&self) -> bool {
            self.held_at.is_some_and(|t| t.elapsed() < Duration::from_millis(100))
        }
        fn progress(&mut self, sent: usize, _total: usize) {
            self.sent = sent;
            if self.held_at.is_none() && sent > 1000 {
                self.held_at = Some(std::time::Instant::now());
            }
        }
    }
    let mut m = HoldOnce { sent: 0, held_at: None };
    stream_grbl_units(&mut slave, &job.units, 0, 0, &GrblOptions::default(), &mut m).unwrap();
    done.store(true, Ordering::SeqCst);
    let rep = sim.join().unwrap();
    assert_eq!(rep.holds, 1, "one feed hold (`!`) was sent");
    let sent: Vec<&str> = code.lines().collect();
    assert_eq!(rep.executed, sent, "after `~` everything ran, once, in order");
}

#[test]
fn grbl_stops_safely_on_cancel_hold_reset_pen_up() {
    use penplot::device::grbl::{stream_grbl_units, GrblOptions};
    use penplot::device::{GrblSim, PlotJob};
    let code = grbl_lines(400);
    let job = PlotJob::gcode(&code, None);
    let (mut master, mut slave) = pty();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    // Slow enough that the stop comes in mid-job: the machine at twice real time.
    let grbl = GrblSim::of(&penplot::profile::Profile::find("grbl-servo").unwrap(), 2.0);
    let sim = std::thread::spawn(move || grbl.run(&mut master, || d2.load(Ordering::SeqCst)));
    // The stop comes in mid-job: once the controller has confirmed 60 of the 400 lines.
    struct StopAt(usize, usize);
    impl penplot::device::Monitor for StopAt {
        fn cancelled(&self) -> bool {
            self.1 >= self.0
        }
        fn confirmed(&mut self, units: usize) {
            self.1 = self.1.max(units);
        }
    }
    let mut rec = StopAt(60, 0);
    let o = GrblOptions { pen_up: vec!["M5".into()], ..GrblOptions::default() };
    let r = (stream_grbl_units(&mut slave, &job.units, 0, 0, &o, &mut rec), rec.1);
    done.store(true, Ordering::SeqCst);
    let rep = sim.join().unwrap();
    let (r, confirmed) = r;
    assert_eq!(r.unwrap_err().kind, penplot::ErrorKind::Interrupted);
    assert_eq!((rep.holds, rep.resets), (1, 1), "feed hold, then reset");
    assert_eq!(rep.executed.last().map(String::as_str), Some("M5"), "the pen goes up last");
    let drawn = rep.executed.len() - 1;
    assert!(drawn < 400, "stopped midway ({drawn} lines)");
    // The checkpoint never claims more than was drawn.
    assert!(confirmed <= drawn, "{confirmed} confirmed, {drawn} drawn");
    let sent: Vec<&str> = code.lines().collect();
    assert_eq!(&rep.executed[..drawn], &sent[..drawn]);
}

/// A Grbl that goes on answering, in Run, but whose position never changes again (its stepper
/// stopped: seen on the real firmware's host harness) is a device error once the liveness limit
/// has passed, not a plot that waits for ever: held, reset, and nothing confirmed that was not
/// executed. As on the firmware, a stepper that does not step never finishes the hold's
/// deceleration (`Hold:1` to the end), so the reset is one in motion: Grbl raises `ALARM:3` and
/// refuses the pen lift in Alarm, and the error says to lift the pen by hand.
#[test]
fn grbl_in_run_that_never_moves_is_found_held_reset_and_the_pen_lifted() {
    use penplot::device::grbl::{stream_grbl_units, GrblOptions};
    use penplot::device::{Faults, GrblSim, PlotJob};
    let code = grbl_lines(400);
    let job = PlotJob::gcode(&code, None);
    let (mut master, mut slave) = pty();
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let faults = Faults { wedged_at: Some(1500), ..Faults::default() };
    let grbl =
        GrblSim { faults, ..GrblSim::of(&penplot::profile::Profile::find("grbl-servo").unwrap(), 2.0) };
    let sim = std::thread::spawn(move || grbl.run(&mut master, || d2.load(Ordering::SeqCst)));
    let o = GrblOptions {
        timeout: Duration::from_millis(600),
        hold_timeout: Duration::from_millis(600),
        ..GrblOptions::default()
    };
    let mut rec = penplot::device::Recorder::default();
    let r = stream_grbl_units(&mut slave, &job.units, 0, 0, &o, &mut rec);
    done.store(true, Ordering::SeqCst);
    let rep = sim.join().unwrap();
    let e = r.expect_err("a machine that stopped moving is an error");
    assert_eq!(e.kind, penplot::ErrorKind::Device, "{}", e.message);
    assert_eq!(e.exit_code(), 3);
    assert!(e.message.contains("has not moved"), "{}", e.message);
    assert!(e.message.contains("lift the pen by hand"), "{}", e.message);
    assert_eq!((rep.holds, rep.resets), (1, 1), "held, then reset once");
    assert!(
        !rep.executed.iter().any(|l| l == "M5"),
        "in Alarm the pen lift is refused: {:?}",
        rep.executed.last()
    );
    let drawn = rep.executed.len();
    let bytes: usize = rep.executed.iter().map(|l| l.len() + 1).sum();
    assert!(bytes <= 1500, "nothing executed after the wedge ({drawn} lines, {bytes} bytes)");
    assert!(rec.confirmed <= drawn, "{} confirmed, {drawn} drawn", rec.confirmed);
}

#[test]
fn grbl_status_reports_give_the_position_in_either_version() {
    use penplot::device::grbl::{parse_status, GrblState};
    let s = parse_status("<Run|MPos:188.456,130.620,0.000|Bf:0,28|FS:3000,30>").unwrap();
    assert_eq!((s.state, s.free_blocks, s.position), (GrblState::Run, Some(0), Some([188.456, 130.62, 0.0])));
    let s = parse_status("<Idle,MPos:1.000,-2.500,3.000,WPos:0.000,0.000,0.000>").unwrap();
    assert_eq!(s.position, Some([1.0, -2.5, 3.0]));
    let s = parse_status("<Hold:0|WPos:5.000,6.000,0.000|FS:0,0>").unwrap();
    assert_eq!(s.position, Some([5.0, 6.0, 0.0]));
    assert_eq!(parse_status("<Run|MPos:1.0,x,0|Bf:3,1>").unwrap().position, None);
    assert_eq!(parse_status("<Run|Bf:3,1>").unwrap().position, None);
}

#[test]
fn an_instruction_longer_than_the_buffer_goes_in_pieces() {
    // A label of 3 kB for a 1 kB buffer: text cannot be re-issued in parts as coordinates can.
    let mut data = b"IN;SP1;PA100,100;LB".to_vec();
    data.extend((0..3000).map(|i| b'A' + (i % 26) as u8));
    data.extend_from_slice(b"\x03PU;SP0;");
    let longest = penplot::device::split_instructions(&data, 256).iter().map(Vec::len).max().unwrap();
    assert!(longest > 1024, "{longest}");
    // A long PE, on the other hand, is cut at its points.
    let opts = penplot::job::Options { device: Some("draftmaster".into()), ..Default::default() };
    let mut d = penplot::geom::Drawing::new(penplot::geom::PageSize::new(297.0, 210.0));
    let pts: Vec<_> = (0..800)
        .map(|i| glam::DVec2::new(20.0 + (i as f64 * 0.31) % 250.0, 20.0 + (i as f64 * 0.17) % 170.0))
        .collect();
    d.add(1, penplot::geom::Polyline::new(pts));
    let (pe, _) = penplot::job::to_hpgl(&d, &opts).unwrap();
    let parts = penplot::device::split_instructions(&pe, 256);
    assert!(pe.len() > 1024 && parts.iter().all(|u| u.len() <= 256), "{} bytes", pe.len());
    assert_eq!(parse_hpgl(&parts.concat()).strokes, parse_hpgl(&pe).strokes);
    let (_, sim) = run(&data, 1024, 50_000.0, 128);
    assert!(!sim.overflowed);
    // Everything arrived, in order, after the model query.
    assert!(
        sim.plotted.len() == data.len() + 3
            && sim.plotted.ends_with(&data)
            && sim.plotted.starts_with(b"OI;")
    );
}

#[test]
fn ctrl_c_stops_a_grbl_plot_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml");
    let out = dir.path().join("g.svg");
    // About 8 s at 9600 baud: a real SIGINT in mid-plot, while reads are waiting on the port,
    // once the controller has confirmed something (the checkpoint appears).
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", demo, "--device", "grbl-servo", "--baud", "9600", "--simulate", out.to_str().unwrap()])
        .current_dir(dir.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_file(&dir.path().join(penplot::session::default_checkpoint(demo)), &mut child);
    assert!(std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    let sheet = std::fs::read_to_string(dir.path().join("g.svg.sheet")).unwrap();
    assert_eq!(sheet.lines().last(), Some("M5"), "hold, reset, then the pen goes up");
    assert!(dir.path().join(penplot::session::default_checkpoint(demo)).exists());
}

/// A program that asks the session for a paper its device does not have is told so, before any
/// link is opened (it was a "broken pipe" from the simulated drum plotter that refused it).
#[test]
fn a_plot_request_with_a_paper_the_device_lacks_is_refused_by_name() {
    use penplot::session::{plot, Observer, PlotRequest, Target};
    struct Silent;
    impl Observer for Silent {}
    let dir = tempfile::tempdir().unwrap();
    let profile = penplot::profile::Profile::find("draftmaster").unwrap();
    let options = penplot::job::Options { device: Some("draftmaster".into()), ..Default::default() };
    let (drawing, _) =
        penplot::job::load(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml"), &options).unwrap();
    let req = PlotRequest {
        input: "demo.toml".into(),
        drawing,
        profile,
        paper: "letter-of-no-size".into(),
        options,
        target: Target::Simulator {
            sheet: dir.path().join("s.svg").to_string_lossy().into_owned(),
            speed: 100.0,
        },
        baud: None,
        flow: None,
        checkpoint: Some(dir.path().join("cp").to_string_lossy().into_owned()),
        resume: false,
    };
    let e = plot(req, &mut Silent).unwrap_err();
    assert_eq!(e.exit_code(), 2, "{}", e.message);
    assert!(e.message.contains("has no paper `letter-of-no-size`"), "{}", e.message);
}

/// Ctrl-C on a Marlin (#31): the quick stop goes ahead of the firmware's queue (an unnumbered
/// `M410`, which the simulated Marlin's emergency parser acts on as it arrives), the pen is lifted,
/// and the checkpoint holds what the machine had carried out (from where `M114` says it stopped).
/// `--resume` then draws every segment, and again at most what the queue held.
#[test]
fn ctrl_c_stops_a_marlin_ahead_of_its_queue_and_resume_redraws_at_most_the_queue() {
    let dir = tempfile::tempdir().unwrap();
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml");
    let out = dir.path().join("m.svg");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", demo, "--device", "marlin", "--simulate", out.to_str().unwrap(), "--checkpoint", "cp"])
        .current_dir(dir.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Some lines carried out: the checkpoint appears once something is confirmed.
    wait_for_file(&dir.path().join("cp"), &mut child);
    let t0 = std::time::Instant::now();
    assert!(std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    let stopped = t0.elapsed();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    // A hang check, not a benchmark: the stop is answered in well under this.
    assert!(stopped < Duration::from_secs(5), "stopped after {stopped:?}");
    println!("Marlin stopped {:.2} s after SIGINT", stopped.as_secs_f64());
    let sheet = std::fs::read_to_string(dir.path().join("m.svg.sheet")).unwrap();
    let last_pen = sheet.lines().rfind(|l| l.starts_with("M280")).unwrap();
    assert_eq!(last_pen, "M280 P0 S90", "the pen is up at the end");
    let cp = std::fs::read_to_string(dir.path().join("cp")).unwrap();
    assert!(!cp.contains("confirmed = 0\n"), "{cp}");
    let o = penplot(
        &[
            "plot",
            demo,
            "--device",
            "marlin",
            "--simulate",
            out.to_str().unwrap(),
            "--checkpoint",
            "cp",
            "--resume",
            "--speed",
            "20",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dialect = penplot::profile::Profile::find("marlin").unwrap().gcode;
    let len = |p: &penplot::input::GcodePlot| -> f64 {
        p.strokes.iter().map(|s| s.windows(2).map(|w| w[0].distance(w[1])).sum::<f64>()).sum()
    };
    let drawn = len(&penplot::input::parse_gcode(
        &std::fs::read_to_string(dir.path().join("m.svg.sheet")).unwrap(),
        dialect.as_ref(),
    ));
    let opts = penplot::job::Options { optimize: true, device: Some("marlin".into()), ..Default::default() };
    let (d, _) = penplot::job::load(demo, &opts).unwrap();
    let code = String::from_utf8(penplot::job::to_gcode(&d, &opts).unwrap().0).unwrap();
    let job = len(&penplot::input::parse_gcode(&code, dialect.as_ref()));
    // The longest run of MARLIN_QUEUE + 2 consecutive lines of the job: what may be drawn twice.
    let lines: Vec<&str> = code.lines().collect();
    let queue = penplot::device::marlin::MARLIN_QUEUE + 2;
    let most = (0..lines.len().saturating_sub(queue))
        .map(|k| len(&penplot::input::parse_gcode(&lines[k..k + queue].join("\n"), None)))
        .fold(0.0, f64::max);
    assert!(drawn >= job - 0.01, "nothing lost: {drawn:.1} mm drawn of {job:.1}");
    assert!(
        drawn - job <= most + 0.01,
        "drawn again {:.1} mm, the queue holds at most {most:.1}",
        drawn - job
    );
    println!("resumed: {:.1} mm drawn again (the queue holds at most {most:.1} mm)", drawn - job);
}

/// A one-pen G-code machine (Grbl, Marlin) stops for each pen after the first, as the AxiDraw
/// does: the G-code parks the carriage and waits for its moves (`G0 X0 Y0`, `G4 P0`), the stream
/// waits for every line's answer and asks for the pen; refusing pen 3 stops the plot with the
/// checkpoint at the change, and the resume asks for it again and draws the rest, each stroke once.
#[test]
fn a_one_pen_gcode_machine_parks_and_asks_for_each_pen_and_a_refused_pen_resumes() {
    use penplot::session::{plot, Observer, PlotRequest, Target};
    #[derive(Default)]
    struct Pens {
        asked: Vec<u32>,
        refuse: Option<u32>,
    }
    impl Observer for Pens {
        fn pen_change(&mut self, pen: u32) -> bool {
            self.asked.push(pen);
            self.refuse != Some(pen)
        }
    }
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml");
    for device in ["grbl-servo", "marlin"] {
        let dir = tempfile::tempdir().unwrap();
        let options = penplot::job::Options { device: Some(device.into()), ..Default::default() };
        let (drawing, _) = penplot::job::load(demo, &options).unwrap();
        let profile = penplot::profile::Profile::find(device).unwrap();
        let gcode = String::from_utf8(penplot::job::to_gcode(&drawing, &options).unwrap().0).unwrap();
        // The demo's three layers: before pens 2 and 3, pen up, park, wait.
        let job = penplot::device::PlotJob::gcode(&gcode, profile.gcode.as_ref());
        assert_eq!(job.pen_changes.iter().map(|c| c.1).collect::<Vec<_>>(), [2, 3], "{device}");
        for &(u, _) in &job.pen_changes {
            let before: Vec<String> =
                job.units[u - 3..u].iter().map(|l| String::from_utf8_lossy(l).trim().to_string()).collect();
            let pen_up = &profile.gcode.as_ref().unwrap().pen_up;
            assert!(pen_up.contains(&before[0]) || before[0].starts_with("G4"), "{device}: {before:?}");
            assert!(before[1].starts_with("G0 X0 Y0") && before[2] == "G4 P0", "{device}: {before:?}");
        }
        let sheet = dir.path().join("s.svg").to_string_lossy().into_owned();
        let checkpoint = dir.path().join("cp").to_string_lossy().into_owned();
        let req = |resume: bool| PlotRequest {
            input: "demo.toml".into(),
            drawing: drawing.clone(),
            profile: profile.clone(),
            paper: profile.paper(None).unwrap().name.clone(),
            options: options.clone(),
            target: Target::Simulator { sheet: sheet.clone(), speed: 200.0 },
            baud: None,
            flow: None,
            checkpoint: Some(checkpoint.clone()),
            resume,
        };
        let mut first = Pens { refuse: Some(3), ..Pens::default() };
        let e = plot(req(false), &mut first).unwrap_err();
        assert_eq!(e.exit_code(), 130, "{device}: {}", e.message);
        assert!(e.message.contains("change to pen 3"), "{device}: {}", e.message);
        assert_eq!(first.asked, [2, 3], "{device}");
        let cp = std::fs::read_to_string(&checkpoint).unwrap();
        assert!(cp.contains(&format!("confirmed = {}\n", job.pen_changes[1].0)), "{device}: {cp}");
        let mut second = Pens::default();
        plot(req(true), &mut second).unwrap();
        assert_eq!(second.asked, [3], "{device}: the resume asks for the pen it stopped at");
        let mut drawn = common::polylines(&std::fs::read_to_string(&sheet).unwrap());
        let mut want = common::polylines(&common::expected_sheet(&gcode, device));
        drawn.sort();
        want.sort();
        assert_eq!(drawn, want, "{device}: every stroke once");
    }
}

/// At a pen change on a terminal, a key pressed before the question does not answer it, and
/// the end of input (Ctrl-D) stops the plot there, resumably; the question names the pen's colour.
#[test]
fn a_pen_change_question_ignores_keys_typed_before_it_and_ctrl_d_stops() {
    use std::io::{BufRead, Write};
    use std::os::fd::FromRawFd;
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("two.svg"),
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100"><line x1="10" y1="10" x2="90" y2="10" stroke="#ff0000"/><line x1="10" y1="30" x2="90" y2="30" stroke="#0000ff"/><line x1="10" y1="50" x2="90" y2="50" stroke="#008000"/></svg>"##,
    )
    .unwrap();
    // A pseudo-terminal in its default (canonical) mode for standard input: Ctrl-D is the end of input.
    let (mut master, mut slave) = (0, 0);
    // SAFETY: openpty writes the two descriptors; the name, termios and size are left to it.
    let r = unsafe {
        libc::openpty(&mut master, &mut slave, std::ptr::null_mut(), std::ptr::null(), std::ptr::null())
    };
    assert_eq!(r, 0, "openpty");
    // SAFETY: both descriptors were just opened and are owned here alone.
    let (mut master, slave) =
        unsafe { (std::fs::File::from_raw_fd(master), std::fs::File::from_raw_fd(slave)) };
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args([
            "plot",
            "two.svg",
            "--layers",
            "color",
            "--device",
            "grbl-servo",
            "--simulate",
            "s.svg",
            "--checkpoint",
            "cp",
            "--speed",
            "50",
        ])
        .current_dir(dir.path())
        .stdin(slave)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Pressed long before the first pen change is asked about (the first stroke takes seconds).
    master.write_all(b"\n").unwrap();
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut said = Vec::new();
    loop {
        let mut buf = Vec::new();
        if err.read_until(b':', &mut buf).unwrap() == 0 {
            break;
        }
        said.extend_from_slice(&buf);
        if String::from_utf8_lossy(&said).contains("then press Enter") {
            break;
        }
    }
    let text = String::from_utf8_lossy(&said).into_owned();
    assert!(text.contains("load pen 2 (#0000ff)"), "{text}");
    master.write_all(&[4]).unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{text}{rest}");
    // Stopped at pen 2: the early Enter did not answer its question.
    assert!(rest.contains("stopped at the change to pen 2"), "{rest}");
    assert!(dir.path().join("cp").exists());
}
