//! Natural cubic splines: the C2 interpolating cubic through points, from a tridiagonal solve.

use super::hermite::{cubic_path, locate};
use super::{basis, check_count, check_points, BezierPath, Curve};
use crate::geom::Point;

/// The C2 cubic spline through `points` with uniform parameter (segment `i` over `[i, i + 1]`).
///
/// The tangents `D_i` solve `D_{i−1} + 4D_i + D_{i+1} = 3(P_{i+1} − P_{i−1})`; an open curve has the
/// natural end conditions `P'' = 0` (`2D_0 + D_1 = 3(P_1 − P_0)` and its mirror), a closed one wraps
/// the system around (a cyclic tridiagonal solve). Each segment is then a Hermite cubic.
#[derive(Clone, Debug, PartialEq)]
pub struct NaturalSpline {
    /// The points passed through.
    pub points: Vec<Point>,
    /// Whether the curve closes back to its first point.
    pub closed: bool,
    segs: Vec<[Point; 4]>,
}

impl NaturalSpline {
    /// A checked natural spline (at least two points; three for a closed one).
    pub fn new(points: Vec<Point>, closed: bool) -> Result<NaturalSpline, String> {
        let mut pts = points.clone();
        if closed && pts.len() > 3 && pts.first() == pts.last() {
            pts.pop();
        }
        check_count(&pts, if closed { 3 } else { 2 }, "a natural spline")?;
        check_points(&pts, "a natural spline")?;
        let n = pts.len();
        let d = if closed {
            let rhs: Vec<Point> = (0..n).map(|i| (pts[(i + 1) % n] - pts[(i + n - 1) % n]) * 3.0).collect();
            solve_cyclic(n, 1.0, 4.0, 1.0, &rhs)
        } else {
            let mut diag = vec![4.0; n];
            diag[0] = 2.0;
            diag[n - 1] = 2.0;
            let rhs: Vec<Point> = (0..n)
                .map(|i| {
                    if i == 0 {
                        (pts[1] - pts[0]) * 3.0
                    } else if i == n - 1 {
                        (pts[n - 1] - pts[n - 2]) * 3.0
                    } else {
                        (pts[i + 1] - pts[i - 1]) * 3.0
                    }
                })
                .collect();
            solve_tridiagonal(&vec![1.0; n], &diag, &vec![1.0; n], &rhs)
        };
        let segs = if closed {
            (0..n).map(|i| [pts[i], pts[(i + 1) % n], d[i], d[(i + 1) % n]]).collect()
        } else {
            (0..n - 1).map(|i| [pts[i], pts[i + 1], d[i], d[i + 1]]).collect()
        };
        Ok(NaturalSpline { points, closed, segs })
    }

    /// The tangent at each point (the solution of the tridiagonal system).
    pub fn tangents(&self) -> Vec<Point> {
        self.segs.iter().map(|g| g[2]).collect()
    }
}

/// Thomas algorithm for `a_i x_{i−1} + b_i x_i + c_i x_{i+1} = r_i` (a_0 and c_{n−1} unused); the
/// systems here are strictly diagonally dominant, so no pivoting is needed.
pub(crate) fn solve_tridiagonal(a: &[f64], b: &[f64], c: &[f64], r: &[Point]) -> Vec<Point> {
    let n = r.len();
    let mut cp = vec![0.0; n];
    let mut dp = vec![Point::ZERO; n];
    cp[0] = c[0] / b[0];
    dp[0] = r[0] / b[0];
    for i in 1..n {
        let m = b[i] - a[i] * cp[i - 1];
        cp[i] = c[i] / m;
        dp[i] = (r[i] - dp[i - 1] * a[i]) / m;
    }
    let mut x = vec![Point::ZERO; n];
    x[n - 1] = dp[n - 1];
    for i in (0..n - 1).rev() {
        x[i] = dp[i] - x[i + 1] * cp[i];
    }
    x
}

/// Cyclic tridiagonal solve with constant coefficients (sub `a`, diagonal `b`, super `c`, and the
/// corners `a` and `c` that close the cycle), by the Sherman–Morrison correction of the Thomas solve.
fn solve_cyclic(n: usize, a: f64, b: f64, c: f64, r: &[Point]) -> Vec<Point> {
    if n == 3 {
        // Too small for the correction; solve the dense 3×3 system (a = c, symmetric circulant).
        let m = [[b, c, a], [a, b, c], [c, a, b]];
        return solve_dense(&m, r);
    }
    let gamma = -b;
    let mut bb = vec![b; n];
    bb[0] = b - gamma;
    bb[n - 1] = b - a * c / gamma;
    let av = vec![a; n];
    let cv = vec![c; n];
    let x = solve_tridiagonal(&av, &bb, &cv, r);
    let mut u = vec![Point::ZERO; n];
    u[0] = Point::splat(gamma);
    u[n - 1] = Point::splat(c);
    let z = solve_tridiagonal(&av, &bb, &cv, &u);
    let fact = (x[0] + x[n - 1] * (a / gamma)) / (Point::splat(1.0) + z[0] + z[n - 1] * (a / gamma));
    (0..n).map(|i| x[i] - fact * z[i]).collect()
}

fn solve_dense(m: &[[f64; 3]; 3], r: &[Point]) -> Vec<Point> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    (0..3)
        .map(|col| {
            let mut out = Point::ZERO;
            for comp in 0..2 {
                let mut mm = *m;
                for row in 0..3 {
                    mm[row][col] = if comp == 0 { r[row].x } else { r[row].y };
                }
                let v = det(&mm) / d;
                if comp == 0 {
                    out.x = v
                } else {
                    out.y = v
                }
            }
            out
        })
        .collect()
}

impl Curve for NaturalSpline {
    fn domain(&self) -> (f64, f64) {
        (0.0, self.segs.len() as f64)
    }
    fn eval(&self, t: f64) -> Point {
        let (i, u) = locate(t, self.segs.len());
        basis::eval(&basis::HERMITE, &self.segs[i], u)
    }
    fn deriv(&self, t: f64) -> Point {
        let (i, u) = locate(t, self.segs.len());
        basis::deriv(&basis::HERMITE, &self.segs[i], u)
    }
    fn to_bezier(&self) -> BezierPath {
        cubic_path(self.segs.iter().map(|g| {
            let mut b = basis::to_bezier(&basis::HERMITE, g);
            b[0] = g[0];
            b[3] = g[1];
            b
        }))
    }
}
