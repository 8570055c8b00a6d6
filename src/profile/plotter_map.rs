//! The page → plotter mapping: millimetres on the page (origin top-left, y down) to plotter units
//! (origin and axis direction from the profile), with the paper's rotation and hard-clip range.

use crate::geom::{PageSize, Point, Rect};
use crate::profile::{Paper, Profile};

/// Maps page millimetres to plotter units for one paper of one device.
///
/// The plottable area is the paper's hard-clip range. The page is centred on it (as a sheet is centred
/// over the plotter's hard-clip area); a page of exactly the area's size therefore lands with its
/// corners on the hard-clip corners. A page whose orientation differs from the area's (portrait page,
/// landscape-loaded paper) is turned a quarter turn counter-clockwise, so nothing is mirrored.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotterMap {
    unit: f64,
    x_range: [i64; 2],
    y_range: [i64; 2],
    y_up: bool,
    rotated: bool,
    /// Offset of the page's origin from the area's top-left corner, in area mm (along x, down).
    offset: Point,
}

impl PlotterMap {
    /// The mapping for `page` drawn on `paper` of `profile`.
    pub fn new(profile: &Profile, paper: &Paper, page: PageSize) -> PlotterMap {
        let unit = profile.unit_mm;
        let w = (paper.x_range[1] - paper.x_range[0]) as f64 * unit;
        let h = (paper.y_range[1] - paper.y_range[0]) as f64 * unit;
        let rotated = page.is_portrait() != (h > w) && page.width != page.height;
        let (pw, ph) = if rotated { (page.height, page.width) } else { (page.width, page.height) };
        PlotterMap {
            unit,
            x_range: paper.x_range,
            y_range: paper.y_range,
            y_up: profile.y_up,
            rotated,
            // Centred on the area; for a centre-origin (drum) device the ranges are symmetric about
            // 0 already, so the same formula holds.
            offset: Point::new((w - pw) / 2.0, (h - ph) / 2.0),
        }
    }

    /// The plotter unit in mm.
    pub fn unit(&self) -> f64 {
        self.unit
    }

    /// Plotter coordinates (fractional units) of a page point.
    pub fn to_device(&self, p: Point) -> Point {
        // Page → area mm (x along plotter x, d measured down from the area's top edge).
        let (ax, ad) = if self.rotated {
            // Quarter turn: page right → plotter up, page down → plotter right.
            (p.y + self.offset.x, self.area_h() - (p.x + self.offset.y))
        } else {
            (p.x + self.offset.x, p.y + self.offset.y)
        };
        let x = self.x_range[0] as f64 + ax / self.unit;
        let y = if self.y_up {
            self.y_range[1] as f64 - ad / self.unit
        } else {
            self.y_range[0] as f64 + ad / self.unit
        };
        Point::new(x, y)
    }

    /// The page point of plotter coordinates (the inverse of [`PlotterMap::to_device`]).
    pub fn to_page(&self, d: Point) -> Point {
        let ax = (d.x - self.x_range[0] as f64) * self.unit;
        let ad = if self.y_up {
            (self.y_range[1] as f64 - d.y) * self.unit
        } else {
            (d.y - self.y_range[0] as f64) * self.unit
        };
        if self.rotated {
            Point::new(self.area_h() - ad - self.offset.y, ax - self.offset.x)
        } else {
            Point::new(ax - self.offset.x, ad - self.offset.y)
        }
    }

    fn area_h(&self) -> f64 {
        (self.y_range[1] - self.y_range[0]) as f64 * self.unit
    }

    /// The hard-clip area in page coordinates: what lies outside is never sent.
    pub fn clip_rect(&self) -> Rect {
        let a = self.to_page(Point::new(self.x_range[0] as f64, self.y_range[0] as f64));
        let b = self.to_page(Point::new(self.x_range[1] as f64, self.y_range[1] as f64));
        Rect::from_corners(a, b)
    }

    /// The hard-clip range `[x0, x1] × [y0, y1]` in plotter units.
    pub fn ranges(&self) -> ([i64; 2], [i64; 2]) {
        (self.x_range, self.y_range)
    }

    /// Whether the page is turned a quarter turn on the paper.
    pub fn is_rotated(&self) -> bool {
        self.rotated
    }
}
