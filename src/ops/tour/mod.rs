//! Improving a stroke order: 2-opt and Or-opt moves on the pen-up tour, driven by neighbour lists
//! and a work queue, then an iterated local search.
//!
//! The strokes are an open tour starting at the pen's home: stroke `k` is entered at `a_k` and left at
//! `b_k`, and the pen-up travel is `Σ |b_{k−1} a_k|`. As a travelling-salesman tour each stroke is a
//! forced edge between its two ends, and reversing it is free, so every move below chooses the
//! strokes' directions as it goes. A *2-opt* move reverses a block of strokes (their order and each
//! one's direction); only its two boundary moves change. An *Or-opt* move takes a segment of one to
//! three consecutive strokes out and puts it back, either way round, between two others (the
//! "or-3opt" segment insertion, a 3-opt move). Candidate moves come from each endpoint's nearest
//! endpoints (a [`PointGrid`] finds them, in parallel).
//!
//! After the local search stops, the *kicks* of [`improve_with`]'s effort (iterated local search:
//! a local double bridge, repair, keep only if shorter, else undo) escape the local optimum: on the
//! corpus the default effort leaves at most 3.4 % more travel than the best tours found here by
//! long runs, the local search alone 6–19 % (BENCHMARKS.md). Up to [`EXACT_MAX`] strokes the order
//! is exact instead.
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
//! in examinations, close to n log n at these sizes. The kicks are O(√n) each (their moves on the
//! two-level list) and count at most [`KICKED_STROKES`] strokes, so they add O(√n) per stroke up
//! to 10,000 strokes and a fixed number of kicks past that.
//! Every move strictly shortens the travel and a kick is kept only if the travel is then shorter, so
//! the result is never worse than the greedy start.

mod block_list;
mod bound;

/// Improvement budget by default, in examinations per stroke (the search stops earlier once no move
/// improves).
pub const DEFAULT_PASSES: usize = 30;

pub use bound::{lower_bound, tsplib};

use crate::geom::{spatial_order, Point, PointGrid, Polyline};
use crate::rng::Rng;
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
    /// The whole travel (for checks).
    #[cfg(debug_assertions)]
    fn total(&self, d: &impl Fn(Point, Point) -> f64) -> f64 {
        let mut at = self.home;
        let mut sum = 0.0;
        for e in self.list.entries() {
            sum += d(at, self.point(e));
            at = self.point(e ^ 1);
        }
        sum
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

/// How hard [`improve_with`] works.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Search {
    /// Budget of the local search, in examinations per stroke (0: keep the start order).
    pub passes: usize,
    /// Kicks of the iterated local search, per 100 strokes (0: local search only), counting at
    /// least [`KICKED_STROKES_MIN`] and at most [`KICKED_STROKES`] strokes.
    pub effort: usize,
    /// Seed of the kicks' random choices (the same seed gives the same tour).
    pub seed: u64,
}

/// Kicks per 100 strokes by default: the iterated local search's first kicks gain the most, and
/// this many keep 10,000 strokes well under a second.
pub const DEFAULT_EFFORT: usize = 100;

impl Default for Search {
    fn default() -> Self {
        Search { passes: DEFAULT_PASSES, effort: DEFAULT_EFFORT, seed: 1 }
    }
}

/// Improves the order of `paths` (given in tour order, already oriented) from `home`, minimising
/// pen-up distance, with a budget of `passes × n` stroke examinations and the default effort (see
/// the [module documentation](self)). Returns the improved, re-oriented strokes.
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
    improve_with(paths, home, &Search { passes, ..Search::default() }, cost)
}

