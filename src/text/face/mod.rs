//! The faces: the Hershey fonts compiled into the binary, found by name, each read once (on first
//! use) into glyphs in normalised units.
//!
//! Units: every glyph is scaled so that the **cap height of the face is 1.0**, with the baseline
//! at y = 0 and y pointing **up**; `left`/`right` bearings are in the same units (the advance is
//! `right − left`). Hershey drew the capitals of every face from y = −12 to the baseline at y = 9
//! (y down) in font units, so one unit is 1/21 of the cap height in every face alike, and glyphs
//! of different faces (a Greek letter borrowed by a Latin face) fit together without rescaling.

mod compose;
use crate::error::{Error, Result};
use crate::geom::{Point, Rect};
use crate::text::jhf;
use std::collections::HashMap;
use std::sync::OnceLock;

/// Hershey font units per cap height (capitals stand from y = −12 to the baseline at y = 9).
pub const UNITS_PER_CAP: f64 = 21.0;
/// Where the baseline lies in Hershey font units (y down).
pub const BASELINE_UNITS: f64 = 9.0;
/// The height of the small letters (x, o, n), in cap heights: 14 of Hershey's 21 units.
pub const X_HEIGHT: f64 = 14.0 / 21.0;
/// How far descenders (p, q, g) reach below the baseline, in cap heights: 7 units.
pub const DESCENDER: f64 = 7.0 / 21.0;

/// One glyph in normalised units: cap height 1.0, baseline at y = 0, y up.
///
/// ```
/// // Hershey's sans `H`: two stems 14/21 cap heights apart, from the baseline to the cap height.
/// let h = penplot::text::Face::by_name("sans").unwrap().glyph('H').unwrap();
/// let b = h.bounds();
/// assert_eq!((b.min.y, b.max.y), (0.0, 1.0));
/// assert!((b.width() - 14.0 / 21.0).abs() < 1e-12);
/// assert!((h.advance() - 22.0 / 21.0).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Glyph {
    /// The strokes: each a run of pen-down vertices, in cap heights from the glyph's origin.
    pub strokes: Vec<Vec<Point>>,
    /// Where the glyph's cell begins, relative to its origin (usually negative).
    pub left: f64,
    /// Where the cell ends; the pen advances by `right − left`.
    pub right: f64,
}

impl Glyph {
    /// The distance from this glyph's cell to the next one's: `right − left`.
    pub fn advance(&self) -> f64 {
        self.right - self.left
    }

    /// The bounds of the strokes (the ink), in the glyph's units; [`Rect::EMPTY`] for a space.
    pub fn bounds(&self) -> Rect {
        let mut r = Rect::EMPTY;
        for p in self.strokes.iter().flatten() {
            r.include(*p);
        }
        r
    }

    /// The glyph with every point mapped by `f` (bearings kept).
    pub(crate) fn mapped(&self, f: impl Fn(Point) -> Point) -> Glyph {
        Glyph {
            strokes: self.strokes.iter().map(|s| s.iter().map(|p| f(*p)).collect()).collect(),
            left: self.left,
            right: self.right,
        }
    }
}

/// How a face covers a character.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coverage {
    /// The face's own glyph for it.
    Own,
    /// Built from the face's glyphs, as a typographer would: a letter and its accent (`é`), a
    /// turned mark (`¿`), a raised digit (`²`). No warning is due.
    Composed,
    /// The glyph of another face of the same family and weight (a Greek letter in a Latin face).
    Borrowed(&'static str),
    /// Stood in for by other glyphs that read alike (`ß` as `ss`, `©` as `(C)`): set, with a
    /// warning saying what was used.
    Substituted(&'static str),
    /// No glyph: left as a gap the width of a space, with a warning.
    Missing,
}

/// Which writing system a face's letters are, which decides how Unicode maps onto its records.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Script {
    /// Latin letters in ASCII order; Latin-1 and Latin Extended-A letters are composed from a
    /// letter and its accent; Greek and Cyrillic letters are borrowed from the Greek and Cyrillic
    /// faces.
    Latin,
    /// Greek letters on the Latin keys in alphabetical order (A = Α, C = Γ, … X = Ω), as
    /// Hershey's simplex and complex Greek.
    GreekAlphabetical,
    /// Greek letters on the keys of the Symbol font (C = Χ, F = Φ, Q = Θ, …).
    GreekSymbol,
    /// Cyrillic letters on phonetic keys (B = Б, V = В, Z = З, Q = Ш, W = Щ, …).
    Cyrillic,
    /// Symbols on the printable ASCII keys, mapped by position only.
    Symbols,
}

