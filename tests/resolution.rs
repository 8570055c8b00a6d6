//! Strokes below the device's resolution (one plotter unit for HP-GL, one motor step for G-code)
//! are left out by every writer, counted, and cost no pen lift; a stroke of exactly one resolution
//! is kept.

use penplot::geom::{Drawing, PageSize, Point, Polyline};
use penplot::input::{parse_gcode, parse_hpgl};
use penplot::output::gcode::write_gcode_report;
use penplot::output::pe::write_hpgl2_report;
use penplot::output::{write_gcode, write_hpgl, write_hpgl2, PeBase, PlotterMap};
use penplot::profile::Profile;

/// Real strokes (of them, one exactly one resolution long) and strokes below the resolution.
const REAL: usize = 6;
const TINY: usize = 7;

/// A drawing on A4 for `profile`, built in device units (`res` = the resolution in units) so the
/// rounding is known: `REAL` strokes, the last exactly `res` long, and `TINY` below it.
fn drawing(profile: &Profile) -> (Drawing, PlotterMap) {
    let page = PageSize::new(297.0, 210.0);
    // A4, or the device's first (larger) paper: the drawing's base is 50 mm in, inside either.
    let paper = profile.paper(Some("a4")).or_else(|_| profile.paper(None)).unwrap();
    let map = PlotterMap::new(profile, paper, page);
    let res = (profile.resolution() / profile.unit_mm).round();
    let mut d = Drawing::new(page);
    let mut add = |pts: &[(f64, f64)]| {
        let page_pts: Vec<Point> = pts.iter().map(|&(x, y)| map.to_page(Point::new(x, y))).collect();
        d.add(1, Polyline::new(page_pts));
    };
    // A base well inside the paper, in device units.
    let b = (50.0 / profile.unit_mm).round();
    let (bx, by) = (b, b);
    for i in 0..REAL - 1 {
        let o = i as f64 * 50.0 * res;
        add(&[(bx + o, by), (bx + o + 40.0 * res, by + 10.0 * res), (bx + o, by + 30.0 * res)]);
    }
    // Exactly one resolution, along y.
    add(&[(bx, by + 100.0 * res), (bx, by + 101.0 * res)]);
    // Below it: a stroke back to its start; a stroke whose ends round together; one resolution less one unit in x,
    // in y and diagonally (a bounding box below the resolution both ways); a zigzag inside it.
    let under = res - 1.0;
    let (tx, ty) = (bx, by + 200.0 * res);
    add(&[(tx, ty), (tx, ty)]);
    add(&[(tx + 0.1, ty + 500.0), (tx + 0.3, ty + 500.2)]);
    add(&[(tx + 1000.0, ty), (tx + 1000.0 + under, ty)]);
    add(&[(tx + 2000.0, ty), (tx + 2000.0, ty + under)]);
    add(&[(tx + 3000.0, ty), (tx + 3000.0 + under, ty + under)]);
    add(&[
        (tx + 4000.0, ty),
        (tx + 4000.0 + under, ty),
        (tx + 4000.0, ty + under),
        (tx + 4000.0 + under, ty),
    ]);
    add(&[(tx + 5000.0, ty + 0.4), (tx + 5000.0 - 0.4, ty)]);
    (d, map)
}

#[test]
fn hpgl_leaves_out_strokes_below_one_plotter_unit() {
    let p = Profile::find("hp7475a").unwrap();
    assert_eq!(p.resolution(), p.unit_mm);
    let (d, map) = drawing(&p);
    let (text, rep) = write_hpgl(&d, &p, &map);
    assert_eq!(rep.dropped_strokes, TINY, "{text}");
    assert_eq!(rep.clipped_segments, 0);
    // One pen-down group per real stroke, and only those.
    assert_eq!(text.matches("PD").count(), REAL, "{text}");
    let back = parse_hpgl(text.as_bytes());
    assert_eq!(back.strokes.len(), REAL, "{text}");
    // The stroke of exactly one unit is there: one relative step of 1.
    assert!(back.strokes.iter().any(|s| s.1.len() == 2 && s.1[0].distance(s.1[1]) == 1.0), "{text}");
}

#[test]
fn hpgl2_pe_leaves_out_strokes_below_one_plotter_unit() {
    let p = Profile::find("draftmaster").unwrap();
    let (d, map) = drawing(&p);
    check_pe(&p, &d, &map);
}

fn check_pe(p: &Profile, d: &Drawing, map: &PlotterMap) {
    for base in [PeBase::B64, PeBase::B32] {
        let (bytes, rep) = write_hpgl2_report(d, map, base, p.resolution());
        assert_eq!(rep.dropped_strokes, TINY);
        assert_eq!(parse_hpgl(&bytes).strokes.len(), REAL);
        // The plain writer leaves out the same strokes (its resolution is the plotter unit).
        let (plain, _) = write_hpgl2(d, map, base);
        assert_eq!(plain, bytes);
    }
}

#[test]
fn gcode_leaves_out_strokes_below_one_motor_step() {
    for device in ["grbl-servo", "grbl-z"] {
        let p = Profile::find(device).unwrap();
        // 250 steps/mm.
        assert_eq!(p.resolution(), 0.004);
        let (d, map) = drawing(&p);
        let (code, rep) = write_gcode_report(&d, &p, &map, false);
        assert_eq!(rep.dropped_strokes, TINY, "{device}");
        assert_eq!(rep.clipped_segments, 0);
        let g = p.gcode.as_ref().unwrap();
        let downs = code.lines().filter(|l| g.pen_down.iter().any(|pd| pd == l.trim())).count();
        assert_eq!(downs, REAL, "{device}: one pen-down per real stroke\n{code}");
        let plot = parse_gcode(&code, Some(g));
        assert_eq!(plot.strokes.len(), REAL, "{device}");
        // The stroke of exactly one step (4 µm) is kept.
        assert!(
            plot.strokes.iter().any(|s| s.len() == 2 && (s[0].distance(s[1]) - 0.004).abs() < 1e-9),
            "{device}\n{code}"
        );
        // The plain writer writes the same.
        assert_eq!(write_gcode(&d, &p, &map, false).0, code);
    }
}

#[test]
fn a_coarser_resolution_in_the_profile_leaves_out_more() {
    let mut p = Profile::find("hp7475a").unwrap();
    let (d, map) = drawing(&p);
    // 2 units: the one-unit stroke goes too.
    p.resolution_mm = Some(2.0 * p.unit_mm);
    let (text, rep) = write_hpgl(&d, &p, &map);
    assert_eq!(rep.dropped_strokes, TINY + 1);
    assert_eq!(text.matches("PD").count(), REAL - 1);
}
