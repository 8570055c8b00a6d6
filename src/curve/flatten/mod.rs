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
//! `√κ · |dB/dt| = √(|B' × B''| / |B'|)` over the parameter — the idea of Levien's parabola method
//! ("Flattening quadratic Béziers", 2019), applied to the exact density of the curve instead of a
//! parabola approximation, so it works alike for every degree and for rational curves — and
//! places chords in two passes:
//!
//! 1. `min(⌈∫ / √(8ε)⌉, M)` chords at equal steps of the integral (`M` = 24 for the pieces of
//!    degree up to 3, eight a degree above). Each one's deviation `e` says what it is really worth,
//!    `(e/ε)^½` chords of deviation `ε` (deviation grows with the square of the length): this
//!    corrects both the coarse integral and its leading-order model. The running worth `W(t)` at
//!    the chords' ends is interpolated by a monotone cubic (Fritsch–Carlson), which follows the
//!    worth of a cubic closely from a few dozen measurements, however many chords it needs: the
//!    shape of `W(t)` does not depend on `ε`.
//! 2. If any chord of pass 1 failed, or their worths add up to fewer chords, `⌈W / 0.99⌉` chords at
//!    equal steps of `W`, their parameters read off the interpolant.
//!
//! Pass 1 estimates deviations with a cheaper bound (exact in the common case, see
//! `Cubic::estimate_sq`). The chords of the last pass are verified first with that bound where it
//! holds (no overshoot past the chord's ends), then, for the few it does not clear, with the exact
//! one; the chords that fail are split into as many equal parameter steps as their deviation asks
//! for. No chord's placement depends on the verification of another, so each pass is a few loops
//! over arrays — evaluate every knot, measure every chord — that the compiler vectorises (a walk
//! that planned each chord after verifying the last took 1.7 times as long, for 2 % fewer chords).
//! The integral needs only a fixed grid of 9 density samples (17 for a curve worth fewer than 24
//! chords, whose chords each span much of it), as pass 1 measures every chord it places.

mod pieces;

use super::bezier::de_casteljau;
use super::{BezierPath, Segment};
use crate::geom::{Point, Polyline};
use glam::DVec3;
use pieces::{Conic, Cubic, General, Piece, Quad, RationalCubic};

/// The second pass plans `⌈W / margin⌉` chords for a measured worth of `W` tolerance-sized chords:
/// slightly more than `W`, so that few of them fail (see the module docs).
const SECOND_PASS_MARGIN: f64 = 0.99;
/// Fraction of the predicted longest chord taken when a failed chord is split.
const STEP_SAFETY: f64 = 0.97;
/// How often a failed chord's pieces may be split again (each split cuts a piece into as many as
/// its deviation asks for, so a second level is already rare).
const SPLIT_DEPTH: u32 = 24;
/// The density quadrature's coarse grid, in intervals over the parameter range (even: Simpson
/// panels are pairs of them); a curve worth fewer than `FINE_BELOW` chords gets twice as many.
const COARSE_INTERVALS: usize = 8;
/// See `COARSE_INTERVALS`.
const FINE_BELOW: f64 = 24.0;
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
    /// `1 / √(8ε)`: the density integral over a chord of deviation `ε` on a circle is `√(8ε)`.
    inv_unit: f64,
    ts: Vec<f64>,
    cs: Vec<f64>,
    /// `dt/dc` over each quadrature interval `ts[k]..ts[k + 1]` (infinite where the integral does
    /// not grow, which sends a value there to the interval's end), so inverting does not divide.
    dt_dc: Vec<f64>,
    /// Scratch: for each knot of the first pass, the integral planned for it and the running worth
    /// of the chords up to it.
    marks: Vec<Mark>,
    /// Scratch: the knots of a pass, and a value for each of its chords.
    knots: Knots,
    values: Vec<f64>,
    /// When recording, the parameter of every vertex emitted (see [`Flattener::flatten_segment_params`]).
    params: Option<Vec<f64>>,
}

