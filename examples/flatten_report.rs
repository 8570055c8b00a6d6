//! Flattening quality and speed against kurbo and lyon on random cubics (the table in BENCHMARKS.md).
//!
//! `cargo run --release --example flatten_report -- [curves] [samples]` (defaults: 100000, 400)
//!
//! For each library and tolerance: total segments, segments / N* (N* = (1/√(8ε))∫√κ ds, integrated
//! numerically), the largest deviation / ε measured by dense sampling of the exact curve against each
//! library's polyline, how many curves exceed ε, and the wall time per curve of the flattening alone
//! (the best of 5 runs, the libraries taking turns, so that a busy moment of the machine does not
//! favour one of them).

#[path = "../benches/common/flatten_quality.rs"]
mod quality;

use quality::*;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let samples: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(400);
    let curves = cubics(n, 42);
    println!("{n} random cubics in [0,100]² mm (seed 42), deviation by {samples} samples per curve\n");
    println!(
        "| ε mm | library | segments | segments / N* | max deviation / ε | curves over ε | ns / curve |"
    );
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: |");
    for eps in [0.01, 0.05, 0.1] {
        let mut best = [f64::INFINITY; LIBS.len()];
        for _ in 0..5 {
            for (k, lib) in LIBS.iter().enumerate() {
                let mut f = penplot::curve::Flattener::new(eps);
                let mut out = Vec::new();
                let t0 = Instant::now();
                for c in &curves {
                    flatten_with(lib, c, eps, &mut f, &mut out);
                }
                best[k] = best[k].min(t0.elapsed().as_nanos() as f64 / n as f64);
            }
        }
        for (k, lib) in LIBS.iter().enumerate() {
            let ns = best[k];
            let (segs, ratio, worst, over) = quality(lib, &curves, eps, samples);
            println!(
                "| {eps} | {lib} | {segs} | {ratio:.3} | {worst:.3} | {over} ({:.1} %) | {ns:.0} |",
                100.0 * over as f64 / n as f64
            );
        }
    }
}
