//! Shading drawn as hatching, as a draughtsman does it: light and surfaces turned into line density
//! (and cross-hatching for the darks), each hatch line cut to the part of its face no nearer face
//! covers.
//!
//! **Light.** Lambert's cosine law with ambient light: at a point of normal `n` (the face's side
//! the viewer sees) under lights `l_k` (unit vectors from the scene toward the light) of
//! intensities `i_k`,
//!
//! ```text
//! I = clamp(ambient + Σ_k i_k · max(0, n · l_k), 0, 1).
//! ```
//!
//! [`Model::Flat`] takes each face's own normal; [`Model::Smooth`] takes at each corner of a face
//! the average of the normals of the faces round that vertex (weighted by their areas, leaving out
//! faces turned by more than the crease angle, so a cube stays a cube) and interpolates the
//! intensity across the face (Gouraud), so the tone varies continuously.
//!
//! **Tone.** A pen cannot paint grey; it covers a fraction of the paper. Lines of width `w` at
//! spacing `s` cover `w/s` of it, and independent crossing layers cover `1 − Π_j (1 − w/s_j)`. The
//! intensity is quantised to [`Shading::tones`] levels `q = L/tones` (so that faces of one tone
//! continue each other's lines); level `q = 1` is paper. Layer 1 is drawn below `q = 1`, layer 2
//! below `cross`, layer 3 below `cross3`; layer `j`, present below `q_j`, has its spacing
//! interpolated in density between `dark` (at `q = 0`) and `light` (at `q = q_j`):
//!
//! ```text
//! 1/s_j(q) = (1 − q/q_j)/dark + (q/q_j)/light,   s_j ≥ w.
//! ```
//!
//! Each `s_j` grows with `q` and the set of layers only shrinks, so the ink's coverage is a
//! monotone, decreasing function of the intensity ([`Shading::coverage`]); a layer fades in at its
//! threshold at the lightest spacing, so the steps stay small.
//!
//! **Lines.** With [`Follow::Screen`] the lines of layer `j` are the global family
//! `{p : n_j · p = k · s_j}` in the image (`n_j` the normal of the direction at `angles[j]`
//! degrees, counter-clockwise from the page's x axis), so neighbouring faces of one tone continue
//! the same lines, and the pieces are joined along each line afterwards. With [`Follow::Surface`]
//! they are the level lines `n_j · (u, v) = k · Δ` of the surface's own parameters (a patch's
//! `(u, v)`, a lathe's angle and profile length), `Δ` a power of two chosen from how fast the
//! parameters run across the image, so that density doubles or halves from face to face and half
//! the lines carry on across the change.
//!
//! **Visibility.** A hatch piece lies on its face, so it is tested like an edge lying on that face:
//! against every occluding triangle except those of its own face ([`Occluders`]), and only the
//! parts no nearer face covers are kept. Faces of a closed mesh turned away from the viewer are not
//! hatched; an open surface is hatched on the side the viewer sees (its normal turned round).

use super::hidden::Occluders;
use super::{Mesh, Projection};
use glam::{DVec2, DVec3};

/// A directional light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Unit vector from the scene toward the light, in world coordinates.
    pub direction: DVec3,
    /// Intensity in `(0, 1]`.
    pub intensity: f64,
}

impl Light {
    /// A light toward `direction` (normalised here) with `intensity`; an error names what is wrong
    /// (a direction that is zero or not finite, an intensity outside `(0, 1]`).
    ///
    /// ```
    /// use penplot::wire::shade::Light;
    /// let l = Light::new(glam::DVec3::new(0.0, 0.0, 2.0), 0.8).unwrap();
    /// assert_eq!(l.direction, glam::DVec3::Z);
    /// assert!(Light::new(glam::DVec3::ZERO, 1.0).is_err());
    /// assert!(Light::new(glam::DVec3::Z, 0.0).is_err());
    /// ```
    pub fn new(direction: DVec3, intensity: f64) -> Result<Light, String> {
        let len = direction.length();
        if !direction.is_finite() || len.is_nan() || len <= 1e-12 || !len.is_finite() {
            return Err(format!(
                "direction [{}, {}, {}]: give a non-zero, finite [x, y, z] pointing toward the light",
                direction.x, direction.y, direction.z
            ));
        }
        if !(intensity > 0.0 && intensity <= 1.0) {
            return Err(format!("intensity {intensity}: give a number above 0 and at most 1"));
        }
        Ok(Light { direction: direction / len, intensity })
    }
}

