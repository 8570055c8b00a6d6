//! `[[wireframe]]` items: 3D models projected onto the page with hidden lines removed.

use super::reader::Item;
use super::*;

/// Reads one 3D object of a wireframe item: a model with parameters, rotated, scaled and translated.
/// One 3D object: its mesh, and for patch models the patches whose iso-curves are drawn instead of
/// the mesh's edges (the mesh then only hides).
struct WireObject {
    mesh: crate::wire::Mesh,
    patches: Option<(Vec<crate::wire::patch::Patch>, usize, f64)>,
    /// A surface of revolution drawn as exact parallels and meridians: profile, meridians, the
    /// object's transform, and the occluding tessellation's chordal slack.
    lathe: Option<(Vec<glam::DVec2>, usize, glam::DMat4, f64)>,
    /// The surface parameters of each face corner (lathes, patches, the round primitives), for
    /// hatching along the surface.
    uv: Option<crate::wire::shade::SurfaceUv>,
}

fn wire_object(item: &Item) -> Result<WireObject> {
    use crate::wire::{primitives as pr, transform as tf};
    use glam::DVec3;
    let model = item.str("model")?.ok_or_else(|| item.error("missing key `model` (cube, box, pyramid, cylinder, cone, sphere, torus, ellipsoid, superellipsoid)"))?;
    let params = item.table("params")?;
    let num = |k: &str, d: f64| -> Result<f64> {
        match &params {
            Some(p) => Ok(p.f64(k)?.unwrap_or(d)),
            None => Ok(d),
        }
    };
    let vec3 = |k: &str, d: DVec3| -> Result<DVec3> {
        match &params {
            Some(p) => match p.numbers(k)? {
                Some(v) if v.len() == 3 => Ok(DVec3::new(v[0], v[1], v[2])),
                Some(_) => Err(p.key_error(k, "expected [x, y, z]")),
                None => Ok(d),
            },
            None => Ok(d),
        }
    };
    let count = |k: &str, d: f64| -> Result<usize> {
        let v = num(k, d)?;
        if !(3.0..=2000.0).contains(&v) {
            return Err(item.key_error("params", format!("`{k}` {v}: give 3 to 2000")));
        }
        Ok(v as usize)
    };
    // Models made of a grid of segments × rings: their faces, counted before they are built.
    {
        let (s, r) = (num("segments", 0.0)?, num("rings", 0.0)?);
        let faces = s.max(1.0) * r.max(1.0);
        if s > 0.0 && r > 0.0 && faces > MAX_FACES as f64 {
            return Err(item.key_error(
                "params",
                format!("{s} segments × {r} rings are {faces:.0} faces, more than the {MAX_FACES} one wireframe may have: lower them"),
            ));
        }
    }
    let pos = |k: &str, d: f64| -> Result<f64> {
        let v = num(k, d)?;
        if !(v > 0.0 && v <= COORDINATE_LIMIT) {
            return Err(item.key_error("params", format!("`{k}` {v}: give a positive size")));
        }
        Ok(v)
    };
    let mut patches: Option<(Vec<crate::wire::patch::Patch>, usize)> = None;
    let mut lathe: Option<(Vec<glam::DVec2>, usize, f64)> = None;
    let mut uv: Option<crate::wire::shade::SurfaceUv> = None;
    let mut turned = |profile: Vec<glam::DVec2>, segments: usize, closed: bool| {
        let (m, u) = pr::lathe_with_uv(&profile, segments, closed);
        uv = Some(u);
        m
    };
    let mut mesh = match model {
        "cube" => pr::cuboid(DVec3::splat(pos("size", 1.0)?)),
        "box" => {
            let s = vec3("size", DVec3::ONE)?;
            if s.min_element() <= 0.0 {
                return Err(item.key_error("params", "box sizes must be positive"));
            }
            pr::cuboid(s)
        }
        "pyramid" => pr::pyramid(pos("base", 1.0)?, pos("height", 1.0)?),
        "cylinder" => turned(
            pr::cylinder_profile(pos("radius", 1.0)?, pos("height", 2.0)?),
            count("segments", 32.0)?,
            false,
        ),
        "cone" => turned(
            pr::cone_profile(pos("radius", 1.0)?, pos("height", 2.0)?),
            count("segments", 32.0)?,
            false,
        ),
        "sphere" => turned(
            pr::sphere_profile(pos("radius", 1.0)?, count("rings", 12.0)?),
            count("segments", 24.0)?,
            false,
        ),
        "torus" => turned(
            pr::torus_profile(pos("radius", 2.0)?, pos("tube", 0.5)?, count("rings", 16.0)?),
            count("segments", 32.0)?,
            true,
        ),
        "ellipsoid" => {
            let r = vec3("radii", DVec3::ONE)?;
            let mut m =
                turned(pr::sphere_profile(1.0, count("rings", 12.0)?), count("segments", 24.0)?, false);
            m.transform(&glam::DMat4::from_scale(r));
            m
        }
        "superellipsoid" => {
            let (radii, e1, e2) = (vec3("radii", DVec3::ONE)?, pos("e1", 1.0)?, pos("e2", 1.0)?);
            let (segments, rings) = (count("segments", 24.0)?, count("rings", 12.0)?);
            // The same faces as the unit sphere it is made from, so the same parameters.
            let _ = turned(pr::sphere_profile(1.0, rings), segments, false);
            pr::superellipsoid(radii, e1, e2, segments, rings)
        }
        "teapot" => {
            let p = crate::wire::patch::read_patches(TEAPOT).map_err(|m| item.key_error("model", m))?;
            patches = Some((p, count("segments", 8.0)?));
            crate::wire::Mesh::default()
        }
        "bspline-surface" => {
            let Some(pi) = &params else {
                return Err(item
                    .error("a bspline-surface needs params = { degree = 3, points = [[[x, y, z], …], …] }"));
            };
            let raw = pi
                .raw("points")
                .ok_or_else(|| pi.error("missing key `points` (rows of [x, y, z] control points)"))?;
            let bad =
                || pi.key_error("points", "expected rows of [x, y, z] control points, all rows as long");
            let rows_v = raw.get_ref().as_array().ok_or_else(bad)?;
            let mut grid: Vec<Vec<DVec3>> = Vec::new();
            for row in rows_v.iter() {
                let r = row.get_ref().as_array().ok_or_else(bad)?;
                let mut out = Vec::new();
                for q in r.iter() {
                    let c = q.get_ref().as_array().ok_or_else(bad)?;
                    let nums: Vec<f64> = c
                        .iter()
                        .filter_map(|x| match x.get_ref() {
                            DeValue::Integer(i) => i.as_str().parse::<f64>().ok(),
                            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
                            _ => None,
                        })
                        .filter(|v| v.is_finite())
                        .collect();
                    if nums.len() != 3 {
                        return Err(bad());
                    }
                    out.push(DVec3::new(nums[0], nums[1], nums[2]));
                }
                grid.push(out);
            }
            let cols = grid.first().map(|r| r.len()).unwrap_or(0);
            if grid.len() < 2 || cols < 2 || grid.iter().any(|r| r.len() != cols) {
                return Err(bad());
            }
            let d = pi.f64("degree")?.unwrap_or(3.0);
            if !(1.0..=9.0).contains(&d) || d.fract() != 0.0 {
                return Err(pi.key_error("degree", "give a whole degree from 1 to 9"));
            }
            let (dp, dq) = ((d as usize).min(grid.len() - 1), (d as usize).min(cols - 1));
            let surf = crate::wire::patch::BSplineSurface {
                degree: (dp, dq),
                rows: grid.len(),
                cols,
                ctrl: grid.concat(),
            };
            patches = Some((surf.to_patches(), count("segments", 4.0)?));
            crate::wire::Mesh::default()
        }
        "lathe" | "extrude" => {
            let Some(p) = &params else {
                return Err(item.error(format!(
                    "a {model} needs params = {{ {} }}",
                    if model == "lathe" {
                        "profile = [[r, z], …], segments = 32"
                    } else {
                        "outline = [[x, y], …], height = 1"
                    }
                )));
            };
            if model == "lathe" {
                let prof = p
                    .points("profile")?
                    .ok_or_else(|| p.error("missing key `profile` (a list of [r, z] points, r ≥ 0)"))?;
                if prof.len() < 2 || prof.iter().any(|q| q.x < 0.0 || !q.is_finite()) {
                    return Err(p.key_error("profile", "give at least two [r, z] points with r ≥ 0"));
                }
                let closed = p.bool("closed")?.unwrap_or(false);
                let profile: Vec<glam::DVec2> = prof.iter().map(|q| glam::DVec2::new(q.x, q.y)).collect();
                let meridians = count("segments", 32.0)?;
                if closed {
                    // A closed profile (a torus-like ring) is drawn from its mesh.
                    turned(profile, meridians, true)
                } else {
                    // Drawn as exact curves; the mesh, four times finer, only hides.
                    let fine = (meridians * 4).max(64);
                    let rmax = profile.iter().fold(0.0f64, |m, q| m.max(q.x));
                    lathe = Some((
                        profile.clone(),
                        meridians,
                        rmax * (1.0 - (std::f64::consts::PI / fine as f64).cos()) * 8.0,
                    ));
                    turned(profile, fine, false)
                }
            } else {
                let out = p
                    .points("outline")?
                    .ok_or_else(|| p.error("missing key `outline` (a closed list of [x, y] points)"))?;
                if out.len() < 3 || out.iter().any(|q| !q.is_finite()) {
                    return Err(p.key_error("outline", "give at least three [x, y] points"));
                }
                // Counter-clockwise outlines make outward faces.
                let area: f64 = (0..out.len()).map(|i| out[i].perp_dot(out[(i + 1) % out.len()])).sum();
                let mut o: Vec<glam::DVec2> = out.iter().map(|q| glam::DVec2::new(q.x, q.y)).collect();
                if area < 0.0 {
                    o.reverse();
                }
                let h = pos("height", 1.0)?;
                let mut m = pr::extrude(&o, h);
                m.transform(&tf::translate(DVec3::new(0.0, 0.0, -h / 2.0)));
                m
            }
        }
        path if path.ends_with(".obj") || path.ends_with(".stl") || path.ends_with(".bpt") => {
            let (data, full) = read_item_file(item, "model", path)?;
            let shown = full.display().to_string();
            let r = if path.ends_with(".obj") {
                crate::wire::io::read_obj(&String::from_utf8_lossy(&data))
            } else if path.ends_with(".stl") {
                crate::wire::io::read_stl(&data)
            } else {
                match crate::wire::patch::read_patches(&String::from_utf8_lossy(&data)) {
                    Ok(p) => {
                        patches = Some((p, count("segments", 8.0)?));
                        Ok(crate::wire::Mesh::default())
                    }
                    Err(e) => Err(e),
                }
            };
            r.map_err(|m| item.key_error("model", format!("{shown}: {m}")))?
        }
        other => {
            return Err(item.key_error("model", {
                const KNOWN: &[&str] = &[
                    "cube",
                    "box",
                    "pyramid",
                    "cylinder",
                    "cone",
                    "sphere",
                    "torus",
                    "ellipsoid",
                    "superellipsoid",
                    "teapot",
                    "bspline-surface",
                    "lathe",
                ];
                let hint = super::reader::nearest(other, KNOWN)
                    .map(|n| format!("did you mean `{n}`? "))
                    .unwrap_or_default();
                format!(
                    "unknown model `{other}`: {hint}use one of {}, or a path to .obj, .stl or .bpt",
                    KNOWN.join(", ")
                )
            }))
        }
    };
    if let Some(p) = &params {
        p.finish(&[
            "size", "base", "height", "radius", "tube", "radii", "segments", "rings", "e1", "e2", "profile",
            "closed", "outline", "points", "degree",
        ])?;
    }
    let v3 = |k: &str| -> Result<Option<DVec3>> {
        match item.numbers(k)? {
            Some(v) if v.len() == 3 => Ok(Some(DVec3::new(v[0], v[1], v[2]))),
            Some(_) => Err(item.key_error(k, "expected [x, y, z]")),
            None => Ok(None),
        }
    };
    let mut m = glam::DMat4::IDENTITY;
    if let Some(r) = v3("rotate")? {
        m = tf::rotate_z(r.z) * tf::rotate_y(r.y) * tf::rotate_x(r.x);
    }
    match item.raw("scale").map(|v| v.get_ref()) {
        None => {}
        Some(DeValue::Array(_)) => {
            if let Some(s) = v3("scale")? {
                m = glam::DMat4::from_scale(s) * m;
            }
        }
        Some(_) => {
            let s = item.req_f64("scale")?;
            m = glam::DMat4::from_scale(DVec3::splat(s)) * m;
        }
    }
    if let Some(t) = v3("translate")? {
        m = tf::translate(t) * m;
    }
    let patches = match patches {
        Some((mut ps, steps)) => {
            for p in &mut ps {
                for c in &mut p.ctrl {
                    *c = m.transform_point3(*c);
                }
            }
            let (tess, chord, tess_uv) = crate::wire::patch::tessellate_uv(&ps, (steps * 2).min(64));
            mesh = tess;
            uv = Some(tess_uv);
            Some((ps, steps, chord))
        }
        None => {
            mesh.transform(&m);
            None
        }
    };
    if mesh.vertices.iter().any(|v| !v.is_finite()) {
        return Err(item.error("the transformed model is not finite"));
    }
    let lathe = lathe.map(|(p, n, slack)| (p, n, m, slack));
    Ok(WireObject { mesh, patches, lathe, uv })
}

