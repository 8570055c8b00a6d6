//! `--text native` (issue #19): `[[text]]` items and `penplot text` written as HP-GL labels, which
//! the plotter draws in its own font. Checked against hp2xx (an independent HP-GL interpreter with
//! its own font and label origins), against the label geometry of the HP manuals, and for the one
//! model of the font that the preview, the reader and the simulated plotter share.

mod common;

use common::{run, write};

use penplot::geom::Point;
use std::path::Path;
use std::process::{Command, Output};

fn ok(o: &Output) -> String {
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{e}");
    e
}

fn one_line_error(o: &Output, code: i32) -> String {
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(code), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(!e.contains("panicked"), "{e}");
    e
}

const EMPTY: [f64; 4] = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];

fn grow(b: [f64; 4], p: Point) -> [f64; 4] {
    [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)]
}

/// A frame (180 × 100 mm, from (20, 20) on the page) and three labels: centred on the middle of
/// its capitals, left on its baseline, and turned to read upward, right-aligned.
const SCENE: &str = r#"
[page]
size = [297, 210]

[[curve]]
type = "polyline"
points = [[20, 20], [200, 20], [200, 120], [20, 120], [20, 20]]

[[text]]
text = "HHH"
at = [100, 50]
size = 6
align = "center"
anchor = "middle"

[[text]]
text = "HHHH"
at = [30, 100]
size = 4

[[text]]
text = "HHH"
at = [180, 90]
size = 5
rotate = -90
align = "right"
"#;

/// Where the manual puts each label's capitals: a label of `n` characters is `(1.5 n − 0.5)`
/// character widths long (cells of 1.5 widths, less the last's space), an H fills its width, its
/// capitals one cap height tall on the baseline; LO 4 centres it on the point, LO 7 ends it there.
/// penplot makes a label as long as the line set in its face: in hershey-sans an H advances 22
/// units to a cap height of 21 (the JHF data). Returned in a frame with the drawing frame's
/// lower-left corner at the origin, plotter axes (y up), at `s` units a millimetre — all from the
/// scene's own numbers, not from penplot.
fn expected(s: f64) -> Vec<[f64; 4]> {
    let dev = |x: f64, y: f64| Point::new((x - 20.0) * s, (120.0 - y) * s);
    let length = |n: f64, cap: f64| n * 22.0 / 21.0 * cap * s;
    let mut v = Vec::new();
    // "HHH", 6 mm, centred, the middle of its capitals on (100, 50).
    let (h, l) = (6.0 * s, length(3.0, 6.0));
    let p = dev(100.0, 50.0);
    v.push([p.x - l / 2.0, p.y - h / 2.0, p.x + l / 2.0, p.y + h / 2.0]);
    // "HHHH", 4 mm, from (30, 100) on its baseline.
    let (h, l) = (4.0 * s, length(4.0, 4.0));
    let p = dev(30.0, 100.0);
    v.push([p.x, p.y, p.x + l, p.y + h]);
    // "HHH", 5 mm, turned to read upward (its capitals' tops to the left), ending at (180, 90).
    let (h, l) = (5.0 * s, length(3.0, 5.0));
    let p = dev(180.0, 90.0);
    v.push([p.x - h, p.y - l, p.x, p.y]);
    v
}

/// The strokes of HP-GL bytes, plotter units.
fn strokes(data: &[u8]) -> Vec<Vec<Point>> {
    penplot::input::parse_hpgl(data).strokes.into_iter().map(|(_, s)| s).collect()
}

/// hp2xx's drawing of `file` at true size (`-t`, plotter units; it moves the ink's lower-left
/// corner to the origin), or `None` with a line where hp2xx is not installed (`.ci/run` installs
/// it from the distribution).
fn hp2xx_strokes(file: &Path) -> Option<Vec<Vec<Point>>> {
    let on_path = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("hp2xx").is_file()));
    assert!(on_path, "this test needs hp2xx (Debian: apt-get install hp2xx)");
    let out = file.with_extension("hp2xx.hpgl");
    let run = Command::new("hp2xx").args(["-q", "-t", "-N", "-m", "hpgl", "-f"]).arg(&out).arg(file).output();
    let bytes = std::fs::read(&out).unwrap_or_else(|e| panic!("hp2xx wrote nothing ({e}): {run:?}"));
    Some(strokes(&bytes))
}

