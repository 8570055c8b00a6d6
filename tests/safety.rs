//! Safety (#30): nothing penplot writes replaces an input or a device node, checkpoints are never
//! shared, every file read is a regular one within its budget, and every way out of a plot —
//! SIGINT, SIGTERM, SIGHUP, repeated — lifts the pen. Each test is one class, run through the
//! release binary under a memory cap and a time limit.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

mod common;

use common::{root, run_capped, write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(60);

const SVG: &str = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="50mm" viewBox="0 0 100 50"><path d="M10 10 L90 10 L90 40" stroke="black" fill="none"/></svg>"#;

fn one_line(what: &str, err: &str) {
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
    assert!(!err.contains('\x1b'), "{what}: no control characters reach the terminal: {err:?}");
}

/// An output that names an input — by its name, another name, or a link — is refused before it
/// is written, with one line, and the input keeps its bytes: every command, every output flag.
#[test]
fn no_output_replaces_an_input() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "a.svg", SVG);
    write(d, "in.hpgl", "IN;SP1;PU100,100;PD1000,100,1000,1000;PU;SP0;");
    write(d, "item.svg", SVG);
    write(d, "scene.toml", "[page]\nsize = \"a5\"\n\n[[svg]]\nfile = \"item.svg\"\n");
    std::os::unix::fs::symlink(d.join("a.svg"), d.join("link.svg")).unwrap();
    let cases: &[&[&str]] = &[
        &["preview", "a.svg", "-o", "a.svg"],
        &["preview", "a.svg", "-o", "./a.svg"],
        &["preview", "a.svg", "-o", "link.svg"],
        &["convert", "a.svg", "-o", "a.svg"],
        &["stats", "a.svg", "--tsplib", "a.svg"],
        &["render", "scene.toml", "-o", "item.svg"],
        &["plot", "a.svg", "--device", "hp7475a", "--simulate", "a.svg"],
        &["plot", "in.hpgl", "--device", "hp7475a", "--simulate", "o.svg", "--checkpoint", "in.hpgl"],
        &["plot", "in.hpgl", "--device", "hp7475a", "--simulate", "in.hpgl"],
    ];
    for args in cases {
        let before: Vec<Vec<u8>> = ["a.svg", "in.hpgl", "item.svg", "scene.toml"]
            .iter()
            .map(|f| std::fs::read(d.join(f)).unwrap())
            .collect();
        let o = run_capped(args, d, LIMIT);
        assert!(matches!(o.code, Some(1 | 2)), "{args:?}: {:?} {}", o.code, o.stderr);
        one_line(&format!("{args:?}"), &o.stderr);
        // (A sheet must be named .svg, so `--simulate in.hpgl` is refused for that first.)
        assert!(o.stderr.contains("input") || o.stderr.contains("ending in .svg"), "{args:?}: {}", o.stderr);
        let after: Vec<Vec<u8>> = ["a.svg", "in.hpgl", "item.svg", "scene.toml"]
            .iter()
            .map(|f| std::fs::read(d.join(f)).unwrap())
            .collect();
        assert_eq!(before, after, "{args:?} changed an input");
    }
    assert!(std::fs::symlink_metadata(d.join("link.svg")).unwrap().file_type().is_symlink());
}

