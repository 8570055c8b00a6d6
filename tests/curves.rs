//! Every curve family on random inputs: the flattened polyline stays within the tolerance of the exact
//! curve (measured here by dense sampling of the family's own `eval`, independently of the Bézier
//! conversion and of the flattener), starts and ends at the curve's ends, and the identities of the
//! course material hold.

use penplot::curve::bspline::basis_function;
use penplot::curve::*;
use penplot::geom::{Point, Polyline};
use proptest::prelude::*;

#[path = "../benches/common/flatten_quality.rs"]
#[allow(dead_code)]
mod quality;

fn dist_to_polyline(p: Point, poly: &[Point]) -> f64 {
    let mut best = f64::INFINITY;
    for w in poly.windows(2) {
        let ab = w[1] - w[0];
        let l2 = ab.length_squared();
        let t = if l2 > 0.0 { ((p - w[0]).dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
        best = best.min((w[0] + ab * t - p).length_squared());
    }
    if poly.len() == 1 {
        best = (poly[0] - p).length_squared();
    }
    best.sqrt()
}

/// Checks the tolerance both ways and the end points; returns the polyline.
fn check(curve: &dyn Curve, tol: f64) -> Result<Polyline, TestCaseError> {
    let pl = curve.flatten(tol);
    let (t0, t1) = curve.domain();
    let start = curve.eval(t0);
    let end = curve.eval(t1);
    prop_assert!(pl.points.len() >= 2);
    let first = pl.points[0];
    let last = *pl.points.last().unwrap();
    let scale = 1.0 + start.abs().max_element().max(end.abs().max_element());
    prop_assert!((first - start).length() <= 1e-9 * scale, "start {first:?} vs {start:?}");
    prop_assert!((last - end).length() <= 1e-9 * scale, "end {last:?} vs {end:?}");
    // Dense samples of the exact curve, refined near the polyline's vertices count.
    let samples = 64 * pl.points.len().max(16);
    let curve_pts: Vec<Point> =
        (0..=samples).map(|i| curve.eval(t0 + (t1 - t0) * i as f64 / samples as f64)).collect();
    let slack = 1e-9 * scale;
    let mut worst = 0.0f64;
    for &p in &curve_pts {
        worst = worst.max(dist_to_polyline(p, &pl.points));
    }
    prop_assert!(worst <= tol + slack, "curve→polyline deviation {worst} > {tol}");
    // The other way: every chord's midpoint near the (densely sampled) curve.
    let spacing = curve_pts.windows(2).map(|w| w[0].distance(w[1])).fold(0.0, f64::max);
    for w in pl.points.windows(2) {
        let m = (w[0] + w[1]) * 0.5;
        let d = dist_to_polyline(m, &curve_pts);
        prop_assert!(d <= tol + spacing + slack, "polyline→curve deviation {d} > {tol}");
    }
    Ok(pl)
}

fn pt() -> impl Strategy<Value = Point> {
    (0.0..100.0f64, 0.0..100.0f64).prop_map(|(x, y)| Point::new(x, y))
}

fn pts(min: usize, max: usize) -> impl Strategy<Value = Vec<Point>> {
    prop::collection::vec(pt(), min..=max)
}

fn tol() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.01), Just(0.05), 0.01..0.5f64]
}