/// The ink box of `strokes` within `b` grown by `slack`.
fn ink_near(strokes: &[Vec<Point>], b: [f64; 4], slack: f64, shift: Point) -> [f64; 4] {
    let mut r = EMPTY;
    for s in strokes {
        for &p in s {
            let q = p + shift;
            if q.x >= b[0] - slack && q.x <= b[2] + slack && q.y >= b[1] - slack && q.y <= b[3] + slack {
                r = grow(r, q);
            }
        }
    }
    r
}

fn worst(a: [f64; 4], b: [f64; 4]) -> f64 {
    (0..4).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

/// The scene written with `--text native`: one `LB` a label, with the size, direction and origin
/// that put it where the manual says — as hp2xx draws the file (within a hundredth of a cap
/// height; skipped where hp2xx is not installed), and as penplot's own reader does (within a
/// fifth of a character width: its stand-in font's glyphs are not HP's).
#[test]
#[ignore = "needs hp2xx (apt-get install hp2xx); .ci/run installs it and runs the ignored tests"]
fn native_labels_land_where_hp2xx_and_the_manual_put_them() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "s.toml", SCENE);
    ok(&run(&["convert", "s.toml", "-o", "s.hpgl", "--text", "native", "--no-optimize"], dir.path()));
    let data = std::fs::read(dir.path().join("s.hpgl")).unwrap();
    let text = String::from_utf8_lossy(&data).into_owned();
    assert_eq!(text.matches("LB").count(), 3, "{text}");
    // In file order, each label with its origin just before it.
    let mut from = 0;
    for (label, lo) in [("LBHHH\u{3}", "LO4"), ("LBHHHH\u{3}", "LO1"), ("LBHHH\u{3}", "LO7")] {
        let at = from + text[from..].find(label).unwrap_or_else(|| panic!("{label:?} in {text}"));
        assert!(text[from..at].contains(lo), "{lo} before {label:?}: {text}");
        from = at + label.len();
    }
    assert!(text.contains("DI0,1;"), "the upward label runs up the plotter's y axis: {text}");

    // penplot's own reading: the frame's corner at the origin, its scale from its width.
    let ours = strokes(&data);
    // The frame: the stroke of the widest extent.
    let boxes: Vec<[f64; 4]> = ours.iter().map(|s| s.iter().fold(EMPTY, |b, &p| grow(b, p))).collect();
    let f = *boxes.iter().max_by(|a, b| (a[2] - a[0]).total_cmp(&(b[2] - b[0]))).unwrap();
    let s = (f[2] - f[0]) / 180.0;
    assert!(((f[3] - f[1]) / 100.0 - s).abs() < 0.01, "a uniform scale: {f:?}");
    let shift = Point::new(-f[0], -f[1]);
    for (k, e) in expected(s).into_iter().enumerate() {
        let w = 4.0 * s * 22.0 / 21.0 / 1.5;
        let got = ink_near(&ours, e, w, shift);
        assert!(worst(got, e) < 0.2 * w, "label {k}: penplot {got:?}, the manual {e:?}");
    }

    let Some(theirs) = hp2xx_strokes(&dir.path().join("s.hpgl")) else { return };
    // hp2xx puts the ink's lower-left corner (the frame's) at the origin.
    let all = theirs.iter().flatten().fold(EMPTY, |b, &p| grow(b, p));
    assert!(worst(all, [0.0, 0.0, f[2] - f[0], f[3] - f[1]]) < 1.0, "hp2xx's frame {all:?}");
    for (k, e) in expected(s).into_iter().enumerate() {
        let h = 4.0 * s;
        let got = ink_near(&theirs, e, h, Point::ZERO);
        assert!(worst(got, e) < 0.01 * h + 1.0, "label {k}: hp2xx {got:?}, the manual {e:?}");
    }
}

