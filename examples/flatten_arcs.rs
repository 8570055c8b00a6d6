//! Flattening time for circle arcs (exact conics): 20,000 random arcs of 1 to 5 radians, radius 1–51
//! mm (seed 1), best of 3 runs at each tolerance.
//!
//! `cargo run --release --example flatten_arcs`

use penplot::curve::{flatten_path, BezierPath, RationalBezier, Segment};
use penplot::geom::Point;
use std::time::Instant;

fn main() {
    let mut s = 1u64;
    let mut r = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut segments = Vec::new();
    for _ in 0..20_000 {
        let centre = Point::new(r() * 100.0, r() * 100.0);
        let radius = 1.0 + r() * 50.0;
        let start = r() * 6.0;
        let sweep = 1.0 + r() * 4.0;
        segments.extend(
            RationalBezier::circle_arc(centre, radius, start, sweep).into_iter().map(Segment::Rational),
        );
    }
    let pieces = segments.len();
    let path = BezierPath::new(segments);
    println!("20000 circle arcs ({pieces} conic pieces)");
    for eps in [0.01, 0.05, 0.1] {
        let (mut best, mut points) = (f64::INFINITY, 0);
        for _ in 0..3 {
            let t = Instant::now();
            let pl = flatten_path(&path, eps);
            best = best.min(t.elapsed().as_secs_f64());
            points = pl.points.len();
        }
        println!(
            "ε {eps} mm: {:.1} ms, {points} points, {:.0} ns a piece",
            best * 1e3,
            best * 1e9 / pieces as f64
        );
    }
}
