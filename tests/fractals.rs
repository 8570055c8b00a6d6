//! Fractals: counts, lengths and exact vertices from the constructions, one-stroke curves, no segment
//! twice, box-counting dimensions, seeds, budgets and bad input.

use penplot::fractal::{Fractal, LSystem};
use penplot::geom::{Drawing, PageSize, Point, Polyline};
use penplot::ops::dimension::box_counting_dimension;
use std::collections::HashSet;
use std::process::Command;

fn gen(name: &str, depth: u32) -> Vec<Polyline> {
    Fractal::named(name, depth).unwrap().generate(penplot::fractal::DEFAULT_BUDGET).unwrap()
}

fn segments(strokes: &[Polyline]) -> usize {
    strokes.iter().map(|s| s.segment_count()).sum()
}

fn length(strokes: &[Polyline]) -> f64 {
    strokes.iter().map(|s| s.length()).sum()
}

/// No segment appears twice (either direction), up to 1e-9.
fn no_segment_twice(strokes: &[Polyline]) -> bool {
    let q = |p: Point| ((p.x * 1e8).round() as i64, (p.y * 1e8).round() as i64);
    let mut seen = HashSet::new();
    for s in strokes {
        for w in s.points.windows(2) {
            let (a, b) = (q(w[0]), q(w[1]));
            if !seen.insert(if a <= b { (a, b) } else { (b, a) }) {
                return false;
            }
        }
    }
    true
}

#[test]
fn koch_counts_lengths_and_exact_vertices() {
    for k in 0..=7 {
        let s = gen("koch", k);
        assert_eq!(s.len(), 1);
        assert_eq!(segments(&s), 4usize.pow(k));
        assert!((length(&s) - (4.0f64 / 3.0).powi(k as i32)).abs() < 1e-9);
    }
    // Independent construction: the turtle word F → F+F--F+F at 60°, with step 3^-k, directions
    // from exact multiples of 60°.
    let k = 6;
    let mut word = String::from("F");
    for _ in 0..k {
        word = word.replace('F', "F+F--F+F");
    }
    let step = 3f64.powi(-k);
    let (mut pos, mut dir) = (Point::ZERO, 0i32);
    let mut exact = vec![pos];
    for c in word.chars() {
        match c {
            'F' => {
                let a = -(dir as f64) * std::f64::consts::PI / 3.0; // left turns go up the page (y down)
                pos += Point::new(a.cos(), a.sin()) * step;
                exact.push(pos);
            }
            '+' => dir += 1,
            '-' => dir -= 1,
            _ => {}
        }
    }
    let pts = &gen("koch", k as u32)[0].points;
    assert_eq!(pts.len(), exact.len());
    for (a, b) in pts.iter().zip(&exact) {
        assert!((*a - *b).length() < 1e-9, "{a:?} vs {b:?}");
    }
}

#[test]
fn snowflake_is_one_closed_stroke_of_3_4k_segments() {
    for k in 0..=6 {
        let s = gen("koch-snowflake", k);
        assert_eq!(s.len(), 1);
        assert!(s[0].is_closed());
        assert_eq!(segments(&s), 3 * 4usize.pow(k));
        assert!((length(&s) - 3.0 * (4.0f64 / 3.0).powi(k as i32)).abs() < 1e-9);
    }
    // Bumps point outward: the hexagram's lower tip lies 2/√3 below the top vertex, beyond the
    // triangle's base at √3/2.
    let b = gen("koch-snowflake", 1)[0].bounds();
    assert!((b.max.y - 2.0 / 3f64.sqrt()).abs() < 1e-12 && b.min.y.abs() < 1e-12);
}

#[test]
fn dragon_levy_gosper_arrowhead_peano_counts() {
    for k in 1..=12 {
        let d = gen("dragon", k);
        assert_eq!(d.len(), 1, "dragon {k} is one stroke");
        assert_eq!(segments(&d), 1 << k);
        assert!(no_segment_twice(&d));
    }
    for k in 1..=5 {
        let g = gen("gosper", k);
        assert_eq!((g.len(), segments(&g)), (1, 7usize.pow(k)));
        let a = gen("sierpinski-arrowhead", k);
        assert_eq!((a.len(), segments(&a)), (1, 3usize.pow(k)));
    }
    for k in 1..=3 {
        let p = gen("peano", k);
        assert_eq!((p.len(), segments(&p)), (1, 9usize.pow(k) - 1));
    }
    // The Lévy C curve overlaps itself: drawn segments are each drawn once.
    let l = gen("levy", 12);
    assert!(no_segment_twice(&l));
    assert!(segments(&l) <= 1 << 12);
}

