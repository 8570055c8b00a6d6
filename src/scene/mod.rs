//! Scene files (DESIGN §5, a contract): a TOML page of curves (and, as they arrive, fractals,
//! wireframes and SVG files) turned into a [`Drawing`].
//!
//! Reading is one mechanism for every item: [`reader::Item`] hands out typed values by key, remembers
//! each value's line, and reports unknown keys; each item type is one arm of [`build_curve`] that
//! names the keys it reads. Adding a type is adding an arm.

pub mod reader;

use crate::curve::{
    Arc, BSpline, BetaSpline, Bezier, BezierPath, Cardinal, CatmullRom, Curve, Flattener, Hermite, KnotSpec,
    KochanekBartels, Lagrange, NaturalSpline, RationalBezier,
};
use crate::error::{Error, Result};
use crate::geom::{parse_svg_transform, rotate_about, Affine, Drawing, PageSize, Point, Polyline, Rect};
use reader::{Item, Source};
use toml::de::{DeTable, DeValue};

/// The default tolerance, mm on the page (two HP-GL plotter units).
pub const DEFAULT_TOLERANCE: f64 = 0.05;
/// The accepted range of tolerances, mm.
pub const TOLERANCE_RANGE: (f64, f64) = (0.001, 10.0);
/// Largest coordinate accepted, mm (a kilometre: beyond any plotter, and far from `f64` trouble).
pub const COORDINATE_LIMIT: f64 = 1e6;

/// The curve types a scene accepts.
pub const CURVE_TYPES: &[&str] = &[
    "bezier",
    "rational-bezier",
    "bspline",
    "nurbs",
    "hermite",
    "cardinal",
    "catmull-rom",
    "kochanek-bartels",
    "beta-spline",
    "natural-spline",
    "lagrange",
    "polyline",
    "arc",
    "circle",
    "ellipse",
];

/// A parsed scene: page, tolerance, and its items in file order.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The page.
    pub page: PageSize,
    /// Page margin in mm (`[page] margin`), kept for layout.
    pub margin: f64,
    /// Flattening tolerance in mm.
    pub tolerance: f64,
    /// The items, in file order.
    pub items: Vec<SceneItem>,
}

/// One drawable item of a scene.
#[derive(Clone, Debug)]
pub struct SceneItem {
    /// What the item is called in messages (`curve #2 (bezier)`).
    pub label: String,
    /// Pen (layer) number, from 1.
    pub pen: u32,
    /// The geometry in its own coordinates, before placement.
    pub geometry: Geometry,
    /// The similarity dimension, for self-similar fractals.
    pub dimension: Option<f64>,
    /// Where it goes on the page.
    pub placement: Placement,
    /// Clip the placed strokes to the page (the view window of a projection).
    pub clip: bool,
}

/// An item's geometry before placement.
#[derive(Clone, Debug)]
pub enum Geometry {
    /// Exact curves, flattened after placement so the tolerance holds on the page.
    Curve(BezierPath),
    /// Strokes that are already polylines (fractals), placed by moving their vertices.
    Strokes(Vec<Polyline>),
}

/// How an item is placed on the page (DESIGN §5): `transform`, then `rotate` about the item's centre,
/// then `size` (uniform scale to that width, about the centre), then `at` (centre moved there).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Placement {
    /// An SVG transform applied first.
    pub transform: Option<Affine>,
    /// Degrees, clockwise on the page, about the item's centre.
    pub rotate: Option<f64>,
    /// Width to fit, mm.
    pub size: Option<f64>,
    /// Where the centre goes.
    pub at: Option<Point>,
}

impl Scene {
    /// Parses a scene; `name` is used in messages.
    pub fn parse(text: &str, name: &str) -> Result<Scene> {
        let src = Source { name, text };
        let doc = DeTable::parse(text).map_err(|e| {
            let pos = e.span().map(|s| s.start).unwrap_or(0);
            src.error(pos, format!("{} (the scene is not valid TOML)", e.message().trim()))
        })?;
        let top = Item::new(&src, doc.get_ref(), "scene".into(), 0);
        let tolerance = match top.f64("tolerance")? {
            None => DEFAULT_TOLERANCE,
            Some(t) => check_tolerance(t).map_err(|m| top.key_error("tolerance", m))?,
        };
        let (page, margin) = match top.table("page")? {
            None => (PageSize::default(), 0.0),
            Some(p) => parse_page(&p)?,
        };
        let mut items = Vec::new();
        if let Some(curves) = top.raw("curve") {
            let arr = as_tables(curves.get_ref()).ok_or_else(|| {
                src.error(curves.span().start, "`curve` must be written as [[curve]] tables")
            })?;
            for (i, t) in arr.into_iter().enumerate() {
                let start = table_start(text, "curve", i).unwrap_or(t.1);
                let mut item = Item::new(&src, t.0, format!("curve #{}", i + 1), start);
                items.push(build_curve(&mut item)?);
            }
        }
        if let Some(fr) = top.raw("fractal") {
            let arr = as_tables(fr.get_ref()).ok_or_else(|| {
                src.error(fr.span().start, "`fractal` must be written as [[fractal]] tables")
            })?;
            for (i, t) in arr.into_iter().enumerate() {
                let start = table_start(text, "fractal", i).unwrap_or(t.1);
                let mut item = Item::new(&src, t.0, format!("fractal #{}", i + 1), start);
                items.push(build_fractal(&mut item, page)?);
            }
        }
        if let Some(wf) = top.raw("wireframe") {
            let arr = as_tables(wf.get_ref()).ok_or_else(|| {
                src.error(wf.span().start, "`wireframe` must be written as [[wireframe]] tables")
            })?;
            for (i, t) in arr.into_iter().enumerate() {
                let start = table_start(text, "wireframe", i).unwrap_or(t.1);
                let mut item = Item::new(&src, t.0, format!("wireframe #{}", i + 1), start);
                items.extend(build_wireframe(&mut item, page, tolerance)?);
            }
        }
        for kind in ["svg"] {
            if let Some(v) = top.raw(kind) {
                return Err(src.error(
                    table_start(text, kind, 0).unwrap_or(v.span().start),
                    format!("[[{kind}]] items are not supported by this version of penplot yet"),
                ));
            }
        }
        top.finish(&["tolerance", "page", "curve", "fractal", "wireframe", "svg"])?;
        Ok(Scene { page, margin, tolerance, items })
    }

