//! Shared by `benches/flatten.rs` and `examples/flatten_report.rs`: random cubics, the three
//! flatteners behind one signature, N*, and deviation measured by dense sampling.
//!
//! For each library and tolerance: total segments, segments / N* (N* = (1/√(8ε))∫√κ ds, integrated
//! numerically here), the largest deviation / ε measured by dense sampling of the exact curve against
//! each library's polyline, and how many curves exceed ε. The measurement is independent of penplot's
//! flattener: it samples the cubic's Bernstein form and measures point-to-polyline distances.

use glam::DVec2;
/// penplot's seeded generator, so the curves are the same on every machine.
use penplot::rng::Rng;

pub fn cubics(n: usize, seed: u64) -> Vec<[DVec2; 4]> {
    let mut r = Rng(seed);
    (0..n).map(|_| [(); 4].map(|_| DVec2::new(r.next_f64() * 100.0, r.next_f64() * 100.0))).collect()
}

pub fn eval(c: &[DVec2; 4], t: f64) -> DVec2 {
    let s = 1.0 - t;
    c[0] * (s * s * s) + c[1] * (3.0 * s * s * t) + c[2] * (3.0 * s * t * t) + c[3] * (t * t * t)
}

/// N* by composite Simpson on 4096 intervals of √(|B'×B''|/|B'|).
pub fn n_star(c: &[DVec2; 4], eps: f64) -> f64 {
    let d1 = |t: f64| {
        let s = 1.0 - t;
        (c[1] - c[0]) * (3.0 * s * s) + (c[2] - c[1]) * (6.0 * s * t) + (c[3] - c[2]) * (3.0 * t * t)
    };
    let d2 = |t: f64| (c[2] - c[1] * 2.0 + c[0]) * (6.0 * (1.0 - t)) + (c[3] - c[2] * 2.0 + c[1]) * (6.0 * t);
    let f = |t: f64| {
        let a = d1(t);
        let l = a.length();
        if l < 1e-300 {
            0.0
        } else {
            (a.perp_dot(d2(t)).abs() / l).sqrt()
        }
    };
    let m = 4096;
    let h = 1.0 / m as f64;
    let mut sum = f(0.0) + f(1.0);
    for i in 1..m {
        sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0 / (8.0 * eps).sqrt()
}

pub fn dist_to_polyline(p: DVec2, poly: &[DVec2]) -> f64 {
    let mut best = f64::INFINITY;
    for w in poly.windows(2) {
        let (a, b) = (w[0], w[1]);
        let ab = b - a;
        let l2 = ab.length_squared();
        let t = if l2 > 0.0 { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
        best = best.min((a + ab * t - p).length_squared());
    }
    best.sqrt()
}

pub fn max_dev(c: &[DVec2; 4], poly: &[DVec2], samples: usize) -> f64 {
    (0..=samples).map(|i| dist_to_polyline(eval(c, i as f64 / samples as f64), poly)).fold(0.0, f64::max)
}

pub fn penplot(c: &[DVec2; 4], f: &mut penplot::curve::Flattener, out: &mut Vec<DVec2>) {
    out.clear();
    out.push(c[0]);
    f.flatten_cubic(*c, out);
}

pub fn kurbo_flat(c: &[DVec2; 4], eps: f64, out: &mut Vec<DVec2>) {
    use kurbo::{PathEl, Point};
    out.clear();
    let p = |v: DVec2| Point::new(v.x, v.y);
    // The path as two elements on the stack (no BezPath to allocate).
    let path = [PathEl::MoveTo(p(c[0])), PathEl::CurveTo(p(c[1]), p(c[2]), p(c[3]))];
    kurbo::flatten(path, eps, |el| match el {
        PathEl::MoveTo(q) | PathEl::LineTo(q) => out.push(DVec2::new(q.x, q.y)),
        _ => {}
    });
}

pub fn lyon_flat(c: &[DVec2; 4], eps: f64, out: &mut Vec<DVec2>) {
    use lyon_geom::{point, CubicBezierSegment};
    out.clear();
    let seg = CubicBezierSegment {
        from: point(c[0].x, c[0].y),
        ctrl1: point(c[1].x, c[1].y),
        ctrl2: point(c[2].x, c[2].y),
        to: point(c[3].x, c[3].y),
    };
    out.push(c[0]);
    seg.for_each_flattened(eps, &mut |l| out.push(DVec2::new(l.to.x, l.to.y)));
}

/// The libraries compared, by name.
pub const LIBS: [&str; 3] = ["penplot", "kurbo", "lyon"];

/// Flattens `c` with library `lib` into `out`.
pub fn flatten_with(
    lib: &str,
    c: &[DVec2; 4],
    eps: f64,
    f: &mut penplot::curve::Flattener,
    out: &mut Vec<DVec2>,
) {
    match lib {
        "penplot" => penplot(c, f, out),
        "kurbo" => kurbo_flat(c, eps, out),
        _ => lyon_flat(c, eps, out),
    }
}

/// One row of the quality table: (segments, segments / N*, worst deviation / ε, curves over ε).
pub fn quality(lib: &str, curves: &[[DVec2; 4]], eps: f64, samples: usize) -> (usize, f64, f64, usize) {
    let nstar: f64 = curves.iter().map(|c| n_star(c, eps)).sum();
    let mut f = penplot::curve::Flattener::new(eps);
    let mut out = Vec::new();
    let (mut segs, mut worst, mut over) = (0usize, 0.0f64, 0usize);
    for c in curves {
        flatten_with(lib, c, eps, &mut f, &mut out);
        segs += out.len() - 1;
        let d = max_dev(c, &out, samples);
        worst = worst.max(d / eps);
        if d > eps * (1.0 + 1e-9) {
            over += 1;
        }
    }
    (segs, segs as f64 / nstar, worst, over)
}
