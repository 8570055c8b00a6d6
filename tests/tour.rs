//! The stroke order (issue #22): exact on small drawings, never worse with more effort,
//! reproducible by seed, a lower bound that holds, and a reported travel that is the written file's.

use penplot::geom::{Point, Polyline};
use penplot::ops::sort::sort_greedy;
use penplot::ops::tour::{improve_with, lower_bound, travel, Search};
use penplot::rng::Rng;
use std::process::Command;

fn lines(n: usize, seed: u64, size: f64) -> Vec<Polyline> {
    let mut r = Rng(seed);
    (0..n)
        .map(|_| {
            let a = Point::new(r.next_f64() * size, r.next_f64() * size);
            let b = a + Point::new(r.next_f64() - 0.5, r.next_f64() - 0.5) * (size / 4.0);
            Polyline::new(vec![a, b])
        })
        .collect()
}

/// The least pen-up travel over every order and direction of the strokes, by exhaustive search
/// (a branch is cut only when its travel so far already exceeds the best complete order's).
fn brute_force(ends: &[[Point; 2]], home: Point) -> f64 {
    fn go(ends: &[[Point; 2]], used: &mut [bool], at: Point, so_far: f64, left: usize, best: &mut f64) {
        if so_far >= *best {
            return;
        }
        if left == 0 {
            *best = so_far;
            return;
        }
        for k in 0..ends.len() {
            if used[k] {
                continue;
            }
            used[k] = true;
            for side in 0..2 {
                go(ends, used, ends[k][1 - side], so_far + at.distance(ends[k][side]), left - 1, best);
            }
            used[k] = false;
        }
    }
    let mut best = f64::INFINITY;
    go(ends, &mut vec![false; ends.len()], home, 0.0, ends.len(), &mut best);
    best
}

fn ends(paths: &[Polyline]) -> Vec<[Point; 2]> {
    paths.iter().map(|p| [p.points[0], p.points[p.points.len() - 1]]).collect()
}

#[test]
fn small_drawings_get_the_brute_force_optimum() {
    let home = Point::new(3.0, -2.0);
    for n in 1..=9 {
        for seed in 0..4 {
            let paths = lines(n, 100 * n as u64 + seed, 50.0);
            let best = brute_force(&ends(&paths), home);
            let got = improve_with(sort_greedy(paths.clone(), home), home, &Search::default(), |l| l);
            let t = travel(&got, home);
            assert!((t - best).abs() < 1e-9, "{n} strokes, seed {seed}: {t} vs brute force {best}");
            assert_eq!(got.len(), n);
        }
    }
}

#[test]
fn lower_bound_is_below_the_optimum_and_not_trivial() {
    let home = Point::ZERO;
    for n in [2, 5, 9] {
        for seed in 0..3 {
            let paths = lines(n, 7 + 31 * n as u64 + seed, 40.0);
            let best = brute_force(&ends(&paths), home);
            let b = lower_bound(&paths, Some(home), best);
            assert!(b <= best + 1e-9, "{n} strokes: bound {b} above the optimum {best}");
        }
    }
    let paths = lines(400, 3, 200.0);
    let tour = improve_with(sort_greedy(paths.clone(), home), home, &Search::default(), |l| l);
    let t = travel(&tour, home);
    let b = lower_bound(&paths, Some(home), t);
    let between = t - home.distance(tour[0].points[0]);
    let free = lower_bound(&paths, None, t);
    assert!(free <= between && free > 0.8 * between, "bound {free} against {between} between strokes");
    assert!(b <= t && b > 0.8 * t, "bound {b} against the tour's {t}");
}

#[test]
fn effort_never_lengthens_and_seeds_reproduce() {
    let home = Point::ZERO;
    let greedy = sort_greedy(lines(1500, 5, 200.0), home);
    let at = |effort, seed| {
        let s = Search { effort, seed, ..Search::default() };
        improve_with(greedy.clone(), home, &s, |l| l)
    };
    let (local, more) = (at(0, 1), at(400, 1));
    assert!(travel(&more, home) < travel(&local, home), "kicks found nothing");
    assert!(travel(&local, home) < travel(&greedy, home));
    assert_eq!(at(400, 1), more, "same seed, same order");
    assert_eq!(at(400, 9), at(400, 9));
}

/// The travel `stats` reports for an optimised drawing is the travel of the file `convert` writes:
/// the SVG's strokes are read back here (its `<polyline>` points) and the moves between them summed.
#[test]
fn reported_travel_is_the_written_files() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (input, output) = (dir.path().join("in.svg"), dir.path().join("out.svg"));
    let mut svg = String::from(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200mm\" height=\"200mm\" viewBox=\"0 0 200 200\">\n",
    );
    for p in lines(3000, 11, 190.0) {
        let (a, b) = (p.points[0], p.points[1]);
        svg += &format!(
            "<path d=\"M {:.3} {:.3} L {:.3} {:.3}\" stroke=\"black\" fill=\"none\"/>\n",
            a.x.abs() + 5.0,
            a.y.abs() + 5.0,
            b.x.abs() + 5.0,
            b.y.abs() + 5.0
        );
    }
    svg += "</svg>\n";
    std::fs::write(&input, svg).expect("write input");
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_penplot")).args(args).output().expect("run penplot");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let (i, o) = (input.to_string_lossy().into_owned(), output.to_string_lossy().into_owned());
    let stats: serde_json::Value = serde_json::from_str(&run(&["stats", &i, "--json"])).expect("json");
    let reported = stats["pen_up_mm"].as_f64().expect("pen_up_mm");
    run(&["convert", &i, "-o", &o]);
    let written = std::fs::read_to_string(&output).expect("read output");
    // Every stroke's points, in file order (penplot writes each as a `<polyline points="x,y …">`).
    let mut strokes: Vec<Vec<Point>> = Vec::new();
    for el in written.split("<polyline points=\"").skip(1) {
        let pts = &el[..el.find('"').expect("closed attribute")];
        let stroke: Vec<Point> = pts
            .split_whitespace()
            .map(|xy| {
                let (x, y) = xy.split_once(',').expect("x,y");
                Point::new(x.parse().expect("x"), y.parse().expect("y"))
            })
            .collect();
        assert!(stroke.len() >= 2);
        strokes.push(stroke);
    }
    assert!(!written.contains("<path"), "every stroke is a polyline");
    assert_eq!(strokes.len() as u64, stats["paths"].as_u64().expect("paths"));
    // `pen_up_mm` counts the moves between consecutive strokes (not the one from home).
    let measured: f64 = strokes.windows(2).map(|w| w[0][w[0].len() - 1].distance(w[1][0])).sum();
    // The file's coordinates are rounded to 1 µm.
    assert!(
        (measured - reported).abs() < 2e-3 * strokes.len() as f64,
        "stats says {reported} mm, the file travels {measured} mm"
    );
}
