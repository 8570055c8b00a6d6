//! Primitive solids as meshes (outward faces, counter-clockwise seen from outside), surfaces of
//! revolution and sweeps.

use super::Mesh;
use glam::{DVec2, DVec3};
use std::f64::consts::{PI, TAU};

/// An axis-aligned box of the given size, centred at the origin (6 quads).
pub fn cuboid(size: DVec3) -> Mesh {
    let h = size / 2.0;
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    let faces = vec![
        vec![0, 2, 3, 1],
        vec![4, 5, 7, 6],
        vec![0, 1, 5, 4],
        vec![2, 6, 7, 3],
        vec![0, 4, 6, 2],
        vec![1, 3, 7, 5],
    ];
    Mesh::new(v, faces)
}

/// A square pyramid: base `base` wide centred at z = −height/2, apex at +height/2.
pub fn pyramid(base: f64, height: f64) -> Mesh {
    let (b, h) = (base / 2.0, height / 2.0);
    let v = vec![
        DVec3::new(-b, -b, -h),
        DVec3::new(b, -b, -h),
        DVec3::new(b, b, -h),
        DVec3::new(-b, b, -h),
        DVec3::new(0.0, 0.0, h),
    ];
    Mesh::new(v, vec![vec![0, 3, 2, 1], vec![0, 1, 4], vec![1, 2, 4], vec![2, 3, 4], vec![3, 0, 4]])
}

/// A surface of revolution: the profile `(r, z)` (r ≥ 0) turned about the z axis in `segments`
/// steps. Profile points on the axis become single vertices (poles); a closed profile makes a torus-like
/// surface.
pub fn lathe(profile: &[DVec2], segments: usize, closed: bool) -> Mesh {
    lathe_with_uv(profile, segments, closed).0
}

/// [`lathe`] and the surface parameters of each face corner: `u` the turn about the axis (`0–1`),
/// `v` the length along the profile (`0–1`), for hatching along the parallels and meridians.
///
/// ```
/// let (m, uv) = penplot::wire::primitives::lathe_with_uv(
///     &[glam::DVec2::new(1.0, 0.0), glam::DVec2::new(1.0, 1.0)], 8, false);
/// assert_eq!(uv.len(), m.faces.len());
/// assert_eq!(uv[0], vec![glam::DVec2::new(0.0, 0.0), glam::DVec2::new(0.125, 0.0), glam::DVec2::new(0.125, 1.0), glam::DVec2::new(0.0, 1.0)]);
/// ```
pub fn lathe_with_uv(profile: &[DVec2], segments: usize, closed: bool) -> (Mesh, Vec<Vec<DVec2>>) {
    let segments = segments.max(3);
    let mut v = Vec::new();
    let mut rings: Vec<Vec<u32>> = Vec::new();
    for p in profile {
        if p.x.abs() < 1e-12 {
            v.push(DVec3::new(0.0, 0.0, p.y));
            rings.push(vec![(v.len() - 1) as u32; segments]);
        } else {
            let start = v.len() as u32;
            for k in 0..segments {
                let a = TAU * k as f64 / segments as f64;
                v.push(DVec3::new(p.x * a.cos(), p.x * a.sin(), p.y));
            }
            rings.push((0..segments as u32).map(|k| start + k).collect());
        }
    }
    // Length along the profile (closing back to the start when closed), as 0–1.
    let n = rings.len();
    let mut along = vec![0.0f64; n + 1];
    for i in 0..n {
        let next = if i + 1 < n { profile[i + 1] } else { profile[0] };
        along[i + 1] = along[i] + if i + 1 < n || closed { profile[i].distance(next) } else { 0.0 };
    }
    let total = if closed { along[n] } else { along[n.saturating_sub(1)] };
    let total = if total > 0.0 { total } else { 1.0 };
    let mut faces = Vec::new();
    let mut uvs = Vec::new();
    let pairs = if closed { n } else { n.saturating_sub(1) };
    for i in 0..pairs {
        let (r0, r1) = (&rings[i], &rings[(i + 1) % n]);
        let (v0, v1) = (along[i] / total, along[i + 1] / total);
        for k in 0..segments {
            let k1 = (k + 1) % segments;
            let (u0, u1) = (k as f64 / segments as f64, (k + 1) as f64 / segments as f64);
            let corners = [
                (r0[k], DVec2::new(u0, v0)),
                (r0[k1], DVec2::new(u1, v0)),
                (r1[k1], DVec2::new(u1, v1)),
                (r1[k], DVec2::new(u0, v1)),
            ];
            let mut f: Vec<(u32, DVec2)> = Vec::with_capacity(4);
            for c in corners {
                match f.last_mut() {
                    // A pole: one vertex, at the middle of the turn it stands for.
                    Some(last) if last.0 == c.0 => last.1 = (last.1 + c.1) / 2.0,
                    _ => f.push(c),
                }
            }
            if f.len() > 1 && f.first().map(|c| c.0) == f.last().map(|c| c.0) {
                let l = f.pop().map(|c| c.1).unwrap_or_default();
                f[0].1 = (f[0].1 + l) / 2.0;
            }
            if f.len() >= 3 {
                faces.push(f.iter().map(|c| c.0).collect());
                uvs.push(f.iter().map(|c| c.1).collect());
            }
        }
    }
    (Mesh::new(v, faces), uvs)
}

