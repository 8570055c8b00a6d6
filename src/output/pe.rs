//! The HP-GL/2 writer with Polyline Encoded (`PE`) coordinates.
//!
//! `PE` packs each coordinate as a sign-folded integer (`2|v|`, plus 1 when negative) written in
//! base 64 or base 32 digits, least significant first: non-final digits are `63 + d`, the final digit
//! is `191 + d` (base 64, 8-bit bytes) or `95 + d` (base 32, 7-bit safe). Inside one `PE`, `<` makes
//! the next point a pen-up move and `:` selects a pen, so a whole layer is one instruction. Points are
//! relative, each step the difference of absolutely rounded positions (no accumulated rounding).

use crate::geom::{Drawing, Point};
use crate::ops::clip::clip_drawing;
use crate::profile::PlotterMap;

pub use crate::lang::pe::{encode_number, PeBase};

/// What the HP-GL/2 writer produced besides the bytes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PeReport {
    /// Segments cut or dropped because they left the paper's hard-clip area.
    pub clipped_segments: usize,
    /// Strokes not plotted because their whole extent is below the device's resolution.
    pub dropped_strokes: usize,
    /// Labels written as `LB` for the plotter's own font.
    pub labels: usize,
    /// Labels drawn as strokes instead (beyond the hard-clip area, or mirrored).
    pub labels_as_strokes: usize,
}

/// Writes `drawing` as HP-GL/2 with `PE` coordinates: `IN;`, then one `PE` per layer (its pen selected
/// inside), and a final `PU;SP0;`. Strokes are clipped to the hard-clip area first; strokes that
/// round to a single plotter unit are left out (see [`write_hpgl2_report`] for a coarser
/// resolution). Returns the bytes and how many segments were clipped.
pub fn write_hpgl2(drawing: &Drawing, map: &PlotterMap, base: PeBase) -> (Vec<u8>, usize) {
    let (bytes, rep) = write_hpgl2_report(drawing, map, base, map.unit());
    (bytes, rep.clipped_segments)
}

/// [`write_hpgl2`] for a device of resolution `resolution_mm` (the profile's
/// [`crate::profile::Profile::resolution`]): strokes whose extent after rounding is below it are left
/// out, and counted in the report with the clipped segments.
pub fn write_hpgl2_report(
    drawing: &Drawing,
    map: &PlotterMap,
    base: PeBase,
    resolution_mm: f64,
) -> (Vec<u8>, PeReport) {
    let mut d = drawing.clone();
    let (labels, labels_as_strokes) = super::hpgl::take_labels(&mut d, map);
    let clipped = clip_drawing(&mut d, &map.clip_rect());
    let mut out = Vec::with_capacity(d.segment_count() * 4 + 64);
    out.extend_from_slice(b"IN;");
    let (xr, yr) = map.ranges();
    let round = |p: Point| -> (i64, i64) {
        let q = map.to_device(p);
        ((q.x.round() as i64).clamp(xr[0], xr[1]), (q.y.round() as i64).clamp(yr[0], yr[1]))
    };
    let mut pos = (0i64, 0i64);
    let mut first = true;
    let mut dropped = 0;
    let (mut setup, mut written_labels) = (String::new(), 0);
    for layer in &d.layers {
        let labels = labels.get(&layer.pen).map_or(&[][..], |v| v.as_slice());
        out.extend_from_slice(format!("SP{};PE", layer.pen).as_bytes());
        if base == PeBase::B32 {
            out.push(b'7');
        }
        for path in &layer.paths {
            if path.points.is_empty() {
                continue;
            }
            let pts: Vec<(i64, i64)> = path.points.iter().map(|&p| round(p)).collect();
            if super::hpgl::below_resolution(&pts, map.unit(), resolution_mm) {
                dropped += 1;
                continue;
            }
            let s = pts[0];
            if first {
                // The first move is absolute: `<` (pen up) and `=` (absolute).
                out.extend_from_slice(b"<=");
                encode_number(s.0, base, &mut out);
                encode_number(s.1, base, &mut out);
                first = false;
            } else if s != pos {
                out.push(b'<');
                encode_number(s.0 - pos.0, base, &mut out);
                encode_number(s.1 - pos.1, base, &mut out);
            }
            pos = s;
            for &q in &pts[1..] {
                encode_number(q.0 - pos.0, base, &mut out);
                encode_number(q.1 - pos.1, base, &mut out);
                pos = q;
            }
        }
        out.push(b';');
        // The layer's labels from their own (absolute) points; the next `PE` starts absolute.
        for l in labels {
            out.extend_from_slice(format!("PU{},{};", l.at.x, l.at.y).as_bytes());
            let s = l.setup();
            if s != setup {
                out.extend_from_slice(s.as_bytes());
                setup = s;
            }
            out.extend_from_slice(l.lb().as_bytes());
            first = true;
            written_labels += 1;
        }
    }
    out.extend_from_slice(b"PU;SP0;");
    (
        out,
        PeReport {
            clipped_segments: clipped,
            dropped_strokes: dropped,
            labels: written_labels,
            labels_as_strokes,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_encode_as_the_standard_shows() {
        let enc = |v: i64, b: PeBase| {
            let mut o = Vec::new();
            encode_number(v, b, &mut o);
            o
        };
        // 0 → folded 0 → one final digit.
        assert_eq!(enc(0, PeBase::B64), vec![191]);
        assert_eq!(enc(0, PeBase::B32), vec![95]);
        // 1 → 2; −1 → 3.
        assert_eq!(enc(1, PeBase::B64), vec![193]);
        assert_eq!(enc(-1, PeBase::B32), vec![98]);
        // 100 → 200 = 8 + 3·64 → digits 8 (non-final 71) then 3 (final 194).
        assert_eq!(enc(100, PeBase::B64), vec![71, 194]);
        // Base 32 stays 7-bit.
        for v in [-100000i64, -33, 0, 15, 16, 999999] {
            assert!(enc(v, PeBase::B32).iter().all(|b| *b < 128));
        }
    }
}