/// Every vertex of `pl` that is one of `points`, exactly.
fn passes_through(pl: &Polyline, points: &[Point]) -> bool {
    points.iter().all(|p| pl.points.contains(p))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn bezier_any_degree(p in pts(2, 9), t in tol()) {
        check(&Bezier::new(p).unwrap(), t)?;
    }

    #[test]
    fn rational_bezier(p in pts(2, 6), w in prop::collection::vec(0.2..5.0f64, 6), t in tol()) {
        let w = w[..p.len()].to_vec();
        check(&RationalBezier::new(p, w).unwrap(), t)?;
    }

    #[test]
    fn bspline_knot_kinds(p in pts(2, 9), degree in 1usize..5, kind in 0u8..3, closed in any::<bool>(), t in tol(),
                          gaps in prop::collection::vec(prop_oneof![Just(0.0), 0.1..2.0f64], 20)) {
        let degree = degree.min(p.len() - 1).max(1);
        let knots = match kind {
            0 => KnotSpec::Uniform,
            1 => KnotSpec::Open,
            _ => {
                // Non-uniform with repeated interior knots (gaps of 0), clamped ends.
                let m = p.len() + degree + 1;
                let mut k = vec![0.0; degree + 1];
                let mut v = 0.0;
                for g in gaps.iter().take(m - 2 * (degree + 1)) {
                    v += g;
                    k.push(v);
                }
                v += 1.0;
                k.extend(std::iter::repeat_n(v, degree + 1));
                KnotSpec::Explicit(k)
            }
        };
        // Knots of multiplicity above the degree (interior) or above degree + 1 (the ends) may
        // leave an empty domain or break continuity: only then may the constructor refuse.
        let may_refuse = match &knots {
            KnotSpec::Explicit(k) => {
                let mut runs: Vec<(f64, usize)> = Vec::new();
                for &v in k {
                    match runs.last_mut() {
                        Some((x, n)) if *x == v => *n += 1,
                        _ => runs.push((v, 1)),
                    }
                }
                let last = runs.len() - 1;
                runs.iter().enumerate().any(|(i, &(_, n))| if i == 0 || i == last { n > degree + 1 } else { n > degree })
            }
            _ => false,
        };
        match BSpline::new(degree, knots, p, None, closed && kind == 0) {
            Ok(b) => { check(&b, t)?; }
            Err(e) => prop_assert!(may_refuse && !e.is_empty(), "refused a valid knot vector: {e}"),
        }
    }

    #[test]
    fn nurbs_with_weights(p in pts(3, 8), w in prop::collection::vec(0.2..5.0f64, 8), degree in 1usize..4, t in tol()) {
        let degree = degree.min(p.len() - 1);
        let w = w[..p.len()].to_vec();
        check(&BSpline::new(degree, KnotSpec::Open, p, Some(w), false).unwrap(), t)?;
    }

    #[test]
    fn hermite_passes_through(p in pts(2, 7), tg in prop::collection::vec(pt(), 7), t in tol()) {
        let tangents: Vec<Point> = tg[..p.len()].iter().map(|v| (*v - Point::splat(50.0)) * 3.0).collect();
        let h = Hermite::new(p.clone(), tangents).unwrap();
        let pl = check(&h, t)?;
        prop_assert!(passes_through(&pl, &p));
    }

    #[test]
    fn cardinal_and_catmull_rom(p in pts(2, 8), s in -0.5..1.5f64, alpha in prop_oneof![Just(0.0), Just(0.5), Just(1.0)], closed in any::<bool>(), t in tol()) {
        let closed = closed && p.len() >= 3;
        let c = Cardinal::new(p.clone(), s, closed).unwrap();
        let pl = check(&c, t)?;
        prop_assert!(passes_through(&pl, &p));
        let cr = CatmullRom::new(p.clone(), alpha, closed).unwrap();
        let pl = check(&cr, t)?;
        prop_assert!(passes_through(&pl, &p));
    }

    #[test]
    fn kochanek_bartels(p in pts(2, 8), tbc in (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64), closed in any::<bool>(), t in tol()) {
        let closed = closed && p.len() >= 3;
        let kb = KochanekBartels::new(p.clone(), tbc.0, tbc.1, tbc.2, closed).unwrap();
        let pl = check(&kb, t)?;
        prop_assert!(passes_through(&pl, &p));
    }

    #[test]
    fn beta_splines(p in pts(4, 9), b1 in 0.2..4.0f64, b2 in 0.0..20.0f64, closed in any::<bool>(), t in tol()) {
        check(&BetaSpline::new(p, b1, b2, closed).unwrap(), t)?;
    }

    #[test]
    fn natural_splines(p in pts(2, 9), closed in any::<bool>(), t in tol()) {
        let closed = closed && p.len() >= 3;
        let n = NaturalSpline::new(p.clone(), closed).unwrap();
        let pl = check(&n, t)?;
        prop_assert!(passes_through(&pl, &p));
        // C2: second derivatives agree at interior joins (finite differences of the exact segments).
        let segs = (n.domain().1) as usize;
        for i in 1..segs {
            let h = 1e-4;
            let t = i as f64;
            let d2 = |a: f64, b: f64, c: f64| (n.eval(a) - n.eval(b) * 2.0 + n.eval(c)) / (h * h);
            let left = d2(t - 2.0 * h, t - h, t);
            let right = d2(t, t + h, t + 2.0 * h);
            prop_assert!((left - right).length() <= 1e-2 * (1.0 + left.length()) + 0.5, "{left:?} {right:?}");
        }
    }

    #[test]
    fn lagrange_passes_through(p in pts(2, 7), t in tol()) {
        let l = Lagrange::new(p.clone()).unwrap();
        check(&l, t)?;
        let n = p.len() - 1;
        for (i, q) in p.iter().enumerate() {
            prop_assert!((l.eval(i as f64 / n as f64) - *q).length() < 1e-7);
            // The Bézier form agrees with the Lagrange form.
            let b = l.to_bezier();
            prop_assert!((b.segments[0].eval(i as f64 / n as f64) - *q).length() < 1e-7);
        }
    }

    #[test]
    fn arcs_and_ellipses(c in pt(), rx in 0.5..80.0f64, ry in 0.5..80.0f64, rot in -3.2..3.2f64, start in -7.0..7.0f64, sweep in -6.3..6.3f64, t in tol()) {
        prop_assume!(sweep.abs() > 1e-3);
        check(&Arc::new(c, Point::new(rx, ry), rot, start, sweep).unwrap(), t)?;
    }

    #[test]
    fn svg_arcs_end_where_they_say(a in pt(), b in pt(), rx in 0.1..120.0f64, ry in 0.1..120.0f64, rot in -180.0..180.0f64, large in any::<bool>(), sweep in any::<bool>()) {
        let arc = SvgArc { from: a, to: b, radii: Point::new(rx, ry), rotation_deg: rot, large_arc: large, sweep };
        let path = arc.to_bezier();
        if a != b {
            prop_assert_eq!(path.start(), Some(a));
            prop_assert_eq!(path.end(), Some(b));
            if let Some(c) = arc.to_arc() {
                // The centre form passes through both end points.
                prop_assert!((c.eval(0.0) - a).length() < 1e-6 * (1.0 + rx.max(ry)));
                prop_assert!((c.eval(1.0) - b).length() < 1e-6 * (1.0 + rx.max(ry)));
                prop_assert!(c.sweep.abs() <= std::f64::consts::TAU + 1e-9);
                // The flags choose the arc: sweep sign by the sweep flag, more than half a turn by the
                // large-arc flag (when radii had to be scaled up the arc is exactly half a turn).
                prop_assert_eq!(c.sweep > 0.0, sweep);
                if (c.sweep.abs() - std::f64::consts::PI).abs() > 1e-6 {
                    prop_assert_eq!(c.sweep.abs() > std::f64::consts::PI, large);
                }
            }
        }
    }

    #[test]
    fn open_uniform_bspline_of_full_degree_is_the_bezier(p in pts(2, 8)) {
        let bz = Bezier::new(p.clone()).unwrap();
        let bs = BSpline::new(p.len() - 1, KnotSpec::Open, p, None, false).unwrap();
        let (a, b) = bs.domain();
        for i in 0..=50 {
            let t = i as f64 / 50.0;
            prop_assert!((bz.eval(t) - bs.eval(a + (b - a) * t)).length() < 1e-9);
        }
    }

    #[test]
    fn cardinal_half_is_catmull_rom(p in pts(2, 8), closed in any::<bool>()) {
        let closed = closed && p.len() >= 3;
        let c = Cardinal::new(p.clone(), 0.5, closed).unwrap();
        let cr = CatmullRom::new(p, 0.0, closed).unwrap();
        prop_assert_eq!(c.domain(), cr.domain());
        let (_, end) = c.domain();
        for i in 0..=100 {
            let t = end * i as f64 / 100.0;
            prop_assert!((c.eval(t) - cr.eval(t)).length() < 1e-9);
        }
    }

    #[test]
    fn beta_spline_one_zero_is_the_uniform_cubic_bspline(p in pts(4, 9), closed in any::<bool>()) {
        let beta = BetaSpline::new(p.clone(), 1.0, 0.0, closed).unwrap();
        let bs = BSpline::new(3, KnotSpec::Uniform, p, None, closed).unwrap();
        let (a, _) = bs.domain();
        let (_, end) = beta.domain();
        prop_assert_eq!(bs.domain().1 - a, end);
        for i in 0..=100 {
            let t = end * i as f64 / 100.0;
            prop_assert!((beta.eval(t) - bs.eval(a + t)).length() < 1e-9);
        }
    }

    #[test]
    fn knot_insertion_and_bezier_pieces_keep_the_curve(p in pts(4, 9), degree in 1usize..4, at in 0.0..1.0f64) {
        let degree = degree.min(p.len() - 1);
        let b = BSpline::new(degree, KnotSpec::Open, p, None, false).unwrap();
        let (lo, hi) = b.domain();
        let inserted = b.insert_knot(lo + (hi - lo) * at);
        prop_assert_eq!(inserted.points.len(), b.points.len() + 1);
        let path = b.to_bezier();
        for i in 0..=60 {
            let t = lo + (hi - lo) * i as f64 / 60.0;
            prop_assert!((inserted.eval(t) - b.eval(t)).length() < 1e-9);
        }
        // Bézier pieces span the non-empty knot intervals in order, meeting exactly.
        for w in path.segments.windows(2) {
            prop_assert_eq!(w[0].end(), w[1].start());
        }
    }

    #[test]
    fn hermite_basis_change_round_trips(p in pts(2, 6), tg in prop::collection::vec(pt(), 6)) {
        let h = Hermite::new(p.clone(), tg[..p.len()].to_vec()).unwrap();
        let path = h.to_bezier();
        for (i, seg) in path.segments.iter().enumerate() {
            let Segment::Poly(b) = seg else { panic!("cubic expected") };
            // Back from Bézier to Hermite data: P0, P3 and tangents 3(P1 - P0), 3(P3 - P2).
            prop_assert_eq!(b.points[0], p[i]);
            prop_assert_eq!(b.points[3], p[i + 1]);
            prop_assert!(((b.points[1] - b.points[0]) * 3.0 - h.tangents[i]).length() < 1e-9);
            prop_assert!(((b.points[3] - b.points[2]) * 3.0 - h.tangents[i + 1]).length() < 1e-9);
        }
    }
}

