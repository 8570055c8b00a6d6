//! The simulated HP 7475A as software nobody here wrote sees it (issue #32): every output
//! instruction and device-control query answered in the manual's format, in order, however many
//! arrive in one write, over a real pseudo-terminal; then the real clients, chiplotle3 0.4.5
//! (`instantiate_plotters()`) and hpgl-buddy 1.8.0 (`status`, `plot`), driving
//! `penplot simulate --device hp7475a`. The client tests need Python with both packages from
//! PyPI: they are ignored here and run by `.ci/run`, which makes the venv (or says why not); their
//! names start `python_`, which `.ci/run`'s run of the other ignored tests skips.
//!
//! Replies are read until the number of carriage returns expected has come (bounded by a
//! deadline only so a missing reply fails instead of hanging); nothing waits on a sleep.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

mod common;

use penplot::device::{hp7475a_scaling_points, Motors, SimConfig, SimReport, Simulator};
use penplot::profile::Profile;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A simulated 7475A loaded with A4 (its hard-clip limits and scaling points), plotting instantly
/// or, with `motors`, moving its carriage at the profile's speeds (50 times faster).
fn a4(motors: bool) -> SimConfig {
    let mut cfg = SimConfig::new(1024, 0.0, "7475A");
    cfg.hard_clip = [0, 0, 11040, 7721];
    cfg.scaling_points = hp7475a_scaling_points("a4");
    if motors {
        let profile = Profile::find("hp7475a").unwrap();
        cfg.rate = 960.0;
        cfg.motors = Some(Motors { unit_mm: profile.unit_mm, speed: profile.speed.clone(), speedup: 50.0 });
    }
    cfg
}

/// The simulator on one side of a pseudo-terminal, the host's side returned.
struct Link {
    host: TTYPort,
    done: Arc<AtomicBool>,
    sim: JoinHandle<SimReport>,
}

impl Link {
    fn open(cfg: SimConfig) -> Link {
        let (mut master, mut host) = TTYPort::pair().unwrap();
        master.set_timeout(Duration::from_millis(5)).unwrap();
        host.set_timeout(Duration::from_millis(50)).unwrap();
        let done = Arc::new(AtomicBool::new(false));
        let d2 = done.clone();
        let sim = std::thread::spawn(move || {
            Simulator::new(cfg).run(&mut master, move || d2.load(Ordering::SeqCst))
        });
        Link { host, done, sim }
    }

    /// Writes `bytes` in one write and reads `n` replies (each up to its CR), as text.
    fn ask(&mut self, bytes: &[u8], n: usize) -> Vec<String> {
        self.host.write_all(bytes).unwrap();
        self.host.flush().unwrap();
        self.replies(n)
    }

    /// Reads `n` CR-terminated replies.
    fn replies(&mut self, n: usize) -> Vec<String> {
        let mut got: Vec<u8> = Vec::new();
        let limit = Instant::now() + Duration::from_secs(30);
        while got.iter().filter(|&&b| b == b'\r').count() < n {
            assert!(Instant::now() < limit, "only {:?} of {n} replies came", String::from_utf8_lossy(&got));
            let mut chunk = [0u8; 256];
            match self.host.read(&mut chunk) {
                Ok(k) => got.extend_from_slice(&chunk[..k]),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) => panic!("reading the replies: {e}"),
            }
        }
        let text = String::from_utf8(got).unwrap();
        assert!(text.ends_with('\r'), "more than {n} replies: {text:?}");
        text.split_terminator('\r').map(str::to_string).collect()
    }

    /// Asks for nothing more: no stray reply is waiting, and the simulator's report.
    fn close(mut self) -> SimReport {
        // ESC.B is answered at once; anything before its answer was a reply nobody asked for.
        let last = self.ask(b"\x1b.B", 1);
        assert_eq!(last, ["1024"], "a stray reply");
        self.done.store(true, Ordering::SeqCst);
        drop(self.host);
        self.sim.join().unwrap()
    }
}

