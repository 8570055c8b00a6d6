//! Fault injection over real pseudo-terminals: for every protocol, seeded runs (12 by default, each
//! fatal fault kind four times; `PENPLOT_FAULT_RUNS=50` for the long campaign) in which the
//! simulated device delays, stalls, storms XOFF, garbles replies and then fails (an RS-232 error or
//! a refused line, an unplugged cable, a power cycle); each failure is followed by a resume from the
//! checkpoint the streamer confirmed, on a fresh link, until the job completes. The sheet — what all
//! the runs drew — must hold every segment sent, nothing that was not sent, and nothing drawn twice
//! beyond what a buffer holds.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

use penplot::device::grbl::{stream_grbl_units, GrblOptions, GRBL_PLANNER, GRBL_SEGMENTS};
use penplot::device::marlin::{stream_marlin_units, MarlinOptions, MARLIN_QUEUE};
use penplot::device::{
    stream_units, Faults, Flow, GrblSim, MarlinSim, PlotJob, Recorder, SimConfig, Simulator, StreamOptions,
};
use penplot::geom::{Drawing, PageSize, Point, Polyline};
use penplot::ErrorKind;
use serialport::{SerialPort, TTYPort};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Seeded runs per protocol: 12 (every fatal fault — RS-232 error or refused line, unplugged cable,
/// power cycle — four times, each with its own stalls, storms, delays and garbled replies), or
/// `PENPLOT_FAULT_RUNS`.
///
/// The streamers' reply timeout is short here (150 ms) so that a plotter switched off is found
/// quickly; a reply that a loaded machine delays past it only makes one more failed attempt and
/// resume, which the runs' invariant (every segment drawn, nothing drawn twice beyond what one
/// resume repeats per attempt) covers, so the outcome does not depend on timing.
fn runs() -> u64 {
    std::env::var("PENPLOT_FAULT_RUNS").ok().and_then(|v| v.parse().ok()).unwrap_or(12)
}

/// Short strokes and one long one, on A4: a few kilobytes of plot data.
fn drawing() -> Drawing {
    drawing_of(120, 300)
}

/// `strokes` short strokes and a spiral of `spiral` points.
fn drawing_of(strokes: usize, spiral: usize) -> Drawing {
    let mut s = 99u64;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut d = Drawing::new(PageSize::new(297.0, 210.0));
    for _ in 0..strokes {
        let a = Point::new(20.0 + r() * 250.0, 20.0 + r() * 170.0);
        let b = a + Point::new(r() * 12.0 - 6.0, r() * 12.0 - 6.0);
        let c = b + Point::new(r() * 8.0 - 4.0, r() * 8.0 - 4.0);
        d.add(1 + (r() * 2.0) as u32, Polyline::new(vec![a, b, c]));
    }
    let spiral: Vec<Point> = (0..spiral)
        .map(|i| {
            let t = i as f64 * 0.15;
            Point::new(148.0 + t.cos() * (5.0 + t * 2.0), 105.0 + t.sin() * (5.0 + t * 2.0))
        })
        .collect();
    d.add(1, Polyline::new(spiral));
    d
}

/// Segments between integer device positions, each drawn once per occurrence, direction ignored.
fn segments(strokes: impl Iterator<Item = Vec<Point>>) -> HashMap<[i64; 4], usize> {
    let mut m = HashMap::new();
    for s in strokes {
        for w in s.windows(2) {
            let a = [w[0].x.round() as i64, w[0].y.round() as i64];
            let b = [w[1].x.round() as i64, w[1].y.round() as i64];
            if a == b {
                continue;
            }
            let k = if a <= b { [a[0], a[1], b[0], b[1]] } else { [b[0], b[1], a[0], a[1]] };
            *m.entry(k).or_insert(0) += 1;
        }
    }
    m
}

/// Nothing lost, nothing foreign, at most `bound` segments drawn twice.
fn same_drawing(sent: &HashMap<[i64; 4], usize>, drawn: &HashMap<[i64; 4], usize>, bound: usize, what: &str) {
    for (k, &n) in sent {
        let got = drawn.get(k).copied().unwrap_or(0);
        assert!(got >= n, "{what}: segment {k:?} sent {n}× but drawn {got}×");
    }
    let mut extra = 0;
    for (k, &n) in drawn {
        let want = sent.get(k).copied();
        assert!(want.is_some(), "{what}: segment {k:?} drawn but never sent");
        extra += n - want.unwrap_or(0);
    }
    assert!(extra <= bound, "{what}: {extra} segments drawn twice, more than the bound {bound}");
}

/// The largest number of segments in any run of `bytes` consecutive bytes of the job's units.
fn segments_in_window(job: &PlotJob, bytes: usize, per_unit: impl Fn(&[u8]) -> usize) -> usize {
    let counts: Vec<(usize, usize)> = job.units.iter().map(|u| (u.len(), per_unit(u))).collect();
    let mut best = 0;
    for i in 0..counts.len() {
        let (mut b, mut s) = (0, 0);
        for &(len, n) in &counts[i..] {
            if b + len > bytes + len {
                break;
            }
            b += len;
            s += n;
        }
        best = best.max(s);
    }
    best
}

fn pair() -> (TTYPort, TTYPort) {
    let (mut master, mut slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(2)).unwrap();
    slave.set_timeout(Duration::from_millis(5)).unwrap();
    (master, slave)
}

/// The benign faults the runs after the first failure keep (delays, garbled replies), seeded anew
/// for each attempt.
fn benign(seed: u64, attempt: u64) -> Faults {
    Faults { seed: seed * 100 + attempt, reply_delay_ms: 3, corrupt_every: 9, ..Faults::default() }
}

const RATE: f64 = 80_000.0;
const BUFFER: usize = 1024;

fn hp_campaign(flow: Flow) {
    let opts = penplot::job::Options { device: Some("hp7475a".into()), ..Default::default() };
    let (data, _) = penplot::job::to_hpgl(&drawing(), &opts).unwrap();
    let job = PlotJob::hpgl(&data, 256);
    let sent = segments(penplot::input::parse_hpgl(&data).strokes.into_iter().map(|s| s.1));
    // A resume draws again at most what was in the buffer (and on the way): count its segments.
    // Xon/Xoff and hardware flow confirm by a query every quarter buffer sent.
    let window =
        if matches!(flow, Flow::XonXoff | Flow::Hardware) { BUFFER + BUFFER / 4 + 64 } else { BUFFER + 64 };
    // Segments a unit draws, as the HP-GL interpreter reads it.
    let per_resume = segments_in_window(&job, window, |u| {
        let mut n = 0;
        penplot::lang::hpgl::Interpreter::new().run(u, &mut |e| {
            if let penplot::lang::hpgl::Event::Move { down: true, .. } = e {
                n += 1;
            }
        });
        n
    });
    let mut resumes_total = 0;
    for seed in 0..runs() {
        // One sheet of paper on one plotter across all the runs.
        let mut sheet: Vec<u8> = Vec::new();
        let mut start = 0usize;
        let mut resumes = 0;
        let mut done_ok = false;
        for attempt in 0..8u64 {
            let (mut master, mut slave) = pair();
            let mut cfg = SimConfig::new(BUFFER, RATE, "7475A");
            cfg.flow = flow;
            cfg.faults =
                if attempt == 0 { Faults::seeded(seed, job.bytes(), 60, 300) } else { benign(seed, attempt) };
            cfg.sheet = std::mem::take(&mut sheet);
            let stop = Arc::new(AtomicBool::new(false));
            let s2 = stop.clone();
            let sim = std::thread::spawn(move || {
                Simulator::new(cfg).run(&mut master, || s2.load(Ordering::SeqCst))
            });
            let (units, pre) = job.from_unit(start);
            let so = StreamOptions {
                flow,
                reserve: 128,
                stall: Duration::from_secs(2),
                reply_timeout: Duration::from_millis(150),
                line_rate: RATE,
                xoff_threshold: 256,
                poll: Duration::from_millis(40),
                // The profile's speeds, as `plot` passes them (the simulator moves instantly).
                pace: penplot::device::Pace::of(&penplot::profile::Profile::find("hp7475a").unwrap()),
                ..StreamOptions::default()
            };
            let mut rec = Recorder { confirmed: start, ..Recorder::default() };
            let t0 = std::time::Instant::now();
            let r = stream_units(&mut slave, &units, pre, start, &so, &mut rec);
            if std::env::var("FAULTS_DEBUG").is_ok() {
                eprintln!("{flow:?} seed {seed} attempt {attempt}: {:?} ok={}", t0.elapsed(), r.is_ok());
            }
            stop.store(true, Ordering::SeqCst);
            let rep = sim.join().unwrap();
            drop(slave);
            assert!(!rep.overflowed, "{flow:?} seed {seed}: the buffer overflowed");
            sheet = rep.plotted;
            match r {
                Ok(_) => {
                    assert_eq!(rec.confirmed, job.units.len());
                    done_ok = true;
                    break;
                }
                Err(e) => {
                    if std::env::var("FAULTS_DEBUG").is_ok() {
                        eprintln!(
                            "{flow:?} seed {seed} attempt {attempt}: {} (confirmed {})",
                            e.message, rec.confirmed
                        );
                    }
                    assert_eq!(e.kind, ErrorKind::Device, "{flow:?} seed {seed}: {}", e.message);
                    assert!(!e.message.contains('\n'));
                    assert!(rec.confirmed >= start, "confirmations never go back");
                    start = rec.confirmed;
                    resumes += 1;
                }
            }
        }
        assert!(done_ok, "{flow:?} seed {seed}: not finished after 8 attempts");
        let drawn = segments(penplot::input::parse_hpgl(&sheet).strokes.into_iter().map(|s| s.1));
        if resumes == 0 {
            eprintln!("DEBUG {flow:?} seed {seed} no resume");
        }
        same_drawing(&sent, &drawn, resumes * per_resume, &format!("{flow:?} seed {seed}"));
        resumes_total += resumes;
    }
    // Every seed carries one fatal fault: the resume path was exercised each time.
    assert!(resumes_total >= runs() as usize, "{flow:?}: {resumes_total} resumes");
}

#[test]
fn buffer_query_survives_seeded_fault_runs() {
    hp_campaign(Flow::BufferQuery);
}

#[test]
fn xon_xoff_survives_seeded_fault_runs() {
    hp_campaign(Flow::XonXoff);
}

#[test]
fn enq_ack_survives_seeded_fault_runs() {
    hp_campaign(Flow::EnqAck);
}

#[test]
fn hardware_flow_survives_seeded_fault_runs() {
    hp_campaign(Flow::Hardware);
}

fn gcode_job(device: &str) -> (PlotJob, penplot::profile::Profile, String) {
    let opts = penplot::job::Options { device: Some(device.into()), ..Default::default() };
    // Fewer strokes than for HP-GL: a G-code line carries one point in about 20 bytes.
    let (code, _) = penplot::job::to_gcode(&drawing_of(50, 120), &opts).unwrap();
    let code = String::from_utf8(code).unwrap();
    let profile = penplot::profile::Profile::find(device).unwrap();
    (PlotJob::gcode(&code, profile.gcode.as_ref()), profile, code)
}

fn gcode_segments(text: &str, profile: &penplot::profile::Profile) -> HashMap<[i64; 4], usize> {
    // G-code positions in µm, so that rounding compares them exactly.
    let p = penplot::input::parse_gcode(text, profile.gcode.as_ref());
    segments(p.strokes.into_iter().map(|s| s.into_iter().map(|q| q * 1000.0).collect()))
}

/// One G-code device's campaign: for every seed, attempts until the plot finishes — the first with
/// the seed's faults (`storms`: whether XOFF storms are among them), the rest benign — each resumed
/// from what the last confirmed. `attempt` streams `units` from `start` to a simulator with the
/// given faults and returns the streamer's result and the lines the machine executed. The sheet
/// must show the job's drawing, with at most `per_resume` lines drawn again per resume.
fn gcode_campaign(
    device: &str,
    name: &str,
    storms: bool,
    per_resume: usize,
    mut attempt: impl FnMut(
        u64,
        Faults,
        &[Vec<u8>],
        usize,
        usize,
        &[String],
        &mut Recorder,
    ) -> (penplot::Result<()>, Vec<String>),
) {
    let (job, profile, code) = gcode_job(device);
    let sent = gcode_segments(&code, &profile);
    let pen_up = profile.gcode.as_ref().unwrap().pen_up.clone();
    let mut resumes_total = 0;
    for seed in 0..runs() {
        let mut sheet = String::new();
        let mut start = 0;
        let mut resumes = 0;
        let mut finished = false;
        for n in 0..8u64 {
            let faults = if n == 0 {
                let mut f = Faults::seeded(seed, job.bytes(), 60, 300);
                if !storms {
                    f.storm_at.clear();
                }
                f
            } else {
                benign(seed, n)
            };
            let (units, pre) = job.from_unit(start);
            let mut rec = Recorder { confirmed: start, ..Recorder::default() };
            let (r, executed) = attempt(seed, faults, &units, pre, start, &pen_up, &mut rec);
            for l in &executed {
                sheet.push_str(l);
                sheet.push('\n');
            }
            match r {
                Ok(()) => {
                    finished = true;
                    break;
                }
                Err(e) => {
                    assert_eq!(e.kind, ErrorKind::Device, "{name} seed {seed}: {}", e.message);
                    start = rec.confirmed;
                    resumes += 1;
                }
            }
        }
        assert!(finished, "{name} seed {seed}: not finished after 8 attempts");
        let bound = resumes * per_resume;
        same_drawing(&sent, &gcode_segments(&sheet, &profile), bound, &format!("{name} seed {seed}"));
        resumes_total += resumes;
    }
    assert!(resumes_total >= runs() as usize, "{name}: {resumes_total} resumes");
}

#[test]
fn grbl_survives_seeded_fault_runs() {
    // A resume draws again at most the planner's and the segment buffer's lines (and those
    // waiting in the receive buffer).
    gcode_campaign(
        "grbl-servo",
        "Grbl",
        true,
        GRBL_PLANNER + GRBL_SEGMENTS + 16,
        |seed, faults, units, pre, start, pen_up, rec| {
            let (mut master, mut slave) = pair();
            let stop = Arc::new(AtomicBool::new(false));
            let s2 = stop.clone();
            // Grbl 1.1h with the profile's settings, its clock (motion and line) 50 times faster
            // than real time.
            let grbl = GrblSim {
                faults,
                ..GrblSim::of(&penplot::profile::Profile::find("grbl-servo").unwrap(), 50.0)
            };
            let sim = std::thread::spawn(move || grbl.run(&mut master, || s2.load(Ordering::SeqCst)));
            let o = GrblOptions {
                timeout: Duration::from_millis(600),
                pen_up: pen_up.to_vec(),
                ..GrblOptions::default()
            };
            let r = stream_grbl_units(&mut slave, units, pre, start, &o, rec);
            stop.store(true, Ordering::SeqCst);
            let rep = sim.join().unwrap();
            drop(slave);
            assert!(!rep.overflowed, "Grbl seed {seed}: the receive buffer overflowed");
            (r.map(|_| ()), rep.executed)
        },
    );
}

#[test]
fn marlin_survives_seeded_fault_runs() {
    let mut resent_total = 0;
    gcode_campaign(
        "marlin",
        "Marlin",
        false,
        MARLIN_QUEUE + 1,
        |seed, faults, units, pre, start, pen_up, rec| {
            let (mut master, mut slave) = pair();
            let stop = Arc::new(AtomicBool::new(false));
            let s2 = stop.clone();
            let sim = std::thread::spawn(move || {
                MarlinSim { corrupt_every: 40, seed, faults, motors: None }
                    .run(&mut master, || s2.load(Ordering::SeqCst))
            });
            let r = stream_marlin_units(
                &mut slave,
                units,
                pre,
                start,
                &MarlinOptions {
                    timeout: Duration::from_millis(600),
                    pen_up: pen_up.to_vec(),
                    pen_changes: Vec::new(),
                },
                rec,
            );
            stop.store(true, Ordering::SeqCst);
            let executed = sim.join().unwrap();
            drop(slave);
            (r.map(|rep| resent_total += rep.resent), executed)
        },
    );
    assert!(resent_total > 0, "corrupted lines exercised Resend");
}
