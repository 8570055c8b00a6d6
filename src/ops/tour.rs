//! Improving a stroke order: 2-opt and Or-opt moves on the pen-up tour, driven by neighbour lists.
//!
//! The strokes are an open tour starting at the pen's home: stroke `k` is entered at `a_k` and left at
//! `b_k`, and the pen-up travel is `Σ |b_{k−1} a_k|`. A *2-opt* move reverses a block of strokes (their
//! order and each one's direction); only its two boundary moves change. An *Or-opt* move takes one
//! stroke out and puts it, either way round, between two others. Candidate moves come from each
//! endpoint's nearest endpoints (a uniform grid finds them), so a pass costs about `O(n·K)` plus the
//! array work of the moves; passes repeat until none improves or the pass budget is spent. Every move
//! strictly shortens the travel, so the result is never worse than the greedy start.

use crate::geom::{Point, Polyline};

/// Neighbours considered per endpoint.
const K: usize = 16;
/// Longest block a move may reverse or shift: moves cost their span in array work, so this bounds a
/// pass at `O(n·MAX_SPAN)` in the worst case; on real drawings almost all improving moves are far
/// shorter.
const MAX_SPAN: usize = 20_000;

struct Tour<'a> {
    paths: &'a [Polyline],
    order: Vec<u32>,
    flip: Vec<bool>,
    pos: Vec<u32>,
    home: Point,
}

impl Tour<'_> {
    fn start(&self, s: u32) -> Point {
        self.paths[s as usize].points[0]
    }
    fn end(&self, s: u32) -> Point {
        let p = &self.paths[s as usize].points;
        p[p.len() - 1]
    }
    /// Entry point of the stroke at position `i`.
    fn a(&self, i: usize) -> Point {
        let s = self.order[i];
        if self.flip[s as usize] {
            self.end(s)
        } else {
            self.start(s)
        }
    }
    /// Exit point of the stroke at position `i` (`home` for `i = −1`).
    fn b(&self, i: isize) -> Point {
        if i < 0 {
            return self.home;
        }
        let s = self.order[i as usize];
        if self.flip[s as usize] {
            self.start(s)
        } else {
            self.end(s)
        }
    }
    /// Whether endpoint `e` (2·stroke + 0 for its own start, + 1 for its own end) is where the tour
    /// currently enters its stroke.
    fn is_entry(&self, e: u32) -> bool {
        let s = (e / 2) as usize;
        (e % 2 == 1) == self.flip[s]
    }
    fn point(&self, e: u32) -> Point {
        if e % 2 == 0 {
            self.start(e / 2)
        } else {
            self.end(e / 2)
        }
    }
    fn reverse(&mut self, i: usize, j: usize) {
        self.order[i..=j].reverse();
        for k in i..=j {
            let s = self.order[k] as usize;
            self.flip[s] = !self.flip[s];
            self.pos[s] = k as u32;
        }
    }
    /// Moves the stroke at position `k` to sit just after position `m` (positions as before the
    /// move), entered at its endpoint `entry_is_end`-wise.
    fn relocate(&mut self, k: usize, m: isize, flip: bool) {
        let s = self.order[k];
        if m < k as isize {
            let dst = (m + 1) as usize;
            self.order.copy_within(dst..k, dst + 1);
            self.order[dst] = s;
            for p in dst..=k {
                self.pos[self.order[p] as usize] = p as u32;
            }
        } else {
            let m = m as usize;
            self.order.copy_within(k + 1..=m, k);
            self.order[m] = s;
            for p in k..=m {
                self.pos[self.order[p] as usize] = p as u32;
            }
        }
        self.flip[s as usize] = flip;
    }
}