/// How normals vary across a face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    /// One intensity per face, from its own normal.
    Flat,
    /// Vertex normals averaged from the faces round each vertex, the intensity interpolated across
    /// the face (Gouraud).
    Smooth,
}

/// Which way hatch lines run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Follow {
    /// Straight, parallel lines on the page at the layer's angle.
    Screen,
    /// Along the parameter lines of the surface (where the mesh has them; else as `Screen`).
    Surface,
}

/// Everything that decides how surfaces are shaded.
#[derive(Clone, Debug, PartialEq)]
pub struct Shading {
    /// The lights.
    pub lights: Vec<Light>,
    /// Ambient light, `0–1`.
    pub ambient: f64,
    /// Flat or smooth.
    pub model: Model,
    /// Hatch spacing at full dark and near full light, mm on the page (`dark ≤ light`).
    pub spacing: [f64; 2],
    /// The pen's line width, mm: no spacing is drawn finer.
    pub pen_width: f64,
    /// Angles of layers 1, 2, 3 in degrees (counter-clockwise on the page; with [`Follow::Surface`],
    /// in the `(u, v)` parameter plane, 0° along `u`).
    pub angles: [f64; 3],
    /// The intensities below which layers 2 and 3 are added (`cross3 ≤ cross`).
    pub cross: [f64; 2],
    /// Intensity levels (2–64).
    pub tones: u32,
    /// Screen or surface lines.
    pub follow: Follow,
    /// Crease angle, degrees: normals are not averaged across sharper edges, and such edges are
    /// drawn as outlines.
    pub crease: f64,
    /// The most hatch pieces that may be generated.
    pub max_segments: u64,
}

/// The pen width the previews draw, mm (`stroke-width` of the SVG and PNG output).
pub const PREVIEW_PEN_WIDTH: f64 = 0.3;

impl Default for Shading {
    /// One light from the upper left front (`[-1, -1, 1]` with z up and the front view looking
    /// along +y), ambient 0.1, flat; spacing from 0.5 to 4 mm for a 0.3 mm pen, lines at 45°,
    /// crossed at −45° below 0.5 and at 0° below 0.25, eight tones.
    fn default() -> Shading {
        Shading {
            lights: vec![Light { direction: DVec3::new(-1.0, -1.0, 1.0).normalize(), intensity: 1.0 }],
            ambient: 0.1,
            model: Model::Flat,
            spacing: [0.5, 4.0],
            pen_width: PREVIEW_PEN_WIDTH,
            angles: [45.0, -45.0, 0.0],
            cross: [0.5, 0.25],
            tones: 8,
            follow: Follow::Screen,
            crease: 45.0,
            max_segments: 10_000_000,
        }
    }
}

/// One hatch layer of a tone: its angle's index (0, 1, 2) and its spacing in mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layer {
    /// Which of [`Shading::angles`].
    pub index: usize,
    /// Spacing, mm.
    pub spacing: f64,
}

impl Shading {
    /// Lambert's law with ambient light for a unit normal `n` (the side seen).
    ///
    /// ```
    /// use penplot::wire::shade::{Light, Shading};
    /// let s = Shading { lights: vec![Light::new(glam::DVec3::Z, 0.8).unwrap()], ambient: 0.1, ..Shading::default() };
    /// assert!((s.intensity(glam::DVec3::Z) - 0.9).abs() < 1e-12);
    /// assert!((s.intensity(glam::DVec3::X) - 0.1).abs() < 1e-12);
    /// ```
    pub fn intensity(&self, n: DVec3) -> f64 {
        let sum: f64 = self.lights.iter().map(|l| l.intensity * n.dot(l.direction).max(0.0)).sum();
        (self.ambient + sum).clamp(0.0, 1.0)
    }

    /// The tone level (`0 ..= tones`) of an intensity: the nearest of the levels `L / tones`.
    pub fn level(&self, i: f64) -> u32 {
        let t = self.tones.max(1);
        ((i.clamp(0.0, 1.0) * t as f64).round() as u32).min(t)
    }

