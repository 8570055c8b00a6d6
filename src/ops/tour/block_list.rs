//! The tour as a two-level list: a sequence of blocks of strokes, each block with a reversal bit.
//!
//! A 2-opt move reverses a stretch of the tour. In a plain array that costs the stretch's length,
//! and the moves that repair a greedy tour are long: two strokes close on the sheet are often far
//! apart in the tour, so the array work grows with the drawing (about 0.07·n entries a stroke on
//! random lines) and the search stops being n log n. Here a reversal splits at most two blocks at its
//! ends, reverses the order of the blocks in between and flips their bits: O(B + n/B) for blocks
//! of about B strokes, O(√n) with B ≈ √n. This is the two-level doubly-linked list of Fredman,
//! Johnson, McGeoch and Ostheimer ("Data structures for traveling salesmen", J. Algorithms 18, 1995),
//! with arrays for the blocks instead of linked nodes, since here every query also wants positions.
//!
//! Each stroke keeps its block, its index in the block's storage, and the side it is entered from
//! when the block is read in storage order; its position and entry follow in O(1), as do its
//! neighbours in the tour. Blocks that get small are merged with a neighbour after each reversal, and
//! the whole list is re-blocked if splits ever leave more than three times the nominal number of
//! blocks, so the bounds above hold amortised.

/// Bit of [`BlockList::slot`] holding the stroke's entry side in its block's storage order.
const SIDE: u32 = 1 << 31;

/// Where a block sits in the tour (kept apart from the strokes it holds: small, and read on every
/// query).
#[derive(Clone, Copy, Debug, Default)]
struct Block {
    /// Position in the tour of the block's first stroke (as the tour reads it).
    start: u32,
    /// Index of this block in [`BlockList::seq`].
    rank: u32,
    /// Number of strokes.
    len: u32,
    /// The tour reads this block's storage backwards.
    rev: bool,
}

/// Where a stroke is stored: its block and its index there, with its entry side (in storage order)
/// in bit 31 of `slot`.
#[derive(Clone, Copy, Debug, Default)]
struct Loc {
    block: u32,
    slot: u32,
}

/// An open tour of strokes `0..n`, each entered from one of its two endpoints (ids `2·stroke +
/// side`), with O(1) position, entry and neighbour queries and O(√n) reversals (see the
/// [module documentation](self)).
#[derive(Clone, Debug)]
pub(crate) struct BlockList {
    /// Per stroke.
    loc: Vec<Loc>,
    /// Per block id.
    blocks: Vec<Block>,
    /// Per block id: stroke ids in storage order.
    items: Vec<Vec<u32>>,
    /// Block ids in tour order.
    seq: Vec<u32>,
    /// Ids of emptied blocks, for reuse.
    free: Vec<u32>,
    /// Nominal block size.
    size: usize,
    /// While recording (see [`BlockList::record`]): the changes made, to undo them.
    journal: Option<Vec<Change>>,
}

/// One recorded change of the tour, as its undoing needs it.
#[derive(Clone, Copy, Debug)]
enum Change {
    /// The stretch from the first stroke to the second was reversed (it now runs from the second to
    /// the first).
    Reverse(u32, u32),
    /// The stroke's entry was changed from this endpoint.
    Entry(u32, u32),
}

impl BlockList {
    /// The tour entering the strokes through the endpoints `entries`, in that order (each stroke
    /// exactly once), with blocks of about `size` strokes.
    pub fn new(entries: &[u32], size: usize) -> Self {
        let n = entries.len();
        let mut list = BlockList {
            loc: vec![Loc::default(); n],
            blocks: Vec::new(),
            items: Vec::new(),
            seq: Vec::new(),
            free: Vec::new(),
            size: size.max(2),
            journal: None,
        };
        list.fill(entries);
        list
    }

