//! The G-code writer for pen plotters: the dialect's pen commands, dwell, feeds, header and footer,
//! and optional G2/G3 arcs fitted to runs of vertices that lie on a circle.

use crate::geom::{Drawing, Point};
use crate::ops::clip::clip_drawing;
use crate::profile::PlotterMap;
use crate::profile::{GcodeDialect, Profile};
use std::fmt::Write;

/// What the G-code writer produced besides the text.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GcodeReport {
    /// Segments cut or dropped because they left the bed's hard-clip area.
    pub clipped_segments: usize,
    /// Strokes not plotted because their whole extent is below the device's resolution
    /// ([`Profile::resolution`], one motor step): each would have cost a pen lift for a dot.
    pub dropped_strokes: usize,
}

/// Writes `drawing` as G-code for a G-code profile. Returns the text and the number of clipped
/// segments ([`write_gcode_report`] also counts the strokes left out as below the resolution).
///
/// Coordinates are in mm (the plotter unit only sets the rounding), absolute (`G90`), the page mapped
/// by `map` (so the bed's origin and axis direction come from the profile). Pen-up moves are `G0`,
/// pen-down moves `G1` with the pen-down feed; where the dialect allows arcs and `arcs` is set, runs
/// of at least four vertices within `arc_tolerance` mm of one circle become one `G2`/`G3`. A stroke
/// whose extent after rounding is below the device's resolution ([`Profile::resolution`]) is left
/// out, so no pen lift is spent on it.
pub fn write_gcode(drawing: &Drawing, profile: &Profile, map: &PlotterMap, arcs: bool) -> (String, usize) {
    let (text, rep) = write_gcode_report(drawing, profile, map, arcs);
    (text, rep.clipped_segments)
}

