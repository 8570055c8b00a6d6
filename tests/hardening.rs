//! What a new user meets first, as the hardening issue found it: each test runs the real binary (or
//! the library where the class is a library rule) on inputs written here, and checks the behaviour
//! with an independent measure (plotter-unit ranges, circle geometry, exact counts, byte identity).

mod common;

use common::{run, write};

use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("stats --json prints JSON")
}

/// An SVG page of `w` × `h` mm with a rectangle on its border.
fn page_rect_svg(w: f64, h: f64) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}mm\" height=\"{h}mm\" viewBox=\"0 0 {w} {h}\"><rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"none\" stroke=\"black\"/></svg>"
    )
}

#[test]
fn fit_without_a_device_fits_the_default_plotters_paper() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // A drawing twice the size of A4: fitted onto the 7475A's A4 paper, nothing may be clipped.
    write(d, "big.svg", page_rect_svg(594.0, 420.0));
    let o = run(&["convert", "big.svg", "--fit", "-o", "out.hpgl"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("clipped"), "{}", stderr(&o));
    let plot = penplot::input::parse_hpgl(&std::fs::read(d.join("out.hpgl")).unwrap());
    // The 7475A's A4 hard-clip range (DESIGN §6): x 0–11040, y 0–7721.
    let pts: Vec<_> = plot.strokes.iter().flat_map(|(_, s)| s.iter().copied()).collect();
    assert_eq!(plot.strokes.len(), 1, "the rectangle is one stroke");
    assert!(pts.iter().all(|p| (0.0..=11040.0).contains(&p.x) && (0.0..=7721.0).contains(&p.y)));
    // Fitted within the 10 mm margin of the plottable area: about 400 units from its short edges.
    let (ymin, ymax) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    let margin_units = 10.0 / penplot::profile::Profile::find("hp7475a").unwrap().unit_mm;
    assert!((ymin - margin_units).abs() < 2.0 && (7721.0 - ymax - margin_units).abs() < 2.0, "{ymin} {ymax}");
    // And for G-code, the default G-code device's paper.
    let o = run(&["convert", "big.svg", "--fit", "-o", "out.gcode"], d);
    assert!(o.status.success() && !stderr(&o).contains("clipped"), "{}", stderr(&o));
}

#[test]
fn tolerance_on_the_command_line_holds_for_wireframes() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // A cylinder seen from the top: its parallels are circles of radius 50 mm about (100, 100).
    write(
        d,
        "lathe.toml",
        "[page]\nsize = \"a4\"\n[[wireframe]]\nmodel = \"lathe\"\nparams = { profile = [[10, 0], [10, 10]] }\nprojection = \"top\"\nat = [100, 100]\nsize = 100\n",
    );
    let mut counts = Vec::new();
    for tol in [0.002, 0.05, 1.0] {
        let o = run(&["preview", "lathe.toml", "--tolerance", &tol.to_string(), "-o", "-"], d);
        assert!(o.status.success(), "{}", stderr(&o));
        let svg = String::from_utf8(o.stdout).unwrap();
        let (mut worst, mut chords) = (0.0f64, 0usize);
        for pl in svg.split("points=\"").skip(1) {
            let pts: Vec<(f64, f64)> = pl
                .split('"')
                .next()
                .unwrap()
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect();
            for w in pts.windows(2) {
                let r = |p: (f64, f64)| ((p.0 - 100.0).powi(2) + (p.1 - 100.0).powi(2)).sqrt();
                if (r(w[0]) - 50.0).abs() < 1e-3 && (r(w[1]) - 50.0).abs() < 1e-3 {
                    // The chord's sagitta: how far the circle lies from it.
                    let mid = ((w[0].0 + w[1].0) / 2.0, (w[0].1 + w[1].1) / 2.0);
                    worst = worst.max(50.0 - r(mid));
                    chords += 1;
                }
            }
        }
        assert!(chords > 0);
        assert!(worst <= tol + 1e-3, "tolerance {tol}: a chord deviates {worst} mm");
        counts.push(chords);
    }
    assert!(counts[0] > counts[1] && counts[1] > counts[2], "{counts:?}");
    // `stats` takes it too, with the same effect.
    let fine = json(&run(&["stats", "lathe.toml", "--tolerance", "0.002", "--json", "--no-optimize"], d));
    let coarse = json(&run(&["stats", "lathe.toml", "--tolerance", "1", "--json", "--no-optimize"], d));
    assert!(fine["segments"].as_u64() > coarse["segments"].as_u64());
}

