//! Occlusion cost against size (issue #18): N filled and stroked shapes (random circles and
//! squares, 4–20 mm, over each other on a 200 × 200 mm page, seeded) read from SVG with and without
//! `--occlude`, 1k → 10k → 100k shapes:
//! `cargo run --release --example occlusion_scaling [-- N...]`.
//!
//! Each row: shapes, read time without occlusion, with it, the strokes left and the share of the
//! outline length still visible.

use penplot::input::{read_svg, SvgOptions};
use penplot::rng::Rng;
use std::fmt::Write as _;
use std::time::Instant;

fn svg(n: usize, seed: u64) -> String {
    let mut rng = Rng(seed);
    let mut s = String::from(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="200mm" viewBox="0 0 200 200">"#,
    );
    for i in 0..n {
        let (x, y) = (rng.next_f64() * 200.0, rng.next_f64() * 200.0);
        let r = 2.0 + rng.next_f64() * 8.0;
        if i % 2 == 0 {
            let _ = write!(s, r#"<circle cx="{x:.3}" cy="{y:.3}" r="{r:.3}" fill="white" stroke="black"/>"#);
        } else {
            let _ = write!(
                s,
                r#"<rect x="{:.3}" y="{:.3}" width="{:.3}" height="{:.3}" fill="white" stroke="black"/>"#,
                x - r,
                y - r,
                2.0 * r,
                2.0 * r
            );
        }
    }
    s.push_str("</svg>");
    s
}

fn main() {
    let sizes: Vec<usize> = {
        let v: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
        if v.is_empty() {
            vec![1_000, 10_000, 100_000]
        } else {
            v
        }
    };
    println!("| shapes | read, s | read with --occlude, s | strokes left | outline visible |");
    println!("| ---: | ---: | ---: | ---: | ---: |");
    for n in sizes {
        let text = svg(n, 7);
        let read = |occlude: bool| {
            let o = SvgOptions { occlude, ..SvgOptions::default() };
            let t = Instant::now();
            let (d, _) = read_svg(text.as_bytes(), "shapes.svg", None, &o).expect("reads");
            (t.elapsed().as_secs_f64(), d)
        };
        let (plain_s, plain) = read(false);
        let (occ_s, occ) = read(true);
        let len = |d: &penplot::geom::Drawing| d.paths().map(|p| p.length()).sum::<f64>();
        println!(
            "| {n} | {plain_s:.3} | {occ_s:.3} | {} | {:.1} % |",
            occ.path_count(),
            100.0 * len(&occ) / len(&plain)
        );
    }
}
