//! Toolpath optimisation cost against size (issue #6): `cargo bench --bench ops`.
//! Random straight lines 1–10 mm long on A4 (as the corpus's random_lines_10k), 10k → 100k → 1M
//! strokes, through the default merge + sort (greedy, 2-opt, Or-opt, kicks) + reloop; and the tour
//! alone at 10k strokes, with and without the kicks.

#[path = "common/random_lines.rs"]
mod random_lines;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use penplot::ops::{optimize, Optimize};
use random_lines::random_lines;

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

/// The tour alone (issue #22): greedy start, then 2-opt + Or-opt, then the default effort of kicks
/// or none, on 10k random lines.
fn tour(c: &mut Criterion) {
    use penplot::geom::Point;
    use penplot::ops::sort::sort_greedy;
    use penplot::ops::tour::{improve_with, Search};
    let mut g = c.benchmark_group("tour_random_lines_10k");
    g.sample_size(10);
    let paths: Vec<_> = random_lines(10_000, 1).paths().cloned().collect();
    let greedy = sort_greedy(paths, Point::ZERO);
    for (name, effort) in [("local_search", 0), ("default_effort", penplot::ops::tour::DEFAULT_EFFORT)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let s = Search { effort, ..Search::default() };
                improve_with(greedy.clone(), Point::ZERO, &s, |l| l).len()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench, tour);
criterion_main!(benches);
