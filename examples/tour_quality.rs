//! Pen-up travel of the tour against effort, and the lower bound (issue #22):
//! `cargo run --release --example tour_quality -- [--bound] [--effort E]... INPUT...`, where an
//! INPUT is an SVG file or `random:N:SEED` (N random 1–10 mm lines on A4, as `benches/ops.rs`).
//! For each input: the strokes after merging, the greedy travel, then for each effort (kicks per
//! 100 strokes, seed 1) the travel and the time of the sort alone; with `--bound`, the Held–Karp
//! 1-tree lower bound of the stroke set (a single layer is required for it).

#[path = "../benches/common/random_lines.rs"]
mod random_lines;

use penplot::geom::Drawing;
use penplot::ops::{sort, tour, Optimize, Stats};
use std::time::Instant;

fn load(input: &str) -> Drawing {
    if let Some(spec) = input.strip_prefix("random:") {
        let mut it = spec.split(':').map(|x| x.parse::<u64>().unwrap_or(1));
        let (n, seed) = (it.next().unwrap_or(1000), it.next().unwrap_or(1));
        return random_lines::random_lines(n as usize, seed);
    }
    let opts = penplot::job::Options { optimize: false, ..Default::default() };
    match penplot::job::load(input, &opts) {
        Ok((d, _)) => d,
        Err(e) => {
            eprintln!("{input}: {e}");
            std::process::exit(1)
        }
    }
}

fn main() {
    let mut efforts = Vec::new();
    let mut bound = false;
    let mut inputs = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--effort" => efforts.push(args.next().and_then(|e| e.parse().ok()).unwrap_or(0usize)),
            "--bound" => bound = true,
            _ => inputs.push(a),
        }
    }
    if efforts.is_empty() {
        efforts.push(tour::DEFAULT_EFFORT);
    }
    for input in &inputs {
        let mut d = load(input);
        // Merge as the default optimisation does, then sort with each effort.
        penplot::ops::optimize(&mut d, &Optimize { sort: false, reloop: false, ..Optimize::default() });
        let strokes = d.path_count();
        let mut g = d.clone();
        sort::sort_drawing_with(&mut g, 0);
        let greedy = Stats::of(&g).pen_up_mm;
        let mut row = format!("{input} | {strokes} | {greedy:.1}");
        let mut best = f64::INFINITY;
        for &effort in &efforts {
            let mut x = d.clone();
            let t = Instant::now();
            sort::sort_drawing_by(&mut x, &tour::Search { effort, ..tour::Search::default() }, |l| l);
            let s = t.elapsed().as_secs_f64();
            let up = Stats::of(&x).pen_up_mm;
            best = best.min(up);
            row += &format!(" | e{effort}: {up:.1} mm {s:.3} s");
        }
        if bound {
            if d.layers.len() == 1 {
                let t = Instant::now();
                let b = tour::lower_bound(&d.layers[0].paths, None, best);
                row += &format!(
                    " | bound {b:.1} ({:.1} s) best/bound {:.4}",
                    t.elapsed().as_secs_f64(),
                    best / b
                );
            } else {
                row += &format!(" | {} layers: no bound", d.layers.len());
            }
        }
        println!("{row}");
    }
}
