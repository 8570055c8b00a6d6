//! 3D homogeneous transforms (4×4): translate, scale about a fixed point, rotate about the axes and
//! about an arbitrary axis, reflect, shear.

use glam::{DMat4, DVec3, DVec4};

/// Translation by `t`.
pub fn translate(t: DVec3) -> DMat4 {
    DMat4::from_translation(t)
}

/// Scaling by `s` about the fixed point `p`: `T(p)·S(s)·T(−p)`.
pub fn scale_about(s: DVec3, p: DVec3) -> DMat4 {
    DMat4::from_translation(p) * DMat4::from_scale(s) * DMat4::from_translation(-p)
}

/// Rotation about x by `deg` degrees (right-handed: y toward z).
pub fn rotate_x(deg: f64) -> DMat4 {
    DMat4::from_rotation_x(deg.to_radians())
}

/// Rotation about y by `deg` degrees (z toward x).
pub fn rotate_y(deg: f64) -> DMat4 {
    DMat4::from_rotation_y(deg.to_radians())
}

/// Rotation about z by `deg` degrees (x toward y).
pub fn rotate_z(deg: f64) -> DMat4 {
    DMat4::from_rotation_z(deg.to_radians())
}

/// Rotation by `deg` degrees about the axis through `p1` and `p2`, composed as the course's five
/// steps: translate `p1` to the origin, rotate the axis into the xz plane (about x), rotate it onto z
/// (about y), rotate about z, then undo the alignment and the translation.
pub fn rotate_about_axis(p1: DVec3, p2: DVec3, deg: f64) -> DMat4 {
    let u = (p2 - p1).normalize_or_zero();
    if u == DVec3::ZERO {
        return DMat4::IDENTITY;
    }
    let (a, b, c) = (u.x, u.y, u.z);
    let d = (b * b + c * c).sqrt();
    // Rx(α) with cos α = c/d, sin α = b/d takes u into the xz plane (identity when u is on x).
    let rx = if d > 1e-15 {
        DMat4::from_cols(
            DVec4::X,
            DVec4::new(0.0, c / d, b / d, 0.0),
            DVec4::new(0.0, -b / d, c / d, 0.0),
            DVec4::W,
        )
    } else {
        DMat4::IDENTITY
    };
    // Ry(β) with cos β = d, sin β = −a takes it onto z.
    let ry = DMat4::from_cols(DVec4::new(d, 0.0, a, 0.0), DVec4::Y, DVec4::new(-a, 0.0, d, 0.0), DVec4::W);
    let t = DMat4::from_translation(-p1);
    t.inverse() * rx.inverse() * ry.inverse() * rotate_z(deg) * ry * rx * t
}

/// Reflection through the plane through the origin with normal `n`.
pub fn reflect(n: DVec3) -> DMat4 {
    let n = n.normalize_or_zero();
    let m = glam::DMat3::IDENTITY - 2.0 * glam::DMat3::from_cols(n * n.x, n * n.y, n * n.z);
    DMat4::from_mat3(m)
}

/// Shear: x += shx·z and y += shy·z (the z-shear of the course material).
pub fn shear_z(shx: f64, shy: f64) -> DMat4 {
    DMat4::from_cols(DVec4::X, DVec4::Y, DVec4::new(shx, shy, 1.0, 0.0), DVec4::W)
}
