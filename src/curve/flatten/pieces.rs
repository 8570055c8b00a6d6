//! The pieces the flattener works on — polynomial cubics and quadratics, conics, rational cubics and
//! a general (rational) Bézier of any degree — each with its density, evaluation and a rigorous
//! bound on a chord's deviation (see the guarantee in the [parent module](super)).

use super::{Knot, Knots};
use crate::curve::rational::{de_casteljau3, Scratch};
use crate::geom::Point;
use glam::DVec3;

/// What the flattener needs of a segment.
pub(super) trait Piece {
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
    /// How many chords the first pass measures at most: enough for the second pass to interpolate
    /// the worth of any piece of this kind (see the [parent module](super)).
    fn marks(&self) -> usize {
        24
    }
    /// The density at each of `ts`, into `out` (of the same length).
    fn densities(&self, ts: &[f64], out: &mut [f64]) {
        for (o, &t) in out.iter_mut().zip(ts) {
            *o = self.density(t);
        }
    }
    /// Fills the points and derivatives of `k` at its parameters (the last one, 1, exactly the end
    /// point).
    fn eval_all(&self, k: &mut Knots) {
        let n = k.t.len();
        k.resize();
        let Knots { t, px, py, dx, dy } = k;
        let (t, px, py, dx, dy) = (&t[..n], &mut px[..n], &mut py[..n], &mut dx[..n], &mut dy[..n]);
        for i in 0..n {
            let knot = self.at(t[i]);
            (px[i], py[i], dx[i], dy[i]) = (knot.p.x, knot.p.y, knot.d.x, knot.d.y);
        }
    }
    /// The worth `(e/ε)^½` of each chord between consecutive knots of `k` by
    /// [`Piece::estimate_sq`] (1 where that is not a number), into `out`; whether every estimate
    /// fits.
    fn worths(&self, k: &Knots, tol2: f64, out: &mut Vec<f64>) -> bool {
        out.clear();
        let mut fit = true;
        for i in 1..k.t.len() {
            let (num, den) = self.estimate_sq(&k.get(i - 1), &k.get(i), tol2.sqrt());
            fit &= num <= tol2 * den;
            out.push(worth(num, tol2 * den));
        }
        fit
    }
    /// For each chord between consecutive knots of `k`, a value that is at most 0 only if the
    /// chord fits (positive values are checked again with [`Piece::deviation_sq`]), into `out`.
    fn excess(&self, k: &Knots, tol2: f64, out: &mut Vec<f64>) {
        out.clear();
        for i in 1..k.t.len() {
            let (num, den) = self.deviation_sq(&k.get(i - 1), &k.get(i), tol2.sqrt());
            out.push(num - tol2 * den);
        }
    }
}

/// The worth `(num / den)^¼` of a chord whose squared deviation over the squared tolerance is
/// `num / den` (1 where that is not a number). Single precision: it is only a plan. (A comparison,
/// not `is_finite`: it also sends a NaN to the else branch, and vectorises.)
#[inline(always)]
fn worth(num: f64, den: f64) -> f64 {
    let r = ((num / den) as f32).sqrt().sqrt();
    if r < f32::MAX {
        f64::from(r)
    } else {
        1.0
    }
}

