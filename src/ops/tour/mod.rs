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
//! repeat. The first round allows moves spanning at most 1,000 strokes, each next one four times
//! more, until any span is allowed: the cheap local repairs come first, so fewer long moves are
//! needed. The search stops when a round at full span finds no move (no improving move of these
//! kinds is left), shortens the travel by less than [`CONVERGED`] of itself, or after `passes × n`
//! examinations.
//!
//! Cost: an examination is O(K) and a move of any span O(√n), the tour being a two-level list
//! (`block_list`: blocks of about √n strokes with a reversal bit each; a plain array makes a move
//! cost its span, and the moves that repair a greedy tour span a fair part of it). On random lines
//! the rounds needed grow slowly with the drawing when every round is run to the end (13, 15, 18,
//! 19 and 19 examinations a stroke at 10k, 30k, 100k, 300k and 1M strokes), and the stop rule holds
//! them at 7, 9, 9, 9 and 10 for 0.1 % more travel, so the search grows about as n√n in moves and n
//! in examinations, close to n log n at these sizes.
//! Every move strictly shortens the travel, so the result is never worse than the greedy start.

mod block_list;

use crate::geom::{spatial_order, Point, PointGrid, Polyline};
use block_list::BlockList;
use rayon::prelude::*;
use std::collections::VecDeque;

/// Neighbours considered per endpoint.
const K: usize = 16;

struct Tour {
    /// Every endpoint by id `2·stroke + side` (0 the stroke's own start, 1 its end).
    points: Vec<Point>,
    /// The order of the strokes and the endpoint each is entered by.
    list: BlockList,
    home: Point,
    /// Longest move allowed this round, in strokes.
    span: usize,
}

impl Tour {
    fn point(&self, e: u32) -> Point {
        self.points[e as usize]
    }
    /// Where the tour enters stroke `s`.
    fn entry_point(&self, s: u32) -> Point {
        self.point(self.list.entry(s))
    }
    /// Where the tour leaves stroke `s`.
    fn exit_point(&self, s: u32) -> Point {
        self.point(self.list.entry(s) ^ 1)
    }
    /// Where the pen is before it moves to `s` (the previous stroke's exit, or home).
    fn before(&self, s: u32) -> Point {
        self.list.prev(s).map_or(self.home, |p| self.exit_point(p))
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
    let d = |p: Point, q: Point| cost(p.distance(q));
    let mut travel: f64 = ends.iter().scan(home, |at, e| Some(d(std::mem::replace(at, e[1]), e[0]))).sum();
    // Strokes are renumbered along a Hilbert curve through their first points, and every round
    // examines them in that order: the strokes examined one after another, their neighbours and
    // the neighbours' data then lie close together in memory (1M strokes: 0.3 s a round instead of
    // 0.6 s in tour order).
    let by_place = spatial_order(&ends.iter().map(|e| e[0]).collect::<Vec<_>>());
    let mut id_of = vec![0u32; n];
    for (new, &old) in by_place.iter().enumerate() {
        id_of[old as usize] = new as u32;
    }
    let placed: Vec<[Point; 2]> = by_place.iter().map(|&o| ends[o as usize]).collect();
    let nb = neighbours(&placed);
    let entries: Vec<u32> = id_of.iter().map(|&s| 2 * s).collect();
    let mut t = Tour {
        points: placed.iter().flatten().copied().collect(),
        list: BlockList::new(&entries, block_size(n)),
        home,
        span: 1000,
    };
    let mut queue: VecDeque<u32> = (0..n as u32).collect();
    let mut queued = vec![true; n];
    let mut budget = passes.saturating_mul(n);
    // Queues the given strokes (those next to a changed pen-up move).
    let wake = |queue: &mut VecDeque<u32>, queued: &mut [bool], strokes: &[Option<u32>]| {
        for &s in strokes.iter().flatten() {
            if !queued[s as usize] {
                queued[s as usize] = true;
                queue.push_back(s);
            }
        }
    };
    loop {
        let mut moved = false;
        let mut round_gain = 0.0;
        while let Some(s) = queue.pop_front() {
            queued[s as usize] = false;
            if budget == 0 {
                break;
            }
            budget -= 1;
            // 2-opt on the pen-up moves into and out of this stroke, else move it (Or-opt).
            let found = two_opt(&mut t, s, &nb, &d)
                .or_else(|| t.list.next(s).and_then(|q| two_opt(&mut t, q, &nb, &d)))
                .or_else(|| or_opt(&mut t, s, &nb, &d));
            if let Some((touched, gain)) = found {
                wake(&mut queue, &mut queued, &touched);
                moved = true;
                round_gain += gain;
            }
        }
        let converged = t.span >= n && round_gain < CONVERGED * travel;
        travel -= round_gain;
        if (!moved && t.span >= n) || budget == 0 || converged {
            break;
        }
        // A reversal also turns round the strokes inside the block, which changes the moves open
        // to strokes whose neighbours lie there; a new round over every stroke finds those. Short
        // moves first: each round allows longer ones.
        t.span = t.span.saturating_mul(4).min(n);
        queued.fill(true);
        queue.extend(0..n as u32);
    }
    super::arrange(paths, t.list.entries().iter().map(|&e| (by_place[(e / 2) as usize] as usize, e % 2 == 1)))
}

/// A round at full span that shortens the travel by less than this fraction ends the search: on
/// random lines the rounds after that gain under 0.1 % together, for as much work again (1M
/// strokes: 117,949 mm after 10 examinations a stroke, 117,847 mm after 19, when no move is left).
pub const CONVERGED: f64 = 1e-3;

/// Block size of the tour's [`BlockList`]: about √n, which balances the two costs of a reversal (the
/// blocks split at its ends and the blocks reordered in between).
fn block_size(n: usize) -> usize {
    ((n as f64).sqrt() as usize).max(16)
}

const EPS: f64 = 1e-12;

/// The endpoints of a neighbour list (nearest first) whose move from `p` costs less than `bound`.
fn closer_than<'a, D: Fn(Point, Point) -> f64>(
    points: &'a [Point],
    row: &'a [u32; K],
    p: Point,
    bound: f64,
    d: &'a D,
) -> impl Iterator<Item = u32> + 'a {
    row.iter().copied().take_while(move |&c| c != u32::MAX && d(p, points[c as usize]) < bound)
}