impl Flattener {
    /// A flattener for `tolerance` mm (must be positive and finite; see [`flatten_path`]).
    ///
    /// ```
    /// use penplot::curve::{Bezier, Flattener, Segment};
    /// use penplot::geom::Point;
    /// // A cubic flattened within 0.01 mm: every vertex lies on the curve, chords stay within ε.
    /// let b = Bezier { points: vec![Point::new(0.0, 0.0), Point::new(30.0, 60.0), Point::new(70.0, -60.0), Point::new(100.0, 0.0)] };
    /// // The segment's points are appended after the start, which the caller has.
    /// let mut pts = vec![b.points[0]];
    /// Flattener::new(0.01).flatten_segment(&Segment::Poly(b.clone()), &mut pts);
    /// assert_eq!(pts.first(), Some(&Point::new(0.0, 0.0)));
    /// assert_eq!(pts.last(), Some(&Point::new(100.0, 0.0)));
    /// assert!(pts.len() > 20);
    /// ```
    pub fn new(tolerance: f64) -> Flattener {
        Flattener {
            tolerance,
            inv_unit: 1.0 / (8.0 * tolerance).sqrt(),
            ts: Vec::new(),
            cs: Vec::new(),
            dt_dc: Vec::new(),
            marks: Vec::new(),
            knots: Knots::default(),
            values: Vec::new(),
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

    /// Places chords along the curve in two passes of planning and measuring, verifies them and
    /// splits the few that fail (see the module documentation). Each pass plans all its knots,
    /// then evaluates them and measures their chords in loops over arrays, with no dependency from
    /// one chord to the next.
    fn run<P: Piece>(&mut self, piece: &P, out: &mut Vec<Point>) {
        self.integrate(piece);
        let total = *self.cs.last().unwrap_or(&0.0);
        let tol = self.tolerance * ROUNDING_SLACK;
        let tol2 = tol * tol;
        let mut marks = std::mem::take(&mut self.marks);
        let mut knots = std::mem::take(&mut self.knots);
        let mut values = std::mem::take(&mut self.values);

        // Pass 1: chords at equal steps of the density integral, at most `piece.marks()` of them,
        // each weighed by how many chords of exactly the tolerance it is worth.
        let n1 = chord_count(total * self.inv_unit).min(piece.marks());
        let step = total / n1 as f64;
        knots.t.clear();
        knots.t.push(0.0);
        let mut cursor = Inverse::new(&self.ts, &self.cs, &self.dt_dc);
        // The step counts in floating point (a conversion from an integer takes several
        // instructions on baseline x86-64).
        let (mut kf, mut last) = (0.0, 0.0);
        for _ in 1..n1 {
            kf += 1.0;
            let Some(t) = cursor.t_at(kf * step) else { break };
            if t > last && t < 1.0 {
                knots.t.push(t);
                last = t;
            }
        }
        knots.t.push(1.0);
        piece.eval_all(&mut knots);
        let all_fit = piece.worths(&knots, tol2, &mut values);
        marks.clear();
        let mut w = 0.0;
        marks.push(Mark { t: 0.0, w, g: 0.0 });
        for (&t, &r) in knots.t[1..].iter().zip(&values) {
            w += r;
            marks.push(Mark { t, w, g: 0.0 });
        }

        // Pass 2: `⌈W / margin⌉` chords at equal steps of the measured worth `W` — unless pass
        // 1's chords all fit and are no more, in which case they are kept.
        let n2 = chord_count(w / SECOND_PASS_MARGIN);
        if !all_fit || n2 + 1 < marks.len() {
            worth_slopes(&mut marks);
            // Written by index into room for all of them: a `push` in the loop, with its call to
            // grow the vector, would make the compiler keep the loop's values in memory.
            knots.t.clear();
            knots.t.resize(n2 + 1, 0.0);
            let ts = &mut knots.t[..];
            let step2 = w / n2 as f64;
            // The target's index counts in floating point, as in pass 1.
            let n2f = n2 as f64;
            let (mut kf, mut target, mut last, mut len) = (1.0, step2, 0.0, 1usize);
            for pair in marks.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                let h = b.w - a.w;
                if h.is_nan() || h <= 0.0 {
                    continue;
                }
                let [c1, c2, c3] = a.interpolant(b);
                // (A target past the last chord, by rounding, would be the end point, which is
                // added anyway.) At most `n2 - 1` targets, so `len < n2` below.
                while kf < n2f && target < b.w {
                    let x = target - a.w;
                    let t = a.t + x * (c1 + x * (c2 + x * c3));
                    if t > last && t < 1.0 {
                        if let Some(slot) = ts.get_mut(len) {
                            *slot = t;
                        }
                        len += 1;
                        last = t;
                    }
                    kf += 1.0;
                    target = kf * step2;
                }
            }
            knots.t.truncate(len);
            knots.t.push(1.0);
            piece.eval_all(&mut knots);
        }

        // Verify every chord, split the ones that fail, emit.
        piece.excess(&knots, tol2, &mut values);
        let mut sink = Sink { out, params: self.params.as_mut() };
        sink.out.reserve(knots.t.len());
        // Runs of chords that fit are copied at once; the rest (and any whose value is not a
        // number) are checked with the exact bound.
        let mut i = 0;
        while i < values.len() {
            let run = values[i..].iter().position(|&x| x > 0.0 || x.is_nan()).unwrap_or(values.len() - i);
            sink.extend(&knots, i + 1..i + 1 + run);
            i += run;
            if i < values.len() {
                let (a, b) = (knots.get(i), knots.get(i + 1));
                let (num, den) = piece.deviation_sq(&a, &b, tol);
                if num > tol2 * den {
                    split(piece, &mut sink, a, b, (num, den), tol, SPLIT_DEPTH);
                }
                sink.emit(&b);
                i += 1;
            }
        }
        self.marks = marks;
        self.knots = knots;
        self.values = values;
    }

    /// Fills `ts`/`cs` with the cumulative density integral on a fixed grid — the eighths of the
    /// parameter range, or the sixteenths for a curve worth fewer than `FINE_BELOW` chords, whose
    /// few chords each span much of it — by composite Simpson quadrature over pairs of grid
    /// intervals (the odd points by the half-panel rule, kept between the panel's ends), and
    /// `dt_dc` with the inverse slopes. The density evaluations are one loop that the compiler
    /// vectorises. The first pass measures every chord it places, so the integral only needs to
    /// place them roughly: an adaptive quadrature gave 0.5 % fewer segments at ε = 0.01 mm and
    /// 0.4 % more at 0.1 mm, for 15–25 % more instructions per curve.
    fn integrate<P: Piece>(&mut self, piece: &P) {
        const N: usize = 2 * COARSE_INTERVALS;
        let coarse_ts: [f64; COARSE_INTERVALS + 1] =
            std::array::from_fn(|k| k as f64 / COARSE_INTERVALS as f64);
        let mut coarse = [0.0; COARSE_INTERVALS + 1];
        piece.densities(&coarse_ts, &mut coarse);
        let mut coarse_cs = [0.0; COARSE_INTERVALS + 1];
        let estimate = cumulative(&coarse, &mut coarse_cs);
        self.ts.clear();
        self.cs.clear();
        if estimate * self.inv_unit >= FINE_BELOW {
            self.ts.extend_from_slice(&coarse_ts);
            self.cs.extend_from_slice(&coarse_cs);
        } else {
            let mid_ts: [f64; COARSE_INTERVALS] = std::array::from_fn(|k| (2 * k + 1) as f64 / N as f64);
            let mut mid = [0.0; COARSE_INTERVALS];
            piece.densities(&mid_ts, &mut mid);
            let f: [f64; N + 1] =
                std::array::from_fn(|k| if k % 2 == 0 { coarse[k / 2] } else { mid[k / 2] });
            let mut cs = [0.0; N + 1];
            cumulative(&f, &mut cs);
            self.ts.extend((0..=N).map(|k| k as f64 / N as f64));
            self.cs.extend_from_slice(&cs);
        }
        let h = 1.0 / (self.ts.len() - 1) as f64;
        self.dt_dc.clear();
        self.dt_dc.extend(self.cs.windows(2).map(|w| {
            let dc = w[1] - w[0];
            if dc > 0.0 {
                h / dc
            } else {
                f64::INFINITY
            }
        }));
    }
}

/// The integral over `[0, 1]` of the density sampled at the `M` (odd) points of a uniform grid, by
/// composite Simpson quadrature over pairs of intervals, and the cumulative integral at every grid
/// point into `cs` (the odd points by the half-panel rule `h/12·(5f₀ + 8f₁ − f₂)`, kept between the
/// panel's ends). A density that is not a number, or a panel that overflows, counts as nothing.
/// (Arrays of a fixed size, so that the loop unrolls without bounds checks.)
fn cumulative<const M: usize>(f: &[f64; M], cs: &mut [f64; M]) -> f64 {
    let h = 1.0 / (M - 1) as f64;
    let mut c = 0.0;
    for p in 0..(M - 1) / 2 {
        let (f0, f1, f2) = (f[2 * p], f[2 * p + 1], f[2 * p + 2]);
        let whole = h / 3.0 * (f0 + 4.0 * f1 + f2);
        let whole = if (0.0..f64::MAX).contains(&whole) { whole } else { 0.0 };
        let half = h / 12.0 * (5.0 * f0 + 8.0 * f1 - f2);
        let half = if half > 0.0 {
            if half < whole {
                half
            } else {
                whole
            }
        } else {
            0.0
        };
        cs[2 * p + 1] = c + half;
        c += whole;
        cs[2 * p + 2] = c;
    }
    c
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

/// The inverse of the cumulative density integral sampled at the quadrature's points, searched
/// forward only: the values asked of it never decrease.
struct Inverse<'a> {
    ts: &'a [f64],
    cs: &'a [f64],
    dt_dc: &'a [f64],
    k: usize,
}

impl<'a> Inverse<'a> {
    fn new(ts: &'a [f64], cs: &'a [f64], dt_dc: &'a [f64]) -> Inverse<'a> {
        let n = cs.len().min(ts.len());
        let dt_dc = &dt_dc[..n.saturating_sub(1).min(dt_dc.len())];
        Inverse { ts: &ts[..n], cs: &cs[..n], dt_dc, k: 0 }
    }

    /// The parameter where the integral reaches `c > 0` (linear between samples), or `None` at or
    /// past the end point.
    #[inline(always)]
    fn t_at(&mut self, c: f64) -> Option<f64> {
        let n = self.dt_dc.len();
        while self.k < n && self.cs[self.k + 1] < c {
            self.k += 1;
        }
        let k = self.k;
        if k >= n {
            return None;
        }
        // Here `cs[k] < c`, and an interval over which the integral does not grow has an infinite
        // slope, so it gives its end, as does a NaN. A comparison rather than `min`, whose NaN
        // handling costs more on every knot.
        let t = self.ts[k] + (c - self.cs[k]) * self.dt_dc[k];
        let t1 = self.ts[k + 1];
        Some(if t < t1 { t } else { t1 })
    }
}

/// A knot of the first pass: its parameter `t`, the running worth `w` of the chords up to it, and
/// (once [`worth_slopes`] has run) the slope `g = dt/dw` of an interpolant through them.
#[derive(Clone, Copy, Debug)]
struct Mark {
    t: f64,
    w: f64,
    g: f64,
}

impl Mark {
    /// The cubic Hermite interpolant of `t` over `w` from this mark to `b` (whose worth must be
    /// greater): `[c1, c2, c3]` with `t = self.t + x (c1 + x (c2 + x c3))` at the worth `x` past
    /// this mark, matching both marks' parameters and slopes.
    #[inline(always)]
    fn interpolant(self, b: Mark) -> [f64; 3] {
        let inv_h = 1.0 / (b.w - self.w);
        let secant = (b.t - self.t) * inv_h;
        let c2 = (3.0 * secant - 2.0 * self.g - b.g) * inv_h;
        let c3 = (self.g + b.g - 2.0 * secant) * inv_h * inv_h;
        [self.g, c2, c3]
    }
}

/// Sets the slopes of the first pass's marks for a monotone cubic Hermite interpolant of `t`
/// over `w` (Fritsch and Carlson, "Monotone piecewise cubic interpolation", SIAM J. Numer. Anal.
/// 17, 1980): at an inner mark the harmonic mean of the secants on either side, at least 0 and at
/// most twice the smaller, which keeps every piece monotone; at the ends the one secant. The worth
/// grows smoothly along the curve, so this places the second pass's chords far better than
/// straight lines between the marks would, from a first pass of fewer, longer chords.
fn worth_slopes(marks: &mut [Mark]) {
    let n = marks.len();
    if n < 2 {
        return;
    }
    // With `dt`, `dw` the steps on either side, 2 / (dw₀/dt₀ + dw₁/dt₁) without the divisions.
    for i in 1..n - 1 {
        let (dt0, dw0) = (marks[i].t - marks[i - 1].t, marks[i].w - marks[i - 1].w);
        let (dt1, dw1) = (marks[i + 1].t - marks[i].t, marks[i + 1].w - marks[i].w);
        let g = 2.0 * dt0 * dt1 / (dw0 * dt1 + dw1 * dt0);
        marks[i].g = if g.is_finite() { g } else { 0.0 };
    }
    let end_slope = |a: Mark, b: Mark| {
        let g = (b.t - a.t) / (b.w - a.w);
        if g.is_finite() {
            g
        } else {
            0.0
        }
    };
    marks[0].g = end_slope(marks[0], marks[1]);
    marks[n - 1].g = end_slope(marks[n - 2], marks[n - 1]);
}

/// Where the vertices go: the polyline, and when recording, their parameters.
struct Sink<'o> {
    out: &'o mut Vec<Point>,
    params: Option<&'o mut Vec<f64>>,
}

impl Sink<'_> {
    /// Emits the knots `range` of `k`.
    fn extend(&mut self, k: &Knots, range: std::ops::Range<usize>) {
        let (px, py) = (&k.px[range.clone()], &k.py[range.clone()]);
        self.out.extend(px.iter().zip(py).map(|(&x, &y)| Point::new(x, y)));
        if let Some(p) = self.params.as_mut() {
            p.extend_from_slice(&k.t[range]);
        }
    }