/// A single-stroke face shipped in the binary.
pub struct Face {
    /// Its name, as `penplot fonts` lists it and scenes name it (`hershey-sans`).
    pub name: &'static str,
    /// Other names it answers to (`sans`, `futural`).
    pub aliases: &'static [&'static str],
    /// One line saying what it is.
    pub description: &'static str,
    /// The writing system of its letters.
    pub script: Script,
    /// The file it was read from (`futural.jhf`).
    pub file: &'static str,
    /// The face whose glyphs it borrows Greek letters from, and Cyrillic, for Latin faces.
    pub(crate) greek: Option<&'static str>,
    source: &'static str,
    data: OnceLock<FaceData>,
}

impl std::fmt::Debug for Face {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Face").field("name", &self.name).finish()
    }
}

/// A face's glyphs once read: its printable ASCII records and the characters built from them.
pub(crate) struct FaceData {
    /// Records for the codes 32–126, in order.
    pub ascii: Vec<Glyph>,
    /// Every other character the face covers, with how.
    pub extra: HashMap<char, (Glyph, Coverage)>,
    /// What went wrong reading the data (a bug in the shipped files; tests check there is none).
    pub error: Option<String>,
}

/// The number of printable ASCII records a face maps (codes 32 to 126).
pub const ASCII_RECORDS: usize = 95;

macro_rules! face {
    ($name:literal, [$($alias:literal),*], $file:literal, $script:ident, $greek:expr, $desc:literal) => {
        Face {
            name: $name,
            aliases: &[$($alias),*],
            description: $desc,
            script: Script::$script,
            file: $file,
            greek: $greek,
            source: include_str!(concat!("../fonts/", $file)),
            data: OnceLock::new(),
        }
    };
}

const SIMPLEX_GREEK: Option<&str> = Some("hershey-greek");
const COMPLEX_GREEK: Option<&str> = Some("hershey-greek-complex");

