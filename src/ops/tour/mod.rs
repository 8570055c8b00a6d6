//! Improving a stroke order: 2-opt and Or-opt moves on the pen-up tour, driven by neighbour lists
//! and a work queue.
//!
//! The strokes are an open tour starting at the pen's home: stroke `k` is entered at `a_k` and left at
//! `b_k`, and the pen-up travel is `Σ |b_{k−1} a_k|`. A *2-opt* move reverses a block of strokes (their
//! order and each one's direction); only its two boundary moves change. An *Or-opt* move takes one
//! stroke out and puts it, either way round, between two others. Candidate moves come from each
//! endpoint's nearest endpoints (a [`PointGrid`] finds them, in parallel).
//!
//! Which strokes to look at comes from a work queue with Bentley's "don't-look bits": in a round
//! every stroke is examined once, and a stroke next to a move that was made is examined again, so
//! most of a round's work goes where the tour changed. A reversal also turns the strokes inside its
//! block round, which opens moves to other strokes without touching their pen-up moves, so rounds
//! repeat while any move is found. The first round allows moves spanning at most 1,000 strokes, each
//! next one four times more, up to [`MAX_SPAN`]: the cheap local repairs come first, so fewer of the
//! expensive long moves are needed. The search stops when a round at the full span finds nothing (no
//! improving move of these kinds is left) or after `passes × n` examinations; each examination costs O(K) plus the
//! array work of a move made (its span, at most [`MAX_SPAN`]), so the whole search is linear in the
//! number of strokes for a given budget. Every move strictly shortens the travel, so the result is
//! never worse than the greedy start.

use crate::geom::{Point, PointGrid, Polyline};
use rayon::prelude::*;
use std::collections::VecDeque;

/// Neighbours considered per endpoint.
const K: usize = 16;
/// Longest block (in strokes) a move may reverse or shift: moves cost their span in array work, so this bounds a
/// pass at `O(n·MAX_SPAN)` in the worst case; on real drawings almost all improving moves are far
/// shorter.
pub const MAX_SPAN: usize = 20_000;

struct Tour {
    /// Every endpoint by id `2·stroke + side` (0 the stroke's own start, 1 its end).
    points: Vec<Point>,
    /// The tour: at each position, the endpoint where the tour enters that stroke (it leaves at the
    /// other, `id ^ 1`). Keeping the direction in the entry rather than in a per-stroke flag means a
    /// reversal only rewrites this array in place (contiguous) and `pos` (one write a stroke).
    order: Vec<u32>,
    /// Position of every stroke in `order`.
    pos: Vec<u32>,
    home: Point,
    /// Longest move allowed this round.
    span: usize,
}

impl Tour {
    /// Entry point of the stroke at position `i`.
    fn a(&self, i: usize) -> Point {
        self.points[self.order[i] as usize]
    }
    /// Exit point of the stroke at position `i` (`home` for `i = −1`).
    fn b(&self, i: isize) -> Point {
        if i < 0 {
            return self.home;
        }
        self.points[(self.order[i as usize] ^ 1) as usize]
    }
    /// Position of the stroke of endpoint `e`, and whether `e` is where the tour enters it.
    fn locate(&self, e: u32) -> (usize, bool) {
        let j = self.pos[(e / 2) as usize] as usize;
        (j, self.order[j] == e)
    }
    fn point(&self, e: u32) -> Point {
        self.points[e as usize]
    }
    fn reverse(&mut self, i: usize, j: usize) {
        let block = &mut self.order[i..=j];
        block.reverse();
        for e in block.iter_mut() {
            *e ^= 1;
        }
        for k in i..=j {
            self.pos[(self.order[k] / 2) as usize] = k as u32;
        }
    }
    /// Moves the stroke at position `k` to sit just after position `m` (positions as before the
    /// move), entered at endpoint `entry`.
    fn relocate(&mut self, k: usize, m: isize, entry: u32) {
        if m < k as isize {
            let dst = (m + 1) as usize;
            self.order.copy_within(dst..k, dst + 1);
            self.order[dst] = entry;
            for p in dst..=k {
                self.pos[(self.order[p] / 2) as usize] = p as u32;
            }
        } else {
            let m = m as usize;
            self.order.copy_within(k + 1..=m, k);
            self.order[m] = entry;
            for p in k..=m {
                self.pos[(self.order[p] / 2) as usize] = p as u32;
            }
        }
    }
}

