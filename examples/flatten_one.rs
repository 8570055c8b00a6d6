//! Flattens random cubics once with one library, for instruction counts and profiles rather than
//! timings: `valgrind --tool=callgrind target/release/examples/flatten_one penplot 20000 0.01`
//! (library `penplot`, `kurbo` or `lyon`; number of curves; tolerance in mm). Prints the number of
//! points, so that two builds can be checked to give the same polylines' sizes.

#[path = "../benches/common/flatten_quality.rs"]
#[allow(dead_code)]
mod quality;

use quality::{cubics, flatten_with};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lib = args.get(1).map_or("penplot", String::as_str);
    let n: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let eps: f64 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(0.01);
    let mut f = penplot::curve::Flattener::new(eps);
    let mut out = Vec::new();
    let mut points = 0;
    for c in &cubics(n, 42) {
        flatten_with(lib, c, eps, &mut f, &mut out);
        points += out.len();
    }
    println!("{lib}: {n} cubics at ε {eps} mm, {points} points");
}
