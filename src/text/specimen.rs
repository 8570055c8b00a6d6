//! A specimen sheet: every face's name and a line set in it, for `penplot fonts --sample`.

use super::face::Face;
use super::layout::{layout, TextStyle};
use crate::error::Result;
use crate::geom::{Drawing, PageSize, Point};

/// Cap height of the sample lines on the sheet, mm.
pub const SPECIMEN_SIZE: f64 = 5.0;

/// A sheet showing `faces`, one row each: the face's name in the default face, small, and below
/// it `line` (or the face's own [`Face::sample`]) set in the face. The page is as wide as the
/// longest line and as tall as the rows, with a 10 mm margin. Returns the warnings of the lines.
///
/// ```
/// let faces: Vec<&penplot::text::Face> = penplot::text::faces().iter().take(3).collect();
/// let (sheet, warnings) = penplot::text::specimen(&faces, None)?;
/// assert!(sheet.path_count() > 100 && warnings.is_empty());
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn specimen(faces: &[&'static Face], line: Option<&str>) -> Result<(Drawing, Vec<String>)> {
    let margin = 10.0;
    let label = TextStyle::new(Face::default_face(), 2.5);
    let row = 2.5 + 4.0 + SPECIMEN_SIZE * 1.9;
    let mut sets = Vec::new();
    let mut warnings = Vec::new();
    let mut width: f64 = 100.0;
    for (i, face) in faces.iter().enumerate() {
        let top = margin + i as f64 * row;
        let name =
            layout(&format!("{} ({})", face.name, face.description), Point::new(margin, top + 2.5), &label)?;
        let text = line.unwrap_or(face.sample());
        let set = layout(
            text,
            Point::new(margin, top + 2.5 + 3.0 + SPECIMEN_SIZE),
            &TextStyle::new(face, SPECIMEN_SIZE),
        )?;
        width = width.max(set.width).max(name.width);
        warnings.extend(set.warnings.iter().map(|w| format!("{}: {w}", face.name)));
        sets.push(name);
        sets.push(set);
    }
    let page = PageSize::new(width + 2.0 * margin, faces.len() as f64 * row + 2.0 * margin);
    let mut d = Drawing::new(page);
    for set in sets {
        for s in set.strokes {
            d.add(1, s);
        }
    }
    Ok((d, warnings))
}