    /// Re-blocks the list from `entries` in tour order.
    fn fill(&mut self, entries: &[u32]) {
        self.blocks.clear();
        self.items.clear();
        self.seq.clear();
        self.free.clear();
        for (b, chunk) in entries.chunks(self.size).enumerate() {
            let items: Vec<u32> = chunk.iter().map(|&e| e / 2).collect();
            for (k, &e) in chunk.iter().enumerate() {
                self.loc[(e / 2) as usize] =
                    Loc { block: b as u32, slot: k as u32 | if e % 2 == 1 { SIDE } else { 0 } };
            }
            let len = items.len() as u32;
            self.blocks.push(Block { start: (b * self.size) as u32, rank: b as u32, len, rev: false });
            self.items.push(items);
            self.seq.push(b as u32);
        }
    }

    /// Number of strokes.
    pub fn len(&self) -> usize {
        self.loc.len()
    }

    /// Index of stroke `s` in its block as the tour reads it.
    fn offset(&self, s: u32) -> usize {
        let l = self.loc[s as usize];
        let b = self.blocks[l.block as usize];
        let k = (l.slot & !SIDE) as usize;
        if b.rev {
            b.len as usize - 1 - k
        } else {
            k
        }
    }

    /// Position of stroke `s` in the tour.
    pub fn position(&self, s: u32) -> usize {
        self.locate(2 * s).0
    }

    /// The endpoint the tour enters stroke `s` by.
    pub fn entry(&self, s: u32) -> u32 {
        let l = self.loc[s as usize];
        let rev = self.blocks[l.block as usize].rev;
        2 * s + ((l.slot & SIDE != 0) != rev) as u32
    }

    /// Position of the stroke of endpoint `e`, and whether the tour enters that stroke by `e`.
    pub fn locate(&self, e: u32) -> (usize, bool) {
        let l = self.loc[(e / 2) as usize];
        let b = self.blocks[l.block as usize];
        let k = l.slot & !SIDE;
        let off = if b.rev { b.len - 1 - k } else { k };
        let side = (l.slot & SIDE != 0) != b.rev;
        ((b.start + off) as usize, (e % 2 == 1) == side)
    }

    /// The stroke just after (`forward`) or before `s` in the tour, if any.
    fn neighbour(&self, s: u32, forward: bool) -> Option<u32> {
        let l = self.loc[s as usize];
        let b = self.blocks[l.block as usize];
        let k = (l.slot & !SIDE) as usize;
        // Direction in storage order.
        let up = forward != b.rev;
        if up && k + 1 < b.len as usize {
            return Some(self.items[l.block as usize][k + 1]);
        }
        if !up && k > 0 {
            return Some(self.items[l.block as usize][k - 1]);
        }
        let r = b.rank as usize;
        let other = *if forward { self.seq.get(r + 1)? } else { self.seq.get(r.checked_sub(1)?)? } as usize;
        let (o, items) = (self.blocks[other], &self.items[other]);
        // First (forward) or last (backward) stroke of the neighbouring block as the tour reads it.
        Some(if forward != o.rev { items[0] } else { items[items.len() - 1] })
    }

    /// The stroke after `s` in the tour.
    pub fn next(&self, s: u32) -> Option<u32> {
        self.neighbour(s, true)
    }

    /// The stroke before `s` in the tour.
    pub fn prev(&self, s: u32) -> Option<u32> {
        self.neighbour(s, false)
    }

    /// The stroke at position `i` (binary search over the blocks: O(log n)).
    pub fn stroke_at(&self, i: usize) -> u32 {
        let r = self.seq.partition_point(|&b| self.blocks[b as usize].start as usize <= i) - 1;
        let id = self.seq[r] as usize;
        let (b, items) = (self.blocks[id], &self.items[id]);
        let k = i - b.start as usize;
        if b.rev {
            items[items.len() - 1 - k]
        } else {
            items[k]
        }
    }

    /// The entry endpoints in tour order.
    pub fn entries(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity(self.len());
        for &b in &self.seq {
            let (rev, items) = (self.blocks[b as usize].rev, &self.items[b as usize]);
            let mut push = |s: u32| out.push(2 * s + ((self.loc[s as usize].slot & SIDE != 0) != rev) as u32);
            if rev {
                items.iter().rev().for_each(|&s| push(s));
            } else {
                items.iter().for_each(|&s| push(s));
            }
        }
        out
    }

