//! Folding a drawing's layers onto the pens a plotter has (`--fold-pens`).
//!
//! A drawing sorted by colour often has more layers than a carousel has pens: graphviz and
//! diagram tools use many greys, charts a dozen hues. Folding keeps every stroke and gives the
//! layers fewer pens. Where every layer is named by its colour (`--layers color` names them
//! `#rrggbb`), the two layers of nearest colour are joined, again and again, until the layers fit
//! the pens — the greys go together, a lone red keeps its pen; the joined layer keeps the colour
//! of its first. Otherwise layer *k* goes on pen ((*k* − 1) mod *n*) + 1, so layers keep their
//! order and share the pens in turn. Either way the folded drawing's pens run 1, 2, … in the
//! order of the layers, and a layer's strokes keep their order within it.

use crate::geom::{Drawing, Layer};

/// Where one layer of the drawing went.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Folded {
    /// The layer's pen before folding.
    pub from: u32,
    /// Its name (its colour, an Inkscape label), if it had one.
    pub name: Option<String>,
    /// The pen it is drawn with now.
    pub to: u32,
}

/// An `#rrggbb` colour name as RGB.
fn colour(name: &str) -> Option<[f64; 3]> {
    let hex = name.strip_prefix('#').filter(|h| h.len() == 6 && h.is_ascii())?;
    let c = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).ok().map(f64::from);
    Some([c(0)?, c(2)?, c(4)?])
}

/// Folds the drawing's layers (those that draw something) onto pens 1–`pens`, as the module
/// says; returns where each layer went, or nothing when the layers fit already (or `pens` is 0).
///
/// ```
/// use penplot::geom::{Drawing, PageSize, Point, Polyline};
/// let mut d = Drawing::new(PageSize::named("a4").unwrap());
/// for (pen, name) in [(1, "#000000"), (2, "#ff0000"), (3, "#101010")] {
///     d.add(pen, Polyline::new(vec![Point::new(0.0, pen as f64), Point::new(9.0, pen as f64)]));
///     d.layer_mut(pen).name = Some(name.into());
/// }
/// let moves = penplot::ops::fold::fold_pens(&mut d, 2);
/// // The two near-blacks share pen 1; the red keeps pen 2.
/// assert_eq!(moves.iter().map(|m| (m.from, m.to)).collect::<Vec<_>>(), [(1, 1), (2, 2), (3, 1)]);
/// assert_eq!(d.layers.iter().map(|l| (l.pen, l.paths.len())).collect::<Vec<_>>(), [(1, 2), (2, 1)]);
/// ```
pub fn fold_pens(drawing: &mut Drawing, pens: u32) -> Vec<Folded> {
    let (mut used, idle): (Vec<Layer>, Vec<Layer>) =
        std::mem::take(&mut drawing.layers).into_iter().partition(|l| !l.is_empty());
    let n = pens as usize;
    if n == 0 || used.len() <= n {
        used.extend(idle);
        used.sort_by_key(|l| l.pen);
        drawing.layers = used;
        return Vec::new();
    }
    used.sort_by_key(|l| l.pen);
    // group[k]: the group layer k joins (groups are numbered by their first layer).
    let colours: Option<Vec<[f64; 3]>> = used.iter().map(|l| l.name.as_deref().and_then(colour)).collect();
    let group: Vec<usize> = match colours {
        Some(c) => nearest_colours(&c, n),
        None => (0..used.len()).map(|k| k % n).collect(),
    };
    // Pens 1, 2, … in the order of each group's first layer.
    let mut pen_of_group: Vec<Option<u32>> = vec![None; used.len()];
    let mut next = 0u32;
    let mut moves = Vec::with_capacity(used.len());
    let mut out: Vec<Layer> = Vec::new();
    for (k, layer) in used.into_iter().enumerate() {
        let pen = *pen_of_group[group[k]].get_or_insert_with(|| {
            next += 1;
            next
        });
        moves.push(Folded { from: layer.pen, name: layer.name.clone(), to: pen });
        match out.iter_mut().find(|l| l.pen == pen) {
            Some(l) => {
                l.paths.extend(layer.paths);
                l.labels.extend(layer.labels);
            }
            None => out.push(Layer { pen, ..layer }),
        }
    }
    out.sort_by_key(|l| l.pen);
    drawing.layers = out;
    moves
}

/// Joins the two groups of nearest colour (by their first layers' colours, in RGB) until `n`
/// groups remain; returns each layer's group, named by the group's first layer.
fn nearest_colours(colours: &[[f64; 3]], n: usize) -> Vec<usize> {
    let mut group: Vec<usize> = (0..colours.len()).collect();
    let mut heads: Vec<usize> = (0..colours.len()).collect();
    let d2 = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>();
    while heads.len() > n {
        let mut best = (f64::INFINITY, 0, 1);
        for i in 0..heads.len() {
            for j in i + 1..heads.len() {
                let d = d2(&colours[heads[i]], &colours[heads[j]]);
                if d < best.0 {
                    best = (d, i, j);
                }
            }
        }
        let (keep, gone) = (heads[best.1], heads[best.2]);
        for g in group.iter_mut().filter(|g| **g == gone) {
            *g = keep;
        }
        heads.remove(best.2);
    }
    group
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{PageSize, Point, Polyline};

    fn drawing(names: &[Option<&str>]) -> Drawing {
        let mut d = Drawing::new(PageSize::new(100.0, 100.0));
        for (k, name) in names.iter().enumerate() {
            let pen = k as u32 + 1;
            d.add(pen, Polyline::new(vec![Point::new(0.0, k as f64), Point::new(1.0, k as f64)]));
            d.layer_mut(pen).name = name.map(str::to_string);
        }
        d
    }

    #[test]
    fn unnamed_layers_share_the_pens_in_turn_and_keep_every_stroke() {
        let mut d = drawing(&[None; 8]);
        let moves = fold_pens(&mut d, 3);
        let to: Vec<u32> = moves.iter().map(|m| m.to).collect();
        assert_eq!(to, [1, 2, 3, 1, 2, 3, 1, 2]);
        assert_eq!(d.layers.iter().map(|l| l.paths.len()).collect::<Vec<_>>(), [3, 3, 2]);
        // Within pen 1: layers 1, 4, 7 in that order.
        let ys: Vec<f64> = d.layers[0].paths.iter().map(|p| p.points[0].y).collect();
        assert_eq!(ys, [0.0, 3.0, 6.0]);
    }

    #[test]
    fn colours_fold_by_nearness_and_a_drawing_that_fits_is_left_alone() {
        let greys = ["#000000", "#333333", "#ff0000", "#666666", "#0000ff", "#fe0000"];
        let mut d = drawing(&greys.map(Some));
        let moves = fold_pens(&mut d, 3);
        // Black joins dark grey and mid grey; the reds go together; blue keeps a pen of its own.
        assert_eq!(moves.iter().map(|m| m.to).collect::<Vec<_>>(), [1, 1, 2, 1, 3, 2]);
        let mut same = drawing(&greys.map(Some));
        assert!(fold_pens(&mut same, 6).is_empty());
        assert_eq!(same, drawing(&greys.map(Some)));
        assert!(fold_pens(&mut same, 0).is_empty());
    }
}