/// The bounding box of an SVG's polylines, and their length.
fn svg_ink(svg: &str) -> ([f64; 4], f64) {
    let (mut b, mut length) = (EMPTY, 0.0);
    for part in svg.split("points=\"").skip(1) {
        let pts = part.split('"').next().unwrap();
        let mut last: Option<Point> = None;
        for pair in pts.split_whitespace() {
            let mut it = pair.split(',').map(|v| v.parse::<f64>().unwrap());
            let p = Point::new(it.next().unwrap(), it.next().unwrap());
            b = grow(b, p);
            length += last.map_or(0.0, |q| q.distance(p));
            last = Some(p);
        }
    }
    (b, length)
}

/// One model of the plotter's font serves all: the preview of the labels (without the frame), and
/// the simulated plotter's drawing of the HP-GL it was sent, have the same ink — its box within a
/// plotter unit or two, its length within 1 % — and the labels are sent as `LB`, a few bytes,
/// rather than as strokes.
#[test]
fn the_preview_and_the_simulated_plotter_draw_the_same_labels() {
    let dir = tempfile::tempdir().unwrap();
    let labels_only = format!("[page]\nsize = [297, 210]\n{}", &SCENE[SCENE.find("[[text]]").unwrap()..]);
    write(dir.path(), "s.toml", &labels_only);
    let native = ["--text", "native", "--device", "hp7475a"];
    let mut a = vec!["preview", "s.toml", "-o", "p.svg"];
    a.extend(native);
    ok(&run(&a, dir.path()));
    let mut a = vec!["plot", "s.toml", "--simulate", "sim.svg", "--speed", "50"];
    a.extend(native);
    ok(&run(&a, dir.path()));
    let (p, pl) = svg_ink(&std::fs::read_to_string(dir.path().join("p.svg")).unwrap());
    let (sim, sl) = svg_ink(&std::fs::read_to_string(dir.path().join("sim.svg")).unwrap());
    assert!(p[0].is_finite() && worst(p, sim) < 0.05, "preview {p:?}, simulated plotter {sim:?}");
    assert!(
        pl > 100.0 && (pl - sl).abs() < 0.01 * pl,
        "ink length: preview {pl} mm, simulated plotter {sl} mm"
    );
    // The same scene as strokes is far longer than as labels.
    let mut a = vec!["convert", "s.toml", "-o", "n.hpgl"];
    a.extend(native);
    ok(&run(&a, dir.path()));
    ok(&run(&["convert", "s.toml", "-o", "k.hpgl", "--device", "hp7475a"], dir.path()));
    let (n, k) = (
        std::fs::metadata(dir.path().join("n.hpgl")).unwrap().len(),
        std::fs::metadata(dir.path().join("k.hpgl")).unwrap().len(),
    );
    assert!(2 * n < k, "labels {n} bytes, strokes {k} bytes");
}

/// What cannot be a label is drawn as strokes, with a line saying so: a label reaching beyond the
/// paper's plottable area (nothing is ever sent outside it), and a line outside the plotter's
/// character set; the other lines stay labels.
#[test]
fn what_cannot_be_a_label_is_drawn_as_strokes_and_said() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "s.toml",
        r#"
[page]
size = "a4"

[[text]]
text = "OFF THE EDGE OF THE PAPER"
at = [150, 100]
size = 8