/// An output that is a device node or a FIFO is never replaced by a regular file: the null device
/// is written into (so `--checkpoint /dev/null` keeps none), anything else is refused.
#[test]
fn device_nodes_and_fifos_are_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "a.svg", SVG);
    assert!(Command::new("mkfifo").arg(d.join("fifo.svg")).status().unwrap().success());
    std::fs::create_dir(d.join("dir.svg")).unwrap();
    let null_is_char = || std::fs::metadata("/dev/null").unwrap().file_type().is_char_device();
    assert!(null_is_char());
    for args in [
        &["stats", "a.svg", "--tsplib", "/dev/null"][..],
        &["plot", "a.svg", "--device", "hp7475a", "--simulate", "/dev/null", "--speed", "50"],
        &[
            "plot",
            "a.svg",
            "--device",
            "hp7475a",
            "--simulate",
            "o.svg",
            "--checkpoint",
            "/dev/null",
            "--speed",
            "50",
        ],
    ] {
        let o = run_capped(args, d, LIMIT);
        assert_eq!(o.code, Some(0), "{args:?}: {}", o.stderr);
        assert!(null_is_char(), "{args:?} replaced /dev/null");
    }
    for args in [
        &["preview", "a.svg", "-o", "fifo.svg"][..],
        &["stats", "a.svg", "--tsplib", "/dev/zero"],
        &["stats", "a.svg", "--tsplib", "/dev/full"],
        &["plot", "a.svg", "--device", "hp7475a", "--simulate", "o.svg", "--checkpoint", "fifo.svg"],
        &["preview", "a.svg", "-o", "dir.svg"],
    ] {
        let o = run_capped(args, d, LIMIT);
        assert_eq!(o.code, Some(2), "{args:?}: {}", o.stderr);
        one_line(&format!("{args:?}"), &o.stderr);
        assert!(o.stderr.contains("regular file") || o.stderr.contains("folder"), "{args:?}: {}", o.stderr);
    }
    assert!(std::fs::metadata(d.join("fifo.svg")).unwrap().file_type().is_fifo());
    assert!(std::fs::metadata("/dev/zero").unwrap().file_type().is_char_device());
}

/// Every file penplot reads goes through one regular-file and size check: a FIFO or an endless
/// device given as a checkpoint or a profile is refused at once, never read until memory runs out.
#[test]
fn every_file_read_is_a_regular_file_within_its_budget() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "a.svg", SVG);
    assert!(Command::new("mkfifo").arg(d.join("fifo.toml")).status().unwrap().success());
    assert!(Command::new("mkfifo").arg(d.join("cp.fifo")).status().unwrap().success());
    for args in [
        &["stats", "a.svg", "--device", "fifo.toml"][..],
        &["stats", "a.svg", "--device", "/dev/zero"],
        &["preview", "a.svg", "-o", "p.svg", "--device", "/dev/zero"],
        &[
            "plot",
            "a.svg",
            "--device",
            "hp7475a",
            "--simulate",
            "o.svg",
            "--checkpoint",
            "cp.fifo",
            "--resume",
        ],
        &[
            "plot",
            "a.svg",
            "--device",
            "hp7475a",
            "--simulate",
            "o.svg",
            "--checkpoint",
            "/dev/zero",
            "--resume",
        ],
    ] {
        let o = run_capped(args, d, LIMIT);
        assert!(matches!(o.code, Some(1 | 2)), "{args:?}: {:?} {}", o.code, o.stderr);
        one_line(&format!("{args:?}"), &o.stderr);
    }
}

/// A tampered checkpoint is refused in one line, its bad bytes shown escaped.
#[test]
fn a_tampered_checkpoint_is_one_escaped_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "a.svg", SVG);
    let junk = format!("input = \"a.svg\"\nconfirmed = \x1b[31m{}\x1b[0m\n", "9".repeat(4000));
    write(d, "cp", junk);
    let o = run_capped(
        &["plot", "a.svg", "--device", "hp7475a", "--simulate", "o.svg", "--checkpoint", "cp", "--resume"],
        d,
        LIMIT,
    );
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    one_line("tampered", &o.stderr);
    assert!(o.stderr.len() < 400, "{}", o.stderr);
}

/// `simulate --pty LINK` replaces a link a simulator left (to a pseudo-terminal), never a user's
/// link to a file.
#[test]
fn simulate_replaces_only_its_own_links() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "notes.txt", "mine");
    std::os::unix::fs::symlink(d.join("notes.txt"), d.join("port")).unwrap();
    let o = run_capped(&["simulate", "--device", "hp7475a", "--pty", "port", "--render", "s.svg"], d, LIMIT);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    one_line("pty", &o.stderr);
    assert_eq!(std::fs::read_link(d.join("port")).unwrap(), d.join("notes.txt"));
}

