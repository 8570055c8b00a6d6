//! Clipping cost against size (issue #18): a random walk of S segments (steps up to 2 mm on a
//! 200 × 200 mm page, seeded) clipped to a star-shaped polygon of E edges (even-odd, its points on
//! radii 40–90 mm about the page's centre), S from 10k to 1M and E from 100 to 10k:
//! `cargo run --release --example region_scaling`.

use penplot::geom::{Point, Polyline};
use penplot::ops::hatch::FillRule;
use penplot::ops::region::{clip_to_region, Keep, Region};
use penplot::rng::Rng;
use std::time::Instant;

fn main() {
    println!("| segments | edges | clip, ms | ns / segment | pieces | inside |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: |");
    for &(s, e) in
        &[(10_000usize, 100usize), (10_000, 1_000), (100_000, 1_000), (1_000_000, 1_000), (100_000, 10_000)]
    {
        let mut rng = Rng(3);
        let c = Point::new(100.0, 100.0);
        let star: Vec<Point> = (0..e)
            .map(|k| {
                let a = k as f64 / e as f64 * std::f64::consts::TAU;
                let r = 40.0 + 50.0 * rng.next_f64();
                c + Point::new(a.cos(), a.sin()) * r
            })
            .collect();
        let region = Region::polygons(&[Polyline::new(star)], FillRule::EvenOdd);
        let mut p = c;
        let mut pts = vec![p];
        for _ in 0..s {
            let step = Point::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5) * 4.0;
            p = (p + step).clamp(Point::ZERO, Point::splat(200.0));
            pts.push(p);
        }
        let walk = Polyline::new(pts);
        let t = Instant::now();
        let kept = clip_to_region(&walk, &region, Keep::Inside);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let inside: f64 = kept.iter().map(|k| k.length()).sum::<f64>() / walk.length();
        println!(
            "| {s} | {e} | {ms:.1} | {:.0} | {} | {:.1} % |",
            ms * 1e6 / s as f64,
            kept.len(),
            100.0 * inside
        );
    }
}