#[test]
fn hilbert_visits_every_cell_centre_once_in_one_stroke() {
    for n in 1..=8 {
        let h = gen("hilbert", n);
        assert_eq!(h.len(), 1);
        let pts = &h[0].points;
        let side = 1usize << n;
        assert_eq!(pts.len(), side * side);
        let cells: HashSet<(i64, i64)> = pts
            .iter()
            .map(|p| {
                let (x, y) = (p.x * side as f64 - 0.5, p.y * side as f64 - 0.5);
                assert!((x - x.round()).abs() < 1e-9 && (y - y.round()).abs() < 1e-9, "not a cell centre");
                (x.round() as i64, y.round() as i64)
            })
            .collect();
        assert_eq!(cells.len(), side * side);
        // Consecutive centres are neighbours: every step is one cell long.
        for w in pts.windows(2) {
            assert!((w[0].distance(w[1]) * side as f64 - 1.0).abs() < 1e-9);
        }
    }
}

#[test]
fn cantor_and_sierpinski() {
    for k in 0..=10 {
        let c = gen("cantor", k);
        assert_eq!(c.len(), 1 << k);
        assert!((length(&c) - (2.0f64 / 3.0).powi(k as i32)).abs() < 1e-12);
    }
    for k in 0..=6 {
        let s = gen("sierpinski", k);
        assert_eq!(s.len(), 1, "one closed stroke");
        assert!(s[0].is_closed());
        assert_eq!(segments(&s), 3 * 3usize.pow(k));
        assert!(no_segment_twice(&s));
        assert!((length(&s) - 3.0 * 1.5f64.powi(k as i32)).abs() < 1e-9);
    }
}

fn drawing_of(strokes: Vec<Polyline>) -> Drawing {
    let mut d = Drawing::new(PageSize::new(1.0, 1.0));
    for s in strokes {
        d.add(1, s);
    }
    d
}

#[test]
fn box_counting_dimensions() {
    let koch = box_counting_dimension(&drawing_of(gen("koch", 6))).unwrap();
    eprintln!("box-counting: Koch {koch}");
    assert!((koch - 4f64.ln() / 3f64.ln()).abs() <= 0.05, "Koch {koch}");
    let sier = box_counting_dimension(&drawing_of(gen("sierpinski", 7))).unwrap();
    eprintln!("box-counting: Sierpinski {sier}");
    assert!((sier - 3f64.ln() / 2f64.ln()).abs() <= 0.05, "Sierpinski {sier}");
    // A straight line and a filled-in Hilbert curve bracket them.
    let line = box_counting_dimension(&drawing_of(vec![Polyline::new(
        (0..=1000).map(|i| Point::new(i as f64 / 1000.0, 0.3)).collect(),
    )]))
    .unwrap();
    assert!((line - 1.0).abs() < 0.05, "line {line}");
    let hil = box_counting_dimension(&drawing_of(gen("hilbert", 8))).unwrap();
    assert!(hil > 1.85, "Hilbert {hil}");
}

#[test]
fn branching_lsystems_merge_strokes_and_never_repeat_segments() {
    let mut rules = std::collections::HashMap::new();
    rules.insert('X', vec![(1.0, "F+[[X]-X]-F[-FX]+X".to_string())]);
    rules.insert('F', vec![(1.0, "FF".to_string())]);
    let sys = LSystem { axiom: "X".into(), rules, angle: 25.0, depth: 4, seed: 0 };
    let raw = sys.strokes();
    let f = Fractal::LSystem { system: sys, dimension: None };
    let merged = f.generate(1_000_000).unwrap();
    assert!(merged.len() < raw.len(), "{} strokes merged from {}", merged.len(), raw.len());
    assert!(no_segment_twice(&merged));
    // The same drawing: exactly the distinct segments of the raw turtle strokes.
    let distinct = penplot::fractal::dedupe_segments(raw.clone());
    assert!((length(&merged) - length(&distinct)).abs() < 1e-6, "same drawing");
    assert!(length(&distinct) < length(&raw), "this tree retraces some segments");
}

