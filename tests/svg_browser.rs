//! SVG as a browser draws it (issue #18): clip paths, nested viewports, `use` of a `symbol`,
//! `clip-rule`, nested clips, masks, dashes and occlusion by fills — every length worked out by
//! hand from the inline SVG — a matplotlib-like figure, bad input, the `[[svg]]` keys and the flags,
//! and a property test of the region primitive. Hermetic: no file outside the test.
//!
//! Every SVG here is 100 × 100 mm with `viewBox="0 0 100 100"`, so one user unit is one millimetre.

use penplot::geom::{Drawing, Point, Polyline};
use penplot::input::{read_svg, DashMode, LayerMode, SvgOptions};
use penplot::ops::hatch::FillRule;
use penplot::ops::region::{clip_to_region, Keep, Region, Side};
use proptest::prelude::*;
use std::f64::consts::PI;

fn page(body: &str) -> String {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="100mm" height="100mm" viewBox="0 0 100 100">{body}</svg>"#
    )
}

fn opts() -> SvgOptions {
    SvgOptions { tolerance: 1e-4, ..SvgOptions::default() }
}

fn read_with(body: &str, o: &SvgOptions) -> (Drawing, Vec<String>) {
    let (d, r) = read_svg(page(body).as_bytes(), "test.svg", None, o).expect("the SVG reads");
    (d, r.warnings)
}

fn read(body: &str) -> Drawing {
    read_with(body, &opts()).0
}

fn strokes(d: &Drawing) -> Vec<&Polyline> {
    d.paths().collect()
}

fn total(d: &Drawing) -> f64 {
    d.paths().map(|p| p.length()).sum()
}

/// `a` is `b` within `tol`, and the single-precision rounding usvg's geometry carries (a relative
/// 2·10⁻⁷: its transforms and coordinates are `f32`).
fn near(a: f64, b: f64, tol: f64) {
    let tol = tol + 2e-7 * b.abs();
    assert!((a - b).abs() <= tol, "{a} is not within {tol} of {b}");
}

// ---------------------------------------------------------------- clipping

#[test]
fn a_circle_clipped_by_a_rectangle_keeps_its_arc() {
    // Circle centre (50, 50), radius 20; clip x ≥ 40 and y ≤ 60. On the circle x = 50 + 20 cos φ,
    // y = 50 + 20 sin φ: x ≥ 40 is cos φ ≥ −1/2, φ ∈ [−120°, 120°]; y ≤ 60 is sin φ ≤ 1/2, which
    // removes (30°, 150°). Left: φ ∈ [−120°, 30°], 150° of arc, 20 · 5π/6 mm, in one piece (it
    // crosses the circle's start at φ = 0, which is joined). usvg draws a circle as four cubic
    // Béziers, 0.027 % of the radius off the circle at most, so lengths hold to about 10⁻⁴.
    let d = read(
        r#"<clipPath id="c"><rect x="40" y="0" width="60" height="60"/></clipPath>
           <circle cx="50" cy="50" r="20" fill="none" stroke="black" clip-path="url(#c)"/>"#,
    );
    let s = strokes(&d);
    assert_eq!(s.len(), 1);
    near(s[0].length(), 20.0 * 5.0 * PI / 6.0, 0.01);
    // Its ends are where the circle meets the clip's edges: (40, 50 − 20 sin 60°) and (50 + 20 cos 30°, 60).
    let ends = [s[0].points[0], *s[0].points.last().unwrap()];
    let want =
        [Point::new(40.0, 50.0 - 20.0 * (PI / 3.0).sin()), Point::new(50.0 + 20.0 * (PI / 6.0).cos(), 60.0)];
    for w in want {
        assert!(ends.iter().any(|e| e.distance(w) < 0.01), "{w} is not an end of {ends:?}");
    }
}