/// Change of travel if the strokes from `lo` to `hi` were reversed: the moves (b_{lo−1} → a_lo) and
/// (b_hi → a_{hi+1}) become (b_{lo−1} → b_hi) and (a_lo → a_{hi+1}).
fn reversal_gain(t: &Tour, lo: u32, hi: u32, d: &impl Fn(Point, Point) -> f64) -> f64 {
    let before = t.before(lo);
    let (alo, bhi) = (t.entry_point(lo), t.exit_point(hi));
    let mut gain = d(before, alo) - d(before, bhi);
    if let Some(next) = t.list.next(hi) {
        let next = t.entry_point(next);
        gain += d(bhi, next) - d(alo, next);
    }
    gain
}

/// Strokes whose pen-up moves a move changed (to examine again).
type Touched = ([Option<u32>; 6], f64);

/// The first improving 2-opt move that replaces the pen-up move into stroke `q` (u = b_{i−1} → v =
/// a_i) by a move from u or from v to one of its neighbours, made. Both ends of the move and both
/// directions along the tour are tried, so a move is found from either of the pen-up moves it removes
/// (which the work queue relies on).
fn two_opt(t: &mut Tour, q: u32, nb: &[[u32; K]], d: &impl Fn(Point, Point) -> f64) -> Option<Touched> {
    let ps = t.list.prev(q);
    let u = ps.map_or(t.home, |p| t.exit_point(p));
    let ve = t.list.entry(q);
    let v = t.point(ve);
    let duv = d(u, v);
    if duv <= EPS {
        return None;
    }
    let i = t.list.position(q);
    let ue = ps.map(|p| t.list.entry(p) ^ 1);
    for (from, p, from_u) in [(ue, u, true), (Some(ve), v, false)] {
        let Some(from) = from else { continue };
        // The new move from p to c must be shorter than the one it replaces.
        for c in closer_than(&t.points, &nb[from as usize], p, duv, d) {
            let (j, c_is_entry) = t.list.locate(c);
            let cs = c / 2;
            // The block to reverse, as positions and as its first and last strokes.
            let (range, ends) = match (from_u, c_is_entry) {
                // u → exit b_j: reverse i..=j (j ≥ i) or j+1..=i−1 (j < i − 1).
                (true, false) if j >= i => ((i, j), (Some(q), Some(cs))),
                (true, false) if j + 1 < i => ((j + 1, i - 1), (t.list.next(cs), ps)),
                // v ← entry a_j: reverse i..=j−1 (j > i) or j..=i−1 (j < i).
                (false, true) if j > i => ((i, j - 1), (Some(q), t.list.prev(cs))),
                (false, true) if j < i => ((j, i - 1), (Some(cs), ps)),
                _ => continue,
            };
            let (Some(lo), Some(hi)) = ends else { continue };
            if range.1 - range.0 > t.span {
                continue;
            }
            let gain = reversal_gain(t, lo, hi, d);
            if gain > EPS {
                let touched = [t.list.prev(lo), Some(hi), Some(lo), t.list.next(hi), None, None];
                t.list.reverse(lo, hi);
                return Some((touched, gain));
            }
        }
    }
    None
}

