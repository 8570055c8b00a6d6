//! Hidden-line removal: back faces culled, then every remaining edge split into its exactly visible
//! parts against the faces in front of it.
//!
//! Everything happens in screen space after the projection: `(x, y)` on the image and a depth `d`
//! that grows toward the viewer and is *linear across planes* (the view `z` for parallel projections,
//! `1/w` for perspective ones, since a perspective map sends planes to planes). So along a projected
//! edge `P(t) = P0 + t(P1 − P0)`, the test "inside triangle T and behind its plane" is the
//! intersection of four linear inequalities in `t`: three edge functions of T, and
//! `d_T(x(t), y(t)) > d_edge(t)`. Each occluding triangle hides one interval of each edge, exactly; the
//! visible parts are the complement of their union. Triangles are found through a uniform grid over
//! the image, so each edge meets only the triangles near it.

use super::{Mesh, Projection};
use glam::{DVec2, DVec3};

/// How hidden lines are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hidden {
    /// Draw every edge.
    Show,
    /// Draw only the visible parts.
    Remove,
    /// Visible parts, and the hidden parts separately (for dashing on their own pen).
    Dashed,
}

/// The result: visible (and, for `Dashed`, hidden) segments in image coordinates (x right, y up).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Lines {
    /// Visible segments.
    pub visible: Vec<[DVec2; 2]>,
    /// Hidden segments (only with [`Hidden::Dashed`]).
    pub hidden: Vec<[DVec2; 2]>,
    /// Edges that were drawn (fully or in part) or hidden, after culling.
    pub edges_considered: usize,
}

struct Tri {
    p: [DVec3; 3],
    verts: [u32; 3],
    /// The face it comes from, numbered across all the meshes (the first mesh's faces first).
    face: u32,
    lo: DVec2,
    hi: DVec2,
}

/// Near-plane distance for perspective views, in `w`.
const NEAR_W: f64 = 1e-6;

/// A 3D polyline drawn on its own (an iso-parametric curve of a patch), hidden by the meshes'
/// faces but not by itself; `slack` is how far (world units) it may lie behind the faces it is drawn
/// on, such as the chordal error of a patch's tessellation.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve3 {
    /// The points, in world coordinates.
    pub points: Vec<DVec3>,
    /// Depth slack in world units.
    pub slack: f64,
}

/// Removes hidden lines of `meshes` (already in world coordinates) under `proj`.
pub fn hidden_lines(meshes: &[Mesh], proj: &Projection, mode: Hidden) -> Lines {
    hidden_lines_with(meshes, &vec![true; meshes.len()], &[], proj, mode)
}

/// [`hidden_lines`] where only the meshes flagged in `draw_edges` draw their edges (the others only
/// hide), and `curves` are drawn too, hidden by every mesh.
///
/// Edges between two back faces are culled; edges between two faces in one plane (a quad split into
/// triangles) are not drawn; silhouette edges (one face toward the viewer, one away) are. Parts of
/// edges behind the eye are clipped at the near plane first. An open mesh (with boundary edges)
/// occludes with all its faces, a closed one only with those facing the viewer.
pub fn hidden_lines_with(
    meshes: &[Mesh],
    draw_edges: &[bool],
    curves: &[Curve3],
    proj: &Projection,
    mode: Hidden,
) -> Lines {
    hidden_lines_creased(meshes, draw_edges, curves, proj, mode, 0.0)
}

/// Whether each face of `mesh` faces the viewer (false for degenerate faces), and its plane.
fn facing(mesh: &Mesh, proj: &Projection) -> (Vec<Option<(DVec3, f64)>>, Vec<bool>) {
    let planes: Vec<Option<(DVec3, f64)>> = (0..mesh.faces.len()).map(|f| mesh.face_plane(f)).collect();
    let front = (0..mesh.faces.len())
        .map(|f| match planes[f] {
            Some((n, _)) => proj.faces_viewer(mesh.vertices[mesh.faces[f][0] as usize], n),
            None => false,
        })
        .collect();
    (planes, front)
}