    /// Reads and parses a scene file.
    pub fn load(path: &str) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, &e))?;
        Scene::parse(&text, path)
    }

    /// Flattens every item onto the page at the scene's tolerance (or `tolerance` when given).
    pub fn render(&self, tolerance: Option<f64>) -> Result<Drawing> {
        let tol = match tolerance {
            Some(t) => check_tolerance(t).map_err(|m| Error::usage(format!("--tolerance: {m}")))?,
            None => self.tolerance,
        };
        let mut drawing = Drawing::new(self.page);
        let mut flattener = Flattener::new(tol);
        for item in &self.items {
            match &item.geometry {
                Geometry::Curve(path) => {
                    let path = item.placed(path, &mut flattener);
                    let mut pl = Polyline::default();
                    flattener.flatten_path_into(&path, &mut pl.points);
                    if !pl.is_finite() {
                        return Err(Error::input(format!("{}: the placed curve is not finite", item.label)));
                    }
                    drawing.add(item.pen, pl);
                }
                Geometry::Strokes(strokes) => {
                    let t = item.placement.affine(
                        || strokes.iter().fold(Rect::EMPTY, |r, p| r.union(&p.bounds())),
                        |a| {
                            strokes.iter().fold(Rect::EMPTY, |r, p| {
                                let mut q = p.clone();
                                q.transform(&a);
                                r.union(&q.bounds())
                            })
                        },
                    );
                    let page_rect = self.page.rect();
                    for s in strokes {
                        let mut s = s.clone();
                        s.transform(&t);
                        if item.clip {
                            let mut pieces = Vec::new();
                            crate::ops::clip::clip_polyline(&s, &page_rect, &mut pieces);
                            for p in pieces {
                                drawing.add(item.pen, p);
                            }
                        } else {
                            drawing.add(item.pen, s);
                        }
                    }
                }
            }
        }
        Ok(drawing)
    }
}

impl SceneItem {
    /// The item's exact curve moved to its place on the page.
    pub fn placed(&self, path: &BezierPath, flattener: &mut Flattener) -> BezierPath {
        let bounds = |path: &BezierPath, f: &mut Flattener| -> Rect {
            let mut pts = Vec::new();
            f.flatten_path_into(path, &mut pts);
            Polyline::new(pts).bounds()
        };
        let f = std::cell::RefCell::new(flattener);
        let t = self.placement.affine(
            || bounds(path, &mut f.borrow_mut()),
            |a| {
                let mut p = path.clone();
                p.transform(&a);
                bounds(&p, &mut f.borrow_mut())
            },
        );
        let mut path = path.clone();
        path.transform(&t);
        path
    }
}

impl Placement {
    /// The placement as one affine map. `bounds_after(a)` gives the item's bounds after the map `a`
    /// (the centre for `rotate`, `size` and `at` is taken after `transform` and `rotate`);
    /// `bounds` those of the untransformed item.
    pub fn affine(&self, bounds: impl Fn() -> Rect, bounds_after: impl Fn(Affine) -> Rect) -> Affine {
        let mut t = self.transform.unwrap_or(Affine::IDENTITY);
        if self.rotate.is_none() && self.size.is_none() && self.at.is_none() {
            return t;
        }
        let b0 = if self.transform.is_some() { bounds_after(t) } else { bounds() };
        if let Some(deg) = self.rotate {
            t = rotate_about(b0.center(), deg) * t;
        }
        let b = if self.rotate.is_some() { bounds_after(t) } else { b0 };
        let c = b.center();
        let scale = match self.size {
            Some(s) if b.width() > 0.0 => s / b.width(),
            _ => 1.0,
        };
        let target = self.at.unwrap_or(c);
        Affine::from_translation(target)
            * Affine::from_scale(Point::splat(scale))
            * Affine::from_translation(-c)
            * t
    }
}

fn check_tolerance(t: f64) -> std::result::Result<f64, String> {
    let (lo, hi) = TOLERANCE_RANGE;
    if t.is_finite() && (lo..=hi).contains(&t) {
        Ok(t)
    } else {
        Err(format!("tolerance {t} mm is out of range: give a value from {lo} to {hi} mm"))
    }
}

/// The array of tables under a key, with each table's span start.
fn as_tables<'a, 'i>(v: &'a DeValue<'i>) -> Option<Vec<(&'a DeTable<'i>, usize)>> {
    let arr = v.as_array()?;
    arr.iter().map(|x| x.get_ref().as_table().map(|t| (t, x.span().start))).collect()
}

/// The byte offset of the `n`-th `[[kind]]` header, for messages about the item as a whole.
fn table_start(text: &str, kind: &str, n: usize) -> Option<usize> {
    let header = format!("[[{kind}]]");
    let mut count = 0;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        if line.trim_start().starts_with(&header) {
            if count == n {
                return Some(offset + (line.len() - line.trim_start().len()));
            }
            count += 1;
        }
        offset += line.len();
    }
    None
}

fn parse_page(p: &Item) -> Result<(PageSize, f64)> {
    let mut page = match p.raw("size") {
        None => PageSize::default(),
        Some(v) => match v.get_ref() {
            DeValue::String(s) => PageSize::named(s).ok_or_else(|| {
                let names: Vec<&str> = crate::geom::PAPER_NAMES.iter().map(|n| n.0).collect();
                p.key_error(
                    "size",
                    format!("unknown paper `{s}`: use one of {} or [width, height]", names.join(", ")),
                )
            })?,
            _ => {
                let v = p.numbers("size")?.unwrap_or_default();
                if v.len() != 2
                    || !(v[0] > 0.0 && v[1] > 0.0 && v[0] <= COORDINATE_LIMIT && v[1] <= COORDINATE_LIMIT)
                {
                    return Err(
                        p.key_error("size", "expected a paper name or [width, height] in mm, both positive")
                    );
                }
                PageSize::new(v[0], v[1])
            }
        },
    };
    if p.bool("landscape")?.unwrap_or(false) {
        page = page.landscape();
    }
    let margin = p.f64("margin")?.unwrap_or(0.0);
    if margin < 0.0 || 2.0 * margin >= page.width.min(page.height) {
        return Err(p.key_error("margin", format!("margin {margin} mm does not fit the page")));
    }
    p.finish(&["size", "landscape", "margin"])?;
    Ok((page, margin))
}

/// Checks that points are within the coordinate limit.
fn checked(item: &Item, key: &str, pts: Vec<Point>) -> Result<Vec<Point>> {
    if let Some(i) = pts.iter().position(|p| p.abs().max_element() > COORDINATE_LIMIT) {
        return Err(
            item.key_error(key, format!("point {} is out of range (at most ±{COORDINATE_LIMIT} mm)", i + 1))
        );
    }
    Ok(pts)
}

fn points(item: &Item, key: &str) -> Result<Vec<Point>> {
    let pts = item.req_points(key)?;
    checked(item, key, pts)
}

fn point(item: &Item, key: &str) -> Result<Point> {
    let p = item.req_point(key)?;
    Ok(checked(item, key, vec![p])?[0])
}

fn positive(item: &Item, key: &str, v: f64) -> Result<f64> {
    if v > 0.0 && v <= COORDINATE_LIMIT {
        Ok(v)
    } else {
        Err(item.key_error(key, format!("expected a positive length up to {COORDINATE_LIMIT} mm, got {v}")))
    }
}