/// Builds a `[[wireframe]]` item: one object (`model` …) or several (`objects = [{ model … }, …]`)
/// under one projection, hidden lines removed together, placed on the page by `at` (default the
/// page centre) and `size` (width, default 100 mm). Dashed hidden lines go on the next pen.
pub fn build_wireframe(item: &mut Item, page: PageSize) -> Result<SceneItem> {
    use crate::wire::{projection as pj, Hidden};
    use glam::DVec3;
    let label = item.label.clone();
    let item = &*item;
    let mut objects: Vec<WireObject> = Vec::new();
    if let Some(objs) = item.raw("objects") {
        let arr = objs
            .get_ref()
            .as_array()
            .ok_or_else(|| item.key_error("objects", "expected a list of { model = …, … } tables"))?;
        for (k, o) in arr.iter().enumerate() {
            let t = o
                .get_ref()
                .as_table()
                .ok_or_else(|| item.key_error("objects", format!("object {} is not a table", k + 1)))?;
            let sub = Item::new(item.src(), t, format!("{label} object {}", k + 1), o.span().start);
            objects.push(wire_object(&sub)?);
            sub.finish(&["model", "params", "rotate", "scale", "translate"])?;
        }
    } else {
        objects.push(wire_object(item)?);
    }
    let faces: usize = objects.iter().map(|o| o.mesh.faces.len()).sum();
    if faces > MAX_FACES {
        return Err(item.error(format!(
            "the wireframe has {faces} faces, more than the {MAX_FACES} hidden-line removal takes in seconds: \
             simplify (decimate) the model, or lower its segments and rings"
        )));
    }
    let projection = item.str("projection")?.unwrap_or("isometric");
    let proj = match projection {
        "front" => pj::front(),
        "top" => pj::top(),
        "side" => pj::side(),
        "isometric" => pj::isometric(),
        "dimetric" => pj::dimetric(),
        "trimetric" => pj::trimetric(item.f64("turn")?.unwrap_or(30.0), item.f64("tilt")?.unwrap_or(20.0)),
        "cavalier" => pj::cavalier(item.f64("angle")?.unwrap_or(45.0)),
        "cabinet" => pj::cabinet(item.f64("angle")?.unwrap_or(45.0)),
        "oblique" => pj::oblique(item.f64("angle")?.unwrap_or(45.0), item.f64("factor")?.unwrap_or(0.5)),
        "perspective" => {
            let cam = item.table("camera")?.ok_or_else(|| item.error("a perspective needs `camera = { eye = [x, y, z], target = [x, y, z], up = [0, 0, 1], fov = 40 }`"))?;
            let v = |k: &str, d: Option<DVec3>| -> Result<DVec3> {
                match cam.numbers(k)? {
                    Some(v) if v.len() == 3 => Ok(DVec3::new(v[0], v[1], v[2])),
                    Some(_) => Err(cam.key_error(k, "expected [x, y, z]")),
                    None => d.ok_or_else(|| cam.error(format!("missing key `{k}`"))),
                }
            };
            // `vanishing = 1 | 2 | 3` places the camera for a one-, two- or three-point perspective
            // of the objects' bounding box (looking along y; level at a vertical edge; from above a
            // corner), `distance` away (default three times the box's radius).
            let (eye, target) = match cam.f64("vanishing")? {
                Some(k) => {
                    let (lo, hi) =
                        objects.iter().flat_map(|o| o.mesh.vertices.iter()).fold(
                            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                            |(a, b), v| (a.min(*v), b.max(*v)),
                        );
                    let c = (lo + hi) / 2.0;
                    let r = ((hi - lo).length() / 2.0).max(1e-9);
                    let d = cam.f64("distance")?.unwrap_or(3.0 * r);
                    let dir = match k as i64 {
                        1 => DVec3::new(0.0, -1.0, 0.0),
                        2 => DVec3::new(1.0, -1.0, 0.0).normalize(),
                        3 => DVec3::new(1.0, -1.0, 1.0).normalize(),
                        _ => return Err(cam.key_error("vanishing", "give 1, 2 or 3 vanishing points")),
                    };
                    (c + dir * d, c)
                }
                None => (v("eye", None)?, v("target", Some(DVec3::ZERO))?),
            };
            let up = v("up", Some(DVec3::Z))?;
            let fov = cam.f64("fov")?.unwrap_or(40.0);
            cam.finish(&["eye", "target", "up", "fov", "vanishing", "distance"])?;
            let p = pj::perspective(eye, target, up, fov).map_err(|m| item.key_error("camera", m))?;
            // The eye inside an object sees nothing sensible: refuse with a clear message.
            for m in &objects {
                if m.mesh.contains(eye) {
                    return Err(item.key_error("camera", "the eye is inside an object: move it outside"));
                }
            }
            p
        }
        "multiview" => pj::front(),
        other => {
            const KNOWN: &[&str] = &[
                "front",
                "top",
                "side",
                "isometric",
                "dimetric",
                "trimetric",
                "cavalier",
                "cabinet",
                "oblique",
                "perspective",
                "multiview",
            ];
            let hint = super::reader::nearest(other, KNOWN)
                .map(|n| format!("did you mean `{n}`? "))
                .unwrap_or_default();
            return Err(item.key_error(
                "projection",
                format!("unknown projection `{other}`: {hint}use one of {}", KNOWN.join(", ")),
            ));
        }
    };
    let hidden = match item.str("hidden")?.unwrap_or("remove") {
        "show" => Hidden::Show,
        "remove" => Hidden::Remove,
        "dashed" => Hidden::Dashed,
        other => return Err(item.key_error("hidden", format!("`{other}`: use show, remove or dashed"))),
    };
    let shade = match item.table("shade")? {
        Some(t) => Some(parse_shade(&t)?),
        None => None,
    };
    let (pen, mut placement) = common(item)?;
    item.finish(&[
        "shade",
        "model",
        "params",
        "rotate",
        "scale",
        "translate",
        "objects",
        "projection",
        "camera",
        "hidden",
        "pen",
        "at",
        "size",
        "transform",
        "turn",
        "tilt",
        "angle",
        "factor",
    ])?;
    placement.size = placement.size.or(Some(100.0));
    placement.at = placement.at.or(Some(Point::new(page.width / 2.0, page.height / 2.0)));
    let wf = Wireframe {
        objects,
        projection: proj,
        multiview: projection == "multiview",
        hidden,
        placement,
        shade,
        label: label.clone(),
    };
    Ok(SceneItem {
        label,
        pen,
        geometry: Geometry::Wireframe(std::sync::Arc::new(wf)),
        dimension: None,
        placement: Placement::default(),
        clip: true,
    })
}

