//! Streaming HP-GL over a real pseudo-terminal to the simulated plotter.

use penplot::device::{stream_hpgl, SimConfig, Simulator, StreamOptions};
use penplot::input::parse_hpgl;
use serialport::{SerialPort, TTYPort};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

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
    assert_eq!(svg.matches("<polyline").count(), 12);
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
    let sim =
        std::thread::spawn(move || GrblSim::new(100_000.0).run(&mut master, || d2.load(Ordering::SeqCst)));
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
        let (mut master, mut slave) = TTYPort::pair().unwrap();
        master.set_timeout(Duration::from_millis(2)).unwrap();
        slave.set_timeout(Duration::from_millis(5)).unwrap();
        let done = Arc::new(AtomicBool::new(false));
        let d2 = done.clone();
        let sim = std::thread::spawn(move || {
            MarlinSim { corrupt_every: 8, seed, faults: Default::default() }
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
fn simulate_command_serves_a_real_port_that_plot_opens() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("plotter");
    let out = dir.path().join("sim.svg");
    let root = env!("CARGO_MANIFEST_DIR");
    let mut sim = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args([
            "simulate",
            "--device",
            "hp7475a",
            "--pty",
            link.to_str().unwrap(),
            "--render",
            out.to_str().unwrap(),
            "--idle",
            "1",
            "--speed",
            "50",
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    for _ in 0..200 {
        if link.exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", "examples/demo.toml", "--device", "hp7475a", "--port", link.to_str().unwrap()])
        .current_dir(root)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let status = sim.wait().unwrap();
    assert!(status.success());
    let svg = std::fs::read_to_string(&out).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 12);
}