/// Keys every item accepts.
const COMMON: &[&str] = &["type", "pen", "at", "size", "rotate", "transform"];

/// Builds one `[[curve]]` item: its type's geometry in exact Bézier form, its pen and placement.
pub fn build_curve(item: &mut Item) -> Result<SceneItem> {
    let ty = item
        .str("type")?
        .ok_or_else(|| item.error(format!("missing key `type` (one of {})", CURVE_TYPES.join(", "))))?;
    item.label = format!("{} ({ty})", item.label);
    let label = item.label.clone();
    let item = &*item;
    let fail = |m: String| item.error(m);
    let closed = || -> Result<bool> { Ok(item.bool("closed")?.unwrap_or(false)) };
    let (path, keys): (BezierPath, &[&str]) = match ty {
        "polyline" => {
            let mut pts = points(item, "points")?;
            if pts.len() < 2 {
                return Err(item.key_error("points", "a polyline needs at least 2 points"));
            }
            if closed()? && pts.first() != pts.last() {
                pts.push(pts[0]);
            }
            let segs = pts
                .windows(2)
                .map(|w| crate::curve::Segment::Poly(Bezier { points: vec![w[0], w[1]] }))
                .collect();
            (BezierPath::new(segs), &["points", "closed"])
        }
        "bezier" => (Bezier::new(points(item, "points")?).map_err(fail)?.to_bezier(), &["points"]),
        "rational-bezier" => {
            let w = item.numbers("weights")?.ok_or_else(|| item.error("missing key `weights`"))?;
            (
                RationalBezier::new(points(item, "points")?, w).map_err(fail)?.to_bezier(),
                &["points", "weights"],
            )
        }
        "bspline" | "nurbs" => {
            let degree = item.uint("degree")?.unwrap_or(3) as usize;
            let knots = match item.raw("knots") {
                None => KnotSpec::Open,
                Some(v) => match v.get_ref().as_str() {
                    Some("open") => KnotSpec::Open,
                    Some("uniform") => KnotSpec::Uniform,
                    Some(other) => {
                        return Err(item.key_error(
                            "knots",
                            format!("`{other}`: use \"uniform\", \"open\" or a list of numbers"),
                        ))
                    }
                    None => KnotSpec::Explicit(item.numbers("knots")?.unwrap_or_default()),
                },
            };
            let weights = if ty == "nurbs" {
                Some(item.numbers("weights")?.ok_or_else(|| {
                    item.error("missing key `weights` (a NURBS needs one weight per point)")
                })?)
            } else {
                None
            };
            let b = BSpline::new(degree, knots, points(item, "points")?, weights, closed()?).map_err(fail)?;
            (b.to_bezier(), &["degree", "knots", "points", "weights", "closed"])
        }
        "hermite" => {
            let tangents = item.req_points("tangents")?;
            let tangents = checked(item, "tangents", tangents)?;
            (
                Hermite::new(points(item, "points")?, tangents).map_err(fail)?.to_bezier(),
                &["points", "tangents"],
            )
        }
        "cardinal" => {
            let s = item.f64("tension")?.unwrap_or(0.5);
            (
                Cardinal::new(points(item, "points")?, s, closed()?).map_err(fail)?.to_bezier(),
                &["points", "tension", "closed"],
            )
        }
        "catmull-rom" => {
            let a = item.f64("alpha")?.unwrap_or(0.0);
            if !(0.0..=1.0).contains(&a) {
                return Err(item.key_error(
                    "alpha",
                    format!("alpha {a}: use 0 (uniform), 0.5 (centripetal) or 1 (chordal), or between"),
                ));
            }
            (
                CatmullRom::new(points(item, "points")?, a, closed()?).map_err(fail)?.to_bezier(),
                &["points", "alpha", "closed"],
            )
        }
        "kochanek-bartels" => {
            let t = item.f64("tension")?.unwrap_or(0.0);
            let b = item.f64("bias")?.unwrap_or(0.0);
            let c = item.f64("continuity")?.unwrap_or(0.0);
            (
                KochanekBartels::new(points(item, "points")?, t, b, c, closed()?).map_err(fail)?.to_bezier(),
                &["points", "tension", "bias", "continuity", "closed"],
            )
        }
        "beta-spline" => {
            let b1 = item.f64("beta1")?.unwrap_or(1.0);
            let b2 = item.f64("beta2")?.unwrap_or(0.0);
            (
                BetaSpline::new(points(item, "points")?, b1, b2, closed()?).map_err(fail)?.to_bezier(),
                &["points", "beta1", "beta2", "closed"],
            )
        }
        "natural-spline" => (
            NaturalSpline::new(points(item, "points")?, closed()?).map_err(fail)?.to_bezier(),
            &["points", "closed"],
        ),
        "lagrange" => (Lagrange::new(points(item, "points")?).map_err(fail)?.to_bezier(), &["points"]),
        "arc" => {
            let center = point(item, "center")?;
            let radii = match (item.f64("radius")?, item.point("radii")?) {
                (Some(r), None) => Point::splat(positive(item, "radius", r)?),
                (None, Some(r)) => Point::new(positive(item, "radii", r.x)?, positive(item, "radii", r.y)?),
                (Some(_), Some(_)) => return Err(item.error("give `radius` or `radii`, not both")),
                (None, None) => return Err(item.error("missing key `radius` (or `radii` = [rx, ry])")),
            };
            let start = item.req_f64("start")?;
            let end = item.req_f64("end")?;
            if start == end {
                return Err(item.key_error("end", "the arc has no extent: `end` equals `start`"));
            }
            let rot = item.f64("rotation")?.unwrap_or(0.0);
            let arc =
                Arc::new(center, radii, rot.to_radians(), start.to_radians(), (end - start).to_radians())
                    .map_err(fail)?;
            (arc.to_bezier(), &["center", "radius", "radii", "start", "end", "rotation"])
        }
        "circle" => {
            let center = point(item, "center")?;
            let r = positive(item, "radius", item.req_f64("radius")?)?;
            (Arc::circle(center, r).map_err(fail)?.to_bezier(), &["center", "radius"])
        }
        "ellipse" => {
            let center = point(item, "center")?;
            let r = item.point("radii")?.ok_or_else(|| item.error("missing key `radii` = [rx, ry]"))?;
            let radii = Point::new(positive(item, "radii", r.x)?, positive(item, "radii", r.y)?);
            let rot = item.f64("rotation")?.unwrap_or(0.0);
            (
                Arc::ellipse(center, radii, rot.to_radians()).map_err(fail)?.to_bezier(),
                &["center", "radii", "rotation"],
            )
        }
        other => {
            return Err(item.key_error(
                "type",
                format!("unknown curve type `{other}`: use one of {}", CURVE_TYPES.join(", ")),
            ));
        }
    };
    let (pen, placement) = common(item)?;
    let accepted: Vec<&str> = COMMON.iter().chain(keys.iter()).copied().collect();
    item.finish(&accepted)?;
    Ok(SceneItem { label, pen, geometry: Geometry::Curve(path), dimension: None, placement, clip: false })
}