/// Every face, in the order `penplot fonts` lists them. The first is the default.
static FACES: [Face; 27] = [
    face!(
        "hershey-sans",
        ["sans-serif", "futural", "simplex"],
        "futural.jhf",
        Latin,
        SIMPLEX_GREEK,
        "Hershey sans (Futura light): one stroke, the plotter's classic face"
    ),
    face!(
        "hershey-sans-bold",
        ["futuram"],
        "futuram.jhf",
        Latin,
        COMPLEX_GREEK,
        "Hershey sans, medium: every stem drawn twice"
    ),
    face!(
        "hershey-roman",
        ["roman-simplex", "rowmans"],
        "rowmans.jhf",
        Latin,
        SIMPLEX_GREEK,
        "Roman simplex: Hershey's one-stroke roman (the letters of hershey-sans)"
    ),
    face!(
        "hershey-roman-duplex",
        ["duplex", "rowmand"],
        "rowmand.jhf",
        Latin,
        COMPLEX_GREEK,
        "Roman duplex: two strokes a stem"
    ),
    face!(
        "hershey-roman-triplex",
        ["triplex", "rowmant"],
        "rowmant.jhf",
        Latin,
        COMPLEX_GREEK,
        "Roman triplex: serifs, three strokes a stem"
    ),
    face!(
        "hershey-serif",
        ["times", "roman-complex", "timesr"],
        "timesr.jhf",
        Latin,
        COMPLEX_GREEK,
        "Roman complex (Times-like): serifs, two strokes a stem"
    ),
    face!(
        "hershey-serif-bold",
        ["times-bold", "timesrb"],
        "timesrb.jhf",
        Latin,
        COMPLEX_GREEK,
        "Roman complex, bold"
    ),
    face!(
        "hershey-serif-italic",
        ["italic", "times-italic", "timesi"],
        "timesi.jhf",
        Latin,
        COMPLEX_GREEK,
        "Italic complex"
    ),
    face!(
        "hershey-serif-bold-italic",
        ["times-bold-italic", "timesib"],
        "timesib.jhf",
        Latin,
        COMPLEX_GREEK,
        "Italic triplex (bold)"
    ),
    face!(
        "hershey-script",
        ["scripts"],
        "scripts.jhf",
        Latin,
        SIMPLEX_GREEK,
        "Script simplex: handwriting in one stroke"
    ),
    face!(
        "hershey-script-bold",
        ["script-complex", "scriptc"],
        "scriptc.jhf",
        Latin,
        COMPLEX_GREEK,
        "Script complex: handwriting, two strokes a stem"
    ),
    face!(
        "hershey-cursive",
        ["cursive-joined"],
        "cursive.jhf",
        Latin,
        SIMPLEX_GREEK,
        "Script simplex whose small letters join"
    ),
    face!(
        "hershey-gothic",
        ["gothic-english", "blackletter", "gothiceng"],
        "gothiceng.jhf",
        Latin,
        COMPLEX_GREEK,
        "Gothic English (blackletter)"
    ),
    face!(
        "hershey-gothic-german",
        ["fraktur", "gothicger"],
        "gothicger.jhf",
        Latin,
        COMPLEX_GREEK,
        "Gothic German (Fraktur)"
    ),
    face!(
        "hershey-gothic-italian",
        ["rotunda", "gothicita"],
        "gothicita.jhf",
        Latin,
        COMPLEX_GREEK,
        "Gothic Italian (rotunda)"
    ),
    face!(
        "hershey-greek",
        ["greek-simplex", "greeks"],
        "greeks.jhf",
        GreekAlphabetical,
        None,
        "Greek simplex, on the keys in alphabetical order (a = α, c = γ, x = ω)"
    ),
    face!(
        "hershey-greek-complex",
        ["greekc"],
        "greekc.jhf",
        GreekAlphabetical,
        None,
        "Greek complex, on the keys in alphabetical order"
    ),
    face!(
        "hershey-greek-symbol",
        ["greek-plain"],
        "greek.jhf",
        GreekSymbol,
        None,
        "Greek simplex on the Symbol font's keys (c = χ, f = φ, q = ϑ)"
    ),
    face!(
        "hershey-greek-serif",
        ["timesg"],
        "timesg.jhf",
        GreekSymbol,
        None,
        "Greek complex on the Symbol font's keys"
    ),
    face!(
        "hershey-cyrillic",
        [],
        "cyrillic.jhf",
        Cyrillic,
        None,
        "Cyrillic complex, on phonetic keys (b = б, v = в, q = ш)"
    ),
    face!(
        "hershey-symbol",
        ["symbols", "symbolic"],
        "symbolic.jhf",
        Symbols,
        None,
        "Symbols: map and chart marks, card suits, §, ligatures"
    ),
    face!("hershey-astrology", [], "astrology.jhf", Symbols, None, "Astrological and astronomical signs"),
    face!(
        "hershey-markers",
        [],
        "markers.jhf",
        Symbols,
        None,
        "Plot markers: circles, squares, triangles, stars"
    ),
    face!(
        "hershey-math-lower",
        ["mathlow"],
        "mathlow.jhf",
        Symbols,
        None,
        "Mathematical signs and small letters"
    ),
    face!(
        "hershey-math-upper",
        ["math", "mathupp"],
        "mathupp.jhf",
        Symbols,
        None,
        "Mathematical signs and capitals"
    ),
    face!("hershey-meteorology", [], "meteorology.jhf", Symbols, None, "Weather-map signs"),
    face!("hershey-music", [], "music.jhf", Symbols, None, "Music notation"),
];

/// Every face shipped, the default ([`Face::default_face`], `hershey-sans`) first.
///
/// ```
/// let names: Vec<&str> = penplot::text::faces().iter().map(|f| f.name).collect();
/// assert_eq!(names[0], "hershey-sans");
/// assert!(names.contains(&"hershey-gothic") && names.contains(&"hershey-greek"));
/// ```
pub fn faces() -> &'static [Face] {
    &FACES
}

/// A name folded for comparison: lower case, spaces and underscores as hyphens.
fn fold(name: &str) -> String {
    name.trim().to_lowercase().replace([' ', '_'], "-")
}

