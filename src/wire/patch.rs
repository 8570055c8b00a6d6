//! Bézier surface patches: evaluation, tessellation (for hiding), and iso-parametric curves drawn as
//! exact curves — the perspective image of a polynomial Bézier curve is the rational Bézier curve of
//! its projected control points with their `w` as weights, so iso-curves flatten on the page with the
//! curve flattener and its guaranteed tolerance.

use super::{Curve3, Mesh, Projection};
use crate::curve::{Bezier, Flattener, RationalBezier, Segment};
use crate::geom::Point;
use glam::DVec3;

/// A tensor-product Bézier patch of degree `(nu − 1, nv − 1)`, control points row-major (`u` rows).
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    /// Control points per `u` row.
    pub nu: usize,
    /// Control points per `v` column.
    pub nv: usize,
    /// `nu × nv` control points, row-major.
    pub ctrl: Vec<DVec3>,
}

fn de_casteljau(p: &[DVec3], t: f64) -> DVec3 {
    // The ends exactly, so that patches sharing a border weld where they meet.
    match (t, p.first(), p.last()) {
        (0.0, Some(a), _) => return *a,
        (1.0, _, Some(b)) => return *b,
        _ => {}
    }
    let mut w = p.to_vec();
    for level in (1..w.len()).rev() {
        for i in 0..level {
            w[i] = w[i].lerp(w[i + 1], t);
        }
    }
    w[0]
}

impl Patch {
    /// The surface point at `(u, v)`.
    pub fn eval(&self, u: f64, v: f64) -> DVec3 {
        de_casteljau(&self.iso_u(u), v)
    }

    /// Control points of the curve `u = const` (a Bézier curve in `v`).
    pub fn iso_u(&self, u: f64) -> Vec<DVec3> {
        (0..self.nv)
            .map(|j| de_casteljau(&(0..self.nu).map(|i| self.ctrl[i * self.nv + j]).collect::<Vec<_>>(), u))
            .collect()
    }

    /// Control points of the curve `v = const` (a Bézier curve in `u`).
    pub fn iso_v(&self, v: f64) -> Vec<DVec3> {
        (0..self.nu).map(|i| de_casteljau(&self.ctrl[i * self.nv..(i + 1) * self.nv], v)).collect()
    }
}

/// Reads a patch file: the count, then per patch its two degrees and `(du+1)(dv+1)` points.
pub fn read_patches(text: &str) -> Result<Vec<Patch>, String> {
    let mut nums = text.split_whitespace().enumerate();
    let mut next = |what: &str| -> Result<f64, String> {
        let (i, tok) = nums.next().ok_or_else(|| format!("the file ends where {what} was expected"))?;
        tok.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("token {}: `{tok}` is not a number ({what})", i + 1))
    };
    let count = next("the patch count")?;
    if !((1.0..=100_000.0).contains(&count) && count.fract() == 0.0) {
        return Err(format!("bad patch count {count}"));
    }
    let mut out = Vec::with_capacity(count as usize);
    for _ in 0..count as usize {
        let (du, dv) = (next("a degree")?, next("a degree")?);
        if !((1.0..=10.0).contains(&du)
            && (1.0..=10.0).contains(&dv)
            && du.fract() == 0.0
            && dv.fract() == 0.0)
        {
            return Err(format!("bad patch degrees {du} {dv}"));
        }
        let (nu, nv) = (du as usize + 1, dv as usize + 1);
        let mut ctrl = Vec::with_capacity(nu * nv);
        for _ in 0..nu * nv {
            ctrl.push(DVec3::new(next("x")?, next("y")?, next("z")?));
        }
        out.push(Patch { nu, nv, ctrl });
    }
    Ok(out)
}

/// The patches tessellated into `steps × steps` quads each, welded along shared borders, and the
/// largest distance found between a cell's true centre and its quad's centre (a measure of how far
/// the surface can lie from its tessellation).
pub fn tessellate(patches: &[Patch], steps: usize) -> (Mesh, f64) {
    let (m, chord, _) = tessellate_uv(patches, steps);
    (m, chord)
}