/// The `K` nearest other endpoints of every endpoint (ids `2·stroke + side`), through a uniform grid.
fn neighbours(paths: &[Polyline]) -> Vec<[u32; K]> {
    let n = paths.len() * 2;
    let pts: Vec<Point> = (0..n as u32)
        .map(|e| {
            let p = &paths[(e / 2) as usize].points;
            if e % 2 == 0 {
                p[0]
            } else {
                p[p.len() - 1]
            }
        })
        .collect();
    let mut b = crate::geom::Rect::EMPTY;
    for &p in &pts {
        b.include(p);
    }
    let side = ((n as f64 / 2.0).sqrt().ceil() as usize).clamp(1, 4096);
    let (w, h) = (b.width().max(1e-9), b.height().max(1e-9));
    let cell = |p: Point| -> (usize, usize) {
        (
            (((p.x - b.min.x) / w * side as f64) as usize).min(side - 1),
            (((p.y - b.min.y) / h * side as f64) as usize).min(side - 1),
        )
    };
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); side * side];
    for (e, &p) in pts.iter().enumerate() {
        let (x, y) = cell(p);
        grid[y * side + x].push(e as u32);
    }
    let cmin = (w / side as f64).min(h / side as f64);
    let mut out = vec![[u32::MAX; K]; n];
    let mut best: Vec<(f64, u32)> = Vec::with_capacity(64);
    for (e, &p) in pts.iter().enumerate() {
        let (cx, cy) = cell(p);
        best.clear();
        let mut r = 0usize;
        loop {
            let (x0, x1, y0, y1) =
                (cx.saturating_sub(r), (cx + r).min(side - 1), cy.saturating_sub(r), (cy + r).min(side - 1));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    if r > 0 && x != x0 && x != x1 && y != y0 && y != y1 {
                        continue;
                    }
                    for &o in &grid[y * side + x] {
                        if o as usize / 2 != e / 2 {
                            best.push((pts[o as usize].distance_squared(p), o));
                        }
                    }
                }
            }
            let full = x0 == 0 && y0 == 0 && x1 == side - 1 && y1 == side - 1;
            if best.len() >= K {
                best.sort_by(|a, b| a.0.total_cmp(&b.0));
                best.truncate(K);
                let reach = r as f64 * cmin;
                if best[K - 1].0.sqrt() <= reach || full {
                    break;
                }
            } else if full {
                best.sort_by(|a, b| a.0.total_cmp(&b.0));
                break;
            }
            r += 1;
        }
        for (k, &(_, o)) in best.iter().take(K).enumerate() {
            out[e][k] = o;
        }
    }
    out
}

/// Improves the order of `paths` (given in tour order, already oriented) from `home`, with at most
/// `passes` passes over all strokes, minimising pen-up distance. Returns the improved, re-oriented
/// strokes.
pub fn improve(paths: Vec<Polyline>, home: Point, passes: usize) -> Vec<Polyline> {
    improve_by(paths, home, passes, |l| l)
}

