//! Single-stroke text (issue #19): the fonts against their raw JHF data, `[[text]]` placement by
//! hand, SVG `<text>`, the `text` and `fonts` commands on the real binary, and bad input.

mod common;

use common::{run, write};

use penplot::geom::{Point, Rect};
use penplot::input::svg::font_match::matched_font;
use penplot::input::svg::text::TextWidths;
use penplot::input::svg::TextMode;
use penplot::input::{read_svg, SvgOptions};
use penplot::text::{layout, layout_on_path, Align, Anchor, Face, TextStyle};
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn run_stdin(args: &[&str], dir: &Path, input: &[u8]) -> Output {
    use std::io::Write;
    let mut child = Command::new(common::bin())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run penplot");
    let mut stdin = child.stdin.take().expect("stdin");
    let data = input.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&data);
    });
    let out = child.wait_with_output().expect("wait");
    let _ = writer.join();
    out
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// An error is one line on stderr with the exit code expected, and no panic.
fn one_line_error(o: &Output, code: i32) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(!e.contains("panicked"), "{e}");
    e
}

/// Every `<polyline points="…">` of an SVG, parsed independently of the writer.
fn polylines(svg: &str) -> Vec<Vec<Point>> {
    svg.split("<polyline points=\"")
        .skip(1)
        .map(|chunk| {
            chunk[..chunk.find('"').unwrap()]
                .split_whitespace()
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    Point::new(x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

fn bounds(strokes: &[Vec<Point>]) -> Rect {
    let mut r = Rect::EMPTY;
    for p in strokes.iter().flatten() {
        r.include(*p);
    }
    r
}

fn close(a: f64, b: f64, eps: f64) -> bool {
    (a - b).abs() <= eps
}

// ---------------------------------------------------------------------------------------------
// The fonts against their raw data.

/// A record of a JHF file read by hand, by columns, for the printable ASCII character `c`:
/// (strokes, vertices, left, right) in font units.
fn raw_record(jhf: &str, c: char) -> (usize, usize, i32, i32) {
    let lines: Vec<&str> = jhf.lines().filter(|l| !l.trim().is_empty()).collect();
    let rec = lines[c as usize - 32].as_bytes();
    let pairs: usize = std::str::from_utf8(&rec[5..8]).unwrap().trim().parse().unwrap();
    let (left, right) = (rec[8] as i32 - 'R' as i32, rec[9] as i32 - 'R' as i32);
    let body = std::str::from_utf8(&rec[10..8 + 2 * pairs]).unwrap();
    let pen_ups = (0..body.len() / 2).filter(|i| &body[2 * i..2 * i + 2] == " R").count();
    let strokes = if body.is_empty() { 0 } else { pen_ups + 1 };
    (strokes, pairs - 1 - pen_ups, left, right)
}

#[test]
fn glyph_counts_and_advances_match_the_raw_jhf_data_in_two_faces() {
    for (face, jhf) in [
        ("hershey-sans", include_str!("../src/text/fonts/futural.jhf")),
        ("hershey-gothic", include_str!("../src/text/fonts/gothiceng.jhf")),
    ] {
        let f = Face::by_name(face).unwrap();
        let (mut strokes, mut vertices, mut advance) = (0, 0, 0);
        for c in "Hello".chars() {
            let (s, v, l, r) = raw_record(jhf, c);
            let g = f.glyph(c).unwrap();
            assert_eq!(g.strokes.len(), s, "{face} {c}");
            assert_eq!(g.strokes.iter().map(Vec::len).sum::<usize>(), v, "{face} {c}");
            assert!(
                close(g.left * 21.0, l as f64, 1e-9) && close(g.right * 21.0, r as f64, 1e-9),
                "{face} {c}"
            );
            strokes += s;
            vertices += v;
            advance += r - l;
        }
        // Set at a cap height of 21 mm, one font unit is one millimetre.
        let t = layout("Hello", Point::ZERO, &TextStyle::new(f, 21.0)).unwrap();
        assert_eq!(t.strokes.len(), strokes, "{face}");
        assert_eq!(t.strokes.iter().map(|s| s.points.len()).sum::<usize>(), vertices, "{face}");
        assert!(close(t.width, advance as f64, 1e-9), "{face}: {} against {advance}", t.width);
        if face == "hershey-sans" {
            // By hand from the bearing characters: H "G]" 22, e "I[" 18, l "NV" 8 (twice), o "I\" 19.
            assert_eq!((strokes, vertices, advance), (7, 44, 75));
        }
    }
}

#[test]
fn every_face_has_its_95_records_and_capitals_one_cap_height_tall() {
    let faces = penplot::text::faces();
    assert!(faces.len() >= 20);
    for f in faces {
        assert_eq!(f.check(), Ok(()), "{}", f.name);
        for code in 32u8..127 {
            assert!(f.glyph(code as char).is_some(), "{} {}", f.name, code as char);
        }
    }
    for name in ["sans", "roman", "roman-duplex", "serif", "script", "gothic", "greek", "cyrillic"] {
        let g = Face::by_name(name).unwrap().glyph('I').unwrap().bounds();
        // Every I stands on the baseline and reaches the cap height (a gothic I's flourish aside).
        assert!(close(g.min.y, 0.0, 0.15) && close(g.max.y, 1.0, 0.15), "{name}: {g:?}");
    }
}

#[test]
fn the_ascii_hyphen_is_short_and_the_apostrophe_straight_in_every_latin_face() {
    use penplot::text::Script;
    // Hershey drew `-` as a minus, as wide as an en dash (18 units), and `'` in some faces as a
    // closing quote; text fonts draw a hyphen about a quarter em and a typewriter's `'` straight.
    let straight = |g: &penplot::text::Glyph| {
        g.strokes.iter().all(|s| s.windows(3).all(|w| (w[1].y - w[0].y) * (w[2].y - w[1].y) >= 0.0))
    };
    for f in penplot::text::faces().iter().filter(|f| f.script == Script::Latin) {
        let hyphen = f.glyph('-').unwrap();
        let en = f.glyph('\u{2013}').unwrap();
        assert!(
            hyphen.advance() < 0.7 * en.advance(),
            "{}: {} against {}",
            f.name,
            hyphen.advance(),
            en.advance()
        );
        assert!(close(hyphen.bounds().width(), 7.0 / 21.0, 1e-9), "{}", f.name);
        assert_eq!(f.glyph('\u{2010}'), Some(hyphen.clone()), "{}", f.name);
        assert_eq!(f.glyph('\u{2212}').map(|g| g.advance()), Some(en.advance()), "{}", f.name);
        assert!(straight(&f.glyph('\'').unwrap()), "{}: {:?}", f.name, f.glyph('\''));
    }
    // Hershey's sans `'` is comma-shaped: that shape stays for `’` only.
    let sans = Face::by_name("hershey-sans").unwrap();
    let (quote, closing) = (sans.glyph('\'').unwrap(), sans.glyph('\u{2019}').unwrap());
    assert!(!straight(&closing) && quote != closing);
    assert_eq!(quote.strokes, vec![vec![Point::new(0.0, 1.0), Point::new(0.0, 14.0 / 21.0)]]);
}

// ---------------------------------------------------------------------------------------------
// [[text]] scene items.

/// The ink bounds of each stroke of a render, through the real binary.
fn render(dir: &Path, scene: &str) -> (Vec<Vec<Point>>, Output) {
    let s = write(dir, "s.toml", scene);
    let out = dir.join("out.svg");
    let o = run(&["render", s.to_str().unwrap(), "-o", out.to_str().unwrap(), "--no-optimize"], dir);
    let svg = std::fs::read_to_string(&out).unwrap_or_default();
    (polylines(&svg), o)
}

#[test]
fn hhh_centred_at_a_point_has_the_bounds_and_stems_worked_by_hand() {
    let dir = tmp();
    // Cap height 21 mm: one font unit is one millimetre. Each H has an advance of 22 with its
    // stems at ±7 from its middle; three of them are 66 wide, centred on x = 100, so the stems
    // stand at 100 − 33 + 11 ± 7 = 71, 85, then 93, 107, then 115, 129; the capitals run from
    // y = 50 − 10.5 to 50 + 10.5 about the middle.
    let (strokes, o) = render(
        dir.path(),
        "[page]\nsize = [200, 100]\n\n[[text]]\ntext = \"HHH\"\nsize = 21\nat = [100, 50]\nalign = \"center\"\nanchor = \"middle\"\n",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(strokes.len(), 9);
    let b = bounds(&strokes);
    let eps = 1e-3; // the SVG writer's three decimals
    assert!(close(b.min.x, 71.0, eps) && close(b.max.x, 129.0, eps), "{b:?}");
    assert!(close(b.min.y, 39.5, eps) && close(b.max.y, 60.5, eps), "{b:?}");
    let mut stems: Vec<f64> = strokes
        .iter()
        .filter(|s| close(s[0].x, s[1].x, eps))
        .map(|s| (s[0].x * 1000.0).round() / 1000.0)
        .collect();
    stems.sort_by(f64::total_cmp);
    assert_eq!(stems, vec![71.0, 85.0, 93.0, 107.0, 115.0, 129.0]);
    // The cross bars: Hershey's "KPYP", at y = P − R = −2 of the capitals' −12…9, 11 units up.
    let bars: Vec<&Vec<Point>> = strokes.iter().filter(|s| close(s[0].y, s[1].y, eps)).collect();
    assert_eq!(bars.len(), 3);
    for bar in bars {
        assert!(
            close(bar[0].y, 60.5 - 11.0, eps) && close((bar[0].x - bar[1].x).abs(), 14.0, eps),
            "{bar:?}"
        );
    }
}

#[test]
fn text_items_align_left_and_right_and_stack_lines() {
    let st = |align, anchor| {
        let mut s = TextStyle::new(Face::default_face(), 21.0);
        s.align = align;
        s.anchor = anchor;
        s
    };
    let ink = |t: &penplot::text::TextLayout| {
        bounds(&t.strokes.iter().map(|p| p.points.clone()).collect::<Vec<_>>())
    };
    let at = Point::new(100.0, 50.0);
    let left = ink(&layout("HHH", at, &st(Align::Left, Anchor::Baseline)).unwrap());
    assert!(close(left.min.x, 104.0, 1e-9) && close(left.max.y, 50.0, 1e-9) && close(left.min.y, 29.0, 1e-9));
    let right = ink(&layout("HHH", at, &st(Align::Right, Anchor::Top)).unwrap());
    assert!(close(right.max.x, 96.0, 1e-9) && close(right.min.y, 50.0, 1e-9));
    // Two lines 1.6 cap heights apart, anchored by their middle: caps from 50 − (21 + 33.6)/2.
    let two = ink(&layout("H\nH", at, &st(Align::Left, Anchor::Middle)).unwrap());
    assert!(close(two.min.y, 50.0 - 27.3, 1e-9) && close(two.max.y, 50.0 + 27.3, 1e-9), "{two:?}");
}

#[test]
fn text_along_an_arc_stands_on_it() {
    let dir = tmp();
    // The upper half of a circle of radius 60 about (100, 100), run from 180° to 360° (clockwise on
    // the page: left to right over the top).
    let (strokes, o) = render(
        dir.path(),
        "[page]\nsize = [200, 200]\n\n[[text]]\ntext = \"IIIII\"\nsize = 6\nalign = \"center\"\npath = { type = \"arc\", center = [100, 100], radius = 60, start = 180, end = 360 }\n",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(strokes.len(), 5);
    for s in &strokes {
        let r: Vec<f64> = s.iter().map(|p| (*p - Point::new(100.0, 100.0)).length()).collect();
        let (lo, hi) = (r.iter().cloned().fold(f64::MAX, f64::min), r.iter().cloned().fold(0.0, f64::max));
        // Each I is a radial stem from the arc outwards (the tolerance, 0.05 mm, and 3 decimals).
        assert!(close(lo, 60.0, 0.06) && close(hi, 66.0, 0.06), "{lo} {hi}");
    }
    // Centred: the middle I stands at the top of the circle.
    let mid = &strokes[2];
    assert!(close(mid[0].x, 100.0, 0.01) && close(mid[1].x, 100.0, 0.01), "{mid:?}");
}

#[test]
fn missing_glyphs_and_control_characters_warn_and_name_the_item() {
    let dir = tmp();
    let (strokes, o) = render(
        dir.path(),
        "[[text]]\ntext = \"a\\u2603b\\u0007\"\nat = [20, 20]\n\n[[text]]\ntext = \"Straße\"\nat = [20, 40]\n",
    );
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("s.toml:1: text #1") && e.contains("no glyph in hershey-sans") && e.contains("U+2603"),
        "{e}"
    );
    assert!(e.contains("control character") && e.contains("U+0007"), "{e}");
    assert!(e.contains("s.toml:5: text #2") && e.contains("'ß' as 'ss'"), "{e}");
    assert!(!strokes.is_empty());
}

#[test]
fn bad_text_items_are_one_line_errors_naming_the_key() {
    let dir = tmp();
    let cases: &[(&str, &[&str])] = &[
        (
            "text = \"x\"\nat = [1, 1]\nfont = \"comic-sans\"",
            &["font", "comic-sans", "hershey-sans", "hershey-gothic"],
        ),
        ("text = \"x\"\nat = [1, 1]\nsize = 0", &["size", "above 0"]),
        ("text = \"x\"\nat = [1, 1]\nsize = -3", &["size"]),
        ("text = \"x\"\nat = [1, 1]\nsize = nan", &["size", "number"]),
        ("text = \"x\"\nat = [1, 1]\nslant = 85", &["slant"]),
        ("text = \"x\"\nat = [1, 1]\nalign = \"justify\"", &["align", "justify"]),
        ("text = \"x\"\nat = [1, 1]\nanchor = \"up\"", &["anchor"]),
        ("text = \"x\"\nat = [1, 1]\ncolour = \"red\"", &["unknown key `colour`", "accepted here"]),
        ("text = \"x\"", &["missing key `at`"]),
        ("at = [1, 1]", &["missing key `text`"]),
        (
            "text = \"x\"\nat = [1, 1]\npath = { type = \"circle\", center = [5, 5], radius = 2 }",
            &["not both"],
        ),
        (
            "text = \"x\"\npath = { type = \"circle\", center = [5, 5], radius = 2, colour = 1 }",
            &["path", "colour"],
        ),
        ("text = \"x\"\nat = [1, 1]\noffset = 3", &["offset"]),
        ("text = \"x\"\nat = [1, 1]\nrotate = [1, 2, 3]", &["rotate"]),
        ("text = \"x\"\nat = [1e9, 1]", &["at"]),
    ];
    for (body, wanted) in cases {
        let s = write(dir.path(), "bad.toml", format!("[[text]]\n{body}\n"));
        let o = run(&["render", s.to_str().unwrap(), "-o", "out.svg"], dir.path());
        let e = one_line_error(&o, 1);
        assert!(e.contains("bad.toml:"), "{body}: {e}");
        for w in *wanted {
            assert!(e.contains(w), "{body}: `{w}` not in {e}");
        }
        assert!(!dir.path().join("out.svg").exists());
    }
}

#[test]
fn a_ten_megabyte_label_is_refused_in_one_line() {
    let dir = tmp();
    let big = "x".repeat(10 << 20);
    let s = write(dir.path(), "big.toml", format!("[[text]]\ntext = \"{big}\"\nat = [1, 1]\n"));
    let o = run(&["render", s.to_str().unwrap(), "-o", "out.svg"], dir.path());
    let e = one_line_error(&o, 1);
    assert!(e.contains("big.toml:2") && e.contains("longer than the 1000000"), "{e}");
    // The same label on standard input of `penplot text`.
    let o = run_stdin(&["text", "-", "-o", "out.svg"], dir.path(), big.as_bytes());
    let e = one_line_error(&o, 1);
    assert!(e.contains("<stdin>"), "{e}");
    // And in an SVG's <text>.
    let svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\"><text>{big}</text></svg>"
    );
    let p = write(dir.path(), "big.svg", &svg);
    let o = run(&["convert", p.to_str().unwrap(), "-o", "out.svg"], dir.path());
    let e = one_line_error(&o, 1);
    assert!(e.contains("big.svg") && e.contains("1000000"), "{e}");
}

#[test]
fn svg_text_cut_into_thousands_of_tspans_is_refused_before_layout() {
    // usvg's layout visits every character of a run once for each styled piece of it: 4,000
    // one-letter tspans in one run would cost 16 million visits (seconds); refused in one line.
    let dir = tmp();
    let body: String = (0..4000).map(|i| format!("<tspan fill=\"#{:02x}0000\">a</tspan>", i % 256)).collect();
    let p = write(
        dir.path(),
        "spans.svg",
        page(&format!("\n<text x=\"1\" y=\"10\" font-size=\"2\">{body}</text>")),
    );
    let e = one_line_error(&run(&["convert", p.to_str().unwrap(), "-o", "out.svg"], dir.path()), 1);
    assert!(e.contains("spans.svg:2") && e.contains("tspans"), "{e}");
    // The same letters as lines of their own (each tspan positioned) are fine.
    let body: String = (0..4000).map(|i| format!("<tspan x=\"1\" y=\"{}\">a</tspan>", i % 90 + 5)).collect();
    let p = write(dir.path(), "lines.svg", page(&format!("<text font-size=\"2\">{body}</text>")));
    let o = run(&["convert", p.to_str().unwrap(), "-o", "out.svg"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
}

// ---------------------------------------------------------------------------------------------
// SVG <text>.

fn read(svg: &str) -> (Vec<Vec<Point>>, Vec<String>) {
    read_with(svg, &SvgOptions::default())
}

fn read_with(svg: &str, opts: &SvgOptions) -> (Vec<Vec<Point>>, Vec<String>) {
    let (d, r) = read_svg(svg.as_bytes(), "t.svg", None, opts).unwrap();
    (d.paths().map(|p| p.points.clone()).collect(), r.warnings)
}

/// Read with the Hershey faces' own widths, where a test works the geometry out by hand (by
/// default text runs as wide as the installed font a browser would choose sets it, which
/// depends on the machine's fonts).
fn read_hershey(svg: &str) -> (Vec<Vec<Point>>, Vec<String>) {
    read_with(svg, &SvgOptions { text_widths: TextWidths::Hershey, ..SvgOptions::default() })
}

/// An SVG page 200 × 100 mm whose user unit is one millimetre.
fn page(body: &str) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" width=\"200mm\" height=\"100mm\" viewBox=\"0 0 200 100\">{body}</svg>"
    )
}

#[test]
fn svg_text_anchor_middle_lands_centred() {
    // font-size 30 → cap height 0.7 em = 21 mm: one font unit a millimetre, as above.
    let (strokes, warnings) =
        read_hershey(&page(r#"<text x="100" y="50" font-size="30" text-anchor="middle">HHH</text>"#));
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(strokes.len(), 9);
    let b = bounds(&strokes);
    let eps = 1e-4; // usvg's single-precision numbers
    assert!(close(b.min.x, 71.0, eps) && close(b.max.x, 129.0, eps), "{b:?}");
    assert!(close(b.max.y, 50.0, eps) && close(b.min.y, 29.0, eps), "{b:?}");
    // `end` ends the advance at x; `start` begins it there.
    let end =
        bounds(&read_hershey(&page(r#"<text x="100" y="50" font-size="30" text-anchor="end">HHH</text>"#)).0);
    assert!(close(end.max.x, 96.0, eps), "{end:?}");
    let start = bounds(&read_hershey(&page(r#"<text x="100" y="50" font-size="30">HHH</text>"#)).0);
    assert!(close(start.min.x, 104.0, eps), "{start:?}");
    // In the installed font's widths (the default) the H's cells are scaled alike: still centred.
    let (strokes, warnings) =
        read(&page(r#"<text x="100" y="50" font-size="30" text-anchor="middle">HHH</text>"#));
    assert!(warnings.is_empty(), "{warnings:?}");
    let b = bounds(&strokes);
    assert!(close(b.center().x, 100.0, eps) && close(b.max.y, 50.0, eps), "{b:?}");
}

#[test]
fn svg_text_through_the_binary_is_centred_too() {
    let dir = tmp();
    let p = write(
        dir.path(),
        "t.svg",
        page(r#"<text x="100" y="50" font-size="30" text-anchor="middle">HHH</text>"#),
    );
    let o = run(&["stats", p.to_str().unwrap(), "--json"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let b: Vec<f64> = v["bounds_mm"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    // As wide as the library sets it on this machine (58 mm in the Hershey widths; in the width
    // of the installed font a browser would choose where there is one).
    let lib =
        bounds(&read(&page(r#"<text x="100" y="50" font-size="30" text-anchor="middle">HHH</text>"#)).0);
    assert!(close((b[0] + b[2]) / 2.0, 100.0, 1e-3) && close(b[2] - b[0], lib.width(), 1e-3), "{b:?}");
}

#[test]
fn svg_text_keeps_transforms_tspans_spacing_and_uses() {
    let eps = 1e-3;
    // A transform on the text itself and on its group: the group's translate and the text's scale.
    let (s, _) = read_hershey(&page(
        r#"<g transform="translate(10 0)"><text transform="scale(2)" x="10" y="20" font-size="15">H</text></g>"#,
    ));
    let b = bounds(&s);
    // At scale 2 the cap height is 2 × 10.5 = 21 and the H's left stem 4 units into its cell.
    assert!(
        close(b.min.x, 10.0 + 2.0 * 10.0 + 4.0, eps)
            && close(b.max.y, 40.0, eps)
            && close(b.height(), 21.0, eps),
        "{b:?}"
    );
    // A tspan with its own position and size.
    let (s, _) = read_hershey(&page(
        r#"<text x="10" y="20" font-size="30">H<tspan x="100" y="80" font-size="15">H</tspan></text>"#,
    ));
    assert_eq!(s.len(), 6);
    let second = bounds(&s[3..]);
    assert!(
        close(second.min.x, 102.0, eps)
            && close(second.max.y, 80.0, eps)
            && close(second.height(), 10.5, eps)
    );
    // Letter spacing widens each advance by its amount: the second H 5 mm further right.
    let plain = bounds(&read_hershey(&page(r#"<text x="10" y="50" font-size="30">HH</text>"#)).0);
    let spaced =
        bounds(&read_hershey(&page(r#"<text x="10" y="50" font-size="30" letter-spacing="5">HH</text>"#)).0);
    assert!(close(spaced.width() - plain.width(), 5.0, eps), "{plain:?} {spaced:?}");
    // A `use` of a text in <defs>, moved by its x.
    let (s, _) = read_hershey(&page(
        r##"<defs><text id="t" x="10" y="50" font-size="30">H</text></defs><use xlink:href="#t" x="50"/>"##,
    ));
    let b = bounds(&s);
    assert!(close(b.min.x, 64.0, eps), "{b:?}");
    // Invisible text is not drawn.
    let (s, _) = read_hershey(&page(
        r#"<text x="10" y="50" font-size="30" fill="none">H</text><text visibility="hidden" x="1" y="9">H</text>"#,
    ));
    assert!(s.is_empty());
}

#[test]
fn svg_font_families_map_to_the_nearest_face() {
    let strokes_of = |family: &str, extra: &str| {
        read(&page(&format!(r#"<text x="10" y="50" font-size="30" font-family="{family}" {extra}>a</text>"#)))
            .0
    };
    let glyph = |name: &str| Face::by_name(name).unwrap().glyph('a').unwrap().strokes.len();
    assert_eq!(strokes_of("serif", "").len(), glyph("hershey-serif"));
    assert_eq!(strokes_of("Arial, sans-serif", "").len(), glyph("hershey-sans"));
    assert_eq!(strokes_of("cursive", "").len(), glyph("hershey-script"));
    assert_eq!(strokes_of("Times New Roman", "font-weight=\"bold\"").len(), glyph("hershey-serif-bold"));
    assert_eq!(strokes_of("hershey-gothic", "").len(), glyph("hershey-gothic"));
}

#[test]
fn svg_text_on_a_path_and_outline_mode() {
    let svg = page(
        r##"<path id="p" d="M 20 80 L 180 80" fill="none"/><text font-size="30"><textPath xlink:href="#p" startOffset="50%" text-anchor="middle">HHH</textPath></text>"##,
    );
    let (s, w) = read(&svg);
    assert!(w.is_empty(), "{w:?}");
    // The text-path text (the path itself has no paint and is not drawn) centred on the path's middle.
    let b = bounds(&s);
    assert!(close(b.center().x, 100.0, 1e-3) && close(b.max.y, 80.0, 1e-3), "{b:?}");
    // --text outline keeps usvg's outlines: drawn only where a system font is found, else warned.
    let opts = SvgOptions { text: TextMode::Outline, ..SvgOptions::default() };
    let (d, r) = read_svg(page("<text x=\"10\" y=\"50\">H</text>").as_bytes(), "o.svg", None, &opts).unwrap();
    assert!(d.path_count() > 0 || r.warnings.iter().any(|w| w.contains("no font found")));
}

/// An SVG page 1200 × 300 px whose user unit is the CSS pixel.
fn page_px(body: &str) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1200\" height=\"300\" viewBox=\"0 0 1200 300\">{body}</svg>"
    )
}

const MM_PER_PX: f64 = 25.4 / 96.0;

/// The advance width (px) of one text chunk as drawn: where its strokes start with
/// `text-anchor="start"` less where they start with `end` — the same strokes moved by the
/// chunk's width, whatever the glyphs' side bearings. `None` when nothing is drawn.
fn drawn_advance(attrs: &str, text: &str, opts: &SvgOptions) -> Option<f64> {
    let left = |anchor: &str| {
        let body = format!(r#"<text x="600" y="150" {attrs} text-anchor="{anchor}">{text}</text>"#);
        let (s, _) = read_with(&page_px(&body), opts);
        (!s.is_empty()).then(|| bounds(&s).min.x / MM_PER_PX)
    };
    Some(left("start")? - left("end")?)
}

fn outline() -> SvgOptions {
    SvgOptions { text: TextMode::Outline, ..SvgOptions::default() }
}

/// Issue #34: text set in single strokes keeps to the width the SVG's own font gives it — the
/// installed font a browser would choose, as usvg lays it out in `--text outline` (rustybuzz's
/// shaping: an independent reference) — not the Hershey face's own (11 % wider than DejaVu Serif
/// for the Times case). On a machine with no font the Hershey widths are kept.
#[test]
fn svg_stroke_text_runs_as_wide_as_the_font_a_browser_chooses() {
    let text = "Hardware Abstraction Layer";
    let hershey = SvgOptions { text_widths: TextWidths::Hershey, ..SvgOptions::default() };
    for attrs in [
        r#"font-family="Times, serif" font-size="24""#,
        r#"font-family="Arial, Helvetica, sans-serif" font-size="24""#,
        r#"font-family="Times, serif" font-size="24" font-weight="bold""#,
        r#"font-family="Courier New, monospace" font-size="20" font-style="italic""#,
        r#"font-size="30""#,
        r#"font-family="Verdana, sans-serif" font-size="24" word-spacing="6" letter-spacing="1.5""#,
    ] {
        let stroke = drawn_advance(attrs, text, &SvgOptions::default()).unwrap();
        let own = drawn_advance(attrs, text, &hershey).unwrap();
        match drawn_advance(attrs, text, &outline()) {
            Some(font) => {
                assert!(
                    (stroke - font).abs() <= 0.01 * font,
                    "{attrs}: strokes {stroke} px, the font {font} px"
                );
            }
            None => {
                // No font installed: nothing to measure, the faces' own widths.
                assert!(matched_font(&["serif"], 400, false).is_none(), "{attrs}: outline mode drew nothing");
                assert!((stroke - own).abs() < 1e-6, "{attrs}: {stroke} px, the Hershey widths {own} px");
            }
        }
    }
}

/// Issue #34: a table's cells (graphviz, laid out in Times) and a label cut into chunks by
/// `tspan` positions (Affinity Designer, in Arial), excerpts of the Rust documentation's figures
/// (tests/data/rust-docs). In the Hershey widths "capacity" ran into the next cell's "5"; set in
/// the width of the font a browser would choose, no chunk runs into the next further than that
/// font's own outlines do (on this machine, or none where a font metric-compatible with Times
/// and Arial, such as Liberation, is installed).
#[test]
fn svg_text_chunks_in_table_cells_no_longer_run_into_each_other() {
    let data =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rust-docs/table_text.svg"))
            .unwrap();
    let by_pen = |opts: &SvgOptions| -> Vec<(u32, Rect)> {
        let opts = SvgOptions { layers: penplot::input::LayerMode::Color, ..opts.clone() };
        let (d, _) = read_svg(&data, "table_text.svg", None, &opts).unwrap();
        d.layers
            .iter()
            .map(|l| {
                let mut r = Rect::EMPTY;
                l.paths.iter().flat_map(|p| p.points.iter()).for_each(|p| r.include(*p));
                (l.pen, r)
            })
            .collect()
    };
    // Chunks in a row, by pen (the polygons are pen 1, the chunks' colours 2–8 in order).
    let pairs =
        [(2, 3, "name | value"), (4, 5, "capacity | 5"), (6, 7, "Hardware | A"), (7, 8, "b | straction")];
    let overlaps = |layers: &[(u32, Rect)]| -> Vec<f64> {
        let find = |pen: u32| layers.iter().find(|(p, _)| *p == pen).map(|(_, r)| *r).unwrap();
        pairs.iter().map(|(a, b, _)| (find(*a).max.x - find(*b).min.x) / MM_PER_PX).collect()
    };
    let stroke = overlaps(&by_pen(&SvgOptions::default()));
    let outline_layers = by_pen(&outline());
    if outline_layers.iter().all(|(p, _)| *p == 1) {
        // No font installed: the Hershey widths, as before.
        assert!(matched_font(&["serif"], 400, false).is_none());
        let hershey = SvgOptions { text_widths: TextWidths::Hershey, ..SvgOptions::default() };
        assert_eq!(stroke, overlaps(&by_pen(&hershey)));
        return;
    }
    let font = overlaps(&outline_layers);
    for ((s, f), (_, _, what)) in stroke.iter().zip(&font).zip(&pairs) {
        // One pixel of slack: the strokes' glyphs are not the font's, their side bearings differ.
        assert!(
            *s <= f.max(0.0) + 1.0,
            "{what}: the strokes run {s:.1} px into the next chunk, the font's outlines {f:.1} px"
        );
    }
}

/// Bold reaches the bold faces however the SVG says it — an attribute, on the text or a parent
/// group, `style`, a CSS class, the `font` shorthand, a number — and a family that names a
/// Hershey face keeps the face's own widths (issue #34: neither figure of the report has bold
/// text at all; every form of it is drawn bold).
#[test]
fn bold_reaches_the_bold_faces_however_the_svg_says_it() {
    let strokes = |text: &str| {
        let body = format!(r#"<style>.b {{ font-weight: bold }}</style>{text}"#);
        read(&page(&body)).0.len()
    };
    let regular = strokes(r#"<text x="5" y="50" font-size="14" font-family="Times,serif">Hamburg</text>"#);
    let bold = strokes(
        r#"<text x="5" y="50" font-size="14" font-family="Times,serif" font-weight="bold">Hamburg</text>"#,
    );
    assert_ne!(regular, bold);
    for form in [
        r#"<g font-weight="bold"><text x="5" y="50" font-size="14" font-family="Times,serif">Hamburg</text></g>"#,
        r#"<text x="5" y="50" font-size="14" font-family="Times,serif" style="font-weight:bold">Hamburg</text>"#,
        r#"<text x="5" y="50" font-size="14" font-family="Times,serif" class="b">Hamburg</text>"#,
        r#"<text x="5" y="50" style="font: bold 14px Times, serif">Hamburg</text>"#,
        r#"<text x="5" y="50" font-size="14" font-family="Times,serif" font-weight="700">Hamburg</text>"#,
        r#"<text x="5" y="50" font-size="14" font-family="Times,serif"><tspan font-weight="bolder">Hamburg</tspan></text>"#,
    ] {
        assert_eq!(strokes(form), bold, "{form}");
    }
    let width = |opts: &SvgOptions| {
        bounds(
            &read_with(
                &page(r#"<text x="5" y="50" font-size="14" font-family="hershey-script">Hamburg</text>"#),
                opts,
            )
            .0,
        )
        .width()
    };
    let own = SvgOptions { text_widths: TextWidths::Hershey, ..SvgOptions::default() };
    assert_eq!(width(&SvgOptions::default()), width(&own));
}

/// The font chosen for SVG text (measured, and drawn by `--text outline`) is the one fontconfig
/// chooses: `fc-match`, the independent reference, for common families, generics and a family
/// no machine has, regular, bold and italic.
#[test]
#[ignore = "needs fc-match (apt-get install fontconfig); .ci/run installs it and runs the ignored tests"]
fn svg_font_choice_agrees_with_fc_match() {
    let fc =
        |pattern: &str| Command::new("fc-match").args(["-f", "%{family[0]}:%{style[0]}", pattern]).output();
    assert!(fc("serif").is_ok(), "this test needs fc-match (apt-get install fontconfig)");
    let families = [
        "Times",
        "Times New Roman",
        "Arial",
        "Helvetica",
        "Courier",
        "Courier New",
        "Georgia",
        "serif",
        "sans-serif",
        "monospace",
        "Some Unknown Font",
        "ArialMT,Times",
        "Some Unknown Font,serif",
        "Verdana,monospace",
    ];
    for family in families {
        for (weight, italic) in [(400, false), (700, false), (400, true), (700, true)] {
            let pattern = format!(
                "{family}{}{}",
                if weight >= 700 { ":bold" } else { "" },
                if italic { ":italic" } else { "" }
            );
            let o = fc(&pattern).unwrap();
            let out = String::from_utf8_lossy(&o.stdout).to_string();
            let (fc_family, fc_style) = out.split_once(':').unwrap_or(("", ""));
            let list: Vec<&str> = family.split(',').collect();
            let ours = matched_font(&list, weight, italic);
            let Some(ours) = ours else {
                assert!(fc_family.is_empty(), "{pattern}: fc-match chose {out}, penplot no font");
                continue;
            };
            assert_eq!(ours.family, fc_family, "{pattern}: fc-match chose {out}, penplot {ours:?}");
            let fc_bold =
                fc_style.contains("Bold") || fc_style.contains("Black") || fc_style.contains("Heavy");
            let fc_italic = fc_style.contains("Italic") || fc_style.contains("Oblique");
            assert_eq!(
                (ours.weight >= 600, ours.italic),
                (fc_bold, fc_italic),
                "{pattern}: fc-match chose {out}, penplot {ours:?}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The commands.

#[test]
fn text_command_writes_every_format() {
    let dir = tmp();
    for out in ["label.svg", "label.hpgl", "label.gcode", "label.png"] {
        let o = run(&["text", "Hello, plotter", "-o", out, "--font", "script", "--size", "8"], dir.path());
        assert!(o.status.success(), "{out}: {}", stderr(&o));
        assert!(std::fs::metadata(dir.path().join(out)).unwrap().len() > 100, "{out}");
    }
    let svg = std::fs::read_to_string(dir.path().join("label.svg")).unwrap();
    let b = bounds(&polylines(&svg));
    // The page is the ink and a 10 mm margin.
    assert!(close(b.min.x, 10.0, 1e-3) && close(b.min.y, 10.0, 1e-3), "{b:?}");
    // `-` writes SVG to standard output; the default face draws as many strokes as its glyphs.
    let o = run(&["text", "HH", "-o", "-", "--no-optimize"], dir.path());
    assert!(o.status.success());
    assert_eq!(polylines(&String::from_utf8_lossy(&o.stdout)).len(), 6);
}

#[test]
fn text_command_refuses_bad_flags_in_one_line() {
    let dir = tmp();
    let e = one_line_error(&run(&["text", "x", "-o", "o.svg", "--font", "comic"], dir.path()), 2);
    assert!(e.contains("unknown font `comic`") && e.contains("hershey-script"), "{e}");
    for size in ["0", "-1", "nan", "inf"] {
        one_line_error(&run(&["text", "x", "-o", "o.svg", "--size", size], dir.path()), 2);
    }
    one_line_error(&run(&["text", "x", "-o", "o.svg", "--slant", "89"], dir.path()), 2);
    one_line_error(&run(&["text", "x", "-o", "o.svg", "--align", "justify"], dir.path()), 2);
    assert!(!dir.path().join("o.svg").exists());
    // Negative angles and spacings are numbers, not flags.
    let o = run(
        &["text", "x", "-o", "n.svg", "--rotate", "-10", "--slant", "-5", "--letter-spacing", "-0.2"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Control characters are skipped with a warning.
    let o = run(&["text", "a\u{1}b", "-o", "o.svg"], dir.path());
    assert!(o.status.success() && stderr(&o).contains("U+0001"), "{}", stderr(&o));
}

#[test]
fn convert_text_flag() {
    let dir = tmp();
    let p = write(dir.path(), "t.svg", page(r#"<text x="10" y="50" font-size="30">H</text>"#));
    let o = run(&["convert", p.to_str().unwrap(), "-o", "a.svg", "--text", "stroke"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(polylines(&std::fs::read_to_string(dir.path().join("a.svg")).unwrap()).len(), 3);
    let o = run(&["convert", p.to_str().unwrap(), "-o", "b.svg", "--text", "outline"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    // native: a preview draws the plotter's font (no device needed), a G-code device refuses it.
    let o = run(&["convert", p.to_str().unwrap(), "-o", "c.svg", "--text", "native"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(polylines(&std::fs::read_to_string(dir.path().join("c.svg")).unwrap()).len(), 3);
    let e = one_line_error(
        &run(&["convert", p.to_str().unwrap(), "-o", "c.gcode", "--text", "native"], dir.path()),
        2,
    );
    assert!(e.contains("native") && e.contains("grbl-servo"), "{e}");
    let e = one_line_error(
        &run(&["convert", p.to_str().unwrap(), "-o", "d.svg", "--text", "bold"], dir.path()),
        2,
    );
    assert!(e.contains("stroke") && e.contains("native"), "{e}");
}

#[test]
fn fonts_command_lists_every_face() {
    let dir = tmp();
    let o = run(&["fonts"], dir.path());
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.lines().count(), penplot::text::faces().len());
    for name in [
        "hershey-sans",
        "hershey-roman",
        "hershey-roman-duplex",
        "hershey-script",
        "hershey-gothic",
        "hershey-greek",
        "hershey-symbol",
    ] {
        assert!(text.lines().any(|l| l.starts_with(name)), "{name}");
    }
    let o = run(&["fonts", "--json"], dir.path());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let list = v.as_array().unwrap();
    assert_eq!(list.len(), penplot::text::faces().len());
    assert_eq!(list[0]["name"], "hershey-sans");
    assert!(list.iter().all(|f| f["sample"].as_str().is_some_and(|s| !s.is_empty())));
    let o = run(&["fonts", "--sample", "sheet.svg"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
    assert!(polylines(&std::fs::read_to_string(dir.path().join("sheet.svg")).unwrap()).len() > 2000);
}

#[test]
fn help_lists_the_text_commands() {
    let o = Command::new(common::bin()).arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(help.contains("text") && help.contains("fonts"), "{help}");
    let o = Command::new(common::bin()).args(["text", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    for flag in ["--font", "--size", "--align", "--slant", "--letter-spacing", "--line-spacing"] {
        assert!(help.contains(flag), "{flag}");
    }
}

#[test]
fn layout_along_a_path_respects_its_offset() {
    let st = TextStyle::new(Face::default_face(), 21.0);
    let path = [Point::new(0.0, 0.0), Point::new(300.0, 0.0)];
    let t = layout_on_path("H", &path, Some(50.0), &st).unwrap();
    let b = bounds(&t.strokes.iter().map(|p| p.points.clone()).collect::<Vec<_>>());
    assert!(close(b.min.x, 54.0, 1e-9), "{b:?}");
}

/// `font-weight` and `font-style` choose among a family's faces whatever names the family: a
/// common font (`Times`, an alias of hershey-serif), a face's own name, or none (the default,
/// hershey-sans). Bold and italic serif are faces of their own (other strokes); sans italic is
/// the same strokes slanted.
#[test]
fn weight_and_style_choose_the_family_faces_whatever_names_it() {
    let count = |attrs: &str| -> (usize, usize) {
        let (s, _) = read(&page(&format!(r#"<text x="5" y="60" font-size="20" {attrs}>Hamburg</text>"#)));
        (s.len(), s.iter().map(|p| p.len()).sum())
    };
    for family in [r#"font-family="Times""#, r#"font-family="hershey-serif""#] {
        let regular = count(family);
        assert_ne!(count(&format!(r#"{family} font-weight="bold""#)), regular, "{family} bold");
        assert_ne!(count(&format!(r#"{family} font-style="italic""#)), regular, "{family} italic");
    }
    assert_ne!(count(r#"font-weight="bold""#), count(""), "the default family's bold");
    let slanted = |attrs: &str| {
        let (s, _) = read(&page(&format!(r#"<text x="5" y="60" font-size="20" {attrs}>H</text>"#)));
        // The left stem of the H: its top to the right of its foot when slanted.
        let stem = &s[0];
        stem[0].x - stem[stem.len() - 1].x
    };
    assert!(slanted("").abs() < 1e-6 && slanted(r#"font-style="italic""#).abs() > 0.5);
}

/// `font-family="Symbol"` is the Symbol font, Greek letters on Latin keys (`a` is α), not
/// Hershey's symbol face, whose short name is also `symbol`.
#[test]
fn the_symbol_font_sets_greek_on_latin_keys() {
    let (symbol, _) = read_hershey(&page(r#"<text x="10" y="50" font-family="Symbol">abg</text>"#));
    let (greek, _) =
        read_hershey(&page(r#"<text x="10" y="50" font-family="hershey-greek-symbol">abg</text>"#));
    assert!(!symbol.is_empty());
    assert_eq!(symbol, greek);
}

/// A font the SVG names that is not installed is said, with the font its text was measured in
/// (as a browser here would set it), once per file; a generic family or no family says nothing.
#[test]
fn a_named_font_that_is_not_installed_is_said_with_the_one_measured_instead() {
    let svg = page(
        r#"<text x="10" y="20" font-family="Nobody Has This Font, serif">one</text><text x="10" y="40" font-family="Nobody Has This Font, serif">two</text><text x="10" y="60" font-family="serif">three</text><text x="10" y="80">four</text>"#,
    );
    let (_, warnings) = read(&svg);
    let said: Vec<&String> = warnings.iter().filter(|w| w.contains("not installed")).collect();
    match penplot::input::svg::font_match::matched_font(&["Nobody Has This Font", "serif"], 400, false) {
        Some(f) => {
            assert_eq!(said.len(), 1, "{warnings:?}");
            assert!(said[0].contains(&format!("`Nobody Has This Font` in {}", f.family)), "{}", said[0]);
            assert!(!said[0].contains("`serif`"), "{}", said[0]);
        }
        // No font at all: the Hershey widths are kept, and there is nothing to say.
        None => assert!(said.is_empty(), "{warnings:?}"),
    }
}

/// `∞` (the Rust book's figures use it) is set in every Latin face: the face's 8 on its side,
/// wider than tall, about the middle of the small letters.
#[test]
fn infinity_is_the_faces_eight_on_its_side() {
    use penplot::text::{Coverage, Script};
    for f in penplot::text::faces().iter().filter(|f| f.script == Script::Latin) {
        assert_eq!(f.coverage('∞'), Coverage::Composed, "{}", f.name);
        let b = f.glyph('∞').unwrap().bounds();
        let eight = f.glyph('8').unwrap().bounds();
        assert!(b.width() > b.height(), "{}: {b:?}", f.name);
        assert!(close(b.width(), 0.9 * eight.height(), 1e-9), "{}: {b:?}", f.name);
        assert!(close(b.center().y, penplot::text::X_HEIGHT / 2.0, 1e-9), "{}: {b:?}", f.name);
    }
}

/// A font name of the kind SVG files use (`helvetica`, `Arial`) in a scene or `text --font` names
/// the single-stroke face SVG text in it is set in, first, rather than only the list of faces.
#[test]
fn a_familiar_font_name_is_answered_with_the_nearest_face() {
    let dir = tmp();
    write(
        dir.path(),
        "f.toml",
        "[page]\nsize = \"a4\"\n[[text]]\ntext = \"Hi\"\nfont = \"helvetica\"\nat = [50, 50]\n",
    );
    let e = one_line_error(&run(&["render", "f.toml", "-o", "f.svg"], dir.path()), 1);
    assert!(e.contains("f.toml:5") && e.contains("the nearest is `hershey-sans`"), "{e}");
    let e = one_line_error(&run(&["text", "x", "-o", "o.svg", "--font", "Times New Roman"], dir.path()), 2);
    assert!(e.contains("the nearest is `hershey-serif`"), "{e}");
}