#[test]
#[ignore = "needs system fonts in /usr/share/fonts (apt-get install fonts-dejavu-core); .ci/run runs it"]
fn svg_text_in_generic_families_is_drawn() {
    assert!(
        Path::new("/usr/share/fonts").exists(),
        "this test needs fonts in /usr/share/fonts (apt-get install fonts-dejavu-core)"
    );
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    for (name, family) in
        [("sans", " font-family=\"sans-serif\""), ("serif", " font-family=\"serif\""), ("none", "")]
    {
        write(
            d,
            &format!("{name}.svg"),
            format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100mm\" height=\"50mm\" viewBox=\"0 0 100 50\"><text x=\"10\" y=\"30\"{family} font-size=\"10\">Hi</text></svg>"),
        );
        let o = run(&["stats", &format!("{name}.svg"), "--json"], d);
        let v = json(&o);
        assert!(v["paths"].as_u64().unwrap() >= 3, "{name}: {v}");
        assert!(!stderr(&o).contains("not drawn"), "{name}: {}", stderr(&o));
    }
}

#[test]
fn batch_conversion_names_files_and_never_overwrites_an_input() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "a.svg", page_rect_svg(100.0, 100.0));
    // A drawing the default plotter's paper cannot hold: refused, naming its file, while the batch
    // goes on; cut when asked, with a warning that names its file.
    write(d, "b.svg", page_rect_svg(600.0, 600.0));
    let o = run(&["convert", "a.svg", "b.svg", "-o", "out/"], d);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.lines().any(|l| l.contains("b.svg") && l.contains("--fit")), "{err}");
    assert!(!err.lines().any(|l| l.contains("a.svg") && l.contains("error")), "{err}");
    assert!(d.join("out/a.hpgl").exists() && !d.join("out/b.hpgl").exists(), "{err}");
    let o = run(&["convert", "a.svg", "b.svg", "-o", "out2/", "--clip"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let warnings: Vec<&str> = err.lines().filter(|l| l.contains("warning")).collect();
    assert!(!warnings.is_empty(), "{err}");
    assert!(warnings.iter().all(|w| w.contains("b.svg")), "{err}");
    // Several inputs and one output file: a usage error, and no directory made.
    let o = run(&["convert", "a.svg", "b.svg", "-o", "one.hpgl"], d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!d.join("one.hpgl").exists());
    // An output that is an input: refused, the input untouched.
    let before = std::fs::read(d.join("a.svg")).unwrap();
    let o = run(&["convert", "a.svg", "-o", "a.svg"], d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o2 = run(&["convert", "a.svg", "-o", "./a.svg", "--format", "svg"], d);
    assert_eq!(o2.status.code(), Some(2), "{}", stderr(&o2));
    assert_eq!(std::fs::read(d.join("a.svg")).unwrap(), before);
    // An error is printed once.
    write(d, "broken.svg", "<svg");
    let o = run(&["convert", "broken.svg", "-o", "x.hpgl"], d);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
}

#[test]
fn a_pen_the_device_lacks_never_reaches_it() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let scene = |pen: u32, hidden: &str| {
        format!(
            "[page]\nsize = \"a4\"\nlandscape = true\n[[curve]]\ntype = \"circle\"\ncenter = [50, 50]\nradius = 10\npen = {pen}\n[[wireframe]]\nmodel = \"cube\"\nhidden = \"{hidden}\"\nsize = 40\npen = {pen}\n"
        )
    };
    write(d, "p6.toml", scene(6, "remove"));
    write(d, "p7.toml", scene(7, "remove"));
    write(d, "p6dashed.toml", scene(6, "dashed"));
    let o = run(&["render", "p6.toml", "-o", "p6.hpgl"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8(std::fs::read(d.join("p6.hpgl")).unwrap()).unwrap().contains("SP6;"));
    for bad in ["p7", "p6dashed"] {
        let o = run(&["render", &format!("{bad}.toml"), "-o", &format!("{bad}.hpgl")], d);
        assert_eq!(o.status.code(), Some(1), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("pen 7") && stderr(&o).contains("1–6"), "{}", stderr(&o));
        assert!(!d.join(format!("{bad}.hpgl")).exists());
    }
}

#[test]
fn stats_of_plotter_files_keep_the_drawings_position() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "near.hpgl", "IN;SP1;PU0,0;PD1000,0,1000,1000,0,1000,0,0;PU;");
    write(d, "far.hpgl", "IN;SP1;PU4000,0;PD5000,0,5000,1000,4000,1000,4000,0;PU;");
    let near = json(&run(&["stats", "near.hpgl", "--json"], d));
    let far = json(&run(&["stats", "far.hpgl", "--json"], d));
    let unit = penplot::profile::Profile::find("hp7475a").unwrap().unit_mm;
    let dx = far["bounds_mm"][0].as_f64().unwrap() - near["bounds_mm"][0].as_f64().unwrap();
    assert!((dx - 4000.0 * unit).abs() < 1e-6, "{dx}");
    write(d, "near.gcode", "G21\nG90\nG0 X0 Y0\nM3\nG1 X10 Y0\nG1 X10 Y10\nM5\n");
    write(d, "far.gcode", "G21\nG90\nG0 X100 Y50\nM3\nG1 X110 Y50\nG1 X110 Y60\nM5\n");
    let near = json(&run(&["stats", "near.gcode", "--json"], d));
    let far = json(&run(&["stats", "far.gcode", "--json"], d));
    let dx = far["bounds_mm"][0].as_f64().unwrap() - near["bounds_mm"][0].as_f64().unwrap();
    let dy = far["bounds_mm"][1].as_f64().unwrap() - near["bounds_mm"][1].as_f64().unwrap();
    // Machine y up, page y down: 50 mm higher on the machine is 50 mm further up the page.
    assert!((dx - 100.0).abs() < 1e-9 && (dy + 50.0).abs() < 1e-9, "{dx} {dy}");
}