[[text]]
text = "Café\nPLAIN"
at = [20, 200]
size = 5
"#,
    );
    let o =
        run(&["convert", "s.toml", "-o", "s.hpgl", "--text", "native", "--device", "hp7475a"], dir.path());
    let e = ok(&o);
    assert!(e.contains("1 label(s) reach beyond"), "{e}");
    assert!(e.contains("line 1 is drawn in hershey-sans, not as a label: 'é'"), "{e}");
    let data = std::fs::read(dir.path().join("s.hpgl")).unwrap();
    let text = String::from_utf8_lossy(&data);
    assert_eq!(text.matches("LB").count(), 1, "{text}");
    assert!(text.contains("LBPLAIN\u{3}"), "{text}");
    // Every point within the A4 paper's hard-clip ranges of the 7475A.
    let profile = penplot::profile::Profile::find("hp7475a").unwrap();
    let paper = profile.paper(Some("a4")).unwrap();
    let (xr, yr) = (paper.x_range, paper.y_range);
    let pts: Vec<Point> = strokes(&data).into_iter().flatten().collect();
    assert!(pts.len() > 50, "the edge label is drawn as strokes");
    for p in pts {
        assert!(
            p.x >= xr[0] as f64 && p.x <= xr[1] as f64 && p.y >= yr[0] as f64 && p.y <= yr[1] as f64,
            "{p:?} outside {xr:?} × {yr:?}"
        );
    }
}

/// Labels need an HP-GL plotter: a G-code device is refused before any work, in one line, and
/// `penplot text` takes `native` (an HP-GL/2 device gets `LB` too) but not `outline`.
#[test]
fn native_text_needs_an_hpgl_device_and_penplot_text_takes_it() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "s.toml", SCENE);
    let e = one_line_error(
        &run(
            &["convert", "s.toml", "-o", "s.gcode", "--text", "native", "--device", "grbl-servo"],
            dir.path(),
        ),
        2,
    );
    assert!(e.contains("grbl-servo") && e.contains("--text stroke"), "{e}");
    assert!(!dir.path().join("s.gcode").exists());
    one_line_error(&run(&["text", "Hi", "-o", "t.svg", "--text", "outline"], dir.path()), 2);
    one_line_error(&run(&["text", "Hi", "-o", "t.svg", "--text", "bold"], dir.path()), 2);
    // 7 mm capitals: SI of 7 mm in the 7475A's units (0.02488 mm) at HP's 400 units a
    // centimetre; as wide as makes the label as long as "HHHHH" set in hershey-sans (an H
    // advances 22/21 of the cap height), over 7 widths (5 cells of 1.5, less half a width).
    ok(&run(&["text", "HHHHH", "-o", "t.hpgl", "--text", "native", "--size", "7"], dir.path()));
    let t = std::fs::read_to_string(dir.path().join("t.hpgl")).unwrap();
    let si = t.split("SI").nth(1).and_then(|r| r.split(';').next()).unwrap();
    let v: Vec<f64> = si.split(',').map(|x| x.parse().unwrap()).collect();
    let h = 7.0 / 0.02488 / 400.0;
    assert!((v[1] - h).abs() < 1e-4 && (v[0] - h * 5.0 * 22.0 / 21.0 / 7.0).abs() < 1e-4, "{t}");
    assert!(t.contains("LBHHHHH\u{3}"), "{t}");
    ok(&run(&["text", "LABEL", "-o", "d.hpgl", "--text", "native", "--device", "draftmaster"], dir.path()));
    let d = std::fs::read(dir.path().join("d.hpgl")).unwrap();
    assert!(d.windows(8).any(|w| w == b"LBLABEL\x03"), "{}", String::from_utf8_lossy(&d));
}

/// A plot resumed from any unit of a job with labels draws the rest as the whole job draws it: the
/// resume preamble replays the label set-up (`SI`, `DI`, `SL`, `LO`, `ES`) in force, so a label
/// resumed after its set-up keeps its size, direction and origin.
#[test]
fn a_resumed_job_draws_its_labels_as_the_whole_job_does() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "s.toml", SCENE);
    ok(&run(&["convert", "s.toml", "-o", "s.hpgl", "--text", "native", "--no-optimize"], dir.path()));
    let data = std::fs::read(dir.path().join("s.hpgl")).unwrap();
    let job = penplot::device::PlotJob::hpgl(&data, 512);
    let whole = strokes(&job.units.concat());
    let mut checked = 0;
    for k in 1..job.units.len() {
        // The strokes the units from k on draw, in the whole job: those after the ones before k.
        let before = strokes(&job.units[..k].concat()).len();
        let (units, _) = job.from_unit(k);
        let resumed = strokes(&units.concat());
        assert_eq!(resumed.as_slice(), &whole[before.min(whole.len())..], "resumed from unit {k}");
        checked += usize::from(job.units[k].starts_with(b"LB"));
    }
    assert_eq!(checked, 3, "every label resumed from its own LB");
}