    /// Makes the tour enter stroke `s` by endpoint `e` (an endpoint of `s`).
    pub fn set_entry(&mut self, s: u32, e: u32) {
        let old = self.entry(s);
        if old != e {
            self.loc[s as usize].slot ^= SIDE;
            if let Some(j) = &mut self.journal {
                j.push(Change::Entry(s, old));
            }
        }
    }

    /// Starts recording the changes made from now on (forgetting any recorded before), so that
    /// [`BlockList::undo`] can take them back.
    pub fn record(&mut self) {
        match &mut self.journal {
            Some(j) => j.clear(),
            None => self.journal = Some(Vec::new()),
        }
    }

    /// Takes back every change recorded since [`BlockList::record`], newest first (a reversal is
    /// undone by reversing the same stretch again, an entry by setting the old one), and goes on
    /// recording from the restored tour.
    pub fn undo(&mut self) {
        let Some(mut j) = self.journal.take() else { return };
        for &c in j.iter().rev() {
            match c {
                Change::Reverse(lo, hi) => self.reverse(hi, lo),
                Change::Entry(s, e) => self.set_entry(s, e),
            }
        }
        j.clear();
        self.journal = Some(j);
    }

    /// Reverses block `bi`'s storage and its reversal bit (the tour reads it the same), O(block).
    fn turn(&mut self, bi: usize) {
        self.blocks[bi].rev = !self.blocks[bi].rev;
        let items = &mut self.items[bi];
        items.reverse();
        for (k, &s) in items.iter().enumerate() {
            let l = &mut self.loc[s as usize];
            l.slot = (l.slot & SIDE ^ SIDE) | k as u32;
        }
    }

    /// Re-ranks the blocks of `seq` from index `from` on.
    fn rerank(&mut self, from: usize) {
        for r in from..self.seq.len() {
            self.blocks[self.seq[r] as usize].rank = r as u32;
        }
    }

    /// A block id for a new block (an emptied one if any), its storage empty.
    fn new_block(&mut self) -> u32 {
        match self.free.pop() {
            Some(id) => id,
            None => {
                self.blocks.push(Block::default());
                self.items.push(Vec::new());
                (self.blocks.len() - 1) as u32
            }
        }
    }

    /// Makes stroke `s` the first of its block, splitting the block if needed. The strokes stored
    /// after the cut move to a new block (the tour's head part if the block is read backwards), so
    /// nothing is reversed in memory.
    fn split_before(&mut self, s: u32) {
        let off = self.offset(s);
        if off == 0 {
            return;
        }
        let bi = self.loc[s as usize].block as usize;
        let b = self.blocks[bi];
        let len = b.len as usize;
        let cut = if b.rev { len - off } else { off };
        let nb = self.new_block();
        let mut tail = std::mem::take(&mut self.items[nb as usize]);
        tail.clear();
        tail.extend_from_slice(&self.items[bi][cut..]);
        self.items[bi].truncate(cut);
        for (k, &t) in tail.iter().enumerate() {
            let l = &mut self.loc[t as usize];
            *l = Loc { block: nb, slot: (l.slot & SIDE) | k as u32 };
        }
        let r = b.rank as usize;
        let moved = tail.len() as u32;
        self.items[nb as usize] = tail;
        if b.rev {
            // The moved strokes are the first `off` of the tour's reading: the new block goes first.
            self.blocks[nb as usize] = Block { start: b.start, rank: r as u32, len: moved, rev: true };
            self.blocks[bi] =
                Block { start: b.start + off as u32, rank: r as u32 + 1, len: cut as u32, rev: true };
            self.seq.insert(r, nb);
        } else {
            self.blocks[nb as usize] =
                Block { start: b.start + off as u32, rank: r as u32 + 1, len: moved, rev: false };
            self.blocks[bi].len = cut as u32;
            self.seq.insert(r + 1, nb);
        }
        self.rerank(r + 1);
    }