#[test]
fn no_optimize_keeps_file_order_across_kinds_and_svg_items_are_placed() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "art.svg", page_rect_svg(100.0, 50.0));
    write(
        d,
        "order.toml",
        "[page]\nsize = \"a4\"\n\
         [[fractal]]\ntype = \"koch\"\ndepth = 1\nat = [30, 30]\nsize = 20\n\
         [[curve]]\ntype = \"polyline\"\npoints = [[100, 10], [110, 10]]\n\
         [[svg]]\nfile = \"art.svg\"\nat = [100, 200]\nsize = 50\n\
         [[curve]]\ntype = \"polyline\"\npoints = [[150, 10], [160, 10]]\n",
    );
    let o = run(&["render", "order.toml", "--no-optimize", "-o", "-"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = String::from_utf8(o.stdout).unwrap();
    let first_x: Vec<f64> =
        svg.split("points=\"").skip(1).map(|p| p.split(',').next().unwrap().parse().unwrap()).collect();
    // File order: the fractal (x from 20), the first line (100), the SVG's rectangle (75, its
    // page 100 mm wide scaled to 50 about x = 100), the last line (150).
    assert_eq!(first_x.len(), 4, "{svg}");
    assert!((first_x[0] - 20.0).abs() < 1e-6 && first_x[1] == 100.0 && first_x[3] == 150.0, "{first_x:?}");
    assert!((first_x[2] - 75.0).abs() < 1e-6, "{first_x:?}");
    let s = json(&run(&["stats", "order.toml", "--json"], d));
    // The rectangle: 100 × 50 mm scaled by ½ → 150 mm of perimeter; the two lines 20; the Koch
    // curve of depth 1 over 20 mm: 4/3 · 20.
    let expect = 150.0 + 20.0 + 20.0 * 4.0 / 3.0;
    // usvg computes in single precision.
    assert!((s["pen_down_mm"].as_f64().unwrap() - expect).abs() < 1e-4, "{s}");
}

#[test]
fn standard_output_and_missing_extensions() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "a.svg", page_rect_svg(100.0, 100.0));
    for cmd in ["preview", "convert"] {
        let o = run(&[cmd, "a.svg", "-o", "-"], d);
        assert!(o.status.success(), "{cmd}: {}", stderr(&o));
        assert!(o.stdout.starts_with(b"<?xml"), "{cmd}");
    }
    let o = run(&["convert", "a.svg", "-o", "noext"], d);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no extension"), "{}", stderr(&o));
}

