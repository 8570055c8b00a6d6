//! The one flattener: (rational) Bézier segments to polylines within a guaranteed tolerance, with
//! segment counts close to the optimum.
//!
//! # Guarantee
//!
//! Every point of the exact curve lies within `tolerance` of the polyline, and every point of the
//! polyline within `tolerance` of the curve; the polyline starts and ends exactly at the curve's end
//! points, and its vertices lie on the curve. This holds because every chord is *verified* before it is
//! emitted, against the piece of curve it replaces, with a rigorous bound:
//!
//! * The piece over `[a, b]` is re-expressed exactly as a Bézier curve `Q0 … Qn` (Hermite data for
//!   polynomial pieces, blossoms or de Casteljau subdivision for rational ones) and written in the chord's frame:
//!   `p(t)` the signed distance from the chord's line and `s(t)` the position along it. Both are
//!   (rational) Bernstein polynomials whose coefficients are those of the control points.
//! * The distance from a curve point to the chord segment is at most `√(p² + o²)`, where `o` is how far
//!   `s` leaves `[0, L]`. For cubics and quadratics `max |p|` and the overshoot are computed exactly
//!   from the roots of the derivative; for conics `max |p| = w·|p1|/(1 + w)` in standard form; for
//!   rational cubics `|p| ≤ max |Σ wᵢpᵢBᵢ| / min wᵢ` (the numerator bounded as for polynomial cubics);
//!   for any other degree or weights a branch-and-bound on the Bernstein coefficients (the convex-hull
//!   property bounds each subinterval from above, the end values from below) decides conservatively.
//!   With positive weights the overshoot of rational pieces is bounded by their control points' hull.
//! * Because `s` runs continuously from 0 to `L`, every chord point has a curve point over it, so the
//!   bound also holds from the polyline to the curve (the distance is Hausdorff in both directions).
//!
//! A chord that fails is split into as many pieces as its deviation asks for, and each piece is
//! verified again, so the guarantee does not depend on how well the points were placed. (The one
//! exception: a bound that overflows, which needs coordinates beyond about 1e150 mm.)
//!
//! # Placement
//!
//! For a smooth arc of curvature `κ`, a chord of length `ℓ` deviates by `κℓ²/8`; equal deviations of
//! `ε` need `N* = (1/√(8ε)) ∫ √κ ds` chords. The flattener integrates the density
//! `√κ · |dB/dt| = √(|B' × B''| / |B'|)` over the parameter by adaptive Simpson quadrature — the idea
//! of Levien's parabola method ("Flattening quadratic Béziers", 2019), applied to the exact density
//! of the curve instead of a parabola approximation, so it works alike for every degree and for
//! rational curves — and places chords in two passes:
//!
//! 1. `⌈∫ / √(8ε)⌉` chords at equal steps of the integral. Each one's deviation `e` says what
//!    it is really worth, `(e/ε)^½` chords of deviation `ε` (deviation grows with the square of the
//!    length): the leading-order estimate is off by up to a third where the curvature changes fast,
//!    and that is what this measures.
//! 2. If any chord of pass 1 failed, or their worths add up to fewer chords, `⌈W / 0.98⌉` chords at
//!    equal steps of the measured worth `W` (linear within each chord of pass 1).
//!
//! Pass 1 estimates deviations with a cheaper formula (exact in the common case, see
//! `Cubic::estimate_sq`); only the chords of the last pass are verified with the bound, and the few
//! that fail are split into as many equal parameter steps as their deviation asks for. No chord's
//! placement depends on the verification of the one before, so the processor overlaps the work of
//! neighbouring chords (a walk that planned each chord after verifying the last took 1.7 times as
//! long, for 2 % fewer chords). Because pass 1 corrects the placement of every chord, a curve
//! worth many chords needs only a coarse integral (9 density samples; 17 for a curve worth fewer
//! than 24 chords, whose chords each span much of it).

mod pieces;

use super::bezier::de_casteljau;
use super::{BezierPath, Segment};
use crate::geom::{Point, Polyline};
use glam::DVec3;
use pieces::{Conic, Cubic, General, Piece, Quad, RationalCubic};

/// The second pass plans `⌈W / margin⌉` chords for a measured worth of `W` tolerance-sized chords:
/// slightly more than `W`, so that few of them fail (see the module docs).
const SECOND_PASS_MARGIN: f64 = 0.98;
/// Fraction of the predicted longest chord taken when a failed chord is split.
const STEP_SAFETY: f64 = 0.97;
/// How often a failed chord's pieces may be split again (each split cuts a piece into as many as
/// its deviation asks for, so a second level is already rare).
const SPLIT_DEPTH: u32 = 24;
/// A curve worth at least this many chords is integrated on a coarser grid (see `integrate`).
const FINE_BELOW: f64 = 24.0;
/// Leaf accuracy of the density quadrature, in chords.
const QUADRATURE_ACCURACY: f64 = 1.0;
/// Relative slack against rounding when a bound is compared with the tolerance.
const ROUNDING_SLACK: f64 = 1.0 - 1e-9;