    /// Emits one knot.
    #[inline(always)]
    fn emit(&mut self, k: &Knot) {
        self.out.push(k.p);
        if let Some(p) = self.params.as_mut() {
            p.push(k.t);
        }
    }
}

/// Emits the vertices strictly between `a` and `b` that make every chord between them fit, given
/// the deviation `dev` of the chord `a b`: as many equal parameter steps as that deviation asks for
/// (it grows with the square of the length), and any step that still fails is split again.
#[inline(never)]
fn split<P: Piece>(piece: &P, sink: &mut Sink<'_>, a: Knot, b: Knot, dev: (f64, f64), tol: f64, depth: u32) {
    let tol2 = tol * tol;
    let e2 = dev.0 / dev.1;
    if !e2.is_finite() || depth == 0 {
        // Only coordinates beyond 1e150 mm overflow the bound; nothing finer can be done.
        return;
    }
    // Pieces of about the tolerance at once (deviation grows with the square of the length), so
    // that splitting rarely goes a second level deep.
    let m = ((e2 / tol2).sqrt().sqrt() / STEP_SAFETY).ceil().clamp(2.0, (1 << 20) as f64) as usize;
    let mut prev = a;
    for i in 1..=m {
        let k = if i == m { b } else { piece.at(a.t + (b.t - a.t) * (i as f64 / m as f64)) };
        let (num, den) = piece.deviation_sq(&prev, &k, tol);
        if num > tol2 * den && k.t - prev.t > 1e-15 {
            split(piece, sink, prev, k, (num, den), tol, depth - 1);
        }
        if i < m {
            sink.emit(&k);
        }
        prev = k;
    }
}

