//! The HP-GL writer: plotter units, relative coordinates with the rounding carried, pen selection and
//! velocity from the profile.

use crate::geom::{Drawing, Point};
use crate::ops::clip::clip_drawing;
use crate::profile::PlotterMap;
use crate::profile::Profile;
use std::fmt::Write;

/// What the writer produced besides the bytes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HpglReport {
    /// Segments cut or dropped because they left the paper's hard-clip area.
    pub clipped_segments: usize,
    /// Points written.
    pub points: usize,
    /// Strokes not plotted because their whole extent is below the device's resolution
    /// ([`Profile::resolution`]): each would have cost a pen lift for a dot.
    pub dropped_strokes: usize,
}

/// Whether a stroke, as device points in whole plotter units of `unit_mm`, lies below the device's
/// resolution: both sides of its bounding box shorter than `resolution_mm` (a stroke of exactly one
/// resolution is kept). A single point is below any resolution.
pub(crate) fn below_resolution(points: &[(i64, i64)], unit_mm: f64, resolution_mm: f64) -> bool {
    let Some(&(x0, y0)) = points.first() else { return true };
    let (mut lo, mut hi) = ((x0, y0), (x0, y0));
    for &(x, y) in points {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let extent = (hi.0 - lo.0).max(hi.1 - lo.1) as f64 * unit_mm;
    // A relative margin, so that 4 × 0.001 mm is not below 0.004 mm by a rounding error.
    extent < resolution_mm * (1.0 - 1e-9)
}

/// Writes `drawing` as HP-GL for `profile`, mapped by `map`.
///
/// The encoding is the shortest HP-GL allows: an instruction with parameters needs no `;` when the
/// next mnemonic follows directly (the terminator is optional in HP-GL except after `LB`), so only
/// parameterless instructions (`IN;`, `PR;`, the final `PU;`) carry one.
///
/// The output is `IN;`, the velocity (`VS`), then per layer the pen (`SP`) and its strokes: a pen-up
/// move to each stroke's start and one `PD` with all its points. After the first absolute move every
/// coordinate is relative (`PR`), and each relative step is the difference of *absolutely rounded*
/// positions, so rounding never accumulates: every vertex lands within half a unit of its exact place.
/// Strokes are clipped to the hard-clip area first (reported, never sent outside). Ends with a pen
/// lift and `SP0;` (pen put away). Strokes whose extent after rounding is below the device's
/// resolution ([`Profile::resolution`]) are left out and counted.
pub fn write_hpgl(drawing: &Drawing, profile: &Profile, map: &PlotterMap) -> (String, HpglReport) {
    let mut d = drawing.clone();
    let clipped = clip_drawing(&mut d, &map.clip_rect());
    let mut out = String::with_capacity(d.segment_count() * 10 + 64);
    out.push_str("IN;");
    let _ = write!(out, "VS{};", trim(profile.speed.pen_down_mm_s / 10.0));
    for ps in &profile.pen_settings {
        if let Some(v) = ps.velocity_cm_s {
            let _ = write!(out, "VS{},{};", trim(v), ps.pen);
        }
        if let Some(f) = ps.force {
            let _ = write!(out, "FS{},{};", f, ps.pen);
        }
    }
    let (xr, yr) = map.ranges();
    let clamp = |p: Point| -> (i64, i64) {
        let q = map.to_device(p);
        ((q.x.round() as i64).clamp(xr[0], xr[1]), (q.y.round() as i64).clamp(yr[0], yr[1]))
    };
    let mut pos: Option<(i64, i64)> = None;
    let mut points = 0;
    let mut dropped = 0;
    let resolution = profile.resolution();
    for layer in &d.layers {
        let _ = write!(out, "SP{};", layer.pen);
        for path in &layer.paths {
            if path.points.is_empty() {
                continue;
            }
            let pts: Vec<(i64, i64)> = path.points.iter().map(|&p| clamp(p)).collect();
            if below_resolution(&pts, map.unit(), resolution) {
                dropped += 1;
                continue;
            }
            let start = pts[0];
            match pos {
                None => {
                    let _ = write!(out, "PU{},{};PR;", start.0, start.1);
                }
                Some(p) => {
                    if p != start {
                        let _ = write!(out, "PU{},{}", start.0 - p.0, start.1 - p.1);
                    }
                }
            }
            let mut cur = start;
            out.push_str("PD");
            let mut first_coord = true;
            for &q in &pts[1..] {
                if !first_coord {
                    out.push(',');
                }
                first_coord = false;
                let _ = write!(out, "{},{}", q.0 - cur.0, q.1 - cur.1);
                cur = q;
            }
            points += path.points.len();
            pos = Some(cur);
        }
    }
    out.push_str("PU;SP0;");
    (out, HpglReport { clipped_segments: clipped, points, dropped_strokes: dropped })
}

/// A number without a trailing `.0`.
fn trim(v: f64) -> String {
    let s = format!("{:.2}", v);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