/// [`hidden_lines_with`] drawing only the outlines of a surface: silhouettes (one face toward the
/// viewer, one away), the rims of open surfaces, and creases, edges whose two faces turn by more
/// than `crease_deg` degrees (`0` draws every edge between faces not in one plane, as
/// [`hidden_lines_with`] does). On an open surface two neighbouring faces wound against each other
/// (the seams of patches) are compared after turning one round, so they make neither a crease nor a
/// silhouette unless the surface really folds there.
pub fn hidden_lines_creased(
    meshes: &[Mesh],
    draw_edges: &[bool],
    curves: &[Curve3],
    proj: &Projection,
    mode: Hidden,
    crease_deg: f64,
) -> Lines {
    let mut lines = Lines::default();
    struct EdgeJob {
        a: DVec3,
        b: DVec3,
        va: u32,
        vb: u32,
        slack: f64,
    }
    let mut jobs: Vec<EdgeJob> = Vec::new();
    let mut base = 0u32;
    let cos_crease = crease_deg.to_radians().cos();
    for (mi, mesh) in meshes.iter().enumerate() {
        let draw_these = draw_edges.get(mi).copied().unwrap_or(true);
        let closed = mesh.check().boundary_edges == 0;
        let (planes, front) = facing(mesh, proj);
        // Drawable edges.
        for e in mesh.edges() {
            let fs: Vec<usize> =
                e.faces.iter().map(|&f| f as usize).filter(|&f| planes[f].is_some()).collect();
            let draw = match fs.as_slice() {
                [] => false,
                [f] => !closed || front[*f],
                [f, g, ..] => {
                    let coplanar = match (planes[*f], planes[*g]) {
                        // Coplanar either way round (an open surface may join faces of either winding).
                        (Some((n1, d1)), Some((n2, d2))) => {
                            let c = n1.dot(n2);
                            (c > 1.0 - 1e-12 && (d1 - d2).abs() < 1e-9 * (1.0 + d1.abs()))
                                || (c < -1.0 + 1e-12 && (d1 + d2).abs() < 1e-9 * (1.0 + d1.abs()))
                        }
                        _ => false,
                    };
                    let outline = match (planes[*f], planes[*g]) {
                        _ if crease_deg <= 0.0 => true,
                        (Some((n1, _)), Some((n2, _))) => {
                            let c = n1.dot(n2);
                            let (c, g_front) =
                                if !closed && c < 0.0 { (-c, !front[*g]) } else { (c, front[*g]) };
                            front[*f] != g_front || c < cos_crease
                        }
                        _ => true,
                    };
                    // Edges between two back faces of a closed surface are culled, unless hidden
                    // lines are drawn (dashed); an open surface can be seen from both sides.
                    !coplanar && outline && (mode != Hidden::Remove || !closed || front[*f] || front[*g])
                }
            };
            if draw && draw_these {
                jobs.push(EdgeJob {
                    a: mesh.vertices[e.a as usize],
                    b: mesh.vertices[e.b as usize],
                    va: base + e.a,
                    vb: base + e.b,
                    slack: 0.0,
                });
            }
        }
        base += mesh.vertices.len() as u32;
    }
    for c in curves {
        for w in c.points.windows(2) {
            jobs.push(EdgeJob { a: w[0], b: w[1], va: u32::MAX, vb: u32::MAX, slack: c.slack.max(0.0) });
        }
    }
    let mut occ = Occluders::new(meshes, proj);
    let mut visible_iv: Vec<(f64, f64)> = Vec::new();
    let mut hidden_iv: Vec<(f64, f64)> = Vec::new();
    for job in &jobs {
        let Some((p0, p1)) = clip_segment_near(proj, job.a, job.b) else { continue };
        lines.edges_considered += 1;
        if mode == Hidden::Show || occ.is_empty() {
            lines.visible.push([p0.truncate(), p1.truncate()]);
            continue;
        }
        // The curve's slack in depth units: the view distance for parallel views; for perspective
        // ones depth is 1/w, which moves by about δ/w² for δ along the view (w at its nearest).
        let slack_depth = if job.slack > 0.0 {
            if proj.perspective {
                let w = 1.0 / p0.z.max(p1.z).max(1e-300);
                job.slack / (w * w)
            } else {
                job.slack
            }
        } else {
            0.0
        };
        // An edge is never hidden by a face it bounds.
        let (va, vb) = (job.va, job.vb);
        occ.split(
            p0,
            p1,
            slack_depth,
            |t| t.verts.contains(&va) && t.verts.contains(&vb),
            &mut visible_iv,
            &mut hidden_iv,
        );
        let at = |t: f64| (p0 + (p1 - p0) * t).truncate();
        lines.visible.extend(visible_iv.iter().map(|&(a, b)| [at(a), at(b)]));
        if mode == Hidden::Dashed {
            lines.hidden.extend(hidden_iv.iter().map(|&(a, b)| [at(a), at(b)]));
        }
    }
    lines
}

