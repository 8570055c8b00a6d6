//! Flattening time for rational Béziers: 5,000 random curves with `N` control points (default 4, the
//! pieces of cubic NURBS), uniform in [0, 100]² mm, weights in [0.5, 2] (seed 7), best of 3 runs;
//! then the largest deviation of each polyline from its curve, by 2,000 samples of the exact curve.
//!
//! `cargo run --release --example flatten_general -- [N]`

#[path = "../benches/common/flatten_quality.rs"]
#[allow(dead_code)]
mod quality;

use penplot::curve::{flatten_path, BezierPath, RationalBezier, Segment};
use penplot::geom::Point;
use std::time::Instant;

fn main() {
    let mut s = 7u64;
    let mut r = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(4);
    let mut curves = Vec::new();
    for _ in 0..5000 {
        let points: Vec<Point> = (0..n).map(|_| Point::new(r() * 100.0, r() * 100.0)).collect();
        let weights: Vec<f64> = (0..n).map(|_| 0.5 + r() * 1.5).collect();
        if let Ok(c) = RationalBezier::new(points, weights) {
            curves.push(c);
        }
    }
    let path = BezierPath::new(curves.iter().cloned().map(Segment::Rational).collect());
    for eps in [0.01, 0.05, 0.1] {
        let (mut best, mut points) = (f64::INFINITY, 0);
        for _ in 0..3 {
            let t = Instant::now();
            let pl = flatten_path(&path, eps);
            best = best.min(t.elapsed().as_secs_f64());
            points = pl.points.len();
        }
        let mut worst = 0.0f64;
        for c in &curves {
            let pl = flatten_path(&BezierPath::new(vec![Segment::Rational(c.clone())]), eps);
            for i in 0..=2000 {
                worst = worst.max(quality::dist_to_polyline(c.eval(i as f64 / 2000.0), &pl.points));
            }
        }
        println!(
            "ε {eps} mm: {:.0} ns a curve, {points} points, largest deviation / ε {:.4}",
            best * 1e9 / curves.len() as f64,
            worst / eps
        );
    }
}
