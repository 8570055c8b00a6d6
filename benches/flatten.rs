//! Flattening, side by side with kurbo and lyon_geom in one run (issue #3):
//! `cargo bench --bench flatten`.
//!
//! Prints the quality table for 100,000 random cubics (seed 42) first — segments, segments / N*,
//! worst deviation / ε, curves over ε — then lets criterion time each library on the same curves.

#[path = "common/flatten_quality.rs"]
mod quality;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use quality::*;

fn bench(c: &mut Criterion) {
    let curves = cubics(100_000, 42);
    println!("| ε mm | library | segments | segments / N* | max deviation / ε | curves over ε |");
    for eps in [0.01, 0.05, 0.1] {
        for lib in LIBS {
            let (segs, ratio, worst, over) = quality(lib, &curves, eps, 200);
            println!("| {eps} | {lib} | {segs} | {ratio:.3} | {worst:.3} | {over} |");
        }
    }
    let mut group = c.benchmark_group("flatten_100k_cubics");
    group.sample_size(10);
    group.throughput(Throughput::Elements(curves.len() as u64));
    for eps in [0.01, 0.05, 0.1] {
        for lib in LIBS {
            group.bench_with_input(BenchmarkId::new(lib, eps), &eps, |b, &eps| {
                let mut f = penplot::curve::Flattener::new(eps);
                let mut out = Vec::new();
                b.iter(|| {
                    let mut n = 0;
                    for c in &curves {
                        flatten_with(lib, c, eps, &mut f, &mut out);
                        n += out.len();
                    }
                    n
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