#[test]
fn every_output_instruction_answers_alone_in_the_manuals_format() {
    let mut l = Link::open(a4(false));
    for (ask, want) in [
        (&b"OI;"[..], "7475A"),
        (b"OH;", "0,0,11040,7721"),
        // Power-on: initialized (8) and ready (16); reading it clears "initialized".
        (b"OS;", "24"),
        (b"OS;", "16"),
        (b"OE;", "0"),
        (b"OA;", "0,0,0"),
        (b"OC;", "0,0,0"),
        // Nothing digitized (no front panel): the power-on point.
        (b"OD;", "0,0,0"),
        (b"OF;", "40,40"),
        (b"OO;", "0,1,0,0,1,0,0,0"),
        (b"OP;", "603,521,10603,7721"),
        // The window is the hard-clip limits until IW.
        (b"OW;", "0,0,11040,7721"),
        // Device control, answered at once.
        (b"\x1b.A", "7475A,0"),
        (b"\x1b.B", "1024"),
        (b"\x1b.L", "1024"),
        (b"\x1b.E", "0"),
        (b"\x1b.O", "8"),
        // Without a terminator, the next instruction ends it.
        (b"OIPU;", "7475A"),
    ] {
        assert_eq!(l.ask(ask, 1), [want], "{}", String::from_utf8_lossy(ask));
    }
    l.close();
}

#[test]
fn the_replies_report_the_plotters_state() {
    let mut l = Link::open(a4(false));
    assert_eq!(l.ask(b"IN;SP1;PA100,200;PD;OA;OC;OS;OS;", 4), ["100,200,1", "100,200,1", "25", "17"]);
    assert_eq!(l.ask(b"PU;PR50,-20;OA;OC;", 2), ["150,180,0", "150,180,0"]);
    // IP changes P1/P2: OS says so until OP has reported them.
    assert_eq!(l.ask(b"IP0,0,5000,5000;OS;OP;OS;", 3), ["18", "0,0,5000,5000", "16"]);
    // IN puts them back (and is "initialized" again); the change is seen.
    assert_eq!(l.ask(b"IN;OS;OP;OS;", 3), ["26", "603,521,10603,7721", "16"]);
    // Scaling: OC in user units, OA in plotter units.
    assert_eq!(l.ask(b"SC0,100,0,100;PA50,50;OC;OA;", 2), ["50,50,0", "5603,4121,0"]);
    assert_eq!(l.ask(b"PA12.5,0;OC;OA;", 2), ["12.5,0,0", "1853,521,0"]);
    assert_eq!(l.ask(b"SC;PA100,100;OC;", 1), ["100,100,0"]);
    // Commanded beyond the hard-clip limits: the pen stops at them.
    assert_eq!(l.ask(b"PA20000,100;OA;OC;", 2), ["11040,100,0", "20000,100,0"]);
    // The window, within the hard-clip limits; IW; the limits again.
    assert_eq!(l.ask(b"IW1000,1000,20000,5000;OW;IW;OW;", 2), ["1000,1000,11040,5000", "0,0,11040,7721"]);
    // A paper size puts P1 and P2 back.
    assert_eq!(l.ask(b"IP1,2,3,4;OP;PS;OP;", 2), ["1,2,3,4", "603,521,10603,7721"]);
    l.close();
}

