//! Multipass: draw every stroke several times (for pens that need more than one pass), alternating
//! direction so the pen does not travel back between passes.

use crate::geom::Polyline;

/// Each stroke repeated `passes` times in a row, every second pass reversed (closed strokes keep their
/// direction, so the passes chain at the seam). `passes ≤ 1` is a no-op.
pub fn multipass(paths: &[Polyline], passes: usize) -> Vec<Polyline> {
    if passes <= 1 {
        return paths.to_vec();
    }
    let mut out = Vec::with_capacity(paths.len());
    for p in paths {
        let mut pts = p.points.clone();
        let mut forward = true;
        for _ in 1..passes {
            forward = !forward;
            let mut next: Vec<_> = if p.is_closed() || forward {
                p.points.clone()
            } else {
                p.points.iter().rev().copied().collect()
            };
            next.remove(0);
            pts.extend(next);
        }
        out.push(Polyline::new(pts));
    }
    out
}