/// Flattens a path into one polyline within `tolerance` mm (see the module docs for the guarantee).
///
/// A tolerance that is not a positive finite number is replaced by the default 0.05 mm; the callers
/// that take tolerances from users validate them first.
pub fn flatten_path(path: &BezierPath, tolerance: f64) -> Polyline {
    let tol = if tolerance.is_finite() && tolerance > 0.0 { tolerance } else { 0.05 };
    let mut f = Flattener::new(tol);
    let mut out = Polyline::default();
    f.flatten_path_into(path, &mut out.points);
    out
}

/// A reusable flattener: holds the tolerance and scratch buffers, so flattening many curves does not
/// allocate per curve.
#[derive(Clone, Debug)]
pub struct Flattener {
    tolerance: f64,
    unit: f64,
    /// `1 / unit`, so the per-chord planning multiplies instead of dividing.
    inv_unit: f64,
    ts: Vec<f64>,
    cs: Vec<f64>,
    /// `dt/dc` over each quadrature interval `ts[k]..ts[k + 1]` (infinite where the integral does
    /// not grow, which sends a value there to the interval's end), so `place` does not divide.
    dt_dc: Vec<f64>,
    /// Scratch: the chord ends of a pass, the integral values planned for them, and the running
    /// sum of the chords' weights.
    knots: Vec<Knot>,
    plan: Vec<f64>,
    weights: Vec<f64>,
    /// When recording, the parameter of every vertex emitted (see [`Flattener::flatten_segment_params`]).
    params: Option<Vec<f64>>,
}

impl Flattener {
    /// A flattener for `tolerance` mm (must be positive and finite; see [`flatten_path`]).
    pub fn new(tolerance: f64) -> Flattener {
        Flattener {
            tolerance,
            unit: (8.0 * tolerance).sqrt(),
            inv_unit: 1.0 / (8.0 * tolerance).sqrt(),
            ts: Vec::new(),
            cs: Vec::new(),
            dt_dc: Vec::new(),
            knots: Vec::new(),
            plan: Vec::new(),
            weights: Vec::new(),
            params: None,
        }
    }

    /// The tolerance in mm.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Appends the flattened path to `out`: its start point (unless `out` already ends there), then
    /// the vertices of every segment.
    pub fn flatten_path_into(&mut self, path: &BezierPath, out: &mut Vec<Point>) {
        for seg in &path.segments {
            let start = seg.start();
            if out.last() != Some(&start) {
                out.push(start);
            }
            self.flatten_segment(seg, out);
        }
    }

    /// Appends the vertices after the start point of one segment, ending exactly at its end point.
    pub fn flatten_segment(&mut self, seg: &Segment, out: &mut Vec<Point>) {
        match seg {
            Segment::Poly(b) => match b.points.len() {
                0 | 1 => {}
                2 => out.push(b.points[1]),
                3 => self.flatten_quad([b.points[0], b.points[1], b.points[2]], out),
                4 => self.flatten_cubic([b.points[0], b.points[1], b.points[2], b.points[3]], out),
                _ => {
                    let h: Vec<DVec3> = b.points.iter().map(|p| p.extend(1.0)).collect();
                    self.run(&General::new(h), out)
                }
            },
            Segment::Rational(r) => {
                let h = r.homogeneous();
                match h[..] {
                    [h0, h1, h2] if h.iter().all(|q| q.z > 0.0) => self.run(&Conic::new([h0, h1, h2]), out),
                    [h0, h1, h2, h3] if h.iter().all(|q| q.z > 0.0) => {
                        self.run(&RationalCubic::new([h0, h1, h2, h3]), out)
                    }
                    _ => self.run(&General::new(h), out),
                }
            }
        }
    }

    /// As [`Flattener::flatten_segment`], also returning the curve parameter of every appended vertex
    /// (so a caller can find the vertex's preimage, such as the 3D point of a projected curve).
    pub fn flatten_segment_params(&mut self, seg: &Segment, out: &mut Vec<Point>) -> Vec<f64> {
        self.params = Some(Vec::new());
        self.flatten_segment(seg, out);
        let p = self.params.take().unwrap_or_default();
        // Segments of degree 1 emit their end point without the walk.
        if p.is_empty() && matches!(seg, Segment::Poly(b) if b.points.len() == 2) {
            return vec![1.0];
        }
        p
    }