#[test]
fn dedupe_draws_nearly_horizontal_overlaps_once() {
    use penplot::geom::{Point, Polyline};
    // The same 100 mm line four times, drawn both ways, with slopes of ±1e-12 (θ near 0 and π).
    let lines = vec![
        Polyline::new(vec![Point::new(0.0, 0.0), Point::new(100.0, 1e-10)]),
        Polyline::new(vec![Point::new(100.0, 0.0), Point::new(0.0, 1e-10)]),
        Polyline::new(vec![Point::new(0.0, 1e-10), Point::new(100.0, 0.0)]),
        Polyline::new(vec![Point::new(100.0, 1e-10), Point::new(0.0, 0.0)]),
    ];
    let out = penplot::ops::dedupe::dedupe(&lines, 0.01);
    let total: f64 = out.iter().map(Polyline::length).sum();
    assert_eq!(out.len(), 1, "{out:?}");
    assert!((total - 100.0).abs() < 1e-6, "{total}");
    // And lines at every angle, each drawn twice in opposite directions, come out once each.
    let mut many = Vec::new();
    for k in 0..360 {
        let a = (k as f64).to_radians();
        let (p, q) = (
            Point::new(500.0, 500.0) + Point::new(a.cos(), a.sin()) * 100.0,
            Point::new(500.0, 500.0) + Point::new(a.cos(), a.sin()) * 200.0,
        );
        many.push(Polyline::new(vec![p, q]));
        many.push(Polyline::new(vec![q, p]));
    }
    let out = penplot::ops::dedupe::dedupe(&many, 0.01);
    let total: f64 = out.iter().map(Polyline::length).sum();
    assert!((total - 360.0 * 100.0).abs() < 1e-6, "{total}");
}

#[test]
fn the_examples_fit_the_default_plotter_and_help_tells_the_inputs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    for ex in ["demo", "wireframes", "text"] {
        let out = tmp.path().join(format!("{ex}.hpgl"));
        let o = run(&["render", &format!("examples/{ex}.toml"), "-o", out.to_str().unwrap()], root);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).is_empty(), "{ex}: {}", stderr(&o));
    }
    for cmd in ["preview", "stats", "convert", "plot"] {
        let o = run(&[cmd, "--help"], root);
        let help = String::from_utf8(o.stdout).unwrap();
        assert!(help.contains("SVG") && help.contains("G-code") && help.contains("HP-GL"), "{cmd}: {help}");
    }
}