    /// The hatch layers of tone level `level` (none at full light).
    pub fn layers(&self, level: u32) -> Vec<Layer> {
        let t = self.tones.max(1);
        let q = level.min(t) as f64 / t as f64;
        let [dark, light] = self.spacing;
        let mut out = Vec::new();
        for (index, top) in [1.0, self.cross[0], self.cross[1]].into_iter().enumerate() {
            if q < top && top > 0.0 {
                let f = q / top;
                let density = (1.0 - f) / dark.max(1e-300) + f / light.max(1e-300);
                out.push(Layer { index, spacing: (1.0 / density).max(self.pen_width) });
            }
        }
        out
    }

    /// The fraction of paper covered at tone level `level`, crossing layers taken as independent:
    /// `1 − Π_j (1 − w/s_j)`. It decreases as the level rises.
    ///
    /// ```
    /// let s = penplot::wire::shade::Shading::default();
    /// let c: Vec<f64> = (0..=s.tones).map(|l| s.coverage(l)).collect();
    /// assert!(c.windows(2).all(|w| w[1] <= w[0]));
    /// assert_eq!(c[s.tones as usize], 0.0);
    /// ```
    pub fn coverage(&self, level: u32) -> f64 {
        let paper: f64 =
            self.layers(level).iter().map(|l| 1.0 - (self.pen_width / l.spacing).min(1.0)).product();
        1.0 - paper
    }
}

/// Per-face `(u, v)` parameters of a surface: for each face, one pair per corner (in the face's
/// order). Lines of [`Follow::Surface`] are level lines of these.
pub type SurfaceUv = Vec<Vec<DVec2>>;

/// What [`hatch`] drew: segments in image coordinates (x right, y up), and how many pieces it cut
/// before hiding.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hatching {
    /// Visible hatch segments.
    pub segments: Vec<[DVec2; 2]>,
    /// For each segment, the face it lies on (numbered across the meshes, the first mesh's faces
    /// first).
    pub faces: Vec<u32>,
    /// For each segment, the screen line it lies on (`None` for surface lines).
    pub lines: Vec<Option<LineId>>,
    /// Pieces cut before hiding.
    pub pieces: u64,
}

impl Hatching {
    /// The segments with the pieces of each screen line joined where they touch (they meet at the
    /// faces' shared edges), so that a tone running over many faces is drawn as long strokes.
    pub fn joined(&self) -> Vec<[DVec2; 2]> {
        let mut out = Vec::new();
        let mut by_line: std::collections::HashMap<LineId, Vec<[DVec2; 2]>> =
            std::collections::HashMap::new();
        for (seg, line) in self.segments.iter().zip(&self.lines) {
            match line {
                Some(id) => by_line.entry(*id).or_default().push(*seg),
                None => out.push(*seg),
            }
        }
        let mut keys: Vec<LineId> = by_line.keys().copied().collect();
        keys.sort_unstable();
        for key in keys {
            let Some(pieces) = by_line.get_mut(&key) else { continue };
            // Along the line's direction, each piece from its lower end.
            let dir = pieces.iter().map(|s| s[1] - s[0]).fold(DVec2::ZERO, |a, d| {
                if d.length_squared() > a.length_squared() {
                    d
                } else {
                    a
                }
            });
            let dir = dir.normalize_or_zero();
            for s in pieces.iter_mut() {
                if dir.dot(s[1]) < dir.dot(s[0]) {
                    s.swap(0, 1);
                }
            }
            pieces.sort_by(|a, b| dir.dot(a[0]).total_cmp(&dir.dot(b[0])));
            let scale = pieces.iter().map(|s| s[0].abs().max_element()).fold(1.0, f64::max);
            let join = 1e-9 * scale;
            let mut cur: Option<[DVec2; 2]> = None;
            for &p in pieces.iter() {
                cur = match cur {
                    Some(c) if dir.dot(p[0]) <= dir.dot(c[1]) + join => {
                        Some(if dir.dot(p[1]) > dir.dot(c[1]) { [c[0], p[1]] } else { c })
                    }
                    Some(c) => {
                        out.push(c);
                        Some(p)
                    }
                    None => Some(p),
                };
            }
            out.extend(cur);
        }
        out
    }
}

