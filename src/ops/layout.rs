//! Layout: fit a drawing to a page with margins, centred, turned to the page's orientation.

use crate::geom::{Affine, Drawing, PageSize, Point};

/// Scales (uniformly) and centres `drawing` on `page` within `margin` mm, turning it a quarter turn
/// first when `rotate` is set and its orientation differs from the page's. An empty or zero-size
/// drawing is only moved onto the page.
pub fn fit(drawing: &mut Drawing, page: PageSize, margin: f64, rotate: bool) {
    let mut b = drawing.bounds();
    if b.is_empty() {
        drawing.page = page;
        return;
    }
    if rotate && (b.width() > b.height()) != (page.width > page.height) && b.width() != b.height() {
        let c = b.center();
        drawing.transform(&crate::geom::rotate_about(c, -90.0));
        b = drawing.bounds();
    }
    let (aw, ah) = ((page.width - 2.0 * margin).max(0.0), (page.height - 2.0 * margin).max(0.0));
    let scale = match (b.width() > 0.0, b.height() > 0.0) {
        (true, true) => (aw / b.width()).min(ah / b.height()),
        (true, false) => aw / b.width(),
        (false, true) => ah / b.height(),
        (false, false) => 1.0,
    };
    let t = Affine::from_translation(Point::new(page.width / 2.0, page.height / 2.0))
        * Affine::from_scale(Point::splat(scale))
        * Affine::from_translation(-b.center());
    drawing.transform(&t);
    drawing.page = page;
}