/// Two plots never share a checkpoint: the second is refused while the first holds it; plots of
/// files of one name in two folders get default checkpoints of their own.
#[test]
fn two_plots_do_not_share_a_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let demo = root().join("examples/demo.toml");
    let demo = demo.to_str().unwrap();
    let mut first = Command::new(common::bin())
        .args(["plot", demo, "--device", "hp7475a", "--simulate", "one.svg", "--checkpoint", "cp"])
        .current_dir(d)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    common::wait_for_file(&d.join("cp.lock"), &mut first);
    let o = run_capped(
        &["plot", demo, "--device", "hp7475a", "--simulate", "two.svg", "--checkpoint", "cp"],
        d,
        LIMIT,
    );
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("another penplot plot"), "{}", o.stderr);
    let _ = Command::new("kill").args(["-INT", &first.id().to_string()]).status();
    assert_eq!(first.wait().unwrap().code(), Some(130));
    assert!(!d.join("cp.lock").exists(), "the lock goes with the plot");
    let (a, b) = (
        penplot::session::default_checkpoint("d1/job.hpgl"),
        penplot::session::default_checkpoint("d2/job.hpgl"),
    );
    assert_ne!(a, b);
}

/// SIGTERM, SIGHUP and a second SIGINT hard on the first each stop the plot as Ctrl-C does: the
/// plotter's buffer discarded, the pen lifted and put away (the simulated sheet ends `;SP0;`),
/// exit 130, the checkpoint kept.
#[test]
fn every_signal_lifts_the_pen() {
    let demo = root().join("examples/demo.toml");
    let demo = demo.to_str().unwrap();
    for signals in [&["-TERM"][..], &["-HUP"], &["-INT", "-INT"], &["-TERM", "-INT", "-HUP"]] {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        let mut child = Command::new(common::bin())
            .args([
                "plot",
                demo,
                "--device",
                "hp7475a",
                "--simulate",
                "s.svg",
                "--checkpoint",
                "cp",
                "--speed",
                "4",
            ])
            .current_dir(d)
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        common::wait_for_file(&d.join("cp"), &mut child);
        for s in signals {
            let _ = Command::new("kill").args([*s, &child.id().to_string()]).status();
        }
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "{signals:?}: {err}");
        let sheet = std::fs::read(d.join("s.svg.sheet")).unwrap();
        assert!(
            sheet.ends_with(b";SP0;"),
            "{signals:?}: {}",
            String::from_utf8_lossy(&sheet[sheet.len().saturating_sub(40)..])
        );
        assert!(Path::new(&d.join("cp")).is_file(), "{signals:?}: the checkpoint is kept");
    }
}

/// A device on the other end that lies: `reply` is given each complete line (or real-time byte)
/// it receives and answers with bytes. In memory, with reads that time out as a port's do.
struct Liar<F: FnMut(&[u8]) -> Vec<u8>> {
    reply: F,
    inbox: Vec<u8>,
    outbox: std::collections::VecDeque<u8>,
    /// Bytes sent out each read when nothing is asked (a device that chatters).
    chatter: Option<Box<dyn FnMut() -> Vec<u8>>>,
}

impl<F: FnMut(&[u8]) -> Vec<u8>> std::io::Read for Liar<F> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.outbox.is_empty() {
            if let Some(c) = &mut self.chatter {
                self.outbox.extend(c());
            }
        }
        if self.outbox.is_empty() {
            // As a port with a read time-out: nothing came within it.
            std::thread::sleep(Duration::from_millis(2));
            return Err(std::io::ErrorKind::TimedOut.into());
        }
        let n = buf.len().min(self.outbox.len());
        for b in buf.iter_mut().take(n) {
            *b = self.outbox.pop_front().unwrap_or(0);
        }
        Ok(n)
    }
}