/// Which screen line a piece lies on: its layer, its spacing (the bits of the `f64`) and its number.
pub type LineId = (usize, u64, i64);

/// A corner of a hatch polygon: screen point `(x, y, depth)`, intensity and surface parameters.
#[derive(Clone, Copy, Debug)]
struct Corner {
    p: DVec3,
    i: f64,
    uv: DVec2,
}

impl Corner {
    fn lerp(&self, o: &Corner, t: f64) -> Corner {
        Corner { p: self.p.lerp(o.p, t), i: self.i + (o.i - self.i) * t, uv: self.uv.lerp(o.uv, t) }
    }
}

/// Keeps the part of a convex polygon where `f(corner) ≥ 0` (`f` linear along edges).
fn clip_poly(poly: &[Corner], f: impl Fn(&Corner) -> f64) -> Vec<Corner> {
    let mut out = Vec::with_capacity(poly.len() + 2);
    for k in 0..poly.len() {
        let (a, b) = (&poly[k], &poly[(k + 1) % poly.len()]);
        let (fa, fb) = (f(a), f(b));
        if fa >= 0.0 {
            out.push(*a);
        }
        if (fa >= 0.0) != (fb >= 0.0) {
            out.push(a.lerp(b, fa / (fa - fb)));
        }
    }
    out
}

/// The normal of each face corner for smooth shading: the area-weighted normals of the faces round
/// the vertex that turn from this face's by at most `crease` (on an open surface a face wound the
/// other way is turned round first).
fn corner_normals(
    mesh: &Mesh,
    planes: &[Option<(DVec3, f64)>],
    closed: bool,
    crease: f64,
) -> Vec<Vec<DVec3>> {
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); mesh.vertices.len()];
    for (fi, f) in mesh.faces.iter().enumerate() {
        if planes[fi].is_some() {
            for &v in f {
                if let Some(a) = around.get_mut(v as usize) {
                    if a.last() != Some(&(fi as u32)) {
                        a.push(fi as u32);
                    }
                }
            }
        }
    }
    let area: Vec<DVec3> = (0..mesh.faces.len()).map(|f| mesh.face_normal(f)).collect();
    let cos = crease.to_radians().cos();
    mesh.faces
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            let Some((nf, _)) = planes[fi] else { return vec![DVec3::ZERO; f.len()] };
            f.iter()
                .map(|&v| {
                    let mut sum = DVec3::ZERO;
                    for &g in around.get(v as usize).map(|a| a.as_slice()).unwrap_or(&[]) {
                        let Some((ng, _)) = planes[g as usize] else { continue };
                        let (c, sign) = match nf.dot(ng) {
                            c if !closed && c < 0.0 => (-c, -1.0),
                            c => (c, 1.0),
                        };
                        if c >= cos - 1e-12 {
                            sum += area[g as usize] * sign;
                        }
                    }
                    let n = sum.normalize_or_zero();
                    if n == DVec3::ZERO {
                        nf
                    } else {
                        n
                    }
                })
                .collect()
        })
        .collect()
}