/// A cylinder of `radius` and `height` about z, centred, with `segments` sides and capped ends.
pub fn cylinder(radius: f64, height: f64, segments: usize) -> Mesh {
    lathe(&cylinder_profile(radius, height), segments, false)
}

/// The profile `(r, z)` [`cylinder`] turns: base centre, base rim, top rim, top centre.
pub fn cylinder_profile(radius: f64, height: f64) -> Vec<DVec2> {
    let h = height / 2.0;
    vec![DVec2::new(0.0, -h), DVec2::new(radius, -h), DVec2::new(radius, h), DVec2::new(0.0, h)]
}

/// A cone of base `radius` and `height` about z, centred, with a capped base.
pub fn cone(radius: f64, height: f64, segments: usize) -> Mesh {
    lathe(&cone_profile(radius, height), segments, false)
}

/// The profile `(r, z)` [`cone`] turns: base centre, base rim, apex.
pub fn cone_profile(radius: f64, height: f64) -> Vec<DVec2> {
    let h = height / 2.0;
    vec![DVec2::new(0.0, -h), DVec2::new(radius, -h), DVec2::new(0.0, h)]
}

/// A UV sphere (also an ellipsoid after scaling).
pub fn sphere(radius: f64, segments: usize, rings: usize) -> Mesh {
    lathe(&sphere_profile(radius, rings), segments, false)
}

/// The profile `(r, z)` [`sphere`] turns: a half circle from pole to pole in `rings` steps.
pub fn sphere_profile(radius: f64, rings: usize) -> Vec<DVec2> {
    let rings = rings.max(2);
    (0..=rings)
        .map(|i| {
            let a = -PI / 2.0 + PI * i as f64 / rings as f64;
            DVec2::new(if i == 0 || i == rings { 0.0 } else { radius * a.cos() }, radius * a.sin())
        })
        .collect()
}

/// A torus about z: centre-line `radius`, `tube` radius.
pub fn torus(radius: f64, tube: f64, segments: usize, rings: usize) -> Mesh {
    lathe(&torus_profile(radius, tube, rings), segments, true)
}

/// The closed profile `(r, z)` [`torus`] turns: a circle of `tube` about `(radius, 0)`.
pub fn torus_profile(radius: f64, tube: f64, rings: usize) -> Vec<DVec2> {
    let rings = rings.max(3);
    (0..rings)
        .map(|i| {
            let a = TAU * i as f64 / rings as f64;
            DVec2::new(radius + tube * a.cos(), tube * a.sin())
        })
        .collect()
}

/// A superellipsoid with `radii` and exponents `e1` (north–south) and `e2` (east–west).
pub fn superellipsoid(radii: DVec3, e1: f64, e2: f64, segments: usize, rings: usize) -> Mesh {
    let sp = |w: f64, m: f64| w.signum() * w.abs().powf(m);
    let mut m = sphere(1.0, segments, rings);
    for v in &mut m.vertices {
        let lat = v.z.clamp(-1.0, 1.0).asin();
        let lon = v.y.atan2(v.x);
        let (cl, sl) = (lat.cos(), lat.sin());
        *v = DVec3::new(
            radii.x * sp(cl, e1) * sp(lon.cos(), e2),
            radii.y * sp(cl, e1) * sp(lon.sin(), e2),
            radii.z * sp(sl, e1),
        );
    }
    m
}

/// A sweep (extrusion) of a closed 2D outline along z by `height`, capped.
pub fn extrude(outline: &[DVec2], height: f64) -> Mesh {
    let n = outline.len();
    let mut v: Vec<DVec3> = outline.iter().map(|p| p.extend(0.0)).collect();
    v.extend(outline.iter().map(|p| p.extend(height)));
    let mut faces = vec![(0..n as u32).rev().collect::<Vec<_>>(), (n as u32..2 * n as u32).collect()];
    for k in 0..n as u32 {
        let k1 = (k + 1) % n as u32;
        faces.push(vec![k, k1, k1 + n as u32, k + n as u32]);
    }
    Mesh::new(v, faces)
}
