//! Toolpath operations on drawings: clipping, ordering, statistics and the plot-time model.
//! Every operation is a plain function on [`crate::geom::Drawing`]s; none knows about file formats.

pub mod clip;
pub mod dash;
pub mod dedupe;
pub mod dimension;
pub mod eta;
pub mod fold;
pub mod hatch;
pub mod layout;
pub mod merge;
pub mod multipass;
pub mod occlude;
pub mod region;
pub mod reloop;
pub mod simplify;
pub mod sort;
pub mod stats;
pub mod tour;

pub use sort::sort_drawing;
pub use stats::{plot_time, Stats};

use crate::geom::{Drawing, Point, Polyline};

/// `paths` rearranged: the `(index, reversed)` pairs in `order` name each stroke once (a repeated
/// index is skipped), in their new order and direction.
pub(crate) fn arrange(paths: Vec<Polyline>, order: impl IntoIterator<Item = (usize, bool)>) -> Vec<Polyline> {
    let mut slots: Vec<Option<Polyline>> = paths.into_iter().map(Some).collect();
    order
        .into_iter()
        .filter_map(|(i, rev)| {
            let mut p = slots.get_mut(i)?.take()?;
            if rev {
                p.reverse();
            }
            Some(p)
        })
        .collect()
}

/// Which toolpath operations `optimize` runs (all on by default).
#[derive(Clone, Debug, PartialEq)]
pub struct Optimize {
    /// Join strokes whose ends are within `merge_tolerance` mm.
    pub merge: bool,
    /// Largest gap `merge` closes, mm (drawn as a pen-down connector, so keep it within the
    /// flattening tolerance).
    pub merge_tolerance: f64,
    /// Reorder strokes (greedy, then 2-opt/Or-opt).
    pub sort: bool,
    /// Improvement passes for `sort`.
    pub passes: usize,
    /// Kicks of the sort's iterated local search, per 100 strokes (see [`tour::Search`]).
    pub effort: usize,
    /// Seed of those kicks.
    pub seed: u64,
    /// Move the seams of closed strokes to where the pen arrives.
    pub reloop: bool,
    /// Douglas–Peucker tolerance, mm (`None`: no simplification).
    pub simplify: Option<f64>,
    /// Draw overlapping collinear segments once.
    pub dedupe: bool,
    /// Draw every stroke this many times (1: once).
    pub multipass: usize,
    /// Sort by plot time with these speeds instead of by distance.
    pub speed: Option<crate::profile::Speed>,
    /// Finally reverse the plot order (see [`reverse`]).
    pub reverse: bool,
}

impl Default for Optimize {
    fn default() -> Self {
        Optimize {
            merge: true,
            merge_tolerance: 0.05,
            sort: true,
            passes: sort::DEFAULT_PASSES,
            effort: tour::DEFAULT_EFFORT,
            seed: 1,
            reloop: true,
            simplify: None,
            dedupe: false,
            multipass: 1,
            speed: None,
            reverse: false,
        }
    }
}

/// Reverse: every layer's strokes in the opposite order, each drawn the other way (the same drawing,
/// plotted back to front, as vpype's `reverse`).
pub fn reverse(drawing: &mut Drawing) {
    for l in &mut drawing.layers {
        l.paths.reverse();
        for p in &mut l.paths {
            p.reverse();
        }
    }
}

/// Runs the chosen operations on every layer: dedupe, simplify, merge, sort, reloop, multipass.
///
/// ```
/// use penplot::geom::{Drawing, PageSize, Point, Polyline};
/// use penplot::ops::{optimize, Optimize, Stats};
/// // Three strokes in a bad order: sorted, they are plotted left to right (or right to left).
/// let mut d = Drawing::new(PageSize::new(300.0, 200.0));
/// for x in [0.0, 200.0, 100.0] {
///     d.add(1, Polyline::new(vec![Point::new(x, 10.0), Point::new(x + 10.0, 10.0)]));
/// }
/// let before = Stats::of(&d).pen_up_mm;
/// optimize(&mut d, &Optimize::default());
/// let xs: Vec<f64> = d.paths().map(|p| p.points[0].x.min(p.points[1].x)).collect();
/// assert!(xs == [0.0, 100.0, 200.0] || xs == [200.0, 100.0, 0.0], "{xs:?}");
/// assert!(Stats::of(&d).pen_up_mm < before);
/// ```
pub fn optimize(drawing: &mut Drawing, opts: &Optimize) {
    for l in &mut drawing.layers {
        l.paths.retain(|p| p.points.len() >= 2 && p.is_finite());
        if opts.dedupe {
            l.paths = dedupe::dedupe(&l.paths, 1e-6);
        }
        if let Some(tol) = opts.simplify {
            l.paths = l.paths.iter().map(|p| simplify::simplify(p, tol)).collect();
        }
    }
    if opts.merge {
        for l in &mut drawing.layers {
            let paths = std::mem::take(&mut l.paths);
            l.paths = merge::merge_strokes(paths, opts.merge_tolerance.max(0.0));
        }
    }
    if opts.sort {
        let search = tour::Search { passes: opts.passes, effort: opts.effort, seed: opts.seed };
        match &opts.speed {
            Some(sp) => {
                let (v, a) = (sp.pen_up_mm_s, sp.accel_mm_s2);
                sort::sort_drawing_by(drawing, &search, move |l| stats::move_time(l, v, a));
            }
            None => sort::sort_drawing_by(drawing, &search, |l| l),
        }
    }
    if opts.reloop {
        let mut pos = Point::ZERO;
        for l in &mut drawing.layers {
            reloop::reloop(&mut l.paths, pos);
            if let Some(e) = l.paths.last().and_then(|p| p.end()) {
                pos = e;
            }
        }
    }
    if opts.multipass > 1 {
        for l in &mut drawing.layers {
            l.paths = multipass::multipass(&l.paths, opts.multipass);
        }
    }
    if opts.reverse {
        reverse(drawing);
    }
}