/// The improvement of [`improve_by`] with every setting given: up to [`EXACT_MAX`] strokes the
/// order is exact (dynamic programming over the subsets of strokes drawn, each either way round);
/// above that, the local search of the [module documentation](self) and then, if `search.effort`
/// is not 0, the iterated local search of `kick`. Every move made strictly shortens the travel
/// (a kick is kept only if, with the repairs after it, the travel is shorter), so the result is
/// never worse than the order given; the same input and seed give the same result.
pub fn improve_with(
    paths: Vec<Polyline>,
    home: Point,
    search: &Search,
    cost: impl Fn(f64) -> f64,
) -> Vec<Polyline> {
    let n = paths.len();
    if n == 0 || search.passes == 0 || paths.iter().any(|p| p.points.is_empty()) {
        return paths;
    }
    let ends: Vec<[Point; 2]> = paths.iter().map(|p| [p.points[0], p.points[p.points.len() - 1]]).collect();
    let d = |p: Point, q: Point| cost(p.distance(q));
    if n <= EXACT_MAX {
        let order = exact(&ends, home, &d);
        return super::arrange(paths, order);
    }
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
    let mut w = Work { queue: (0..n as u32).collect(), queued: vec![true; n] };
    let mut budget = search.passes.saturating_mul(n);
    loop {
        let (moved, round_gain) = w.run(&mut t, &nb, &d, &mut budget);
        let converged = t.span >= n && round_gain < CONVERGED * travel;
        travel -= round_gain;
        if (!moved && t.span >= n) || budget == 0 || converged {
            break;
        }
        // A reversal also turns round the strokes inside the block, which changes the moves open
        // to strokes whose neighbours lie there; a new round over every stroke finds those. Short
        // moves first: each round allows longer ones.
        t.span = t.span.saturating_mul(4).min(n);
        w.queued.fill(true);
        w.queue.extend(0..n as u32);
    }
    w.queue.clear();
    w.queued.fill(false);
    t.span = n;
    let counted = n.clamp(KICKED_STROKES_MIN, KICKED_STROKES);
    let kicks = (counted as u128 * search.effort as u128 / 100).min(usize::MAX as u128) as usize;
    kick(&mut t, &nb, &d, &mut w, kicks, &mut Rng(search.seed));
    super::arrange(paths, t.list.entries().iter().map(|&e| (by_place[(e / 2) as usize] as usize, e % 2 == 1)))
}

/// Up to this many strokes [`improve_with`] finds the best order exactly: 2ⁿ·2n states of n·2
/// steps each, 2.4 million steps at 12.
pub const EXACT_MAX: usize = 12;

/// The order (stroke, reversed) of least travel from `home` through strokes with these ends, by
/// dynamic programming: the least cost of drawing a set of strokes and leaving by a given endpoint
/// is the least, over the last stroke's entry, of the set without it plus the move in. Exact, as
/// every order and direction is a path through these states. `ends.len()` ≤ [`EXACT_MAX`].
fn exact(ends: &[[Point; 2]], home: Point, d: &impl Fn(Point, Point) -> f64) -> Vec<(usize, bool)> {
    let n = ends.len();
    let full = 1usize << n;
    let m = 2 * n;
    // cost[set · m + e]: least travel drawing `set`, the pen left at endpoint e (stroke e / 2's
    // end e % 2; stroke drawn reversed if it left by its start).
    let mut cost = vec![f64::INFINITY; full * m];
    let mut from = vec![u8::MAX; full * m];
    for s in 0..n {
        for side in 0..2 {
            cost[(1 << s) * m + 2 * s + 1 - side] = d(home, ends[s][side]);
        }
    }
    for set in 1..full {
        for e in 0..m {
            let c = cost[set * m + e];
            if !c.is_finite() {
                continue;
            }
            let at = ends[e / 2][e % 2];
            for t in (0..n).filter(|&t| set & (1 << t) == 0) {
                for (side, &p) in ends[t].iter().enumerate() {
                    let (next, x) = ((set | 1 << t) * m + 2 * t + 1 - side, c + d(at, p));
                    if x < cost[next] {
                        cost[next] = x;
                        from[next] = e as u8;
                    }
                }
            }
        }
    }
    let last = full - 1;
    let mut e = (0..m).min_by(|&a, &b| cost[last * m + a].total_cmp(&cost[last * m + b])).unwrap_or(0);
    let mut set = last;
    let mut order = Vec::with_capacity(n);
    while set != 0 {
        order.push((e / 2, e % 2 == 0));
        let p = from[set * m + e];
        set &= !(1 << (e / 2));
        e = p as usize;
    }
    order.reverse();
    order
}

/// The work queue of the local search (strokes to examine, with their don't-look bits cleared).
struct Work {
    queue: VecDeque<u32>,
    queued: Vec<bool>,
}

impl Work {
    /// Queues the given strokes (those next to a changed pen-up move).
    fn wake(&mut self, strokes: &[Option<u32>]) {
        for &s in strokes.iter().flatten() {
            if !self.queued[s as usize] {
                self.queued[s as usize] = true;
                self.queue.push_back(s);
            }
        }
    }

