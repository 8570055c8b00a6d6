//! Toolpath operations: the optimised drawing is the same drawing, pen travel on the corpus
//! benchmark, hatching, simplification, dedupe, reloop, plot time and bad input.

use penplot::geom::{Drawing, PageSize, Point, Polyline};
use penplot::input::{read_svg, SvgOptions};
use penplot::ops::hatch::{hatch, inside, FillRule, Hatch};
use penplot::ops::{optimize, Optimize, Stats};
use std::collections::HashMap;

/// Files vendored from the corpus (tests/data/README.md), so the tests run in a clone alone.
const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");

fn load(rel: &str) -> Drawing {
    let p = format!("{DATA}/{rel}");
    read_svg(&std::fs::read(&p).unwrap(), &p, None, &SvgOptions::default()).unwrap().0
}

type Seg = ((i64, i64), (i64, i64));

/// Segments as a multiset, direction-free, endpoints on a 1 nm grid.
fn segments(d: &Drawing) -> HashMap<Seg, usize> {
    let q = |p: Point| ((p.x * 1e6).round() as i64, (p.y * 1e6).round() as i64);
    let mut m = HashMap::new();
    for p in d.paths() {
        for w in p.points.windows(2) {
            let (a, b) = (q(w[0]), q(w[1]));
            if a == b {
                continue;
            }
            *m.entry(if a <= b { (a, b) } else { (b, a) }).or_insert(0) += 1;
        }
    }
    m
}

/// Every input segment is in the output as often, and every other output segment is a merge
/// connector no longer than `merge_tol`.
fn same_drawing(input: &Drawing, output: &Drawing, merge_tol: f64) {
    let (a, mut b) = (segments(input), segments(output));
    for (s, n) in &a {
        let have = b.get(s).copied().unwrap_or(0);
        assert!(have >= *n, "input segment {s:?} lost");
        if have == *n {
            b.remove(s);
        } else {
            b.insert(*s, have - n);
        }
    }
    for (s, _) in b {
        let len = (((s.1 .0 - s.0 .0) as f64).powi(2) + ((s.1 .1 - s.0 .1) as f64).powi(2)).sqrt() / 1e6;
        assert!(len <= merge_tol + 1e-6, "output segment {s:?} of {len} mm is not in the input");
    }
}

#[test]
fn optimised_corpus_drawings_are_the_same_drawing_with_less_travel() {
    for (rel, limit_m) in
        [("bench/random_lines_10k.svg", 11.8), ("vpype/multi_skull.svg", 11.16), ("vpype/7k_lines.svg", 5.30)]
    {
        let input = load(rel);
        let mut out = input.clone();
        optimize(&mut out, &Optimize::default());
        same_drawing(&input, &out, 0.05);
        let up = Stats::of(&out).pen_up_mm / 1000.0;
        // random_lines_10k: the target (≤ 0.75× vpype's greedy 15.77 m); the other two: less
        // than vpype's `linemerge linesort` measured in BENCHMARKS.md.
        assert!(up <= limit_m, "{rel}: {up} m");
        eprintln!("{rel}: {up:.3} m pen-up");
    }
}

#[test]
fn no_optimize_keeps_every_path_as_one_polyline_in_order() {
    let input = load("vpype/multi_skull.svg");
    let opts = penplot::job::Options { optimize: false, ..penplot::job::Options::default() };
    let d = penplot::job::load(&format!("{DATA}/vpype/multi_skull.svg"), &opts).unwrap().0;
    assert_eq!(d, input);
}

fn square(x: f64, y: f64, s: f64) -> Polyline {
    Polyline::new(vec![
        Point::new(x, y),
        Point::new(x + s, y),
        Point::new(x + s, y + s),
        Point::new(x, y + s),
        Point::new(x, y),
    ])
}

fn all_points(strokes: &[Polyline]) -> impl Iterator<Item = Point> + '_ {
    strokes.iter().flat_map(|s| s.points.iter().copied())
}

