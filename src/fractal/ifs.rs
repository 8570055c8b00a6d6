//! Initiator/generator fractals: every segment of an initiator polyline is replaced by a scaled,
//! rotated copy of a generator polyline, recursively (the Koch construction and its relatives).

use crate::geom::Point;

/// Replaces every segment of `initiator` by `generator` (a polyline from `(0, 0)` to `(1, 0)`) mapped
/// by the similarity taking `(0, 0)` to the segment's start and `(1, 0)` to its end, `depth` times.
///
/// Vertices are computed directly from the path of generator indices to each vertex (one similarity
/// per level, composed from the top), not by re-subdividing previously rounded points, so every vertex
/// is within a few ulps of the exact construction. The result has
/// `(initiator segments)·(generator segments)^depth` segments.
pub fn initiator_generator(initiator: &[Point], generator: &[Point], depth: u32) -> Vec<Point> {
    let mut out =
        Vec::with_capacity(count(initiator.len(), generator.len(), depth).min(1 << 26) as usize + 1);
    if initiator.is_empty() {
        return out;
    }
    out.push(initiator[0]);
    for w in initiator.windows(2) {
        expand(w[0], w[1], generator, depth, &mut out);
    }
    out
}

/// The number of segments `initiator_generator` will produce, saturating.
pub fn count(initiator_points: usize, generator_points: usize, depth: u32) -> u128 {
    let base = generator_points.saturating_sub(1) as u128;
    let mut n = initiator_points.saturating_sub(1) as u128;
    for _ in 0..depth {
        n = n.saturating_mul(base);
    }
    n
}

/// Appends the vertices after `a` of the segment `a → b` expanded `depth` times.
fn expand(a: Point, b: Point, generator: &[Point], depth: u32, out: &mut Vec<Point>) {
    if depth == 0 {
        out.push(b);
        return;
    }
    let d = b - a;
    // The similarity z ↦ a + d·z (complex multiplication by d).
    let map = |g: Point| Point::new(a.x + d.x * g.x - d.y * g.y, a.y + d.y * g.x + d.x * g.y);
    let mut prev = a;
    let last = generator.len() - 1;
    for (i, &g) in generator.iter().enumerate().skip(1) {
        let next = if i == last { b } else { map(g) };
        expand(prev, next, generator, depth - 1, out);
        prev = next;
    }
}