/// Hatches the visible parts of `meshes` (world coordinates) under `proj`.
///
/// `uv[m]` gives mesh `m`'s surface parameters for [`Follow::Surface`] (`None`: hatch it on the
/// screen); `px_per_mm` is how many image units make a millimetre on the page. Fails, without
/// finishing, once more than [`Shading::max_segments`] pieces would be cut.
///
/// ```
/// use penplot::wire::{primitives, projection, shade};
/// let mesh = primitives::cuboid(glam::DVec3::ONE);
/// // The unit cube 50 mm wide on the page: 0.02 image units a millimetre.
/// let h = shade::hatch(&[mesh], &[None], &projection::isometric(), &shade::Shading::default(), 0.02)
///     .unwrap();
/// assert!(!h.segments.is_empty());
/// ```
pub fn hatch(
    meshes: &[Mesh],
    uv: &[Option<&SurfaceUv>],
    proj: &Projection,
    shading: &Shading,
    px_per_mm: f64,
) -> Result<Hatching, String> {
    let mut occ = Occluders::new(meshes, proj);
    let mut out = Hatching::default();
    let mut visible = Vec::new();
    let mut hidden = Vec::new();
    // Screen pieces by (layer, spacing, line number), for joining along each line.
    let mut face_base = 0u32;
    let angle_dirs: Vec<DVec2> = shading.angles.iter().map(|a| DVec2::from_angle(a.to_radians())).collect();
    let scale = if px_per_mm.is_finite() && px_per_mm > 0.0 { px_per_mm } else { 1.0 };
    for (mi, mesh) in meshes.iter().enumerate() {
        let closed = mesh.check().boundary_edges == 0;
        let planes: Vec<Option<(DVec3, f64)>> = (0..mesh.faces.len()).map(|f| mesh.face_plane(f)).collect();
        let smooth =
            (shading.model == Model::Smooth).then(|| corner_normals(mesh, &planes, closed, shading.crease));
        let surface = match (shading.follow, uv.get(mi).copied().flatten()) {
            (Follow::Surface, Some(u)) if u.len() == mesh.faces.len() => Some(u),
            _ => None,
        };
        for (fi, f) in mesh.faces.iter().enumerate() {
            let gf = face_base + fi as u32;
            let Some((n, _)) = planes[fi] else { continue };
            let p0 = mesh.vertices[f[0] as usize];
            let front = proj.faces_viewer(p0, n);
            if closed && !front {
                continue;
            }
            let side = if front { 1.0 } else { -1.0 };
            // Corners in screen space; a face reaching behind the eye is not hatched.
            let mut poly: Vec<Corner> = Vec::with_capacity(f.len());
            for (k, &vi) in f.iter().enumerate() {
                let v = mesh.vertices[vi as usize];
                let h = proj.matrix * v.extend(1.0);
                if proj.perspective && h.w <= 1e-6 {
                    poly.clear();
                    break;
                }
                let p = if proj.perspective {
                    DVec3::new(h.x / h.w, h.y / h.w, 1.0 / h.w)
                } else {
                    DVec3::new(h.x, h.y, h.z)
                };
                let i = match &smooth {
                    Some(cn) => shading.intensity(cn[fi][k] * side),
                    None => shading.intensity(n * side),
                };
                let uvk = surface.and_then(|s| s[fi].get(k).copied()).unwrap_or(DVec2::ZERO);
                poly.push(Corner { p, i, uv: uvk });
            }
            if poly.len() < 3 || poly.iter().any(|c| !c.p.is_finite()) {
                continue;
            }
            // Surface lines: how fast the parameters run across the image, over the whole face.
            let grad = surface.map(|_| uv_gradient(&poly));
            for k in 1..poly.len() - 1 {
                let tri = [poly[0], poly[k], poly[k + 1]];
                let area = (tri[1].p - tri[0].p).truncate().perp_dot((tri[2].p - tri[0].p).truncate());
                if area.is_nan() || area.abs() <= 1e-18 {
                    continue;
                }
                let (imin, imax) =
                    tri.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c.i), b.max(c.i)));
                let (l0, l1) = (shading.level(imin), shading.level(imax));
                for level in l0..=l1 {
                    let layers = shading.layers(level);
                    if layers.is_empty() {
                        continue;
                    }
                    // The part of the triangle whose intensity rounds to this level.
                    let t = shading.tones.max(1) as f64;
                    let region: Vec<Corner> = if l0 == l1 {
                        tri.to_vec()
                    } else {
                        let lo = (level as f64 - 0.5) / t;
                        let hi = (level as f64 + 0.5) / t;
                        let a = if level == l0 { tri.to_vec() } else { clip_poly(&tri, |c| c.i - lo) };
                        if level == l1 {
                            a
                        } else {
                            clip_poly(&a, |c| hi - c.i)
                        }
                    };
                    if region.len() < 3 {
                        continue;
                    }
                    for layer in layers {
                        let dir = angle_dirs[layer.index];
                        let nrm = dir.perp();
                        let s_img = layer.spacing * scale;
                        // The line function h and the step between lines.
                        let step = match grad {
                            Some(g) => {
                                // Lines of n · uv, Δ = 2^-m with Δ / |∇h| ≈ the spacing.
                                let gh = DVec2::new(nrm.dot(g[0]), nrm.dot(g[1])).length();
                                let want = s_img * gh;
                                let m =
                                    if want > 0.0 { (-want.log2()).round().clamp(0.0, 24.0) } else { 0.0 };
                                0.5f64.powi(m as i32)
                            }
                            None => s_img,
                        };
                        let on_uv = grad.is_some();
                        let hfun = |c: &Corner| if on_uv { nrm.dot(c.uv) } else { nrm.dot(c.p.truncate()) };
                        let hs: Vec<f64> = region.iter().map(&hfun).collect();
                        let (hmin, hmax) = hs
                            .iter()
                            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| (a.min(h), b.max(h)));
                        let (mut step, mut k0, mut k1) = (step, (hmin / step).ceil(), (hmax / step).floor());
                        if on_uv {
                            // Parameters that run unevenly (a patch's degenerate corner) must not
                            // draw more lines than the region's size at this spacing allows.
                            let (lo, hi) = region.iter().fold(
                                (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
                                |(a, b), c| (a.min(c.p.truncate()), b.max(c.p.truncate())),
                            );
                            let most = 2.0 + 2.0 * (hi - lo).length() / s_img.max(1e-300);
                            while k1 - k0 + 1.0 > most && step < 1.0 {
                                step *= 2.0;
                                (k0, k1) = ((hmin / step).ceil(), (hmax / step).floor());
                            }
                        }
                        if !(k0.is_finite() && k1.is_finite()) || k1 < k0 {
                            continue;
                        }
                        let count = (k1 - k0 + 1.0) as u64;
                        out.pieces = out.pieces.saturating_add(count);
                        if out.pieces > shading.max_segments {
                            return Err(format!(
                                "the hatching needs more than {} pieces (max_segments): widen `spacing` or raise `max_segments`",
                                shading.max_segments
                            ));
                        }
                        for kk in k0 as i64..=k1 as i64 {
                            let c = kk as f64 * step;
                            let Some((a, b)) = level_segment(&region, &hs, c) else { continue };
                            if (a - b).truncate().length() <= 1e-12 * (1.0 + a.truncate().length()) {
                                continue;
                            }
                            occ.split_skipping_faces(a, b, 0.0, |face| face == gf, &mut visible, &mut hidden);
                            let at = |t: f64| (a + (b - a) * t).truncate();
                            for &(t0, t1) in &visible {
                                let (q0, q1) = (at(t0), at(t1));
                                out.segments.push([q0, q1]);
                                out.faces.push(gf);
                                out.lines.push(grad.is_none().then_some((layer.index, s_img.to_bits(), kk)));
                            }
                        }
                    }
                }
            }
        }
        face_base += mesh.faces.len() as u32;
    }
    Ok(out)
}