#[test]
fn hatching_a_square_with_exact_spacing() {
    let sq = [square(0.0, 0.0, 10.0)];
    let h = Hatch { spacing: 1.0, angle: 0.0, cross: false, rule: FillRule::EvenOdd, link: false };
    let lines = hatch(&sq, &h);
    // Lines at y = 0, 1, …, 9 (the half-open rule leaves y = 10 out): ten lines, each 10 mm.
    assert_eq!(lines.len(), 10);
    let mut ys: Vec<f64> = lines.iter().map(|l| l.points[0].y).collect();
    ys.sort_by(|a, b| a.total_cmp(b));
    for (k, y) in ys.iter().enumerate() {
        assert!((y - k as f64).abs() < 1e-12);
    }
    assert!(lines.iter().all(|l| (l.length() - 10.0).abs() < 1e-9));
    // Linked: one zig-zag stroke.
    let linked = hatch(&sq, &Hatch { link: true, ..h });
    assert_eq!(linked.len(), 1);
    // At 45° the spacing between neighbouring lines is still exactly 1 (perpendicular distance).
    let diag = hatch(&sq, &Hatch { angle: 45.0, ..h });
    let n = Point::new(-(45f64.to_radians().sin()), 45f64.to_radians().cos());
    let mut offs: Vec<f64> = diag.iter().map(|l| n.dot(l.points[0])).collect();
    offs.sort_by(|a, b| a.total_cmp(b));
    for w in offs.windows(2) {
        assert!((w[1] - w[0] - 1.0).abs() < 1e-9, "{}", w[1] - w[0]);
    }
    for p in all_points(&diag) {
        assert!(p.x >= -1e-9 && p.x <= 10.0 + 1e-9 && p.y >= -1e-9 && p.y <= 10.0 + 1e-9);
    }
    // Cross-hatching adds the perpendicular set.
    let cross = hatch(&sq, &Hatch { cross: true, ..h });
    let vertical = cross.iter().filter(|l| (l.points[0].x - l.points[1].x).abs() < 1e-9).count();
    assert!((10..=11).contains(&vertical) && cross.len() == 10 + vertical, "{}", cross.len());
}

#[test]
fn ring_hole_stays_empty_under_even_odd() {
    let outer = square(0.0, 0.0, 20.0);
    let hole = square(5.0, 5.0, 10.0);
    let rings = [outer, hole];
    let h = Hatch { spacing: 0.5, angle: 30.0, cross: true, rule: FillRule::EvenOdd, link: true };
    let strokes = hatch(&rings, &h);
    assert!(!strokes.is_empty());
    for s in &strokes {
        for w in s.points.windows(2) {
            for k in 1..20 {
                let p = w[0].lerp(w[1], k as f64 / 20.0);
                assert!(
                    !(p.x > 5.0 + 1e-6 && p.x < 15.0 - 1e-6 && p.y > 5.0 + 1e-6 && p.y < 15.0 - 1e-6),
                    "hatch in the hole at {p:?}"
                );
                assert!(
                    p.x > -1e-6 && p.x < 20.0 + 1e-6 && p.y > -1e-6 && p.y < 20.0 + 1e-6,
                    "outside at {p:?}"
                );
            }
        }
    }
}

#[test]
fn self_intersecting_star_under_both_rules() {
    // A pentagram: the inner pentagon winds twice (non-zero fills it), crosses twice (even-odd empties it).
    let pts: Vec<Point> = (0..=5)
        .map(|i| {
            let a = (i as f64 * 144.0 - 90.0).to_radians();
            Point::new(50.0 + 40.0 * a.cos(), 50.0 + 40.0 * a.sin())
        })
        .collect();
    let star = [Polyline::new(pts)];
    let centre = Point::new(50.0, 50.0);
    assert!(!inside(&star, centre, FillRule::EvenOdd) && inside(&star, centre, FillRule::NonZero));
    for rule in [FillRule::EvenOdd, FillRule::NonZero] {
        let lines = hatch(&star, &Hatch { spacing: 1.0, angle: 0.0, cross: false, rule, link: false });
        let through_centre = lines
            .iter()
            .any(|l| (l.points[0].y - 50.0).abs() < 1e-9 && l.points[0].x < 50.0 && l.points[1].x > 50.0);
        assert_eq!(through_centre, rule == FillRule::NonZero, "{rule:?}");
        // Every hatch point is inside under the rule.
        for l in &lines {
            let m = (l.points[0] + l.points[1]) * 0.5;
            assert!(inside(&star, m, rule), "{rule:?}: {m:?}");
        }
    }
}

