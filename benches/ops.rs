//! Toolpath optimisation cost against size (issue #6): `cargo bench --bench ops`.
//! Random straight lines 1–10 mm long on A4 (as the corpus's random_lines_10k), 10k → 100k → 1M
//! strokes, through the default merge + sort (greedy, 2-opt, Or-opt) + reloop.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use penplot::geom::{Drawing, PageSize, Point, Polyline};
use penplot::ops::{optimize, Optimize};

/// `n` random lines on an A4 page (seeded, so every run sees the same drawing).
pub fn random_lines(n: usize, seed: u64) -> Drawing {
    let mut s = seed;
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
    d
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("optimize_random_lines");
    g.sample_size(10);
    for n in [10_000usize, 100_000, 1_000_000] {
        let d = random_lines(n, 1);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &d, |b, d| {
            b.iter(|| {
                let mut x = d.clone();
                optimize(&mut x, &Optimize::default());
                x.path_count()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
