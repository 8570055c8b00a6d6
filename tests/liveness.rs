//! HP-GL liveness with every flow control, over real pseudo-terminals: a plotter busy with one long
//! instruction — its buffer full and not draining for far longer than the stall limit, while it
//! answers every query — is not a stall, and the plot completes; a plotter that goes silent, or
//! answers but takes nothing, is still found (a device error, exit code 3), with the pen lifted and
//! put away as far as the link allows.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

use penplot::device::{
    stream_units, Faults, Flow, Motors, Pace, PlotJob, Recorder, SimConfig, Simulator, StreamOptions,
};
use penplot::input::parse_hpgl;
use penplot::ErrorKind;
use serialport::{SerialPort, TTYPort};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

const FLOWS: [Flow; 4] = [Flow::BufferQuery, Flow::XonXoff, Flow::Hardware, Flow::EnqAck];
/// The simulated plotter's pen speed, plotter units a second (100 mm/s at 0.025 mm a unit).
const SPEED: f64 = 4000.0;
const BUFFER: usize = 256;

/// One stroke of 6000 units (1.5 s at [`SPEED`], five times the stall limit of the options), then
/// a hundred and fifty strokes of 3 units next to its end: more than the buffer holds, so the
/// stream is still waiting for room while the long stroke is drawn.
fn job() -> Vec<u8> {
    let mut d = b"IN;SP1;PU0,0;PD6000,0;".to_vec();
    for i in 0..150 {
        let y = 5 + i * 5;
        d.extend_from_slice(format!("PU6000,{y};PD6003,{y};").as_bytes());
    }
    d.extend_from_slice(b"PU;SP0;");
    d
}

/// The options: a stall limit of 0.3 s, and the plotter's speeds as its profile would give them
/// (the simulator moves exactly this fast).
fn options(flow: Flow) -> StreamOptions {
    StreamOptions {
        flow,
        reserve: 64,
        stall: Duration::from_millis(300),
        reply_timeout: Duration::from_millis(150),
        line_rate: 20_000.0,
        xoff_threshold: 64,
        poll: Duration::from_millis(40),
        pace: Pace {
            unit_mm: 0.025,
            pen_down_mm_s: SPEED * 0.025,
            pen_up_mm_s: SPEED * 0.025,
            accel_mm_s2: 1e6,
            pen_lift_s: 0.0,
            pen_change_s: 0.0,
        },
        ..StreamOptions::default()
    }
}

/// Streams [`job`] with `flow` to a simulated plotter with `faults`, moving at [`SPEED`].
fn run(flow: Flow, faults: Faults) -> (penplot::Result<()>, penplot::device::SimReport, usize) {
    let (mut master, mut slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(2)).unwrap();
    slave.set_timeout(Duration::from_millis(5)).unwrap();
    let mut cfg = SimConfig::new(BUFFER, 50_000.0, "7475A");
    cfg.flow = flow;
    let pace = options(flow).pace;
    cfg.motors = Some(Motors {
        unit_mm: pace.unit_mm,
        speed: penplot::profile::Speed {
            pen_down_mm_s: pace.pen_down_mm_s,
            pen_up_mm_s: pace.pen_up_mm_s,
            accel_mm_s2: pace.accel_mm_s2,
            pen_lift_s: 0.0,
            pen_change_s: 0.0,
            axis_mm_s: None,
            axis_accel_mm_s2: None,
            junction_deviation_mm: None,
        },
        speedup: 1.0,
    });
    cfg.faults = faults;
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let sim = std::thread::spawn(move || Simulator::new(cfg).run(&mut master, || s2.load(Ordering::SeqCst)));
    let job = PlotJob::hpgl(&job(), 128);
    let mut rec = Recorder::default();
    let r = stream_units(&mut slave, &job.units, 0, 0, &options(flow), &mut rec).map(|_| ());
    stop.store(true, Ordering::SeqCst);
    let rep = sim.join().unwrap();
    drop(slave);
    (r, rep, rec.confirmed)
}

#[test]
fn a_long_stroke_that_keeps_the_buffer_full_is_not_a_stall() {
    for flow in FLOWS {
        let (r, sim, confirmed) = run(flow, Faults::default());
        if let Err(e) = &r {
            panic!("{flow:?}: {}", e.message);
        }
        assert!(!sim.overflowed, "{flow:?}");
        assert_eq!(parse_hpgl(&sim.plotted).strokes, parse_hpgl(&job()).strokes, "{flow:?}");
        assert_eq!(confirmed, PlotJob::hpgl(&job(), 128).units.len(), "{flow:?}");
    }
}

#[test]
fn a_plotter_that_goes_silent_during_the_long_stroke_is_found_and_told_to_lift_the_pen() {
    for flow in FLOWS {
        // Silent once the long stroke and some of the short ones have arrived.
        let faults = Faults { silent_at: Some(400), ..Faults::default() };
        let (r, sim, confirmed) = run(flow, faults);
        let e = r.expect_err("a silent plotter is an error");
        assert_eq!(e.kind, ErrorKind::Device, "{flow:?}: {}", e.message);
        assert_eq!(e.exit_code(), 3);
        assert!(e.message.contains("did not answer"), "{flow:?}: {}", e.message);
        // The last thing sent: discard the buffer, lift the pen, put it away.
        let tail = String::from_utf8_lossy(&sim.ignored[sim.ignored.len().saturating_sub(12)..]).into_owned();
        assert!(sim.ignored.ends_with(b"\x1b.KPU;SP0;"), "{flow:?}: {tail:?}");
        // Nothing the plotter did not take is confirmed.
        let units = PlotJob::hpgl(&job(), 128).units;
        let upto: usize = units[..confirmed].iter().map(Vec::len).sum();
        assert!(upto < 400, "{flow:?}: {confirmed} units ({upto} bytes) confirmed");
    }
}

#[test]
fn a_plotter_that_answers_but_takes_nothing_is_a_stall_once_its_motion_is_over() {
    for flow in FLOWS {
        let faults = Faults { wedged_at: Some(400), ..Faults::default() };
        let (r, _, _) = run(flow, faults);
        let e = r.expect_err("a wedged plotter is an error");
        assert_eq!(e.kind, ErrorKind::Device, "{flow:?}: {}", e.message);
        assert_eq!(e.exit_code(), 3);
        // With hardware flow a full plotter takes nothing, not even the query: it is not answering.
        let why = if flow == Flow::Hardware { "did not answer" } else { "stopped taking data" };
        assert!(e.message.contains(why), "{flow:?}: {}", e.message);
    }
}