#[test]
fn many_output_instructions_in_one_write_each_get_their_reply_in_order() {
    let mut l = Link::open(a4(false));
    let got = l.ask(b"OI;OH;OI;OH;OS;OE;OA;OC;OW;OP;OF;OO;", 12);
    assert_eq!(
        got,
        [
            "7475A",
            "0,0,11040,7721",
            "7475A",
            "0,0,11040,7721",
            "24",
            "0",
            "0,0,0",
            "0,0,0",
            "0,0,11040,7721",
            "603,521,10603,7721",
            "40,40",
            "0,1,0,0,1,0,0,0",
        ]
    );
    assert_eq!(l.ask(b"OI;OH;OI;OH;", 4), ["7475A", "0,0,11040,7721", "7475A", "0,0,11040,7721"]);
    // hpgl-buddy's end-of-plot check after a drawing.
    let got = l.ask(b"IN;SP1;PA10,10;PD20,20;PU;OS;OE;OI;", 3);
    assert_eq!(got, ["24", "0", "7475A"]);
    // Replies split over writes: an instruction cut in two is answered once it is whole.
    l.host.write_all(b"O").unwrap();
    assert_eq!(l.ask(b"A;", 1), ["20,20,0"]);
    // A hundred at once.
    let many = b"OE;".repeat(100);
    assert_eq!(l.ask(&many, 100), vec!["0"; 100]);
    l.close();
}

#[test]
fn bad_instructions_set_the_error_oe_reports_once() {
    let mut l = Link::open(a4(false));
    l.ask(b"OS;", 1);
    for (ask, want) in [
        // Not an instruction of the 7475A.
        (&b"ZZ;OE;OE;"[..], ["1", "0"]),
        (b"PE;OE;OE;", ["1", "0"]),
        // Wrong numbers of parameters.
        (b"PA1,2,3;OE;OE;", ["2", "0"]),
        (b"SP1,2;OE;OE;", ["2", "0"]),
        (b"CI;OE;OE;", ["2", "0"]),
        (b"IW1,2,3;OE;OE;", ["2", "0"]),
        // Out of range.
        (b"PA40000,0;OE;OE;", ["3", "0"]),
        (b"DI0,0;OE;OE;", ["3", "0"]),
        (b"LT9;OE;OE;", ["3", "0"]),
        // A character set the 7475A does not have.
        (b"CS7;OE;OE;", ["5", "0"]),
        // A label running the pen past the coordinate range.
        (b"PA32000,100;SI2,2;LBABCDEFGH\x03;OE;OE;", ["6", "0"]),
    ] {
        assert_eq!(l.ask(ask, 2), want, "{}", String::from_utf8_lossy(ask));
    }
    // The error shows in OS (32) until OE reads it; IN clears it too.
    assert_eq!(l.ask(b"ZZ;OS;OE;OS;", 3), ["48", "1", "16"]);
    assert_eq!(l.ask(b"ZZ;IN;OE;", 1), ["0"]);
    // Good instructions set nothing.
    assert_eq!(l.ask(b"IN;SP1;PA1,2;PD3,4,5,6;PU;SC0,10,0,10;CI5;SC;LBAB\x03;OE;", 1), ["0"]);
    // ESC.E reports the RS-232 error, not the HP-GL one.
    assert_eq!(l.ask(b"ZZ;\x1b.E", 1), ["0"]);
    assert_eq!(l.ask(b"OE;", 1), ["1"]);
    l.close();
}

#[test]
fn with_motors_each_reply_waits_for_the_moves_before_it() {
    let mut l = Link::open(a4(true));
    let got = l.ask(b"IN;SP1;PA1000,1000;OA;PD3000,1000;OA;PA3000,3000;OA;PU;OA;OS;OE;OI;", 7);
    assert_eq!(got, ["1000,1000,0", "3000,1000,1", "3000,3000,1", "3000,3000,0", "24", "0", "7475A"]);
    let rep = l.close();
    // The carriage stepped to where OA said, before it said so.
    assert_eq!(rep.carriage.position, [3000, 3000]);
    assert_eq!(String::from_utf8_lossy(&rep.carriage.drawn), "SP1;PU1000,1000;PD3000,1000,3000,3000;");
}