    /// Merges the block at rank `r` with the one after it if both fit in one nominal block: the
    /// second's strokes are appended to the first's storage (the first's prepended to the second's
    /// if both are read backwards), a block that reads the other way round being turned first, the
    /// smaller one if that choice exists.
    fn merge_at(&mut self, r: usize) {
        if r + 1 >= self.seq.len() {
            return;
        }
        let (x, y) = (self.seq[r] as usize, self.seq[r + 1] as usize);
        if (self.blocks[x].len + self.blocks[y].len) as usize > self.size {
            return;
        }
        if self.blocks[x].rev != self.blocks[y].rev {
            self.turn(if self.blocks[x].len <= self.blocks[y].len { x } else { y });
        }
        // Both read the same way now. Forwards: y's strokes go after x's; backwards: x's after y's.
        let (keep, gone) = if self.blocks[x].rev { (y, x) } else { (x, y) };
        let mut moved = std::mem::take(&mut self.items[gone]);
        let base = self.items[keep].len();
        for (k, &t) in moved.iter().enumerate() {
            let l = &mut self.loc[t as usize];
            *l = Loc { block: keep as u32, slot: (l.slot & SIDE) | (base + k) as u32 };
        }
        self.items[keep].extend_from_slice(&moved);
        moved.clear();
        self.items[gone] = moved;
        let (start, len) = (self.blocks[x].start, self.blocks[x].len + self.blocks[y].len);
        let kb = &mut self.blocks[keep];
        kb.len = len;
        kb.start = start;
        kb.rank = r as u32;
        self.seq[r] = keep as u32;
        self.seq.remove(r + 1);
        self.free.push(gone as u32);
        self.rerank(r + 1);
    }

    /// Reverses the stretch of the tour from stroke `lo` to stroke `hi` (`lo` not after `hi`):
    /// their order and each one's direction.
    pub fn reverse(&mut self, lo: u32, hi: u32) {
        if let Some(j) = &mut self.journal {
            j.push(Change::Reverse(lo, hi));
        }
        let plo = self.position(lo);
        debug_assert!(plo <= self.position(hi));
        let (llo, lhi) = (self.loc[lo as usize], self.loc[hi as usize]);
        if llo.block == lhi.block {
            // Within one block: reverse that part of its storage in place.
            let (a, b) = (llo.slot & !SIDE, lhi.slot & !SIDE);
            let (a, b) = (a.min(b) as usize, a.max(b) as usize);
            let items = &mut self.items[llo.block as usize];
            items[a..=b].reverse();
            for (k, &s) in items.iter().enumerate().take(b + 1).skip(a) {
                let l = &mut self.loc[s as usize];
                l.slot = (l.slot & SIDE ^ SIDE) | k as u32;
            }
            return;
        }
        let after = self.next(hi);
        self.split_before(lo);
        if let Some(a) = after {
            self.split_before(a);
        }
        let r1 = self.blocks[self.loc[lo as usize].block as usize].rank as usize;
        let r2 = self.blocks[self.loc[hi as usize].block as usize].rank as usize;
        self.seq[r1..=r2].reverse();
        let mut start = plo as u32;
        for r in r1..=r2 {
            let b = &mut self.blocks[self.seq[r] as usize];
            b.rev = !b.rev;
            b.rank = r as u32;
            b.start = start;
            start += b.len;
        }
        // Merge small blocks at the two seams (the right one first, so r1 stays valid).
        self.merge_at(r2);
        self.merge_at(r1.saturating_sub(1));
        if self.seq.len() > 3 * self.len().div_ceil(self.size) + 2 {
            let entries = self.entries();
            self.fill(&entries);
        }
    }