    /// Flattens a cubic Bézier `p0 … p3`, appending every vertex after `p0`.
    pub fn flatten_cubic(&mut self, p: [Point; 4], out: &mut Vec<Point>) {
        self.run(&Cubic::new(p), out)
    }

    /// Flattens a quadratic Bézier `p0 … p2`, appending every vertex after `p0`.
    pub fn flatten_quad(&mut self, p: [Point; 3], out: &mut Vec<Point>) {
        self.run(&Quad::new(p), out)
    }

    /// Places chords along the curve in two passes of planning and verifying, and splits the few
    /// chords that still fail (see the module documentation). Neither pass has a dependency from one
    /// chord to the next, so the processor overlaps their work; a walk that moved each next chord
    /// after verifying the last spent most of its time waiting.
    fn run<P: Piece>(&mut self, piece: &P, out: &mut Vec<Point>) {
        self.integrate(piece);
        let total = *self.cs.last().unwrap_or(&0.0);
        let tol = self.tolerance * ROUNDING_SLACK;
        let tol2 = tol * tol;
        let mut knots = std::mem::take(&mut self.knots);
        let mut plan = std::mem::take(&mut self.plan);
        let mut weights = std::mem::take(&mut self.weights);

        // Pass 1: the fewest chords of at most one unit of the density integral, at equal steps.
        let n1 = chord_count(total * self.inv_unit);
        let step = total / n1 as f64;
        plan.clear();
        plan.extend((1..n1).map(|k| k as f64 * step));
        self.place(piece, &plan, &mut knots);

        // How many chords of exactly the tolerance each one is worth: its deviation grows with the
        // square of its length, so (e/ε)^½ = (e²/ε²)^¼. (Single precision: it is only a plan.)
        weights.clear();
        weights.push(0.0);
        let (mut all_fit, mut w) = (true, 0.0f64);
        for pair in knots.windows(2) {
            let (num, den) = piece.estimate_sq(&pair[0], &pair[1], tol);
            all_fit &= num <= tol2 * den;
            let r = f64::from(((num / (tol2 * den)) as f32).sqrt().sqrt());
            w += if r.is_finite() { r } else { 1.0 };
            weights.push(w);
        }
        let n2 = chord_count(w / SECOND_PASS_MARGIN);
        if !all_fit || n2 + 1 < knots.len() {
            // Pass 2: equal steps of that measure, mapped into the integral linearly within each
            // chord of pass 1 (whose ends sit at `c_k`, the integral planned for them).
            // Chord by chord, each placing the targets that fall in it (a target past the last
            // chord, by rounding, would be the end point, which `place` adds anyway).
            plan.clear();
            let step2 = w / n2 as f64;
            let (mut k, mut target) = (1usize, step2);
            for (pair, ws) in knots.windows(2).zip(weights.windows(2)) {
                let (w0, w1) = (ws[0], ws[1]);
                if w1 <= w0 {
                    continue;
                }
                let slope = (pair[1].c - pair[0].c) / (w1 - w0);
                while k < n2 && target < w1 {
                    plan.push(pair[0].c + (target - w0) * slope);
                    k += 1;
                    target = k as f64 * step2;
                }
            }
            self.place(piece, &plan, &mut knots);
        }
        for pair in knots.windows(2) {
            let (num, den) = piece.deviation_sq(&pair[0], &pair[1], tol);
            if num > tol2 * den {
                self.split(piece, pair[0], pair[1], (num, den), tol, out, SPLIT_DEPTH);
            }
            self.emit(out, &pair[1]);
        }
        self.knots = knots;
        self.plan = plan;
        self.weights = weights;
    }

    /// Replaces `knots` by the curve's start, the points where the cumulative integral reaches each
    /// value of `plan` (non-decreasing), and its end; repeated parameters are dropped. The integral
    /// is inverted linearly between its samples, the search moving forward only, since the plan
    /// does.
    fn place<P: Piece>(&self, piece: &P, plan: &[f64], knots: &mut Vec<Knot>) {
        knots.clear();
        knots.push(piece.at(0.0));
        // Sample `i` of the integral: `cs[i]` at parameter `ts[i]`; `dt_dc[i]` the slope after it.
        let cs = &self.cs[..];
        let n = cs.len();
        let (ts, dt_dc) = (&self.ts[..n], &self.dt_dc[..n.saturating_sub(1)]);
        let (mut k, mut last) = (0usize, 0.0f64);
        for &c in plan {
            while k + 1 < n && cs[k + 1] < c {
                k += 1;
            }
            if k + 1 >= n {
                // At or past the end point, as is every later value.
                break;
            }
            // Here `cs[k] < c` (the plan starts above 0), and an interval over which the integral
            // does not grow has an infinite slope, so it gives its end, as does a NaN. A
            // comparison rather than `min`, whose NaN handling costs more on every knot.
            let t = ts[k] + (c - cs[k]) * dt_dc[k];
            let t1 = ts[k + 1];
            let t = if t < t1 { t } else { t1 };
            if t > last && t < 1.0 {
                knots.push(Knot { c, ..piece.at(t) });
                last = t;
            }
        }
        knots.push(Knot { c: *cs.last().unwrap_or(&0.0), ..piece.at(1.0) });
    }