impl Face {
    /// The default face, `hershey-sans`.
    pub fn default_face() -> &'static Face {
        &FACES[0]
    }

    /// The face called `name`, ignoring case (spaces and underscores count as hyphens): a full
    /// name (`hershey-script`), a name without its `hershey-` prefix (`script`), or an alias
    /// (`sans`, `serif`, `roman`, `cursive`, `gothic`, `greek`, `symbol`, or a file name such as
    /// `futural`).
    ///
    /// ```
    /// use penplot::text::Face;
    /// assert_eq!(Face::by_name("Sans").unwrap().name, "hershey-sans");
    /// assert_eq!(Face::by_name("hershey_gothic").unwrap().name, "hershey-gothic");
    /// assert_eq!(Face::by_name("greek").unwrap().name, "hershey-greek");
    /// assert_eq!(Face::by_name("rowmans").unwrap().name, "hershey-roman");
    /// assert!(Face::by_name("comic-sans").is_none());
    /// ```
    pub fn by_name(name: &str) -> Option<&'static Face> {
        let n = fold(name);
        let bare = n.strip_prefix("hershey-").unwrap_or(&n);
        FACES
            .iter()
            .find(|f| f.name == n || f.name.strip_prefix("hershey-") == Some(bare))
            .or_else(|| FACES.iter().find(|f| f.aliases.contains(&bare)))
    }

    /// [`Face::by_name`], or a one-line error naming the faces there are.
    ///
    /// ```
    /// let e = penplot::text::Face::find("comic-sans").unwrap_err();
    /// assert!(e.message.contains("hershey-sans") && e.message.contains("penplot fonts"));
    /// ```
    pub fn find(name: &str) -> Result<&'static Face> {
        Face::by_name(name).ok_or_else(|| {
            let names: Vec<&str> = FACES.iter().map(|f| f.name).collect();
            Error::input(format!(
                "unknown font `{}`: use one of {} (see `penplot fonts`)",
                name.chars().take(64).collect::<String>(),
                names.join(", ")
            ))
        })
    }

    /// The face's glyphs, read on first use.
    pub(crate) fn data(&self) -> &FaceData {
        self.data.get_or_init(|| {
            let mut data = FaceData { ascii: Vec::new(), extra: HashMap::new(), error: None };
            match jhf::parse(self.source) {
                Ok(raw) if raw.len() >= ASCII_RECORDS => {
                    data.ascii = raw[..ASCII_RECORDS].iter().map(normalise).collect();
                    data.extra = compose::extras(self, &data.ascii);
                    if self.script == Script::Latin {
                        compose::typewriter_marks(&mut data.ascii, &mut data.extra);
                    }
                }
                Ok(raw) => {
                    data.error =
                        Some(format!("{}: {} records, fewer than {ASCII_RECORDS}", self.file, raw.len()))
                }
                Err(e) => data.error = Some(format!("{}: {e}", self.file)),
            }
            data
        })
    }

    /// Whether the face's data was read without fault (always so for the shipped files: the tests
    /// read every face); the error names the file and line otherwise.
    pub fn check(&self) -> std::result::Result<(), String> {
        match &self.data().error {
            None => Ok(()),
            Some(e) => Err(e.clone()),
        }
    }

    /// The face's glyph for `ch` and how it was found, borrowed from the face; `None` when the face
    /// has none (also for control characters and the space-like characters it has no record for).
    pub fn glyph_ref(&self, ch: char) -> Option<(&Glyph, Coverage)> {
        let data = self.data();
        let code = ch as u32;
        if (32..127).contains(&code) {
            return data.ascii.get((code - 32) as usize).map(|g| (g, Coverage::Own));
        }
        data.extra.get(&ch).map(|(g, c)| (g, *c))
    }

    /// The glyph for `ch`, in normalised units (cap height 1.0, baseline y = 0, y up), or `None`
    /// when the face has none. Characters the data lacks are composed (accented letters from the
    /// letter and its accent), borrowed from a sibling face (Greek letters), or substituted (`ß`
    /// as `ss`); [`Face::coverage`] says which, so a caller can warn.
    ///
    /// ```
    /// use penplot::text::{Coverage, Face};
    /// let sans = Face::by_name("sans").unwrap();
    /// let e = sans.glyph('e').unwrap();
    /// let e_acute = sans.glyph('é').unwrap();
    /// // The accent sits above the letter, within the cap height plus a little.
    /// assert_eq!(e_acute.strokes.len(), e.strokes.len() + 1);
    /// assert!(e_acute.bounds().max.y > e.bounds().max.y);
    /// assert_eq!(sans.coverage('é'), Coverage::Composed);
    /// assert_eq!(sans.coverage('ß'), Coverage::Substituted("ss"));
    /// assert_eq!(sans.coverage('α'), Coverage::Borrowed("hershey-greek"));
    /// assert_eq!(sans.coverage('\u{2603}'), Coverage::Missing);
    /// assert!(sans.glyph('\u{2603}').is_none());
    /// ```
    pub fn glyph(&self, ch: char) -> Option<Glyph> {
        self.glyph_ref(ch).map(|(g, _)| g.clone())
    }

    /// How the face covers `ch` ([`Coverage::Missing`] when it has no glyph for it).
    pub fn coverage(&self, ch: char) -> Coverage {
        self.glyph_ref(ch).map_or(Coverage::Missing, |(_, c)| c)
    }

    /// The advance of the face's space, in cap heights.
    pub fn space_advance(&self) -> f64 {
        self.data().ascii.first().map_or(16.0 / UNITS_PER_CAP, Glyph::advance)
    }

    /// A line to show the face with (`penplot fonts --sample`): a pangram for Latin faces, the
    /// alphabet for Greek and Cyrillic (as Unicode letters, which the face maps onto its keys),
    /// every key for symbol faces.
    pub fn sample(&self) -> &'static str {
        match self.script {
            Script::Latin => "The quick brown fox jumps over the lazy dog 0123456789",
            Script::GreekAlphabetical | Script::GreekSymbol => {
                "ΑΒΓΔΕΖΗΘΙΚΛΜΝΞΟΠΡΣΤΥΦΧΨΩ αβγδεζηθικλμνξοπρστυφχψω"
            }
            Script::Cyrillic => "АБВГДЕЁЖЗИЙКЛМНОПРСТУФХЦЧШЩЪЫЬЭЮЯ абвгдеёжзийклмнопрстуфхцчшщъыьэюя",
            Script::Symbols => "!\"#$%&'()*+,-./0123456789:;<=>?@ABCDEFGHIJKLMNOPQRSTUVWXYZ[\\]^_`abcdefghijklmnopqrstuvwxyz{|}~",
        }
    }
}