#[test]
fn nurbs_circle_vertices_lie_on_the_circle() {
    let c = Point::new(40.0, 30.0);
    for tol in [0.001, 0.01, 0.05, 0.2] {
        for r in [0.5, 7.0, 30.0, 400.0] {
            let pl = BSpline::circle(c, r).flatten(tol);
            for p in &pl.points {
                assert!(((*p - c).length() - r).abs() < 1e-9, "r {r}: {}", (*p - c).length());
            }
            assert_eq!(pl.points.first(), pl.points.last());
            // The sagitta bound: chords of a circle within ε need at least 2π/(2·acos(1 − ε/r)).
            let need = (std::f64::consts::TAU / (2.0 * (1.0 - tol / r).acos())).ceil() as usize;
            assert!(
                pl.segment_count() >= need && pl.segment_count() <= need + need / 10 + 4,
                "{} vs {need}",
                pl.segment_count()
            );
        }
    }
}

#[test]
fn linear_uniform_bspline_worked_example() {
    // Degree 1 (d = 2), three control points, knots 0…4: the course's tabulated blending functions.
    let k = [0.0, 1.0, 2.0, 3.0, 4.0];
    let table: [(usize, f64, f64); 6] =
        [(0, 0.5, 0.5), (0, 1.5, 0.5), (1, 1.5, 0.5), (1, 2.5, 0.5), (2, 2.5, 0.5), (2, 3.5, 0.5)];
    for (i, t, v) in table {
        assert!((basis_function(&k, i, 1, t) - v).abs() < 1e-15);
    }
    for i in 0..=40 {
        let t = i as f64 / 10.0;
        let b0 = if t < 1.0 {
            t
        } else if t < 2.0 {
            2.0 - t
        } else {
            0.0
        };
        let b1 = if (1.0..2.0).contains(&t) {
            t - 1.0
        } else if (2.0..3.0).contains(&t) {
            3.0 - t
        } else {
            0.0
        };
        let b2 = if (2.0..3.0).contains(&t) {
            t - 2.0
        } else if (3.0..4.0).contains(&t) {
            4.0 - t
        } else {
            0.0
        };
        if t < 4.0 {
            assert!((basis_function(&k, 0, 1, t) - b0).abs() < 1e-12, "B0,2({t})");
            assert!((basis_function(&k, 1, 1, t) - b1).abs() < 1e-12, "B1,2({t})");
            assert!((basis_function(&k, 2, 1, t) - b2).abs() < 1e-12, "B2,2({t})");
        }
    }
    let p = vec![Point::new(0.0, 1.0), Point::new(2.0, 2.0), Point::new(5.0, 0.0)];
    let b = BSpline::new(1, KnotSpec::Uniform, p.clone(), None, false).unwrap();
    assert_eq!(b.domain(), (1.0, 3.0));
    for i in 0..=20 {
        let t = 1.0 + i as f64 / 10.0;
        let expect =
            if t < 2.0 { p[0] * (2.0 - t) + p[1] * (t - 1.0) } else { p[1] * (3.0 - t) + p[2] * (t - 2.0) };
        assert!((b.eval(t) - expect).length() < 1e-12);
    }
}