/// The screen-space gradient of `u` and of `v` over a face (least squares over its fan triangles,
/// weighted by their areas): rows `[∂u/∂x, ∂u/∂y]`, `[∂v/∂x, ∂v/∂y]` as the columns of the result
/// `[(∂u/∂x, ∂v/∂x), (∂u/∂y, ∂v/∂y)]`.
fn uv_gradient(poly: &[Corner]) -> [DVec2; 2] {
    let (mut gx, mut gy, mut total) = (DVec2::ZERO, DVec2::ZERO, 0.0);
    for k in 1..poly.len() - 1 {
        let (a, b, c) = (poly[0], poly[k], poly[k + 1]);
        let (e1, e2) = ((b.p - a.p).truncate(), (c.p - a.p).truncate());
        let det = e1.perp_dot(e2);
        if det.abs() < 1e-18 {
            continue;
        }
        let (d1, d2) = (b.uv - a.uv, c.uv - a.uv);
        // Solve [e1; e2] · [∂/∂x, ∂/∂y]ᵀ = [d1; d2] for u and v at once.
        let dx = (d1 * e2.y - d2 * e1.y) / det;
        let dy = (d2 * e1.x - d1 * e2.x) / det;
        let w = det.abs();
        gx += dx * w;
        gy += dy * w;
        total += w;
    }
    if total > 0.0 {
        [gx / total, gy / total]
    } else {
        [DVec2::ZERO, DVec2::ZERO]
    }
}