/// The advance width (mm) of one SVG text chunk set in strokes: where its strokes start with
/// `text-anchor="start"` less where they start with `end`.
fn chunk_advance_mm(attrs: &str, text: &str) -> f64 {
    let left = |anchor: &str| {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="100mm" viewBox="0 0 200 100"><text x="100" y="50" {attrs} text-anchor="{anchor}">{text}</text></svg>"#
        );
        let (d, _) = penplot::input::read_svg(svg.as_bytes(), "t.svg", None, &Default::default()).unwrap();
        d.paths().flat_map(|p| p.points.iter().map(|q| q.x)).fold(f64::INFINITY, f64::min)
    };
    left("start") - left("end")
}

/// SVG `<text>` with `--text native`: a chunk in one style becomes a label with `text-anchor` as
/// its origin (`middle` → LO 4) and the SVG transform as its direction; a chunk of two `tspan`
/// colours, and text beyond the viewport, are drawn as strokes (clipped). hp2xx draws the centred
/// label centred on its point, its capitals 0.7 em tall on the baseline, as long as the chunk set
/// in hershey-sans (in the width the installed font gives it).
#[test]
#[ignore = "needs hp2xx (apt-get install hp2xx); .ci/run installs it and runs the ignored tests"]
fn svg_text_becomes_labels_where_a_label_draws_it_as_svg_places_it() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "t.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="100mm" viewBox="0 0 200 100">
  <rect x="10" y="10" width="180" height="80" fill="none" stroke="black"/>
  <text x="100" y="50" font-size="10" text-anchor="middle" font-family="sans-serif">HHHHHHH</text>
  <text x="20" y="80" font-size="6" fill="red">Left <tspan fill="blue">two</tspan></text>
  <text x="180" y="30" font-size="8" text-anchor="end" transform="rotate(-10 180 30)">TILT</text>
  <text x="195" y="95" font-size="8">EDGE</text>