#[test]
fn scene_files_stay_in_the_scenes_folder_unless_allowed() {
    let tmp = tempfile::tempdir().unwrap();
    let (outer, inner) = (tmp.path(), tmp.path().join("scene"));
    std::fs::create_dir(&inner).unwrap();
    write(outer, "art.svg", page_rect_svg(10.0, 10.0));
    write(&inner, "s.toml", "[page]\nsize = \"a4\"\n[[svg]]\nfile = \"../art.svg\"\n");
    let o = run(&["stats", "s.toml", "--json"], &inner);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("outside the scene's folder"), "{}", stderr(&o));
    let v = json(&run(&["stats", "s.toml", "--json", "--allow-outside-files"], &inner));
    // usvg computes in single precision.
    assert!((v["pen_down_mm"].as_f64().unwrap() - 40.0).abs() < 1e-4, "{v}");
    // A misspelt path says which file it looked for and what to check.
    write(&inner, "typo.toml", "[page]\nsize = \"a4\"\n[[wireframe]]\nmodel = \"modles/teapot.obj\"\n");
    let o = run(&["stats", "typo.toml"], &inner);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("modles/teapot.obj") && e.contains("check the path") && e.contains("`model`"), "{e}");
}

#[test]
fn time_left_uses_the_link_on_a_simulator_and_the_pace_once_known() {
    use penplot::ops::eta::TimeLeft;
    // 9,600 baud carries 960 bytes a second: 18 KiB take 19.2 s whatever the motion model says.
    let t = TimeLeft {
        motion_s: 94.0,
        total_bytes: 18_432,
        byte_rate: 960.0,
        link_only: true,
        start_bytes: 0,
        buffered: 896,
        motion_by_byte: Vec::new(),
    };
    assert!((t.left(0, 0.0) - 19.2).abs() < 1e-9);
    // 2 KiB sent, of which 896 bytes still wait in the plotter's buffer: 17,280 bytes to draw.
    assert!((t.left(2_048, 1.2) - 18.0).abs() < 1e-9);
    // A real plotter: the larger of motion and link.
    let t = TimeLeft { link_only: false, buffered: 0, ..t };
    assert!((t.left(0, 0.0) - 94.0).abs() < 1e-9);
    // Half-way after 30 s: the observed pace says 30 s more, whatever the prior said.
    assert!((t.left(9_216, 30.0) - 30.0).abs() < 1e-9);
}

#[test]
fn time_left_adds_the_line_bound_and_the_pen_bound_parts_of_a_plot() {
    use penplot::ops::eta::TimeLeft;
    // 500 bytes of moves too short to time (5 s at 100 bytes a second), then 500 bytes carrying
    // one 10 s stroke: the stroke cannot start before its bytes are in, at 10 s, so the plot
    // takes 20 s — not the 10 s of the larger of the line's 10 s and the pen's 10 s.
    let t = TimeLeft {
        motion_s: 10.0,
        total_bytes: 1000,
        byte_rate: 100.0,
        link_only: false,
        start_bytes: 0,
        buffered: 200,
        motion_by_byte: vec![(500, 0.0), (1000, 10.0)],
    };
    assert!((t.left_plotted(0, Some(0), 0.0) - 20.0).abs() < 1e-9);
    // Everything sent and the short moves drawn: the stroke alone is left.
    assert!((t.left_plotted(1000, Some(600), 0.0) - 10.0).abs() < 1e-9);
    // Sent, but the plotter says it has taken only the first 500 bytes: still the whole stroke.
    assert!((t.left_plotted(1000, Some(500), 0.0) - 10.0).abs() < 1e-9);
    // 600 sent, 500 drawn: 400 bytes more take 4 s, then the stroke its 10 s.
    assert!((t.left_plotted(600, Some(500), 5.0) - 14.0).abs() < 1e-9);
    // A pen-bound job on a device twice as slow as its profile: half its motion done in 20 s
    // where 10 s were expected. Past 15 % (the model's own error) the pace is trusted, fully by
    // half of the way: the 10 s left become 10 × (1 + 0.85).
    let t = TimeLeft {
        motion_s: 20.0,
        total_bytes: 200,
        byte_rate: 1e9,
        link_only: false,
        start_bytes: 0,
        buffered: 1000,
        motion_by_byte: vec![(100, 10.0), (200, 20.0)],
    };
    assert!((t.left_plotted(200, Some(101), 0.0) - 10.0).abs() < 1e-6);
    assert!((t.left_plotted(200, Some(101), 20.0) - 18.5).abs() < 1e-6);
    // At 11 s (10 % slow) it stays the model's 10 s.
    assert!((t.left_plotted(200, Some(101), 11.0) - 10.0).abs() < 1e-6);
}

