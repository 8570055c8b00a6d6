//! A generative drawing plotted end to end through the library: five rose curves and a Koch
//! snowflake, optimised, written as HP-GL for the HP 7475A, and
//! streamed over a real pseudo-terminal to the simulated plotter, which draws what it received.
//!
//! `cargo run --release --example generative_plot -- [OUT.svg]` (default `generative.svg`).

use penplot::device::{stream_hpgl, SimConfig, Simulator, StreamOptions};
use penplot::fractal::{Fractal, DEFAULT_BUDGET};
use penplot::geom::{Drawing, PageSize, Point, Polyline};
use serialport::{SerialPort, TTYPort};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "generative.svg".into());
    let page = PageSize::named("a4").ok_or("no A4")?.landscape();
    let mut d = Drawing::new(page);
    // Rose curves r = cos(kθ) for k = 2..6, one pen each, sampled finely on the page.
    for (i, k) in (2..=6).enumerate() {
        let centre = Point::new(40.0 + 54.0 * i as f64, 60.0);
        let pts: Vec<Point> = (0..=2000)
            .map(|j| {
                let t = j as f64 / 2000.0 * std::f64::consts::TAU;
                let r = 22.0 * (k as f64 * t).cos();
                centre + Point::new(r * t.cos(), r * t.sin())
            })
            .collect();
        d.add(1 + (i as u32 % 3), Polyline::new(pts));
    }
    // A Koch snowflake of depth 4 below them, 90 mm wide, centred at (148.5, 145).
    let flake = Fractal::named("koch-snowflake", 4).ok_or("no snowflake")?.generate(DEFAULT_BUDGET)?;
    let b = flake.iter().fold(penplot::geom::Rect::EMPTY, |r, s| r.union(&s.bounds()));
    let k = 90.0 / b.width();
    for s in flake {
        let pts = s.points.iter().map(|q| Point::new(148.5, 145.0) + (*q - b.center()) * k).collect();
        d.add(3, Polyline::new(pts));
    }
    penplot::ops::optimize(&mut d, &penplot::ops::Optimize::default());
    let stats = penplot::ops::Stats::of(&d);
    let opts = penplot::job::Options::default();
    let (hpgl, warnings) = penplot::job::to_hpgl(&d, &opts)?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    // The simulated 7475A on one end of a pseudo-terminal, penplot's streamer on the other.
    let (mut plotter, mut host) = TTYPort::pair()?;
    plotter.set_timeout(Duration::from_millis(5))?;
    host.set_timeout(Duration::from_millis(20))?;
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let sim = std::thread::spawn(move || {
        // 1024-byte buffer, consuming 20 kB/s so the example ends in a second or two.
        Simulator::new(SimConfig::new(1024, 20_000.0, "7475A"))
            .run(&mut plotter, || d2.load(Ordering::SeqCst))
    });
    let report = stream_hpgl(&mut host, &hpgl, &StreamOptions::default(), |_, _| {})?;
    done.store(true, Ordering::SeqCst);
    let plotted = sim.join().map_err(|_| "the simulator failed")?;
    let drawn = penplot::input::parse_hpgl(&plotted.plotted);
    let map_page = penplot::geom::PageSize::new(page.width, page.height);
    let profile = penplot::profile::Profile::find("hp7475a")?;
    let paper = profile.paper(None)?;
    let map = penplot::output::PlotterMap::new(&profile, paper, map_page);
    let sheet = drawn.to_drawing(Some((&map, map_page)), profile.unit_mm);
    penplot::output::write_atomic(&out, penplot::output::write_svg(&sheet, false).as_bytes())?;
    println!(
        "{} strokes, {:.0} mm pen down, {:.0} mm pen up; {} bytes streamed with {} buffer queries; the plotter drew {} strokes → {out}",
        stats.paths,
        stats.pen_down_mm,
        stats.pen_up_mm,
        hpgl.len(),
        report.queries,
        sheet.path_count()
    );
    Ok(())
}