/// Reads `pen` and the placement keys shared by every item.
fn common(item: &Item) -> Result<(u32, Placement)> {
    let pen = item.uint("pen")?.unwrap_or(1);
    if !(1..=255).contains(&pen) {
        return Err(item.key_error("pen", format!("pen {pen}: pens are numbered from 1 to 255")));
    }
    let placement = Placement {
        transform: match item.str("transform")? {
            None => None,
            Some(s) => Some(parse_svg_transform(s).map_err(|m| item.key_error("transform", m))?),
        },
        // A list is a 3D rotation (wireframes read it themselves); a number turns the 2D result.
        rotate: match item.raw("rotate").map(|v| v.get_ref()) {
            Some(DeValue::Array(_)) => None,
            _ => item.f64("rotate")?,
        },
        size: match item.f64("size")? {
            None => None,
            Some(s) => Some(positive(item, "size", s)?),
        },
        at: match item.point("at")? {
            None => None,
            Some(p) => Some(checked(item, "at", vec![p])?[0]),
        },
    };
    Ok((pen as u32, placement))
}

/// Builds one `[[fractal]]` item: generated in unit coordinates, placed by `at` (default: the page's
/// centre) and `size` (its width, default 100 mm).
pub fn build_fractal(item: &mut Item, page: PageSize) -> Result<SceneItem> {
    use crate::fractal::{EscapeTime, Fractal, LSystem, FRACTAL_TYPES};
    let ty = item
        .str("type")?
        .ok_or_else(|| item.error(format!("missing key `type` (one of {})", FRACTAL_TYPES.join(", "))))?;
    item.label = format!("{} ({ty})", item.label);
    let label = item.label.clone();
    let item = &*item;
    let depth = || -> Result<u32> {
        match item.raw("depth") {
            None => Err(item.error("missing key `depth` (a whole number ≥ 0)")),
            Some(_) => match item.f64("depth")? {
                Some(d) if d >= 0.0 && d.fract() == 0.0 && d <= 64.0 => Ok(d as u32),
                Some(d) => {
                    Err(item.key_error("depth", format!("depth {d}: give a whole number from 0 to 64")))
                }
                None => Err(item.key_error("depth", "expected a number")),
            },
        }
    };
    let seed = item.uint("seed")?.unwrap_or(1);
    let budget = item.uint("max_segments")?.map(u128::from).unwrap_or(crate::fractal::DEFAULT_BUDGET);
    let (fractal, keys): (Fractal, &[&str]) = match ty {
        "lsystem" => {
            let axiom =
                item.str("axiom")?.ok_or_else(|| item.error("missing key `axiom` (the starting word)"))?;
            crate::fractal::lsystem::check_word(axiom).map_err(|m| item.key_error("axiom", m))?;
            let rules_item = item
                .table("rules")?
                .ok_or_else(|| item.error("missing key `rules` (a table such as { F = \"F+F-F\" })"))?;
            let mut rules = std::collections::HashMap::new();
            for (k, v) in rules_item_entries(&rules_item)? {
                let mut chars = k.chars();
                let (Some(c), None) = (chars.next(), chars.next()) else {
                    return Err(item.key_error("rules", format!("rule `{k}`: a rule rewrites one symbol")));
                };
                crate::fractal::lsystem::check_word(&c.to_string())
                    .map_err(|m| item.key_error("rules", m))?;
                for (_, w) in &v {
                    crate::fractal::lsystem::check_word(w)
                        .map_err(|m| item.key_error("rules", format!("rule `{k}`: {m}")))?;
                }
                rules.insert(c, v);
            }
            let angle = item.req_f64("angle")?;
            if angle == 0.0 {
                return Err(item.key_error("angle", "the turning angle must not be 0"));
            }
            (
                Fractal::LSystem {
                    system: LSystem { axiom: axiom.into(), rules, angle, depth: depth()?, seed },
                    dimension: None,
                },
                &["axiom", "rules", "angle", "depth", "seed", "max_segments"],
            )
        }
        "ifs" => {
            let initiator = points(item, "initiator")?;
            let generator = points(item, "generator")?;
            if initiator.len() < 2 || generator.len() < 2 {
                return Err(item.error("`initiator` and `generator` need at least 2 points each"));
            }
            // Normalise the generator to run from (0, 0) to (1, 0).
            let (g0, g1) = (generator[0], generator[generator.len() - 1]);
            let d = g1 - g0;
            if d.length() == 0.0 {
                return Err(item.key_error("generator", "the generator must not end where it starts"));
            }
            let inv = 1.0 / d.length_squared();
            let gen: Vec<Point> = generator
                .iter()
                .map(|p| {
                    let q = *p - g0;
                    Point::new((q.x * d.x + q.y * d.y) * inv, (q.y * d.x - q.x * d.y) * inv)
                })
                .collect();
            let lens: Vec<f64> = gen.windows(2).map(|w| w[0].distance(w[1])).collect();
            let dimension = (lens.iter().all(|l| (l - lens[0]).abs() < 1e-12 && *l > 0.0) && lens[0] < 1.0)
                .then(|| (lens.len() as f64).ln() / (1.0 / lens[0]).ln());
            (
                Fractal::InitiatorGenerator { initiator, generator: gen, depth: depth()?, dimension },
                &["initiator", "generator", "depth", "max_segments"],
            )
        }
        "terrain" => {
            let h = item.f64("roughness")?.unwrap_or(0.5);
            if !(h > 0.0 && h < 1.0) {
                return Err(item.key_error(
                    "roughness",
                    format!("roughness {h}: give a number between 0 and 1 (dimension 2 − roughness)"),
                ));
            }
            (
                Fractal::Terrain { depth: depth()?, roughness: h, seed },
                &["depth", "roughness", "seed", "max_segments"],
            )
        }
        "mandelbrot" | "julia" => {
            let julia =
                if ty == "julia" { Some(item.point("c")?.unwrap_or(Point::new(-0.8, 0.156))) } else { None };
            let center = item.point("center")?.unwrap_or(if julia.is_some() {
                Point::ZERO
            } else {
                Point::new(-0.5, 0.0)
            });
            let extent = item.f64("extent")?.unwrap_or(3.0);
            if !(extent > 0.0 && extent < 1e3) {
                return Err(item.key_error("extent", "the window width must be a positive number"));
            }
            let resolution = item.uint("resolution")?.unwrap_or(400) as usize;
            if !(8..=4000).contains(&resolution) {
                return Err(item.key_error("resolution", "give a grid of 8 to 4000 cells a side"));
            }
            let iterations = item.uint("iterations")?.unwrap_or(100) as u32;
            if iterations == 0 || iterations > 100_000 {
                return Err(item.key_error("iterations", "give 1 to 100000 iterations"));
            }
            let levels = item.numbers("levels")?.unwrap_or_else(|| vec![3.0, 5.0, 8.0, 13.0, 21.0]);
            (
                Fractal::EscapeTime(EscapeTime { julia, center, extent, resolution, iterations, levels }),
                &["c", "center", "extent", "resolution", "iterations", "levels", "max_segments"],
            )
        }
        name => match Fractal::named(name, 0) {
            Some(_) => (
                Fractal::named(name, depth()?).unwrap_or(Fractal::Cantor { depth: 0 }),
                &["depth", "max_segments"],
            ),
            None => {
                return Err(item.key_error(
                    "type",
                    format!("unknown fractal type `{name}`: use one of {}", FRACTAL_TYPES.join(", ")),
                ))
            }
        },
    };
    let (pen, mut placement) = common(item)?;
    let accepted: Vec<&str> = COMMON.iter().chain(keys.iter()).chain(["seed"].iter()).copied().collect();
    item.finish(&accepted)?;
    let strokes = fractal.generate(budget).map_err(|m| item.key_error("depth", m))?;
    placement.size = placement.size.or(Some(100.0));
    placement.at = placement.at.or(Some(Point::new(page.width / 2.0, page.height / 2.0)));
    Ok(SceneItem {
        label,
        pen,
        geometry: Geometry::Strokes(strokes),
        dimension: fractal.dimension(),
        placement,
        clip: false,
    })
}