/// The `K` nearest other endpoints of every endpoint (ids `2·stroke + side`, `u32::MAX` where fewer
/// exist), through a [`PointGrid`], computed in parallel.
fn neighbours(ends: &[[Point; 2]]) -> Vec<[u32; K]> {
    let grid = PointGrid::new(ends.iter().flatten().copied().collect());
    let mut out = vec![[u32::MAX; K]; ends.len() * 2];
    out.par_chunks_mut(1024).enumerate().for_each(|(chunk, rows)| {
        let mut best: Vec<(f64, u32)> = Vec::with_capacity(64);
        for (k, row) in rows.iter_mut().enumerate() {
            let e = (chunk * 1024 + k) as u32;
            grid.k_nearest(grid.point(e), K, |o| o / 2 != e / 2, &mut best);
            for (slot, &(_, o)) in row.iter_mut().zip(&best) {
                *slot = o;
            }
        }
    });
    out
}

/// Improves the order of `paths` (given in tour order, already oriented) from `home`, minimising
/// pen-up distance, with a budget of `passes × n` stroke examinations (see the
/// [module documentation](self)). Returns the improved, re-oriented strokes.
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
    if n < 3 || passes == 0 || paths.iter().any(|p| p.points.is_empty()) {
        return paths;
    }
    let ends: Vec<[Point; 2]> = paths.iter().map(|p| [p.points[0], p.points[p.points.len() - 1]]).collect();
    let nb = neighbours(&ends);
    let mut t = Tour {
        points: ends.iter().flatten().copied().collect(),
        order: (0..n as u32).map(|s| 2 * s).collect(),
        pos: (0..n as u32).collect(),
        home,
        span: 1000,
    };
    let d = |p: Point, q: Point| cost(p.distance(q));
    // Every round examines the strokes in their order in the tour the search started from.
    let mut queue: VecDeque<u32> = (0..n as u32).collect();
    let mut queued = vec![true; n];
    let mut budget = passes.saturating_mul(n);
    // Queues the strokes at the given positions (those next to a changed pen-up move).
    let wake = |t: &Tour, queue: &mut VecDeque<u32>, queued: &mut [bool], at: &[isize]| {
        for &i in at {
            if i >= 0 && (i as usize) < t.order.len() {
                let s = t.order[i as usize] / 2;
                if !queued[s as usize] {
                    queued[s as usize] = true;
                    queue.push_back(s);
                }
            }
        }
    };
    loop {
        let mut moved = false;
        while let Some(s) = queue.pop_front() {
            queued[s as usize] = false;
            if budget == 0 {
                break;
            }
            budget -= 1;
            let i = t.pos[s as usize] as usize;
            // 2-opt on the pen-up moves into and out of this stroke, else move it (Or-opt).
            if let Some((lo, hi)) = two_opt(&mut t, i, &nb, &d).or_else(|| two_opt(&mut t, i + 1, &nb, &d)) {
                let (lo, hi) = (lo as isize, hi as isize);
                wake(&t, &mut queue, &mut queued, &[lo - 1, lo, hi, hi + 1]);
                moved = true;
            } else if let Some((k, at)) = or_opt(&mut t, i, &nb, &d) {
                let (k, at) = (k as isize, at as isize);
                wake(&t, &mut queue, &mut queued, &[k - 1, k, k + 1, at - 1, at, at + 1]);
                moved = true;
            }
        }
        // A reversal also turns round the strokes inside the block, which changes the moves open
        // to strokes whose neighbours lie there; a new round over every stroke finds those.
        if (!moved && t.span >= MAX_SPAN) || budget == 0 {
            break;
        }
        // Short moves first: each round allows longer ones, up to MAX_SPAN.
        t.span = (t.span * 4).min(MAX_SPAN);
        queued.fill(true);
        queue.extend(0..n as u32);
    }
    super::arrange(paths, t.order.iter().map(|&e| ((e / 2) as usize, e % 2 == 1)))
}

const EPS: f64 = 1e-12;