/// A parsed `[[wireframe]]` item, drawn when the scene is rendered so that the tolerance it is
/// drawn at is the one the user asked for (the scene's or `--tolerance`), however given.
pub struct Wireframe {
    objects: Vec<WireObject>,
    projection: crate::wire::Projection,
    multiview: bool,
    hidden: crate::wire::Hidden,
    /// With `size` and `at` always set (defaults: 100 mm wide, the page's centre).
    placement: Placement,
    /// Shading by hatching, and where its table is (for messages).
    shade: Option<(crate::wire::shade::Shading, String)>,
    /// The item's name in messages.
    label: String,
}

impl std::fmt::Debug for Wireframe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Wireframe")
            .field("objects", &self.objects.len())
            .field("multiview", &self.multiview)
            .field("hidden", &self.hidden)
            .field("placement", &self.placement)
            .field("shade", &self.shade)
            .finish()
    }
}

impl Wireframe {
    /// The visible and the hidden (dashed) strokes on the page, within `tolerance` mm: the curved
    /// models' iso-curves are flattened in the image at the tolerance scaled by the placement's
    /// factor, so the page-space deviation is at most `tolerance`.
    ///
    /// The dashes are counted before they are cut: more than [`MAX_DASHES`] is refused.
    pub fn strokes(&self, tolerance: f64) -> Result<(Vec<Polyline>, Vec<Polyline>)> {
        let size_mm = self.placement.size.unwrap_or(100.0);
        let meshes: Vec<crate::wire::Mesh> = self.objects.iter().map(|o| o.mesh.clone()).collect();
        let shading = self.shade.as_ref().map(|s| &s.0);
        let view = |p: &crate::wire::Projection| -> crate::wire::Lines {
            if let Some(sh) = shading {
                // Shaded: the outlines of every mesh (silhouettes, rims, creases); the hatching
                // stands for the iso-curves.
                let draw = vec![true; meshes.len()];
                return crate::wire::hidden_lines_creased(&meshes, &draw, &[], p, self.hidden, sh.crease);
            }
            let draw: Vec<bool> =
                self.objects.iter().map(|o| o.patches.is_none() && o.lathe.is_none()).collect();
            // Iso-curves within the page tolerance: the image's width maps to `size` mm.
            let (lo, hi) = meshes
                .iter()
                .flat_map(|m| m.vertices.iter())
                .filter_map(|v| p.project(*v))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q.0), b.max(q.0)));
            let tol_img = tolerance * ((hi - lo).max(1e-12) / size_mm);
            let curves: Vec<crate::wire::Curve3> = self
                .objects
                .iter()
                .filter_map(|o| o.patches.as_ref())
                .flat_map(|(ps, lines, chord)| {
                    crate::wire::patch::iso_curves(ps, p, *lines, tol_img, 2.0 * chord)
                })
                .chain(self.objects.iter().filter_map(|o| o.lathe.as_ref()).flat_map(
                    |(prof, n, xf, slack)| crate::wire::patch::lathe_curves(prof, *n, xf, p, tol_img, *slack),
                ))
                .collect();
            crate::wire::hidden_lines_with(&meshes, &draw, &curves, p, self.hidden)
        };
        let mut lines =
            if self.multiview { crate::wire::hidden::multiview(&view) } else { view(&self.projection) };
        // Dashes of 1 mm on the page: the image's width maps to `size` mm.
        let image_width = lines
            .visible
            .iter()
            .chain(&lines.hidden)
            .flat_map(|s| [s[0].x, s[1].x])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        let dash_len = (image_width.1 - image_width.0).max(1e-9) / size_mm;
        if self.hidden == crate::wire::Hidden::Dashed {
            let total: f64 = lines.hidden.iter().map(|s| s[0].distance(s[1])).sum();
            let dashes = total / dash_len / 2.0;
            if dashes.is_nan() || dashes > MAX_DASHES as f64 {
                return Err(Error::input(format!(
                    "{}: the hidden lines would be {dashes:.0} dashes of 1 mm, more than the {MAX_DASHES} penplot cuts: \
                     use hidden = \"remove\", or a smaller size",
                    self.label
                )));
            }
        }
        // Hatch pieces meet at face edges to within rounding: join ends that close.
        let join = 1e-9 * (image_width.1 - image_width.0).abs().max(1e-9);
        let to_strokes = |segs: &[[glam::DVec2; 2]], dashed: bool, tol: f64| -> Vec<Polyline> {
            let mut v: Vec<Polyline> = segs
                .iter()
                .map(|s| Polyline::new(vec![Point::new(s[0].x, -s[0].y), Point::new(s[1].x, -s[1].y)]))
                .collect();
            v = crate::ops::merge::merge_strokes(v, tol);
            if dashed {
                v = v.iter().flat_map(|p| crate::ops::dash::dash(p, &[dash_len], 0.0)).collect();
            }
            v
        };
        let mut visible = to_strokes(&lines.visible, false, 0.0);
        let mut hidden = to_strokes(&lines.hidden, true, 0.0);
        // One placement for both (the hidden lines use the visible ones' bounds, or their own if none).
        let placement = |visible: &[Polyline], hidden: &[Polyline]| {
            let all: Vec<&Polyline> = visible.iter().chain(hidden.iter()).collect();
            self.placement.affine(
                || all.iter().fold(Rect::EMPTY, |r, p| r.union(&p.bounds())),
                |a| {
                    all.iter().fold(Rect::EMPTY, |r, p| {
                        let mut q = (*p).clone();
                        q.transform(&a);
                        r.union(&q.bounds())
                    })
                },
            )
        };
        let t = placement(&visible, &hidden);
        if let Some((sh, at)) = &self.shade {
            // Spacing is in mm on the page: the placement's scale turns it into image units.
            let det = t.matrix2.determinant().abs();
            let px_per_mm = if det > 0.0 && det.is_finite() { 1.0 / det.sqrt() } else { 1.0 };
            let uvs: Vec<Option<&crate::wire::shade::SurfaceUv>> =
                self.objects.iter().map(|o| o.uv.as_ref()).collect();
            let failed = std::cell::RefCell::new(None::<String>);
            let shaded = |p: &crate::wire::Projection| -> crate::wire::Lines {
                let mut l = view(p);
                match crate::wire::shade::hatch(&meshes, &uvs, p, sh, px_per_mm) {
                    Ok(h) => l.visible.extend(h.joined()),
                    Err(m) => *failed.borrow_mut() = Some(m),
                }
                l
            };
            let hatch_lines = if self.multiview {
                // The views are laid out from what each draws: draw each again with its hatching.
                let both = crate::wire::hidden::multiview(&shaded);
                std::mem::take(&mut lines.visible);
                both.visible
            } else {
                shaded(&self.projection).visible.split_off(lines.visible.len())
            };
            if let Some(m) = failed.into_inner() {
                return Err(Error::input(format!("{at}: {m}")));
            }
            let h = to_strokes(&hatch_lines, false, join);
            if self.multiview {
                visible = h;
            } else {
                visible.extend(h);
            }
        }
        for s in visible.iter_mut().chain(hidden.iter_mut()) {
            s.transform(&t);
        }
        Ok((visible, hidden))
    }
}