/// The chord-frame quantities of the cubic piece between two knots from their Hermite data:
/// `L·` the distances of the inner control points from the chord's line (`c1`, `c2`), `L·` their
/// positions along it (`s1`, `s2`) and `L²`, for a chord of length `L`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn cubic_frame(
    ta: f64,
    tb: f64,
    ax: f64,
    ay: f64,
    bx: f64,
    by: f64,
    adx: f64,
    ady: f64,
    bdx: f64,
    bdy: f64,
) -> [f64; 5] {
    let h = (tb - ta) * (1.0 / 3.0);
    let (vx, vy) = (bx - ax, by - ay);
    let (e1x, e1y) = (adx * h, ady * h);
    let (e2x, e2y) = (vx - bdx * h, vy - bdy * h);
    [vx * e1y - vy * e1x, vx * e2y - vy * e2x, vx * e1x + vy * e1y, vx * e2x + vy * e2y, vx * vx + vy * vy]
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

/// The density of a rational curve from its homogeneous value `n` and first two derivatives `n1`,
/// `n2` (the quotient rule, once and twice).
fn homogeneous_density(n: DVec3, n1: DVec3, n2: DVec3) -> f64 {
    let w = n.z;
    let p = Point::new(n.x, n.y) / w;
    let d1 = (Point::new(n1.x, n1.y) - p * n1.z) / w;
    let d2 = (Point::new(n2.x, n2.y) - d1 * (2.0 * n1.z) - p * n2.z) / w;
    density_of(d1, d2)
}

/// The density of a rational curve from its homogeneous value `n` and first two derivatives, by
/// the formula of [`Conic::densities`] (0 where it is not a number).
#[inline(always)]
fn homogeneous_density_fast(n: DVec3, n1: DVec3, n2: DVec3) -> f64 {
    let (ax, ay) = (n1.x * n.z - n.x * n1.z, n1.y * n.z - n.y * n1.z);
    let (bx, by) = (n2.x * n.z - n.x * n2.z, n2.y * n.z - n.y * n2.z);
    let cross = (ax * by - ay * bx).abs();
    let len = (ax * ax + ay * ay).sqrt();
    let v = (cross / len).sqrt() / n.z.abs();
    if v < f64::MAX {
        v
    } else {
        0.0
    }
}

/// Fills `out` with `f` of the [`cubic_frame`] of every chord between consecutive knots of `k`,
/// in one loop over slices of one length, which the compiler vectorises.
#[inline(always)]
fn map_cubic_frames(k: &Knots, out: &mut Vec<f64>, mut f: impl FnMut([f64; 5]) -> f64) {
    let m = k.t.len().saturating_sub(1);
    out.clear();
    out.resize(m, 0.0);
    let o = &mut out[..m];
    let (t0, t1) = (&k.t[..m], &k.t[1..=m]);
    let (x0, x1, y0, y1) = (&k.px[..m], &k.px[1..=m], &k.py[..m], &k.py[1..=m]);
    let (dx0, dx1, dy0, dy1) = (&k.dx[..m], &k.dx[1..=m], &k.dy[..m], &k.dy[1..=m]);
    for i in 0..m {
        o[i] = f(cubic_frame(t0[i], t1[i], x0[i], y0[i], x1[i], y1[i], dx0[i], dy0[i], dx1[i], dy1[i]));
    }
}

/// The estimate of [`Cubic::estimate_sq`] from a chord's [`cubic_frame`]: the bound of
/// [`one_side_peak_sq`] on the offsets' magnitudes, as `(num, den)` with `den` at least the
/// smallest normal number (a chord of no length weighs as a long one, and fails).
#[inline(always)]
fn estimate_of([c1, c2, _, _, l2]: [f64; 5]) -> (f64, f64) {
    let (num, pd) = one_side_peak_sq(c1.abs(), c2.abs());
    let den = pd * l2;
    (num, if den > f64::MIN_POSITIVE { den } else { f64::MIN_POSITIVE })
}

/// A cubic in power form `c0 + c1 t + c2 t² + c3 t³`.
pub(super) struct Cubic {
    c: [Point; 4],
    /// The derivative's coefficients `c1, 2 c2, 3 c3`.
    dc: [Point; 3],
    end: Point,
}

impl Cubic {
    pub(super) fn new(p: [Point; 4]) -> Cubic {
        let c0 = p[0];
        let c1 = (p[1] - p[0]) * 3.0;
        let c2 = (p[2] - p[1] * 2.0 + p[0]) * 3.0;
        let c3 = p[3] - p[0] + (p[1] - p[2]) * 3.0;
        Cubic { c: [c0, c1, c2, c3], dc: [c1, c2 * 2.0, c3 * 3.0], end: p[3] }
    }
    fn d1(&self, t: f64) -> Point {
        self.dc[0] + (self.dc[1] + self.dc[2] * t) * t
    }
}

impl Piece for Cubic {
    /// The distance from the chord's line by the formula of [`cubic_deviation_sq`] for inner
    /// control points on one side, applied to their distances' magnitudes whatever their sides (an
    /// over-estimate across an inflection) and without the overshoot along the chord: the same
    /// value in the common case, without its branches.
    #[inline(always)]
    fn estimate_sq(&self, a: &Knot, b: &Knot, _tol: f64) -> (f64, f64) {
        estimate_of(cubic_frame(a.t, b.t, a.p.x, a.p.y, b.p.x, b.p.y, a.d.x, a.d.y, b.d.x, b.d.y))
    }
    /// [`Cubic::density`] at every parameter in one branch-free loop (double precision: it
    /// vectorises, where the single-precision steps of `density_of` would not).
    #[inline(always)]
    fn densities(&self, ts: &[f64], out: &mut [f64]) {
        let [_, c1, c2, c3] = self.c;
        let n = ts.len().min(out.len());
        let (ts, out) = (&ts[..n], &mut out[..n]);
        for i in 0..n {
            let t = ts[i];
            let (d1x, d1y) =
                (c1.x + t * (2.0 * c2.x + t * 3.0 * c3.x), c1.y + t * (2.0 * c2.y + t * 3.0 * c3.y));
            let (d2x, d2y) = (2.0 * c2.x + 6.0 * t * c3.x, 2.0 * c2.y + 6.0 * t * c3.y);
            let cross = (d1x * d2y - d1y * d2x).abs();
            let len = (d1x * d1x + d1y * d1y).sqrt();
            let v = (cross / len).sqrt();
            out[i] = if v < f64::MAX { v } else { 0.0 };
        }
    }
    /// One loop over the parameters into slices of one length, which the compiler vectorises.
    #[inline(always)]
    fn eval_all(&self, k: &mut Knots) {
        let [c0, c1, c2, c3] = self.c;
        let [d0, d1, d2] = self.dc;
        let n = k.t.len();
        k.resize();
        let Knots { t, px, py, dx, dy } = k;
        let (t, px, py, dx, dy) = (&t[..n], &mut px[..n], &mut py[..n], &mut dx[..n], &mut dy[..n]);
        for i in 0..n {
            let t = t[i];
            px[i] = c0.x + t * (c1.x + t * (c2.x + t * c3.x));
            py[i] = c0.y + t * (c1.y + t * (c2.y + t * c3.y));
            dx[i] = d0.x + t * (d1.x + t * d2.x);
            dy[i] = d0.y + t * (d1.y + t * d2.y);
        }
        // The ends exactly (the power form rounds).
        if n > 0 {
            (px[0], py[0]) = (c0.x, c0.y);
            if t[n - 1] == 1.0 {
                (px[n - 1], py[n - 1]) = (self.end.x, self.end.y);
            }
        }
    }
    /// [`Cubic::estimate_sq`] for every chord in one branch-free loop.
    #[inline(always)]
    fn worths(&self, k: &Knots, tol2: f64, out: &mut Vec<f64>) -> bool {
        // (An integer reduction, which the compiler vectorises where a floating-point one it
        // would not.)
        let mut fails = 0u32;
        map_cubic_frames(k, out, |frame| {
            let (num, den) = estimate_of(frame);
            fails |= u32::from(num > tol2 * den);
            worth(num, tol2 * den)
        });
        fails == 0
    }
    /// The bound of [`Cubic::estimate_sq`] on the distance from the chord's line, which holds
    /// whatever the signs, where the piece does not overshoot the chord's ends; infinite
    /// elsewhere (and for a chord of no length), so that the exact bound decides there.
    #[inline(always)]
    fn excess(&self, k: &Knots, tol2: f64, out: &mut Vec<f64>) {
        map_cubic_frames(k, out, |[c1, c2, s1, s2, l2]| {
            let (num, pd) = one_side_peak_sq(c1.abs(), c2.abs());
            let den = pd * l2;
            let inside = s1 >= 0.0 && s1 <= l2 && s2 >= 0.0 && s2 <= l2 && den > 0.0;
            if inside {
                num - tol2 * den
            } else {
                f64::INFINITY
            }
        });
    }
    fn density(&self, t: f64) -> f64 {
        let d2 = self.c[2] * 2.0 + self.c[3] * (6.0 * t);
        density_of(self.d1(t), d2)
    }
    fn at(&self, t: f64) -> Knot {
        // Not `t.min(1.0)`: its NaN handling costs more than the evaluation's first step.
        let (t, p) = if t < 1.0 {
            (t, self.c[0] + (self.c[1] + (self.c[2] + self.c[3] * t) * t) * t)
        } else {
            (1.0, self.end)
        };
        Knot { t, p, d: self.d1(t) }
    }
    #[inline(always)]
    fn deviation_sq(&self, a: &Knot, b: &Knot, _tol: f64) -> (f64, f64) {
        // The piece over [a, b] in Bézier form from its Hermite data.
        let h = (b.t - a.t) * (1.0 / 3.0);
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
    // L·(distance from the chord's line) and L·(position along it) of the inner control points.
    let (pn, pd) = cubic_peak_sq(v.perp_dot(e1), v.perp_dot(e2));
    let (s1, s2) = (v.dot(e1), v.dot(e2));
    let den = pd * l2;
    // Exact whenever the chord has a length: the subtraction `q3 − q0` is exact for nearby
    // points, and the rest is scaled consistently by it (a zero chord, which leaves `0/0`, and one
    // whose square underflows take the branch below).
    if s1 >= 0.0 && s1 <= l2 && s2 >= 0.0 && s2 <= l2 && den > 0.0 {
        return (pn, den);
    }
    if den > 0.0 {
        let (smin, smax) = bernstein3_range(0.0, s1, s2, l2);
        let over = (-smin).max(smax - l2).max(0.0);
        return (pn + over * over * pd, den);
    }
    // A chord of no length: the curve lies in the hull of its control points.
    let (a2, b2) = (e1.length_squared(), e2.length_squared());
    (if a2 > b2 { a2 } else { b2 } + l2, 1.0)
}

/// `max |p|²` over `[0, 1]` for `p(t) = 3t(1 − t)((1 − t)c1 + t c2)` (a cubic Bernstein polynomial
/// with zero end coefficients), as a fraction `(num, den)`: by [`one_side_peak_sq`] when `c1` and
/// `c2` have one sign, from the exact roots of `p'` otherwise (an inflection inside).
fn cubic_peak_sq(c1: f64, c2: f64) -> (f64, f64) {
    if c1 * c2 > 0.0 {
        one_side_peak_sq(c1.abs(), c2.abs())
    } else {
        let (pmin, pmax) = bernstein3_range(0.0, c1, c2, 0.0);
        let p = pmax.max(-pmin);
        (p * p, 1.0)
    }
}

/// The bound of [`cubic_peak_sq`] for coefficients `a, b ≥ 0`, as `(num, den)`. Writing them
/// `c ± δ` and `s = 2t − 1`, `p = ¾(1 − s²)(c + δs)` and `(1 − s²)(c + |δ||s|) ≤ c + δ²/(4c)`, so
/// `max p ≤ ¾(c + δ²/(4c)) = ¾(4c² + δ²)/(4c)`: exact to third order in `δ/c` (the short, nearly
/// parabolic pieces flattening produces), with neither a square root nor a division.
fn one_side_peak_sq(a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let d = 0.5 * (a - b);
    let q = 0.75 * (4.0 * c * c + d * d);
    (q * q, 16.0 * c * c)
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
pub(super) struct Quad {
    c: [Point; 3],
    end: Point,
}

impl Quad {
    pub(super) fn new(p: [Point; 3]) -> Quad {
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
        Knot { t, p, d: self.d1(t) }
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
pub(super) struct Conic {
    h: [DVec3; 3],
    end: Point,
}

impl Conic {
    pub(super) fn new(h: [DVec3; 3]) -> Conic {
        Conic { end: project(h[2]), h }
    }
    fn hom(&self, t: f64) -> DVec3 {
        let s = 1.0 - t;
        self.h[0] * (s * s) + self.h[1] * (2.0 * s * t) + self.h[2] * (t * t)
    }
}

impl Piece for Conic {
    /// In one branch-free loop, from the homogeneous form without projecting: with `N` the
    /// numerator and `w` the weight, `A = N′w − Nw′` and `A′ = N″w − Nw″`, the curve's `P′ = A/w²`
    /// and `P′ × P″ = (A × A′)/w⁴`, so the density is `√(|A × A′| / |A|) / |w|`.
    fn densities(&self, ts: &[f64], out: &mut [f64]) {
        let h = &self.h;
        let (e0, e1) = (h[1] - h[0], h[2] - h[1]);
        let n2 = (e1 - e0) * 2.0;
        let n = ts.len().min(out.len());
        let (ts, out) = (&ts[..n], &mut out[..n]);
        for i in 0..n {
            let t = ts[i];
            let s = 1.0 - t;
            let q = h[0] * (s * s) + h[1] * (2.0 * s * t) + h[2] * (t * t);
            let q1 = (e0 * s + e1 * t) * 2.0;
            out[i] = homogeneous_density_fast(q, q1, n2);
        }
    }
    fn density(&self, t: f64) -> f64 {
        let s = 1.0 - t;
        let n = self.hom(t);
        let n1 = ((self.h[1] - self.h[0]) * s + (self.h[2] - self.h[1]) * t) * 2.0;
        let n2 = (self.h[2] - self.h[1] * 2.0 + self.h[0]) * 2.0;
        homogeneous_density(n, n1, n2)
    }
    fn at(&self, t: f64) -> Knot {
        let t = t.min(1.0);
        let p = if t >= 1.0 { self.end } else { project(self.hom(t)) };
        Knot { t, p, d: Point::ZERO }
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
pub(super) struct RationalCubic {
    h: [DVec3; 4],
    end: Point,
}

impl RationalCubic {
    pub(super) fn new(h: [DVec3; 4]) -> RationalCubic {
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
    /// As [`Conic::densities`].
    fn densities(&self, ts: &[f64], out: &mut [f64]) {
        let h = &self.h;
        let (e0, e1, e2) = (h[1] - h[0], h[2] - h[1], h[3] - h[2]);
        let n = ts.len().min(out.len());
        let (ts, out) = (&ts[..n], &mut out[..n]);
        for i in 0..n {
            let t = ts[i];
            let s = 1.0 - t;
            let q =
                h[0] * (s * s * s) + h[1] * (3.0 * s * s * t) + h[2] * (3.0 * s * t * t) + h[3] * (t * t * t);
            let q1 = (e0 * (s * s) + e1 * (2.0 * s * t) + e2 * (t * t)) * 3.0;
            let q2 = ((e1 - e0) * s + (e2 - e1) * t) * 6.0;
            out[i] = homogeneous_density_fast(q, q1, q2);
        }
    }
    fn density(&self, t: f64) -> f64 {
        let h = &self.h;
        let s = 1.0 - t;
        let n = self.blossom(t, t, t);
        let (e0, e1, e2) = (h[1] - h[0], h[2] - h[1], h[3] - h[2]);
        let n1 = (e0 * (s * s) + e1 * (2.0 * s * t) + e2 * (t * t)) * 3.0;
        let n2 = ((e1 - e0) * s + (e2 - e1) * t) * 6.0;
        homogeneous_density(n, n1, n2)
    }
    fn at(&self, t: f64) -> Knot {
        let t = t.min(1.0);
        let p = if t >= 1.0 { self.end } else { project(self.blossom(t, t, t)) };
        Knot { t, p, d: Point::ZERO }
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
        // (L·max|N|)² as pn / pd; |p| ≤ max|N| / min D.
        let (pn, pd) = cubic_peak_sq(q1.z * v.perp_dot(e1), q2.z * v.perp_dot(e2));
        let pd = pd * dmin * dmin;
        let (s1, s2) = (v.dot(e1), v.dot(e2));
        let over = (-s1.min(s2)).max(s1.max(s2) - l2).max(0.0);
        (pn + over * over * pd, pd * l2)
    }
}

/// Any degree, polynomial or rational, in homogeneous form `(w·x, w·y, w)`.
pub(super) struct General {
    h: Vec<DVec3>,
    dh: Vec<DVec3>,
    ddh: Vec<DVec3>,
    end: Point,
}

impl General {
    pub(super) fn new(h: Vec<DVec3>) -> General {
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
    /// Eight a degree: the worth of a higher degree can turn more often along the curve.
    fn marks(&self) -> usize {
        8 * self.h.len().saturating_sub(1).max(3)
    }
    fn density(&self, t: f64) -> f64 {
        let n = de_casteljau3(&self.h, t);
        let n1 = if self.dh.is_empty() { DVec3::ZERO } else { de_casteljau3(&self.dh, t) };
        let n2 = if self.ddh.is_empty() { DVec3::ZERO } else { de_casteljau3(&self.ddh, t) };
        homogeneous_density(n, n1, n2)
    }
    fn at(&self, t: f64) -> Knot {
        let t = t.min(1.0);
        let p = if t >= 1.0 { self.end } else { project(de_casteljau3(&self.h, t)) };
        Knot { t, p, d: Point::ZERO }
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
        // (Conics and rational cubics have their own pieces.) Decide against the tolerance by branch and bound; the value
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Knots of `piece` at the sorted parameters `ts` (with 0 and 1 added), by the batch method.
    fn knots_of<P: Piece>(piece: &P, mut ts: Vec<f64>) -> Knots {
        ts.retain(|t| *t > 0.0 && *t < 1.0);
        ts.sort_by(f64::total_cmp);
        ts.dedup();
        let mut k = Knots {
            t: std::iter::once(0.0).chain(ts).chain(std::iter::once(1.0)).collect(),
            ..Knots::default()
        };
        piece.eval_all(&mut k);
        k
    }

    fn point() -> impl Strategy<Value = Point> {
        (0.0..100.0f64, 0.0..100.0f64).prop_map(|(x, y)| Point::new(x, y))
    }

    proptest! {
        /// The cubic's vectorised loops compute what its per-chord methods do, and its fast
        /// verification never clears a chord that the exact bound does not (the guarantee rests on
        /// that).
        #[test]
        fn cubic_batches_agree_with_the_per_chord_bounds(
            p in prop::array::uniform4(point()),
            ts in prop::collection::vec(0.0..1.0f64, 0..40),
            tol in 0.001..1.0f64,
        ) {
            let cubic = Cubic::new(p);
            let k = knots_of(&cubic, ts);
            let n = k.t.len();
            for i in 0..n {
                let want = cubic.at(k.t[i]);
                let got = k.get(i);
                prop_assert!((want.p - got.p).length() <= 1e-12 * (1.0 + want.p.length()));
                prop_assert!((want.d - got.d).length() <= 1e-12 * (1.0 + want.d.length()));
            }
            prop_assert_eq!(k.get(0).p, p[0]);
            prop_assert_eq!(k.get(n - 1).p, p[3]);
            let tol2 = tol * tol;
            let (mut worths, mut excess) = (Vec::new(), Vec::new());
            let fit = cubic.worths(&k, tol2, &mut worths);
            cubic.excess(&k, tol2, &mut excess);
            prop_assert_eq!(worths.len(), n - 1);
            prop_assert_eq!(excess.len(), n - 1);
            let mut all = true;
            for i in 0..n - 1 {
                let (a, b) = (k.get(i), k.get(i + 1));
                let (num, den) = cubic.estimate_sq(&a, &b, tol);
                all &= num <= tol2 * den;
                let r = worth(num, tol2 * den);
                prop_assert!((worths[i] - r).abs() <= 1e-6 * r.max(1.0), "{} vs {}", worths[i], r);
                if excess[i] <= 0.0 {
                    let (num, den) = cubic.deviation_sq(&a, &b, tol);
                    prop_assert!(num <= tol2 * den * (1.0 + 1e-9), "chord {} cleared but deviates", i);
                }
            }
            prop_assert_eq!(fit, all);
        }

        /// The batched densities (double precision, rational ones without projecting) agree with
        /// the per-point ones (single-precision last steps) for cubics, conics and rational cubics.
        #[test]
        fn batched_densities_agree_with_the_per_point_ones(
            p in prop::array::uniform4(point()),
            w in prop::array::uniform4(0.2..5.0f64),
            ts in prop::collection::vec(0.0..=1.0f64, 1..20),
        ) {
            let h: Vec<DVec3> = p.iter().zip(&w).map(|(q, &w)| DVec3::new(q.x * w, q.y * w, w)).collect();
            let cubic = Cubic::new(p);
            let conic = Conic::new([h[0], h[1], h[2]]);
            let rational = RationalCubic::new([h[0], h[1], h[2], h[3]]);
            let mut out = vec![0.0; ts.len()];
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * a.abs().max(b.abs()) + 1e-9;
            cubic.densities(&ts, &mut out);
            for (t, v) in ts.iter().zip(&out) {
                prop_assert!(close(*v, cubic.density(*t)), "cubic at {}: {} vs {}", t, v, cubic.density(*t));
            }
            conic.densities(&ts, &mut out);
            for (t, v) in ts.iter().zip(&out) {
                prop_assert!(close(*v, conic.density(*t)), "conic at {}: {} vs {}", t, v, conic.density(*t));
            }
            rational.densities(&ts, &mut out);
            for (t, v) in ts.iter().zip(&out) {
                prop_assert!(close(*v, rational.density(*t)), "rational at {}: {} vs {}", t, v, rational.density(*t));
            }
        }
    }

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
    fn bernstein_range_finds_interior_extrema() {
        // 3t(1-t)² d1 + 3t²(1-t) d2 with d1 = d2 = 1: max 3/4 at t = 1/2.
        let (lo, hi) = bernstein3_range(0.0, 1.0, 1.0, 0.0);
        assert!((hi - 0.75).abs() < 1e-12 && lo.abs() < 1e-12);
        let (lo, hi) = bernstein3_range(0.0, 1.0, -1.0, 0.0);
        assert!(hi > 0.0 && lo < 0.0 && (hi + lo).abs() < 1e-12);
    }
}