    /// Examines queued strokes until the queue is empty or the budget spent: 2-opt on the pen-up
    /// moves into and out of the stroke, else the best Or-opt move of a segment of one to three
    /// strokes at it. Returns whether a move was made and the travel gained.
    fn run(
        &mut self,
        t: &mut Tour,
        nb: &[[u32; K]],
        d: &impl Fn(Point, Point) -> f64,
        budget: &mut usize,
    ) -> (bool, f64) {
        let (mut moved, mut gain) = (false, 0.0);
        while let Some(s) = self.queue.pop_front() {
            self.queued[s as usize] = false;
            if *budget == 0 {
                break;
            }
            *budget -= 1;
            // Debug builds check every move's gain against the travel measured afresh (on tours
            // small enough to measure at every move; larger ones are not checked).
            #[cfg(debug_assertions)]
            let before = (t.list.len() <= 2000).then(|| t.total(d));
            let found = two_opt(t, s, nb, d)
                .or_else(|| t.list.next(s).and_then(|q| two_opt(t, q, nb, d)))
                .or_else(|| or_opt(t, s, nb, d));
            if let Some((touched, g)) = found {
                #[cfg(debug_assertions)]
                if let Some(before) = before {
                    debug_assert!(
                        (before - t.total(d) - g).abs() < 1e-6 * before.max(1.0),
                        "gain {g} vs {}",
                        before - t.total(d)
                    );
                }
                self.wake(&touched);
                // The stroke itself may have more to give.
                self.wake(&[Some(s)]);
                moved = true;
                gain += g;
            }
        }
        (moved, gain)
    }
}

/// Strokes that count for the number of kicks: past this many, a kick's moves cost O(√n) each on
/// the two-level list (and miss the cache more), so the kicks stop growing with the drawing to
/// keep the whole search near n log n; on such drawings the effort buys less.
pub const KICKED_STROKES: usize = 10_000;

/// Strokes that count at least for the number of kicks: a small drawing's kicks are cheap (about
/// 15 µs each), and a few hundred strokes need a few thousand of them to settle.
pub const KICKED_STROKES_MIN: usize = 2_000;

/// Longest segment a kick moves, in strokes.
const KICK_SEGMENT: usize = 16;

