use super::Rect;

/// Names accepted for `[page] size` (and `--paper` where a device does not define the paper).
pub const PAPER_NAMES: &[(&str, f64, f64)] = &[
    ("a0", 841.0, 1189.0),
    ("a1", 594.0, 841.0),
    ("a2", 420.0, 594.0),
    ("a3", 297.0, 420.0),
    ("a4", 210.0, 297.0),
    ("a5", 148.0, 210.0),
    ("a6", 105.0, 148.0),
    ("b0", 1000.0, 1414.0),
    ("b1", 707.0, 1000.0),
    ("b2", 500.0, 707.0),
    ("b3", 353.0, 500.0),
    ("b4", 250.0, 353.0),
    ("b5", 176.0, 250.0),
    ("b6", 125.0, 176.0),
    ("letter", 215.9, 279.4),
    ("legal", 215.9, 355.6),
    ("tabloid", 279.4, 431.8),
    ("ansi-a", 215.9, 279.4),
    ("ansi-b", 279.4, 431.8),
    ("ansi-c", 431.8, 558.8),
    ("ansi-d", 558.8, 863.6),
    ("ansi-e", 863.6, 1117.6),
];

/// A page size in millimetres (width along x, height along y).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PageSize {
    /// Width in mm.
    pub width: f64,
    /// Height in mm.
    pub height: f64,
}

impl Default for PageSize {
    /// A4 portrait.
    fn default() -> Self {
        PageSize { width: 210.0, height: 297.0 }
    }
}

impl PageSize {
    /// A page of the given size.
    pub fn new(width: f64, height: f64) -> PageSize {
        PageSize { width, height }
    }

    /// Looks up a named paper (portrait), case-insensitively.
    pub fn named(name: &str) -> Option<PageSize> {
        let lower = name.to_ascii_lowercase();
        PAPER_NAMES.iter().find(|(n, _, _)| *n == lower).map(|&(_, w, h)| PageSize::new(w, h))
    }

    /// The same page turned to landscape (width ≥ height).
    pub fn landscape(self) -> PageSize {
        PageSize::new(self.width.max(self.height), self.width.min(self.height))
    }

    /// The page as a rectangle from the origin.
    pub fn rect(&self) -> Rect {
        Rect { min: glam::DVec2::ZERO, max: glam::DVec2::new(self.width, self.height) }
    }

    /// Whether taller than wide.
    pub fn is_portrait(&self) -> bool {
        self.height > self.width
    }
}