    fn emit(&mut self, out: &mut Vec<Point>, k: &Knot) {
        out.push(k.p);
        if let Some(p) = self.params.as_mut() {
            p.push(k.t);
        }
    }

    /// Emits the vertices strictly between `a` and `b` that make every chord between them fit, given
    /// the deviation `dev` of the chord `a b`: as many equal parameter steps as that deviation asks
    /// for (it grows with the square of the length), and any step that still fails is split again.
    #[allow(clippy::too_many_arguments)]
    fn split<P: Piece>(
        &mut self,
        piece: &P,
        a: Knot,
        b: Knot,
        dev: (f64, f64),
        tol: f64,
        out: &mut Vec<Point>,
        depth: u32,
    ) {
        let tol2 = tol * tol;
        let e2 = dev.0 / dev.1;
        if !e2.is_finite() || depth == 0 {
            // Only coordinates beyond 1e150 mm overflow the bound; nothing finer can be done.
            return;
        }
        // Pieces of about the tolerance at once (deviation grows with the square of the length),
        // so that splitting rarely goes a second level deep.
        let m = ((e2 / tol2).sqrt().sqrt() / STEP_SAFETY).ceil().clamp(2.0, (1 << 20) as f64) as usize;
        let mut prev = a;
        for i in 1..=m {
            let k = if i == m { b } else { piece.at(a.t + (b.t - a.t) * (i as f64 / m as f64)) };
            let (num, den) = piece.deviation_sq(&prev, &k, tol);
            if num > tol2 * den && depth > 0 && k.t - prev.t > 1e-15 {
                self.split(piece, prev, k, (num, den), tol, out, depth - 1);
            }
            if i < m {
                self.emit(out, &k);
            }
            prev = k;
        }
    }

    /// Fills `ts`/`cs` with the cumulative density integral by adaptive Simpson quadrature.
    fn integrate<P: Piece>(&mut self, piece: &P) {
        self.ts.clear();
        self.cs.clear();
        self.ts.push(0.0);
        self.cs.push(0.0);
        let tol = QUADRATURE_ACCURACY * self.unit;
        // The density at every eighth of the parameter range. A curve worth many chords is then
        // integrated from halves (these samples are their first subdivision): pass 1 measures and
        // corrects the placement of every one of its many chords anyway. A curve worth few chords,
        // whose chords each span much of it, is integrated from quarters, one level finer.
        let f8: [f64; 9] = std::array::from_fn(|k| piece.density(k as f64 / 8.0));
        let simpson = |a: f64, b: f64, fa: f64, fm: f64, fb: f64| (b - a) / 6.0 * (fa + 4.0 * fm + fb);
        let coarse: f64 = (0..4)
            .map(|i| simpson(i as f64 / 4.0, (i + 1) as f64 / 4.0, f8[2 * i], f8[2 * i + 1], f8[2 * i + 2]))
            .sum();
        let start = if coarse * self.inv_unit >= FINE_BELOW { 2 } else { 4 };
        for i in 0..start {
            let (a, b) = (i as f64 / start as f64, (i + 1) as f64 / start as f64);
            let k = 8 / start;
            let (fa, fm, fb) = (f8[k * i], f8[k * i + k / 2], f8[k * i + k]);
            let inner = (start == 2).then(|| (f8[k * i + 1], f8[k * i + 3]));
            self.simpson(piece, a, b, fa, fm, fb, simpson(a, b, fa, fm, fb), tol, 10, inner);
        }
        self.dt_dc.clear();
        for k in 0..self.ts.len() - 1 {
            let (dt, dc) = (self.ts[k + 1] - self.ts[k], self.cs[k + 1] - self.cs[k]);
            self.dt_dc.push(if dc > 0.0 { dt / dc } else { f64::INFINITY });
        }
    }