/// A raw record in normalised units: x / 21, y = (9 − y) / 21.
fn normalise(g: &jhf::RawGlyph) -> Glyph {
    let map = |(x, y): (i32, i32)| {
        Point::new(x as f64 / UNITS_PER_CAP, (BASELINE_UNITS - y as f64) / UNITS_PER_CAP)
    };
    Glyph {
        strokes: g.strokes.iter().map(|s| s.iter().map(|p| map(*p)).collect()).collect(),
        left: g.left as f64 / UNITS_PER_CAP,
        right: g.right as f64 / UNITS_PER_CAP,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_face_reads_and_names_are_unique() {
        let mut seen = std::collections::HashSet::new();
        for f in faces() {
            assert_eq!(f.check(), Ok(()), "{}", f.name);
            assert_eq!(f.data().ascii.len(), ASCII_RECORDS);
            for n in std::iter::once(&f.name).chain(f.aliases.iter()) {
                let bare = n.strip_prefix("hershey-").unwrap_or(n);
                assert!(seen.insert(bare.to_string()), "{n} names two faces");
            }
            assert_eq!(Face::by_name(f.name).map(|g| g.name), Some(f.name));
            for a in f.aliases {
                assert_eq!(Face::by_name(a).map(|g| g.name), Some(f.name), "alias {a}");
            }
        }
    }

    #[test]
    fn capitals_stand_on_the_baseline_at_cap_height_one() {
        for name in ["hershey-sans", "hershey-roman", "hershey-serif", "hershey-script", "hershey-gothic"] {
            let f = Face::by_name(name).unwrap();
            let b = f.glyph('H').unwrap().bounds();
            assert_eq!((b.min.y, b.max.y), (0.0, 1.0), "{name}");
        }
    }

    #[test]
    fn control_characters_have_no_glyph() {
        let f = Face::default_face();
        for c in ['\0', '\n', '\t', '\u{7f}', '\u{85}', '\u{9f}'] {
            assert!(f.glyph(c).is_none(), "{c:?}");
        }
    }
}