/// The faces that hide, in screen space: every face of an open mesh and the faces of a closed one
/// that face the viewer, clipped to the near plane and fan-triangulated, found through a uniform
/// grid over the image so that a segment meets only the triangles near it.
pub struct Occluders {
    tris: Vec<Tri>,
    grid: Vec<Vec<u32>>,
    lo: DVec2,
    size: DVec2,
    side: usize,
    eps: f64,
    stamp: Vec<u32>,
    round: u32,
    hit: Vec<(f64, f64)>,
}

impl Occluders {
    /// The occluders of `meshes` (world coordinates) under `proj`; faces are numbered across the
    /// meshes in order (the first mesh's faces first), as [`Occluders::split_skipping_faces`] names them.
    pub fn new(meshes: &[Mesh], proj: &Projection) -> Occluders {
        let mut tris: Vec<Tri> = Vec::new();
        let mut base = 0u32;
        let mut face_base = 0u32;
        for mesh in meshes {
            let closed = mesh.check().boundary_edges == 0;
            let (planes, front) = facing(mesh, proj);
            for (fi, f) in mesh.faces.iter().enumerate() {
                if planes[fi].is_none() || (closed && !front[fi]) {
                    continue;
                }
                let poly: Vec<(DVec3, u32)> =
                    f.iter().map(|&i| (mesh.vertices[i as usize], base + i)).collect();
                let clipped = clip_near(proj, &poly);
                for k in 1..clipped.len().saturating_sub(1) {
                    let (a, b, c) = (clipped[0], clipped[k], clipped[k + 1]);
                    let p = [a.0, b.0, c.0];
                    let lo = DVec2::new(p[0].x.min(p[1].x).min(p[2].x), p[0].y.min(p[1].y).min(p[2].y));
                    let hi = DVec2::new(p[0].x.max(p[1].x).max(p[2].x), p[0].y.max(p[1].y).max(p[2].y));
                    let area = (p[1] - p[0]).truncate().perp_dot((p[2] - p[0]).truncate());
                    if area.abs() > 1e-18 {
                        tris.push(Tri { p, verts: [a.1, b.1, c.1], face: face_base + fi as u32, lo, hi });
                    }
                }
            }
            base += mesh.vertices.len() as u32;
            face_base += mesh.faces.len() as u32;
        }
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for t in &tris {
            lo = lo.min(t.lo);
            hi = hi.max(t.hi);
        }
        let side = ((tris.len() as f64).sqrt().ceil() as usize).clamp(1, 1024);
        let size = (hi - lo).max(DVec2::splat(1e-12));
        let mut occ = Occluders {
            grid: vec![Vec::new(); side * side],
            lo,
            size,
            side,
            eps: 0.0,
            stamp: vec![u32::MAX; tris.len()],
            round: 0,
            hit: Vec::new(),
            tris: Vec::new(),
        };
        for (i, t) in tris.iter().enumerate() {
            let (x0, y0) = occ.cell(t.lo);
            let (x1, y1) = occ.cell(t.hi);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    occ.grid[y * side + x].push(i as u32);
                }
            }
        }
        let depth_range = tris
            .iter()
            .flat_map(|t| t.p.iter().map(|p| p.z))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| (a.min(z), b.max(z)));
        occ.eps = 1e-9 * (depth_range.1 - depth_range.0).abs().max(1e-12) + 1e-12;
        occ.tris = tris;
        occ
    }

    /// Whether nothing hides anything.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// The depth resolution: depths closer than this count as equal.
    pub fn eps(&self) -> f64 {
        self.eps
    }

    fn cell(&self, p: DVec2) -> (usize, usize) {
        let q = (p - self.lo) / self.size * self.side as f64;
        ((q.x.max(0.0) as usize).min(self.side - 1), (q.y.max(0.0) as usize).min(self.side - 1))
    }

    /// Splits the screen segment `p0 → p1` (`(x, y, depth)`, depth growing toward the viewer) into
    /// the parameter intervals `t ∈ [0, 1]` that no occluder covers (`visible`) and those that one
    /// does (`hidden`), sorted; a segment may lie `slack` depth units behind a face without being
    /// hidden by it. Triangles of the faces for which `skip_face(face)` holds never hide it (a
    /// hatch line is not hidden by the face it is drawn on).
    pub fn split_skipping_faces(
        &mut self,
        p0: DVec3,
        p1: DVec3,
        slack: f64,
        skip_face: impl Fn(u32) -> bool,
        visible: &mut Vec<(f64, f64)>,
        hidden: &mut Vec<(f64, f64)>,
    ) {
        self.split(p0, p1, slack, |t| skip_face(t.face), visible, hidden)
    }

    fn split(
        &mut self,
        p0: DVec3,
        p1: DVec3,
        slack: f64,
        skip: impl Fn(&Tri) -> bool,
        visible: &mut Vec<(f64, f64)>,
        hidden: &mut Vec<(f64, f64)>,
    ) {
        visible.clear();
        hidden.clear();
        self.hit.clear();
        if self.round == u32::MAX - 1 {
            self.stamp.iter_mut().for_each(|s| *s = u32::MAX);
            self.round = 0;
        }
        self.round += 1;
        let round = self.round;
        if !self.tris.is_empty() {
            let (elo, ehi) = (p0.truncate().min(p1.truncate()), p0.truncate().max(p1.truncate()));
            let (x0, y0) = self.cell(elo);
            let (x1, y1) = self.cell(ehi);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    for &ti in &self.grid[y * self.side + x] {
                        if self.stamp[ti as usize] == round {
                            continue;
                        }
                        self.stamp[ti as usize] = round;
                        let t = &self.tris[ti as usize];
                        if t.hi.x < elo.x || t.lo.x > ehi.x || t.hi.y < elo.y || t.lo.y > ehi.y {
                            continue;
                        }
                        if skip(t) {
                            continue;
                        }
                        if let Some(iv) = occluded(t, p0, p1, self.eps + slack) {
                            self.hit.push(iv);
                        }
                    }
                }
            }
        }
        self.hit.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Pieces shorter than MIN_PIECE of the edge are rounding slivers at touching faces.
        const MIN_PIECE: f64 = 1e-7;
        for &(a, b) in self.hit.iter() {
            if b - a < MIN_PIECE {
                continue;
            }
            match hidden.last_mut() {
                Some(last) if a <= last.1 + MIN_PIECE => last.1 = last.1.max(b),
                _ => hidden.push((a, b)),
            }
        }
        let mut cursor = 0.0;
        for iv in hidden.iter_mut() {
            if iv.0 > cursor + MIN_PIECE {
                visible.push((cursor, iv.0));
            }
            iv.0 = iv.0.max(cursor);
            cursor = iv.1;
        }
        if cursor < 1.0 - MIN_PIECE {
            visible.push((cursor, 1.0));
        }
    }
}