#[test]
fn plot_fits_onto_the_devices_paper_when_asked() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(d, "big.svg", page_rect_svg(594.0, 420.0));
    let o = run(
        &["plot", "big.svg", "--device", "hp7475a", "--fit", "--simulate", "sheet.svg", "--speed", "50"],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("clipped"), "{}", stderr(&o));
    // What the simulated plotter received: one closed stroke inside the A4 hard-clip range.
    let sheet = penplot::input::parse_hpgl(&std::fs::read(d.join("sheet.svg.sheet")).unwrap());
    assert_eq!(sheet.strokes.len(), 1);
    assert!(sheet.strokes[0]
        .1
        .iter()
        .all(|p| (0.0..=11040.0).contains(&p.x) && (0.0..=7721.0).contains(&p.y)));
}

/// draw.io writes formatted labels as HTML in a `foreignObject`, with a fallback text beside it in
/// a `<switch>`: the HTML is not drawn, the fallback is, and the user is told so.
#[test]
fn a_foreign_object_label_is_reported_not_silently_replaced() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="50mm" viewBox="0 0 100 50">
<rect x="5" y="5" width="90" height="40" fill="none" stroke="black"/>
<switch><foreignObject x="10" y="10" width="80" height="30" requiredFeatures="http://www.w3.org/TR/SVG11/feature#Extensibility"><div xmlns="http://www.w3.org/1999/xhtml"><font style="font-size: 12px">Hello</font></div></foreignObject>
<text x="50" y="30" text-anchor="middle" font-size="6">[Not supported by viewer]</text></switch></svg>"#;
    write(d, "drawio.svg", svg);
    let o = run(&["stats", "drawio.svg", "--json"], d);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    let w: Vec<&str> = err.lines().filter(|l| l.contains("foreignObject")).collect();
    assert_eq!(w.len(), 1, "{err}");
    assert!(w[0].contains("drawio.svg: 1 foreignObject element(s)") && w[0].contains("fallback"), "{err}");
    // A plain SVG says nothing of the kind.
    write(d, "plain.svg", page_rect_svg(100.0, 50.0));
    let o = run(&["stats", "plain.svg", "--json"], d);
    assert!(!stderr(&o).contains("foreignObject"), "{}", stderr(&o));
}

/// What shows nothing on white paper draws nothing: graphviz's background polygon (white fill,
/// `stroke="transparent"`) and an invisible stroke are not drawn as frames; a white shape with a
/// black stroke and a coloured fill are.
#[test]
fn a_white_or_transparent_shape_without_a_visible_stroke_is_not_drawn() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write(
        d,
        "bg.svg",
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100"><polygon fill="white" stroke="transparent" points="0,0 100,0 100,100 0,100"/><rect x="10" y="10" width="20" height="20" fill="white" stroke="black"/><rect x="40" y="10" width="20" height="20" fill="#ff0000"/><rect x="70" y="10" width="20" height="20" fill="none" stroke="black" stroke-opacity="0"/><rect x="10" y="40" width="20" height="20" fill="black" fill-opacity="0"/></svg>"##,
    );
    let v = json(&run(&["stats", "bg.svg", "--json"], d));
    assert_eq!(v["paths"], 2, "{v}");
    assert!((v["pen_down_mm"].as_f64().unwrap() - 160.0).abs() < 1e-3, "{v}");
}
