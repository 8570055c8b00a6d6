//! Scene files (docs/scenes.md, a contract): a TOML page of curves, fractals, wireframes, SVG files and
//! text turned into a [`Drawing`].
//!
//! Reading is one mechanism for every item: [`reader::Item`] hands out typed values by key, remembers
//! each value's line, and reports unknown keys; each item type is one arm of [`build_curve`] that
//! names the keys it reads. Adding a type is adding an arm.

mod curve_item;
mod fractal_item;
pub mod reader;
mod svg_item;
mod text_item;
mod wireframe_item;

pub use curve_item::build_curve;
pub use fractal_item::build_fractal;
pub use text_item::build_text;
pub use wireframe_item::build_wireframe;

use crate::curve::{
    Arc, BSpline, BetaSpline, Bezier, BezierPath, Cardinal, CatmullRom, Curve, Flattener, Hermite, KnotSpec,
    KochanekBartels, Lagrange, NaturalSpline, RationalBezier,
};
use crate::error::{Error, Result};
use crate::geom::{parse_svg_transform, rotate_about, Affine, Drawing, PageSize, Point, Polyline, Rect};
use reader::{Item, Source};
use std::path::Path;
use toml::de::{DeTable, DeValue};

/// The default tolerance, mm on the page (two HP-GL plotter units).
pub const DEFAULT_TOLERANCE: f64 = 0.05;
/// The accepted range of tolerances, mm.
pub const TOLERANCE_RANGE: (f64, f64) = (0.001, 10.0);
pub use crate::geom::COORDINATE_LIMIT;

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
    /// Warnings found while reading, each naming its item and line (text with glyphs the font
    /// lacks, for example).
    pub warnings: Vec<String>,
    /// How text is drawn when rendered (`--text`): that of `[[svg]]` items, and labels for
    /// `[[text]]` items with `native` (set it with [`Scene::set_text_mode`]).
    pub svg_text: crate::input::svg::TextMode,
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
    /// A 3D wireframe, projected and drawn at render time at the render tolerance; its hidden
    /// lines (`hidden = "dashed"`) go on the next pen.
    Wireframe(std::sync::Arc<wireframe_item::Wireframe>),
    /// An SVG file, read at render time at the render tolerance; its layers go on `pen`, `pen + 1`, ….
    Svg(std::sync::Arc<svg_item::SvgItem>),
    /// Text, set when the scene is read (along its path, flattened again if the render tolerance
    /// differs).
    Text(std::sync::Arc<text_item::TextItem>),
}

/// How an item is placed on the page (docs/scenes.md): `transform`, then `rotate` about the item's centre,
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

/// Options for reading a scene.
#[derive(Clone, Debug, Default)]
pub struct SceneOptions {
    /// Let items name files outside the scene's folder (models, SVG files). Off by default, so a
    /// scene received from someone else reads nothing but what sits beside it.
    pub allow_outside_files: bool,
    /// How `[[svg]]` items draw dashed strokes unless an item says (`dashes` key).
    pub svg_dashes: crate::input::DashMode,
    /// Whether `[[svg]]` items' fills hide what they cover unless an item says (`occlude` key; off
    /// by default).
    pub svg_occlude: bool,
}

/// The largest file a scene item may name (a model or an SVG), bytes.
pub const MAX_ITEM_FILE_BYTES: u64 = 64 << 20;

