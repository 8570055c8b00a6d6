//! Time and peak memory of the default optimisation at 10k, 100k and 1M random lines, one size per
//! process so the peak resident set is the size's own: `cargo run --release --example ops_scaling -- N`.

#[path = "../benches/common/random_lines.rs"]
mod random_lines;

use penplot::ops::{optimize, Optimize, Stats};
use random_lines::random_lines;
use std::time::Instant;

fn peak_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let mut d = random_lines(n, 1);
    let before_kib = peak_rss_kib();
    let greedy = {
        let mut g = d.clone();
        penplot::ops::sort::sort_drawing_with(&mut g, 0);
        Stats::of(&g).pen_up_mm
    };
    let t = Instant::now();
    optimize(&mut d, &Optimize::default());
    let secs = t.elapsed().as_secs_f64();
    let s = Stats::of(&d);
    println!(
        "| {n} | {secs:.3} | {:.0} | {:.1} | {:.1} | {:.3} | {} |",
        secs * 1e9 / n as f64,
        greedy / 1000.0,
        s.pen_up_mm / 1000.0,
        s.pen_up_mm / greedy,
        peak_rss_kib().max(before_kib) / 1024
    );
}
