//! Projections of the course material, each a 4×4 matrix taking model coordinates (right-handed,
//! z up) to view coordinates: x to the right, y up, z toward the viewer, with `w` carrying the
//! perspective division. Page placement (y down) happens after.

use glam::{DMat4, DVec3, DVec4};

/// A projection and, for depth sorting, whether it is a perspective one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Model → view (homogeneous).
    pub matrix: DMat4,
    /// Whether `w` varies (perspective).
    pub perspective: bool,
    /// The eye in model coordinates (perspective only), for back-face tests.
    pub eye: Option<DVec3>,
    /// The viewing direction in model coordinates (towards the scene) for parallel projections.
    pub view_dir: DVec3,
}

/// A view looking along `-dir` … expressed as the matrix taking model axes to view axes, where the
/// view's z points from the scene toward the viewer along `toward_viewer` and `up` is kept vertical.
fn look(toward_viewer: DVec3, up: DVec3) -> DMat4 {
    let z = toward_viewer.normalize();
    let mut x = up.cross(z);
    if x.length_squared() < 1e-24 {
        x = DVec3::X.cross(z);
        if x.length_squared() < 1e-24 {
            x = DVec3::Y.cross(z);
        }
    }
    let x = x.normalize();
    let y = z.cross(x);
    DMat4::from_cols(
        DVec4::new(x.x, y.x, z.x, 0.0),
        DVec4::new(x.y, y.y, z.y, 0.0),
        DVec4::new(x.z, y.z, z.z, 0.0),
        DVec4::W,
    )
}

fn parallel(toward_viewer: DVec3, up: DVec3) -> Projection {
    Projection {
        matrix: look(toward_viewer, up),
        perspective: false,
        eye: None,
        view_dir: -toward_viewer.normalize(),
    }
}

/// Front view: looking along +y (from −y), z up.
pub fn front() -> Projection {
    parallel(DVec3::NEG_Y, DVec3::Z)
}

/// Top view: looking down −z, y up on the page.
pub fn top() -> Projection {
    parallel(DVec3::Z, DVec3::Y)
}

/// Side view (right side): looking along −x (from +x), z up.
pub fn side() -> Projection {
    parallel(DVec3::X, DVec3::Z)
}

/// Axonometric view: rotate the model by `rot_z` degrees about z, then tilt by `rot_x` about the
/// view's horizontal axis, and project orthographically. Isometric is `rot_z = 45°`,
/// `rot_x = 35.264°` (atan(1/√2)), giving the foreshortening √(2/3) on all three axes.
pub fn axonometric(rot_z: f64, rot_x: f64) -> Projection {
    // Start from the front view and turn the model.
    let m = front().matrix
        * DMat4::from_rotation_x(rot_x.to_radians())
        * DMat4::from_rotation_z(rot_z.to_radians());
    let dir = m.inverse().transform_vector3(DVec3::NEG_Z);
    Projection { matrix: m, perspective: false, eye: None, view_dir: dir.normalize() }
}

/// Isometric: equal foreshortening √(2/3) on all three axes.
pub fn isometric() -> Projection {
    axonometric(45.0, (1.0 / 2f64.sqrt()).atan().to_degrees())
}

/// Dimetric with `x` and `y` foreshortened alike and the vertical half as much: turned 45°, tilted
/// `asin(√7/3)` (then `f_x = f_y = √(8/9)`, `f_z = √(2/9)`).
pub fn dimetric() -> Projection {
    axonometric(45.0, (7f64.sqrt() / 3.0).asin().to_degrees())
}

/// The course's general axonometric projection `T = Pz·R2(φ about y)·R1(α about x)`: its
/// foreshortening factors are the lengths of the projected unit axes.
pub fn axonometric_course(alpha: f64, phi: f64) -> Projection {
    let m = DMat4::from_rotation_y(phi.to_radians()) * DMat4::from_rotation_x(alpha.to_radians());
    let dir = m.inverse().transform_vector3(DVec3::NEG_Z);
    Projection { matrix: m, perspective: false, eye: None, view_dir: dir.normalize() }
}

/// Trimetric with the given rotations (three different foreshortenings in general).
pub fn trimetric(rot_z: f64, rot_x: f64) -> Projection {
    axonometric(rot_z, rot_x)
}