/// [`improve`] minimising `Σ cost(length)` over the pen-up moves instead: any cost that grows with the
/// length (such as the time of a trapezoidal move, which is what a plotter spends) works, since the
/// neighbour search relies only on that.
pub fn improve_by(
    paths: Vec<Polyline>,
    home: Point,
    passes: usize,
    cost: impl Fn(f64) -> f64,
) -> Vec<Polyline> {
    let n = paths.len();
    if n < 3 || passes == 0 {
        return paths;
    }
    let nb = neighbours(&paths);
    let mut t = Tour {
        paths: &paths,
        order: (0..n as u32).collect(),
        flip: vec![false; n],
        pos: (0..n as u32).collect(),
        home,
    };
    let d = |p: Point, q: Point| cost(p.distance(q));
    const EPS: f64 = 1e-12;
    for _ in 0..passes {
        let mut improved = false;
        for i in 0..n {
            // 2-opt around the move into position i: (u = b_{i−1}) → (v = a_i).
            let (u, v) = (t.b(i as isize - 1), t.a(i));
            let duv = d(u, v);
            if duv <= EPS {
                continue;
            }
            // Candidates near u: the exit b_j of a stroke at j ≥ i — reverse i..=j.
            let mut done = false;
            if i > 0 {
                let ue = 2 * t.order[i - 1] + if t.flip[t.order[i - 1] as usize] { 0 } else { 1 };
                for &c in &nb[ue as usize] {
                    if c == u32::MAX {
                        break;
                    }
                    let pc = t.point(c);
                    if d(u, pc) >= duv {
                        break;
                    }
                    let j = t.pos[(c / 2) as usize] as usize;
                    if t.is_entry(c) || j < i || j - i > MAX_SPAN {
                        continue;
                    }
                    let after =
                        if j + 1 < n { d(t.b(j as isize), t.a(j + 1)) - d(v, t.a(j + 1)) } else { 0.0 };
                    let gain = duv + after - d(u, pc);
                    if gain > EPS {
                        t.reverse(i, j);
                        improved = true;
                        done = true;
                        break;
                    }
                }
            }
            if done {
                continue;
            }
            // Candidates near v: the entry a_m of a stroke at m > i — reverse i..=m−1.
            let ve = 2 * t.order[i] + if t.flip[t.order[i] as usize] { 1 } else { 0 };
            for &c in &nb[ve as usize] {
                if c == u32::MAX {
                    break;
                }
                let pc = t.point(c);
                if d(v, pc) >= duv {
                    break;
                }
                let m = t.pos[(c / 2) as usize] as usize;
                if !t.is_entry(c) || m <= i || m - i > MAX_SPAN {
                    continue;
                }
                let j = m - 1;
                let bj = t.b(j as isize);
                let gain = duv + d(bj, pc) - d(u, bj) - d(v, pc);
                if gain > EPS {
                    t.reverse(i, j);
                    improved = true;
                    break;
                }
            }
        }
        // Or-opt: move single strokes next to a neighbour.
        for k in 0..n {
            let s = t.order[k];
            let (ak, bk) = (t.a(k), t.b(k as isize));
            let prev = t.b(k as isize - 1);
            let next = if k + 1 < n { Some(t.a(k + 1)) } else { None };
            let removed = d(prev, ak) + next.map_or(0.0, |q| d(bk, q)) - next.map_or(0.0, |q| d(prev, q));
            if removed <= EPS {
                continue;
            }
            let mut best: Option<(f64, isize, bool)> = None;
            for side in 0..2u32 {
                let e = 2 * s + side;
                let pe = t.point(e);
                // The stroke's other end.
                let po = t.point(2 * s + (1 - side));
                for &c in &nb[e as usize] {
                    if c == u32::MAX {
                        break;
                    }
                    let pc = t.point(c);
                    if d(pe, pc) >= removed {
                        break;
                    }
                    let m = t.pos[(c / 2) as usize] as isize;
                    // Insert so that the stroke touches c with its endpoint e.
                    let (after, entry_is_e) = if t.is_entry(c) { (m - 1, false) } else { (m, true) };
                    if after == k as isize
                        || after == k as isize - 1
                        || (after - k as isize).unsigned_abs() > MAX_SPAN
                    {
                        continue;
                    }
                    let left = t.b(after);
                    let right = if after + 1 < n as isize { Some(t.a((after + 1) as usize)) } else { None };
                    let (entry, exit) = if entry_is_e { (pe, po) } else { (po, pe) };
                    let added = d(left, entry) + right.map_or(0.0, |q| d(exit, q))
                        - right.map_or(0.0, |q| d(left, q));
                    let gain = removed - added;
                    if gain > EPS && best.is_none_or(|b| gain > b.0) {
                        // flip: the stroke is reversed when entered at its own end.
                        let entry_end = if entry_is_e { side == 1 } else { side == 0 };
                        best = Some((gain, after, entry_end));
                    }
                }
            }
            if let Some((_, after, flip)) = best {
                t.relocate(k, after, flip);
                improved = true;
            }
        }
        if !improved {
            break;
        }
    }
    let mut slots: Vec<Option<Polyline>> = paths.iter().cloned().map(Some).collect();
    t.order
        .iter()
        .filter_map(|&s| {
            let mut p = slots[s as usize].take()?;
            if t.flip[s as usize] {
                p.reverse();
            }
            Some(p)
        })
        .collect()
}

/// Pen-up travel of strokes in order, from `home` (the move from home included).
pub fn travel(paths: &[Polyline], home: Point) -> f64 {
    let mut pos = home;
    let mut total = 0.0;
    for p in paths {
        if let (Some(s), Some(e)) = (p.start(), p.end()) {
            total += pos.distance(s);
            pos = e;
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn improvement_never_loses_strokes_and_never_lengthens_travel() {
        let mut s = 11u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 100.0
        };
        let paths: Vec<Polyline> = (0..2000)
            .map(|_| {
                let a = Point::new(r(), r());
                Polyline::new(vec![a, a + Point::new(r() / 20.0, r() / 20.0)])
            })
            .collect();
        let greedy = crate::ops::sort::sort_greedy(paths.clone(), Point::ZERO);
        let before = travel(&greedy, Point::ZERO);
        let better = improve(greedy.clone(), Point::ZERO, 50);
        let after = travel(&better, Point::ZERO);
        assert!(after < before * 0.9, "{after} vs {before}");
        // Same strokes, up to direction.
        let key = |p: &Polyline| {
            let (a, b) = (p.points[0], p.points[1]);
            let (a, b) = if (a.x, a.y) <= (b.x, b.y) { (a, b) } else { (b, a) };
            (a.x.to_bits(), a.y.to_bits(), b.x.to_bits(), b.y.to_bits())
        };
        let mut k1: Vec<_> = paths.iter().map(key).collect();
        let mut k2: Vec<_> = better.iter().map(key).collect();
        k1.sort();
        k2.sort();
        assert_eq!(k1, k2);
    }
}
