//! Polygon meshes: a vertex table, a face table, and the edge table derived from them (each edge
//! shared by faces stored once, with the faces on either side), planes and normals, and the
//! consistency checks of the course material.

use glam::DVec3;
use std::collections::HashMap;

/// An edge between two vertices (`a < b`) and the faces that use it.
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    /// Smaller vertex index.
    pub a: u32,
    /// Larger vertex index.
    pub b: u32,
    /// Faces using the edge (two for a closed surface).
    pub faces: Vec<u32>,
}

/// A polygon mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub vertices: Vec<DVec3>,
    /// Faces as vertex-index loops, counter-clockwise seen from outside.
    pub faces: Vec<Vec<u32>>,
}

/// What [`Mesh::check`] finds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshReport {
    /// Faces with fewer than three distinct vertices or an index out of range.
    pub bad_faces: usize,
    /// Vertices no face uses.
    pub unused_vertices: usize,
    /// Edges used by one face only (the rims of holes).
    pub boundary_edges: usize,
    /// Edges used by more than two faces.
    pub non_manifold_edges: usize,
    /// Connected pieces (by shared edges).
    pub components: usize,
}

impl Mesh {
    /// A mesh from its tables; faces with out-of-range indices are dropped (and counted by `check`).
    pub fn new(vertices: Vec<DVec3>, faces: Vec<Vec<u32>>) -> Mesh {
        Mesh { vertices, faces }
    }

    /// Appends another mesh (its indices shifted).
    pub fn append(&mut self, other: &Mesh) {
        let off = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.faces.extend(other.faces.iter().map(|f| f.iter().map(|i| i + off).collect()));
    }

    /// Applies a 4×4 transform to every vertex.
    pub fn transform(&mut self, m: &glam::DMat4) {
        for v in &mut self.vertices {
            *v = m.transform_point3(*v);
        }
    }

    fn valid_face(&self, f: &[u32]) -> bool {
        f.len() >= 3 && f.iter().all(|&i| (i as usize) < self.vertices.len())
    }

    /// The edge table: each undirected edge once, with the faces on its sides.
    pub fn edges(&self) -> Vec<Edge> {
        let mut map: HashMap<(u32, u32), usize> = HashMap::new();
        let mut edges: Vec<Edge> = Vec::new();
        for (fi, f) in self.faces.iter().enumerate() {
            if !self.valid_face(f) {
                continue;
            }
            for k in 0..f.len() {
                let (p, q) = (f[k], f[(k + 1) % f.len()]);
                if p == q {
                    continue;
                }
                let key = (p.min(q), p.max(q));
                let idx = *map.entry(key).or_insert_with(|| {
                    edges.push(Edge { a: key.0, b: key.1, faces: Vec::new() });
                    edges.len() - 1
                });
                if !edges[idx].faces.contains(&(fi as u32)) {
                    edges[idx].faces.push(fi as u32);
                }
            }
        }
        edges
    }

    /// The face's normal by Newell's method (robust for non-planar and concave polygons), not
    /// normalised; zero for a degenerate face.
    pub fn face_normal(&self, fi: usize) -> DVec3 {
        let f = &self.faces[fi];
        if !self.valid_face(f) {
            return DVec3::ZERO;
        }
        let mut n = DVec3::ZERO;
        for k in 0..f.len() {
            let (p, q) = (self.vertices[f[k] as usize], self.vertices[f[(k + 1) % f.len()] as usize]);
            n += DVec3::new((p.y - q.y) * (p.z + q.z), (p.z - q.z) * (p.x + q.x), (p.x - q.x) * (p.y + q.y));
        }
        n
    }

    /// The plane `Ax + By + Cz + D = 0` of a face, `(A, B, C)` the unit normal; `None` if degenerate.
    pub fn face_plane(&self, fi: usize) -> Option<(DVec3, f64)> {
        let n = self.face_normal(fi);
        let len = n.length();
        if len.is_nan() || len <= 1e-300 {
            return None;
        }
        let n = n / len;
        let f = &self.faces[fi];
        let c = f.iter().map(|&i| self.vertices[i as usize]).sum::<DVec3>() / f.len() as f64;
        Some((n, -n.dot(c)))
    }

    /// Whether `p` is inside the mesh: false unless the mesh is closed (no boundary edges); then
    /// by the parity of a ray's crossings of its (fan-triangulated) faces, along a direction skewed
    /// off every axis so that it rarely grazes an edge (Möller–Trumbore ray–triangle tests).
    pub fn contains(&self, p: DVec3) -> bool {
        let m = self;
        if m.check().boundary_edges != 0 {
            return false;
        }
        let dir = DVec3::new(0.5773, 0.5774, 0.5771).normalize();
        let mut hits = 0;
        for f in &m.faces {
            for k in 1..f.len().saturating_sub(1) {
                let (a, b, c) =
                    (m.vertices[f[0] as usize], m.vertices[f[k] as usize], m.vertices[f[k + 1] as usize]);
                let (e1, e2) = (b - a, c - a);
                let h = dir.cross(e2);
                let det = e1.dot(h);
                if det.abs() < 1e-15 {
                    continue;
                }
                let s = p - a;
                let u = s.dot(h) / det;
                let q = s.cross(e1);
                let v = dir.dot(q) / det;
                let t = e2.dot(q) / det;
                if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 {
                    hits += 1;
                }
            }
        }
        hits % 2 == 1
    }

    /// The consistency checks: bad faces, unused vertices, holes (boundary edges), non-manifold
    /// edges, connected components.
    pub fn check(&self) -> MeshReport {
        let mut r = MeshReport::default();
        let mut used = vec![false; self.vertices.len()];
        for f in &self.faces {
            let distinct: std::collections::HashSet<&u32> = f.iter().collect();
            if !self.valid_face(f) || distinct.len() < 3 {
                r.bad_faces += 1;
                continue;
            }
            for &i in f {
                used[i as usize] = true;
            }
        }
        r.unused_vertices = used.iter().filter(|u| !**u).count();
        let edges = self.edges();
        r.boundary_edges = edges.iter().filter(|e| e.faces.len() == 1).count();
        r.non_manifold_edges = edges.iter().filter(|e| e.faces.len() > 2).count();
        // Components by union-find over faces sharing edges.
        let mut parent: Vec<usize> = (0..self.faces.len()).collect();
        fn find(p: &mut [usize], x: usize) -> usize {
            let mut x = x;
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for e in &edges {
            for w in e.faces.windows(2) {
                let (a, b) = (find(&mut parent, w[0] as usize), find(&mut parent, w[1] as usize));
                parent[a] = b;
            }
        }
        let mut roots = std::collections::HashSet::new();
        for (fi, f) in self.faces.iter().enumerate() {
            if self.valid_face(f) {
                roots.insert(find(&mut parent, fi));
            }
        }
        r.components = roots.len();
        r
    }
}