/// [`tessellate`] and each face corner's `(u, v)` on its patch, for hatching along the
/// parameter lines.
pub fn tessellate_uv(patches: &[Patch], steps: usize) -> (Mesh, f64, Vec<Vec<glam::DVec2>>) {
    use glam::DVec2;
    let steps = steps.clamp(1, 64);
    let mut mesh = Mesh::default();
    let mut uvs: Vec<Vec<DVec2>> = Vec::new();
    let mut map: std::collections::HashMap<(u64, u64, u64), u32> = std::collections::HashMap::new();
    let mut id = |p: DVec3, mesh: &mut Mesh| -> u32 {
        // Signed zeros are one point.
        let key = |x: f64| (x + 0.0).to_bits();
        *map.entry((key(p.x), key(p.y), key(p.z))).or_insert_with(|| {
            mesh.vertices.push(p);
            (mesh.vertices.len() - 1) as u32
        })
    };
    let mut chord = 0.0f64;
    let at = |i: usize| i as f64 / steps as f64;
    for p in patches {
        let g: Vec<Vec<DVec3>> =
            (0..=steps).map(|i| (0..=steps).map(|j| p.eval(at(i), at(j))).collect()).collect();
        for i in 0..steps {
            for j in 0..steps {
                let c = p.eval((i as f64 + 0.5) / steps as f64, (j as f64 + 0.5) / steps as f64);
                let q = (g[i][j] + g[i + 1][j] + g[i + 1][j + 1] + g[i][j + 1]) / 4.0;
                chord = chord.max(c.distance(q));
                let corners = [
                    (id(g[i][j], &mut mesh), DVec2::new(at(i), at(j))),
                    (id(g[i + 1][j], &mut mesh), DVec2::new(at(i + 1), at(j))),
                    (id(g[i + 1][j + 1], &mut mesh), DVec2::new(at(i + 1), at(j + 1))),
                    (id(g[i][j + 1], &mut mesh), DVec2::new(at(i), at(j + 1))),
                ];
                let mut f: Vec<(u32, DVec2)> = Vec::with_capacity(4);
                for c in corners {
                    if f.last().map(|l| l.0) != Some(c.0) {
                        f.push(c);
                    }
                }
                if f.len() > 1 && f.first().map(|c| c.0) == f.last().map(|c| c.0) {
                    f.pop();
                }
                if f.len() >= 3 {
                    mesh.faces.push(f.iter().map(|c| c.0).collect());
                    uvs.push(f.iter().map(|c| c.1).collect());
                }
            }
        }
    }
    (mesh, chord, uvs)
}

/// Iso-curves `u = k/lines` and `v = k/lines` (k = 0 … lines) of every patch, flattened as exact
/// projected curves within `tol` image units, returned in 3D (each vertex the preimage of the
/// flattened vertex) with `slack` for the hiding test. Curves reaching behind the eye are skipped.
pub fn iso_curves(patches: &[Patch], proj: &Projection, lines: usize, tol: f64, slack: f64) -> Vec<Curve3> {
    let lines = lines.clamp(1, 64);
    let mut f = Flattener::new(tol.max(1e-12));
    let mut out = Vec::new();
    for p in patches {
        for k in 0..=lines {
            let t = k as f64 / lines as f64;
            for ctrl in [p.iso_u(t), p.iso_v(t)] {
                let h: Vec<glam::DVec4> = ctrl.iter().map(|c| proj.matrix * c.extend(1.0)).collect();
                let seg = if proj.perspective {
                    if h.iter().any(|v| v.w <= 1e-9) {
                        continue;
                    }
                    Segment::Rational(RationalBezier {
                        points: h.iter().map(|v| Point::new(v.x / v.w, v.y / v.w)).collect(),
                        weights: h.iter().map(|v| v.w).collect(),
                    })
                } else {
                    Segment::Poly(Bezier { points: h.iter().map(|v| Point::new(v.x, v.y)).collect() })
                };
                let mut pts = vec![seg.start()];
                let params = f.flatten_segment_params(&seg, &mut pts);
                let mut p3 = vec![ctrl[0]];
                p3.extend(params.iter().map(|&s| de_casteljau(&ctrl, s)));
                if p3.len() >= 2 {
                    out.push(Curve3 { points: p3, slack });
                }
            }
        }
    }
    out
}

/// A tensor-product B-spline surface with clamped (open uniform) knots, degree `(p, q)` over an
/// `m × n` control grid (rows along `u`).
#[derive(Clone, Debug, PartialEq)]
pub struct BSplineSurface {
    /// Degrees in `u` and `v`.
    pub degree: (usize, usize),
    /// Control points, `rows × cols`, row-major.
    pub ctrl: Vec<DVec3>,
    /// Rows (along `u`).
    pub rows: usize,
    /// Columns (along `v`).
    pub cols: usize,
}

/// Open uniform knots for `count` points of degree `p`.
fn open_knots(count: usize, p: usize) -> Vec<f64> {
    let m = count + p + 1;
    (0..m)
        .map(|i| {
            if i <= p {
                0.0
            } else if i >= count {
                (count - p) as f64
            } else {
                (i - p) as f64
            }
        })
        .collect()
}

/// The Bézier control points (3D) of every non-empty span of a clamped B-spline curve, by blossoming:
/// control point `k` of span `[t_j, t_{j+1}]` is the blossom at `(t_j × (p − k), t_{j+1} × k)`.
pub fn bspline_bezier_pieces(points: &[DVec3], p: usize) -> Vec<Vec<DVec3>> {
    let n = points.len();
    if n < p + 1 || p == 0 {
        return vec![points.to_vec()];
    }
    crate::curve::bspline::bezier_pieces_of(points, &open_knots(n, p), p)
}

