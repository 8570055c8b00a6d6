//! Dashing: a stroke cut into the dashes of a pattern, as SVG's `stroke-dasharray` and a drawing's
//! dashed hidden lines have it.

use crate::geom::{Point, Polyline};

/// Cuts `path` into the dashes of `pattern` (alternating dash and gap lengths, in the path's units,
/// repeated; an odd-length pattern is repeated twice over, as SVG does), starting `offset` into the
/// pattern. Each dash follows the path through its vertices, so a dash across a corner turns the
/// corner. Zero-length dashes give no stroke; a pattern whose lengths are all zero, negative or not
/// finite leaves the path whole (SVG renders it solid).
///
/// Dash boundaries are found by walking the path's arc length once, so the work is linear in the
/// number of vertices plus dashes; the pieces' lengths add up to the pattern's on-lengths exactly
/// (up to rounding), because each boundary is placed by interpolation on the segment where its arc
/// length falls.
///
/// ```
/// use penplot::geom::{Point, Polyline};
/// // An L of 10 + 10 mm, dashes of 4 with gaps of 2: the second dash turns the corner.
/// let l = Polyline::new(vec![Point::new(0.0, 0.0), Point::new(10.0, 0.0), Point::new(10.0, 10.0)]);
/// let dashes = penplot::ops::dash::dash(&l, &[4.0, 2.0], 0.0);
/// assert_eq!(dashes.len(), 4); // 0–4, 6–10, 12–16, 18–20
/// assert_eq!(dashes[1].points, vec![Point::new(6.0, 0.0), Point::new(10.0, 0.0)]);
/// assert_eq!(dashes[2].points, vec![Point::new(10.0, 2.0), Point::new(10.0, 6.0)]);
/// let on: f64 = dashes.iter().map(|d| d.length()).sum();
/// assert!((on - 14.0).abs() < 1e-12);
/// ```
pub fn dash(path: &Polyline, pattern: &[f64], offset: f64) -> Vec<Polyline> {
    dash_with(path, pattern, offset, false)
}

/// [`dash`], but a zero-length dash comes out as a dot: a polyline of two equal points where the
/// dash falls (SVG draws one with round and square caps; with butt caps it draws nothing, which is
/// what [`dash`] gives).
///
/// ```
/// use penplot::geom::{Point, Polyline};
/// let line = Polyline::new(vec![Point::new(0.0, 0.0), Point::new(10.0, 0.0)]);
/// let dots = penplot::ops::dash::dash_keeping_dots(&line, &[0.0, 4.0], 0.0);
/// let at: Vec<f64> = dots.iter().map(|d| d.points[0].x).collect();
/// assert_eq!(at, [0.0, 4.0, 8.0]);
/// assert!(dots.iter().all(|d| d.points.len() == 2 && d.points[0] == d.points[1]));
/// ```
pub fn dash_keeping_dots(path: &Polyline, pattern: &[f64], offset: f64) -> Vec<Polyline> {
    dash_with(path, pattern, offset, true)
}

fn dash_with(path: &Polyline, pattern: &[f64], offset: f64, dots: bool) -> Vec<Polyline> {
    let mut pat: Vec<f64> = pattern.to_vec();
    if pat.len() % 2 == 1 {
        pat.extend_from_slice(pattern);
    }
    let period: f64 = pat.iter().sum();
    if pat.is_empty() || pat.iter().any(|v| !v.is_finite() || *v < 0.0) || period <= 0.0 {
        return vec![path.clone()];
    }
    let total = path.length();
    if total.is_nan() || total <= 0.0 {
        return Vec::new();
    }
    // Where in the pattern the path starts: index and the length left of that entry.
    let mut phase = offset.rem_euclid(period);
    let mut k = 0;
    // A zero-length dash exactly where the path starts is passed over here: a dot there.
    let mut start_dot = false;
    while phase >= pat[k] && pat[k] >= 0.0 {
        start_dot |= dots && k % 2 == 0 && pat[k] == 0.0 && phase == 0.0;
        phase -= pat[k];
        k = (k + 1) % pat.len();
        if k == 0 && phase <= 0.0 {
            break;
        }
    }
    let mut left = pat[k] - phase;
    let mut out = Vec::new();
    if start_dot {
        out.push(Polyline::new(vec![path.points[0], path.points[0]]));
    }
    let mut current: Vec<Point> = Vec::new();
    if k % 2 == 0 {
        current.push(path.points[0]);
    }
    // Guard: at most this many dashes (a 1e-9 pattern over a kilometre would be billions).
    let budget = 10_000_000usize;
    for w in path.points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = a.distance(b);
        let mut at = 0.0;
        while len - at > left {
            at += left;
            let p = a.lerp(b, at / len);
            if k % 2 == 0 {
                if current.last() != Some(&p) {
                    current.push(p);
                }
                if current.len() >= 2 && out.len() < budget {
                    out.push(Polyline::new(std::mem::take(&mut current)));
                } else if dots && current.len() == 1 && out.len() < budget {
                    out.push(Polyline::new(vec![p, p]));
                }
                current.clear();
            } else {
                current.clear();
                current.push(p);
            }
            k = (k + 1) % pat.len();
            left = pat[k];
            if out.len() >= budget {
                return out;
            }
        }
        left -= len - at;
        if k % 2 == 0 && current.last() != Some(&b) {
            current.push(b);
        }
    }
    if k % 2 == 0 && current.len() >= 2 {
        out.push(Polyline::new(current));
    }
    out.retain(|d| d.length() > 0.0 || (dots && d.points.len() == 2));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_odd_patterns_and_degenerate_ones() {
        let line = Polyline::new(vec![Point::new(0.0, 0.0), Point::new(10.0, 0.0)]);
        // Offset 3 into [4, 2]: starts 1 mm into the first dash.
        let d = dash(&line, &[4.0, 2.0], 3.0);
        assert_eq!(d[0].points, vec![Point::new(0.0, 0.0), Point::new(1.0, 0.0)]);
        assert_eq!(d[1].points, vec![Point::new(3.0, 0.0), Point::new(7.0, 0.0)]);
        // [3] is [3, 3]: 0–3, 6–9.
        let d = dash(&line, &[3.0], 0.0);
        assert_eq!(
            d.iter().map(|p| (p.points[0].x, p.points[1].x)).collect::<Vec<_>>(),
            [(0.0, 3.0), (6.0, 9.0)]
        );
        // All-zero and negative patterns draw the line solid.
        assert_eq!(dash(&line, &[0.0, 0.0], 0.0), vec![line.clone()]);
        assert_eq!(dash(&line, &[-1.0, 2.0], 0.0), vec![line.clone()]);
        // A negative offset goes back into the pattern.
        let d = dash(&line, &[4.0, 2.0], -1.0);
        assert_eq!(d[0].points, vec![Point::new(1.0, 0.0), Point::new(5.0, 0.0)]);
    }
}
