//! Time and peak memory of the default optimisation at 10k, 100k and 1M random lines, one size per
//! process so the peak resident set is the size's own: `cargo run --release --example ops_scaling -- N`.

use penplot::geom::{Drawing, PageSize, Point, Polyline};
use penplot::ops::{optimize, Optimize, Stats};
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
    let mut s = 1u64;
    let mut r = move || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut d = Drawing::new(PageSize::new(210.0, 297.0));
    for _ in 0..n {
        let a = Point::new(r() * 210.0, r() * 297.0);
        let (len, ang) = (1.0 + 9.0 * r(), r() * std::f64::consts::TAU);
        d.add(1, Polyline::new(vec![a, a + Point::new(ang.cos(), ang.sin()) * len]));
    }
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