/// Reads a file named by key `key` of a scene item: relative to the scene's folder, and, unless the
/// scene was read with [`SceneOptions::allow_outside_files`], inside that folder (after resolving
/// `..` and links), a regular file, and within [`MAX_ITEM_FILE_BYTES`].
pub(crate) fn read_item_file(item: &Item, key: &str, rel: &str) -> Result<(Vec<u8>, std::path::PathBuf)> {
    let src = item.src();
    let base = match Path::new(src.name).parent() {
        Some(p) if !p.as_os_str().is_empty() && src.name != "-" => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let full = base.join(rel);
    let shown = full.display().to_string();
    let canon = full.canonicalize().map_err(|e| item.key_error(key, Error::io(&shown, &e).message))?;
    if !src.allow_outside {
        let inside = base.canonicalize().map(|b| canon.starts_with(b)).unwrap_or(false);
        if !inside {
            return Err(item.key_error(
                key,
                format!("{rel} is outside the scene's folder: move it beside the scene, or pass --allow-outside-files"),
            ));
        }
    }
    let data = crate::input::file::read_file(&canon, &shown, MAX_ITEM_FILE_BYTES)
        .map_err(|e| item.key_error(key, e.message))?;
    Ok((data, full))
}

impl Scene {
    /// Parses a scene; `name` is used in messages and its folder holds the files items name.
    ///
    /// ```
    /// // A cube under an isometric projection, hidden edges removed: 9 of its 12 edges are seen.
    /// let scene = penplot::scene::Scene::parse(
    ///     "[[wireframe]]\nmodel = \"cube\"\nprojection = \"isometric\"\nat = [100, 100]\nsize = 50\n",
    ///     "cube.toml",
    /// )?;
    /// let d = scene.render(None)?;
    /// let segments: usize = d.paths().map(|p| p.points.len() - 1).sum();
    /// assert_eq!(segments, 9);
    /// # Ok::<(), penplot::Error>(())
    /// ```
    pub fn parse(text: &str, name: &str) -> Result<Scene> {
        Scene::parse_with(text, name, &SceneOptions::default())
    }

    /// [`Scene::parse`] with options.
    pub fn parse_with(text: &str, name: &str, opts: &SceneOptions) -> Result<Scene> {
        let src = Source {
            name,
            text,
            allow_outside: opts.allow_outside_files,
            svg_dashes: opts.svg_dashes,
            svg_occlude: opts.svg_occlude,
        };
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
        // Every kind of item, read in one loop; the items are kept in file order across kinds (a
        // `--no-optimize` plot draws them as the file lists them).
        type Build<'b> = &'b dyn Fn(&mut Item, PageSize) -> Result<SceneItem>;
        let kinds: [(&str, Build); 5] = [
            ("curve", &|i, _| build_curve(i)),
            ("fractal", &build_fractal),
            ("wireframe", &build_wireframe),
            ("svg", &svg_item::build_svg),
            ("text", &|i, _| build_text(i, tolerance)),
        ];
        let mut items: Vec<(usize, SceneItem)> = Vec::new();
        for (kind, build) in kinds {
            let Some(v) = top.raw(kind) else { continue };
            let arr = as_tables(v.get_ref()).ok_or_else(|| {
                src.error(v.span().start, format!("`{kind}` must be written as [[{kind}]] tables"))
            })?;
            for (i, t) in arr.into_iter().enumerate() {
                let start = table_start(text, kind, i).unwrap_or(t.1);
                let mut item = Item::new(&src, t.0, format!("{kind} #{}", i + 1), start);
                items.push((start, build(&mut item, page)?));
            }
        }
        items.sort_by_key(|(start, _)| *start);
        let items: Vec<SceneItem> = items.into_iter().map(|(_, item)| item).collect();
        top.finish(&["tolerance", "page", "curve", "fractal", "wireframe", "svg", "text"])?;
        let warnings = items
            .iter()
            .filter_map(|i| match &i.geometry {
                Geometry::Text(t) => Some(t.warnings.iter().cloned()),
                _ => None,
            })
            .flatten()
            .collect();
        Ok(Scene { page, margin, tolerance, items, warnings, svg_text: Default::default() })
    }

    /// Sets how text is drawn (`--text`); for labels (`native`), adds the warnings of the text
    /// items that cannot all be labels, each naming its item.
    pub fn set_text_mode(&mut self, mode: crate::input::svg::TextMode) {
        self.svg_text = mode;
        if mode != crate::input::svg::TextMode::Native {
            return;
        }
        for item in &self.items {
            if let Geometry::Text(text) = &item.geometry {
                if let Ok(set) = text.labels(self.tolerance) {
                    self.warnings.extend(set.warnings.into_iter().map(|w| format!("{}: {w}", item.label)));
                }
            }
        }
    }

    /// Reads and parses a scene file.
    pub fn load(path: &str) -> Result<Scene> {
        let bytes =
            crate::input::file::read_file(Path::new(path), path, crate::input::file::MAX_INPUT_BYTES)?;
        let text = String::from_utf8(bytes)
            .map_err(|_| Error::input(format!("{path}: not a text file (a scene is UTF-8 TOML)")))?;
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
                Geometry::Wireframe(w) => {
                    let (visible, hidden) = w.strokes(tol)?;
                    let page_rect = self.page.rect();
                    for (pen, strokes) in [(item.pen, visible), (item.pen + 1, hidden)] {
                        for s in strokes {
                            let mut pieces = Vec::new();
                            crate::ops::clip::clip_polyline(&s, &page_rect, &mut pieces);
                            for p in pieces {
                                drawing.add(pen, p);
                            }
                        }
                    }
                }
                Geometry::Svg(svg) => {
                    for (pen, s) in svg.strokes(tol, item.pen, self.svg_text)? {
                        drawing.add(pen, s);
                    }
                }
                Geometry::Text(text) if self.svg_text == crate::input::svg::TextMode::Native => {
                    let set = text
                        .labels(tol)
                        .map_err(|e| Error::input(format!("{}: {}", item.label, e.message)))?;
                    for s in set.strokes {
                        drawing.add(item.pen, s);
                    }
                    drawing.layer_mut(item.pen).labels.extend(set.labels);
                }
                Geometry::Text(text) => {
                    for s in text
                        .strokes(tol)
                        .map_err(|e| Error::input(format!("{}: {}", item.label, e.message)))?
                    {
                        drawing.add(item.pen, s);
                    }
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

/// Checks a tolerance against [`TOLERANCE_RANGE`], saying the range when it is outside.
pub fn check_tolerance(t: f64) -> std::result::Result<f64, String> {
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