    /// Moves the stretch of strokes from `lo` to `hi` (`lo` not after `hi`) to just after stroke
    /// `after` (`None`: to the front; not inside the stretch), turned round (order and directions)
    /// if `turned`: an Or-opt move of a segment, by three reversals at most.
    pub fn move_segment(&mut self, lo: u32, hi: u32, after: Option<u32>, turned: bool) {
        let (plo, phi) = (self.position(lo), self.position(hi));
        debug_assert!(plo <= phi);
        match after {
            Some(a) if self.position(a) > phi => {
                // lo‥hi f‥a → (a‥f)(hi‥lo) → f‥a hi‥lo.
                let Some(f) = self.next(hi) else { return };
                self.reverse(lo, a);
                self.reverse(a, f);
            }
            _ => {
                // g‥p lo‥hi → (hi‥lo)(p‥g) → hi‥lo g‥p.
                let g = match after {
                    Some(a) => self.next(a),
                    None => Some(self.stroke_at(0)),
                };
                let Some(g) = g.filter(|&g| g != lo) else {
                    if turned {
                        self.reverse(lo, hi);
                    }
                    return;
                };
                let Some(p) = self.prev(lo) else { return };
                self.reverse(g, hi);
                self.reverse(p, g);
            }
        }
        // The stretch now runs hi‥lo.
        if !turned {
            self.reverse(hi, lo);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Checks every query against a plain array of entry endpoints.
    fn agrees(list: &BlockList, model: &[u32]) {
        assert_eq!(list.entries(), model);
        for (i, &e) in model.iter().enumerate() {
            let s = e / 2;
            assert_eq!(list.position(s), i);
            assert_eq!(list.entry(s), e);
            assert_eq!(list.locate(e), (i, true));
            assert_eq!(list.locate(e ^ 1), (i, false));
            assert_eq!(list.stroke_at(i), s);
            assert_eq!(list.next(s), model.get(i + 1).map(|e| e / 2));
            assert_eq!(list.prev(s), i.checked_sub(1).map(|j| model[j] / 2));
        }
    }

    proptest! {
        /// Random reversals and moves of one stroke on small blocks (so splits, merges and
        /// re-blocking all happen), then recorded moves of segments, give the same tour as the same
        /// moves on an array; undoing the recorded moves gives back the tour before them.
        #[test]
        fn moves_match_an_array(
            n in 2usize..60,
            size in 2usize..9,
            moves in prop::collection::vec((any::<u32>(), any::<u32>(), any::<bool>(), any::<bool>()), 1..80),
            segments in prop::collection::vec((any::<u32>(), 0usize..4, any::<u32>(), any::<bool>()), 0..20),
        ) {
            let mut model: Vec<u32> = (0..n as u32).map(|s| 2 * s).collect();
            let mut list = BlockList::new(&model, size);
            for (x, y, relocate, side) in moves {
                let (i, j) = (x as usize % n, y as usize % n);
                if relocate {
                    // Move the stroke at i to after the stroke at j (or to the front if i == j).
                    let s = model[i] / 2;
                    let after = (i != j).then(|| model[j] / 2);
                    let entry = if side { model[i] ^ 1 } else { model[i] };
                    list.move_segment(s, s, after, side);
                    model.remove(i);
                    let at = match after {
                        Some(a) => model.iter().position(|&e| e / 2 == a).unwrap() + 1,
                        None => 0,
                    };
                    model.insert(at, entry);
                } else {
                    let (lo, hi) = (i.min(j), i.max(j));
                    list.reverse(model[lo] / 2, model[hi] / 2);
                    model[lo..=hi].reverse();
                    for e in &mut model[lo..=hi] {
                        *e ^= 1;
                    }
                }
                agrees(&list, &model);
            }
            // Segment moves, recorded, then all undone.
            let saved = model.clone();
            list.record();
            for (x, len, y, turned) in segments {
                let i = x as usize % n;
                let j = (i + len).min(n - 1);
                let seg: Vec<u32> = model[i..=j].to_vec();
                let rest: Vec<u32> = model[..i].iter().chain(&model[j + 1..]).copied().collect();
                let at = y as usize % (rest.len() + 1);
                let after = at.checked_sub(1).map(|k| rest[k] / 2);
                list.move_segment(model[i] / 2, model[j] / 2, after, turned);
                let mut seg = seg;
                if turned {
                    seg.reverse();
                    for e in &mut seg {
                        *e ^= 1;
                    }
                }
                model = rest[..at].iter().chain(&seg).chain(&rest[at..]).copied().collect();
                agrees(&list, &model);
            }
            list.undo();
            agrees(&list, &saved);
        }
    }
}