</svg>"#,
    );
    ok(&run(&["convert", "t.svg", "-o", "t.hpgl", "--text", "native", "--device", "hp7475a"], dir.path()));
    let data = std::fs::read(dir.path().join("t.hpgl")).unwrap();
    let text = String::from_utf8_lossy(&data).into_owned();
    assert_eq!(text.matches("LB").count(), 2, "{text}");
    assert!(text.contains("LO4;ES0;LBHHHHHHH\u{3}"), "{text}");
    // rotate(-10) on the page (y down) turns the baseline 10° up on the plotter (y up).
    assert!(text.contains("DI0.984808,0.173648;") && text.contains("LO7;ES0;LBTILT\u{3}"), "{text}");
    assert!(!text.contains("LBLeft") && !text.contains("LBEDGE"), "{text}");

    let Some(theirs) = hp2xx_strokes(&dir.path().join("t.hpgl")) else { return };
    // The frame (180 × 80 mm, the stroke of the tallest extent) sets the scale and the origin
    // (hp2xx moved all the ink, EDGE's strokes below the frame too, to the origin).
    let boxes: Vec<[f64; 4]> = theirs.iter().map(|s| s.iter().fold(EMPTY, |b, &p| grow(b, p))).collect();
    let f = *boxes.iter().max_by(|a, b| (a[3] - a[1]).total_cmp(&(b[3] - b[1]))).unwrap();
    let s = (f[3] - f[1]) / 80.0;
    let shift = Point::new(-f[0], -f[1]);
    // 10 mm text: 7 mm capitals, a label as long as the chunk set in hershey-sans — in the width
    // the installed sans-serif font gives it (seven H of hershey-sans, 22/21 of the cap height
    // each, where no font is installed) — centred on x = 100.
    let (h, l) = (7.0 * s, chunk_advance_mm(r#"font-size="10" font-family="sans-serif""#, "HHHHHHH") * s);
    let (cx, base) = (90.0 * s, 40.0 * s);
    let e = [cx - l / 2.0, base, cx + l / 2.0, base + h];
    let w = l / 10.0;
    let got = ink_near(&theirs, e, 0.5 * w, shift);
    assert!(worst(got, e) < 0.02 * h + 1.0, "CENTRED: hp2xx {got:?}, the manual {e:?}");
}

/// Letter spacing becomes `ES` (in character spaces, as HP-GL/2 counts it): the plotter's label
/// is as long as the spaced line set in its face — five H of hershey-sans (22/21 of the 7 mm cap
/// height each) and four gaps of 2 mm — as hp2xx and penplot's reader both draw it.
#[test]
#[ignore = "needs hp2xx (apt-get install hp2xx); .ci/run installs it and runs the ignored tests"]
fn letter_spacing_is_extra_space_and_keeps_the_line_long_as_set() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["text", "HHHHH", "-o", "t.hpgl", "--text", "native", "--size", "7", "--letter-spacing", "2"];
    ok(&run(&args, dir.path()));
    let data = std::fs::read(dir.path().join("t.hpgl")).unwrap();
    assert!(String::from_utf8_lossy(&data).contains(";ES0."), "{}", String::from_utf8_lossy(&data));
    // The 7475A's unit, 0.02488 mm.
    let want = (5.0 * 22.0 / 21.0 * 7.0 + 4.0 * 2.0) / 0.02488;
    let width = |strokes: &[Vec<Point>]| {
        let b = strokes.iter().flatten().fold(EMPTY, |b, &p| grow(b, p));
        b[2] - b[0]
    };
    let ours = width(&strokes(&data));
    assert!((ours - want).abs() < 2.0, "penplot's reader: {ours} units, the set line {want}");
    let Some(theirs) = hp2xx_strokes(&dir.path().join("t.hpgl")) else { return };
    let theirs = width(&theirs);
    assert!((theirs - want).abs() < 2.0, "hp2xx: {theirs} units, the set line {want}");
}

/// The numbers after `mnemonic` in HP-GL text, each instruction's list.
fn params(text: &str, mnemonic: &str) -> Vec<Vec<f64>> {
    text.split(mnemonic)
        .skip(1)
        .map(|r| {
            let end = r.find(|c: char| c.is_ascii_alphabetic() || c == ';').unwrap_or(r.len());
            r[..end].split(',').filter(|v| !v.is_empty()).map(|v| v.parse().unwrap()).collect()
        })
        .collect()
}

