//! The real binary, run as a user runs it: the README's commands, the rectangle-and-circle check of
//! issue #2 through stats, SVG and HP-GL, and bad input.

mod common;

use common::{run, write};

use std::path::{Path, PathBuf};
use std::process::Output;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const RECT_AND_CIRCLE: &str = r#"
[page]
size = "a4"
landscape = true

[[curve]]
type = "polyline"
points = [[50, 50], [150, 50], [150, 100], [50, 100]]
closed = true
pen = 1

[[curve]]
type = "circle"
center = [220, 100]
radius = 30
pen = 2
"#;

/// Total length of every `<polyline points="…">` in an SVG, parsed independently of the writer.
fn svg_length(svg: &str) -> (f64, usize) {
    let mut total = 0.0;
    let mut count = 0;
    for chunk in svg.split("<polyline points=\"").skip(1) {
        let pts: Vec<(f64, f64)> = chunk[..chunk.find('"').unwrap()]
            .split_whitespace()
            .map(|xy| {
                let (x, y) = xy.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        total += pts
            .windows(2)
            .map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
            .sum::<f64>();
        count += 1;
    }
    (total, count)
}

#[test]
fn readme_main_command_renders_the_demo() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tmp();
    let out = dir.path().join("demo.svg");
    let o = run(&["render", "examples/demo.toml", "-o", out.to_str().unwrap()], root);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&out).unwrap();
    // Written through a private temporary file, but the result has the usual permissions.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&out).unwrap().permissions().mode() & 0o777, 0o644);
    }
    assert!(svg.contains("width=\"297mm\" height=\"210mm\" viewBox=\"0 0 297 210\""));
    assert_eq!(svg.matches("inkscape:groupmode=\"layer\"").count(), 3);
    // One stroke per item: the demo has one of each of the fifteen curve families, no two touching.
    assert_eq!(svg_length(&svg).1, 15);
    let families = std::fs::read_to_string(root.join("examples/demo.toml")).unwrap();
    for ty in penplot::scene::CURVE_TYPES {
        assert!(families.contains(&format!("type = \"{ty}\"")), "the demo lacks {ty}");
    }
}

