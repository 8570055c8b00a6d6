//! Drawing statistics for `penplot stats` and the plot-time model.

use crate::geom::{Drawing, Point};
use crate::profile::Speed;
use serde::Serialize;

/// What `stats --json` prints (docs/commands.md).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Stats {
    /// Number of strokes.
    pub paths: usize,
    /// Number of straight segments.
    pub segments: usize,
    /// Pen-down length, mm.
    pub pen_down_mm: f64,
    /// Pen-up travel between consecutive strokes in plot order (layer changes included), mm.
    pub pen_up_mm: f64,
    /// Pen lifts (one per stroke).
    pub pen_lifts: usize,
    /// Pen changes between consecutive strokes.
    pub pen_changes: usize,
    /// `[xmin, ymin, xmax, ymax]`, mm (zeros for an empty drawing).
    pub bounds_mm: [f64; 4],
    /// Estimated plot time with the device's speeds, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plot_time_s: Option<f64>,
    /// Bytes of the device's plotter file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bytes: Option<usize>,
    /// Similarity dimensions `D = log N / log(1/s)` of the scene's self-similar items.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub similarity_dimensions: Vec<ItemDimension>,
    /// Box-counting dimension estimate of the whole drawing (`--dimension`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub box_dimension: Option<f64>,
}

/// One item's similarity dimension.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ItemDimension {
    /// The item, as messages name it (`fractal #1 (koch)`).
    pub item: String,
    /// Its similarity dimension.
    pub dimension: f64,
}

impl Stats {
    /// Measures a drawing (without device figures).
    ///
    /// ```
    /// use penplot::geom::{Drawing, PageSize, Point, Polyline};
    /// let mut d = Drawing::new(PageSize::new(100.0, 100.0));
    /// d.add(1, Polyline::new(vec![Point::new(0.0, 0.0), Point::new(30.0, 40.0)]));
    /// d.add(2, Polyline::new(vec![Point::new(30.0, 40.0), Point::new(30.0, 50.0)]));
    /// let s = penplot::ops::Stats::of(&d);
    /// assert_eq!((s.paths, s.segments, s.pen_changes), (2, 2, 1));
    /// assert!((s.pen_down_mm - 60.0).abs() < 1e-12);
    /// ```
    pub fn of(drawing: &Drawing) -> Stats {
        let drawing = &*crate::text::native::lower(drawing);
        let mut pen_up = 0.0;
        let mut last: Option<(Point, u32)> = None;
        let mut changes = 0;
        for layer in &drawing.layers {
            for path in &layer.paths {
                if let (Some((p, pen)), Some(s)) = (last, path.start()) {
                    pen_up += p.distance(s);
                    if pen != layer.pen {
                        changes += 1;
                    }
                }
                if let Some(e) = path.end() {
                    last = Some((e, layer.pen));
                }
            }
        }
        let b = drawing.bounds();
        Stats {
            paths: drawing.path_count(),
            segments: drawing.segment_count(),
            pen_down_mm: drawing.paths().map(|p| p.length()).sum::<f64>() + 0.0,
            pen_up_mm: pen_up,
            pen_lifts: drawing.path_count(),
            pen_changes: changes,
            bounds_mm: if b.is_empty() { [0.0; 4] } else { b.to_array() },
            plot_time_s: None,
            bytes: None,
            similarity_dimensions: Vec::new(),
            box_dimension: None,
        }
    }
}

/// Time for one straight move of `len` mm from rest to rest with top speed `v` and acceleration `a`:
/// a trapezoidal velocity profile, or a triangular one when the move is too short to reach `v`.
pub fn move_time(len: f64, v: f64, a: f64) -> f64 {
    if len <= 0.0 {
        return 0.0;
    }
    if !(a.is_finite() && a > 0.0) {
        return len / v;
    }
    if len >= v * v / a {
        len / v + v / a
    } else {
        2.0 * (len / a).sqrt()
    }
}

/// Time of a straight rest-to-rest move by `d` (mm) with top speed `v` and acceleration `a` along
/// the path, each further limited by the per-axis limits: moving along `(dx, dy)` of length `L`, the
/// x axis runs at `v·|dx|/L`, so the path speed may not exceed `vx·L/|dx|` (likewise for y and for
/// the accelerations).
pub fn move_time_xy(d: Point, v: f64, a: f64, speed: &Speed) -> f64 {
    let len = d.length();
    if len <= 0.0 {
        return 0.0;
    }
    let (mut v, mut a) = (v, a);
    if let Some([vx, vy]) = speed.axis_mm_s {
        if d.x != 0.0 {
            v = v.min(vx * len / d.x.abs());
        }
        if d.y != 0.0 {
            v = v.min(vy * len / d.y.abs());
        }
    }
    if let Some([ax, ay]) = speed.axis_accel_mm_s2 {
        if d.x != 0.0 {
            a = a.min(ax * len / d.x.abs());
        }
        if d.y != 0.0 {
            a = a.min(ay * len / d.y.abs());
        }
    }
    move_time(len, v, a)
}

/// Estimated plot time: every segment and pen-up move as a rest-to-rest trapezoid (the HP 7475A class
/// has no look-ahead) within the per-axis limits, a lift and a drop per stroke, and the pen-change time
/// per change of pen.
pub fn plot_time(drawing: &Drawing, speed: &Speed) -> f64 {
    let drawing = &*crate::text::native::lower(drawing);
    let mut t = 0.0;
    let mut pos = Point::ZERO;
    let mut pen: Option<u32> = None;
    for layer in &drawing.layers {
        for path in &layer.paths {
            if pen != Some(layer.pen) {
                t += speed.pen_change_s;
                pen = Some(layer.pen);
            }
            if let Some(s) = path.start() {
                t += move_time_xy(s - pos, speed.pen_up_mm_s, speed.accel_mm_s2, speed);
            }
            t += 2.0 * speed.pen_lift_s;
            for w in path.points.windows(2) {
                t += move_time_xy(w[1] - w[0], speed.pen_down_mm_s, speed.accel_mm_s2, speed);
            }
            if let Some(e) = path.end() {
                pos = e;
            }
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_and_triangle_by_hand() {
        // v = 100 mm/s, a = 1000 mm/s²: reaching v takes 0.1 s over 5 mm; a 100 mm move is
        // 5 + 90 + 5 mm: 0.1 + 0.9 + 0.1 = 1.1 s.
        assert!((move_time(100.0, 100.0, 1000.0) - 1.1).abs() < 1e-12);
        // A 2.5 mm move never reaches v: 1.25 mm up in √(2·1.25/1000) = 0.05 s, twice.
        assert!((move_time(2.5, 100.0, 1000.0) - 0.1).abs() < 1e-12);
        // At exactly v²/a = 10 mm both formulas agree: 0.2 s.
        assert!((move_time(10.0, 100.0, 1000.0) - 0.2).abs() < 1e-12);
    }
}