/// Change of travel if positions `lo..=hi` were reversed: the moves (b_{lo−1} → a_lo) and
/// (b_hi → a_{hi+1}) become (b_{lo−1} → b_hi) and (a_lo → a_{hi+1}).
fn reversal_gain(t: &Tour, lo: usize, hi: usize, d: &impl Fn(Point, Point) -> f64) -> f64 {
    let before = t.b(lo as isize - 1);
    let (alo, bhi) = (t.a(lo), t.b(hi as isize));
    let mut gain = d(before, alo) - d(before, bhi);
    if hi + 1 < t.order.len() {
        let next = t.a(hi + 1);
        gain += d(bhi, next) - d(alo, next);
    }
    gain
}

/// The first improving 2-opt move that replaces the pen-up move into position `i` (u = b_{i−1} →
/// v = a_i) by a move from u or from v to one of its neighbours, made; returns the reversed range.
/// Both ends of the move and both directions along the tour are tried, so a move is found from
/// either of the pen-up moves it removes (which the work queue relies on).
fn two_opt(
    t: &mut Tour,
    i: usize,
    nb: &[[u32; K]],
    d: &impl Fn(Point, Point) -> f64,
) -> Option<(usize, usize)> {
    let n = t.order.len();
    if i >= n {
        return None;
    }
    let (u, v) = (t.b(i as isize - 1), t.a(i));
    let duv = d(u, v);
    if duv <= EPS {
        return None;
    }
    let ve = t.order[i];
    let ue = (i > 0).then(|| t.order[i - 1] ^ 1);
    for (from, p) in [(ue, u), (Some(ve), v)] {
        let Some(from) = from else { continue };
        for &c in &nb[from as usize] {
            if c == u32::MAX {
                break;
            }
            let pc = t.point(c);
            // The new move from p to c must be shorter than the one it replaces.
            if d(p, pc) >= duv {
                break;
            }
            let (j, c_is_entry) = t.locate(c);
            let range = match (p == u && from != ve, c_is_entry) {
                // u → exit b_j: reverse i..=j (j ≥ i) or j+1..=i−1 (j < i − 1).
                (true, false) if j >= i => (i, j),
                (true, false) if j + 1 < i => (j + 1, i - 1),
                // v ← entry a_j: reverse i..=j−1 (j > i) or j..=i−1 (j < i).
                (false, true) if j > i => (i, j - 1),
                (false, true) if j < i => (j, i - 1),
                _ => continue,
            };
            if range.1 - range.0 > t.span {
                continue;
            }
            if reversal_gain(t, range.0, range.1, d) > EPS {
                t.reverse(range.0, range.1);
                return Some(range);
            }
        }
    }
    None
}

/// The best Or-opt move of the stroke at position `k` next to one of its ends' neighbours, made;
/// returns the stroke's old and new positions.
fn or_opt(
    t: &mut Tour,
    k: usize,
    nb: &[[u32; K]],
    d: &impl Fn(Point, Point) -> f64,
) -> Option<(usize, usize)> {
    let n = t.order.len();
    let s = t.order[k] / 2;
    let (ak, bk) = (t.a(k), t.b(k as isize));
    let prev = t.b(k as isize - 1);
    let next = if k + 1 < n { Some(t.a(k + 1)) } else { None };
    let removed = d(prev, ak) + next.map_or(0.0, |q| d(bk, q)) - next.map_or(0.0, |q| d(prev, q));
    if removed <= EPS {
        return None;
    }
    let mut best: Option<(f64, isize, u32)> = None;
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
            let (m, c_is_entry) = t.locate(c);
            let m = m as isize;
            // Insert so that the stroke touches c with its endpoint e.
            let (after, entry_is_e) = if c_is_entry { (m - 1, false) } else { (m, true) };
            if after == k as isize || after == k as isize - 1 || (after - k as isize).unsigned_abs() > t.span
            {
                continue;
            }
            let left = t.b(after);
            let right = if after + 1 < n as isize { Some(t.a((after + 1) as usize)) } else { None };
            let (entry, exit) = if entry_is_e { (pe, po) } else { (po, pe) };
            let added =
                d(left, entry) + right.map_or(0.0, |q| d(exit, q)) - right.map_or(0.0, |q| d(left, q));
            let gain = removed - added;
            if gain > EPS && best.is_none_or(|b| gain > b.0) {
                best = Some((gain, after, if entry_is_e { e } else { e ^ 1 }));
            }
        }
    }
    let (_, after, entry) = best?;
    t.relocate(k, after, entry);
    Some((k, t.pos[s as usize] as usize))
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
