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
    let mut faces = Vec::new();
    let n = rings.len();
    let pairs = if closed { n } else { n.saturating_sub(1) };
    for i in 0..pairs {
        let (r0, r1) = (&rings[i], &rings[(i + 1) % n]);
        for k in 0..segments {
            let k1 = (k + 1) % segments;
            let mut f = vec![r0[k], r0[k1], r1[k1], r1[k]];
            f.dedup();
            if f.first() == f.last() && f.len() > 1 {
                f.pop();
            }
            if f.len() >= 3 {
                faces.push(f);
            }
        }
    }
    Mesh::new(v, faces)
}

/// A cylinder of `radius` and `height` about z, centred, with `segments` sides and capped ends.
pub fn cylinder(radius: f64, height: f64, segments: usize) -> Mesh {
    let h = height / 2.0;
    lathe(
        &[DVec2::new(0.0, -h), DVec2::new(radius, -h), DVec2::new(radius, h), DVec2::new(0.0, h)],
        segments,
        false,
    )
}

/// A cone of base `radius` and `height` about z, centred, with a capped base.
pub fn cone(radius: f64, height: f64, segments: usize) -> Mesh {
    let h = height / 2.0;
    lathe(&[DVec2::new(0.0, -h), DVec2::new(radius, -h), DVec2::new(0.0, h)], segments, false)
}

/// A UV sphere (also an ellipsoid after scaling).
pub fn sphere(radius: f64, segments: usize, rings: usize) -> Mesh {
    let rings = rings.max(2);
    let profile: Vec<DVec2> = (0..=rings)
        .map(|i| {
            let a = -PI / 2.0 + PI * i as f64 / rings as f64;
            DVec2::new(if i == 0 || i == rings { 0.0 } else { radius * a.cos() }, radius * a.sin())
        })
        .collect();
    lathe(&profile, segments, false)
}

/// A torus about z: centre-line `radius`, `tube` radius.
pub fn torus(radius: f64, tube: f64, segments: usize, rings: usize) -> Mesh {
    let rings = rings.max(3);
    let profile: Vec<DVec2> = (0..rings)
        .map(|i| {
            let a = TAU * i as f64 / rings as f64;
            DVec2::new(radius + tube * a.cos(), tube * a.sin())
        })
        .collect();
    lathe(&profile, segments, true)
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
