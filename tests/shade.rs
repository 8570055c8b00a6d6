//! Shaded 3D (issue #35): the ink a hatched sphere puts on the paper falls as the light on it rises
//! (measured from the PNG preview), no hatch line lies on a hidden face or outside the silhouette
//! (ray casting), surface hatching follows the parameter lines, and bad `shade` tables are one-line
//! errors.

mod common;

use common::{run, run_capped, write};
use glam::{DVec2, DVec3};
use penplot::wire::shade::{hatch, Follow, Light, Model, Shading};
use penplot::wire::{primitives as pr, projection as pj, transform as tf, Mesh, Projection};
use std::time::Duration;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// Spearman's rank correlation (no ties expected; ties get the order they come in).
fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let rank = |v: &[f64]| {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        let mut r = vec![0.0; v.len()];
        for (k, &i) in idx.iter().enumerate() {
            r[i] = k as f64;
        }
        r
    };
    let (ra, rb) = (rank(a), rank(b));
    let n = a.len() as f64;
    let d2: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - y) * (x - y)).sum();
    1.0 - 6.0 * d2 / (n * (n * n - 1.0))
}

/// The ink in ten rings of equal intensity round the light's pole of a sphere lit from the viewer,
/// from the PNG preview: darkness (1 − luminance) averaged over each ring's pixels.
fn ring_ink(model: &str) -> (Vec<f64>, Vec<f64>) {
    let dir = tmp();
    let d = dir.path();
    // The front view looks along +y: the light at −y is behind the viewer, its pole the disc's centre.
    let scene = format!(
        "[page]\nsize = [120, 120]\n\n[[wireframe]]\nmodel = \"sphere\"\nparams = {{ radius = 1, segments = 64, rings = 32 }}\n\
         projection = \"front\"\nat = [60, 60]\nsize = 100\n\
         shade = {{ lights = [{{ direction = [0, -1, 0], intensity = 1.0 }}], ambient = 0.0, model = \"{model}\" }}\n"
    );
    write(d, "sphere.toml", scene);
    let dpi = 200.0;
    let o = run(&["preview", "sphere.toml", "-o", "sphere.png", "--dpi", &dpi.to_string()], d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = std::fs::read(d.join("sphere.png")).expect("the preview");
    let pix = tiny_skia::Pixmap::decode_png(&png).expect("a PNG");
    let mm = 25.4 / dpi;
    let (c, r) = (DVec2::new(60.0, 60.0), 50.0f64);
    // The outline's own width at the rim is left out: intensities from c0 (1 mm inside the rim)
    // to 1 are cut into ten rings of equal intensity steps, ring k holding the points whose
    // intensity cos θ is in [c0 + k·(1 − c0)/10, c0 + (k + 1)·(1 − c0)/10).
    let rim = r - 1.0;
    let c0 = (1.0 - (rim / r).powi(2)).sqrt();
    let mut ink = [0.0; 10];
    let mut count = [0usize; 10];
    for y in 0..pix.height() {
        for x in 0..pix.width() {
            let p = DVec2::new((x as f64 + 0.5) * mm, (y as f64 + 0.5) * mm);
            let rho = p.distance(c);
            if rho >= rim {
                continue;
            }
            let cos = (1.0 - (rho / r).powi(2)).sqrt();
            let k = (((cos - c0) / (1.0 - c0) * 10.0) as usize).min(9);
            let px = pix.pixel(x, y).expect("in the image");
            let lum = (px.red() as f64 + px.green() as f64 + px.blue() as f64) / (3.0 * 255.0);
            ink[k] += 1.0 - lum;
            count[k] += 1;
        }
    }
    let ink: Vec<f64> = ink.iter().zip(&count).map(|(i, n)| i / (*n).max(1) as f64).collect();
    let intensity: Vec<f64> = (0..10).map(|k| c0 + (1.0 - c0) * (k as f64 + 0.5) / 10.0).collect();
    (intensity, ink)
}

#[test]
fn ink_on_a_shaded_sphere_falls_as_the_light_rises() {
    for model in ["flat", "smooth"] {
        let (intensity, ink) = ring_ink(model);
        let rho = spearman(&intensity, &ink);
        eprintln!("{model}: ink by ring {ink:.3?}, Spearman ρ {rho:.3}");
        assert!(rho <= -0.95, "{model}: ρ = {rho}, ink {ink:?}");
        // The darkest ring is well inked, the brightest left as paper.
        assert!(ink[0] > 0.3 && ink[9] < 0.05, "{model}: {ink:?}");
    }
}

fn ray_triangle(o: DVec3, d: DVec3, a: DVec3, b: DVec3, c: DVec3) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-14 {
        return None;
    }
    let s = o - a;
    let u = s.dot(h) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= -1e-12 && v >= -1e-12 && u + v <= 1.0 + 1e-12 && t > 0.0).then_some(t)
}

