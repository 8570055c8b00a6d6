//! Escape-time fractals (Mandelbrot, Julia) as contour lines: the smooth escape-time field on a grid,
//! traced at chosen levels by marching squares.

use crate::geom::{Point, Polyline};

/// The window and sampling of an escape-time picture.
#[derive(Clone, Debug, PartialEq)]
pub struct EscapeTime {
    /// `None` for the Mandelbrot set; `Some(c)` for the Julia set of `c`.
    pub julia: Option<Point>,
    /// Centre of the window in the complex plane.
    pub center: Point,
    /// Width of the window (height follows the grid's aspect, square here).
    pub extent: f64,
    /// Grid cells along each side.
    pub resolution: usize,
    /// Iteration limit.
    pub iterations: u32,
    /// Contour levels, in (smooth) iteration counts.
    pub levels: Vec<f64>,
}

impl EscapeTime {
    /// The smooth escape time `n + 1 − log₂(log |z|)` at a point (the limit for points that stay).
    fn field(&self, p: Point) -> f64 {
        let (mut z, c) = match self.julia {
            Some(c) => (p, c),
            None => (Point::ZERO, p),
        };
        for n in 0..self.iterations {
            let (x, y) = (z.x, z.y);
            let r2 = x * x + y * y;
            if r2 > 256.0 {
                return (n as f64 + 1.0 - (0.5 * r2.ln()).log2()).max(0.0);
            }
            z = Point::new(x * x - y * y + c.x, 2.0 * x * y + c.y);
        }
        self.iterations as f64
    }

    /// Upper bound on the contour segments: two per cell per level.
    pub fn max_segments(&self) -> u128 {
        (self.resolution as u128).pow(2) * 2 * self.levels.len() as u128
    }

    /// The contour lines in unit coordinates (the window mapped onto `[0, 1]²`, y down as on the
    /// page, so the imaginary axis points up), as segments joined into strokes.
    pub fn contours(&self) -> Vec<Polyline> {
        let n = self.resolution.max(2);
        let grid: Vec<f64> = (0..=n)
            .flat_map(|j| (0..=n).map(move |i| (i, j)))
            .map(|(i, j)| {
                let u = i as f64 / n as f64;
                let v = j as f64 / n as f64;
                self.field(Point::new(
                    self.center.x + (u - 0.5) * self.extent,
                    self.center.y - (v - 0.5) * self.extent,
                ))
            })
            .collect();
        let at = |i: usize, j: usize| grid[j * (n + 1) + i];
        let pos = |i: usize, j: usize| Point::new(i as f64 / n as f64, j as f64 / n as f64);
        let mut segments: Vec<Polyline> = Vec::new();
        for &level in &self.levels {
            // The crossing on the edge between two grid nodes, computed from the node with the
            // smaller index so both cells sharing the edge compute the same point bit for bit.
            let cross = |a: (usize, usize), b: (usize, usize)| -> Point {
                let (a, b) = if (a.1, a.0) <= (b.1, b.0) { (a, b) } else { (b, a) };
                let (fa, fb) = (at(a.0, a.1), at(b.0, b.1));
                let t = if fb != fa { ((level - fa) / (fb - fa)).clamp(0.0, 1.0) } else { 0.5 };
                pos(a.0, a.1).lerp(pos(b.0, b.1), t)
            };
            for j in 0..n {
                for i in 0..n {
                    let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
                    let inside: Vec<bool> = c.iter().map(|&(x, y)| at(x, y) >= level).collect();
                    let mut case = 0;
                    for (k, &b) in inside.iter().enumerate() {
                        if b {
                            case |= 1 << k;
                        }
                    }
                    if case == 0 || case == 15 {
                        continue;
                    }
                    let e = |k: usize| cross(c[k], c[(k + 1) % 4]);
                    let mut seg = |a: Point, b: Point| segments.push(Polyline::new(vec![a, b]));
                    match case {
                        1 | 14 => seg(e(3), e(0)),
                        2 | 13 => seg(e(0), e(1)),
                        3 | 12 => seg(e(3), e(1)),
                        4 | 11 => seg(e(1), e(2)),
                        6 | 9 => seg(e(0), e(2)),
                        7 | 8 => seg(e(2), e(3)),
                        5 | 10 => {
                            // Saddle: decide by the centre value.
                            let centre =
                                0.25 * (at(i, j) + at(i + 1, j) + at(i + 1, j + 1) + at(i, j + 1)) >= level;
                            if (case == 5) == centre {
                                seg(e(3), e(0));
                                seg(e(1), e(2));
                            } else {
                                seg(e(0), e(1));
                                seg(e(2), e(3));
                            }
                        }
                        _ => {}
                    }
                }
            }
        }
        segments.retain(|s| s.points[0] != s.points[1]);
        crate::ops::merge::merge_strokes(segments, 0.0)
    }
}
