use super::Point;

/// A 2D affine transform of page millimetres.
pub type Affine = glam::DAffine2;

/// Rotation by `degrees` about `center`, clockwise on the page (y down), as SVG measures angles.
pub fn rotate_about(center: Point, degrees: f64) -> Affine {
    Affine::from_translation(center)
        * Affine::from_angle(degrees.to_radians())
        * Affine::from_translation(-center)
}

/// Parses an SVG `transform` attribute: a list of `matrix`, `translate`, `scale`, `rotate`, `skewX`,
/// `skewY`, applied right to left as SVG specifies.
pub fn parse_svg_transform(s: &str) -> Result<Affine, String> {
    let mut result = Affine::IDENTITY;
    let mut rest = s.trim();
    while !rest.is_empty() {
        let open = rest.find('(').ok_or_else(|| format!("expected `name(...)` in transform `{s}`"))?;
        let name = rest[..open].trim().trim_start_matches(',').trim();
        let close = rest.find(')').ok_or_else(|| format!("missing `)` in transform `{s}`"))?;
        if close < open {
            return Err(format!("misplaced `)` in transform `{s}`"));
        }
        let args: Result<Vec<f64>, _> = rest[open + 1..close]
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|a| !a.is_empty())
            .map(|a| a.parse::<f64>())
            .collect();
        let args = args.map_err(|_| format!("bad number in transform `{s}`"))?;
        if args.iter().any(|a| !a.is_finite()) {
            return Err(format!("non-finite number in transform `{s}`"));
        }
        let bad = || format!("wrong number of arguments to `{name}` in transform `{s}`");
        let t = match (name, args.len()) {
            ("matrix", 6) => Affine::from_cols_array(&[args[0], args[1], args[2], args[3], args[4], args[5]]),
            ("translate", 1) => Affine::from_translation(Point::new(args[0], 0.0)),
            ("translate", 2) => Affine::from_translation(Point::new(args[0], args[1])),
            ("scale", 1) => Affine::from_scale(Point::splat(args[0])),
            ("scale", 2) => Affine::from_scale(Point::new(args[0], args[1])),
            ("rotate", 1) => Affine::from_angle(args[0].to_radians()),
            ("rotate", 3) => rotate_about(Point::new(args[1], args[2]), args[0]),
            ("skewX", 1) => Affine::from_cols_array(&[1.0, 0.0, args[0].to_radians().tan(), 1.0, 0.0, 0.0]),
            ("skewY", 1) => Affine::from_cols_array(&[1.0, args[0].to_radians().tan(), 0.0, 1.0, 0.0, 0.0]),
            ("matrix" | "translate" | "scale" | "rotate" | "skewX" | "skewY", _) => return Err(bad()),
            _ => return Err(format!("unknown transform `{name}` in `{s}`")),
        };
        result *= t;
        rest = rest[close + 1..].trim_start();
    }
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_transforms_compose_right_to_left() {
        let t = parse_svg_transform("translate(10, 20) scale(2)").unwrap();
        assert_eq!(t.transform_point2(Point::new(1.0, 1.0)), Point::new(12.0, 22.0));
        let r = parse_svg_transform("rotate(90 10 10)").unwrap();
        let p = r.transform_point2(Point::new(20.0, 10.0));
        assert!((p - Point::new(10.0, 20.0)).length() < 1e-12);
        let m = parse_svg_transform("matrix(1 0 0 1 5 6)").unwrap();
        assert_eq!(m.transform_point2(Point::ZERO), Point::new(5.0, 6.0));
        assert!(parse_svg_transform("rotate(1,2)").is_err());
        assert!(parse_svg_transform("wobble(3)").is_err());
        assert!(parse_svg_transform("scale(2").is_err());
    }
}
