//! Text layout cost against the number of characters (issue #19): `cargo bench --bench text`.
//! 1,000, 10,000 and 100,000 characters (10× a step) of a pangram in lines of 80, set in
//! `hershey-sans` at a point, along a spiral path, and as SVG `<text>` read through usvg. The goal:
//! 10,000 characters set in under 50 ms.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use penplot::geom::Point;
use penplot::text::{layout, layout_on_path, Face, TextStyle};

fn sample(n: usize) -> String {
    let pangram = "The quick brown fox jumps over the lazy dog. Sphinx of black quartz, judge my vow! ";
    let mut s = String::with_capacity(n + n / 80);
    for (i, c) in pangram.chars().cycle().take(n).enumerate() {
        if i > 0 && i % 80 == 0 {
            s.push('\n');
        }
        s.push(c);
    }
    s
}

fn bench(c: &mut Criterion) {
    let style = TextStyle::new(Face::default_face(), 3.0);
    // A spiral long enough for 100,000 characters of 3 mm capitals (about 2.6 m of text).
    let spiral: Vec<Point> = (0..20_000)
        .map(|k| {
            let t = k as f64 * 0.05;
            Point::new(500.0 + (20.0 + 2.5 * t) * t.cos(), 500.0 + (20.0 + 2.5 * t) * t.sin())
        })
        .collect();
    let mut g = c.benchmark_group("text");
    g.sample_size(20);
    // Read the faces once, as a program does on its first label.
    let _ = layout("warm up", Point::ZERO, &style);
    for n in [1_000usize, 10_000, 100_000] {
        let text = sample(n);
        let one_line = text.replace('\n', " ");
        let svg = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1000mm\" height=\"1000mm\" viewBox=\"0 0 1000 1000\">{}</svg>",
            text.lines().enumerate().map(|(i, l)| format!("<text x=\"10\" y=\"{}\" font-size=\"4\">{l}</text>", 10 + 5 * i)).collect::<String>()
        );
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("layout", n), &text, |b, t| {
            b.iter(|| layout(t, Point::new(10.0, 10.0), &style).unwrap().strokes.len())
        });
        g.bench_with_input(BenchmarkId::new("on_path", n), &one_line, |b, t| {
            b.iter(|| layout_on_path(t, &spiral, None, &style).unwrap().strokes.len())
        });
        g.bench_with_input(BenchmarkId::new("svg_text", n), &svg, |b, s| {
            b.iter(|| {
                let opts = penplot::input::SvgOptions::default();
                penplot::input::read_svg(s.as_bytes(), "bench.svg", None, &opts).unwrap().0.path_count()
            })
        });
    }
    // Reading the data: every shipped JHF file parsed (what the faces do once, lazily, on first use).
    let files: Vec<String> = std::fs::read_dir("src/text/fonts")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter(|e| e.path().extension().is_some_and(|x| x == "jhf"))
                .filter_map(|e| std::fs::read_to_string(e.path()).ok())
                .collect()
        })
        .unwrap_or_default();
    let bytes: usize = files.iter().map(String::len).sum();
    g.throughput(Throughput::Bytes(bytes as u64));
    g.bench_function("parse_every_jhf", |b| {
        b.iter(|| files.iter().map(|f| penplot::text::jhf::parse(f).map_or(0, |g| g.len())).sum::<usize>())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
