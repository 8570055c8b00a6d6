//! The SVG reader's painting model, as a browser paints: clip paths (and the nested viewports and
//! `overflow` that usvg turns into clip paths), masks as the regions they let through, dashes, and
//! the paint order that occlusion by fills needs. The geometry is done by [`crate::ops::region`],
//! [`crate::ops::dash`] and [`crate::ops::occlude`]; this file maps usvg's tree onto them.

use super::{DashMode, Walk, PX_PER_MM};
use crate::curve::Bezier;
use crate::geom::{Drawing, Point, Polyline};
use crate::ops::hatch::FillRule;
use crate::ops::region::{clip_to_region_into, Keep, Region};
use std::collections::HashMap;

/// How close to a clip path's edge a point is on its boundary, mm: a tenth of a micrometre, above
/// the single-precision rounding usvg's geometry carries, so a stroke drawn along its clip path's
/// edge (a frame on a nested viewport's border) is kept, as a browser shows half of it.
pub const CLIP_SNAP_MM: f64 = 1e-4;

/// The most dashes one file is cut into; a pattern that would give more is drawn solid, with a
/// warning (a plotter cannot draw a dash finer than its step anyway).
pub const MAX_DASHES: usize = 2_000_000;

/// Length of the stroke that stands for a dot (a zero-length dash with round or square caps), mm:
/// under one plotter step, so the pen draws a dot.
pub const DOT_MM: f64 = 0.01;

/// What the walk knows of painting, besides the drawing.
#[derive(Default)]
pub(super) struct Painting {
    /// The clip of the group being walked: the intersection of every clip path, viewport and mask
    /// above it (`None`: nothing clips it).
    pub(super) clip: Option<Region>,
    /// Whether every group above is fully opaque, unmasked and unfiltered (only then do its
    /// fills hide what lies under them).
    translucent: bool,
    /// Position in paint order of the next shape.
    order: usize,
    /// With occlusion: the lines drawn, `(pen, order, stroke)`, and the fills that hide.
    pub lines: Vec<(u32, usize, Polyline)>,
    pub fills: Vec<(usize, Region)>,
    /// Clip path regions already built, by clip path and transform.
    clips: HashMap<(usize, [u32; 6]), Region>,
    /// Intersections already built, by the two regions' identities.
    combined: HashMap<(usize, usize), Region>,
    dashes: usize,
    pub dashes_dropped: usize,
    pub masks_approximated: usize,
    pub empty_clips: usize,
    /// Filled shapes not hatched: too large for the spacing.
    pub hatches_dropped: usize,
}

/// What [`Walk::enter_group`] changed, for [`Walk::leave_group`] to restore.
pub(super) struct Saved {
    pub(super) clip: Option<Region>,
    translucent: bool,
}

fn transform_key(t: usvg::Transform) -> [u32; 6] {
    [t.sx.to_bits(), t.kx.to_bits(), t.ky.to_bits(), t.sy.to_bits(), t.tx.to_bits(), t.ty.to_bits()]
}

fn rule(r: usvg::FillRule) -> FillRule {
    match r {
        usvg::FillRule::NonZero => FillRule::NonZero,
        usvg::FillRule::EvenOdd => FillRule::EvenOdd,
    }
}

/// Whether a paint covers what lies under it wholly (a colour, or a gradient of opaque stops).
/// A paint that leaves white paper as it is: plain white.
fn paper_white(p: &usvg::Paint) -> bool {
    matches!(p, usvg::Paint::Color(c) if (c.red, c.green, c.blue) == (255, 255, 255))
}

fn opaque_paint(p: &usvg::Paint) -> bool {
    match p {
        usvg::Paint::Color(_) => true,
        usvg::Paint::LinearGradient(g) => g.stops().iter().all(|s| s.opacity().get() >= 1.0),
        usvg::Paint::RadialGradient(g) => g.stops().iter().all(|s| s.opacity().get() >= 1.0),
        usvg::Paint::Pattern(_) => false,
    }
}