/// The interval of `t ∈ [0, 1]` where `p0 + t(p1 − p0)` is inside triangle `t` (in the image) and
/// behind its plane by more than `eps`.
fn occluded(tri: &Tri, p0: DVec3, p1: DVec3, eps: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let q = [tri.p[0].truncate(), tri.p[1].truncate(), tri.p[2].truncate()];
    let orient = (q[1] - q[0]).perp_dot(q[2] - q[0]).signum();
    let (a, d) = (p0.truncate(), (p1 - p0).truncate());
    // Inside: orient·cross(q_{k+1} − q_k, P(t) − q_k) ≥ 0 for each side, linear in t. The sides
    // are pushed out by a hair (1e-9 of the image's scale) so that an edge lying exactly on a
    // triangulation diagonal of a face counts as inside one of its triangles.
    let scale = (tri.hi - tri.lo).max_element().max((p1 - p0).truncate().length()).max(1e-300);
    for k in 0..3 {
        let (u, v) = (q[k], q[(k + 1) % 3]);
        let e = v - u;
        let c0 = orient * e.perp_dot(a - u) + 1e-9 * e.length() * scale;
        let c1 = orient * e.perp_dot(d);
        if !clip_linear(c0, c1, &mut lo, &mut hi) {
            return None;
        }
    }
    // Behind: plane depth at P(t) minus the edge's depth, greater than eps. The plane depth is
    // d = α x + β y + γ through the three vertices.
    let m = glam::DMat3::from_cols(
        DVec3::new(q[0].x, q[1].x, q[2].x),
        DVec3::new(q[0].y, q[1].y, q[2].y),
        DVec3::ONE,
    );
    let det = m.determinant();
    if det.abs() < 1e-300 {
        return None;
    }
    let coef = m.inverse() * DVec3::new(tri.p[0].z, tri.p[1].z, tri.p[2].z);
    let plane = |x: f64, y: f64| coef.x * x + coef.y * y + coef.z;
    let f0 = plane(p0.x, p0.y) - p0.z - eps;
    let f1 = plane(p1.x, p1.y) - p1.z - eps;
    if !clip_linear(f0, f1 - f0, &mut lo, &mut hi) {
        return None;
    }
    (hi - lo > 1e-12).then_some((lo, hi))
}