/// Iterated local search (Lourenço, Martin and Stützle's scheme, as in LKH and the 2-opt + Or-opt
/// heuristics that use it): `kicks` times, swap two adjacent stretches of the tour of 1 to
/// [`KICK_SEGMENT`] strokes each at a random place (a local double bridge, which no 2-opt move and
/// no Or-opt move of up to three strokes takes back in one step), repair with the local search
/// from the strokes next to the changed moves, and keep the result only if the travel is now
/// strictly shorter; otherwise every change since the kick is undone from the tour's journal. The
/// travel therefore never grows.
fn kick(
    t: &mut Tour,
    nb: &[[u32; K]],
    d: &impl Fn(Point, Point) -> f64,
    w: &mut Work,
    kicks: usize,
    rng: &mut Rng,
) {
    let n = t.list.len();
    if n < 4 {
        return;
    }
    let below = |rng: &mut Rng, k: usize| ((rng.next_f64() * k as f64) as usize).min(k - 1);
    for _ in 0..kicks {
        let p = below(rng, n);
        let (l1, l2) = (1 + below(rng, KICK_SEGMENT), 1 + below(rng, KICK_SEGMENT));
        if p + l1 + l2 > n {
            continue;
        }
        let (b_lo, b_hi, c_hi) =
            (t.list.stroke_at(p), t.list.stroke_at(p + l1 - 1), t.list.stroke_at(p + l1 + l2 - 1));
        let Some(c_lo) = t.list.next(b_hi) else { continue };
        let before = t.before(b_lo);
        let after = t.list.next(c_hi);
        let after_point = after.map(|a| t.entry_point(a));
        let (eb, xb, ec, xc) =
            (t.entry_point(b_lo), t.exit_point(b_hi), t.entry_point(c_lo), t.exit_point(c_hi));
        let old = d(before, eb) + d(xb, ec) + after_point.map_or(0.0, |a| d(xc, a));
        let new = d(before, ec) + d(xc, eb) + after_point.map_or(0.0, |a| d(xb, a));
        t.list.record();
        t.list.move_segment(b_lo, b_hi, Some(c_hi), false);
        w.wake(&[t.list.prev(c_lo), Some(c_lo), Some(c_hi), Some(b_lo), Some(b_hi), after]);
        let mut unlimited = usize::MAX;
        let (_, gain) = w.run(t, nb, d, &mut unlimited);
        if gain - (new - old) <= EPS {
            t.list.undo();
        }
    }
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

/// Longest segment an Or-opt move takes, in strokes.
const OR_SEGMENT: usize = 3;

/// The best Or-opt move of a segment of one to [`OR_SEGMENT`] strokes that starts or ends at stroke
/// `s`, put between two strokes either way round (so each stroke's direction is chosen in the
/// move) next to one of the segment's ends' neighbours, made.
fn or_opt(t: &mut Tour, s: u32, nb: &[[u32; K]], d: &impl Fn(Point, Point) -> f64) -> Option<Touched> {
    // (gain, lo, hi, after, turned)
    let mut best: Option<(f64, u32, u32, Option<u32>, bool)> = None;
    segment_move(t, s, s, 1, nb, d, &mut best);
    let (mut fwd, mut back) = (Some(s), Some(s));
    for len in 2..=OR_SEGMENT {
        // The segments of `len` strokes starting at s and ending at s.
        fwd = fwd.and_then(|x| t.list.next(x));
        back = back.and_then(|x| t.list.prev(x));
        if let Some(h) = fwd {
            segment_move(t, s, h, len, nb, d, &mut best);
        }
        if let Some(l) = back {
            segment_move(t, l, s, len, nb, d, &mut best);
        }
    }
    let (gain, lo, hi, after, turned) = best?;
    let right = match after {
        Some(a) => t.list.next(a),
        None => Some(t.list.stroke_at(0)),
    };
    let touched = [t.list.prev(lo), t.list.next(hi), after, right, Some(lo), Some(hi)];
    t.list.move_segment(lo, hi, after, turned);
    Some((touched, gain))
}

/// Updates `best` with the best Or-opt move of the segment from stroke `lo` to stroke `hi` (`len`
/// strokes, `lo` first), if it gains more.
fn segment_move(
    t: &Tour,
    lo: u32,
    hi: u32,
    len: usize,
    nb: &[[u32; K]],
    d: &impl Fn(Point, Point) -> f64,
    best: &mut Option<(f64, u32, u32, Option<u32>, bool)>,
) {
    let k = t.list.position(lo) as isize;
    let last = k + len as isize - 1;
    let prev = t.before(lo);
    let next = t.list.next(hi).map(|q| t.entry_point(q));
    let (first_e, last_e) = (t.list.entry(lo), t.list.entry(hi) ^ 1);
    let (pa, pb) = (t.point(first_e), t.point(last_e));
    let removed = d(prev, pa) + next.map_or(0.0, |q| d(pb, q)) - next.map_or(0.0, |q| d(prev, q));
    if removed <= EPS {
        return;
    }
    for e in [first_e, last_e] {
        let pe = t.point(e);
        for c in closer_than(&t.points, &nb[e as usize], pe, removed, d) {
            let (m, c_is_entry) = t.list.locate(c);
            let cs = c / 2;
            let at = if c_is_entry { m as isize - 1 } else { m as isize };
            if (k - 1..=last).contains(&at) || (m as isize >= k && m as isize <= last) {
                continue;
            }
            if (at - k).unsigned_abs() > t.span {
                continue;
            }
            let (after, right) =
                if c_is_entry { (t.list.prev(cs), Some(cs)) } else { (Some(cs), t.list.next(cs)) };
            let left = after.map_or(t.home, |a| t.exit_point(a));
            let right_point = right.map(|r| t.entry_point(r));
            let base = right_point.map_or(0.0, |q| d(left, q));
            for turned in [false, true] {
                let (entry, exit) = if turned { (pb, pa) } else { (pa, pb) };
                let added = d(left, entry) + right_point.map_or(0.0, |q| d(exit, q)) - base;
                let gain = removed - added;
                if gain > EPS && best.is_none_or(|b| gain > b.0) {
                    *best = Some((gain, lo, hi, after, turned));
                }
            }
        }
    }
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