/// For samples along every hatch segment: unprojected onto the face it was drawn for, the point is
/// inside that face, and no face of the scene is nearer along the view ray. Returns the samples
/// tested and the screen samples, for the caller's own checks.
fn check_by_ray_casting(meshes: &[Mesh], proj: &Projection, shading: &Shading) -> Vec<DVec2> {
    let h = hatch(meshes, &[None, None], proj, shading, 0.02).expect("hatching");
    assert!(h.segments.len() > 100, "only {} hatch segments", h.segments.len());
    // Faces numbered across the meshes, as hatch numbers them.
    let faces: Vec<(usize, usize)> =
        meshes.iter().enumerate().flat_map(|(mi, m)| (0..m.faces.len()).map(move |fi| (mi, fi))).collect();
    let inv = proj.matrix.inverse();
    let toward_viewer = (inv.transform_point3(DVec3::Z) - inv.transform_point3(DVec3::ZERO)).normalize();
    let (mut samples, mut bad_face, mut hidden) = (Vec::new(), 0usize, 0usize);
    for (seg, &f) in h.segments.iter().zip(&h.faces) {
        let (mi, fi) = faces[f as usize];
        let mesh = &meshes[mi];
        let (n, dd) = mesh.face_plane(fi).expect("a hatched face has a plane");
        for k in 0..8 {
            let s = seg[0].lerp(seg[1], (k as f64 + 0.5) / 8.0);
            samples.push(s);
            // The view ray through the sample, met with the face's plane.
            let a = inv.transform_point3(DVec3::new(s.x, s.y, 0.0));
            let z = -(n.dot(a) + dd) / n.dot(toward_viewer);
            let p = a + toward_viewer * z;
            // Inside the face (fan triangles, a hair of tolerance).
            let fv = &mesh.faces[fi];
            let inside = (1..fv.len() - 1).any(|t| {
                let (a, b, c) = (
                    mesh.vertices[fv[0] as usize],
                    mesh.vertices[fv[t] as usize],
                    mesh.vertices[fv[t + 1] as usize],
                );
                ray_triangle(p + n * 1e-6, -n, a, b, c).is_some()
            });
            if !inside {
                bad_face += 1;
            }
            // Nothing nearer along the ray toward the viewer.
            let blocked = meshes.iter().enumerate().any(|(mj, m)| {
                m.faces.iter().enumerate().any(|(gi, g)| {
                    if mj == mi && gi == fi {
                        return false;
                    }
                    (1..g.len() - 1).any(|t| {
                        let (a, b, c) = (
                            m.vertices[g[0] as usize],
                            m.vertices[g[t] as usize],
                            m.vertices[g[t + 1] as usize],
                        );
                        ray_triangle(p, toward_viewer, a, b, c).is_some_and(|t| t > 1e-7)
                    })
                })
            });
            if blocked {
                hidden += 1;
            }
        }
    }
    let n = samples.len();
    assert_eq!(bad_face, 0, "{bad_face} of {n} samples off the face they were drawn for");
    assert_eq!(hidden, 0, "{hidden} of {n} samples on a hidden face");
    samples
}

#[test]
fn no_hatch_line_lies_on_a_hidden_face_or_outside_the_silhouette() {
    let shading = Shading {
        lights: vec![Light::new(DVec3::new(-1.0, -2.0, 1.5), 1.0).expect("a light")],
        ambient: 0.0,
        ..Shading::default()
    };
    // A sphere half in front of a box, in an isometric and a trimetric view: the box's hatching
    // must stop where the sphere covers it, and the far side of the sphere is never hatched.
    let sphere = pr::sphere(1.0, 32, 16);
    let mut cube = pr::cuboid(DVec3::splat(1.6));
    cube.transform(&tf::translate(DVec3::new(0.9, 0.9, 0.0)));
    for proj in [pj::isometric(), pj::trimetric(20.0, 30.0)] {
        for model in [Model::Flat, Model::Smooth] {
            let s = Shading { model, ..shading.clone() };
            check_by_ray_casting(&[sphere.clone(), cube.clone()], &proj, &s);
        }
    }
    // The sphere alone: every sample inside its projected silhouette (the disc of radius 1 about
    // the centre's image).
    let proj = pj::isometric();
    let samples = check_by_ray_casting(&[sphere, Mesh::default()], &proj, &shading);
    let c = proj.project(DVec3::ZERO).expect("in view");
    let centre = DVec2::new(c.0, c.1);
    let worst = samples.iter().map(|s| s.distance(centre)).fold(0.0, f64::max);
    assert!(worst <= 1.0 + 1e-9, "a hatch sample {worst} from the centre of a unit sphere");
}

