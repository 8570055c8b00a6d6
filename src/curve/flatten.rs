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

use super::bezier::de_casteljau;
use super::rational::de_casteljau3;
use super::{BezierPath, Segment};
use crate::geom::{Point, Polyline};
use glam::DVec3;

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
    /// `dt/dc` over each quadrature interval `ts[k]..ts[k + 1]` (0 where the integral does not
    /// grow), so [`Flattener::invert`] does not divide.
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
            plan.clear();
            let step2 = w / n2 as f64;
            let mut j = 0usize;
            for k in 1..n2 {
                let target = k as f64 * step2;
                while j + 2 < weights.len() && weights[j + 1] < target {
                    j += 1;
                }
                let (w0, w1) = (weights[j], weights[j + 1]);
                let f = if w1 > w0 { ((target - w0) / (w1 - w0)).clamp(0.0, 1.0) } else { 1.0 };
                let (c0, c1) = (knots[j].c, knots[j + 1].c);
                plan.push(c0 + (c1 - c0) * f);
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
    /// value of `plan` (increasing), and its end; repeated parameters are dropped.
    fn place<P: Piece>(&self, piece: &P, plan: &[f64], knots: &mut Vec<Knot>) {
        knots.clear();
        knots.push(piece.at(0.0));
        let (mut hint, mut last) = (0usize, 0.0f64);
        for &c in plan {
            let t = self.invert(c, &mut hint);
            if t > last && t < 1.0 {
                knots.push(Knot { c, ..piece.at(t) });
                last = t;
            }
        }
        knots.push(Knot { c: *self.cs.last().unwrap_or(&0.0), ..piece.at(1.0) });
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
            self.dt_dc.push(if dc > 0.0 { dt / dc } else { 0.0 });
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

    /// The parameter where the cumulative integral reaches `c` (linear between samples). `k` is a
    /// search hint: the index of a sample at or before the answer, moved forward as chords advance.
    #[inline(always)]
    fn invert(&self, c: f64, k: &mut usize) -> f64 {
        let cs = &self.cs;
        if *k >= cs.len() || cs[*k] > c {
            *k = 0;
        }
        while *k + 1 < cs.len() && cs[*k + 1] < c {
            *k += 1;
        }
        if *k + 1 >= cs.len() {
            return 1.0;
        }
        let (c0, t0, t1) = (cs[*k], self.ts[*k], self.ts[*k + 1]);
        let r = self.dt_dc[*k];
        if r > 0.0 {
            (t0 + (c - c0).max(0.0) * r).min(t1)
        } else {
            t1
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

/// What the flattener needs of a segment.
trait Piece {
    /// `√(|B' × B''| / |B'|)`, the density of `√κ ds` per unit parameter (0 where `B' = 0`).
    fn density(&self, t: f64) -> f64;
    /// The curve at `t` (exactly the end point for `t ≥ 1`).
    fn at(&self, t: f64) -> Knot;
    /// The square of an upper bound on the distance between the curve over `[a.t, b.t]` and the
    /// chord from `a.p` to `b.p`, as a fraction `(num, den)` with `den > 0`: exact where it can be
    /// computed, and in any case `≤ tol²` only if the chord fits. A fraction, because the caller
    /// mostly only compares it with `tol²` and a division is the slowest step of the chord loop.
    fn deviation_sq(&self, a: &Knot, b: &Knot, tol: f64) -> (f64, f64);
    /// An estimate of [`Piece::deviation_sq`] for planning, which may be cheaper and need not be
    /// a bound (by default the bound itself).
    fn estimate_sq(&self, a: &Knot, b: &Knot, tol: f64) -> (f64, f64) {
        self.deviation_sq(a, b, tol)
    }
}

/// The density from the first two derivatives. The last division and root are in single
/// precision: the density only places chords, and every chord is verified in double precision.
fn density_of(d1: Point, d2: Point) -> f64 {
    let len = d1.length();
    if len <= 1e-300 {
        return 0.0;
    }
    let v = f64::from((d1.perp_dot(d2).abs() as f32 / len as f32).sqrt());
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// A cubic in power form `c0 + c1 t + c2 t² + c3 t³`.
struct Cubic {
    c: [Point; 4],
    end: Point,
}

impl Cubic {
    fn new(p: [Point; 4]) -> Cubic {
        let c0 = p[0];
        let c1 = (p[1] - p[0]) * 3.0;
        let c2 = (p[2] - p[1] * 2.0 + p[0]) * 3.0;
        let c3 = p[3] - p[0] + (p[1] - p[2]) * 3.0;
        Cubic { c: [c0, c1, c2, c3], end: p[3] }
    }
    fn d1(&self, t: f64) -> Point {
        self.c[1] + (self.c[2] * 2.0 + self.c[3] * (3.0 * t)) * t
    }
}

impl Piece for Cubic {
    /// The distance from the chord's line by the formula of [`cubic_deviation_sq`] for inner
    /// control points on one side, applied to their distances' magnitudes whatever their sides (an
    /// over-estimate across an inflection) and without the overshoot along the chord: the same
    /// value in the common case, without its branches.
    #[inline(always)]
    fn estimate_sq(&self, a: &Knot, b: &Knot, _tol: f64) -> (f64, f64) {
        let h = (b.t - a.t) / 3.0;
        let v = b.p - a.p;
        let (e1, e2) = (a.d * h, b.p - b.d * h - a.p);
        let (c1, c2) = (v.perp_dot(e1).abs(), v.perp_dot(e2).abs());
        let c = 0.5 * (c1 + c2);
        let d = 0.5 * (c1 - c2);
        let q = 0.75 * (4.0 * c * c + d * d);
        (q * q, (16.0 * c * c * v.length_squared()).max(f64::MIN_POSITIVE))
    }
    fn density(&self, t: f64) -> f64 {
        let d2 = self.c[2] * 2.0 + self.c[3] * (6.0 * t);
        density_of(self.d1(t), d2)
    }
    fn at(&self, t: f64) -> Knot {
        let t = t.min(1.0);
        let p =
            if t >= 1.0 { self.end } else { self.c[0] + (self.c[1] + (self.c[2] + self.c[3] * t) * t) * t };
        Knot { t, c: 0.0, p, d: self.d1(t) }
    }
    #[inline(always)]
    fn deviation_sq(&self, a: &Knot, b: &Knot, _tol: f64) -> (f64, f64) {
        // The piece over [a, b] in Bézier form from its Hermite data.
        let h = (b.t - a.t) / 3.0;
        cubic_deviation_sq(a.p, a.p + a.d * h, b.p - b.d * h, b.p)
    }
}

/// The square of the largest distance between the cubic Bézier `q0 … q3` and its chord, exactly (up
/// to rounding): `max|p|² + o²` with `p` the distance from the chord's line and `o` the overshoot
/// along it. Works on coordinates scaled by the chord length `L` (cross and dot products with the
/// chord vector) and returns the square as `(num, den)`, so the common case costs neither a division
/// nor a square root.
#[inline(always)]
fn cubic_deviation_sq(q0: Point, q1: Point, q2: Point, q3: Point) -> (f64, f64) {
    let v = q3 - q0;
    let (e1, e2) = (q1 - q0, q2 - q0);
    let l2 = v.length_squared();
    let scale2 = e1.length_squared().max(e2.length_squared()).max(l2);
    if l2 <= scale2 * 1e-18 {
        // A chord of (nearly) no length: the curve lies in the hull of its control points.
        return (scale2, 1.0);
    }
    // L·(distance from the chord's line) and L·(position along it) of the inner control points.
    let (c1, c2) = (v.perp_dot(e1), v.perp_dot(e2));
    // With d1, d2 of one sign, write them c ∓ δ and s = 2t − 1: p = ¾(1 − s²)(c + δs), and
    // (1 − s²)(c + |δ||s|) ≤ c + |δ||s| − c s² ≤ c + δ²/(4c). So max|p| ≤ ¾(c + δ²/(4c)), which is
    // exact to third order in δ/c — the short, nearly parabolic pieces flattening produces — and needs
    // no square root. Opposite signs (an inflection inside) take the exact roots of p'.
    // max|p|² as a fraction pn / pd: (¾(4c² + δ²) / 4c)² without the division.
    let (pn, pd) = if c1 * c2 > 0.0 {
        let c = 0.5 * (c1.abs() + c2.abs());
        let d = 0.5 * (c1.abs() - c2.abs());
        let q = 0.75 * (4.0 * c * c + d * d);
        (q * q, 16.0 * c * c)
    } else {
        let (pmin, pmax) = bernstein3_range(0.0, c1, c2, 0.0);
        let p = pmax.max(-pmin);
        (p * p, 1.0)
    };
    let (s1, s2) = (v.dot(e1), v.dot(e2));
    if s1 >= 0.0 && s1 <= l2 && s2 >= 0.0 && s2 <= l2 {
        return (pn, pd * l2);
    }
    let (smin, smax) = bernstein3_range(0.0, s1, s2, l2);
    let over = (-smin).max(smax - l2).max(0.0);
    (pn + over * over * pd, pd * l2)
}

/// The range of the cubic Bernstein polynomial with coefficients `b0 … b3` over `[0, 1]`, from the
/// end values and the roots of its derivative.
fn bernstein3_range(b0: f64, b1: f64, b2: f64, b3: f64) -> (f64, f64) {
    let eval = |t: f64| {
        let s = 1.0 - t;
        b0 * s * s * s + 3.0 * b1 * s * s * t + 3.0 * b2 * s * t * t + b3 * t * t * t
    };
    let (mut lo, mut hi) = (b0.min(b3), b0.max(b3));
    let (e0, e1, e2) = (b1 - b0, b2 - b1, b3 - b2);
    // derivative / 3 = e0 (1-t)² + 2 e1 (1-t) t + e2 t² = A t² + B t + C
    let qa = e0 - 2.0 * e1 + e2;
    let qb = 2.0 * (e1 - e0);
    let qc = e0;
    let mut consider = |t: f64| {
        if t > 0.0 && t < 1.0 {
            let v = eval(t);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    };
    let scale = qa.abs().max(qb.abs()).max(qc.abs());
    if qa.abs() <= 1e-12 * scale {
        if qb != 0.0 {
            consider(-qc / qb);
        }
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            // Numerically stable pair of roots.
            let q = -0.5 * (qb + qb.signum() * sq);
            if q != 0.0 {
                consider(q / qa);
                consider(qc / q);
            } else {
                consider(-qb / (2.0 * qa));
            }
        }
    }
    (lo, hi)
}

/// A quadratic in power form `c0 + c1 t + c2 t²`.
struct Quad {
    c: [Point; 3],
    end: Point,
}

impl Quad {
    fn new(p: [Point; 3]) -> Quad {
        Quad { c: [p[0], (p[1] - p[0]) * 2.0, p[2] - p[1] * 2.0 + p[0]], end: p[2] }
    }
    fn d1(&self, t: f64) -> Point {
        self.c[1] + self.c[2] * (2.0 * t)
    }
}

impl Piece for Quad {
    fn density(&self, t: f64) -> f64 {
        density_of(self.d1(t), self.c[2] * 2.0)
    }
    fn at(&self, t: f64) -> Knot {
        let t = t.min(1.0);
        let p = if t >= 1.0 { self.end } else { self.c[0] + (self.c[1] + self.c[2] * t) * t };
        Knot { t, c: 0.0, p, d: self.d1(t) }
    }
    #[inline]
    fn deviation_sq(&self, a: &Knot, b: &Knot, _tol: f64) -> (f64, f64) {
        let (q0, q2) = (a.p, b.p);
        let q1 = q0 + a.d * (0.5 * (b.t - a.t));
        let v = q2 - q0;
        let l2 = v.length_squared();
        let e = q1 - q0;
        let scale2 = e.length_squared().max(l2);
        if l2 <= scale2 * 1e-18 {
            return (scale2, 1.0);
        }
        // p(t) = 2t(1−t)·d1 peaks at d1/2; scaled by L as for cubics.
        let perp = 0.5 * v.perp_dot(e).abs();
        let s1 = v.dot(e);
        let over = if (0.0..=l2).contains(&s1) {
            0.0
        } else {
            // s(t) = 2 s1 t (1 − t) + L² t², extremum at t = s1 / (2 s1 − L²)
            let t = s1 / (2.0 * s1 - l2);
            let s = 2.0 * s1 * t * (1.0 - t) + l2 * t * t;
            if t > 0.0 && t < 1.0 {
                (-s).max(s - l2).max(0.0)
            } else {
                0.0
            }
        };
        (perp * perp + over * over, l2)
    }
}

/// A conic: a quadratic rational Bézier with positive weights, in homogeneous form `(w·x, w·y, w)`
/// (circle and ellipse arcs, and every other conic section). Evaluated and bounded in closed form,
/// without the allocations of the general case.
struct Conic {
    h: [DVec3; 3],
    end: Point,
}

impl Conic {
    fn new(h: [DVec3; 3]) -> Conic {
        Conic { end: project(h[2]), h }
    }
    fn hom(&self, t: f64) -> DVec3 {
        let s = 1.0 - t;
        self.h[0] * (s * s) + self.h[1] * (2.0 * s * t) + self.h[2] * (t * t)
    }
}

impl Piece for Conic {
    fn density(&self, t: f64) -> f64 {
        let s = 1.0 - t;
        let n = self.hom(t);
        let n1 = ((self.h[1] - self.h[0]) * s + (self.h[2] - self.h[1]) * t) * 2.0;
        let n2 = (self.h[2] - self.h[1] * 2.0 + self.h[0]) * 2.0;
        let w = n.z;
        let p = Point::new(n.x, n.y) / w;
        let d1 = (Point::new(n1.x, n1.y) - p * n1.z) / w;
        let d2 = (Point::new(n2.x, n2.y) - d1 * (2.0 * n1.z) - p * n2.z) / w;
        density_of(d1, d2)
    }
    fn at(&self, t: f64) -> Knot {
        let t = t.min(1.0);
        let p = if t >= 1.0 { self.end } else { project(self.hom(t)) };
        Knot { t, c: 0.0, p, d: Point::ZERO }
    }
    /// The piece over `[a, b]` has the homogeneous control points `H(a)`, the blossom `H(a, b)` and
    /// `H(b)`; in standard form (end weights 1) its middle weight is `w = w₁/√(w₀w₂)`, and its
    /// distance from the chord's line peaks at `t = ½` at `w/(1 + w)` times the middle control
    /// point's. Positive weights keep it in the hull of its control points, which bounds how far it
    /// runs past the chord's ends.
    #[inline(always)]
    fn deviation_sq(&self, a: &Knot, b: &Knot, _tol: f64) -> (f64, f64) {
        let (q0, q2) = (self.hom(a.t), self.hom(b.t));
        let (sa, sb) = (1.0 - a.t, 1.0 - b.t);
        let q1 = self.h[0] * (sa * sb) + self.h[1] * (sa * b.t + a.t * sb) + self.h[2] * (a.t * b.t);
        let (p0, p2) = (a.p, b.p);
        let e = project(q1) - p0;
        let v = p2 - p0;
        let l2 = v.length_squared();
        let scale2 = e.length_squared().max(l2);
        if l2 <= scale2 * 1e-18 || !(q0.z > 0.0 && q1.z > 0.0 && q2.z > 0.0) {
            return (scale2, 1.0);
        }
        let w = q1.z / (q0.z * q2.z).sqrt();
        // L·(distance from the chord's line) and L·(position along it) of the middle point.
        let cross = v.perp_dot(e) * w / (1.0 + w);
        let s1 = v.dot(e);
        let over = (-s1).max(s1 - l2).max(0.0);
        (cross * cross + over * over, l2)
    }
}

/// A rational cubic with positive weights (the pieces of cubic NURBS), in homogeneous form.
struct RationalCubic {
    h: [DVec3; 4],
    end: Point,
}

impl RationalCubic {
    fn new(h: [DVec3; 4]) -> RationalCubic {
        RationalCubic { end: project(h[3]), h }
    }
    /// The blossom `H(u, v, w)`: de Casteljau with a different parameter at each level, so that
    /// `H(t, t, t)` is the curve and `H(a, a, b)`, `H(a, b, b)` are the inner control points of the
    /// piece over `[a, b]`.
    fn blossom(&self, u: f64, v: f64, w: f64) -> DVec3 {
        let h = &self.h;
        let l1 = [h[0].lerp(h[1], u), h[1].lerp(h[2], u), h[2].lerp(h[3], u)];
        let l2 = [l1[0].lerp(l1[1], v), l1[1].lerp(l1[2], v)];
        l2[0].lerp(l2[1], w)
    }
}

impl Piece for RationalCubic {
    fn density(&self, t: f64) -> f64 {
        let h = &self.h;
        let s = 1.0 - t;
        let n = self.blossom(t, t, t);
        let (e0, e1, e2) = (h[1] - h[0], h[2] - h[1], h[3] - h[2]);
        let n1 = (e0 * (s * s) + e1 * (2.0 * s * t) + e2 * (t * t)) * 3.0;
        let n2 = ((e1 - e0) * s + (e2 - e1) * t) * 6.0;
        let w = n.z;
        let p = Point::new(n.x, n.y) / w;
        let d1 = (Point::new(n1.x, n1.y) - p * n1.z) / w;
        let d2 = (Point::new(n2.x, n2.y) - d1 * (2.0 * n1.z) - p * n2.z) / w;
        density_of(d1, d2)
    }
    fn at(&self, t: f64) -> Knot {
        let t = t.min(1.0);
        let p = if t >= 1.0 { self.end } else { project(self.blossom(t, t, t)) };
        Knot { t, c: 0.0, p, d: Point::ZERO }
    }
    /// In the chord's frame the distance from the chord's line is `N(t)/D(t)` with
    /// `N = Σ wᵢdᵢBᵢ` (a cubic whose end coefficients are 0, bounded as for polynomial cubics) and
    /// `D = Σ wᵢBᵢ ≥ min wᵢ` (the piece's own weights, positive); positive weights keep the piece in
    /// the hull of its control points, which bounds how far it runs past the chord's ends. For equal
    /// weights this is the polynomial bound; on the short pieces flattening makes, the weights differ
    /// little, so it stays close.
    #[inline(always)]
    fn deviation_sq(&self, a: &Knot, b: &Knot, _tol: f64) -> (f64, f64) {
        let (q1, q2) = (self.blossom(a.t, a.t, b.t), self.blossom(a.t, b.t, b.t));
        let (w0, w3) = (self.blossom(a.t, a.t, a.t).z, self.blossom(b.t, b.t, b.t).z);
        let (p0, p3) = (a.p, b.p);
        let (e1, e2) = (project(q1) - p0, project(q2) - p0);
        let v = p3 - p0;
        let l2 = v.length_squared();
        let scale2 = e1.length_squared().max(e2.length_squared()).max(l2);
        let dmin = w0.min(q1.z).min(q2.z).min(w3);
        if l2 <= scale2 * 1e-18 || dmin.is_nan() || dmin <= 0.0 {
            return (scale2, 1.0);
        }
        let (c1, c2) = (q1.z * v.perp_dot(e1), q2.z * v.perp_dot(e2));
        let n = if c1 * c2 > 0.0 {
            let c = 0.5 * (c1.abs() + c2.abs());
            let d = 0.5 * (c1.abs() - c2.abs());
            0.75 * (c + d * d / (4.0 * c))
        } else {
            let (lo, hi) = bernstein3_range(0.0, c1, c2, 0.0);
            hi.max(-lo)
        };
        let perp = n / dmin;
        let (s1, s2) = (v.dot(e1), v.dot(e2));
        let over = (-s1.min(s2)).max(s1.max(s2) - l2).max(0.0);
        (perp * perp + over * over, l2)
    }
}

/// Any degree, polynomial or rational, in homogeneous form `(w·x, w·y, w)`.
struct General {
    h: Vec<DVec3>,
    dh: Vec<DVec3>,
    ddh: Vec<DVec3>,
    end: Point,
}

impl General {
    fn new(h: Vec<DVec3>) -> General {
        let diff = |v: &[DVec3]| -> Vec<DVec3> {
            let n = v.len().saturating_sub(1) as f64;
            v.windows(2).map(|w| (w[1] - w[0]) * n).collect()
        };
        let dh = diff(&h);
        let ddh = diff(&dh);
        let last = h.last().copied().unwrap_or(DVec3::Z);
        General { end: Point::new(last.x / last.z, last.y / last.z), h, dh, ddh }
    }
}

fn project(v: DVec3) -> Point {
    Point::new(v.x / v.z, v.y / v.z)
}

impl Piece for General {
    fn density(&self, t: f64) -> f64 {
        let n = de_casteljau3(&self.h, t);
        let n1 = if self.dh.is_empty() { DVec3::ZERO } else { de_casteljau3(&self.dh, t) };
        let n2 = if self.ddh.is_empty() { DVec3::ZERO } else { de_casteljau3(&self.ddh, t) };
        let w = n.z;
        let p = Point::new(n.x, n.y) / w;
        let d1 = (Point::new(n1.x, n1.y) - p * n1.z) / w;
        let d2 = (Point::new(n2.x, n2.y) - d1 * (2.0 * n1.z) - p * n2.z) / w;
        density_of(d1, d2)
    }
    fn at(&self, t: f64) -> Knot {
        let t = t.min(1.0);
        let p = if t >= 1.0 { self.end } else { project(de_casteljau3(&self.h, t)) };
        Knot { t, c: 0.0, p, d: Point::ZERO }
    }
    fn deviation_sq(&self, ka: &Knot, kb: &Knot, tol: f64) -> (f64, f64) {
        (self.deviation(ka, kb, tol).powi(2), 1.0)
    }
    /// The distance of the piece's middle point from the chord's line: where short, nearly
    /// parabolic pieces deviate most, without the subdivision and branch and bound of the bound.
    fn estimate_sq(&self, ka: &Knot, kb: &Knot, _tol: f64) -> (f64, f64) {
        let m = self.at(0.5 * (ka.t + kb.t)).p;
        let v = kb.p - ka.p;
        let l2 = v.length_squared();
        if l2 <= 1e-300 {
            return ((m - ka.p).length_squared(), 1.0);
        }
        (v.perp_dot(m - ka.p).powi(2), l2)
    }
}

/// Control points handled on the stack (degree 15); longer ones go to the heap.
const STACK: usize = 16;

/// A scratch buffer of `n` values: on the stack when `n ≤ STACK`.
enum Scratch<T: Copy> {
    Stack([T; STACK], usize),
    Heap(Vec<T>),
}

impl<T: Copy> Scratch<T> {
    fn new(n: usize, fill: T) -> Scratch<T> {
        if n <= STACK {
            Scratch::Stack([fill; STACK], n)
        } else {
            Scratch::Heap(vec![fill; n])
        }
    }
    fn get(&mut self) -> &mut [T] {
        match self {
            Scratch::Stack(a, n) => &mut a[..*n],
            Scratch::Heap(v) => v,
        }
    }
}

/// Replaces `q` (control points over `[0, 1]`) by those of the piece over `[a, b]`, in place: the
/// right part of a de Casteljau split at `a`, then the left part of that at `(b − a)/(1 − a)`.
fn sub_piece(q: &mut [DVec3], a: f64, b: f64) {
    let n = q.len();
    for k in 1..n {
        for i in 0..n - k {
            q[i] = q[i].lerp(q[i + 1], a);
        }
    }
    let u = if a < 1.0 { ((b - a) / (1.0 - a)).clamp(0.0, 1.0) } else { 1.0 };
    for k in 1..n {
        for i in (k..n).rev() {
            q[i] = q[i - 1].lerp(q[i], u);
        }
    }
}

impl General {
    fn deviation(&self, ka: &Knot, kb: &Knot, tol: f64) -> f64 {
        let n = self.h.len();
        // The homogeneous control points of the piece over [a, b].
        let mut sub = Scratch::new(n, DVec3::ZERO);
        let sub = sub.get();
        sub.copy_from_slice(&self.h);
        sub_piece(sub, ka.t, kb.t);
        let (q0, qn) = (project(sub[0]), project(sub[n - 1]));
        let v = qn - q0;
        let len = v.length();
        let scale = sub.iter().fold(0.0f64, |m, p| m.max((project(*p) - q0).length()));
        if len <= scale * 1e-9 {
            return scale;
        }
        let u = v / len;
        let (mut perp, mut ws) = (Scratch::new(n, 0.0), Scratch::new(n, 0.0));
        let (perp, ws) = (perp.get(), ws.get());
        let mut over = 0.0f64;
        for (k, q) in sub.iter().enumerate() {
            let d = project(*q) - q0;
            perp[k] = u.perp_dot(d);
            ws[k] = q.z;
            let s = u.dot(d);
            over = over.max(-s).max(s - len);
        }
        if n == 3 && ws[0] > 0.0 && ws[2] > 0.0 {
            // A conic: in standard form (end weights 1) the distance peaks at t = 1/2.
            let w = ws[1] / (ws[0] * ws[2]).sqrt();
            let p = w * perp[1].abs() / (1.0 + w);
            return (p * p + over * over).sqrt();
        }
        // Any other degree or weights: decide against the tolerance by branch and bound; the value
        // returned is only an upper bound (the hull bound) when the decision is "too far".
        let hull = perp.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let bound = (hull * hull + over * over).sqrt();
        if bound <= tol {
            return bound;
        }
        if over >= tol || rational_exceeds(perp, ws, (tol * tol - over * over).sqrt(), 24) {
            return bound.max(tol * 1.0001);
        }
        tol
    }
}

/// Whether `max |Σ wᵢcᵢBᵢ / Σ wᵢBᵢ|` over `[0, 1]` may exceed `limit`, decided conservatively by
/// branch and bound: the largest coefficient bounds the function from above (convex-hull property,
/// positive weights), the end values are attained.
fn rational_exceeds(c: &[f64], w: &[f64], limit: f64, depth: u32) -> bool {
    let hull = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if hull <= limit {
        return false;
    }
    let n = c.len();
    if c[0].abs() > limit || c[n - 1].abs() > limit || depth == 0 {
        return true;
    }
    // Split at ½ (de Casteljau on (c·w, w)), both halves on the stack.
    let (mut work, mut left, mut right) =
        (Scratch::new(n, (0.0, 0.0)), Scratch::new(n, (0.0, 0.0)), Scratch::new(n, (0.0, 0.0)));
    let (work, left, right) = (work.get(), left.get(), right.get());
    for k in 0..n {
        work[k] = (c[k] * w[k], w[k]);
    }
    for level in 0..n {
        left[level] = work[0];
        right[n - 1 - level] = work[n - 1 - level];
        for i in 0..n - 1 - level {
            work[i] = (0.5 * (work[i].0 + work[i + 1].0), 0.5 * (work[i].1 + work[i + 1].1));
        }
    }
    let halves = [left, right];
    for half in halves {
        let (mut hc, mut hw) = (Scratch::new(n, 0.0), Scratch::new(n, 0.0));
        let (hc, hw) = (hc.get(), hw.get());
        for k in 0..n {
            hw[k] = half[k].1;
            hc[k] = half[k].0 / half[k].1;
        }
        if rational_exceeds(hc, hw, limit, depth - 1) {
            return true;
        }
    }
    false
}

/// Evaluates a polynomial control polygon (re-exported for tests and benches that need it).
pub fn eval_polygon(points: &[Point], t: f64) -> Point {
    de_casteljau(points, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sub_piece_is_the_curve_over_the_interval() {
        // Degree 4 (on the stack) and degree 19 (past it): the piece over [a, b] evaluated at s is
        // the curve at a + (b − a)s.
        for n in [5usize, 20] {
            let h: Vec<DVec3> = (0..n)
                .map(|i| {
                    let (x, y, w) = (i as f64 * 7.3 % 11.0, (i * i) as f64 % 13.0, 0.5 + (i % 3) as f64);
                    DVec3::new(x * w, y * w, w)
                })
                .collect();
            let (a, b) = (0.23, 0.71);
            let mut q = Scratch::new(n, DVec3::ZERO);
            let q = q.get();
            q.copy_from_slice(&h);
            sub_piece(q, a, b);
            for s in [0.0, 0.3, 0.5, 0.9, 1.0] {
                let want = project(de_casteljau3(&h, a + (b - a) * s));
                let got = project(de_casteljau3(q, s));
                assert!((want - got).length() < 1e-9, "n {n}, s {s}: {want:?} vs {got:?}");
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
    fn bernstein_range_finds_interior_extrema() {
        // 3t(1-t)² d1 + 3t²(1-t) d2 with d1 = d2 = 1: max 3/4 at t = 1/2.
        let (lo, hi) = bernstein3_range(0.0, 1.0, 1.0, 0.0);
        assert!((hi - 0.75).abs() < 1e-12 && lo.abs() < 1e-12);
        let (lo, hi) = bernstein3_range(0.0, 1.0, -1.0, 0.0);
        assert!(hi > 0.0 && lo < 0.0 && (hi + lo).abs() < 1e-12);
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
