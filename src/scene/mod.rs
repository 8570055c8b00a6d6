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
    /// The exact geometry in its own coordinates, before placement.
    pub path: BezierPath,
    /// Where it goes on the page.
    pub placement: Placement,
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
        for kind in ["fractal", "wireframe", "svg"] {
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
            let path = item.placed(&mut flattener);
            let mut pl = Polyline::default();
            flattener.flatten_path_into(&path, &mut pl.points);
            if !pl.is_finite() {
                return Err(Error::input(format!("{}: the placed curve is not finite", item.label)));
            }
            drawing.add(item.pen, pl);
        }
        Ok(drawing)
    }
}

impl SceneItem {
    /// The item's exact geometry moved to its place on the page.
    pub fn placed(&self, flattener: &mut Flattener) -> BezierPath {
        let mut path = self.path.clone();
        let p = &self.placement;
        if let Some(t) = p.transform {
            path.transform(&t);
        }
        if p.rotate.is_none() && p.size.is_none() && p.at.is_none() {
            return path;
        }
        let bounds = |path: &BezierPath, f: &mut Flattener| -> Rect {
            let mut pts = Vec::new();
            f.flatten_path_into(path, &mut pts);
            Polyline::new(pts).bounds()
        };
        if let Some(deg) = p.rotate {
            let c = bounds(&path, flattener).center();
            path.transform(&rotate_about(c, deg));
        }
        let b = bounds(&path, flattener);
        let c = b.center();
        let scale = match p.size {
            Some(s) if b.width() > 0.0 => s / b.width(),
            _ => 1.0,
        };
        let target = p.at.unwrap_or(c);
        path.transform(
            &(Affine::from_translation(target)
                * Affine::from_scale(Point::splat(scale))
                * Affine::from_translation(-c)),
        );
        path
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
    let pen = item.uint("pen")?.unwrap_or(1);
    if !(1..=255).contains(&pen) {
        return Err(item.key_error("pen", format!("pen {pen}: pens are numbered from 1 to 255")));
    }
    let placement = Placement {
        transform: match item.str("transform")? {
            None => None,
            Some(s) => Some(parse_svg_transform(s).map_err(|m| item.key_error("transform", m))?),
        },
        rotate: item.f64("rotate")?,
        size: match item.f64("size")? {
            None => None,
            Some(s) => Some(positive(item, "size", s)?),
        },
        at: match item.point("at")? {
            None => None,
            Some(p) => Some(checked(item, "at", vec![p])?[0]),
        },
    };
    let accepted: Vec<&str> = COMMON.iter().chain(keys.iter()).copied().collect();
    item.finish(&accepted)?;
    Ok(SceneItem { label, pen: pen as u32, path, placement })
}