/// Oblique projection: the receding axis (y, into the page) drawn at `angle` degrees from the
/// horizontal, scaled by `factor` (cavalier 1, cabinet ½): `x_p = x + factor·y·cos α`,
/// `y_p = z + factor·y·sin α`.
pub fn oblique(angle: f64, factor: f64) -> Projection {
    let (s, c) = angle.to_radians().sin_cos();
    // Columns: images of the model x, y, z axes; depth z_view = −y (farther into the page).
    let m = DMat4::from_cols(
        DVec4::new(1.0, 0.0, 0.0, 0.0),
        DVec4::new(factor * c, factor * s, -1.0, 0.0),
        DVec4::new(0.0, 1.0, 0.0, 0.0),
        DVec4::W,
    );
    // The projectors run along the direction the matrix sends to (0, 0, ·): solve m·d ∥ z.
    let dir = DVec3::new(-factor * c, 1.0, -factor * s).normalize();
    Projection { matrix: m, perspective: false, eye: None, view_dir: dir }
}

/// Cavalier: receding lines at full length.
pub fn cavalier(angle: f64) -> Projection {
    oblique(angle, 1.0)
}

/// Cabinet: receding lines at half length.
pub fn cabinet(angle: f64) -> Projection {
    oblique(angle, 0.5)
}

/// Perspective from `eye` toward `target` with `up`, vertical field of view `fov` degrees.
/// The image is in units of the distance to the projection plane at the target's distance, so a
/// model at the target keeps about its size; `w` is the distance along the view axis.
pub fn perspective(eye: DVec3, target: DVec3, up: DVec3, fov: f64) -> Result<Projection, String> {
    let dir = target - eye;
    if dir.length().is_nan() || dir.length() <= 1e-12 {
        return Err("the camera's eye and target coincide".into());
    }
    if up.cross(dir).length() < 1e-12 * up.length() * dir.length() {
        return Err("the camera looks along its `up` vector: choose another up".into());
    }
    if !(fov > 0.5 && fov < 179.0) {
        return Err(format!("fov {fov}°: give a field of view between 0.5 and 179 degrees"));
    }
    let view = look(-dir, up) * DMat4::from_translation(-eye);
    // Projection-reference-point distance d: x_p = x·d/(−z), d chosen so the target's plane keeps
    // scale 1 · (1 / tan(fov/2)) normalised to the target distance.
    let dist = dir.length();
    let k = 1.0 / (fov.to_radians() / 2.0).tan();
    let proj = DMat4::from_cols(
        DVec4::new(k * dist, 0.0, 0.0, 0.0),
        DVec4::new(0.0, k * dist, 0.0, 0.0),
        DVec4::new(0.0, 0.0, 1.0, -1.0),
        DVec4::new(0.0, 0.0, 0.0, 0.0),
    );
    Ok(Projection { matrix: proj * view, perspective: true, eye: Some(eye), view_dir: dir.normalize() })
}

/// The course's perspective about the z axis with the projection reference point at `z_prp` and
/// the view plane at `z_vp`: `x_p = x·(z_prp − z_vp)/(z_prp − z)` (likewise y).
pub fn perspective_prp(z_prp: f64, z_vp: f64) -> Projection {
    let d = z_prp - z_vp;
    let m = DMat4::from_cols(
        DVec4::new(d, 0.0, 0.0, 0.0),
        DVec4::new(0.0, d, 0.0, 0.0),
        DVec4::new(0.0, 0.0, 1.0, -1.0),
        DVec4::new(0.0, 0.0, 0.0, z_prp),
    );
    Projection {
        matrix: m,
        perspective: true,
        eye: Some(DVec3::new(0.0, 0.0, z_prp)),
        view_dir: DVec3::NEG_Z,
    }
}

impl Projection {
    /// The projected point `(x, y)` and a depth that grows toward the viewer, or `None` behind the eye.
    pub fn project(&self, p: DVec3) -> Option<(f64, f64, f64)> {
        let h = self.matrix * p.extend(1.0);
        if self.perspective {
            if h.w <= 1e-9 {
                return None;
            }
            // 1/w: grows toward the viewer, and is linear across planes in screen space.
            Some((h.x / h.w, h.y / h.w, 1.0 / h.w))
        } else {
            Some((h.x, h.y, h.z))
        }
    }

    /// Whether a face with (outward) normal `n` through point `p` faces the viewer.
    pub fn faces_viewer(&self, p: DVec3, n: DVec3) -> bool {
        match self.eye {
            Some(e) if self.perspective => n.dot(e - p) > 0.0,
            _ => n.dot(-self.view_dir) > 0.0,
        }
    }
}
