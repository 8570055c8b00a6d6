//! How much of what penplot draws from an SVG lies where a browser-grade renderer puts ink (issue
//! #18): over the resvg test suite (`../shared/corpus/svg/resvg`, each `*.svg` beside its reference
//! rendering `*.png`, 300 px wide), every SVG is read as `convert` reads it (SVG page coordinates),
//! its lines are sampled every 0.25 PNG pixels, and a sample counts as on ink where the PNG's ink
//! (alpha above 10 %), dilated by 2 px, covers its pixel. A file passes when at least 95 % of its
//! samples are on ink.
//!
//! ```sh
//! cargo run --release --example resvg_ink                 # the summary and the 25 worst files
//! cargo run --release --example resvg_ink -- --all        # every file's fraction
//! cargo run --release --example resvg_ink -- --worst 60 [--dir PATH] [--solid] [--occlude]
//! ```
//!
//! Files left out, each named with its reason: those with `<image>` (a plotter draws no rasters)
//! and `filter` (filters add ink, such as blurs and floods, that no line can follow). Text is
//! measured: penplot sets it in single-stroke faces, whose strokes run inside the reference's
//! outline glyphs of another font only approximately, so text files score lower than the rest.

use penplot::input::{read_svg, DashMode, SvgOptions};
use std::path::{Path, PathBuf};

/// Sample spacing along lines, PNG pixels.
const STEP_PX: f64 = 0.25;
/// Ink dilation radius, PNG pixels.
const DILATE_PX: i64 = 2;
/// Alpha above which a pixel is ink (of 255).
const ALPHA_INK: u8 = 26;
/// A file passes with at least this share of its samples on ink.
const PASS: f64 = 0.95;

/// The PNG's ink, dilated, on a canvas that reaches `DILATE_PX` beyond the image on every side
/// (a line on the image's border is on the ink of the pixels it borders).
struct Ink {
    w: usize,
    h: usize,
    on: Vec<bool>,
}

impl Ink {
    fn load(path: &Path) -> Result<Ink, String> {
        let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let pm = tiny_skia::Pixmap::decode_png(&data).map_err(|e| format!("{}: {e}", path.display()))?;
        let (w, h) = (pm.width() as usize, pm.height() as usize);
        let raw: Vec<bool> = pm.pixels().iter().map(|p| p.alpha() > ALPHA_INK).collect();
        // Dilate by a disc of radius DILATE_PX, onto the wider canvas.
        let d = DILATE_PX as usize;
        let (cw, ch) = (w + 2 * d, h + 2 * d);
        let mut on = vec![false; cw * ch];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                if !raw[y as usize * w + x as usize] {
                    continue;
                }
                for dy in -DILATE_PX..=DILATE_PX {
                    for dx in -DILATE_PX..=DILATE_PX {
                        if dx * dx + dy * dy > DILATE_PX * DILATE_PX {
                            continue;
                        }
                        let (xx, yy) = ((x + dx) as usize + d, (y + dy) as usize + d);
                        on[yy * cw + xx] = true;
                    }
                }
            }
        }
        Ok(Ink { w, h, on })
    }

    /// Whether the point `(x, y)`, in the PNG's pixels, is on the dilated ink.
    fn at(&self, x: f64, y: f64) -> bool {
        let d = DILATE_PX as f64;
        let (cx, cy) = ((x + d).floor(), (y + d).floor());
        let (cw, ch) = (self.w + 2 * DILATE_PX as usize, self.h + 2 * DILATE_PX as usize);
        cx >= 0.0
            && cy >= 0.0
            && (cx as usize) < cw
            && (cy as usize) < ch
            && self.on[cy as usize * cw + cx as usize]
    }
}

/// Why a file is left out of the measure, if it is.
fn left_out(text: &str) -> Option<&'static str> {
    if text.contains("<image") {
        Some("raster image (a plotter draws lines only)")
    } else if text.contains("filter=") || text.contains("<filter") {
        Some("filter (adds ink no line follows)")
    } else {
        None
    }
}

