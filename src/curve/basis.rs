//! Cubic basis matrices and the change of basis `G2 = M2⁻¹·M1·G1` that turns any cubic family's
//! geometry vector into Bézier control points.
//!
//! A cubic segment is `P(t) = [t³ t² t 1] · M · G` for a basis matrix `M` and a geometry vector `G`
//! of four points (Hearn & Baker §10). Two representations of the same segment have
//! `M1·G1 = M2·G2`, hence `G2 = M2⁻¹·M1·G1`; with `M2` the Bézier matrix this is the exact Bézier form.

use crate::geom::Point;

/// A 4×4 basis matrix, rows for `t³, t², t, 1`, columns for the four geometry entries.
pub type Basis = [[f64; 4]; 4];

/// The Bézier basis matrix `M_B`.
pub const BEZIER: Basis =
    [[-1.0, 3.0, -3.0, 1.0], [3.0, -6.0, 3.0, 0.0], [-3.0, 3.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]];

/// The inverse of the Bézier basis matrix, `M_B⁻¹`.
pub const BEZIER_INV: Basis = [
    [0.0, 0.0, 0.0, 1.0],
    [0.0, 0.0, 1.0 / 3.0, 1.0],
    [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0],
    [1.0, 1.0, 1.0, 1.0],
];

/// The Hermite basis matrix `M_H`, for `G = [P0, P1, T0, T1]` (points, then tangents).
pub const HERMITE: Basis =
    [[2.0, -2.0, 1.0, 1.0], [-3.0, 3.0, -2.0, -1.0], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]];

/// The uniform cubic B-spline basis matrix, for four consecutive control points.
pub const BSPLINE: Basis = [
    [-1.0 / 6.0, 3.0 / 6.0, -3.0 / 6.0, 1.0 / 6.0],
    [3.0 / 6.0, -6.0 / 6.0, 3.0 / 6.0, 0.0],
    [-3.0 / 6.0, 0.0, 3.0 / 6.0, 0.0],
    [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0, 0.0],
];

/// The cardinal-spline basis matrix with tension parameter `s` (tangent `s·(P_{k+1} − P_{k−1})`), for
/// `G = [P_{k−1}, P_k, P_{k+1}, P_{k+2}]`; `s = 1/2` is Catmull–Rom.
pub fn cardinal(s: f64) -> Basis {
    [
        [-s, 2.0 - s, s - 2.0, s],
        [2.0 * s, s - 3.0, 3.0 - 2.0 * s, -s],
        [-s, 0.0, s, 0.0],
        [0.0, 1.0, 0.0, 0.0],
    ]
}

/// Barsky's uniform cubic beta-spline basis matrix with bias `β1` and tension `β2`, for four
/// consecutive control points; `β1 = 1, β2 = 0` is the uniform cubic B-spline.
pub fn beta_spline(b1: f64, b2: f64) -> Basis {
    let (b1_2, b1_3) = (b1 * b1, b1 * b1 * b1);
    let delta = 2.0 * b1_3 + 4.0 * b1_2 + 4.0 * b1 + b2 + 2.0;
    let m = [
        [
            -2.0 * b1_3,
            2.0 * b1_3 + 2.0 * b1_2 + 2.0 * b1 + 2.0 * b2,
            -2.0 * b1_2 - 2.0 * b1 - 2.0 * b2 - 2.0,
            2.0,
        ],
        [6.0 * b1_3, -6.0 * b1_3 - 6.0 * b1_2 - 3.0 * b2, 6.0 * b1_2 + 3.0 * b2, 0.0],
        [-6.0 * b1_3, 6.0 * b1_3 - 6.0 * b1, 6.0 * b1, 0.0],
        [2.0 * b1_3, 4.0 * b1_2 + 4.0 * b1 + b2, 2.0, 0.0],
    ];
    m.map(|row| row.map(|v| v / delta))
}

/// The product of two basis matrices.
pub fn mul(a: &Basis, b: &Basis) -> Basis {
    let mut r = [[0.0; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// Applies a matrix to a geometry vector of points.
pub fn apply(m: &Basis, g: &[Point; 4]) -> [Point; 4] {
    let mut out = [Point::ZERO; 4];
    for (i, o) in out.iter_mut().enumerate() {
        *o = g[0] * m[i][0] + g[1] * m[i][1] + g[2] * m[i][2] + g[3] * m[i][3];
    }
    out
}

/// Bézier control points of the segment `[t³ t² t 1]·M·G`: `M_B⁻¹·M·G`.
pub fn to_bezier(m: &Basis, g: &[Point; 4]) -> [Point; 4] {
    apply(&mul(&BEZIER_INV, m), g)
}

/// Evaluates `[t³ t² t 1]·M·G`.
pub fn eval(m: &Basis, g: &[Point; 4], t: f64) -> Point {
    let c = apply(m, g);
    ((c[0] * t + c[1]) * t + c[2]) * t + c[3]
}

/// Evaluates the derivative of `[t³ t² t 1]·M·G`.
pub fn deriv(m: &Basis, g: &[Point; 4], t: f64) -> Point {
    let c = apply(m, g);
    (c[0] * (3.0 * t) + c[1] * 2.0) * t + c[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bezier_inverse_is_the_inverse() {
        let id = mul(&BEZIER_INV, &BEZIER);
        for (i, row) in id.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn beta_spline_reduces_to_bspline() {
        let m = beta_spline(1.0, 0.0);
        for i in 0..4 {
            for j in 0..4 {
                assert!((m[i][j] - BSPLINE[i][j]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn conversion_round_trips_and_preserves_the_curve() {
        let g = [Point::new(0.0, 0.0), Point::new(3.0, 5.0), Point::new(7.0, -2.0), Point::new(9.0, 4.0)];
        for m in [HERMITE, BSPLINE, cardinal(0.3), beta_spline(1.7, 2.5)] {
            let b = to_bezier(&m, &g);
            // Back to power form through M_B and compare with M·G.
            let via_bezier = apply(&BEZIER, &b);
            let direct = apply(&m, &g);
            for k in 0..4 {
                assert!((via_bezier[k] - direct[k]).length() < 1e-12);
            }
            for i in 0..=10 {
                let t = i as f64 / 10.0;
                let bez = crate::curve::Bezier::new(b.to_vec()).unwrap();
                assert!((bez.eval(t) - eval(&m, &g, t)).length() < 1e-12);
            }
        }
    }
}