/// The best Or-opt move of stroke `s` next to one of its ends' neighbours, made.
fn or_opt(t: &mut Tour, s: u32, nb: &[[u32; K]], d: &impl Fn(Point, Point) -> f64) -> Option<Touched> {
    let k = t.list.position(s) as isize;
    let (ps, ns) = (t.list.prev(s), t.list.next(s));
    let prev = ps.map_or(t.home, |p| t.exit_point(p));
    let next = ns.map(|q| t.entry_point(q));
    let removed = d(prev, t.entry_point(s)) + next.map_or(0.0, |q| d(t.exit_point(s), q))
        - next.map_or(0.0, |q| d(prev, q));
    if removed <= EPS {
        return None;
    }
    // (gain, stroke to insert after, the stroke after that, entry endpoint)
    let mut best: Option<(f64, Option<u32>, Option<u32>, u32)> = None;
    for side in 0..2u32 {
        let e = 2 * s + side;
        let pe = t.point(e);
        // The stroke's other end.
        let po = t.point(e ^ 1);
        for c in closer_than(&t.points, &nb[e as usize], pe, removed, d) {
            let (m, c_is_entry) = t.list.locate(c);
            let cs = c / 2;
            // Insert so that the stroke touches c with its endpoint e: before c's stroke if c is
            // its entry, else after it.
            let (at, after, right) = if c_is_entry {
                (m as isize - 1, t.list.prev(cs), Some(cs))
            } else {
                (m as isize, Some(cs), t.list.next(cs))
            };
            if at == k || at == k - 1 || (at - k).unsigned_abs() > t.span {
                continue;
            }
            let left = after.map_or(t.home, |a| t.exit_point(a));
            let right_point = right.map(|r| t.entry_point(r));
            let (entry, exit) = if c_is_entry { (po, pe) } else { (pe, po) };
            let added = d(left, entry) + right_point.map_or(0.0, |q| d(exit, q))
                - right_point.map_or(0.0, |q| d(left, q));
            let gain = removed - added;
            if gain > EPS && best.is_none_or(|b| gain > b.0) {
                best = Some((gain, after, right, if c_is_entry { e ^ 1 } else { e }));
            }
        }
    }
    let (gain, after, right, entry) = best?;
    let touched = match after {
        Some(a) if t.list.position(a) as isize > k => {
            [ps, ns, ns.and_then(|q| t.list.next(q)), after, Some(s), right]
        }
        _ => [ps.and_then(|p| t.list.prev(p)), ps, ns, after, Some(s), right],
    };
    t.list.relocate(s, after, entry);
    Some((touched, gain))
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