#[test]
fn quadratic_uniform_bspline_worked_example() {
    // d = 3, four control points, knots 0…6: the published B_{k,3} on segments A…F.
    let k: Vec<f64> = (0..7).map(|i| i as f64).collect();
    let published = |k_idx: usize, t: f64| -> f64 {
        let u = t - k_idx as f64; // each B_{k,3} is B_{0,3} shifted by k
        if (0.0..1.0).contains(&u) {
            u * u / 2.0
        } else if (1.0..2.0).contains(&u) {
            0.5 * u * (2.0 - u) + 0.5 * (3.0 - u) * (u - 1.0)
        } else if (2.0..3.0).contains(&u) {
            0.5 * (3.0 - u) * (3.0 - u)
        } else {
            0.0
        }
    };
    for i in 0..4 {
        for s in 0..60 {
            let t = s as f64 / 10.0;
            assert!((basis_function(&k, i, 2, t) - published(i, t)).abs() < 1e-12, "B{i},3({t})");
        }
    }
    let p = vec![Point::new(2.0, 0.0), Point::new(4.0, 1.0), Point::new(6.0, 5.0), Point::new(8.0, -1.0)];
    let b = BSpline::new(2, KnotSpec::Uniform, p.clone(), None, false).unwrap();
    assert_eq!(b.domain(), (2.0, 4.0));
    for s in 0..=20 {
        let t = 2.0 + s as f64 / 10.0;
        let expect: Point = (0..4).map(|i| p[i] * published(i, t.min(4.0 - 1e-12))).sum();
        assert!((b.eval(t) - expect).length() < 1e-9, "{t}");
    }
    // The curve starts at the midpoint of P0P1 and ends at the midpoint of P2P3.
    assert!((b.eval(2.0) - Point::new(3.0, 0.5)).length() < 1e-12);
    assert!((b.eval(4.0) - Point::new(7.0, 2.0)).length() < 1e-12);
}

