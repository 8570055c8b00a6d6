//! Circular and elliptical arcs, circles and ellipses, in centre form and in SVG's endpoint form.

use super::{BezierPath, Curve, RationalBezier, Segment};
use crate::geom::{Affine, Point};
use std::f64::consts::{PI, TAU};

/// An elliptical arc in centre form: `c + R(rotation)·(rx·cos θ, ry·sin θ)` for `θ` from `start` over
/// `sweep` (radians; positive angles turn clockwise on the page, whose y axis points down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arc {
    /// Centre.
    pub center: Point,
    /// Radii along the ellipse's own axes.
    pub radii: Point,
    /// Rotation of the ellipse's x axis, radians.
    pub rotation: f64,
    /// Start angle, radians.
    pub start: f64,
    /// Signed sweep, radians (±2π for a full ellipse).
    pub sweep: f64,
}

impl Arc {
    /// A checked arc: finite values, positive radii.
    pub fn new(center: Point, radii: Point, rotation: f64, start: f64, sweep: f64) -> Result<Arc, String> {
        if !(center.is_finite()
            && radii.is_finite()
            && rotation.is_finite()
            && start.is_finite()
            && sweep.is_finite())
        {
            return Err("arc values must be finite numbers".into());
        }
        if radii.x <= 0.0 || radii.y <= 0.0 {
            return Err(format!("radii must be positive, got [{}, {}]", radii.x, radii.y));
        }
        Ok(Arc { center, radii, rotation, start, sweep })
    }

    /// A full circle, starting at angle 0 and turning clockwise on the page.
    pub fn circle(center: Point, radius: f64) -> Result<Arc, String> {
        Arc::new(center, Point::splat(radius), 0.0, 0.0, TAU)
    }

    /// A full ellipse.
    pub fn ellipse(center: Point, radii: Point, rotation: f64) -> Result<Arc, String> {
        Arc::new(center, radii, rotation, 0.0, TAU)
    }

    /// The map from the unit circle to this ellipse.
    fn map(&self) -> Affine {
        Affine::from_translation(self.center)
            * Affine::from_angle(self.rotation)
            * Affine::from_scale(self.radii)
    }

    /// The angle at parameter `t ∈ [0, 1]`.
    fn angle(&self, t: f64) -> f64 {
        self.start + self.sweep * t
    }
}

impl Curve for Arc {
    fn domain(&self) -> (f64, f64) {
        (0.0, 1.0)
    }
    fn eval(&self, t: f64) -> Point {
        let a = self.angle(t);
        self.map().transform_point2(Point::new(a.cos(), a.sin()))
    }
    fn deriv(&self, t: f64) -> Point {
        let a = self.angle(t);
        self.map().transform_vector2(Point::new(-a.sin(), a.cos()) * self.sweep)
    }
    /// Exact conic pieces of at most 90° of the unit circle, mapped affinely (rational Bézier form is
    /// affinely invariant, so the ellipse is exact too).
    fn to_bezier(&self) -> BezierPath {
        let mut path = BezierPath::new(
            RationalBezier::circle_arc(Point::ZERO, 1.0, self.start, self.sweep)
                .into_iter()
                .map(Segment::Rational)
                .collect(),
        );
        path.transform(&self.map());
        // A full turn ends exactly where it starts.
        if (self.sweep.abs() - TAU).abs() < 1e-12 {
            if let (Some(start), Some(Segment::Rational(last))) = (path.start(), path.segments.last_mut()) {
                if let Some(p) = last.points.last_mut() {
                    *p = start;
                }
            }
        }
        path
    }
}

/// An arc in SVG's endpoint form (`A rx ry x-axis-rotation large-arc-flag sweep-flag x y`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SvgArc {
    /// Start point.
    pub from: Point,
    /// End point.
    pub to: Point,
    /// Radii (signs ignored; scaled up if too small, as SVG specifies).
    pub radii: Point,
    /// Rotation of the x axis, degrees.
    pub rotation_deg: f64,
    /// Take the arc of more than 180°.
    pub large_arc: bool,
    /// Sweep in the positive-angle direction (clockwise on a y-down page).
    pub sweep: bool,
}

impl SvgArc {
    /// The centre form (SVG 1.1 implementation notes F.6.5–F.6.6); `None` when SVG draws a straight
    /// line instead (a zero radius) or nothing (coincident end points).
    pub fn to_arc(&self) -> Option<Arc> {
        if self.from == self.to {
            return None;
        }
        let (mut rx, mut ry) = (self.radii.x.abs(), self.radii.y.abs());
        if rx == 0.0 || ry == 0.0 || !rx.is_finite() || !ry.is_finite() {
            return None;
        }
        let phi = self.rotation_deg.to_radians();
        let (s, c) = phi.sin_cos();
        let d = (self.from - self.to) * 0.5;
        let x1p = c * d.x + s * d.y;
        let y1p = -s * d.x + c * d.y;
        let lambda = (x1p * x1p) / (rx * rx) + (y1p * y1p) / (ry * ry);
        if lambda > 1.0 {
            let k = lambda.sqrt();
            rx *= k;
            ry *= k;
        }
        let num = rx * rx * ry * ry - rx * rx * y1p * y1p - ry * ry * x1p * x1p;
        let den = rx * rx * y1p * y1p + ry * ry * x1p * x1p;
        let mut coef = if den > 0.0 { (num / den).max(0.0).sqrt() } else { 0.0 };
        if self.large_arc == self.sweep {
            coef = -coef;
        }
        let cxp = coef * rx * y1p / ry;
        let cyp = -coef * ry * x1p / rx;
        let mid = (self.from + self.to) * 0.5;
        let center = Point::new(c * cxp - s * cyp + mid.x, s * cxp + c * cyp + mid.y);
        let angle = |ux: f64, uy: f64, vx: f64, vy: f64| (ux * vy - uy * vx).atan2(ux * vx + uy * vy);
        let theta1 = angle(1.0, 0.0, (x1p - cxp) / rx, (y1p - cyp) / ry);
        let mut dtheta = angle((x1p - cxp) / rx, (y1p - cyp) / ry, (-x1p - cxp) / rx, (-y1p - cyp) / ry);
        if !self.sweep && dtheta > 0.0 {
            dtheta -= TAU;
        } else if self.sweep && dtheta < 0.0 {
            dtheta += TAU;
        }
        if dtheta.abs() < 1e-300 {
            return None;
        }
        let _ = PI;
        Arc::new(center, Point::new(rx, ry), phi, theta1, dtheta).ok()
    }

    /// The Bézier form, ending exactly at `to`; a straight line where SVG draws one.
    pub fn to_bezier(&self) -> BezierPath {
        match self.to_arc() {
            Some(arc) => {
                let mut path = arc.to_bezier();
                if let Some(first) = path.segments.first_mut() {
                    set_end(first, true, self.from);
                }
                if let Some(last) = path.segments.last_mut() {
                    set_end(last, false, self.to);
                }
                path
            }
            None if self.from == self.to => BezierPath::default(),
            None => BezierPath::new(vec![Segment::Poly(super::Bezier { points: vec![self.from, self.to] })]),
        }
    }
}

fn set_end(seg: &mut Segment, first: bool, p: Point) {
    let pts = match seg {
        Segment::Poly(b) => &mut b.points,
        Segment::Rational(r) => &mut r.points,
    };
    if first {
        pts[0] = p;
    } else if let Some(l) = pts.last_mut() {
        *l = p;
    }
}