    /// One adaptive Simpson step over `[a, b]` (`whole` its one-interval value): halves it, with the
    /// quarter-point densities `inner` if the caller has them, and recurses where the halves
    /// disagree with `whole`.
    #[allow(clippy::too_many_arguments)]
    fn simpson<P: Piece>(
        &mut self,
        piece: &P,
        a: f64,
        b: f64,
        fa: f64,
        fm: f64,
        fb: f64,
        whole: f64,
        tol: f64,
        depth: u32,
        inner: Option<(f64, f64)>,
    ) {
        let m = 0.5 * (a + b);
        let (flm, frm) =
            inner.unwrap_or_else(|| (piece.density(0.5 * (a + m)), piece.density(0.5 * (m + b))));
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        let sum = left + right;
        if depth == 0 || (sum - whole).abs() <= 15.0 * tol || !sum.is_finite() {
            let c = *self.cs.last().unwrap_or(&0.0);
            let (left, right) = if sum.is_finite() { (left, right) } else { (0.0, 0.0) };
            self.ts.push(m);
            self.cs.push(c + left);
            self.ts.push(b);
            self.cs.push(c + left + right);
        } else {
            self.simpson(piece, a, m, fa, flm, fm, left, tol, depth - 1, None);
            self.simpson(piece, m, b, fm, frm, fb, right, tol, depth - 1, None);
        }
    }
}

/// `⌈x⌉` chords for a worth of `x` (at least one; slightly below an integer counts as it, against
/// rounding), with a cast, as `ceil` is a library call on baseline x86-64.
fn chord_count(x: f64) -> usize {
    let x = x - 1e-9;
    if x > 0.0 && x < 1e6 {
        x as usize + 1
    } else if x >= 1e6 {
        1_000_000
    } else {
        1
    }
}

/// A point of the curve with its parameter, (for polynomial pieces) its derivative, and the
/// density integral planned for it (0 where none was).
#[derive(Clone, Copy, Debug)]
struct Knot {
    t: f64,
    c: f64,
    p: Point,
    d: Point,
}

/// Evaluates a polynomial control polygon (re-exported for tests and benches that need it).
pub fn eval_polygon(points: &[Point], t: f64) -> Point {
    de_casteljau(points, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn high_degree_curves_hold_the_tolerance() {
        // A degree-19 Bézier (its control points past the stack buffers), checked by dense sampling.
        let pts: Vec<Point> =
            (0..20).map(|i| Point::new(i as f64 * 5.0, if i % 2 == 0 { 0.0 } else { 40.0 })).collect();
        let seg = Segment::Poly(super::super::Bezier::new(pts.clone()).expect("valid"));
        let pl = flatten_path(&BezierPath::new(vec![seg]), 0.02);
        let mut worst = 0.0f64;
        for i in 0..=4000 {
            let p = eval_polygon(&pts, i as f64 / 4000.0);
            let d = pl
                .points
                .windows(2)
                .map(|w| {
                    let ab = w[1] - w[0];
                    let t = ((p - w[0]).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
                    (w[0] + ab * t - p).length()
                })
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
        assert!(worst <= 0.02 * (1.0 + 1e-9), "{worst}");
    }

    #[test]
    fn extreme_coordinates_end_at_the_end_point() {
        // Bounds that overflow (1e200 mm) or underflow (1e-200 mm) must still end, at the end point.
        for s in [1e200, 1e-200] {
            let p = [
                Point::new(0.0, 0.0),
                Point::new(s, 2.0 * s),
                Point::new(2.0 * s, -s),
                Point::new(3.0 * s, s),
            ];
            let mut out = vec![p[0]];
            Flattener::new(0.01).flatten_cubic(p, &mut out);
            assert_eq!(out.last(), Some(&p[3]));
            assert!(out.len() < 1_000_000);
        }
    }

    #[test]
    fn quarter_circle_needs_the_sagitta_count() {
        let arcs =
            super::super::RationalBezier::circle_arc(Point::ZERO, 30.0, 0.0, std::f64::consts::FRAC_PI_2);
        let path = BezierPath::new(arcs.into_iter().map(Segment::Rational).collect());
        let pl = flatten_path(&path, 0.05);
        // Sagitta r(1 - cos(θ/2)) ≤ ε gives θ ≤ 2 acos(1 - ε/r); the optimum count over 90°:
        let theta = 2.0 * (1.0f64 - 0.05 / 30.0).acos();
        let optimum = (std::f64::consts::FRAC_PI_2 / theta).ceil() as usize;
        let n = pl.segment_count();
        assert!(n >= optimum && n <= optimum + optimum / 8 + 1, "{n} vs {optimum}");
    }
}