#[test]
fn quadratic_open_uniform_bspline_worked_example() {
    // Knot vector [1, 1, 1, 2, 3, 3, 3]; with u = t − 1 the published functions are
    // B0,3 = (1−u)², B1,3 = ½u(4 − 3u), B2,3 = ½u² on [0, 1) and
    // B1,3 = ½(2−u)², B2,3 = ½(2−u)(3u − 2), B3,3 = (u − 1)² on [1, 2); division by zero is zero.
    let k = [1.0, 1.0, 1.0, 2.0, 3.0, 3.0, 3.0];
    for s in 0..=40 {
        let t = 1.0 + s as f64 / 20.0;
        let u = t - 1.0;
        let expect = if u < 1.0 {
            [(1.0 - u).powi(2), 0.5 * u * (4.0 - 3.0 * u), 0.5 * u * u, 0.0]
        } else {
            [0.0, 0.5 * (2.0 - u).powi(2), 0.5 * (2.0 - u) * (3.0 * u - 2.0), (u - 1.0).powi(2)]
        };
        for (i, e) in expect.iter().enumerate() {
            assert!(
                (basis_function(&k, i, 2, t) - e).abs() < 1e-12,
                "B{i},3({t}) = {} ≠ {e}",
                basis_function(&k, i, 2, t)
            );
        }
    }
    let p = vec![Point::new(2.0, 0.0), Point::new(4.0, 1.0), Point::new(6.0, 5.0), Point::new(8.0, -1.0)];
    let b = BSpline::new(2, KnotSpec::Explicit(k.to_vec()), p.clone(), None, false).unwrap();
    // An open knot vector makes the curve pass through the terminal points.
    assert_eq!(b.eval(1.0), p[0]);
    assert!((b.eval(3.0) - p[3]).length() < 1e-12);
}