/// The Python with chiplotle3 0.4.5, hpgl-buddy 1.8.0 and pyserial: `$HPGL_PYTHON`, else the venv
/// `.ci/run` makes in `target/hpgl-venv`.
fn client_python() -> String {
    if let Ok(p) = std::env::var("HPGL_PYTHON") {
        return p;
    }
    let venv = concat!(env!("CARGO_MANIFEST_DIR"), "/target/hpgl-venv/bin/python");
    assert!(
        std::path::Path::new(venv).exists(),
        "no Python with the clients: make one (python3 -m venv target/hpgl-venv && target/hpgl-venv/bin/pip install chiplotle3==0.4.5 hpgl-buddy==1.8.0 pyserial) or set HPGL_PYTHON"
    );
    venv.to_string()
}

/// `penplot simulate --device hp7475a` on a link in `dir`, once it listens.
fn simulate(dir: &std::path::Path) -> (std::process::Child, std::path::PathBuf, std::path::PathBuf) {
    let link = dir.join("plotter");
    let svg = dir.join("sheet.svg");
    let mut sim = std::process::Command::new(common::bin())
        .args(["simulate", "--device", "hp7475a", "--pty"])
        .arg(&link)
        .arg("--render")
        .arg(&svg)
        .args(["--idle", "1"])
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The simulator says it listens once its link is made: wait for that line.
    let mut said = String::new();
    let mut err = std::io::BufReader::new(sim.stderr.take().unwrap());
    std::io::BufRead::read_line(&mut err, &mut said).unwrap();
    assert!(said.contains("listening") && link.exists(), "{said}");
    // The rest of what it says, read as it comes so it never blocks on a full pipe.
    std::thread::spawn(move || {
        let mut rest = String::new();
        let _ = err.read_to_string(&mut rest);
        eprint!("{rest}");
    });
    (sim, link, svg)
}