/// Reads a `shade` table (`lights`, `ambient`, `model`, `spacing`, `angles`, `cross`, `follow`, and
/// `pen_width`, `tones`, `crease`, `max_segments`), each value checked and named when wrong.
fn parse_shade(t: &Item) -> Result<(crate::wire::shade::Shading, String)> {
    use crate::wire::shade::{Follow, Light, Model, Shading};
    use glam::DVec3;
    let mut s = Shading::default();
    if let Some(raw) = t.raw("lights") {
        let arr = raw.get_ref().as_array().ok_or_else(|| {
            t.key_error("lights", "expected a list of { direction = [x, y, z], intensity = 1.0 }")
        })?;
        s.lights.clear();
        for (k, l) in arr.iter().enumerate() {
            let tab = l.get_ref().as_table().ok_or_else(|| {
                t.src().error(
                    l.span().start,
                    format!("{}: key `lights`: light {} is not a table", t.label, k + 1),
                )
            })?;
            let li = Item::new(t.src(), tab, format!("{} light {}", t.label, k + 1), l.span().start);
            let d = match li.numbers("direction")? {
                Some(v) if v.len() == 3 => DVec3::new(v[0], v[1], v[2]),
                Some(_) => return Err(li.key_error("direction", "expected [x, y, z]")),
                None => return Err(li.error("missing key `direction` ([x, y, z] toward the light)")),
            };
            let i = li.f64("intensity")?.unwrap_or(1.0);
            let light = Light::new(d, i).map_err(|m| {
                li.key_error(if m.starts_with("direction") { "direction" } else { "intensity" }, m)
            })?;
            li.finish(&["direction", "intensity"])?;
            s.lights.push(light);
        }
        if s.lights.is_empty() {
            return Err(t.key_error(
                "lights",
                "an empty list lights nothing, so every face would be drawn dark: give at least one { direction = [x, y, z], intensity = 1.0 }, or leave `lights` out for the default light",
            ));
        }
        if s.lights.len() > 64 {
            return Err(t.key_error("lights", format!("{} lights: give at most 64", s.lights.len())));
        }
    }
    let unit = |k: &str, v: Option<f64>, d: f64| -> Result<f64> {
        match v {
            None => Ok(d),
            Some(x) if (0.0..=1.0).contains(&x) => Ok(x),
            Some(x) => Err(t.key_error(k, format!("{x}: give a number from 0 to 1"))),
        }
    };
    s.ambient = unit("ambient", t.f64("ambient")?, s.ambient)?;
    if let Some(m) = t.str("model")? {
        s.model = match m {
            "flat" => Model::Flat,
            "smooth" => Model::Smooth,
            other => {
                let hint = super::reader::nearest(other, &["flat", "smooth"])
                    .map(|n| format!("did you mean `{n}`? "))
                    .unwrap_or_default();
                return Err(
                    t.key_error("model", format!("unknown model `{other}`: {hint}use flat or smooth"))
                );
            }
        };
    }
    if let Some(f) = t.str("follow")? {
        s.follow = match f {
            "surface" => Follow::Surface,
            "screen" => Follow::Screen,
            other => {
                let hint = super::reader::nearest(other, &["surface", "screen"])
                    .map(|n| format!("did you mean `{n}`? "))
                    .unwrap_or_default();
                return Err(t.key_error("follow", format!("unknown `{other}`: {hint}use surface or screen")));
            }
        };
    }
    if let Some(w) = t.f64("pen_width")? {
        if !(w > 0.0 && w <= 10.0) {
            return Err(
                t.key_error("pen_width", format!("{w} mm: give a pen width above 0 and at most 10 mm"))
            );
        }
        s.pen_width = w;
    }
    if let Some(v) = t.numbers("spacing")? {
        let ok = v.len() == 2 && v.iter().all(|x| *x > 0.0 && *x <= 1000.0) && v[0] <= v[1];
        if !ok {
            return Err(t.key_error(
                "spacing",
                format!(
                    "{v:?}: expected [dark_mm, light_mm], both above 0 and at most 1000 mm, dark ≤ light"
                ),
            ));
        }
        // The pen's width is the finest spacing drawn.
        s.spacing = [v[0].max(s.pen_width), v[1].max(s.pen_width)];
    } else {
        s.spacing = [s.spacing[0].max(s.pen_width), s.spacing[1].max(s.pen_width)];
    }
    match t.raw("angles").map(|v| v.get_ref()) {
        None => {}
        Some(DeValue::Array(_)) => {
            let v = t.numbers("angles")?.unwrap_or_default();
            if v.is_empty() || v.len() > 3 || v.iter().any(|a| a.abs() > 1e6) {
                return Err(t.key_error("angles", "expected one to three angles in degrees, [45, -45, 0]"));
            }
            s.angles =
                [v[0], v.get(1).copied().unwrap_or(v[0] + 90.0), v.get(2).copied().unwrap_or(v[0] + 45.0)];
        }
        Some(_) => {
            let a = t.f64("angles")?.unwrap_or(45.0);
            if a.abs() > 1e6 {
                return Err(t.key_error("angles", format!("{a}: give an angle in degrees")));
            }
            s.angles = [a, a + 90.0, a + 45.0];
        }
    }
    match t.raw("cross").map(|v| v.get_ref()) {
        None => {}
        Some(DeValue::Array(_)) => {
            let v = t.numbers("cross")?.unwrap_or_default();
            if v.len() != 2 || !v.iter().all(|x| (0.0..=1.0).contains(x)) || v[1] > v[0] {
                return Err(t.key_error(
                    "cross",
                    format!("{v:?}: expected [second, third], intensities from 0 to 1, third ≤ second"),
                ));
            }
            s.cross = [v[0], v[1]];
        }
        Some(_) => {
            let c = unit("cross", t.f64("cross")?, 0.5)?;
            s.cross = [c, c / 2.0];
        }
    }
    if let Some(n) = t.f64("tones")? {
        if !(2.0..=64.0).contains(&n) || n.fract() != 0.0 {
            return Err(t.key_error("tones", format!("{n}: give a whole number of tones from 2 to 64")));
        }
        s.tones = n as u32;
    }
    if let Some(c) = t.f64("crease")? {
        if !(0.0..=180.0).contains(&c) {
            return Err(t.key_error("crease", format!("{c}°: give an angle from 0 to 180 degrees")));
        }
        s.crease = c;
    }
    if let Some(m) = t.uint("max_segments")? {
        let most = crate::fractal::MAX_SEGMENTS as u64;
        if m == 0 || m > most {
            return Err(t.key_error("max_segments", format!("{m}: give 1 to {most}")));
        }
        s.max_segments = m;
    }
    t.finish(&[
        "lights",
        "ambient",
        "model",
        "spacing",
        "angles",
        "cross",
        "follow",
        "pen_width",
        "tones",
        "crease",
        "max_segments",
    ])?;
    // Where the table is, for the budget's message at render time.
    let at = t.error("").message;
    let at = at.trim_end_matches(": ").to_string();
    Ok((s, at))
}

/// The most dashes a wireframe's hidden lines are cut into (1 mm dashes: 5,000 m of hidden line).
pub const MAX_DASHES: usize = 5_000_000;

/// The most faces one `[[wireframe]]` item may have, all its objects together: hidden-line
/// removal takes time and memory that grow faster than the faces (a million-face model takes
/// about a minute and more than a gigabyte).
pub const MAX_FACES: usize = 500_000;

/// The Utah teapot's 32 bicubic patches (Newell's data), shipped so `model = "teapot"` works anywhere.
const TEAPOT: &str = include_str!("../../examples/teapot.bpt");
