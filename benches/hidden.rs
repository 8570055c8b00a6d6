//! Hidden-line removal against size (issue #5): `cargo bench --bench hidden`.
//!
//! Subdivided spheres of about 1k, 10k and 100k triangles and the corpus cow, in perspective, through
//! penplot's exact interval method and, side by side, a baseline in the manner of fogleman/ln: chop
//! every drawable edge into samples a fixed image distance apart and test each sample's visibility
//! with a ray toward the eye (through a uniform grid, ln uses a BVH), keeping visible runs.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{DVec2, DVec3};
use penplot::wire::{hidden_lines, primitives as pr, projection as pj, Hidden, Mesh, Projection};

fn triangulated(m: &Mesh) -> Mesh {
    let mut t = Mesh::new(m.vertices.clone(), Vec::new());
    for f in &m.faces {
        for k in 1..f.len() - 1 {
            t.faces.push(vec![f[0], f[k], f[k + 1]]);
        }
    }
    t
}

fn sphere_with(tris: usize) -> Mesh {
    // segments × rings quads ≈ tris / 2 with segments = 2·rings.
    let rings = ((tris as f64 / 4.0).sqrt()).round().max(3.0) as usize;
    triangulated(&pr::sphere(1.0, 2 * rings, rings))
}

/// The sampling baseline: samples along each edge every `step` image units, each tested against the
/// triangles whose image contains it and whose plane lies in front.
fn baseline(mesh: &Mesh, proj: &Projection, step: f64) -> usize {
    let pts: Vec<(f64, f64, f64)> = mesh.vertices.iter().map(|v| proj.project(*v).unwrap()).collect();
    let tris: Vec<[usize; 3]> =
        mesh.faces.iter().map(|f| [f[0] as usize, f[1] as usize, f[2] as usize]).collect();
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for p in &pts {
        lo = lo.min(DVec2::new(p.0, p.1));
        hi = hi.max(DVec2::new(p.0, p.1));
    }
    let side = ((tris.len() as f64).sqrt() as usize).max(1);
    let size = (hi - lo).max(DVec2::splat(1e-12));
    let cell = |x: f64, y: f64| {
        let q = (DVec2::new(x, y) - lo) / size * side as f64;
        ((q.x.max(0.0) as usize).min(side - 1), (q.y.max(0.0) as usize).min(side - 1))
    };
    let mut grid = vec![Vec::new(); side * side];
    for (i, t) in tris.iter().enumerate() {
        let xs = [pts[t[0]].0, pts[t[1]].0, pts[t[2]].0];
        let ys = [pts[t[0]].1, pts[t[1]].1, pts[t[2]].1];
        let (x0, y0) = cell(
            xs.iter().cloned().fold(f64::INFINITY, f64::min),
            ys.iter().cloned().fold(f64::INFINITY, f64::min),
        );
        let (x1, y1) = cell(
            xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                grid[y * side + x].push(i);
            }
        }
    }
    let mut visible = 0;
    for e in mesh.edges() {
        let (a, b) = (pts[e.a as usize], pts[e.b as usize]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let n = ((len / step).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y, d) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t, a.2 + (b.2 - a.2) * t);
            let (cx, cy) = cell(x, y);
            let hidden = grid[cy * side + cx].iter().any(|&ti| {
                let tr = tris[ti];
                if tr.contains(&(e.a as usize)) || tr.contains(&(e.b as usize)) {
                    return false;
                }
                let (p0, p1, p2) = (pts[tr[0]], pts[tr[1]], pts[tr[2]]);
                let det = (p1.0 - p0.0) * (p2.1 - p0.1) - (p2.0 - p0.0) * (p1.1 - p0.1);
                if det.abs() < 1e-300 {
                    return false;
                }
                let u = ((x - p0.0) * (p2.1 - p0.1) - (p2.0 - p0.0) * (y - p0.1)) / det;
                let v = ((p1.0 - p0.0) * (y - p0.1) - (x - p0.0) * (p1.1 - p0.1)) / det;
                u >= 0.0
                    && v >= 0.0
                    && u + v <= 1.0
                    && p0.2 + u * (p1.2 - p0.2) + v * (p2.2 - p0.2) > d + 1e-9
            });
            if !hidden {
                visible += 1;
            }
        }
    }
    visible
}

fn bench(c: &mut Criterion) {
    let cow_path = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/corpus/models/cow.obj");
    let mut cases: Vec<(String, Mesh)> =
        [1_000usize, 10_000, 100_000].iter().map(|&n| (format!("sphere-{n}"), sphere_with(n))).collect();
    if let Ok(text) = std::fs::read_to_string(cow_path) {
        if let Ok(m) = penplot::wire::io::read_obj(&text) {
            cases.push(("cow".into(), triangulated(&m)));
        }
    }
    let mut g = c.benchmark_group("hidden_lines");
    g.sample_size(10);
    for (name, mesh) in &cases {
        let cen = mesh.vertices.iter().sum::<DVec3>() / mesh.vertices.len() as f64;
        let r = mesh.vertices.iter().map(|v| v.distance(cen)).fold(0.0, f64::max);
        let proj = pj::perspective(cen + DVec3::new(2.0, -3.0, 1.5) * r * 1.5, cen, DVec3::Z, 35.0).unwrap();
        g.throughput(Throughput::Elements(mesh.faces.len() as u64));
        g.bench_with_input(BenchmarkId::new("penplot-exact", name), mesh, |b, m| {
            b.iter(|| hidden_lines(std::slice::from_ref(m), &proj, Hidden::Remove).visible.len())
        });
        // Samples about every 1/500 of the image width (0.2 mm on a 100 mm plot).
        g.bench_with_input(BenchmarkId::new("baseline-sampled", name), mesh, |b, m| {
            b.iter(|| baseline(m, &proj, 2.0 / 500.0))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