struct Measure {
    samples: usize,
    on: usize,
}

fn measure(svg: &Path, png: &Path, opts: &SvgOptions) -> Result<Measure, String> {
    let ink = Ink::load(png)?;
    let data = std::fs::read(svg).map_err(|e| format!("{}: {e}", svg.display()))?;
    let name = svg.display().to_string();
    let (d, _) = read_svg(&data, &name, svg.parent(), opts).map_err(|e| e.message)?;
    let sx = ink.w as f64 / d.page.width;
    let sy = ink.h as f64 / d.page.height;
    let (mut samples, mut on) = (0usize, 0usize);
    for p in d.paths() {
        let mut add = |q: penplot::geom::Point| {
            samples += 1;
            if ink.at(q.x * sx, q.y * sy) {
                on += 1;
            }
        };
        if let Some(&first) = p.points.first() {
            add(first);
        }
        for w in p.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len_px = ((b.x - a.x) * sx).hypot((b.y - a.y) * sy);
            let n = (len_px / STEP_PX).ceil().max(1.0) as usize;
            for k in 1..=n {
                add(a.lerp(b, k as f64 / n as f64));
            }
        }
    }
    Ok(Measure { samples, on })
}

fn svgs(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            svgs(&p, out);
        } else if p.extension().is_some_and(|e| e == "svg") {
            out.push(p);
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |f: &str| args.iter().any(|a| a == f);
    let value = |f: &str| args.iter().position(|a| a == f).and_then(|i| args.get(i + 1)).cloned();
    let dir = PathBuf::from(value("--dir").unwrap_or_else(|| "../shared/corpus/svg/resvg".into()));
    let worst: usize = value("--worst").and_then(|v| v.parse().ok()).unwrap_or(25);
    let mut opts = SvgOptions::default();
    if flag("--solid") {
        opts.dashes = DashMode::Solid;
    }
    opts.occlude = flag("--occlude");
    let mut files = Vec::new();
    svgs(&dir, &mut files);
    let mut results: Vec<(String, f64, usize)> = Vec::new();
    let mut excluded: Vec<(String, String)> = Vec::new();
    let mut with_png = 0;
    for svg in &files {
        let png = svg.with_extension("png");
        if !png.exists() {
            continue;
        }
        with_png += 1;
        let rel = svg.strip_prefix(&dir).unwrap_or(svg).display().to_string();
        let text = std::fs::read_to_string(svg).unwrap_or_default();
        if let Some(why) = left_out(&text) {
            excluded.push((rel, why.to_string()));
            continue;
        }
        match measure(svg, &png, &opts) {
            Ok(m) => {
                let f = if m.samples == 0 { 1.0 } else { m.on as f64 / m.samples as f64 };
                results.push((rel, f, m.samples));
            }
            Err(e) => excluded.push((rel, format!("not read: {e}"))),
        }
    }
    results.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let pass = results.iter().filter(|r| r.1 >= PASS).count();
    let empty = results.iter().filter(|r| r.2 == 0).count();
    println!(
        "{pass} of {} measured files draw >= 95 % of their samples on ink ({:.1} %); {} with a PNG, {} left out; {empty} draw nothing",
        results.len(),
        100.0 * pass as f64 / results.len().max(1) as f64,
        with_png,
        excluded.len()
    );
    println!(
        "of all files with a PNG: {pass} of {with_png} ({:.1} %)",
        100.0 * pass as f64 / with_png.max(1) as f64
    );
    let shown = if flag("--all") { results.len() } else { worst.min(results.len()) };
    println!("\nworst files (share of samples on ink, samples):");
    for (name, f, n) in results.iter().take(shown) {
        println!("{:6.2} %  {n:7}  {name}", 100.0 * f);
    }
    println!("\nleft out:");
    for (name, why) in &excluded {
        println!("  {name}: {why}");
    }
}