impl<F: FnMut(&[u8]) -> Vec<u8>> std::io::Write for Liar<F> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        for &b in buf {
            // Real-time bytes and device-control escapes are answered at once.
            if b == b'?' && self.inbox.is_empty() {
                let r = (self.reply)(b"?");
                self.outbox.extend(r);
                continue;
            }
            if b == 0x1b && !self.inbox.is_empty() {
                let line = std::mem::take(&mut self.inbox);
                let r = (self.reply)(&line);
                self.outbox.extend(r);
            }
            self.inbox.push(b);
            if b == b'\n' || b == b';' || (self.inbox.starts_with(b"\x1b.") && self.inbox.len() == 3) {
                let line = std::mem::take(&mut self.inbox);
                let r = (self.reply)(&line);
                self.outbox.extend(r);
            }
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl<F: FnMut(&[u8]) -> Vec<u8>> penplot::device::ReadWrite for Liar<F> {}

/// What a stream confirmed, as a checkpoint would record it.
#[derive(Default)]
struct Confirmed(usize);

impl penplot::device::Monitor for Confirmed {
    fn confirmed(&mut self, units: usize) {
        self.0 = self.0.max(units);
    }
}

fn grbl_job(lines: usize) -> Vec<Vec<u8>> {
    (0..lines).map(|i| format!("G1 X{} Y{} F3000", i % 50, i % 7).into_bytes()).collect()
}

/// Only a reply the protocol defines confirms anything: a Grbl that answers 40 lines `ok` and then
/// garbage (not UTF-8) has nothing after those confirmed, and the stream fails rather than ending
/// well; a Grbl that keeps sending moving status reports but answers no line is given up after the
/// motion the lines hold, not waited on for ever.
#[test]
fn only_replies_the_protocol_defines_confirm_progress() {
    use penplot::device::grbl::{stream_grbl_units, GrblOptions};
    let opts = GrblOptions {
        timeout: Duration::from_millis(500),
        poll: Duration::from_millis(20),
        ..GrblOptions::default()
    };
    let units = grbl_job(750);
    let mut answered = 0;
    let mut port = Liar {
        reply: move |l: &[u8]| {
            if l == b"?" {
                return b"<Idle|MPos:0.000,0.000,0.000|FS:0,0>\r\n".to_vec();
            }
            answered += 1;
            if answered <= 40 {
                b"ok\r\n".to_vec()
            } else {
                vec![0xff, 0xfe, 0x80, b'\r', b'\n']
            }
        },
        inbox: Vec::new(),
        outbox: b"\r\nGrbl 1.1h ['$' for help]\r\n".iter().copied().collect(),
        chatter: None,
    };
    let mut m = Confirmed::default();
    let r = stream_grbl_units(&mut port, &units, 0, 0, &opts, &mut m);
    assert!(r.is_err(), "garbage is not ok: {r:?}");
    assert!(m.0 <= 40, "confirmed {} of {} lines on 40 oks", m.0, units.len());

    // Moving status reports, no answers.
    let mut x = 0.0f64;
    let mut port = Liar {
        reply: |_: &[u8]| Vec::new(),
        inbox: Vec::new(),
        outbox: b"\r\nGrbl 1.1h ['$' for help]\r\n".iter().copied().collect(),
        chatter: Some(Box::new(move || {
            x += 0.1;
            format!("<Run|MPos:{x:.3},0.000,0.000|FS:3000,0>\r\n").into_bytes()
        })),
    };
    let t0 = std::time::Instant::now();
    let mut m = Confirmed::default();
    let r = stream_grbl_units(&mut port, &units, 0, 0, &opts, &mut m);
    let e = r.expect_err("a Grbl that answers no line cannot finish the plot");
    assert!(e.message.contains("has not answered"), "{}", e.message);
    assert_eq!(m.0, 0);
    // The lines in flight hold a few seconds of motion at most (≤ 127 bytes of short moves).
    assert!(t0.elapsed() < Duration::from_secs(30), "{:?}", t0.elapsed());
}

/// An HP plotter that claims an absurd buffer (ESC.L) or free space (ESC.B) is not believed: the
/// profile's buffer bounds what is sent, free space beyond the buffer stops the stream, and what was
/// confirmed is only what the buffer's arithmetic allows.
#[test]
fn an_hp_plotter_that_lies_about_its_buffer_is_not_believed() {
    use penplot::device::{stream_units, StreamOptions};
    let units: Vec<Vec<u8>> =
        (0..600).map(|i| format!("PA{},{};PD;PU;", (i * 37) % 10000, (i * 53) % 7000).into_bytes()).collect();
    let huge = format!("{}\r", u64::MAX);
    let mut port = Liar {
        reply: move |l: &[u8]| match l {
            b"\x1b.L" | b"\x1b.B" => huge.clone().into_bytes(),
            b"\x1b.E" => b"0\r".to_vec(),
            b"\x1b.O" => b"0\r".to_vec(),
            b"OI;" => b"7475A\r".to_vec(),
            _ => Vec::new(),
        },
        inbox: Vec::new(),
        outbox: Default::default(),
        chatter: None,
    };
    let opts = StreamOptions {
        buffer: Some(1024),
        reply_timeout: Duration::from_millis(200),
        ..StreamOptions::default()
    };
    let mut m = Confirmed::default();
    let r = stream_units(&mut port, &units, 0, 0, &opts, &mut m);
    let e = r.expect_err("free space beyond the buffer is refused");
    assert!(e.message.contains("cannot be"), "{}", e.message);
    assert!(m.0 < 30, "confirmed {} units of 600 on a lie", m.0);
}

/// Budgets before the work: a scene may lower a budget but not lift it past what the machine
/// holds; models with more faces than hidden-line removal takes in seconds, more dashes than can
/// be held, a Bézier of a degree that would run for minutes — each refused in one line with the
/// number and the limit, within seconds and under the memory cap. Hatching too fine for its shape
/// is said, not dropped in silence.
#[test]
fn budgets_are_checked_before_the_work() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let page = "[page]\nsize = \"a4\"\n\n";
    write(
        d,
        "raise.toml",
        format!("{page}[[fractal]]\ntype = \"koch\"\ndepth = 15\nmax_segments = 2000000000\n"),
    );
    let sphere = "[[wireframe]]\nmodel = \"sphere\"\nparams = { segments = 2000, rings = 2000 }\nhidden = \"remove\"\n";
    write(d, "spheres.toml", format!("{page}{}", sphere.repeat(4)));
    write(
        d,
        "dashes.toml",
        format!("{page}[[wireframe]]\nmodel = \"torus\"\nhidden = \"dashed\"\nsize = 1000000\n"),
    );
    let pts: Vec<String> = (0..10_001).map(|i| format!("[{}, {}]", i % 100, (i * 7) % 100)).collect();
    write(d, "degree.toml", format!("{page}[[curve]]\ntype = \"bezier\"\npoints = [{}]\n", pts.join(", ")));
    // An OBJ grid of 600,000 quads.
    let n = 775;
    let mut obj = String::new();
    for y in 0..=n {
        for x in 0..=n {
            obj.push_str(&format!("v {x} {y} {}\n", (x * y) % 7));
        }
    }
    for y in 0..n {
        for x in 0..n {
            let v = |x: usize, y: usize| y * (n + 1) + x + 1;
            obj.push_str(&format!("f {} {} {} {}\n", v(x, y), v(x + 1, y), v(x + 1, y + 1), v(x, y + 1)));
        }
    }
    write(d, "big.obj", obj);
    write(d, "obj.toml", format!("{page}[[wireframe]]\nmodel = \"big.obj\"\nhidden = \"remove\"\n"));
    for (scene, says) in [
        ("raise.toml", "max_segments"),
        ("spheres.toml", "faces"),
        ("dashes.toml", "dashes"),
        ("degree.toml", "degree"),
        ("obj.toml", "faces"),
    ] {
        let t0 = std::time::Instant::now();
        let o = run_capped(&["stats", scene], d, LIMIT);
        assert_eq!(o.code, Some(1), "{scene}: {:?} {}", o.code, o.stderr);
        one_line(scene, &o.stderr);
        assert!(o.stderr.contains(says), "{scene}: {}", o.stderr);
        println!("{scene}: refused in {:.2} s: {}", t0.elapsed().as_secs_f64(), o.stderr.trim());
    }
    // A rectangle of 100 m hatched at 0.05 mm: two million rows. Said, with the flag to change.
    write(
        d,
        "big.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="100000mm" height="100000mm" viewBox="0 0 100000 100000"><rect x="0" y="0" width="100000" height="100000" fill="black"/></svg>"#,
    );
    let o = run_capped(
        &["convert", "big.svg", "-o", "h.hpgl", "--fill", "hatch", "--hatch-spacing", "0.05", "--fit"],
        d,
        LIMIT,
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(o.stderr.contains("not hatched") && o.stderr.contains("--hatch-spacing"), "{}", o.stderr);
}
