//! Every curve family of the course material, each convertible exactly to (rational) Bézier form, and
//! the one flattener that turns Bézier form into polylines within a guaranteed tolerance.
//!
//! The pipeline for a curve is always the same: a family type (B-spline, Hermite, cardinal, …) converts
//! itself exactly into a [`BezierPath`] — by a change of basis matrix `G2 = M2⁻¹·M1·G1` ([`basis`]) or by
//! knot insertion ([`bspline`]) — and [`flatten`] turns the path into a polyline. Families only know
//! their mathematics; only the flattener knows about tolerances.

pub mod arc;
pub mod basis;
pub mod beta;
pub mod bezier;
pub mod bspline;
pub mod cardinal;
pub mod flatten;
pub mod hermite;
pub mod lagrange;
pub mod natural;
pub mod rational;
mod segment;

pub use arc::{Arc, SvgArc};
pub use beta::BetaSpline;
pub use bezier::Bezier;
pub use bspline::{BSpline, KnotSpec};
pub use cardinal::{Cardinal, CatmullRom, KochanekBartels};
pub use flatten::{flatten_path, Flattener};
pub use hermite::Hermite;
pub use lagrange::Lagrange;
pub use natural::NaturalSpline;
pub use rational::RationalBezier;
pub use segment::{BezierPath, Segment};

use crate::geom::{Point, Polyline};

/// What every curve family offers: evaluation, its derivative, and exact conversion to Bézier form.
///
/// `eval` and `deriv` take the family's own parameter over [`Curve::domain`]; `to_bezier` returns
/// pieces that together trace exactly the same point set in the same direction.
pub trait Curve {
    /// The parameter range `[t0, t1]` of the curve.
    fn domain(&self) -> (f64, f64);
    /// The point at parameter `t`.
    fn eval(&self, t: f64) -> Point;
    /// The first derivative with respect to the family's parameter at `t`.
    fn deriv(&self, t: f64) -> Point;
    /// The exact (rational) Bézier form of the whole curve.
    fn to_bezier(&self) -> BezierPath;
    /// The curve as a polyline within `tolerance` mm (see [`flatten`]).
    fn flatten(&self, tolerance: f64) -> Polyline {
        flatten_path(&self.to_bezier(), tolerance)
    }
}

/// Checks that every point is finite, naming what they are for the error message.
pub(crate) fn check_points(points: &[Point], what: &str) -> Result<(), String> {
    if let Some(i) = points.iter().position(|p| !p.is_finite()) {
        return Err(format!("{what}: point {} is not a finite number", i + 1));
    }
    Ok(())
}

/// Checks a count with a message that says what is needed.
pub(crate) fn check_count(points: &[Point], min: usize, what: &str) -> Result<(), String> {
    if points.len() < min {
        return Err(format!("{what} needs at least {min} points, got {}", points.len()));
    }
    Ok(())
}