/// The polylines of an SVG sheet, as points in mm.
fn polylines(svg: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split("<polyline points=\"")
        .skip(1)
        .map(|p| {
            let pts = &p[..p.find('"').unwrap()];
            pts.split(' ')
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

/// A polyline's extent, mm.
fn extent(line: &[(f64, f64)]) -> (f64, f64) {
    let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
    for &(x, y) in line {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    (hi.0 - lo.0, hi.1 - lo.1)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 2e-3
}

/// chiplotle3's documented entry point finds the plotter on the port its configuration file
/// names, reads every query its plotter offers (tests/clients/chiplotle_client.py checks each
/// answer), and draws: a 2000-unit square and an 800-unit circle land on the simulated sheet.
#[test]
#[ignore = "needs python3 with chiplotle3/hpgl-buddy from PyPI; .ci/run runs them"]
fn python_chiplotle3_instantiates_the_simulated_7475a_and_draws() {
    let python = client_python();
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    std::fs::create_dir(&home).unwrap();
    let (mut sim, link, svg) = simulate(dir.path());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/clients/chiplotle_client.py");
    let out = std::process::Command::new(&python)
        .arg(script)
        .arg(&link)
        .env("HOME", &home)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    eprintln!("{said}");
    assert!(out.status.success(), "{said}{}", String::from_utf8_lossy(&out.stderr));
    assert!(said.contains("chiplotle3: every query answered"), "{said}");
    let checks = said.lines().filter(|l| l.starts_with("ok ")).count();
    assert_eq!(checks, 23, "not every check ran: {said}");
    assert!(sim.wait().unwrap().success());
    let lines = polylines(&std::fs::read_to_string(&svg).unwrap());
    assert_eq!(lines.len(), 2, "{lines:?}");
    // One plotter unit is 0.02488 mm: the square 2000 units a side, closed, four sides.
    let square = &lines[0];
    assert_eq!(square.len(), 5);
    assert_eq!(square[0], square[4]);
    let (w, h) = extent(square);
    assert!(close(w, 49.76) && close(h, 49.76), "{w} x {h}");
    let (w, h) = extent(&lines[1]);
    assert!((w - 39.808).abs() < 0.05 && (h - 39.808).abs() < 0.05, "circle {w} x {h}");
}

/// `hpgl-buddy status`: every query of its healthcheck answered, the plotter ready: exit 0.
#[test]
#[ignore = "needs python3 with chiplotle3/hpgl-buddy from PyPI; .ci/run runs them"]
fn python_hpgl_buddy_status_finds_the_simulated_7475a_ready() {
    let python = client_python();
    let dir = tempfile::tempdir().unwrap();
    let (mut sim, link, _) = simulate(dir.path());
    let out = std::process::Command::new(&python)
        .args(["-m", "hpgl_buddy.cli", "status", "--port"])
        .arg(&link)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    eprintln!("{said}");
    assert_eq!(out.status.code(), Some(0), "{said}");
    for line in [
        "Identification : 7475A",
        "Buffer         : 1024 free of 1024 bytes (0 in use)",
        "I/O error      : 0 - No I/O error has occurred",
        "HP-GL error    : 0 - No error",
        "Status byte    : 24 -> Plotter has been initialized, Ready for data; pinch wheels down",
        "Extended status: 8 -> Buffer empty; ready for data",
        "Actual position: [0, 0, 0]",
        "Hard-clip limit: [0, 0, 11040, 7721]",
        "Ready to plot  : yes",
    ] {
        assert!(said.contains(line), "no {line:?} in {said}");
    }
    assert!(!said.contains("query failed"), "{said}");
    assert!(sim.wait().unwrap().success());
}

/// `hpgl-buddy plot FILE`, checking at every pen-up (its OS;OE;OI; tailgates prefixed to the
/// next chunk, then the final one): exit 0, every instruction sent, every verdict confirmed with
/// no warning, and the drawing on the sheet.
#[test]
#[ignore = "needs python3 with chiplotle3/hpgl-buddy from PyPI; .ci/run runs them"]
fn python_hpgl_buddy_plots_a_file_on_the_simulated_7475a_and_confirms_the_end() {
    let python = client_python();
    let dir = tempfile::tempdir().unwrap();
    let mut job = String::from("IN;SP1;");
    for k in 0..8 {
        let (x, y) = (1000 + 1200 * k, 1000 + 600 * (k % 3));
        job += &format!("PU{x},{y};PD{},{y},{},{},{x},{},{x},{y};", x + 1000, x + 1000, y + 1000, y + 1000);
    }
    job += "PU;SP0;";
    let file = common::write(dir.path(), "job.hpgl", &job);
    let stats = dir.path().join("stats.json");
    let (mut sim, link, svg) = simulate(dir.path());
    let out = std::process::Command::new(&python)
        .args(["-m", "hpgl_buddy.cli", "plot"])
        .arg(&file)
        .arg("--port")
        .arg(&link)
        .args(["--live-hpgl-verify", "pu", "--stats-json"])
        .arg(&stats)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    eprintln!("{said}");
    assert_eq!(out.status.code(), Some(0), "{said}");
    assert!(said.contains("Plot run complete") && said.contains("Checkpoint status 24"), "{said}");
    assert!(!said.contains("not confirmed") && !said.contains("WARNING"), "{said}");
    let stats = std::fs::read_to_string(&stats).unwrap();
    assert!(stats.contains("\"warnings\": []") && stats.contains("\"recovered_errors\": []"), "{stats}");
    assert!(
        stats.contains("\"instructions_sent\": 20") && stats.contains("\"instructions_total\": 20"),
        "{stats}"
    );
    assert!(sim.wait().unwrap().success());
    let lines = polylines(&std::fs::read_to_string(&svg).unwrap());
    assert_eq!(lines.len(), 8, "{lines:?}");
    for l in &lines {
        let (w, h) = extent(l);
        assert!(l.len() == 5 && close(w, 24.88) && close(h, 24.88), "{l:?}");
    }
}