/// The knots of a pass, as a structure of arrays (parameters, points, derivatives), so that a
/// piece can evaluate and measure them in loops that the compiler vectorises.
#[derive(Clone, Debug, Default)]
pub(super) struct Knots {
    pub(super) t: Vec<f64>,
    pub(super) px: Vec<f64>,
    pub(super) py: Vec<f64>,
    pub(super) dx: Vec<f64>,
    pub(super) dy: Vec<f64>,
}

impl Knots {
    /// Makes room for as many points and derivatives as there are parameters (their values
    /// unspecified; the vectors only grow, so that this is rarely more than a comparison). The
    /// knots are the first `t.len()` entries.
    pub(super) fn resize(&mut self) {
        let n = self.t.len();
        if self.px.len() < n {
            for v in [&mut self.px, &mut self.py, &mut self.dx, &mut self.dy] {
                v.resize(n, 0.0);
            }
        }
    }

    /// Knot `i` (which must exist).
    #[inline(always)]
    fn get(&self, i: usize) -> Knot {
        Knot { t: self.t[i], p: Point::new(self.px[i], self.py[i]), d: Point::new(self.dx[i], self.dy[i]) }
    }
}

/// A point of the curve with its parameter and (for polynomial pieces) its derivative.
#[derive(Clone, Copy, Debug)]
pub(super) struct Knot {
    t: f64,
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
    use proptest::prelude::*;

