use super::{Affine, Label, PageSize, Polyline, Rect};

/// The strokes drawn with one pen, in plot order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Layer {
    /// The pen (1-based) that draws this layer.
    pub pen: u32,
    /// A name for previews (Inkscape layer label); `None` gives "pen N".
    pub name: Option<String>,
    /// The strokes, in plot order.
    pub paths: Vec<Polyline>,
    /// Text the plotter draws in its own font (`--text native`), after the strokes.
    pub labels: Vec<Label>,
}

impl Layer {
    /// An empty layer for `pen`.
    pub fn new(pen: u32) -> Layer {
        Layer { pen, name: None, paths: Vec::new(), labels: Vec::new() }
    }

    /// Whether it draws nothing: no strokes and no labels.
    pub fn is_empty(&self) -> bool {
        self.paths.is_empty() && self.labels.is_empty()
    }

    /// The label shown for the layer.
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| format!("pen {}", self.pen))
    }
}

/// What flows through the pipeline: a page and one layer per pen, in page millimetres.
///
/// Layers are kept in ascending pen order; strokes within a layer are in plot order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawing {
    /// The page the drawing is laid out on.
    pub page: PageSize,
    /// One layer per pen, ascending by pen.
    pub layers: Vec<Layer>,
}

impl Drawing {
    /// An empty drawing on `page`.
    pub fn new(page: PageSize) -> Drawing {
        Drawing { page, layers: Vec::new() }
    }

    /// The layer for `pen`, created (in pen order) if it does not exist.
    pub fn layer_mut(&mut self, pen: u32) -> &mut Layer {
        let idx = match self.layers.binary_search_by_key(&pen, |l| l.pen) {
            Ok(i) => i,
            Err(i) => {
                self.layers.insert(i, Layer::new(pen));
                i
            }
        };
        &mut self.layers[idx]
    }

    /// Adds a stroke to `pen`'s layer; strokes with fewer than two points are dropped.
    pub fn add(&mut self, pen: u32, path: Polyline) {
        if path.points.len() >= 2 {
            self.layer_mut(pen).paths.push(path);
        }
    }

    /// Every stroke of every layer, in plot order.
    pub fn paths(&self) -> impl Iterator<Item = &Polyline> {
        self.layers.iter().flat_map(|l| l.paths.iter())
    }

    /// Number of labels the plotter draws itself.
    pub fn label_count(&self) -> usize {
        self.layers.iter().map(|l| l.labels.len()).sum()
    }

    /// Number of strokes.
    pub fn path_count(&self) -> usize {
        self.layers.iter().map(|l| l.paths.len()).sum()
    }

    /// Number of straight segments.
    pub fn segment_count(&self) -> usize {
        self.paths().map(Polyline::segment_count).sum()
    }

    /// Checks that the page and every vertex are finite numbers within `limit` mm of the origin:
    /// the one check that stands between any reader and every writer or device, so nothing
    /// non-finite or absurd is ever written or sent. Returns what is wrong.
    ///
    /// ```
    /// use penplot::geom::{Drawing, PageSize, Point, Polyline};
    /// let mut d = Drawing::new(PageSize::new(100.0, 100.0));
    /// d.add(1, Polyline::new(vec![Point::new(0.0, 0.0), Point::new(f64::NAN, 1.0)]));
    /// assert!(d.check_range(1e6).unwrap_err().contains("NaN"));
    /// ```
    pub fn check_range(&self, limit: f64) -> Result<(), String> {
        let ok = |v: f64| v.is_finite() && v.abs() <= limit;
        if !(ok(self.page.width) && ok(self.page.height) && self.page.width > 0.0 && self.page.height > 0.0) {
            return Err(format!("the page of {} × {} mm is out of range", self.page.width, self.page.height));
        }
        for (l, layer) in self.layers.iter().enumerate() {
            for (k, p) in layer.paths.iter().enumerate() {
                if let Some(q) = p.points.iter().find(|q| !(ok(q.x) && ok(q.y))) {
                    return Err(format!(
                        "stroke {} of pen {} has a point at ({}, {}) mm, beyond ±{limit} mm",
                        k + 1,
                        self.layers[l].pen,
                        q.x,
                        q.y
                    ));
                }
            }
            for (k, label) in layer.labels.iter().enumerate() {
                if let Some(q) = label.corners().into_iter().find(|q| !(ok(q.x) && ok(q.y))) {
                    return Err(format!(
                        "label {} of pen {} reaches ({}, {}) mm, beyond ±{limit} mm",
                        k + 1,
                        layer.pen,
                        q.x,
                        q.y
                    ));
                }
            }
        }
        Ok(())
    }

    /// Bounds of all vertices and labels' cells (empty for an empty drawing).
    pub fn bounds(&self) -> Rect {
        let strokes = self.paths().fold(Rect::EMPTY, |r, p| r.union(&p.bounds()));
        self.layers.iter().flat_map(|l| &l.labels).fold(strokes, |r, l| r.union(&l.bounds()))
    }

    /// Applies an affine transform to every stroke and label.
    pub fn transform(&mut self, t: &Affine) {
        for l in &mut self.layers {
            for p in &mut l.paths {
                p.transform(t);
            }
            for label in &mut l.labels {
                label.transform(t);
            }
        }
    }

    /// Drops strokes of fewer than two points, and layers with nothing left to draw.
    pub fn prune(&mut self) {
        for l in &mut self.layers {
            l.paths.retain(|p| p.points.len() >= 2);
        }
        self.layers.retain(|l| !l.is_empty());
    }
}