/// The entries of an L-system `rules` table: `F = "word"` or, for stochastic rules,
/// `F = ["word", "word"]` (equal weights) or `F = [[0.7, "word"], [0.3, "word"]]`.
/// One L-system rule: the symbol and its weighted successors.
type Rule = (String, Vec<(f64, String)>);

fn rules_item_entries(rules: &Item) -> Result<Vec<Rule>> {
    let mut out = Vec::new();
    for key in rules.keys() {
        let v = rules.raw(&key).map(|v| v.get_ref());
        let bad =
            || rules.key_error(&key, "expected a word, a list of words, or a list of [weight, word] pairs");
        let alts: Vec<(f64, String)> = match v {
            Some(DeValue::String(s)) => vec![(1.0, s.to_string())],
            Some(DeValue::Array(arr)) if !arr.is_empty() => arr
                .iter()
                .map(|x| match x.get_ref() {
                    DeValue::String(s) => Ok((1.0, s.to_string())),
                    DeValue::Array(pair) if pair.len() == 2 => {
                        let w = match pair[0].get_ref() {
                            DeValue::Integer(i) => i.as_str().parse::<f64>().ok(),
                            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
                            _ => None,
                        };
                        match (w, pair[1].get_ref().as_str()) {
                            (Some(w), Some(s)) if w > 0.0 && w.is_finite() => Ok((w, s.to_string())),
                            _ => Err(bad()),
                        }
                    }
                    _ => Err(bad()),
                })
                .collect::<Result<_>>()?,
            _ => return Err(bad()),
        };
        out.push((key, alts));
    }
    Ok(out)
}

/// Reads one 3D object of a wireframe item: a model with parameters, rotated, scaled and translated.
/// One 3D object: its mesh, and for patch models the patches whose iso-curves are drawn instead of
/// the mesh's edges (the mesh then only hides).
struct WireObject {
    mesh: crate::wire::Mesh,
    patches: Option<(Vec<crate::wire::patch::Patch>, usize, f64)>,
    /// A surface of revolution drawn as exact parallels and meridians: profile, meridians, the
    /// object's transform, and the occluding tessellation's chordal slack.
    lathe: Option<(Vec<glam::DVec2>, usize, glam::DMat4, f64)>,
}