#[test]
fn simplify_dedupe_reloop_multipass() {
    // Douglas–Peucker keeps the corner and drops near-collinear points within tolerance.
    let wiggle = Polyline::new(vec![
        Point::new(0.0, 0.0),
        Point::new(5.0, 0.01),
        Point::new(10.0, 0.0),
        Point::new(10.0, 10.0),
    ]);
    let s = penplot::ops::simplify::simplify(&wiggle, 0.05);
    assert_eq!(s.points, vec![Point::new(0.0, 0.0), Point::new(10.0, 0.0), Point::new(10.0, 10.0)]);
    assert_eq!(penplot::ops::simplify::simplify(&wiggle, 0.001).points.len(), 4);
    // Dedupe: a square drawn twice and an overlapping collinear segment draw 40 + 0 mm.
    let strokes = vec![
        square(0.0, 0.0, 10.0),
        square(0.0, 0.0, 10.0),
        Polyline::new(vec![Point::new(2.0, 0.0), Point::new(12.0, 0.0)]),
    ];
    let d = penplot::ops::dedupe::dedupe(&strokes, 1e-6);
    let len: f64 = d.iter().map(|p| p.length()).sum();
    assert!((len - 42.0).abs() < 1e-9, "{len}");
    // Reloop: a closed square entered at its corner nearest to the pen.
    let mut paths = vec![square(10.0, 10.0, 5.0)];
    penplot::ops::reloop::reloop(&mut paths, Point::new(16.0, 16.0));
    assert_eq!(paths[0].points[0], Point::new(15.0, 15.0));
    assert!(paths[0].is_closed() && (paths[0].length() - 20.0).abs() < 1e-12);
    // Reverse: the same segments, last stroke first and backwards.
    let mut d = Drawing::new(PageSize::new(10.0, 10.0));
    d.add(1, Polyline::new(vec![Point::ZERO, Point::new(1.0, 0.0)]));
    d.add(1, Polyline::new(vec![Point::new(2.0, 0.0), Point::new(3.0, 1.0)]));
    let before = d.clone();
    penplot::ops::reverse(&mut d);
    assert_eq!(d.layers[0].paths[0].points, vec![Point::new(3.0, 1.0), Point::new(2.0, 0.0)]);
    same_drawing(&before, &d, 0.0);
    // Multipass: three passes of an open stroke go there, back and there again.
    let m = penplot::ops::multipass::multipass(&[Polyline::new(vec![Point::ZERO, Point::new(1.0, 0.0)])], 3);
    assert_eq!(m[0].points, vec![Point::ZERO, Point::new(1.0, 0.0), Point::ZERO, Point::new(1.0, 0.0)]);
}

#[test]
fn reloop_counts_the_move_out_of_the_seam_and_never_lengthens_travel() {
    use penplot::ops::tour::travel;
    // The corner nearest the pen, (0, 0), leaves 30 mm to the next stroke; (10, 0) is 2.4 mm farther
    // from the pen but 10 mm nearer the next stroke.
    let mut paths =
        vec![square(0.0, 0.0, 10.0), Polyline::new(vec![Point::new(30.0, 0.0), Point::new(40.0, 0.0)])];
    let pen = Point::new(-1.0, 4.0);
    penplot::ops::reloop::reloop(&mut paths, pen);
    assert_eq!(paths[0].points[0], Point::new(10.0, 0.0));
    // Random closed and open strokes: the travel never grows, and a closed stroke followed by an
    // open one (whose start reloop leaves alone) has its seam at the best vertex (brute force).
    let mut seed = 5u64;
    let mut r = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 100.0
    };
    for _ in 0..50 {
        let mut paths: Vec<Polyline> = (0..20)
            .map(|k| {
                let mut pts: Vec<Point> = (0..3 + k % 4).map(|_| Point::new(r(), r())).collect();
                if k % 3 != 0 {
                    pts.push(pts[0]);
                }
                Polyline::new(pts)
            })
            .collect();
        let before = travel(&paths, Point::ZERO);
        penplot::ops::reloop::reloop(&mut paths, Point::ZERO);
        let after = travel(&paths, Point::ZERO);
        assert!(after <= before + 1e-9, "{after} > {before}");
        for k in 0..paths.len() {
            if !paths[k].is_closed() || paths.get(k + 1).is_some_and(|p| p.is_closed()) {
                continue;
            }
            let pos = if k == 0 { Point::ZERO } else { paths[k - 1].points[paths[k - 1].points.len() - 1] };
            let next = paths.get(k + 1).map(|p| p.points[0]);
            let cost = |q: Point| q.distance(pos) + next.map_or(0.0, |s| q.distance(s));
            let best = paths[k].points.iter().map(|&q| cost(q)).fold(f64::INFINITY, f64::min);
            assert!(cost(paths[k].points[0]) <= best + 1e-9);
        }
    }
}

