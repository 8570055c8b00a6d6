//! The HP-GL writer: plotter units, relative coordinates with the rounding carried, pen selection and
//! velocity from the profile.

use crate::geom::{Drawing, Layer, Point, Polyline};
use crate::ops::clip::clip_drawing;
use crate::profile::PlotterMap;
use crate::profile::Profile;
use crate::text::native::{label_strokes, PlotterLabel};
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
    /// Labels written as `LB` for the plotter's own font.
    pub labels: usize,
    /// Labels drawn as strokes instead: they reach beyond the hard-clip area, or the map would
    /// mirror them.
    pub labels_as_strokes: usize,
}

/// The labels of `layer` as an HP-GL writer sends them: those a plotter can draw whole inside its
/// hard-clip area (every corner of their cells, [`crate::geom::Label::corners`], maps within
/// `map`'s ranges) as [`PlotterLabel`]s with their points rounded to whole units, and the rest as
/// the strokes the plotter's font gives them, for the writer to clip and draw like any stroke.
/// The layer keeps its labels; nothing outside the hard-clip area is ever sent.
pub(crate) fn split_labels(layer: &Layer, map: &PlotterMap) -> (Vec<PlotterLabel>, Vec<Polyline>) {
    let (xr, yr) = map.ranges();
    let inside = |q: Point| {
        q.is_finite()
            && q.x >= xr[0] as f64
            && q.x <= xr[1] as f64
            && q.y >= yr[0] as f64
            && q.y <= yr[1] as f64
    };
    let (mut native, mut strokes) = (Vec::new(), Vec::new());
    for label in &layer.labels {
        let fits = label.corners().iter().all(|&c| inside(map.to_device(c)));
        match PlotterLabel::new(label, |p| map.to_device(p)).filter(|_| fits) {
            Some(mut pl) => {
                pl.at = pl.at.round();
                native.push(pl);
            }
            None => strokes.extend(label_strokes(label)),
        }
    }
    (native, strokes)
}

/// The labels of `d` to send, by pen, with how many became strokes instead: those are added to
/// their layers' strokes (see [`split_labels`]). The layers keep their labels, so that clipping
/// keeps a layer of labels only; the writer sends what this returns.
pub(crate) fn take_labels(
    d: &mut Drawing,
    map: &PlotterMap,
) -> (std::collections::BTreeMap<u32, Vec<PlotterLabel>>, usize) {
    let mut by_pen = std::collections::BTreeMap::new();
    let mut as_strokes = 0;
    for layer in &mut d.layers {
        let (native, strokes) = split_labels(layer, map);
        as_strokes += layer.labels.len() - native.len();
        layer.paths.extend(strokes);
        by_pen.insert(layer.pen, native);
    }
    (by_pen, as_strokes)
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
    let (labels, labels_as_strokes) = take_labels(&mut d, map);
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
    // Relative coordinates follow the first move (`PR`); a label needs an absolute one.
    let mut relative = false;
    let mut setup = String::new();
    let mut written_labels = 0;
    for layer in &d.layers {
        let labels = labels.get(&layer.pen).map_or(&[][..], |v| v.as_slice());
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
                    if relative {
                        out.push_str("PA;");
                    }
                    let _ = write!(out, "PU{},{};PR;", start.0, start.1);
                    relative = true;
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
        // The layer's labels, drawn by the plotter's font from their own points (absolute); the
        // pen ends where the plotter's font left it, so the next move is absolute again.
        for l in labels {
            if relative {
                out.push_str("PA;");
                relative = false;
            }
            let _ = write!(out, "PU{},{};", l.at.x, l.at.y);
            let s = l.setup();
            if s != setup {
                out.push_str(&s);
                setup = s;
            }
            out.push_str(&l.lb());
            pos = None;
            written_labels += 1;
        }
    }
    out.push_str("PU;SP0;");
    (
        out,
        HpglReport {
            clipped_segments: clipped,
            points,
            dropped_strokes: dropped,
            labels: written_labels,
            labels_as_strokes,
        },
    )
}

/// A number without a trailing `.0`.
fn trim(v: f64) -> String {
    let s = format!("{:.2}", v);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