#[test]
fn surface_hatching_follows_the_meridians_of_a_cylinder() {
    // A cylinder seen from the front, lit from the front: with `follow = surface` at 90° (lines
    // of constant u, the meridians) every hatch line on its side is vertical on the page.
    let (mesh, uv) = pr::lathe_with_uv(&pr::cylinder_profile(1.0, 2.0), 48, false);
    let s = Shading {
        lights: vec![Light::new(DVec3::new(-1.0, -1.0, 0.0), 0.6).expect("a light")],
        ambient: 0.0,
        follow: Follow::Surface,
        angles: [90.0, 0.0, 45.0],
        cross: [0.0, 0.0],
        ..Shading::default()
    };
    let h = hatch(&[mesh], &[Some(&uv)], &pj::front(), &s, 0.02).expect("hatching");
    assert!(h.segments.len() > 20, "{} segments", h.segments.len());
    for seg in &h.segments {
        assert!((seg[0].x - seg[1].x).abs() < 1e-9, "not along a meridian: {seg:?}");
    }
    // And at 0° along the parallels: horizontal.
    let (mesh, uv) = pr::lathe_with_uv(&pr::cylinder_profile(1.0, 2.0), 48, false);
    let s = Shading { angles: [0.0, 90.0, 45.0], ..s };
    let h = hatch(&[mesh], &[Some(&uv)], &pj::front(), &s, 0.02).expect("hatching");
    assert!(h.segments.len() > 20);
    for seg in &h.segments {
        assert!((seg[0].y - seg[1].y).abs() < 1e-9, "not along a parallel: {seg:?}");
    }
}

#[test]
fn shaded_models_render_from_scenes() {
    let dir = tmp();
    let d = dir.path();
    // A degenerate (zero-area) face in an OBJ is skipped, not an error.
    write(d, "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\n");
    let scene = "[[wireframe]]\nmodel = \"teapot\"\nshade = { model = \"smooth\", follow = \"surface\" }\n\n\
                 [[wireframe]]\nmodel = \"torus\"\nat = [50, 50]\nsize = 60\nshade = { cross = [0.6, 0.3], angles = [30] }\n\n\
                 [[wireframe]]\nmodel = \"tri.obj\"\nsize = 30\nat = [30, 250]\nshade = {}\n\n\
                 [[wireframe]]\nmodel = \"cube\"\nprojection = \"multiview\"\nsize = 80\nat = [100, 200]\nshade = {}\n";
    write(d, "s.toml", scene);
    let o = run(&["render", "s.toml", "-o", "s.svg"], d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(d.join("s.svg")).expect("svg");
    assert!(svg.matches("<path").count() + svg.matches("<polyline").count() > 100, "too little drawn");
}

/// Each bad `shade` value is one line naming the file, the line and the key, exit code 1 (bad
/// input, as every scene error: DESIGN §7), no output left, within seconds.
#[test]
fn bad_shade_tables_are_one_line_errors_naming_the_key() {
    let dir = tmp();
    let d = dir.path();
    let cases: &[(&str, &str)] = &[
        ("lights = [{ direction = [0, 0, 1], intensity = 0 }]", "intensity"),
        ("lights = [{ direction = [0, 0, 1], intensity = 1e9 }]", "intensity"),
        ("lights = [{ direction = [0, 0, 1], intensity = -1 }]", "intensity"),
        ("lights = [{ direction = [0, 0, 0] }]", "direction"),
        ("lights = [{ direction = [nan, 0, 1] }]", "direction"),
        ("lights = [{ direction = [inf, 0, 1] }]", "direction"),
        ("lights = [{ direction = [0, 1] }]", "direction"),
        ("lights = [{ intensity = 1 }]", "direction"),
        // No light draws every face dark: refused, not a page of black.
        ("lights = []", "at least one"),
        ("lights = [{ direction = [0, 0, 1], intensty = 1 }]", "did you mean `intensity`"),
        ("ambient = 2", "ambient"),
        ("ambient = -0.1", "ambient"),
        ("model = \"flta\"", "did you mean `flat`"),
        ("follow = \"surfce\"", "did you mean `surface`"),
        ("spacing = [0, 2]", "spacing"),
        ("spacing = [-1, 2]", "spacing"),
        ("spacing = [3, 1]", "spacing"),
        ("spacing = [1]", "spacing"),
        ("angles = [nan]", "angles"),
        ("angles = inf", "angles"),
        ("angles = [1e300]", "angles"),
        ("cross = 1.5", "cross"),
        ("cross = [0.2, 0.5]", "cross"),
        ("tones = 1", "tones"),
        ("pen_width = 0", "pen_width"),
        ("max_segments = 0", "max_segments"),
        ("spacng = [1, 2]", "did you mean `spacing`"),
        // The budget, counted while the lines are cut: refused, not drawn.
        ("spacing = [0.3, 0.3], max_segments = 1000", "max_segments"),
    ];
    for (i, (table, needle)) in cases.iter().enumerate() {
        let scene = format!("[[wireframe]]\nmodel = \"sphere\"\n\nshade = {{ {table} }}\n");
        let name = format!("bad{i}.toml");
        write(d, &name, scene);
        let out = format!("bad{i}.svg");
        let o = run_capped(&["render", &name, "-o", &out], d, Duration::from_secs(20));
        assert_eq!(o.code, Some(1), "{table}: {}", o.stderr);
        let err = o.stderr.trim_end();
        assert_eq!(err.lines().count(), 1, "{table}: not one line: {err}");
        assert!(err.contains(needle), "{table}: `{err}` lacks `{needle}`");
        assert!(
            err.starts_with(&format!("error: {name}:4:")) || err.contains(&format!("{name}:4:")),
            "{table}: `{err}` lacks the file and line"
        );
        assert!(!d.join(&out).exists(), "{table}: output left behind");
    }
}