#[test]
fn a_nested_svg_cuts_a_line_at_its_viewport() {
    // The nested viewport is x, y ∈ [20, 60]; the line, in its coordinates (origin at 20, 20),
    // runs along y = 20 from x = −50 to 150, so on the page from x = −30 to 170 at y = 40: 40 mm
    // of it lies in the viewport.
    let d = read(
        r#"<svg x="20" y="20" width="40" height="40"><line x1="-50" y1="20" x2="150" y2="20" stroke="black"/></svg>"#,
    );
    let s = strokes(&d);
    assert_eq!(s.len(), 1);
    assert_eq!(s[0].points.len(), 2);
    near(s[0].points[0].x, 20.0, 1e-9);
    near(s[0].points[1].x, 60.0, 1e-9);
    near(s[0].points[0].y, 40.0, 1e-9);
    // overflow="visible" keeps all of it that is on the page (0 to 100, and the page clip's slack
    // of 0.1 µm a side).
    let d = read(
        r#"<svg x="20" y="20" width="40" height="40" overflow="visible"><line x1="-50" y1="20" x2="150" y2="20" stroke="black"/></svg>"#,
    );
    near(total(&d), 100.0, 1e-3);
}

#[test]
fn a_use_of_a_symbol_with_a_viewbox_is_clipped_to_it() {
    // The symbol's viewBox 0 0 10 10 shown at (10, 10), 20 × 20: scale 2. Its line y = 5 from
    // x = −5 to 15 lands at y = 20 from x = 0 to 40, and the viewport keeps x ∈ [10, 30].
    let d = read(
        r##"<symbol id="s" viewBox="0 0 10 10"><line x1="-5" y1="5" x2="15" y2="5" stroke="black"/></symbol>
           <use xlink:href="#s" x="10" y="10" width="20" height="20"/>"##,
    );
    let s = strokes(&d);
    assert_eq!(s.len(), 1);
    near(s[0].points[0].x.min(s[0].points[1].x), 10.0, 1e-9);
    near(s[0].points[0].x.max(s[0].points[1].x), 30.0, 1e-9);
    near(s[0].points[0].y, 20.0, 1e-9);
}

#[test]
fn clip_rule_evenodd_leaves_the_hole_open() {
    // Two squares, 10–90 and 30–70, wound the same way; a line at y = 50 across the page.
    let clip = |rule: &str| {
        format!(
            r#"<clipPath id="c"><path clip-rule="{rule}" d="M10 10 H90 V90 H10 Z M30 30 H70 V70 H30 Z"/></clipPath>
               <line x1="0" y1="50" x2="100" y2="50" stroke="black" clip-path="url(#c)"/>"#
        )
    };
    let d = read(&clip("evenodd"));
    let s = strokes(&d);
    assert_eq!(s.len(), 2); // 10–30 and 70–90
    for p in s {
        near(p.length(), 20.0, 1e-9);
    }
    let d = read(&clip("nonzero"));
    assert_eq!(d.path_count(), 1);
    near(total(&d), 80.0, 1e-9);
}

#[test]
fn nested_clips_are_intersected() {
    // A group clipped to x ≤ 60 inside a group clipped to x ≥ 40: 40–60 of the line is left.
    let d = read(
        r#"<clipPath id="a"><rect x="0" y="0" width="60" height="100"/></clipPath>
           <clipPath id="b"><rect x="40" y="0" width="60" height="100"/></clipPath>
           <g clip-path="url(#b)"><g clip-path="url(#a)"><line x1="0" y1="50" x2="100" y2="50" stroke="black"/></g></g>"#,
    );
    near(total(&d), 20.0, 1e-9);
    // The same through a clip path's own clip-path, and through a clipped child of a clip path.
    let d = read(
        r#"<clipPath id="b"><rect x="40" y="0" width="60" height="100"/></clipPath>
           <clipPath id="a" clip-path="url(#b)"><rect x="0" y="0" width="60" height="100"/></clipPath>
           <line x1="0" y1="50" x2="100" y2="50" stroke="black" clip-path="url(#a)"/>"#,
    );
    near(total(&d), 20.0, 1e-9);
    let d = read(
        r#"<clipPath id="b"><rect x="40" y="0" width="60" height="100"/></clipPath>
           <clipPath id="a"><rect x="0" y="0" width="60" height="100" clip-path="url(#b)"/><rect x="80" y="0" width="10" height="100"/></clipPath>
           <line x1="0" y1="50" x2="100" y2="50" stroke="black" clip-path="url(#a)"/>"#,
    );
    // 40–60 from the clipped child, and 80–90 from the other.
    near(total(&d), 30.0, 1e-9);
}