impl BSplineSurface {
    /// The surface as Bézier patches: each row converted to Bézier pieces along `v`, then each
    /// column of the result along `u` (knot insertion in both directions, done by blossoming).
    pub fn to_patches(&self) -> Vec<Patch> {
        let (p, q) = self.degree;
        // Along v, row by row: rows × (pieces_v × (q+1)).
        let rows_v: Vec<Vec<Vec<DVec3>>> = (0..self.rows)
            .map(|r| bspline_bezier_pieces(&self.ctrl[r * self.cols..(r + 1) * self.cols], q))
            .collect();
        let mut patches = Vec::new();
        let Some(first_row) = rows_v.first() else { return patches };
        for (pv, piece) in first_row.iter().enumerate() {
            let nv = piece.len();
            // Each column k of this v-piece, converted along u.
            let cols_u: Vec<Vec<Vec<DVec3>>> = (0..nv)
                .map(|k| {
                    bspline_bezier_pieces(&(0..self.rows).map(|r| rows_v[r][pv][k]).collect::<Vec<_>>(), p)
                })
                .collect();
            let pieces_u = cols_u[0].len();
            for pu in 0..pieces_u {
                let nu = cols_u[0][pu].len();
                let mut ctrl = Vec::with_capacity(nu * nv);
                for i in 0..nu {
                    for col in cols_u.iter().take(nv) {
                        ctrl.push(col[pu][i]);
                    }
                }
                patches.push(Patch { nu, nv, ctrl });
            }
        }
        patches
    }
}

/// Flattens a 3D rational Bézier curve (homogeneous control points `(w·x, w·y, w·z, w)`) as its exact
/// projection within `tol` image units, returning the 3D preimages of the flattened vertices.
pub fn project_rational(h: &[glam::DVec4], proj: &Projection, tol: f64, slack: f64) -> Option<Curve3> {
    let img: Vec<glam::DVec4> = h
        .iter()
        .map(|c| {
            let p = DVec3::new(c.x / c.w, c.y / c.w, c.z / c.w);
            proj.matrix * p.extend(1.0) * c.w
        })
        .collect();
    let seg = if proj.perspective {
        if img.iter().any(|v| v.w <= 1e-12) {
            return None;
        }
        Segment::Rational(RationalBezier {
            points: img.iter().map(|v| Point::new(v.x / v.w, v.y / v.w)).collect(),
            weights: img.iter().map(|v| v.w).collect(),
        })
    } else {
        // Parallel projections keep the curve's own weights.
        Segment::Rational(RationalBezier {
            points: img.iter().map(|v| Point::new(v.x / v.w, v.y / v.w)).collect(),
            weights: h.iter().map(|c| c.w).collect(),
        })
    };
    let mut f = Flattener::new(tol.max(1e-12));
    let mut pts = vec![seg.start()];
    let params = f.flatten_segment_params(&seg, &mut pts);
    let eval = |t: f64| -> DVec3 {
        let mut w = h.to_vec();
        for level in (1..w.len()).rev() {
            for i in 0..level {
                w[i] = w[i].lerp(w[i + 1], t);
            }
        }
        DVec3::new(w[0].x / w[0].w, w[0].y / w[0].w, w[0].z / w[0].w)
    };
    let mut p3 = vec![eval(0.0)];
    p3.extend(params.iter().map(|&t| eval(t)));
    Some(Curve3 { points: p3, slack })
}

/// The exact curves of a surface of revolution of the polyline `profile` `(r, z)` about z: every
/// parallel (circle at a profile vertex, as four rational quadratic arcs) and `meridians` meridians
/// (the profile itself, straight between its vertices, turned), projected and flattened within `tol`.
pub fn lathe_curves(
    profile: &[glam::DVec2],
    meridians: usize,
    xf: &glam::DMat4,
    proj: &Projection,
    tol: f64,
    slack: f64,
) -> Vec<Curve3> {
    let mut out = Vec::new();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    for p in profile {
        if p.x <= 1e-12 {
            continue;
        }
        let (r, z) = (p.x, p.y);
        for q in 0..4 {
            let h: Vec<glam::DVec4> = (0..3)
                .map(|k| {
                    let (cx, cy) = crate::curve::bspline::CIRCLE_SQUARE[2 * q + k];
                    let w = if k == 1 { s } else { 1.0 };
                    let pt = xf.transform_point3(DVec3::new(cx * r, cy * r, z));
                    (pt * w).extend(w)
                })
                .collect();
            out.extend(project_rational(&h, proj, tol, slack));
        }
    }
    for m in 0..meridians.max(1) {
        let a = std::f64::consts::TAU * m as f64 / meridians.max(1) as f64;
        let pts: Vec<DVec3> = profile
            .iter()
            .map(|p| xf.transform_point3(DVec3::new(p.x * a.cos(), p.x * a.sin(), p.y)))
            .collect();
        out.push(Curve3 { points: pts, slack });
    }
    out
}