/// Narrows `[lo, hi]` to where `c0 + c1·t ≥ 0`; false when empty.
fn clip_linear(c0: f64, c1: f64, lo: &mut f64, hi: &mut f64) -> bool {
    if c1.abs() < 1e-300 {
        return c0 >= 0.0;
    }
    let t = -c0 / c1;
    if c1 > 0.0 {
        *lo = lo.max(t);
    } else {
        *hi = hi.min(t);
    }
    *lo < *hi
}

/// Projects a polygon after clipping it to `w ≥ NEAR_W` in homogeneous space (Sutherland–Hodgman
/// against one plane); returns screen points `(x, y, depth)` with the vertex ids (new vertices get
/// `u32::MAX`).
pub(crate) fn clip_near(proj: &Projection, poly: &[(DVec3, u32)]) -> Vec<(DVec3, u32)> {
    let hs: Vec<(glam::DVec4, u32)> = poly.iter().map(|(p, i)| (proj.matrix * p.extend(1.0), *i)).collect();
    let w = |h: &glam::DVec4| if proj.perspective { h.w - NEAR_W } else { 1.0 };
    let mut out: Vec<(glam::DVec4, u32)> = Vec::new();
    for k in 0..hs.len() {
        let (a, b) = (hs[k], hs[(k + 1) % hs.len()]);
        let (wa, wb) = (w(&a.0), w(&b.0));
        if wa >= 0.0 {
            out.push(a);
        }
        if (wa >= 0.0) != (wb >= 0.0) {
            let t = wa / (wa - wb);
            out.push((a.0 + (b.0 - a.0) * t, u32::MAX));
        }
    }
    out.into_iter().map(|(h, i)| (screen(proj, h), i)).collect()
}

fn screen(proj: &Projection, h: glam::DVec4) -> DVec3 {
    if proj.perspective {
        DVec3::new(h.x / h.w, h.y / h.w, 1.0 / h.w)
    } else {
        DVec3::new(h.x, h.y, h.z)
    }
}

/// The part of a 3D segment in front of the near plane, in screen coordinates.
pub(crate) fn clip_segment_near(proj: &Projection, a: DVec3, b: DVec3) -> Option<(DVec3, DVec3)> {
    let (ha, hb) = (proj.matrix * a.extend(1.0), proj.matrix * b.extend(1.0));
    if !proj.perspective {
        return Some((screen(proj, ha), screen(proj, hb)));
    }
    let (wa, wb) = (ha.w - NEAR_W, hb.w - NEAR_W);
    match (wa >= 0.0, wb >= 0.0) {
        (true, true) => Some((screen(proj, ha), screen(proj, hb))),
        (false, false) => None,
        (true, false) => Some((screen(proj, ha), screen(proj, ha + (hb - ha) * (wa / (wa - wb))))),
        (false, true) => Some((screen(proj, ha + (hb - ha) * (wa / (wa - wb))), screen(proj, hb))),
    }
}

/// The engineering sheet of third-angle projection: the front view, the top view above it and the
/// right side view to its right, each with its own hidden-line removal, 10 % of the object's size
/// apart.
pub fn multiview(view: &dyn Fn(&Projection) -> crate::wire::Lines) -> crate::wire::Lines {
    use glam::DVec2;
    let views = [super::projection::front(), super::projection::top(), super::projection::side()];
    let results: Vec<crate::wire::Lines> = views.iter().map(view).collect();
    let bounds = |l: &crate::wire::Lines| {
        l.visible
            .iter()
            .chain(&l.hidden)
            .flat_map(|s| s.iter())
            .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            })
    };
    let (f_lo, f_hi) = bounds(&results[0]);
    let (t_lo, _) = bounds(&results[1]);
    let (s_lo, _) = bounds(&results[2]);
    let gap = 0.1 * (f_hi - f_lo).max_element().max(1e-9);
    // Top view above the front view (same x), side view right of it (same y).
    let offsets =
        [DVec2::ZERO, DVec2::new(0.0, f_hi.y + gap - t_lo.y), DVec2::new(f_hi.x + gap - s_lo.x, 0.0)];
    let mut out = crate::wire::Lines::default();
    for (l, o) in results.iter().zip(offsets) {
        out.visible.extend(l.visible.iter().map(|s| [s[0] + o, s[1] + o]));
        out.hidden.extend(l.hidden.iter().map(|s| [s[0] + o, s[1] + o]));
        out.edges_considered += l.edges_considered;
    }
    out
}