#[test]
fn clip_path_units_object_bounding_box() {
    // The clip rectangle 0.25–0.75 of the path's bounding box (20–80 × 40–60) is 35–65 × 45–55:
    // of the path only its horizontal run at y = 50 passes through it, 35–65.
    let d = read(
        r#"<clipPath id="c" clipPathUnits="objectBoundingBox"><rect x="0.25" y="0.25" width="0.5" height="0.5"/></clipPath>
           <path d="M20 40 L20 50 L80 50 L80 60" fill="none" stroke="black" clip-path="url(#c)"/>"#,
    );
    near(total(&d), 30.0, 1e-9);
}

#[test]
fn a_stroke_along_the_clip_edge_is_kept() {
    // A frame drawn exactly on the nested viewport's border: the browser shows half its width,
    // a plotter draws it whole.
    let d = read(
        r#"<svg x="10" y="10" width="50" height="50"><rect x="0" y="0" width="50" height="50" fill="none" stroke="black"/></svg>"#,
    );
    near(total(&d), 200.0, 1e-6);
}

#[test]
fn a_mask_clips_by_the_area_it_lets_through() {
    // A white square 20–60 with a black square 30–50 over it: the mask lets 20–30 and 50–60 through
    // on the line at y = 40.
    let (d, w) = read_with(
        r#"<mask id="m" maskUnits="userSpaceOnUse" x="0" y="0" width="100" height="100">
             <rect x="20" y="20" width="40" height="40" fill="white"/>
             <rect x="30" y="30" width="20" height="20" fill="black"/>
           </mask>
           <line x1="0" y1="40" x2="100" y2="40" stroke="black" mask="url(#m)"/>"#,
        &opts(),
    );
    near(total(&d), 20.0, 1e-9);
    assert!(w.is_empty(), "{w:?}");
    // A gradient in the mask is followed only by its area, and said once.
    let (_, w) = read_with(
        r#"<linearGradient id="g"><stop offset="0" stop-color="white"/><stop offset="1" stop-color="black"/></linearGradient>
           <mask id="m" maskUnits="userSpaceOnUse"><rect x="0" y="0" width="100" height="100" fill="url(#g)"/></mask>
           <line x1="0" y1="40" x2="100" y2="40" stroke="black" mask="url(#m)"/>
           <line x1="0" y1="60" x2="100" y2="60" stroke="black" mask="url(#m)"/>"#,
        &opts(),
    );
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("mask"));
}

// ---------------------------------------------------------------- dashes

fn dash_lengths(d: &Drawing) -> Vec<f64> {
    let mut v: Vec<(f64, f64)> =
        d.paths().map(|p| (p.points[0].x.min(p.points[p.points.len() - 1].x), p.length())).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.into_iter().map(|x| x.1).collect()
}

#[test]
fn a_dashed_line_with_an_offset() {
    // 30 mm, dashes 4 with gaps 2, starting 1 into the pattern: 0–3, 5–9, 11–15, 17–21, 23–27, 29–30.
    let d = read(
        r#"<line x1="0" y1="50" x2="30" y2="50" stroke="black" stroke-dasharray="4 2" stroke-dashoffset="1"/>"#,
    );
    let got = dash_lengths(&d);
    let want = [3.0, 4.0, 4.0, 4.0, 4.0, 1.0];
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        near(*g, w, 1e-9);
    }
    // The issue's 5 3 on 100 mm: 12 whole periods (96 mm) and a dash of 4: 13 dashes, 64 mm on.
    let d = read(r#"<line x1="0" y1="50" x2="100" y2="50" stroke="black" stroke-dasharray="5 3"/>"#);
    assert_eq!(d.path_count(), 13);
    let on = total(&d);
    assert!((on / 100.0 - 0.64).abs() <= 0.005 * 0.64, "dash share {}", on / 100.0);
    near(on, 64.0, 1e-9);
}

#[test]
fn an_odd_dasharray_repeats() {
    // "1 2 3" is "1 2 3 1 2 3": dashes 0–1, 3–6, 7–9, 12–13, 15–18, 19–21 on 24 mm.
    let d = read(r#"<line x1="0" y1="50" x2="24" y2="50" stroke="black" stroke-dasharray="1 2 3"/>"#);
    let got = dash_lengths(&d);
    let want = [1.0, 3.0, 2.0, 1.0, 3.0, 2.0];
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        near(*g, w, 1e-9);
    }
}

