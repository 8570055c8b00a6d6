//! A lower bound on the pen-up travel of any order of a set of strokes: the Held–Karp 1-tree bound
//! with subgradient optimisation of the node penalties (Held and Karp, 1970–71), on the
//! travelling-salesman problem with the strokes as fixed edges.
//!
//! The problem as a tour: the nodes are the pen's home, both ends of every stroke, and a dummy node
//! D. A plotting order is the cycle home → (a stroke, entered by one end and left by the other) →
//! … → the last stroke's exit → D → home, whose edges are: each stroke's two ends (fixed, cost 0:
//! pen-down), the pen-up moves (their length), and the edges D–home and D–last (cost 0: the pen
//! does not return). Every such cycle is a *1-tree on D* containing the fixed edges and D–home: a
//! spanning tree of the other nodes (the cycle less D's two edges is a path through them all) plus
//! two edges at D. So the least such 1-tree costs at most the best order. With a penalty πᵢ on
//! every node, edge costs c(i, j) + πᵢ + πⱼ change every cycle's cost by exactly 2·Σπ (each node has
//! degree 2 in a cycle), so for *any* π, `w(π) = (least 1-tree under the penalised costs) − 2·Σπ`
//! is still a lower bound; the subgradient steps (degree − 2) push π toward the largest w.
//!
//! The least 1-tree for the final bound is computed exactly, on the complete graph (Prim's
//! algorithm over the strokes contracted to single nodes, O(n²)); the subgradient steps before it
//! use a sparse candidate graph (each end's nearest ends, Kruskal), which only guides π and does
//! not enter the bound.

use super::{neighbours, K};
use crate::geom::{Point, Polyline};

/// The Held–Karp 1-tree lower bound on the pen-up travel of any order of `paths` (each drawn
/// either way round) from `home`, the pen not returning (see the module documentation);
/// with `home` `None`, of the travel between the strokes only, from wherever the first one starts
/// (as `stats` counts it: the home node is then at distance 0 from every end).
/// `upper` is the travel of a known order (it sets the subgradient steps; any finite value gives a
/// valid bound). O(n²) time for the final exact tree: meant for checking, not for every plot.
pub fn lower_bound(paths: &[Polyline], home: Option<Point>, upper: f64) -> f64 {
    let free = home.is_none();
    let home = home.unwrap_or(Point::ZERO);
    let ends: Vec<[Point; 2]> =
        paths.iter().filter_map(|p| Some([*p.points.first()?, *p.points.last()?])).collect();
    let n = ends.len();
    if n == 0 {
        return 0.0;
    }
    // Node 0 is home, node 1 + e the endpoint e = 2·stroke + side.
    let pts: Vec<Point> = std::iter::once(home).chain(ends.iter().flatten().copied()).collect();
    let m = pts.len();
    // Candidate edges: each end's nearest ends of other strokes, and home's nearest ends.
    let nb = neighbours(&ends);
    let mut edges: Vec<(u32, u32, f64)> = Vec::with_capacity(m * K);
    for (e, row) in nb.iter().enumerate() {
        for &c in row.iter().filter(|&&c| c != u32::MAX && (c as usize) > e) {
            edges.push((e as u32 + 1, c + 1, pts[e + 1].distance(pts[c as usize + 1])));
        }
    }
    if free {
        edges.extend((1..m as u32).map(|i| (0, i, 0.0)));
    } else {
        let mut by_home: Vec<(f64, u32)> =
            (1..m as u32).map(|i| (home.distance(pts[i as usize]), i)).collect();
        by_home.sort_by(|a, b| a.0.total_cmp(&b.0));
        edges.extend(by_home.iter().take(2 * K).map(|&(l, i)| (0, i, l)));
    }
    let upper = if upper.is_finite() { upper } else { edges.iter().map(|e| e.2).sum() };
    let mut pi = vec![0.0f64; m];
    let (mut best, mut best_pi) = (f64::NEG_INFINITY, pi.clone());
    let mut step = 2.0;
    let mut since = 0;
    let mut order: Vec<usize> = (0..edges.len()).collect();
    // Polyak steps t = λ·(upper − w)/|g|², λ from 2, halved after `period` rounds without a better
    // bound (Held and Karp's rule).
    let (rounds, period) = (1000, 30);
    for _ in 0..rounds {
        let (w, deg) = sparse_tree(&edges, &mut order, &pi, n);
        if w > best + 1e-9 {
            best = w;
            best_pi.clone_from(&pi);
            since = 0;
        } else {
            since += 1;
            if since >= period {
                step /= 2.0;
                since = 0;
            }
        }
        let norm: f64 = deg.iter().map(|&g| ((g - 2) * (g - 2)) as f64).sum();
        if norm == 0.0 || step < 1e-6 {
            break;
        }
        let t = step * (upper - w).max(upper * 1e-4) / norm;
        for (p, &g) in pi.iter_mut().zip(&deg) {
            *p += t * (g - 2) as f64;
        }
    }
    exact_tree(&pts, &best_pi, free).max(0.0)
}

/// Degrees and w(π) of the 1-tree parts shared by both trees: the fixed stroke edges (raw cost 0)
/// and D's two edges (D–home, and D to the end of least penalty).
fn add_fixed(pi: &[f64], deg: &mut [i64]) {
    for d in deg.iter_mut().skip(1) {
        *d += 1;
    }
    deg[0] += 1;
    let x = (1..pi.len()).min_by(|&a, &b| pi[a].total_cmp(&pi[b])).unwrap_or(1);
    deg[x] += 1;
}