    /// Checks [`cumulative`] on a grid of `M` points.
    fn quadrature_is_exact<const M: usize>() {
        let grid = |k: usize| k as f64 / (M - 1) as f64;
        let f: [f64; M] =
            std::array::from_fn(|k| 1.0 + 2.0 * grid(k) + 3.0 * grid(k).powi(2) + 4.0 * grid(k).powi(3));
        let mut cs = [0.0; M];
        let total = cumulative(&f, &mut cs);
        assert!((total - 4.0).abs() < 1e-12, "{total}");
        for k in (0..M).step_by(2) {
            let t = grid(k);
            assert!((cs[k] - (t + t * t + t.powi(3) + t.powi(4))).abs() < 1e-12, "M {M}, k {k}");
        }
        let f: [f64; M] = std::array::from_fn(|k| 1.0 + 3.0 * grid(k).powi(2));
        cumulative(&f, &mut cs);
        for (k, c) in cs.iter().enumerate() {
            let t = grid(k);
            assert!((c - (t + t.powi(3))).abs() < 1e-12, "M {M}, k {k}");
        }
    }

    #[test]
    fn the_quadrature_is_exact_for_cubic_densities() {
        // Simpson's rule is exact for cubics at the panel ends; the half-panel rule for quadratics
        // at the panels' middles.
        quadrature_is_exact::<9>();
        quadrature_is_exact::<17>();
        // A density that is not a number counts as nothing, and the integral still grows.
        let mut cs = [0.0; 9];
        let total = cumulative(&[1.0, 1.0, f64::NAN, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], &mut cs);
        assert!((total - 0.5).abs() < 1e-12 && cs.windows(2).all(|w| w[1] >= w[0]), "{total} {cs:?}");
    }