/// Where the level line `h = c` crosses the convex polygon `poly` (with `h` at its corners):
/// the chord's two ends in screen space.
fn level_segment(poly: &[Corner], hs: &[f64], c: f64) -> Option<(DVec3, DVec3)> {
    let mut pts: Vec<DVec3> = Vec::with_capacity(4);
    for k in 0..poly.len() {
        let j = (k + 1) % poly.len();
        let (ha, hb) = (hs[k] - c, hs[j] - c);
        if ha == 0.0 {
            pts.push(poly[k].p);
        }
        if (ha < 0.0 && hb > 0.0) || (ha > 0.0 && hb < 0.0) {
            pts.push(poly[k].p.lerp(poly[j].p, ha / (ha - hb)));
        }
    }
    let first = *pts.first()?;
    let far = |from: DVec3| {
        pts.iter().copied().fold(from, |best, q| {
            if (q - from).truncate().length_squared() > (best - from).truncate().length_squared() {
                q
            } else {
                best
            }
        })
    };
    let a = far(first);
    let b = far(a);
    Some((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_falls_as_the_light_rises_for_any_thresholds() {
        for cross in [[0.5, 0.25], [0.9, 0.1], [0.3, 0.3], [0.0, 0.0], [1.0, 1.0]] {
            for spacing in [[0.3, 0.3], [0.5, 4.0], [0.1, 10.0]] {
                for tones in [2, 8, 64] {
                    let s = Shading { cross, spacing, tones, ..Shading::default() };
                    let c: Vec<f64> = (0..=tones).map(|l| s.coverage(l)).collect();
                    assert!(
                        c.windows(2).all(|w| w[1] <= w[0] + 1e-15),
                        "{cross:?} {spacing:?} {tones}: {c:?}"
                    );
                    assert_eq!(c[tones as usize], 0.0);
                    assert!(s.layers(0).iter().all(|l| l.spacing >= s.pen_width));
                }
            }
        }
    }

    #[test]
    fn lambert_sums_lights_and_clamps() {
        let s = Shading {
            lights: vec![Light::new(DVec3::Z, 0.7).unwrap(), Light::new(DVec3::X, 0.7).unwrap()],
            ambient: 0.2,
            ..Shading::default()
        };
        assert!((s.intensity(DVec3::new(1.0, 0.0, 1.0).normalize()) - 1.0).abs() < 1e-12);
        assert!((s.intensity(-DVec3::Z) - 0.2).abs() < 1e-12);
        assert_eq!(s.level(0.2), 2);
    }

    #[test]
    fn a_flat_square_facing_the_light_is_hatched_in_whole_lines() {
        // A unit square in the front view, light from the viewer at half intensity: one tone, so
        // every line crosses the whole square.
        let m = Mesh::new(
            vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 1.0),
                DVec3::new(0.0, 0.0, 1.0),
            ],
            vec![vec![0, 1, 2, 3]],
        );
        let s = Shading {
            lights: vec![Light::new(DVec3::NEG_Y, 0.5).unwrap()],
            ambient: 0.0,
            angles: [0.0, 90.0, 45.0],
            ..Shading::default()
        };
        let h = hatch(&[m], &[None], &crate::wire::projection::front(), &s, 0.02).unwrap();
        let layers = s.layers(s.level(0.5));
        assert_eq!(layers.len(), 1);
        assert!(!h.segments.is_empty());
        // The square's two triangles each hold part of every line: joined, they are whole.
        let joined = h.joined();
        for seg in &joined {
            assert!((seg[0].y - seg[1].y).abs() < 1e-9, "{seg:?}");
            assert!((seg[0].distance(seg[1]) - 1.0).abs() < 1e-9, "{seg:?}");
        }
        let expect = (1.0 / (layers[0].spacing * 0.02)).floor() as usize;
        assert!(joined.len().abs_diff(expect) <= 1, "{} lines, about {expect} expected", joined.len());
    }

    #[test]
    fn the_budget_is_refused_before_the_work() {
        let m = crate::wire::primitives::sphere(1.0, 24, 12);
        let s = Shading { max_segments: 100, ..Shading::default() };
        let e = hatch(&[m], &[None], &crate::wire::projection::front(), &s, 0.01).unwrap_err();
        assert!(e.contains("max_segments"), "{e}");
    }
}