#[test]
fn budget_is_checked_before_any_work() {
    let f = Fractal::named("koch", 40).unwrap();
    let e = f.generate(penplot::fractal::DEFAULT_BUDGET).unwrap_err();
    assert!(e.contains(&4u128.pow(40).to_string()), "{e}");
    let d = Fractal::named("dragon", 60).unwrap();
    assert!(d.generate(penplot::fractal::DEFAULT_BUDGET).unwrap_err().contains("over the budget"));
}

fn penplot(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_penplot")).args(args).current_dir(dir).output().unwrap()
}

#[test]
fn same_seed_same_bytes_and_scene_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = |seed: u64| {
        format!(
            "[[fractal]]\ntype = \"terrain\"\ndepth = 9\nroughness = 0.7\nseed = {seed}\n\n[[fractal]]\ntype = \"lsystem\"\naxiom = \"F\"\nrules = {{ F = [[0.5, \"F[+F]F\"], [0.5, \"F[-F]F\"]] }}\nangle = 30\ndepth = 5\nseed = {seed}\n"
        )
    };
    std::fs::write(d.join("a.toml"), scene(7)).unwrap();
    std::fs::write(d.join("b.toml"), scene(8)).unwrap();
    for (i, f) in ["a.toml", "a.toml", "b.toml"].iter().enumerate() {
        let o = penplot(&["render", f, "-o", &format!("{i}.svg")], d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |i: usize| std::fs::read(d.join(format!("{i}.svg"))).unwrap();
    assert_eq!(read(0), read(1));
    assert_ne!(read(0), read(2));

    let cases: &[(&str, &str)] = &[
        ("[[fractal]]\ntype = \"lsystem\"\naxiom = \"F\"\nrules = { F = \"F*F\" }\nangle = 90\ndepth = 2\n", "bad.toml:4: fractal #1 (lsystem): key `rules`: rule `F`: unknown symbol `*`"),
        ("[[fractal]]\ntype = \"koch\"\ndepth = -1\n", "bad.toml:3: fractal #1 (koch): key `depth`"),
        ("[[fractal]]\ntype = \"lsystem\"\nrules = { F = \"FF\" }\nangle = 90\ndepth = 2\n", "bad.toml:1: fractal #1 (lsystem): missing key `axiom`"),
        ("[[fractal]]\ntype = \"koch\"\ndepth = 30\n", "would produce 1152921504606846976 segments"),
        ("[[fractal]]\ntype = \"koch\"\ndepth = 3\ncolour = 1\n", "bad.toml:4: fractal #1 (koch): unknown key `colour`"),
    ];
    for (text, needle) in cases {
        std::fs::write(d.join("bad.toml"), text).unwrap();
        let o = penplot(&["render", "bad.toml", "-o", "bad.svg"], d);
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "`{err}` lacks `{needle}`");
        assert_eq!(err.trim_end().lines().count(), 1);
        assert!(!d.join("bad.svg").exists());
    }
}

#[test]
fn stats_reports_similarity_and_box_dimensions() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("k.toml"),
        "[[fractal]]\ntype = \"koch\"\ndepth = 6\nat = [100, 100]\nsize = 150\n",
    )
    .unwrap();
    let o = penplot(&["stats", "k.toml", "--json", "--dimension"], d);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let sim = v["similarity_dimensions"][0]["dimension"].as_f64().unwrap();
    assert!((sim - 4f64.ln() / 3f64.ln()).abs() < 1e-12);
    let boxd = v["box_dimension"].as_f64().unwrap();
    assert!((boxd - sim).abs() < 0.05, "{boxd}");
    assert_eq!(v["segments"], 4096);
    assert!((v["pen_down_mm"].as_f64().unwrap() - 150.0 * (4.0f64 / 3.0).powi(6)).abs() < 1e-6);
}
