//! Mesh readers: OBJ, STL (ASCII and binary) and Bézier patch files (`.bpt`, the Utah teapot's
//! format), each returning a [`Mesh`] or a one-line error naming the line or byte.

use super::Mesh;
use glam::DVec3;
use std::collections::HashMap;

/// Reads Wavefront OBJ: `v x y z` and `f i j k …` (indices 1-based or negative, each `i`, `i/t`,
/// `i//n` or `i/t/n`); other records are skipped.
pub fn read_obj(text: &str) -> Result<Mesh, String> {
    let mut m = Mesh::default();
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                m.vertices.push(parse_xyz(it, ln)?);
            }
            Some("f") => {
                let n = m.vertices.len() as i64;
                let mut face = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 =
                        first.parse().map_err(|_| format!("line {}: bad face index `{tok}`", ln + 1))?;
                    let idx = if i > 0 { i - 1 } else { n + i };
                    if idx < 0 || idx >= n {
                        return Err(format!(
                            "line {}: face index {i} is out of range (there are {n} vertices so far)",
                            ln + 1
                        ));
                    }
                    face.push(idx as u32);
                }
                if face.len() >= 3 {
                    m.faces.push(face);
                }
            }
            _ => {}
        }
    }
    if m.faces.is_empty() {
        return Err("no faces found (is it an OBJ mesh?)".into());
    }
    Ok(m)
}

/// Parses the three coordinates after a vertex keyword (`v` in OBJ, `vertex` in STL) on line
/// `ln` (0-based), rejecting missing, malformed or non-finite numbers.
fn parse_xyz<'a>(it: impl Iterator<Item = &'a str>, ln: usize) -> Result<DVec3, String> {
    let c: Vec<f64> = it
        .take(3)
        .map(|s| s.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("line {}: bad vertex", ln + 1))?;
    if c.len() < 3 || c.iter().any(|v| !v.is_finite()) {
        return Err(format!("line {}: a vertex needs three finite numbers", ln + 1));
    }
    Ok(DVec3::new(c[0], c[1], c[2]))
}

/// Welds triangles given by corner positions into a mesh whose equal positions share one vertex, so
/// shared edges are found.
fn weld<const N: usize>(tris: &[[DVec3; N]]) -> Mesh {
    let mut m = Mesh::default();
    let mut map: HashMap<(u64, u64, u64), u32> = HashMap::new();
    for t in tris {
        let mut f = Vec::with_capacity(N);
        for p in t {
            let key = (p.x.to_bits(), p.y.to_bits(), p.z.to_bits());
            let id = *map.entry(key).or_insert_with(|| {
                m.vertices.push(*p);
                (m.vertices.len() - 1) as u32
            });
            f.push(id);
        }
        m.faces.push(f);
    }
    m
}

/// Reads STL, binary or ASCII (ASCII when it starts with `solid` and holds `facet`).
pub fn read_stl(data: &[u8]) -> Result<Mesh, String> {
    let head = String::from_utf8_lossy(&data[..data.len().min(512)]).to_ascii_lowercase();
    if head.trim_start().starts_with("solid") && head.contains("facet") {
        let text = String::from_utf8_lossy(data);
        let mut tris = Vec::new();
        let mut cur: Vec<DVec3> = Vec::new();
        for (ln, line) in text.lines().enumerate() {
            let mut it = line.split_whitespace();
            if it.next() == Some("vertex") {
                cur.push(parse_xyz(it, ln)?);
                if cur.len() == 3 {
                    tris.push([cur[0], cur[1], cur[2]]);
                    cur.clear();
                }
            }
        }
        if tris.is_empty() {
            return Err("no facets found".into());
        }
        return Ok(weld(&tris));
    }
    if data.len() < 84 {
        return Err(format!("binary STL truncated: {} bytes, the header alone is 84", data.len()));
    }
    let n = u32::from_le_bytes([data[80], data[81], data[82], data[83]]) as usize;
    let need = 84 + n.saturating_mul(50);
    if data.len() < need {
        return Err(format!(
            "binary STL truncated: {n} triangles need {need} bytes, the file has {}",
            data.len()
        ));
    }
    let f = |o: usize| f32::from_le_bytes([data[o], data[o + 1], data[o + 2], data[o + 3]]) as f64;
    let mut tris = Vec::with_capacity(n);
    for k in 0..n {
        let o = 84 + 50 * k + 12;
        let t = [
            DVec3::new(f(o), f(o + 4), f(o + 8)),
            DVec3::new(f(o + 12), f(o + 16), f(o + 20)),
            DVec3::new(f(o + 24), f(o + 28), f(o + 32)),
        ];
        if t.iter().any(|p| !p.is_finite()) {
            return Err(format!("triangle {} has a coordinate that is not a finite number", k + 1));
        }
        tris.push(t);
    }
    if tris.is_empty() {
        return Err("the STL holds no triangles".into());
    }
    Ok(weld(&tris))
}

/// Reads a Bézier patch file (count, then per patch `u v` degrees and `(u+1)(v+1)` control points)
/// and tessellates each patch into a `steps × steps` grid of quads (whose edges are iso-parametric
/// lines of the patch), welded so that patches share their boundary vertices.
pub fn read_bpt(text: &str, steps: usize) -> Result<Mesh, String> {
    let patches = super::patch::read_patches(text)?;
    Ok(super::patch::tessellate(&patches, steps).0)
}