/// [`write_gcode`], with the report of what was clipped and what was left out as below the
/// device's resolution.
pub fn write_gcode_report(
    drawing: &Drawing,
    profile: &Profile,
    map: &PlotterMap,
    arcs: bool,
) -> (String, GcodeReport) {
    let drawing = &*crate::text::native::lower(drawing);
    let dialect = profile.gcode.clone().unwrap_or_else(|| GcodeDialect {
        pen_up: vec!["M5".into()],
        pen_down: vec!["M3 S30".into()],
        dwell_s: 0.0,
        dwell_in_ms: false,
        header: vec!["G21".into(), "G90".into()],
        footer: vec!["M5".into()],
        arcs: false,
        decimals: 3,
    });
    let mut d = drawing.clone();
    let clipped = clip_drawing(&mut d, &map.clip_rect());
    let unit = map.unit();
    let dec = dialect.decimals.min(6);
    let mut out = String::with_capacity(d.segment_count() * 24 + 256);
    for l in &dialect.header {
        let _ = writeln!(out, "{l}");
    }
    let feed_down = profile.speed.pen_down_mm_s * 60.0;
    let feed_up = profile.speed.pen_up_mm_s * 60.0;
    let units = |p: Point| -> (i64, i64) {
        let q = map.to_device(p);
        (q.x.round() as i64, q.y.round() as i64)
    };
    let resolution = profile.resolution();
    let mut dropped = 0;
    let fmt = |v: f64| -> String {
        let s = format!("{v:.dec$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    };
    let dwell = |out: &mut String| {
        if dialect.dwell_s > 0.0 {
            let v = if dialect.dwell_in_ms { dialect.dwell_s * 1000.0 } else { dialect.dwell_s };
            let _ = writeln!(out, "G4 P{}", fmt(v));
        }
    };
    let use_arcs = arcs && dialect.arcs;
    let arc_tol = unit.max(0.001) * 2.0;
    // A one-pen machine stops for each pen after the first: the carriage parks at the origin
    // (the pen is up) and `G4 P0` — a dwell, which Grbl and Marlin both begin by waiting for
    // every move planned — holds the next line until it is there; `penplot plot` pauses at the
    // `; pen N` line for the user to load the pen.
    let park = profile.pens <= 1;
    let mut drawn = false;
    for layer in &d.layers {
        if d.layers.len() > 1 {
            if park && drawn {
                let _ = writeln!(out, "G0 X0 Y0 F{}", fmt(feed_up));
                let _ = writeln!(out, "G4 P0");
            }
            let _ = writeln!(out, "; pen {}", layer.pen);
        }
        drawn |= !layer.paths.is_empty();
        for path in &layer.paths {
            if path.points.is_empty() {
                continue;
            }
            let dev: Vec<(i64, i64)> = path.points.iter().map(|&p| units(p)).collect();
            if super::hpgl::below_resolution(&dev, unit, resolution) {
                dropped += 1;
                continue;
            }
            let pts: Vec<Point> =
                dev.iter().map(|&(x, y)| Point::new(x as f64 * unit, y as f64 * unit)).collect();
            let s = pts[0];
            let _ = writeln!(out, "G0 X{} Y{} F{}", fmt(s.x), fmt(s.y), fmt(feed_up));
            for l in &dialect.pen_down {
                let _ = writeln!(out, "{l}");
            }
            dwell(&mut out);
            let mut i = 1;
            let mut first_feed = true;
            while i < pts.len() {
                if use_arcs {
                    if let Some((end, center, cw)) = fit_arc(&pts, i - 1, arc_tol) {
                        let c = center - pts[i - 1];
                        let _ = write!(
                            out,
                            "{} X{} Y{} I{} J{}",
                            if cw { "G2" } else { "G3" },
                            fmt(pts[end].x),
                            fmt(pts[end].y),
                            fmt(c.x),
                            fmt(c.y)
                        );
                        if first_feed {
                            let _ = write!(out, " F{}", fmt(feed_down));
                            first_feed = false;
                        }
                        out.push('\n');
                        i = end + 1;
                        continue;
                    }
                }
                let p = pts[i];
                let _ = write!(out, "G1 X{} Y{}", fmt(p.x), fmt(p.y));
                if first_feed {
                    let _ = write!(out, " F{}", fmt(feed_down));
                    first_feed = false;
                }
                out.push('\n');
                i += 1;
            }
            for l in &dialect.pen_up {
                let _ = writeln!(out, "{l}");
            }
            dwell(&mut out);
        }
    }
    for l in &dialect.footer {
        let _ = writeln!(out, "{l}");
    }
    (out, GcodeReport { clipped_segments: clipped, dropped_strokes: dropped })
}

/// The longest run of vertices from `start` (at least 4 points, at most a half turn) that lies within
/// `tol` of one circle through its first, middle and last points: `(last index, centre, clockwise)`
/// in the device's axes (y up: clockwise is a negative turn).
fn fit_arc(pts: &[Point], start: usize, tol: f64) -> Option<(usize, Point, bool)> {
    let mut best = None;
    let mut end = start + 3;
    while end < pts.len() {
        let (a, m, b) = (pts[start], pts[(start + end) / 2], pts[end]);
        let Some(c) = circumcenter(a, m, b) else { break };
        let r = c.distance(a);
        if !(r.is_finite() && r < 1e5) {
            break;
        }
        let ok = (start..=end).all(|k| (pts[k].distance(c) - r).abs() <= tol)
            && (start..end).all(|k| {
                // The chord midpoints too: the polyline must not cut across the circle.
                // A chord's midpoint lies inside the circle by its sagitta, which flattening kept
                // within its tolerance; an arc through the vertices is then closer to the curve.
                let mid = (pts[k] + pts[k + 1]) * 0.5;
                (mid.distance(c) - r).abs() <= SAGITTA_LIMIT
            });
        if !ok {
            break;
        }
        // Same turning direction throughout, and under a half turn.
        let cross = (m - a).perp_dot(b - m);
        let sweep: f64 = (start..end).map(|k| (pts[k] - c).angle_to(pts[k + 1] - c)).sum();
        if sweep.abs() >= std::f64::consts::PI
            || (start..end).any(|k| (pts[k] - c).angle_to(pts[k + 1] - c) * sweep < 0.0)
        {
            break;
        }
        best = Some((end, c, cross < 0.0));
        end += 1;
    }
    best
}

/// The largest chord sagitta an arc may replace, mm (the default flattening tolerance).
const SAGITTA_LIMIT: f64 = 0.05;

fn circumcenter(a: Point, b: Point, c: Point) -> Option<Point> {
    let d = 2.0 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
    if d.abs() < 1e-12 {
        return None;
    }
    let (a2, b2, c2) = (a.length_squared(), b.length_squared(), c.length_squared());
    Some(Point::new(
        (a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d,
        (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d,
    ))
}