#[test]
fn rectangle_and_circle_pen_down_length_everywhere() {
    let dir = tmp();
    let d = dir.path();
    write(d, "rc.toml", RECT_AND_CIRCLE);
    let expect = 300.0 + 60.0 * std::f64::consts::PI;

    // stats --json
    let o = run(&["stats", "rc.toml", "--json"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let pen_down = v["pen_down_mm"].as_f64().unwrap();
    assert!((pen_down / expect - 1.0).abs() < 1e-3, "{pen_down} vs {expect}");
    assert_eq!(v["paths"], 2);
    for key in ["segments", "pen_up_mm", "pen_lifts", "pen_changes", "bounds_mm"] {
        assert!(v.get(key).is_some(), "stats --json lacks {key}");
    }
    assert_eq!(v["pen_changes"], 1);
    let b: Vec<f64> = v["bounds_mm"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!(
        (b[0] - 50.0).abs() < 1e-9
            && (b[2] - 250.0).abs() < 0.06
            && (b[1] - 50.0).abs() < 1e-9
            && (b[3] - 130.0).abs() < 0.06
    );

    // SVG preview
    let o = run(&["render", "rc.toml", "-o", "rc.svg"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let (len, n) = svg_length(&std::fs::read_to_string(d.join("rc.svg")).unwrap());
    assert_eq!(n, 2);
    assert!((len / expect - 1.0).abs() < 1e-3, "{len}");

    // HP-GL, read back independently in plotter units of 0.02488 mm
    let o = run(&["render", "rc.toml", "-o", "rc.hpgl", "--device", "hp7475a", "--paper", "a4"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let hpgl = std::fs::read_to_string(d.join("rc.hpgl")).unwrap();
    let plot = penplot::input::parse_hpgl(hpgl.as_bytes());
    let mut per_pen = std::collections::BTreeMap::new();
    let mut total_units = 0.0;
    for (pen, pts) in &plot.strokes {
        *per_pen.entry(*pen).or_insert(0) += 1;
        for p in pts {
            assert!(
                p.x >= 0.0 && p.x <= 11040.0 && p.y >= 0.0 && p.y <= 7721.0,
                "{p:?} outside A4 hard clip"
            );
        }
        total_units += pts.windows(2).map(|w| w[0].distance(w[1])).sum::<f64>();
    }
    assert_eq!(per_pen.keys().copied().collect::<Vec<_>>(), vec![1, 2]);
    let mm = total_units * 0.02488;
    assert!((mm / expect - 1.0).abs() < 1e-3, "{mm}");
    assert!(hpgl.starts_with("IN;") && hpgl.ends_with("PU;SP0;"));
    assert!(hpgl.contains("SP1;") && hpgl.contains("SP2;") && hpgl.contains("VS38.1;"));
}

/// One policy for every device (#34): a drawing beyond the paper is refused with the ways to make
/// it fit, on HP-GL, G-code and EBB devices alike; `--clip` cuts it at the paper's edge, says so,
/// and nothing outside is sent.
#[test]
fn more_colours_than_pens_are_refused_by_name_or_folded_onto_the_pens_there_are() {
    let dir = tmp();
    let d = dir.path();
    // Eight colours, one line each, for a six-pen carousel: two near-blacks, two near-reds.
    let colours = ["#000000", "#ff0000", "#00ff00", "#0000ff", "#ffff00", "#00ffff", "#101010", "#f00000"];
    let mut svg = String::from(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="200mm" viewBox="0 0 200 200">"#,
    );
    for (k, c) in colours.iter().enumerate() {
        svg += &format!(r#"<line x1="20" y1="{y}" x2="180" y2="{y}" stroke="{c}"/>"#, y = 20 + 15 * k);
    }
    svg += "</svg>";
    write(d, "eight.svg", svg);
    let o = run(&["convert", "eight.svg", "-o", "eight.hpgl", "--layers", "color", "--device", "hp7475a"], d);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    for says in ["eight.svg", "8 layers", "pens 1–6", "--fold-pens", "--layers single"] {
        assert!(e.contains(says), "{says} not in {e}");
    }
    assert!(!d.join("eight.hpgl").exists());
    // `stats` decides as `convert` does.
    let o = run(&["stats", "eight.svg", "--layers", "color", "--device", "hp7475a"], d);
    assert!(o.status.code() == Some(1) && stderr(&o).contains("--fold-pens"), "{}", stderr(&o));
    let o = run(&["stats", "eight.svg", "--layers", "color", "--device", "hp7475a", "--fold-pens"], d);
    assert!(o.status.success() && stderr(&o).contains("folded onto the 6 pens"), "{}", stderr(&o));
    {
        let cmd = "convert";
        let o = run(
            &[
                "convert",
                "eight.svg",
                "-o",
                "eight.hpgl",
                "--layers",
                "color",
                "--device",
                "hp7475a",
                "--fold-pens",
            ],
            d,
        );
        assert!(o.status.success(), "{cmd}: {}", stderr(&o));
        assert!(stderr(&o).contains("8 layers folded onto the 6 pens of `hp7475a`"), "{}", stderr(&o));
        let plot = penplot::input::parse_hpgl(&std::fs::read(d.join("eight.hpgl")).unwrap());
        // Every line drawn once; the near-blacks share a pen, the near-reds another, on pens 1–6.
        assert_eq!(plot.strokes.len(), 8, "{cmd}");
        // HP-GL's y runs up the page: the first SVG line (y = 20) is the highest.
        let mut lines: Vec<(f64, u32)> = plot.strokes.iter().map(|(pen, p)| (p[0].y, *pen)).collect();
        lines.sort_by(|a, b| b.0.total_cmp(&a.0));
        let pens: Vec<u32> = lines.iter().map(|l| l.1).collect();
        assert_eq!(pens[0], pens[6], "{cmd}: {pens:?}");
        assert_eq!(pens[1], pens[7], "{cmd}: {pens:?}");
        let mut distinct = pens.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct, [1, 2, 3, 4, 5, 6], "{cmd}: {pens:?}");
    }
    // A one-pen G-code machine draws every layer with its pen: it says so, unless asked to fold.
    let o =
        run(&["convert", "eight.svg", "-o", "eight.gcode", "--layers", "color", "--device", "grbl-servo"], d);
    assert!(o.status.success() && stderr(&o).contains("holds one pen"), "{}", stderr(&o));
    let o = run(
        &[
            "convert",
            "eight.svg",
            "-o",
            "eight.gcode",
            "--layers",
            "color",
            "--device",
            "grbl-servo",
            "--fold-pens",
        ],
        d,
    );
    assert!(o.status.success() && !stderr(&o).contains("holds one pen"), "{}", stderr(&o));
}

#[test]
fn a_drawing_beyond_the_paper_is_refused_on_every_device_and_cut_only_when_asked() {
    let dir = tmp();
    let d = dir.path();
    write(
        d,
        "wide.toml",
        "[page]\nsize = \"a4\"\nlandscape = true\n[[curve]]\ntype = \"polyline\"\npoints = [[-50, 105], [350, 105]]\n",
    );
    for (device, out) in [("hp7475a", "wide.hpgl"), ("grbl-servo", "wide.gcode"), ("axidraw-v3", "")] {
        let args: Vec<&str> = if out.is_empty() {
            vec!["stats", "wide.toml", "--device", device]
        } else {
            vec!["render", "wide.toml", "-o", out, "--device", device]
        };
        let o = run(&args, d);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{device}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        for fix in ["beyond the", "--fit", "--paper", "--clip"] {
            assert!(e.contains(fix), "{device}: {fix} not in {e}");
        }
        assert!(out.is_empty() || !d.join(out).exists(), "{device}: nothing written");
    }
    let o = run(&["render", "wide.toml", "-o", "wide.hpgl", "--clip"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("were cut (--clip)"), "{}", stderr(&o));
    let plot = penplot::input::parse_hpgl(&std::fs::read(d.join("wide.hpgl")).unwrap());
    assert_eq!(plot.strokes.len(), 1);
    let xs: Vec<f64> = plot.strokes[0].1.iter().map(|p| p.x).collect();
    assert_eq!(xs, vec![0.0, 11040.0]);
    let o = run(&["stats", "wide.toml", "--device", "axidraw-v3", "--clip"], d);
    assert!(o.status.success() && stderr(&o).contains("were cut"), "{}", stderr(&o));
}

fn assert_bad(args: &[&str], dir: &Path, code: i32, needle: &str, output: &str) {
    let o = run(args, dir);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "{args:?}: `{err}` lacks `{needle}`");
    assert!(!dir.join(output).exists(), "{output} left behind");
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

#[test]
fn bad_input_gives_one_line_exit_1_and_no_output() {
    let dir = tmp();
    let d = dir.path();
    let cases: &[(&str, &str, &str)] = &[
        ("malformed.toml", "[page\nsize = 1\n", "malformed.toml:1:"),
        (
            "unknown.toml",
            "[[curve]]\ntype = \"circle\"\ncenter = [1, 2]\nradius = 3\ncolour = \"red\"\n",
            "unknown.toml:5: curve #1 (circle): unknown key `colour`",
        ),
        (
            "wrongtype.toml",
            "[[curve]]\ntype = \"circle\"\ncenter = [1, 2]\nradius = \"big\"\n",
            "wrongtype.toml:4: curve #1 (circle): key `radius`: expected a number",
        ),
        (
            "missing.toml",
            "\n[[curve]]\ntype = \"bezier\"\n",
            "missing.toml:2: curve #1 (bezier): missing key `points`",
        ),
        (
            "nan.toml",
            "[[curve]]\ntype = \"polyline\"\npoints = [[0, 0], [nan, 1]]\n",
            "nan.toml:3: curve #1 (polyline): key `points`: point 2",
        ),
        (
            "huge.toml",
            "[[curve]]\ntype = \"polyline\"\npoints = [[0, 0], [1e300, 1]]\n",
            "huge.toml:3: curve #1 (polyline): key `points`: point 2 is out of range",
        ),
        (
            "badtype.toml",
            "[[curve]]\ntype = \"spiral\"\npoints = [[0, 0], [1, 1]]\n",
            "badtype.toml:2: curve #1 (spiral): key `type`: unknown curve type",
        ),
        ("tol.toml", "tolerance = -1\n", "tol.toml:1: scene: key `tolerance`"),
        ("page.toml", "[page]\nsize = \"a11\"\n", "page.toml:2: scene page: key `size`: unknown paper"),
    ];
    for (file, text, needle) in cases {
        write(d, file, text);
        assert_bad(&["render", file, "-o", "out.svg"], d, 1, needle, "out.svg");
    }
    assert_bad(&["render", "nothere.toml", "-o", "out.svg"], d, 1, "nothere.toml", "out.svg");
    write(d, "ok.toml", RECT_AND_CIRCLE);
    assert_bad(
        &["render", "ok.toml", "-o", "out.hpgl", "--device", "hp9999"],
        d,
        1,
        "unknown device `hp9999`",
        "out.hpgl",
    );
    assert_bad(&["render", "ok.toml", "-o", "out.xyz"], d, 2, "unknown output format", "out.xyz");
    assert_bad(&["render", "ok.toml", "-o", "out.hpgl", "--paper", "a0"], d, 2, "no paper `a0`", "out.hpgl");
    assert_bad(&["render", "ok.toml", "-o", "out.svg", "--tolerance", "0"], d, 2, "--tolerance", "out.svg");
    // An existing output survives a failed run untouched.
    std::fs::write(d.join("keep.svg"), "old").unwrap();
    let o = run(&["render", "missing.toml", "-o", "keep.svg"], d);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(d.join("keep.svg")).unwrap(), "old");
}

#[test]
fn preview_of_hpgl_and_png() {
    let dir = tmp();
    let d = dir.path();
    write(d, "rc.toml", RECT_AND_CIRCLE);
    assert!(run(&["render", "rc.toml", "-o", "rc.plt"], d).status.success());
    let o = run(&["preview", "rc.plt", "-o", "rc.svg", "--travel"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(d.join("rc.svg")).unwrap();
    assert!(svg.contains("id=\"travel\""));
    let (len, n) = svg_length(&svg);
    assert_eq!(n, 2);
    assert!((len / (300.0 + 60.0 * std::f64::consts::PI) - 1.0).abs() < 1e-3);
    let o = run(&["preview", "rc.toml", "-o", "rc.png", "--dpi", "50"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(d.join("rc.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // 297 mm at 50 dpi is 585 px wide.
    let w = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
    assert_eq!(w, 585);
}

#[test]
fn devices_lists_the_shipped_profile() {
    let o = run(&["devices"], Path::new("."));
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("hp7475a") && s.contains("a4 (0–11040 × 0–7721)"), "{s}");
}

/// Messages that name the fix (#34): a misspelt key is said at its own line with the key it should
/// be; an out-of-range number says so; `plot` without a plotter names `--simulate`; unknown choices
/// list the known ones with the nearest; languages print as their users write them.
#[test]
fn messages_name_the_fix() {
    let d = tmp();
    std::fs::write(
        d.path().join("typo.toml"),
        "[page]\nsize = \"a4\"\n\n[[fractal]]\ntype = \"koch\"\ndepht = 3\n",
    )
    .unwrap();
    let e = stderr(&run(&["stats", "typo.toml"], d.path()));
    assert!(e.contains("typo.toml:6:") && e.contains("`depht`") && e.contains("did you mean `depth`"), "{e}");
    std::fs::write(
        d.path().join("unk.toml"),
        "[page]\nsize = \"a4\"\n\n[[fractal]]\ntype = \"koch\"\ndepth = 3\nsead = 4\n",
    )
    .unwrap();
    let e = stderr(&run(&["stats", "unk.toml"], d.path()));
    assert!(e.contains("unknown key `sead`") && e.contains("did you mean `seed`"), "{e}");
    let demo = root().join("examples/demo.toml");
    let demo = demo.to_str().unwrap();
    let o = run(
        &["plot", demo, "--device", "hp7475a", "--baud", "999999999999", "--simulate", "x.svg"],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("out of range"), "{}", stderr(&o));
    let o = run(&["plot", demo, "--device", "hp7475a"], d.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--simulate") && stderr(&o).contains("--port"), "{}", stderr(&o));
    for (body, want) in [
        ("[[wireframe]]\nmodel = \"cubee\"\n", "did you mean `cube`"),
        ("[[wireframe]]\nmodel = \"cube\"\nprojection = \"isometrik\"\n", "did you mean `isometric`"),
    ] {
        std::fs::write(d.path().join("w.toml"), format!("[page]\nsize = \"a4\"\n\n{body}")).unwrap();
        let e = stderr(&run(&["stats", "w.toml"], d.path()));
        assert!(e.contains(want) && e.contains("use one of"), "{e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    }
    let out = String::from_utf8(run(&["devices"], d.path()).stdout).unwrap();
    assert!(out.contains("HP-GL") && out.contains("G-code") && out.contains("EBB"), "{out}");
    assert!(!out.contains("Hpgl") && !out.contains("Gcode") && !out.contains(" Ebb "), "{out}");
}

/// The scene's page chooses the device's paper (#34): an A3 scene on the HP 7475A is drawn on its
/// A3, uncut, by `render`, `stats` and `plot` alike; a drawing beyond the paper is said by `stats`
/// as by `render`, with the way to fit it.
#[test]
fn the_page_chooses_the_paper_and_stats_warns_as_render_does() {
    let d = tmp();
    let inside = "[page]\nsize = \"a3\"\nlandscape = true\n\n[[curve]]\ntype = \"polyline\"\npoints = [[40, 40], [360, 40], [360, 240]]\n";
    std::fs::write(d.path().join("a3.toml"), inside).unwrap();
    for args in [
        &["render", "a3.toml", "-o", "a3.hpgl", "--device", "hp7475a"][..],
        &["stats", "a3.toml", "--device", "hp7475a"],
    ] {
        let o = run(args, d.path());
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(!stderr(&o).contains("clipped"), "{args:?}: {}", stderr(&o));
    }
    let o =
        run(&["plot", "a3.toml", "--device", "hp7475a", "--simulate", "s.svg", "--speed", "50"], d.path());
    assert!(o.status.success() && !stderr(&o).contains("clipped"), "{}", stderr(&o));
    // Asked for A4, it does not fit: both commands refuse it alike, with the fix.
    for args in [
        &["render", "a3.toml", "-o", "a4.hpgl", "--device", "hp7475a", "--paper", "a4"][..],
        &["stats", "a3.toml", "--device", "hp7475a", "--paper", "a4"],
    ] {
        let o = run(args, d.path());
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains("beyond the a4 paper") && e.contains("--fit"), "{args:?}: {e}");
    }
}

/// `--fit` fits onto the paper the page chose (#34, found by a new user): an A3 SVG on the 7475A
/// is fitted into the A3 sheet's plottable area, whole, not cut to the A4 of the first paper.
#[test]
fn fit_uses_the_paper_the_page_chose() {
    let d = tmp();
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="420mm" height="297mm" viewBox="0 0 420 297"><path d="M0 0 L420 297 M0 297 L420 0" stroke="black"/></svg>"#;
    write(d.path(), "a3.svg", svg);
    let o = run(&["convert", "a3.svg", "-o", "a3.hpgl", "--device", "hp7475a", "--fit"], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let plot = penplot::input::parse_hpgl(&std::fs::read(d.path().join("a3.hpgl")).unwrap());
    let xs: Vec<f64> = plot.strokes.iter().flat_map(|s| s.1.iter().map(|p| p.x)).collect();
    let ys: Vec<f64> = plot.strokes.iter().flat_map(|s| s.1.iter().map(|p| p.y)).collect();
    let (x0, x1) = (xs.iter().cloned().fold(f64::MAX, f64::min), xs.iter().cloned().fold(f64::MIN, f64::max));
    let (y0, y1) = (ys.iter().cloned().fold(f64::MAX, f64::min), ys.iter().cloned().fold(f64::MIN, f64::max));
    // Within A3's hard-clip range (0–16158 × 0–11040), wider than A4's (11040), its 10 mm margin kept.
    assert!(x0 >= 0.0 && y0 >= 0.0 && x1 <= 16158.0 && y1 <= 11040.0, "{x0} {y0} {x1} {y1}");
    assert!(x1 - x0 > 12000.0, "fitted onto A3, not A4: {x0}–{x1}");
    assert!(x0 > 300.0 && y0 > 300.0, "the margin: {x0}, {y0}");
}

/// A plotter file for a device of another language names the device's own language, before
/// anything about its pens (found by a new user: an EBB device was said to speak HP-GL).
#[test]
fn a_file_for_another_language_names_the_devices_own() {
    let d = tmp();
    let demo = root().join("examples/demo.toml");
    let demo = demo.to_str().unwrap();
    for (out, device, says) in [
        ("x.gcode", "axidraw-v3", "speaks EBB commands"),
        ("x.hpgl", "axidraw-v3", "speaks EBB commands"),
        ("x.hpgl", "grbl-z", "speaks G-code: write a .gcode file"),
        ("x.gcode", "draftmaster", "speaks HP-GL/2: write a .hpgl file"),
        ("x.gcode", "hp7475a", "speaks HP-GL: write a .hpgl file"),
    ] {
        let o = run(&["render", demo, "-o", out, "--device", device], d.path());
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{device} {out}: {e}");
        assert!(e.contains(says) && !e.contains("pens"), "{device} {out}: {e}");
    }
}

/// What a new user met in the third trial (#34), each answered in one line with the fix: a folder
/// as input, a plotter file asked of `preview` or an SVG of `render`, a simulated sheet named
/// `.png`, a misspelt flag or command (clap's suggestion kept), an empty drawing.
#[test]
fn new_user_mistakes_are_answered_with_the_fix() {
    let d = tmp();
    std::fs::create_dir(d.path().join("svgs")).unwrap();
    write(
        d.path(),
        "svgs/a.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="50mm" height="50mm" viewBox="0 0 50 50"><path d="M5 5 L45 45" stroke="black"/></svg>"#,
    );
    write(
        d.path(),
        "empty.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="50mm" height="50mm" viewBox="0 0 50 50"></svg>"#,
    );
    let cases: &[(&[&str], i32, &str)] = &[
        (&["convert", "svgs", "-o", "out/"], 2, "a folder: give the files in it (`svgs/*.svg`)"),
        (&["preview", "svgs/a.svg", "-o", "a.hpgl"], 2, "`convert`"),
        (&["render", "svgs/a.svg", "-o", "a.hpgl"], 2, "use `convert` for SVG"),
        (
            &["plot", "svgs/a.svg", "--device", "hp7475a", "--simulate", "out.png"],
            2,
            "give a name ending in .svg",
        ),
        (
            &["convert", "svgs/a.svg", "-o", "a.hpgl", "--devise", "hp7475a"],
            2,
            "a similar argument exists: '--device'",
        ),
        (&["covert", "svgs/a.svg"], 2, "'convert'"),
    ];
    for (args, code, says) in cases {
        let o = run(args, d.path());
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(*code), "{args:?}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{args:?}: {e}");
        assert!(e.contains(says), "{args:?}: `{says}` not in {e}");
    }
    assert!(!d.path().join("out.png").exists());
    // The plotter's badge spells it HP7475A.
    let o = run(&["stats", "svgs/a.svg", "--device", "HP7475A"], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["convert", "empty.svg", "-o", "empty.hpgl"], d.path());
    assert!(o.status.success() && stderr(&o).contains("empty.svg: nothing to draw"), "{}", stderr(&o));
    // A batch with a failure says its tally once, as the error.
    let o = run(&["convert", "svgs/a.svg", "empty.svg", "missing.svg", "-o", "outdir/"], d.path());
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.matches("of 3 files").count(), 1, "{e}");
    assert!(e.contains("converted 2 of 3 files; 1 could not be"), "{e}");
}