/// Labels are held to what strokes are held to: a pen the device lacks is refused before any
/// work; at any letter spacing nothing is sent beyond the hard-clip area and `ES` stays a number a
/// plotter takes, so the file reads back; a short label is not turned a quarter onto the paper.
#[test]
fn native_labels_are_checked_as_strokes_are() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "p7.toml",
        "[page]\nsize = \"a4\"\n[[text]]\ntext = \"abc\"\nat = [100, 100]\npen = 7\n",
    );
    let e = one_line_error(
        &run(&["convert", "p7.toml", "-o", "p7.hpgl", "--text", "native", "--device", "hp7475a"], dir.path()),
        1,
    );
    assert!(e.contains("pen 7"), "{e}");
    assert!(!dir.path().join("p7.hpgl").exists());

    let profile = penplot::profile::Profile::find("hp7475a").unwrap();
    let paper = profile.paper(Some("a4")).unwrap();
    let (xr, yr) = (paper.x_range, paper.y_range);
    for spacing in ["-1e30", "-1e5", "-100", "-3", "0", "3", "100", "1e5"] {
        let scene = format!(
            "[page]\nsize = \"a4\"\n[[text]]\ntext = \"spacing\"\nat = [100, 100]\nsize = 5\nletter_spacing = {spacing}\n"
        );
        write(dir.path(), "s.toml", &scene);
        let o = run(
            &["convert", "s.toml", "-o", "s.hpgl", "--text", "native", "--device", "hp7475a"],
            dir.path(),
        );
        if !o.status.success() {
            one_line_error(&o, 1);
            continue;
        }
        let data = std::fs::read(dir.path().join("s.hpgl")).unwrap();
        let text = String::from_utf8_lossy(&data).into_owned();
        assert!(params(&text, "ES").iter().flatten().all(|v| v.abs() <= 100.0), "{spacing}: {text}");
        for p in strokes(&data).into_iter().flatten() {
            let inside =
                p.x >= xr[0] as f64 && p.x <= xr[1] as f64 && p.y >= yr[0] as f64 && p.y <= yr[1] as f64;
            assert!(inside, "letter spacing {spacing}: {p:?} beyond the hard clip");
        }
        ok(&run(&["preview", "s.hpgl", "-o", "back.svg"], dir.path()));
    }

    for device in ["hp7475a", "draftmaster", "hp7550a"] {
        for t in ["Hi", "a", "W", "ab\ncd", "long enough to be wide"] {
            let args = ["text", t, "-o", "t.hpgl", "--text", "native", "--device", device];
            ok(&run(&args, dir.path()));
            let text =
                String::from_utf8_lossy(&std::fs::read(dir.path().join("t.hpgl")).unwrap()).into_owned();
            let stroke_dir = params(&text, "DI");
            assert!(
                !stroke_dir.is_empty() && stroke_dir.iter().all(|d| d == &[1.0, 0.0]),
                "{device} {t:?}: {text}"
            );
        }
    }
}

/// SVG text that cannot be a label is drawn as strokes and said, with why, in one line.
#[test]
fn svg_text_drawn_as_strokes_says_why() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "w.svg",
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="100mm" viewBox="0 0 200 100">
  <defs><path id="p" d="M20,90 Q100,60 180,90"/><clipPath id="c"><rect x="0" y="0" width="50" height="50"/></clipPath></defs>
  <text x="20" y="20" font-size="8">Café crème</text>
  <text x="20" y="40" font-size="8">A <tspan font-weight="bold">bold</tspan> word</text>
  <text font-size="6"><textPath href="#p">along the path</textPath></text>
  <text x="20" y="60" font-size="5" clip-path="url(#c)">clipped</text>
  <text x="100" y="50" font-size="8" text-anchor="middle">PLAIN</text>
</svg>"##,
    );
    let e = ok(&run(&["convert", "w.svg", "-o", "w.hpgl", "--text", "native"], dir.path()));
    let line =
        e.lines().find(|l| l.contains("drawn as strokes, not as labels")).unwrap_or_else(|| panic!("{e}"));
    assert!(line.starts_with("penplot: warning: w.svg: text: 4 text chunk(s)"), "{line}");
    for why in ["printable ASCII", "tspans", "textPath", "clipped"] {
        assert!(line.contains(why), "{why} in {line}");
    }
    let text = String::from_utf8_lossy(&std::fs::read(dir.path().join("w.hpgl")).unwrap()).into_owned();
    assert_eq!(text.matches("LB").count(), 1, "{text}");
}

/// Control characters in a label are skipped, as in stroke text, with one warning, and the rest
/// is still a label.
#[test]
fn control_characters_are_skipped_and_the_rest_is_a_label() {
    let dir = tempfile::tempdir().unwrap();
    let e = ok(&run(&["text", "a\u{1}b\u{7}c\u{7f}d", "-o", "c.hpgl", "--text", "native"], dir.path()));
    assert!(e.contains("3 control character(s) skipped") && !e.contains("not as a label"), "{e}");
    let text = String::from_utf8_lossy(&std::fs::read(dir.path().join("c.hpgl")).unwrap()).into_owned();
    assert!(text.contains("LBabcd\u{3}"), "{text}");
}