#[test]
fn plot_time_by_hand() {
    use penplot::profile::Speed;
    let speed = Speed {
        pen_down_mm_s: 100.0,
        pen_up_mm_s: 200.0,
        accel_mm_s2: 1000.0,
        pen_lift_s: 0.1,
        pen_change_s: 2.0,
        axis_mm_s: None,
        axis_accel_mm_s2: None,
        junction_deviation_mm: None,
    };
    // One 100 mm line starting at the origin: pen change 2 s, no travel, lift + drop 0.2 s, and the
    // trapezoid 0.1 s up to speed over 5 mm, 90 mm at 100 mm/s (0.9 s), 0.1 s down: 1.1 s.
    let mut d = Drawing::new(PageSize::new(200.0, 200.0));
    d.add(1, Polyline::new(vec![Point::ZERO, Point::new(100.0, 0.0)]));
    assert!((penplot::ops::plot_time(&d, &speed) - 3.3).abs() < 1e-12);
    // A second line 2.5 mm away on another pen: pen change 2 s, a triangular 2.5 mm move at
    // 1000 mm/s² (2·√(2.5/1000) = 0.1 s), lift + drop 0.2 s, and the same 1.1 s line.
    d.add(2, Polyline::new(vec![Point::new(100.0, 2.5), Point::new(0.0, 2.5)]));
    assert!((penplot::ops::plot_time(&d, &speed) - (3.3 + 2.0 + 0.1 + 0.2 + 1.1)).abs() < 1e-12);
    // A slow y axis (drum plotter paper axis): 50 mm/s on y makes a vertical 100 mm line take
    // 100/50 + 50/1000 = 2.05 s instead of 1.1 s.
    let slow = Speed { axis_mm_s: Some([400.0, 50.0]), ..speed.clone() };
    let mut v = Drawing::new(PageSize::new(200.0, 200.0));
    v.add(1, Polyline::new(vec![Point::ZERO, Point::new(0.0, 100.0)]));
    assert!((penplot::ops::plot_time(&v, &slow) - (2.0 + 0.2 + 2.05)).abs() < 1e-12);
}

#[test]
fn bad_input_is_a_no_op_never_a_panic() {
    let mut empty = Drawing::new(PageSize::new(10.0, 10.0));
    optimize(&mut empty, &Optimize::default());
    assert_eq!(empty.path_count(), 0);
    let mut odd = Drawing::new(PageSize::new(10.0, 10.0));
    odd.add(1, Polyline::new(vec![Point::new(1.0, 1.0), Point::new(1.0, 1.0)]));
    odd.add(1, Polyline::new(vec![Point::new(f64::NAN, 1.0), Point::new(2.0, 2.0)]));
    odd.add(1, Polyline::new(vec![Point::new(3.0, 3.0), Point::new(4.0, 4.0)]));
    let opts = Optimize { simplify: Some(-1.0), dedupe: true, multipass: 0, ..Optimize::default() };
    optimize(&mut odd, &opts);
    assert!(odd.paths().all(|p| p.is_finite()));
    assert!(hatch(&[square(0.0, 0.0, 1.0)], &Hatch { spacing: 0.0, ..Hatch::default() }).is_empty());
    assert!(hatch(&[square(0.0, 0.0, 1.0)], &Hatch { spacing: f64::NAN, ..Hatch::default() }).is_empty());
    assert!(hatch(&[], &Hatch::default()).is_empty());
}