impl Walk<'_> {
    /// Maps a point of user space under `t` to page millimetres.
    pub(super) fn to_page(t: usvg::Transform, q: usvg::tiny_skia_path::Point) -> Point {
        let (x, y) = (q.x as f64, q.y as f64);
        let s = 1.0 / PX_PER_MM;
        Point::new(
            (t.sx as f64 * x + t.kx as f64 * y + t.tx as f64) * s,
            (t.ky as f64 * x + t.sy as f64 * y + t.ty as f64) * s,
        )
    }

    /// A path's subpaths in page millimetres, flattened within the tolerance (closed subpaths end
    /// where they start); pieces of curve that cannot reach the viewport are cut short.
    pub(super) fn subpaths(
        &mut self,
        data: &usvg::tiny_skia_path::Path,
        t: usvg::Transform,
    ) -> Vec<Polyline> {
        let map = |q| Self::to_page(t, q);
        let mut subpaths: Vec<Polyline> = Vec::new();
        let mut cur: Vec<Point> = Vec::new();
        let mut start = Point::ZERO;
        for seg in data.segments() {
            use usvg::tiny_skia_path::PathSegment as S;
            match seg {
                S::MoveTo(q) => {
                    if cur.len() >= 2 {
                        subpaths.push(Polyline::new(std::mem::take(&mut cur)));
                    }
                    start = map(q);
                    cur = vec![start];
                }
                S::LineTo(q) => cur.push(map(q)),
                S::QuadTo(c, q) => {
                    let a = *cur.last().unwrap_or(&start);
                    self.flatten_visible(Bezier { points: vec![a, map(c), map(q)] }, &mut cur, 0);
                }
                S::CubicTo(c1, c2, q) => {
                    let a = *cur.last().unwrap_or(&start);
                    self.flatten_visible(Bezier { points: vec![a, map(c1), map(c2), map(q)] }, &mut cur, 0);
                }
                S::Close => {
                    if cur.last() != Some(&start) {
                        cur.push(start);
                    }
                    if cur.len() >= 2 {
                        subpaths.push(Polyline::new(std::mem::take(&mut cur)));
                    }
                    cur = vec![start];
                }
            }
        }
        if cur.len() >= 2 {
            subpaths.push(Polyline::new(cur));
        }
        subpaths.retain(|s| s.is_finite());
        subpaths
    }

    /// Enters group `g` whose full transform is `t`: its clip path and mask narrow the clip, its
    /// opacity, mask and filters make its fills no longer hide what is under them.
    pub(super) fn enter_group(&mut self, g: &usvg::Group, t: usvg::Transform) -> Saved {
        let saved = Saved { clip: self.painting.clip.clone(), translucent: self.painting.translucent };
        if g.opacity().get() < 1.0 || g.mask().is_some() || !g.filters().is_empty() {
            self.painting.translucent = true;
        }
        if let Some(cp) = g.clip_path() {
            let r = self.clip_region(cp, t);
            self.narrow(r);
        }
        if let Some(m) = g.mask() {
            let r = self.mask_region(m, t);
            self.narrow(r);
        }
        saved
    }

    /// Leaves a group entered with [`Walk::enter_group`].
    pub(super) fn leave_group(&mut self, saved: Saved) {
        self.painting.clip = saved.clip;
        self.painting.translucent = saved.translucent;
    }

    fn narrow(&mut self, r: Region) {
        let next = match &self.painting.clip {
            None => r,
            Some(c) => {
                let key = (c.key(), r.key());
                match self.painting.combined.get(&key) {
                    Some(x) => x.clone(),
                    None => {
                        let x = c.intersect(&r);
                        self.painting.combined.insert(key, x.clone());
                        x
                    }
                }
            }
        };
        self.painting.clip = Some(next);
    }

    /// The region a clip path lets through, in page millimetres, for content under transform `t`:
    /// the union of its children (each filled by its `clip-rule`, each child group intersected with
    /// its own clip path), intersected with the clip path's own `clip-path` — as resvg renders it.
    /// `clipPathUnits="objectBoundingBox"` is in the clip path's transform already (usvg).
    fn clip_region(&mut self, cp: &usvg::ClipPath, t: usvg::Transform) -> Region {
        let key = (cp as *const usvg::ClipPath as usize, transform_key(t));
        if let Some(r) = self.painting.clips.get(&key) {
            return r.clone();
        }
        let mut parts = Vec::new();
        self.clip_children(cp.root(), t.pre_concat(cp.transform()), &mut parts);
        let mut r = Region::union(&parts);
        if let Some(inner) = cp.clip_path() {
            r = r.intersect(&self.clip_region(inner, t));
        }
        if r.is_nothing() {
            self.painting.empty_clips += 1;
        }
        let r = r.with_snap(CLIP_SNAP_MM);
        self.painting.clips.insert(key, r.clone());
        r
    }

    fn clip_children(&mut self, g: &usvg::Group, t: usvg::Transform, parts: &mut Vec<Region>) {
        for node in g.children() {
            match node {
                usvg::Node::Path(p) => {
                    if !p.is_visible() {
                        continue;
                    }
                    let rings = self.subpaths(p.data(), t);
                    let fill_rule = p.fill().map(|f| rule(f.rule())).unwrap_or(FillRule::NonZero);
                    parts.push(Region::polygons(&rings, fill_rule));
                }
                usvg::Node::Text(text) => self.clip_children(text.flattened(), t, parts),
                usvg::Node::Group(child) => {
                    let t = t.pre_concat(child.transform());
                    let mut sub = Vec::new();
                    self.clip_children(child, t, &mut sub);
                    let mut r = Region::union(&sub);
                    if let Some(c) = child.clip_path() {
                        r = r.intersect(&self.clip_region(c, t));
                    }
                    parts.push(r);
                }
                usvg::Node::Image(_) => {}
            }
        }
    }

    /// The region a mask lets through (where its content's luminance, or alpha, is not zero),
    /// within the mask's rectangle, intersected with the mask's own mask. Shapes of a plain colour
    /// are exact: a shape of non-zero value adds its area, an opaque black one (or, for an alpha
    /// mask, none) removes it, in paint order. Strokes, gradients, patterns, images and translucent
    /// groups are approximated (a shape's fill area, counted as letting through) and reported.
    fn mask_region(&mut self, m: &usvg::Mask, t: usvg::Transform) -> Region {
        if m.root().children().is_empty() {
            return Region::nothing();
        }
        let rect = m.rect();
        let corners = [
            (rect.left(), rect.top()),
            (rect.right(), rect.top()),
            (rect.right(), rect.bottom()),
            (rect.left(), rect.bottom()),
        ];
        let ring = Polyline::new(
            corners
                .iter()
                .map(|&(x, y)| Self::to_page(t, usvg::tiny_skia_path::Point::from_xy(x, y)))
                .collect(),
        );
        let mut exact = true;
        let mut content = Region::nothing();
        self.mask_content(m.root(), t, m.kind(), &mut content, &mut exact);
        let mut r = Region::polygons(&[ring], FillRule::NonZero).intersect(&content);
        if let Some(inner) = m.mask() {
            r = r.intersect(&self.mask_region(inner, t));
        }
        if !exact {
            self.painting.masks_approximated += 1;
        }
        r.with_snap(CLIP_SNAP_MM)
    }

    fn mask_content(
        &mut self,
        g: &usvg::Group,
        t: usvg::Transform,
        kind: usvg::MaskType,
        acc: &mut Region,
        exact: &mut bool,
    ) {
        for node in g.children() {
            match node {
                usvg::Node::Path(p) => {
                    if !p.is_visible() {
                        continue;
                    }
                    if p.stroke().is_some() {
                        *exact = false;
                    }
                    let Some(fill) = p.fill() else { continue };
                    let value = match fill.paint() {
                        usvg::Paint::Color(c) => match kind {
                            usvg::MaskType::Luminance => {
                                0.2125 * c.red as f32 + 0.7154 * c.green as f32 + 0.0721 * c.blue as f32
                            }
                            usvg::MaskType::Alpha => 1.0,
                        },
                        _ => {
                            *exact = false;
                            1.0
                        }
                    } * fill.opacity().get();
                    let rings = self.subpaths(p.data(), t);
                    let shape = Region::polygons(&rings, rule(fill.rule()));
                    if value > 0.0 {
                        *acc = acc.or(&shape);
                    } else if fill.opacity().get() >= 1.0 {
                        *acc = acc.minus(&shape);
                    }
                }
                usvg::Node::Text(text) => self.mask_content(text.flattened(), t, kind, acc, exact),
                usvg::Node::Group(child) => {
                    if child.opacity().get() < 1.0 || child.mask().is_some() || !child.filters().is_empty() {
                        *exact = false;
                    }
                    let t = t.pre_concat(child.transform());
                    match child.clip_path() {
                        None => self.mask_content(child, t, kind, acc, exact),
                        Some(c) => {
                            let mut sub = Region::nothing();
                            self.mask_content(child, t, kind, &mut sub, exact);
                            let clip = self.clip_region(c, t);
                            *acc = acc.or(&sub.intersect(&clip));
                        }
                    }
                }
                usvg::Node::Image(_) => *exact = false,
            }
        }
    }

    /// Paints lines that are not a path's outline (text set in single-stroke faces): clipped by
    /// the clip in force, and with occlusion kept at their place in paint order.
    pub(super) fn paint_lines(&mut self, lines: Vec<(u32, Polyline)>, out: &mut Drawing) {
        let order = self.painting.order;
        self.painting.order += 1;
        for (pen, l) in lines {
            let mut pieces = Vec::new();
            match &self.painting.clip {
                Some(clip) => {
                    clip_to_region_into(&l, clip, Keep::Inside, &mut pieces);
                }
                None => pieces.push(l),
            }
            for p in pieces {
                if self.opts.occlude {
                    self.painting.lines.push((pen, order, p));
                } else {
                    out.add(pen, p);
                }
            }
        }
    }

    /// Paints one path: its lines (the dashes of a dashed stroke, else every subpath's outline, and
    /// the hatching of its fill when asked), clipped by the clip in force; drawn at once, or kept
    /// with the path's position in paint order, and its fill as an occluder, for occlusion.
    pub(super) fn paint_path(
        &mut self,
        p: &usvg::Path,
        pen: u32,
        t: usvg::Transform,
        subpaths: &[Polyline],
        out: &mut Drawing,
    ) {
        let order = self.painting.order;
        self.painting.order += 1;
        let mut lines = match p.stroke() {
            Some(s) if self.opts.dashes == DashMode::Pattern && s.dasharray().is_some() => {
                self.dashed(s, t, subpaths)
            }
            _ => {
                // A subpath of no length shows only as a stroke's round or square cap: a dot.
                let dot = p.stroke().is_some_and(|s| s.linecap() != usvg::LineCap::Butt);
                subpaths
                    .iter()
                    .filter_map(|sp| match sp.length() > 0.0 {
                        true => Some(sp.clone()),
                        false if dot => {
                            Some(Polyline::new(vec![sp.points[0], sp.points[0] + Point::new(DOT_MM, 0.0)]))
                        }
                        false => None,
                    })
                    .collect()
            }
        };
        // What shows nothing on white paper draws nothing: a shape with no stroke to see (none,
        // or fully transparent, as graphviz's `stroke="transparent"`) whose fill is white or
        // transparent — the background rectangle of a diagram. Under --occlude it still hides
        // what it covers.
        let stroked = p.stroke().is_some_and(|s| s.opacity().get() > 0.0);
        let inked = p.fill().is_some_and(|f| f.opacity().get() > 0.0 && !paper_white(f.paint()));
        if !stroked && !inked {
            lines.clear();
        }
        if let (Some(h), Some(_), true) = (&self.opts.hatch, p.fill(), inked) {
            let rings: Vec<Polyline> = subpaths.iter().filter(|s| s.points.len() >= 3).cloned().collect();
            match crate::ops::hatch::hatch_within(&rings, h) {
                Ok(rows) => lines.extend(rows),
                Err(_) => self.painting.hatches_dropped += 1,
            }
        }
        if let Some(clip) = &self.painting.clip {
            let mut kept = Vec::with_capacity(lines.len());
            for l in &lines {
                clip_to_region_into(l, clip, Keep::Inside, &mut kept);
            }
            lines = kept;
        }
        if !self.opts.occlude {
            for l in lines {
                out.add(pen, l);
            }
            return;
        }
        for l in lines {
            self.painting.lines.push((pen, order, l));
        }
        if let Some(f) = p.fill() {
            if !self.painting.translucent && f.opacity().get() >= 1.0 && opaque_paint(f.paint()) {
                let mut r = Region::polygons(subpaths, rule(f.rule()));
                if let Some(clip) = &self.painting.clip {
                    r = r.intersect(clip);
                }
                if !r.is_nothing() {
                    self.painting.fills.push((order, r));
                }
            }
        }
    }

    /// The dashes of a stroke's subpaths. Dashes are measured in the path's user space, as SVG
    /// measures them (usvg has resolved percentages and `em` into user units, and repeated an odd
    /// list): each subpath is mapped back to user space, dashed from `stroke-dashoffset` on, and
    /// the dashes mapped to the page. Zero-length dashes are dots (tiny strokes) with round and
    /// square caps and nothing with butt caps. A transform that flattens user space, or a pattern
    /// that would give more than [`MAX_DASHES`] dashes in the file, draws the stroke solid.
    fn dashed(&mut self, s: &usvg::Stroke, t: usvg::Transform, subpaths: &[Polyline]) -> Vec<Polyline> {
        let Some(pattern) = s.dasharray() else { return subpaths.to_vec() };
        let pattern: Vec<f64> = pattern.iter().map(|&v| v as f64).collect();
        let period: f64 = pattern.iter().sum::<f64>() * if pattern.len() % 2 == 1 { 2.0 } else { 1.0 };
        let s_mm = 1.0 / PX_PER_MM;
        let m = glam::DMat2::from_cols_array(&[
            t.sx as f64 * s_mm,
            t.ky as f64 * s_mm,
            t.kx as f64 * s_mm,
            t.sy as f64 * s_mm,
        ]);
        let shift = Point::new(t.tx as f64 * s_mm, t.ty as f64 * s_mm);
        let det = m.determinant();
        if !(det.is_finite() && det.abs() > 1e-18 && period.is_finite() && period > 0.0) {
            return subpaths.to_vec();
        }
        let inv = m.inverse();
        let to_user = |p: Point| inv * (p - shift);
        let users: Vec<Polyline> = subpaths
            .iter()
            .map(|sp| Polyline::new(sp.points.iter().map(|&p| to_user(p)).collect()))
            .collect();
        let count: f64 = users.iter().map(|u| u.length() / period * pattern.len().max(2) as f64 / 2.0).sum();
        if !(count.is_finite() && self.painting.dashes as f64 + count <= MAX_DASHES as f64) {
            self.painting.dashes_dropped += 1;
            return subpaths.to_vec();
        }
        let dots = matches!(s.linecap(), usvg::LineCap::Round | usvg::LineCap::Square);
        let offset = s.dashoffset() as f64;
        let mut out = Vec::new();
        for u in &users {
            let dashes = if dots {
                crate::ops::dash::dash_keeping_dots(u, &pattern, offset)
            } else {
                crate::ops::dash::dash(u, &pattern, offset)
            };
            self.painting.dashes += dashes.len();
            for d in dashes {
                let mut pts: Vec<Point> = d.points.iter().map(|&q| m * q + shift).collect();
                if pts.len() == 2 && d.points[0] == d.points[1] {
                    // A dot: a tiny stroke, so that it survives as a pen-down.
                    pts[1] = pts[0] + Point::new(DOT_MM, 0.0);
                }
                out.push(Polyline::new(pts));
            }
        }
        out
    }
}