#[test]
fn bad_curves_are_clear_errors() {
    let p = |x: f64, y: f64| Point::new(x, y);
    let three = vec![p(0.0, 0.0), p(1.0, 1.0), p(2.0, 0.0)];
    assert!(BSpline::new(3, KnotSpec::Open, three.clone(), None, false)
        .unwrap_err()
        .contains("at least 4 points"));
    assert!(BSpline::new(2, KnotSpec::Explicit(vec![0.0, 0.0, 0.0, 1.0, 1.0]), three.clone(), None, false)
        .unwrap_err()
        .contains("knots"));
    assert!(BSpline::new(
        2,
        KnotSpec::Explicit(vec![0.0, 0.0, 2.0, 1.0, 1.0, 1.0]),
        three.clone(),
        None,
        false
    )
    .unwrap_err()
    .contains("must not decrease"));
    assert!(BSpline::new(2, KnotSpec::Open, three.clone(), Some(vec![1.0, 0.0, 1.0]), false)
        .unwrap_err()
        .contains("positive"));
    assert!(BSpline::new(2, KnotSpec::Open, three.clone(), Some(vec![1.0, -2.0, 1.0]), false)
        .unwrap_err()
        .contains("positive"));
    assert!(BSpline::new(2, KnotSpec::Open, vec![p(0.0, 0.0), p(f64::NAN, 1.0), p(1.0, 1.0)], None, false)
        .unwrap_err()
        .contains("finite"));
    assert!(RationalBezier::new(three.clone(), vec![1.0, 1.0]).unwrap_err().contains("weights"));
    assert!(Hermite::new(three.clone(), vec![p(1.0, 0.0)]).unwrap_err().contains("tangent"));
    assert!(BetaSpline::new(three.clone(), 1.0, 0.0, false).unwrap_err().contains("at least 4"));
    assert!(BetaSpline::new(vec![p(0.0, 0.0); 4], 0.0, 0.0, false).unwrap_err().contains("beta1"));
    assert!(Arc::new(p(0.0, 0.0), p(0.0, 1.0), 0.0, 0.0, 1.0).unwrap_err().contains("radii"));
}

#[test]
fn degenerate_curves_flatten_correctly() {
    let p = |x: f64, y: f64| Point::new(x, y);
    // All points equal.
    let pl = Bezier::new(vec![p(5.0, 5.0); 4]).unwrap().flatten(0.05);
    assert!(pl.points.iter().all(|q| *q == p(5.0, 5.0)));
    // A cusp: the polyline must reach the cusp's tip.
    let cusp = Bezier::new(vec![p(0.0, 0.0), p(100.0, 100.0), p(0.0, 100.0), p(100.0, 0.0)]).unwrap();
    let pl = check(&cusp, 0.05).unwrap();
    assert!(pl.segment_count() > 10);
    // Collinear control points that double back: the polyline must cover the overshoot.
    let back = Bezier::new(vec![p(0.0, 0.0), p(100.0, 0.0), p(-50.0, 0.0), p(50.0, 0.0)]).unwrap();
    let pl = check(&back, 0.05).unwrap();
    let max_x = pl.points.iter().map(|q| q.x).fold(f64::MIN, f64::max);
    let min_x = pl.points.iter().map(|q| q.x).fold(f64::MAX, f64::min);
    let (lo, hi) = (0..=1000)
        .map(|i| back.eval(i as f64 / 1000.0).x)
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    assert!((max_x - hi).abs() <= 0.05 && (min_x - lo).abs() <= 0.05);
    // A straight cubic is one segment.
    let straight = Bezier::new(vec![p(0.0, 0.0), p(10.0, 10.0), p(20.0, 20.0), p(30.0, 30.0)]).unwrap();
    assert_eq!(straight.flatten(0.05).segment_count(), 1);
}

/// Segment counts near the optimum: on random cubics the flattener uses at most 1.15 N* in total,
/// with N* = (1/√(8ε)) ∫ √κ ds integrated by composite Simpson on 4096 intervals (the benchmarks'
/// measurement, independent of the flattener's own quadrature), and every polyline holds the
/// tolerance by 2,000 samples of the exact curve.
#[test]
fn random_cubics_use_close_to_the_optimal_segment_count() {
    let cubics = quality::cubics(400, 42);
    for eps in [0.01, 0.05, 0.1] {
        let mut f = Flattener::new(eps);
        let (mut segments, mut n_star) = (0usize, 0.0f64);
        let mut out = Vec::new();
        for c in &cubics {
            quality::penplot(c, &mut f, &mut out);
            segments += out.len() - 1;
            n_star += quality::n_star(c, eps);
            let worst = quality::max_dev(c, &out, 2000);
            assert!(worst <= eps * (1.0 + 1e-9), "ε {eps}: deviation {worst}");
        }
        let ratio = segments as f64 / n_star;
        assert!(
            (0.9..=1.15).contains(&ratio),
            "ε {eps}: {segments} segments for N* = {n_star:.1} ({ratio:.3})"
        );
    }
}