/// w(π) and the degrees of the least 1-tree within the candidate edges (Kruskal over strokes as
/// contracted nodes; a forest if the candidates do not connect everything, which only guides π).
fn sparse_tree(edges: &[(u32, u32, f64)], order: &mut [usize], pi: &[f64], n: usize) -> (f64, Vec<i64>) {
    let cost = |e: &(u32, u32, f64)| e.2 + pi[e.0 as usize] + pi[e.1 as usize];
    order.sort_unstable_by(|&a, &b| cost(&edges[a]).total_cmp(&cost(&edges[b])));
    // Component of node i: 0 for home, 1 + stroke for an end.
    let comp = |i: u32| if i == 0 { 0 } else { ((i - 1) / 2 + 1) as usize };
    let mut parent: Vec<usize> = (0..=n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut deg = vec![0i64; pi.len()];
    let mut raw = 0.0;
    let mut joined = 0;
    for &k in order.iter() {
        let (a, b, l) = edges[k];
        let (ra, rb) = (find(&mut parent, comp(a)), find(&mut parent, comp(b)));
        if ra != rb {
            parent[ra] = rb;
            deg[a as usize] += 1;
            deg[b as usize] += 1;
            raw += l;
            joined += 1;
            if joined == n {
                break;
            }
        }
    }
    add_fixed(pi, &mut deg);
    let w = raw + pi.iter().zip(&deg).map(|(p, &g)| p * (g - 2) as f64).sum::<f64>();
    (w, deg)
}

/// w(π) of the least 1-tree on the complete graph: Prim's algorithm over home and the strokes as
/// contracted nodes (a stroke joins the tree by whichever of its ends is cheaper), O(n²).
fn exact_tree(pts: &[Point], pi: &[f64], free: bool) -> f64 {
    let m = pts.len();
    let n = (m - 1) / 2;
    // Nodes of contracted node c: home for 0, ends 2c−1 and 2c for a stroke c ≥ 1.
    let nodes = |c: usize| if c == 0 { 0..1 } else { 2 * c - 1..2 * c + 1 };
    let length = |i: usize, j: usize| if free && (i == 0 || j == 0) { 0.0 } else { pts[i].distance(pts[j]) };
    let cost = |i: usize, j: usize| length(i, j) + pi[i] + pi[j];
    let mut key = vec![(f64::INFINITY, 0usize, 0usize); n + 1];
    let mut done = vec![false; n + 1];
    let mut deg = vec![0i64; m];
    let mut raw = 0.0;
    let mut cur = 0usize;
    done[0] = true;
    for _ in 0..n {
        let mut next = (f64::INFINITY, usize::MAX);
        for c in 1..=n {
            if done[c] {
                continue;
            }
            for i in nodes(cur) {
                for j in nodes(c) {
                    let x = cost(i, j);
                    if x < key[c].0 {
                        key[c] = (x, i, j);
                    }
                }
            }
            if key[c].0 < next.0 {
                next = (key[c].0, c);
            }
        }
        let c = next.1;
        if c == usize::MAX {
            break;
        }
        let (_, i, j) = key[c];
        done[c] = true;
        deg[i] += 1;
        deg[j] += 1;
        raw += length(i, j);
        cur = c;
    }
    add_fixed(pi, &mut deg);
    raw + pi.iter().zip(&deg).map(|(p, &g)| p * (g - 2) as f64).sum::<f64>()
}

/// The strokes as a TSPLIB problem for an independent solver such as LKH: `TYPE : TSP`,
/// `EDGE_WEIGHT_TYPE : EUC_2D` in whole micrometres (so a solver's rounding of each edge to an
/// integer costs at most 0.5 µm), node 1 the pen's home and nodes 2k + 2, 2k + 3 the two ends of
/// stroke k, with each stroke in `FIXED_EDGES_SECTION` (the solver must draw it; either way round).
/// TSPLIB's `EUC_2D` has no node at distance 0 from all others, so the pen's return is not left
/// out as in penplot: a solver's tour is closed, and compares with penplot's travel plus the move
/// from its last stroke back home.
pub fn tsplib(paths: &[Polyline], home: Point, name: &str) -> String {
    use std::fmt::Write;
    let ends: Vec<[Point; 2]> =
        paths.iter().filter_map(|p| Some([*p.points.first()?, *p.points.last()?])).collect();
    let um = |v: f64| (v * 1000.0).round() as i64;
    let mut s = String::new();
    let name: String = name.chars().filter(|c| !c.is_whitespace() && *c != ':').collect();
    let _ = writeln!(s, "NAME : {}", if name.is_empty() { "penplot" } else { &name });
    let _ = writeln!(
        s,
        "COMMENT : penplot strokes; node 1 is the pen's home, nodes 2k+2 and 2k+3 stroke k's ends; micrometres"
    );
    let _ = writeln!(s, "TYPE : TSP");
    let _ = writeln!(s, "DIMENSION : {}", 2 * ends.len() + 1);
    let _ = writeln!(s, "EDGE_WEIGHT_TYPE : EUC_2D");
    let _ = writeln!(s, "NODE_COORD_SECTION");
    let _ = writeln!(s, "1 {} {}", um(home.x), um(home.y));
    for (k, e) in ends.iter().enumerate() {
        for (side, p) in e.iter().enumerate() {
            let _ = writeln!(s, "{} {} {}", 2 * k + 2 + side, um(p.x), um(p.y));
        }
    }
    let _ = writeln!(s, "FIXED_EDGES_SECTION");
    for k in 0..ends.len() {
        let _ = writeln!(s, "{} {}", 2 * k + 2, 2 * k + 3);
    }
    let _ = writeln!(s, "-1");
    let _ = writeln!(s, "EOF");
    s
}