    proptest! {
        /// The second pass's interpolant passes through every mark and never turns back between
        /// two (so the parameters it gives at increasing worth increase): the Fritsch–Carlson
        /// property of the slopes.
        #[test]
        fn the_worth_interpolant_is_monotone_through_the_marks(
            steps in prop::collection::vec((0.001..1.0f64, prop_oneof![Just(0.0), 0.0..5.0f64]), 1..30),
        ) {
            let (mut t, mut w) = (0.0, 0.0);
            let mut marks = vec![Mark { t, w, g: 0.0 }];
            for (dt, dw) in steps {
                t += dt;
                w += dw;
                marks.push(Mark { t, w, g: 0.0 });
            }
            worth_slopes(&mut marks);
            for pair in marks.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                prop_assert!(a.g >= 0.0 && a.g.is_finite());
                let h = b.w - a.w;
                if h <= 0.0 {
                    continue;
                }
                let [c1, c2, c3] = a.interpolant(b);
                let at = |x: f64| a.t + x * (c1 + x * (c2 + x * c3));
                prop_assert!((at(h) - b.t).abs() <= 1e-9 * (b.t - a.t).max(1.0));
                let mut last = a.t;
                for i in 1..=64 {
                    let v = at(h * i as f64 / 64.0);
                    prop_assert!(v >= last - 1e-12 * b.t, "turns back between {:?} and {:?}", a, b);
                    last = v;
                }
            }
        }
    }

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