fn wire_object(item: &Item, base_dir: &std::path::Path) -> Result<WireObject> {
    use crate::wire::{primitives as pr, transform as tf};
    use glam::DVec3;
    let model = item.str("model")?.ok_or_else(|| item.error("missing key `model` (cube, box, pyramid, cylinder, cone, sphere, torus, ellipsoid, superellipsoid)"))?;
    let params = item.table("params")?;
    let num = |k: &str, d: f64| -> Result<f64> {
        match &params {
            Some(p) => Ok(p.f64(k)?.unwrap_or(d)),
            None => Ok(d),
        }
    };
    let vec3 = |k: &str, d: DVec3| -> Result<DVec3> {
        match &params {
            Some(p) => match p.numbers(k)? {
                Some(v) if v.len() == 3 => Ok(DVec3::new(v[0], v[1], v[2])),
                Some(_) => Err(p.key_error(k, "expected [x, y, z]")),
                None => Ok(d),
            },
            None => Ok(d),
        }
    };
    let count = |k: &str, d: f64| -> Result<usize> {
        let v = num(k, d)?;
        if !(3.0..=2000.0).contains(&v) {
            return Err(item.key_error("params", format!("`{k}` {v}: give 3 to 2000")));
        }
        Ok(v as usize)
    };
    let pos = |k: &str, d: f64| -> Result<f64> {
        let v = num(k, d)?;
        if !(v > 0.0 && v <= COORDINATE_LIMIT) {
            return Err(item.key_error("params", format!("`{k}` {v}: give a positive size")));
        }
        Ok(v)
    };
    let mut patches: Option<(Vec<crate::wire::patch::Patch>, usize)> = None;
    let mut lathe: Option<(Vec<glam::DVec2>, usize, f64)> = None;
    let mut mesh = match model {
        "cube" => pr::cuboid(DVec3::splat(pos("size", 1.0)?)),
        "box" => {
            let s = vec3("size", DVec3::ONE)?;
            if s.min_element() <= 0.0 {
                return Err(item.key_error("params", "box sizes must be positive"));
            }
            pr::cuboid(s)
        }
        "pyramid" => pr::pyramid(pos("base", 1.0)?, pos("height", 1.0)?),
        "cylinder" => pr::cylinder(pos("radius", 1.0)?, pos("height", 2.0)?, count("segments", 32.0)?),
        "cone" => pr::cone(pos("radius", 1.0)?, pos("height", 2.0)?, count("segments", 32.0)?),
        "sphere" => pr::sphere(pos("radius", 1.0)?, count("segments", 24.0)?, count("rings", 12.0)?),
        "torus" => {
            pr::torus(pos("radius", 2.0)?, pos("tube", 0.5)?, count("segments", 32.0)?, count("rings", 16.0)?)
        }
        "ellipsoid" => {
            let r = vec3("radii", DVec3::ONE)?;
            let mut m = pr::sphere(1.0, count("segments", 24.0)?, count("rings", 12.0)?);
            m.transform(&glam::DMat4::from_scale(r));
            m
        }
        "superellipsoid" => pr::superellipsoid(
            vec3("radii", DVec3::ONE)?,
            pos("e1", 1.0)?,
            pos("e2", 1.0)?,
            count("segments", 24.0)?,
            count("rings", 12.0)?,
        ),
        "teapot" => {
            let p = crate::wire::patch::read_patches(TEAPOT).map_err(|m| item.key_error("model", m))?;
            patches = Some((p, count("segments", 8.0)?));
            crate::wire::Mesh::default()
        }
        "bspline-surface" => {
            let Some(pi) = &params else {
                return Err(item
                    .error("a bspline-surface needs params = { degree = 3, points = [[[x, y, z], …], …] }"));
            };
            let raw = pi
                .raw("points")
                .ok_or_else(|| pi.error("missing key `points` (rows of [x, y, z] control points)"))?;
            let bad =
                || pi.key_error("points", "expected rows of [x, y, z] control points, all rows as long");
            let rows_v = raw.get_ref().as_array().ok_or_else(bad)?;
            let mut grid: Vec<Vec<DVec3>> = Vec::new();
            for row in rows_v.iter() {
                let r = row.get_ref().as_array().ok_or_else(bad)?;
                let mut out = Vec::new();
                for q in r.iter() {
                    let c = q.get_ref().as_array().ok_or_else(bad)?;
                    let nums: Vec<f64> = c
                        .iter()
                        .filter_map(|x| match x.get_ref() {
                            DeValue::Integer(i) => i.as_str().parse::<f64>().ok(),
                            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
                            _ => None,
                        })
                        .filter(|v| v.is_finite())
                        .collect();
                    if nums.len() != 3 {
                        return Err(bad());
                    }
                    out.push(DVec3::new(nums[0], nums[1], nums[2]));
                }
                grid.push(out);
            }
            let cols = grid.first().map(|r| r.len()).unwrap_or(0);
            if grid.len() < 2 || cols < 2 || grid.iter().any(|r| r.len() != cols) {
                return Err(bad());
            }
            let d = pi.f64("degree")?.unwrap_or(3.0);
            if !(1.0..=9.0).contains(&d) || d.fract() != 0.0 {
                return Err(pi.key_error("degree", "give a whole degree from 1 to 9"));
            }
            let (dp, dq) = ((d as usize).min(grid.len() - 1), (d as usize).min(cols - 1));
            let surf = crate::wire::patch::BSplineSurface {
                degree: (dp, dq),
                rows: grid.len(),
                cols,
                ctrl: grid.concat(),
            };
            patches = Some((surf.to_patches(), count("segments", 4.0)?));
            crate::wire::Mesh::default()
        }
        "lathe" | "extrude" => {
            let Some(p) = &params else {
                return Err(item.error(format!(
                    "a {model} needs params = {{ {} }}",
                    if model == "lathe" {
                        "profile = [[r, z], …], segments = 32"
                    } else {
                        "outline = [[x, y], …], height = 1"
                    }
                )));
            };
            if model == "lathe" {
                let prof = p
                    .points("profile")?
                    .ok_or_else(|| p.error("missing key `profile` (a list of [r, z] points, r ≥ 0)"))?;
                if prof.len() < 2 || prof.iter().any(|q| q.x < 0.0 || !q.is_finite()) {
                    return Err(p.key_error("profile", "give at least two [r, z] points with r ≥ 0"));
                }
                let closed = p.bool("closed")?.unwrap_or(false);
                let profile: Vec<glam::DVec2> = prof.iter().map(|q| glam::DVec2::new(q.x, q.y)).collect();
                let meridians = count("segments", 32.0)?;
                if closed {
                    // A closed profile (a torus-like ring) is drawn from its mesh.
                    pr::lathe(&profile, meridians, true)
                } else {
                    // Drawn as exact curves; the mesh, four times finer, only hides.
                    let fine = (meridians * 4).max(64);
                    let rmax = profile.iter().fold(0.0f64, |m, q| m.max(q.x));
                    lathe = Some((
                        profile.clone(),
                        meridians,
                        rmax * (1.0 - (std::f64::consts::PI / fine as f64).cos()) * 8.0,
                    ));
                    pr::lathe(&profile, fine, false)
                }
            } else {
                let out = p
                    .points("outline")?
                    .ok_or_else(|| p.error("missing key `outline` (a closed list of [x, y] points)"))?;
                if out.len() < 3 || out.iter().any(|q| !q.is_finite()) {
                    return Err(p.key_error("outline", "give at least three [x, y] points"));
                }
                // Counter-clockwise outlines make outward faces.
                let area: f64 = (0..out.len()).map(|i| out[i].perp_dot(out[(i + 1) % out.len()])).sum();
                let mut o: Vec<glam::DVec2> = out.iter().map(|q| glam::DVec2::new(q.x, q.y)).collect();
                if area < 0.0 {
                    o.reverse();
                }
                let h = pos("height", 1.0)?;
                let mut m = pr::extrude(&o, h);
                m.transform(&tf::translate(DVec3::new(0.0, 0.0, -h / 2.0)));
                m
            }
        }
        path if path.ends_with(".obj") || path.ends_with(".stl") || path.ends_with(".bpt") => {
            let full = base_dir.join(path);
            let shown = full.display().to_string();
            let data = std::fs::read(&full).map_err(|e| item.key_error("model", format!("{shown}: {e}")))?;
            let r = if path.ends_with(".obj") {
                crate::wire::io::read_obj(&String::from_utf8_lossy(&data))
            } else if path.ends_with(".stl") {
                crate::wire::io::read_stl(&data)
            } else {
                match crate::wire::patch::read_patches(&String::from_utf8_lossy(&data)) {
                    Ok(p) => {
                        patches = Some((p, count("segments", 8.0)?));
                        Ok(crate::wire::Mesh::default())
                    }
                    Err(e) => Err(e),
                }
            };
            r.map_err(|m| item.key_error("model", format!("{shown}: {m}")))?
        }
        other => {
            return Err(item.key_error(
                "model",
                format!("unknown model `{other}`: use a primitive, teapot, or a path to .obj, .stl or .bpt"),
            ))
        }
    };
    if let Some(p) = &params {
        p.finish(&[
            "size", "base", "height", "radius", "tube", "radii", "segments", "rings", "e1", "e2", "profile",
            "closed", "outline", "points", "degree",
        ])?;
    }
    let v3 = |k: &str| -> Result<Option<DVec3>> {
        match item.numbers(k)? {
            Some(v) if v.len() == 3 => Ok(Some(DVec3::new(v[0], v[1], v[2]))),
            Some(_) => Err(item.key_error(k, "expected [x, y, z]")),
            None => Ok(None),
        }
    };
    let mut m = glam::DMat4::IDENTITY;
    if let Some(r) = v3("rotate")? {
        m = tf::rotate_z(r.z) * tf::rotate_y(r.y) * tf::rotate_x(r.x);
    }
    match item.raw("scale").map(|v| v.get_ref()) {
        None => {}
        Some(DeValue::Array(_)) => {
            if let Some(s) = v3("scale")? {
                m = glam::DMat4::from_scale(s) * m;
            }
        }
        Some(_) => {
            let s = item.req_f64("scale")?;
            m = glam::DMat4::from_scale(DVec3::splat(s)) * m;
        }
    }
    if let Some(t) = v3("translate")? {
        m = tf::translate(t) * m;
    }
    let patches = match patches {
        Some((mut ps, steps)) => {
            for p in &mut ps {
                for c in &mut p.ctrl {
                    *c = m.transform_point3(*c);
                }
            }
            let (tess, chord) = crate::wire::patch::tessellate(&ps, (steps * 2).min(64));
            mesh = tess;
            Some((ps, steps, chord))
        }
        None => {
            mesh.transform(&m);
            None
        }
    };
    if mesh.vertices.iter().any(|v| !v.is_finite()) {
        return Err(item.error("the transformed model is not finite"));
    }
    let lathe = lathe.map(|(p, n, slack)| (p, n, m, slack));
    Ok(WireObject { mesh, patches, lathe })
}

