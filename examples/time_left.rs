//! The "time left" a plot shows, against the time it really took: plots a drawing to the simulated
//! plotter of a device (which moves motors at the profile's speeds, `SPEEDUP` times faster than the
//! plotter) and prints, at 25, 50 and 75 % of the time the plot really took, the time left shown
//! then and the time that was really left, both in the plotter's seconds.
//!
//! ```text
//! cargo run --release --example time_left -- [INPUT] [DEVICE] [SPEEDUP]
//! ```
//! (defaults: `examples/demo.toml`, `hp7475a`, 5).

use penplot::session::{Observer, PlotRequest, Progress, Target};
use std::time::Instant;

struct Record {
    began: Instant,
    /// (fraction of the bytes sent, seconds since the start, seconds left shown).
    seen: Vec<(f64, f64, f64)>,
}

impl Observer for Record {
    fn progress(&mut self, p: &Progress) {
        let f = p.sent as f64 / p.total.max(1) as f64;
        self.seen.push((f, self.began.elapsed().as_secs_f64(), p.time_left_s));
    }
}

fn main() -> penplot::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let input = args.first().cloned().unwrap_or_else(|| "examples/demo.toml".into());
    let device = args.get(1).cloned().unwrap_or_else(|| "hp7475a".into());
    let speedup: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let options =
        penplot::job::Options { optimize: true, device: Some(device.clone()), ..Default::default() };
    let (drawing, _) = penplot::job::load(&input, &options)?;
    let profile = penplot::profile::Profile::find(&device)?;
    let dir = std::env::temp_dir().join(format!("penplot-time-left-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| penplot::Error::usage(e.to_string()))?;
    let sheet = dir.join("sheet.svg").to_string_lossy().into_owned();
    let paper = profile.paper(options.paper.as_deref())?.name.clone();
    let req = PlotRequest {
        input: input.clone(),
        drawing,
        paper,
        profile,
        options,
        target: Target::Simulator { sheet, speed: speedup },
        baud: None,
        flow: None,
        checkpoint: Some(dir.join("cp").to_string_lossy().into_owned()),
        resume: false,
    };
    let mut rec = Record { began: Instant::now(), seen: Vec::new() };
    penplot::session::plot(req, &mut rec)?;
    let total = rec.began.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    println!("{input} on a simulated {device}, {speedup}x: {:.1} s of the plotter's time", total * speedup);
    println!("| at | time left shown | really left | error |");
    println!("| ---: | ---: | ---: | ---: |");
    for at in [0.25, 0.5, 0.75] {
        if let Some(&(_, t, shown)) = rec.seen.iter().find(|s| s.1 >= at * total) {
            let real = total - t;
            println!(
                "| {:.0} % | {:.1} s | {:.1} s | {:+.0} % |",
                at * 100.0,
                shown * speedup,
                real * speedup,
                100.0 * (shown / real - 1.0)
            );
        }
    }
    Ok(())
}