#[test]
fn dashes_are_measured_in_user_space() {
    // Under scale(2), a 4 2 pattern is 8 4 on the page: a 30-unit line (60 mm) has dashes
    // 0–8, 12–20, …, 48–56: five of 8 mm.
    let d = read(
        r#"<g transform="scale(2)"><line x1="0" y1="20" x2="30" y2="20" stroke="black" stroke-dasharray="4 2"/></g>"#,
    );
    assert_eq!(d.path_count(), 5);
    near(total(&d), 40.0, 1e-9);
    // Percentages are of the viewport's diagonal / √2 (100 here): 5% 5% is 5 5.
    let d = read(r#"<line x1="0" y1="50" x2="100" y2="50" stroke="black" stroke-dasharray="5% 5%"/>"#);
    assert_eq!(d.path_count(), 10);
    near(total(&d), 50.0, 1e-9);
}

#[test]
fn a_dashed_circle() {
    // r = 20: 40π ≈ 125.66 mm of circle, dashes of 10 with gaps of 5: 8 periods (120 mm), then a
    // dash of 5.66: 9 dashes, 80 + 40π − 120 mm on (to the 10⁻⁴ of usvg's Bézier circles).
    let d = read(r#"<circle cx="50" cy="50" r="20" fill="none" stroke="black" stroke-dasharray="10 5"/>"#);
    assert_eq!(d.path_count(), 9);
    near(total(&d), 80.0 + 40.0 * PI - 120.0, 0.03);
}

#[test]
fn dashes_solid_keeps_the_stroke_whole() {
    let body = r#"<line x1="0" y1="50" x2="30" y2="50" stroke="black" stroke-dasharray="4 2"/>"#;
    let (d, _) = read_with(body, &SvgOptions { dashes: DashMode::Solid, ..opts() });
    assert_eq!(d.path_count(), 1);
    near(total(&d), 30.0, 1e-9);
}

#[test]
fn zero_length_dashes_are_dots_only_with_round_or_square_caps() {
    let line = |cap: &str| {
        format!(
            r#"<line x1="0" y1="50" x2="20" y2="50" stroke="black" stroke-dasharray="0 5" stroke-linecap="{cap}"/>"#
        )
    };
    assert_eq!(read(&line("butt")).path_count(), 0);
    for cap in ["round", "square"] {
        let d = read(&line(cap));
        // Dots at 0, 5, 10 and 15 (and one at the end where the pattern falls on it).
        assert!((4..=5).contains(&d.path_count()), "{} dots", d.path_count());
        for p in d.paths() {
            near(p.length(), penplot::input::svg::DOT_MM, 1e-9);
            let x = p.points[0].x;
            near(x, 5.0 * (x / 5.0).round(), 1e-6);
        }
    }
}

#[test]
fn a_zero_length_subpath_is_a_dot_only_with_round_or_square_caps() {
    let path = |cap: &str| {
        format!(r#"<path d="M10 10 L10 10 M20 20 L30 20" stroke="black" stroke-linecap="{cap}"/>"#)
    };
    let d = read(&path("butt"));
    assert_eq!(d.path_count(), 1);
    near(total(&d), 10.0, 1e-9);
    for cap in ["round", "square"] {
        let d = read(&path(cap));
        assert_eq!(d.path_count(), 2);
        near(total(&d), 10.0 + penplot::input::svg::DOT_MM, 1e-9);
    }
}

#[test]
fn bad_dash_arrays_draw_solid_and_huge_ones_are_bounded() {
    for bad in ["0 0", "-1 2", "4 -2"] {
        let d = read(&format!(
            r#"<line x1="0" y1="50" x2="30" y2="50" stroke="black" stroke-dasharray="{bad}"/>"#
        ));
        assert_eq!(d.path_count(), 1, "{bad}");
    }
    // 10 million dashes: drawn solid, one warning (a budget counted before the work).
    let (d, w) = read_with(
        r#"<line x1="0" y1="50" x2="100" y2="50" stroke="black" stroke-dasharray="0.00001"/>"#,
        &opts(),
    );
    assert_eq!(d.path_count(), 1);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("drawn solid") && !w[0].contains('\n'));
}

// ---------------------------------------------------------------- degenerate clip paths

#[test]
fn degenerate_clip_paths() {
    // Zero area: nothing of the line is drawn, and that is said.
    let (d, w) = read_with(
        r#"<clipPath id="c"><path d="M0 50 H100"/></clipPath>
           <line x1="0" y1="50" x2="100" y2="50" stroke="black" clip-path="url(#c)"/>"#,
        &opts(),
    );
    assert_eq!(d.path_count(), 0);
    assert!(w.iter().any(|w| w.contains("enclose no area")), "{w:?}");
    // An empty clip path: the element is not rendered (as browsers do).
    let d = read(
        r#"<clipPath id="c"/><line x1="0" y1="50" x2="100" y2="50" stroke="black" clip-path="url(#c)"/>"#,
    );
    assert_eq!(d.path_count(), 0);
    // A self-intersecting bow tie (0,0)–(100,100)–(100,0)–(0,100): at y = 25 its two triangles
    // span x 0–25 and 75–100.
    let d = read(
        r#"<clipPath id="c"><path d="M0 0 L100 100 L100 0 L0 100 Z"/></clipPath>
           <line x1="0" y1="25" x2="100" y2="25" stroke="black" clip-path="url(#c)"/>"#,
    );
    near(total(&d), 50.0, 1e-9);
}

// ---------------------------------------------------------------- occlusion

#[test]
fn a_fill_above_hides_the_line_below_it_and_not_one_above() {
    let line = r#"<line x1="0" y1="50" x2="100" y2="50" stroke="black"/>"#;
    let square = r#"<rect x="40" y="40" width="20" height="20" fill="green"/>"#;
    let occ = SvgOptions { occlude: true, ..opts() };
    // Square painted after the line: it hides 40–60 of the line exactly; its own outline (80 mm)
    // is drawn whole (its own fill is painted under it).
    let (d, _) = read_with(&format!("{line}{square}"), &occ);
    near(total(&d), 80.0 + 80.0, 1e-9);
    let on_line = |p: &&Polyline| p.points.iter().all(|q| (q.y - 50.0).abs() < 1e-5);
    let hidden: f64 = 100.0 - d.paths().filter(on_line).map(|p| p.length()).sum::<f64>();
    near(hidden, 20.0, 1e-9);
    // Painted before the line: nothing hidden.
    let (d, _) = read_with(&format!("{square}{line}"), &occ);
    near(total(&d), 100.0 + 80.0, 1e-9);
    // Without --occlude nothing is hidden either way.
    near(total(&read(&format!("{line}{square}"))), 180.0, 1e-9);
    // A translucent fill, or one with no fill, hides nothing.
    let (d, _) = read_with(
        &format!(r#"{line}<rect x="40" y="40" width="20" height="20" fill="green" fill-opacity="0.5"/>"#),
        &occ,
    );
    near(total(&d), 180.0, 1e-9);
    let (d, _) = read_with(
        &format!(r#"{line}<rect x="40" y="40" width="20" height="20" fill="none" stroke="red"/>"#),
        &occ,
    );
    near(total(&d), 180.0, 1e-9);
}

#[test]
fn a_clipped_fill_hides_only_what_it_shows() {
    // The square 40–60 clipped to x ≤ 50 hides 40–50 of the line; its outline is cut to 40
    // (three sides… of the half: 10 + 20 + 10, the clip edge draws nothing).
    let occ = SvgOptions { occlude: true, ..opts() };
    let (d, _) = read_with(
        r#"<clipPath id="c"><rect x="0" y="0" width="50" height="100"/></clipPath>
           <line x1="0" y1="50" x2="100" y2="50" stroke="black"/>
           <rect x="40" y="40" width="20" height="20" fill="green" clip-path="url(#c)"/>"#,
        &occ,
    );
    near(total(&d), 90.0 + 40.0, 1e-9);
}

// ---------------------------------------------------------------- a matplotlib-like figure

/// A figure as matplotlib writes one (by hand, from a fixed description): a white figure patch,
/// axes at x 10–90, y 10–70 with a white patch and a clip path `p1` on every plotted line, dashed
/// grid lines (matplotlib's dashes 2.96 1.28), tick marks as `use`d markers below the axes, a data
/// line that leaves the axes on both sides, scatter markers (one inside, one on the right edge,
/// one outside) and the spines.
const FIGURE: &str = r##"
<defs><clipPath id="p1"><rect x="10" y="10" width="80" height="60"/></clipPath>
  <path id="m_tick" d="M 0 0 L 0 3.5" style="stroke: #000000; stroke-width: 0.8"/>
  <path id="m_dot" d="M 1.5 0 A 1.5 1.5 0 1 1 -1.5 0 A 1.5 1.5 0 1 1 1.5 0 Z" style="stroke: #ff7f0e; fill: #ff7f0e"/>
</defs>
<g id="figure_1">
 <g id="patch_1"><path d="M 0 100 L 100 100 L 100 0 L 0 0 z" style="fill: #ffffff"/></g>
 <g id="axes_1">
  <g id="patch_2"><path d="M 10 70 L 90 70 L 90 10 L 10 10 z" style="fill: #ffffff"/></g>
  <g id="matplotlib.axis_1">
   <g id="xtick_1"><path d="M 30 70 L 30 10" clip-path="url(#p1)" style="fill: none; stroke: #b0b0b0; stroke-width: 0.8; stroke-dasharray: 2.96,1.28; stroke-dashoffset: 0"/>
     <g><use xlink:href="#m_tick" x="30" y="70" style="stroke: #000000; stroke-width: 0.8"/></g></g>
   <g id="xtick_2"><path d="M 50 70 L 50 10" clip-path="url(#p1)" style="fill: none; stroke: #b0b0b0; stroke-width: 0.8; stroke-dasharray: 2.96,1.28; stroke-dashoffset: 0"/>
     <g><use xlink:href="#m_tick" x="50" y="70" style="stroke: #000000; stroke-width: 0.8"/></g></g>
   <g id="xtick_3"><path d="M 70 70 L 70 10" clip-path="url(#p1)" style="fill: none; stroke: #b0b0b0; stroke-width: 0.8; stroke-dasharray: 2.96,1.28; stroke-dashoffset: 0"/>
     <g><use xlink:href="#m_tick" x="70" y="70" style="stroke: #000000; stroke-width: 0.8"/></g></g>
  </g>
  <g id="line2d_1"><path d="M 0 40 L 20 20 L 50 60 L 120 30" clip-path="url(#p1)" style="fill: none; stroke: #1f77b4; stroke-width: 1.5; stroke-linecap: square"/></g>
  <g id="line2d_2" clip-path="url(#p1)">
   <use xlink:href="#m_dot" x="20" y="20"/><use xlink:href="#m_dot" x="90" y="40"/><use xlink:href="#m_dot" x="95" y="40"/>
  </g>
  <g id="patch_3"><path d="M 10 70 L 10 10" style="fill: none; stroke: #000000; stroke-width: 0.8; stroke-linejoin: miter; stroke-linecap: square"/></g>
  <g id="patch_4"><path d="M 10 70 L 90 70" style="fill: none; stroke: #000000; stroke-width: 0.8; stroke-linejoin: miter; stroke-linecap: square"/></g>
 </g>
</g>"##;

#[test]
fn a_matplotlib_figure_draws_as_the_browser_shows_it() {
    for occlude in [false, true] {
        let o = SvgOptions { layers: LayerMode::Color, occlude, ..opts() };
        let (d, _) = read_with(FIGURE, &o);
        // Pens by first appearance: white patches 1, grey grid 2, black ticks and spines 3,
        // blue data 4, orange markers 5.
        let len = |pen: u32| -> f64 {
            d.layers.iter().filter(|l| l.pen == pen).flat_map(|l| &l.paths).map(|p| p.length()).sum()
        };
        let count = |pen: u32| d.layers.iter().filter(|l| l.pen == pen).map(|l| l.paths.len()).sum::<usize>();
        // Patches: white fills without a stroke, which show nothing on white paper, draw
        // nothing (the browser shows no frame either); with --occlude they still hide.
        near(len(1), 0.0, 1e-9);
        // Grid: each line 60 mm = 14 periods of 4.24 (59.36) and a dash of 0.64: 15 dashes,
        // 14 · 2.96 + 0.64 on.
        assert_eq!(count(2), 3 * 15);
        near(len(2), 3.0 * (14.0 * 2.96 + 0.64), 1e-6);
        // Ticks 3 × 3.5, spines 60 + 80.
        near(len(3), 3.0 * 3.5 + 60.0 + 80.0, 1e-9);
        // Data: (0,40)–(20,20) enters at (10,30): 10√2; (20,20)–(50,60): 50; (50,60)–(120,30)
        // leaves at x = 90, y = 60 − 30 · 40/70: √(40² + (30 · 40/70)²).
        let data = 10.0 * 2f64.sqrt() + 50.0 + (40f64.powi(2) + (30.0 * 40.0 / 70.0f64).powi(2)).sqrt();
        if occlude {
            // The marker painted on the vertex (20, 20) hides 1.5 mm of each segment there; the
            // one at (90, 40) is 2.86 mm from the line's end, and the grid is under no fill.
            assert_eq!(count(4), 2);
            near(len(4), data - 3.0, 0.01);
        } else {
            assert_eq!(count(4), 1);
            near(len(4), data, 1e-9);
        }
        // Markers: one whole circle (3π), half of the one on the edge (1.5π), nothing of the third.
        near(len(5), 3.0 * PI + 1.5 * PI, 0.01);
    }
}

// ---------------------------------------------------------------- scene keys and flags

#[test]
fn svg_items_take_dashes_and_occlude() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("art.svg"),
        page(r#"<line x1="0" y1="50" x2="100" y2="50" stroke="black" stroke-dasharray="5 5"/><rect x="40" y="40" width="20" height="20" fill="green"/>"#),
    )
    .unwrap();
    let scene_path = dir.path().join("s.toml");
    let render = |keys: &str| -> f64 {
        let text = format!("[page]\nsize = [100, 100]\n\n[[svg]]\nfile = \"art.svg\"\n{keys}\n");
        std::fs::write(&scene_path, &text).unwrap();
        let scene = penplot::scene::Scene::load(scene_path.to_str().unwrap()).unwrap();
        scene.render(Some(0.01)).unwrap().paths().map(|p| p.length()).sum()
    };
    // Dashes: 50 of the line, 80 of the square's outline; occluded: the dashes 40–45 and 50–55
    // hidden (the square covers 40–60, dashes are on 40–45 and 50–55).
    near(render(""), 50.0 + 80.0, 1e-6);
    near(render("dashes = \"solid\""), 100.0 + 80.0, 1e-6);
    near(render("occlude = true"), 40.0 + 80.0, 1e-6);
    near(render("occlude = true\ndashes = \"solid\""), 80.0 + 80.0, 1e-6);
    let text = "[[svg]]\nfile = \"art.svg\"\ndashes = \"dotted\"\n";
    std::fs::write(&scene_path, text).unwrap();
    let e = penplot::scene::Scene::load(scene_path.to_str().unwrap()).unwrap_err();
    assert!(e.message.contains("dashes") && e.message.contains("solid"), "{}", e.message);
}

#[test]
fn the_flags_reach_the_reader() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("art.svg");
    std::fs::write(
        &svg,
        page(r#"<line x1="0" y1="50" x2="100" y2="50" stroke="black" stroke-dasharray="5 5"/><rect x="40" y="40" width="20" height="20" fill="green"/>"#),
    )
    .unwrap();
    let stats = |extra: &[&str]| -> f64 {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
            .args(["stats", svg.to_str().unwrap(), "--json"])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["pen_down_mm"].as_f64().unwrap()
    };
    near(stats(&[]), 130.0, 1e-3);
    near(stats(&["--dashes", "solid"]), 180.0, 1e-3);
    near(stats(&["--occlude"]), 120.0, 1e-3);
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["stats", svg.to_str().unwrap(), "--dashes", "dotted"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

// ---------------------------------------------------------------- the region primitive

fn ring_strategy() -> impl Strategy<Value = Polyline> {
    prop::collection::vec((0.0..100.0f64, 0.0..100.0f64), 3..12)
        .prop_map(|v| Polyline::new(v.into_iter().map(|(x, y)| Point::new(x, y)).collect()))
}

fn distance_to_edges(rings: &[Polyline], p: Point) -> f64 {
    let mut best = f64::INFINITY;
    for r in rings {
        let n = r.points.len();
        for i in 0..n {
            let (a, b) = (r.points[i], r.points[(i + 1) % n]);
            let d = b - a;
            let t = ((p - a).dot(d) / d.length_squared().max(1e-300)).clamp(0.0, 1.0);
            best = best.min(p.distance(a + d * t));
        }
    }
    best
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// What is kept inside and what is kept outside add up to the stroke, and every kept segment's
    /// midpoint lies on its side (by the fill rule's own test, `hatch::inside`), unless it is within
    /// rounding of an edge.
    #[test]
    fn inside_plus_outside_is_the_whole(
        rings in prop::collection::vec(ring_strategy(), 1..3),
        path in prop::collection::vec((-20.0..120.0f64, -20.0..120.0f64), 2..10),
        evenodd in any::<bool>(),
    ) {
        let rule = if evenodd { FillRule::EvenOdd } else { FillRule::NonZero };
        let region = Region::polygons(&rings, rule);
        let path = Polyline::new(path.into_iter().map(|(x, y)| Point::new(x, y)).collect());
        let inside = clip_to_region(&path, &region, Keep::Inside);
        let outside = clip_to_region(&path, &region, Keep::Outside);
        let sum: f64 = inside.iter().chain(&outside).map(|p| p.length()).sum();
        prop_assert!((sum - path.length()).abs() <= 1e-9 * path.length().max(1.0), "{} vs {}", sum, path.length());
        for (pieces, want) in [(&inside, true), (&outside, false)] {
            for p in pieces {
                for w in p.points.windows(2) {
                    let m = (w[0] + w[1]) * 0.5;
                    let got = penplot::ops::hatch::inside(&rings, m, rule);
                    prop_assert!(got == want || distance_to_edges(&rings, m) < 1e-9, "midpoint {:?} on the wrong side", m);
                    let want_side = if want { Side::Inside } else { Side::Outside };
                    let side = region.side(m);
                    prop_assert!(side == want_side || distance_to_edges(&rings, m) < 1e-9, "side {:?} at {:?}", side, m);
                }
            }
        }
        // Complement and intersection agree with the sides.
        let not = clip_to_region(&path, &region.complement(), Keep::Inside);
        let not_len: f64 = not.iter().map(|p| p.length()).sum();
        let out_len: f64 = outside.iter().map(|p| p.length()).sum();
        prop_assert!((not_len - out_len).abs() <= 1e-9 * path.length().max(1.0));
    }
}

#[test]
fn single_stroke_text_is_clipped_and_occluded_like_paths() {
    // "HHHH" 10 mm capitals from x = 10: a clip to x < 30 keeps only what lies left of it.
    let text = r#"<text x="10" y="50" font-size="14.2857" font-family="sans-serif">HHHH</text>"#;
    let whole = read(text);
    let wb = whole.bounds();
    assert!(wb.max.x > 40.0, "{wb:?}");
    let clipped = read(&format!(
        r#"<clipPath id="c"><rect x="0" y="0" width="30" height="100"/></clipPath><g clip-path="url(#c)">{text}</g>"#
    ));
    let cb = clipped.bounds();
    assert!(cb.max.x <= 30.0 + 1e-6 && cb.min.x >= wb.min.x - 1e-9, "{cb:?}");
    assert!(total(&clipped) < total(&whole));
    // A filled rectangle painted above the text hides it with --occlude; one below does not.
    let cover = r#"<rect x="0" y="0" width="100" height="100" fill="white"/>"#;
    let o = SvgOptions { occlude: true, ..opts() };
    let above = read_with(&format!("{text}{cover}"), &o).0;
    let below = read_with(&format!("{cover}{text}"), &o).0;
    // The white rectangle itself draws nothing (it shows nothing on white paper); it hides what
    // lies under it.
    near(total(&above), 0.0, 1e-4);
    near(total(&below), total(&whole), 1e-4);
}
