//! Fractal generation cost against output size (issue #4): `cargo bench --bench fractals`.
//! Hilbert orders 6, 8, 10 (4^n points, 16× per step) and Koch depths 5, 7, 9 (16× per step),
//! generated and written as SVG: the time per segment should stay flat.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use penplot::fractal::Fractal;
use penplot::geom::{Affine, Drawing, PageSize, Point};

fn render(name: &str, depth: u32) -> usize {
    let strokes = Fractal::named(name, depth).unwrap().generate(1 << 40).unwrap();
    let mut d = Drawing::new(PageSize::new(210.0, 297.0));
    let t = Affine::from_translation(Point::new(5.0, 50.0)) * Affine::from_scale(Point::splat(200.0));
    for mut s in strokes {
        s.transform(&t);
        d.add(1, s);
    }
    penplot::output::write_svg(&d, false).len()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("fractal_to_svg");
    g.sample_size(10);
    for (name, depths) in [("hilbert", [6u32, 8, 10]), ("koch", [5, 7, 9])] {
        for depth in depths {
            let segs = Fractal::named(name, depth).unwrap().segment_count();
            g.throughput(Throughput::Elements(segs as u64));
            g.bench_with_input(BenchmarkId::new(name, depth), &depth, |b, &d| b.iter(|| render(name, d)));
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