/// Builds a `[[wireframe]]` item: one object (`model` …) or several (`objects = [{ model … }, …]`)
/// under one projection, hidden lines removed together, placed on the page by `at` (default the
/// page centre) and `size` (width, default 100 mm). Dashed hidden lines go on the next pen.
pub fn build_wireframe(item: &mut Item, page: PageSize, tolerance: f64) -> Result<Vec<SceneItem>> {
    use crate::wire::{projection as pj, Hidden};
    use glam::DVec3;
    let label = item.label.clone();
    let item = &*item;
    let base_dir =
        std::path::Path::new(item.src().name).parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let mut objects: Vec<WireObject> = Vec::new();
    if let Some(objs) = item.raw("objects") {
        let arr = objs
            .get_ref()
            .as_array()
            .ok_or_else(|| item.key_error("objects", "expected a list of { model = …, … } tables"))?;
        for (k, o) in arr.iter().enumerate() {
            let t = o
                .get_ref()
                .as_table()
                .ok_or_else(|| item.key_error("objects", format!("object {} is not a table", k + 1)))?;
            let sub = Item::new(item.src(), t, format!("{label} object {}", k + 1), o.span().start);
            objects.push(wire_object(&sub, &base_dir)?);
            sub.finish(&["model", "params", "rotate", "scale", "translate"])?;
        }
    } else {
        objects.push(wire_object(item, &base_dir)?);
    }
    let projection = item.str("projection")?.unwrap_or("isometric");
    let proj = match projection {
        "front" => pj::front(),
        "top" => pj::top(),
        "side" => pj::side(),
        "isometric" => pj::isometric(),
        "dimetric" => pj::dimetric(),
        "trimetric" => pj::trimetric(item.f64("turn")?.unwrap_or(30.0), item.f64("tilt")?.unwrap_or(20.0)),
        "cavalier" => pj::cavalier(item.f64("angle")?.unwrap_or(45.0)),
        "cabinet" => pj::cabinet(item.f64("angle")?.unwrap_or(45.0)),
        "oblique" => pj::oblique(item.f64("angle")?.unwrap_or(45.0), item.f64("factor")?.unwrap_or(0.5)),
        "perspective" => {
            let cam = item.table("camera")?.ok_or_else(|| item.error("a perspective needs `camera = { eye = [x, y, z], target = [x, y, z], up = [0, 0, 1], fov = 40 }`"))?;
            let v = |k: &str, d: Option<DVec3>| -> Result<DVec3> {
                match cam.numbers(k)? {
                    Some(v) if v.len() == 3 => Ok(DVec3::new(v[0], v[1], v[2])),
                    Some(_) => Err(cam.key_error(k, "expected [x, y, z]")),
                    None => d.ok_or_else(|| cam.error(format!("missing key `{k}`"))),
                }
            };
            // `vanishing = 1 | 2 | 3` places the camera for a one-, two- or three-point perspective
            // of the objects' bounding box (looking along y; level at a vertical edge; from above a
            // corner), `distance` away (default three times the box's radius).
            let (eye, target) = match cam.f64("vanishing")? {
                Some(k) => {
                    let (lo, hi) =
                        objects.iter().flat_map(|o| o.mesh.vertices.iter()).fold(
                            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                            |(a, b), v| (a.min(*v), b.max(*v)),
                        );
                    let c = (lo + hi) / 2.0;
                    let r = ((hi - lo).length() / 2.0).max(1e-9);
                    let d = cam.f64("distance")?.unwrap_or(3.0 * r);
                    let dir = match k as i64 {
                        1 => DVec3::new(0.0, -1.0, 0.0),
                        2 => DVec3::new(1.0, -1.0, 0.0).normalize(),
                        3 => DVec3::new(1.0, -1.0, 1.0).normalize(),
                        _ => return Err(cam.key_error("vanishing", "give 1, 2 or 3 vanishing points")),
                    };
                    (c + dir * d, c)
                }
                None => (v("eye", None)?, v("target", Some(DVec3::ZERO))?),
            };
            let up = v("up", Some(DVec3::Z))?;
            let fov = cam.f64("fov")?.unwrap_or(40.0);
            cam.finish(&["eye", "target", "up", "fov", "vanishing", "distance"])?;
            let p = pj::perspective(eye, target, up, fov).map_err(|m| item.key_error("camera", m))?;
            // The eye inside an object sees nothing sensible: refuse with a clear message.
            for m in &objects {
                if inside_closed(&m.mesh, eye) {
                    return Err(item.key_error("camera", "the eye is inside an object: move it outside"));
                }
            }
            p
        }
        "multiview" => pj::front(),
        other => return Err(item.key_error("projection", format!("unknown projection `{other}`"))),
    };
    let hidden = match item.str("hidden")?.unwrap_or("remove") {
        "show" => Hidden::Show,
        "remove" => Hidden::Remove,
        "dashed" => Hidden::Dashed,
        other => return Err(item.key_error("hidden", format!("`{other}`: use show, remove or dashed"))),
    };
    let (pen, mut placement) = common(item)?;
    item.finish(&[
        "model",
        "params",
        "rotate",
        "scale",
        "translate",
        "objects",
        "projection",
        "camera",
        "hidden",
        "pen",
        "at",
        "size",
        "transform",
        "turn",
        "tilt",
        "angle",
        "factor",
    ])?;
    let size_mm = placement.size.unwrap_or(100.0);
    let view = |p: &crate::wire::Projection| -> crate::wire::Lines {
        let meshes: Vec<crate::wire::Mesh> = objects.iter().map(|o| o.mesh.clone()).collect();
        let draw: Vec<bool> = objects.iter().map(|o| o.patches.is_none() && o.lathe.is_none()).collect();
        // Iso-curves within the page tolerance: the image's width maps to `size` mm.
        let (lo, hi) = meshes
            .iter()
            .flat_map(|m| m.vertices.iter())
            .filter_map(|v| p.project(*v))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q.0), b.max(q.0)));
        let tol_img = tolerance * ((hi - lo).max(1e-12) / size_mm);
        let curves: Vec<crate::wire::Curve3> = objects
            .iter()
            .filter_map(|o| o.patches.as_ref())
            .flat_map(|(ps, lines, chord)| {
                crate::wire::patch::iso_curves(ps, p, *lines, tol_img, 2.0 * chord)
            })
            .chain(objects.iter().filter_map(|o| o.lathe.as_ref()).flat_map(|(prof, n, xf, slack)| {
                crate::wire::patch::lathe_curves(prof, *n, xf, p, tol_img, *slack)
            }))
            .collect();
        crate::wire::hidden_lines_with(&meshes, &draw, &curves, p, hidden)
    };
    let lines = if projection == "multiview" { multiview(&view) } else { view(&proj) };
    // Dashes of 1 mm on the page: the image's width maps to `size` mm.
    let image_width = lines
        .visible
        .iter()
        .chain(&lines.hidden)
        .flat_map(|s| [s[0].x, s[1].x])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let dash_len = (image_width.1 - image_width.0).max(1e-9) / placement.size.unwrap_or(100.0);
    let to_strokes = |segs: &[[glam::DVec2; 2]], dashed: bool| -> Vec<Polyline> {
        let mut v: Vec<Polyline> = segs
            .iter()
            .map(|s| Polyline::new(vec![Point::new(s[0].x, -s[0].y), Point::new(s[1].x, -s[1].y)]))
            .collect();
        v = crate::ops::merge::merge_strokes(v, 0.0);
        if dashed {
            v = v.iter().flat_map(|p| dash(p, dash_len)).collect();
        }
        v
    };
    let visible = to_strokes(&lines.visible, false);
    let hidden_strokes = to_strokes(&lines.hidden, true);
    placement.size = placement.size.or(Some(100.0));
    placement.at = placement.at.or(Some(Point::new(page.width / 2.0, page.height / 2.0)));
    // One placement for both (the hidden lines use the visible ones' bounds, or their own if none).
    let all: Vec<Polyline> = visible.iter().chain(hidden_strokes.iter()).cloned().collect();
    let t = placement.affine(
        || all.iter().fold(Rect::EMPTY, |r, p| r.union(&p.bounds())),
        |a| {
            all.iter().fold(Rect::EMPTY, |r, p| {
                let mut q = p.clone();
                q.transform(&a);
                r.union(&q.bounds())
            })
        },
    );
    let fixed = Placement { transform: Some(t), rotate: None, size: None, at: None };
    let mut out = vec![SceneItem {
        label: label.clone(),
        pen,
        geometry: Geometry::Strokes(visible),
        dimension: None,
        placement: fixed.clone(),
        clip: true,
    }];
    if !hidden_strokes.is_empty() {
        out.push(SceneItem {
            label: format!("{label} hidden"),
            pen: pen + 1,
            geometry: Geometry::Strokes(hidden_strokes),
            dimension: None,
            placement: fixed,
            clip: true,
        });
    }
    Ok(out)
}

