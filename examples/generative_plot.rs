//! A generative drawing plotted end to end through the library: five rose curves and a Koch
//! snowflake, optimised, and plotted by a [`penplot::session`] on the simulated HP 7475A over a real
//! pseudo-terminal (HP-GL with buffer-query flow control), which draws what it received.
//!
//! `cargo run --release --example generative_plot -- [OUT.svg]` (default `generative.svg`).

use penplot::fractal::{Fractal, DEFAULT_BUDGET};
use penplot::geom::{Drawing, PageSize, Point, Polyline};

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
    // A plot session: the simulated 7475A on the far end of a real pseudo-terminal, penplot's
    // streamer with the profile's flow control on this end, at 20 times the real 9600 baud.
    struct Dots;
    impl penplot::session::Observer for Dots {
        fn note(&mut self, message: &str) {
            eprintln!("{message}");
        }
    }
    let profile = penplot::profile::Profile::find("hp7475a")?;
    let req = penplot::session::PlotRequest {
        input: "generative".into(),
        drawing: d,
        paper: profile.paper(None)?.name.clone(),
        profile,
        options: penplot::job::Options::default(),
        target: penplot::session::Target::Simulator { sheet: out.clone(), speed: 20.0 },
        baud: None,
        flow: None,
        checkpoint: Some(format!("{out}.checkpoint")),
        resume: false,
    };
    let done = penplot::session::plot(req, &mut Dots)?;
    println!(
        "{} strokes, {:.0} mm pen down, {:.0} mm pen up; sent {} to {}; the plotter drew {} strokes → {out}",
        stats.paths,
        stats.pen_down_mm,
        stats.pen_up_mm,
        done.summary,
        done.port,
        done.sheet_strokes.unwrap_or(0)
    );
    Ok(())
}
