//! The real binary, run as a user runs it: the README's commands, the rectangle-and-circle check of
//! issue #2 through stats, SVG and HP-GL, and bad input.

mod common;

use common::{run, write};

use std::path::Path;
use std::process::Output;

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