/// The Utah teapot's 32 bicubic patches (Newell's data), shipped so `model = "teapot"` works anywhere.
const TEAPOT: &str = include_str!("../../examples/teapot.bpt");

/// The engineering sheet of third-angle projection: the front view, the top view above it and the
/// right side view to its right, each with its own hidden-line removal, 10 % of the object's size
/// apart.
fn multiview(view: &dyn Fn(&crate::wire::Projection) -> crate::wire::Lines) -> crate::wire::Lines {
    use crate::wire::projection as pj;
    use glam::DVec2;
    let views = [pj::front(), pj::top(), pj::side()];
    let results: Vec<crate::wire::Lines> = views.iter().map(view).collect();
    let bounds = |l: &crate::wire::Lines| {
        l.visible
            .iter()
            .chain(&l.hidden)
            .flat_map(|s| s.iter())
            .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            })
    };
    let (f_lo, f_hi) = bounds(&results[0]);
    let (t_lo, _) = bounds(&results[1]);
    let (s_lo, _) = bounds(&results[2]);
    let gap = 0.1 * (f_hi - f_lo).max_element().max(1e-9);
    // Top view above the front view (same x), side view right of it (same y).
    let offsets =
        [DVec2::ZERO, DVec2::new(0.0, f_hi.y + gap - t_lo.y), DVec2::new(f_hi.x + gap - s_lo.x, 0.0)];
    let mut out = crate::wire::Lines::default();
    for (l, o) in results.iter().zip(offsets) {
        out.visible.extend(l.visible.iter().map(|s| [s[0] + o, s[1] + o]));
        out.hidden.extend(l.hidden.iter().map(|s| [s[0] + o, s[1] + o]));
        out.edges_considered += l.edges_considered;
    }
    out
}

/// Dashes a stroke: pieces of `dash` (in the stroke's own units) with equal gaps.
fn dash(p: &Polyline, dash: f64) -> Vec<Polyline> {
    let total = p.length();
    if total <= 0.0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut s = 0.0;
    while s < total {
        let e = (s + dash).min(total);
        out.push(Polyline::new(vec![point_at(p, s), point_at(p, e)]));
        s += 2.0 * dash;
    }
    out
}

fn point_at(p: &Polyline, s: f64) -> Point {
    let mut acc = 0.0;
    for w in p.points.windows(2) {
        let l = w[0].distance(w[1]);
        if acc + l >= s {
            return w[0].lerp(w[1], if l > 0.0 { (s - acc) / l } else { 0.0 });
        }
        acc += l;
    }
    *p.points.last().unwrap_or(&Point::ZERO)
}

/// Whether `p` is inside a closed mesh (ray parity along a skewed direction).
fn inside_closed(m: &crate::wire::Mesh, p: glam::DVec3) -> bool {
    if m.check().boundary_edges != 0 {
        return false;
    }
    let dir = glam::DVec3::new(0.5773, 0.5774, 0.5771).normalize();
    let mut hits = 0;
    for f in &m.faces {
        for k in 1..f.len().saturating_sub(1) {
            let (a, b, c) =
                (m.vertices[f[0] as usize], m.vertices[f[k] as usize], m.vertices[f[k + 1] as usize]);
            let (e1, e2) = (b - a, c - a);
            let h = dir.cross(e2);
            let det = e1.dot(h);
            if det.abs() < 1e-15 {
                continue;
            }
            let s = p - a;
            let u = s.dot(h) / det;
            let q = s.cross(e1);
            let v = dir.dot(q) / det;
            let t = e2.dot(q) / det;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 {
                hits += 1;
            }
        }
    }
    hits % 2 == 1
}
