//! Which installed font SVG text is laid out in, chosen as fontconfig (and so a browser on Linux)
//! chooses it, and how wide that font sets a run of text.
//!
//! The rules follow fontconfig's own configuration (`30-metric-aliases.conf`, `45-latin.conf`,
//! `49-sansserif.conf`, `60-latin.conf`), in a concise table of its own here:
//!
//! 1. Each family the SVG names, in order: the family itself, then the fonts metric-compatible
//!    with it (fontconfig's metric aliases, both ways: `Times`, `Times New Roman`, `Tinos`,
//!    `Liberation Serif`, `Nimbus Roman`…; `Arial`, `Helvetica`, `Arimo`, `Liberation Sans`,
//!    `Nimbus Sans`…; `Courier`, `Courier New`, `Cousine`, `Liberation Mono`, `Nimbus Mono`…).
//!    A generic family (`serif`, `sans-serif`, `monospace`, `cursive`, `fantasy`) stands for
//!    fontconfig's preference list for it (`serif`: Noto Serif, DejaVu Serif, Times New Roman,
//!    …; `sans-serif`: Noto Sans, DejaVu Sans, Verdana, Arial, …; `monospace`: Noto Sans Mono,
//!    DejaVu Sans Mono, Inconsolata, …).
//! 2. Then the generic family each named family belongs to (fontconfig's `45-latin.conf` table:
//!    Times, Georgia, Cambria… are serif, Arial, Verdana, Tahoma… sans-serif, Courier, Consolas…
//!    monospace; a name the table does not know says nothing), `sans-serif` where nothing in the
//!    list says which (`49-sansserif.conf`).
//! 3. Then `sans-serif`'s list, then any installed family.
//!
//! The first of these families that is installed (compared as fontconfig compares names:
//! ignoring case and spaces) is the one; among its faces, `font-weight`, `font-style` and
//! `font-stretch` choose as CSS font matching does (fontdb's query). A character the face lacks
//! is measured in another installed face that has it, of the same style where one does, as
//! usvg's fallback chooses.
//!
//! The system's fonts are loaded once per process ([`system_fonts`]), and only when an SVG has
//! text.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};
use usvg::fontdb::{self, Database, Family, Query, Stretch, Style, Weight, ID};

/// The family usvg is given for text with no `font-family`: set in `hershey-sans` in single
/// strokes, measured (and outlined) in a browser's default font, `Times New Roman` (which
/// fontconfig's rules resolve as any other name).
pub const DEFAULT_FAMILY: &str = "penplot-default";

/// The family a browser uses for text with no `font-family`.
const BROWSER_DEFAULT: &str = "Times New Roman";

/// A generic family, as CSS names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Generic {
    Serif,
    Sans,
    Mono,
    Cursive,
    Fantasy,
}

/// fontconfig's preference list for a generic family (`60-latin.conf`).
fn preferred(g: Generic) -> &'static [&'static str] {
    match g {
        Generic::Serif => &[
            "Noto Serif",
            "DejaVu Serif",
            "Times New Roman",
            "Thorndale AMT",
            "Luxi Serif",
            "Nimbus Roman No9 L",
            "Nimbus Roman",
            "Times",
        ],
        Generic::Sans => &[
            "Noto Sans",
            "DejaVu Sans",
            "Verdana",
            "Arial",
            "Albany AMT",
            "Luxi Sans",
            "Nimbus Sans L",
            "Nimbus Sans",
            "Helvetica",
            "Lucida Sans Unicode",
            "BPG Glaho International",
            "Tahoma",
        ],
        Generic::Mono => &[
            "Noto Sans Mono",
            "DejaVu Sans Mono",
            "Inconsolata",
            "Andale Mono",
            "Courier New",
            "Cumberland AMT",
            "Luxi Mono",
            "Nimbus Mono L",
            "Nimbus Mono",
            "Nimbus Mono PS",
            "Courier",
        ],
        Generic::Fantasy => &["Impact", "Copperplate Gothic Std", "Cooper Std", "Bauhaus Std"],
        Generic::Cursive => &["ITC Zapf Chancery Std", "Zapfino", "Comic Sans MS"],
    }
}

/// fontconfig's metric-compatible families (`30-metric-aliases.conf`), each group one set of
/// widths; within a group the order is the one fontconfig tries them in.
const METRIC_GROUPS: &[&[&str]] = &[
    &[
        "Times New Roman",
        "Times",
        "Tinos",
        "Liberation Serif",
        "Thorndale",
        "Thorndale AMT",
        "TeX Gyre Termes",
        "Nimbus Roman",
        "Nimbus Roman No9 L",
    ],
    &[
        "Arial",
        "Helvetica",
        "Arimo",
        "Liberation Sans",
        "Albany",
        "Albany AMT",
        "TeX Gyre Heros",
        "Nimbus Sans",
        "Nimbus Sans L",
    ],
    &[
        "Arial Narrow",
        "Helvetica Narrow",
        "Liberation Sans Narrow",
        "TeX Gyre Heros Cn",
        "Nimbus Sans Narrow",
    ],
    &[
        "Courier New",
        "Courier",
        "Courier Std",
        "Cousine",
        "Liberation Mono",
        "Cumberland",
        "Cumberland AMT",
        "TeX Gyre Cursor",
        "Nimbus Mono",
        "Nimbus Mono L",
        "Nimbus Mono PS",
    ],
    &["Georgia", "Gelasio"],
    &["Cambria", "Caladea"],
    &["Calibri", "Carlito"],
    &["Symbol", "SymbolNeu"],
    &["ITC Avant Garde Gothic", "Avant Garde", "TeX Gyre Adventor", "URW Gothic", "URW Gothic L"],
    &[
        "ITC Bookman",
        "Bookman",
        "Bookman Old Style",
        "TeX Gyre Bonum",
        "URW Bookman",
        "URW Bookman L",
        "Bookman URW",
    ],
    &["ITC Zapf Chancery", "Zapf Chancery", "TeX Gyre Chorus", "URW Chancery L", "Chancery URW", "Z003"],
    &["Palatino", "Palatino Linotype", "TeX Gyre Pagella", "URW Palladio L", "Palladio URW", "P052"],
    &[
        "New Century Schoolbook",
        "Century Schoolbook",
        "TeX Gyre Schola",
        "Century Schoolbook L",
        "Century SchoolBook URW",
        "C059",
    ],
];

/// The generic family of a named family (`45-latin.conf`; a family of [`METRIC_GROUPS`] is its
/// group's), `None` for a name the table does not know.
fn generic_of(name: &str) -> Option<Generic> {
    const SERIF: &[&str] = &[
        "Bitstream Vera Serif",
        "Cambria",
        "Constantia",
        "DejaVu Serif",
        "Elephant",
        "Garamond",
        "Georgia",
        "Liberation Serif",
        "Luxi Serif",
        "MS Serif",
        "Nimbus Roman No9 L",
        "Nimbus Roman",
        "Palatino Linotype",
        "Thorndale AMT",
        "Thorndale",
        "Times New Roman",
        "Times",
        "Noto Serif",
        "Palatino",
        "ITC Bookman",
        "New Century Schoolbook",
    ];
    const MONO: &[&str] = &[
        "Andale Mono",
        "Bitstream Vera Sans Mono",
        "Consolas",
        "Courier New",
        "Courier",
        "Courier Std",
        "Cumberland AMT",
        "Cumberland",
        "DejaVu Sans Mono",
        "Fixedsys",
        "Inconsolata",
        "Liberation Mono",
        "Luxi Mono",
        "Nimbus Mono L",
        "Nimbus Mono",
        "Nimbus Mono PS",
        "Terminal",
        "Noto Sans Mono",
    ];
    const SANS: &[&str] = &[
        "Albany AMT",
        "Albany",
        "Arial Unicode MS",
        "Arial",
        "Bitstream Vera Sans",
        "Britannic",
        "Calibri",
        "Candara",
        "Century Gothic",
        "Corbel",
        "DejaVu Sans",
        "Helvetica",
        "Haettenschweiler",
        "Liberation Sans",
        "MS Sans Serif",
        "Nimbus Sans L",
        "Nimbus Sans",
        "Luxi Sans",
        "Tahoma",
        "Trebuchet MS",
        "Twentieth Century",
        "Verdana",
        "Noto Sans",
    ];
    const FANTASY: &[&str] = &["Bauhaus Std", "Cooper Std", "Copperplate Gothic Std", "Impact"];
    const CURSIVE: &[&str] = &["Comic Sans MS", "ITC Zapf Chancery Std", "Zapfino", "ITC Zapf Chancery"];
    let n = fold(name);
    // A family of a metric group is classed as its group's first family.
    let lead = METRIC_GROUPS.iter().find(|g| g.iter().any(|f| fold(f) == n)).map(|g| fold(g[0]));
    let is = |list: &[&str]| list.iter().any(|f| fold(f) == n || lead.as_ref() == Some(&fold(f)));
    let classes: [(&[&str], Generic); 5] = [
        (SERIF, Generic::Serif),
        (MONO, Generic::Mono),
        (FANTASY, Generic::Fantasy),
        (CURSIVE, Generic::Cursive),
        (SANS, Generic::Sans),
    ];
    classes.iter().find(|(list, _)| is(list)).map(|(_, g)| *g)
}

/// A family name as fontconfig compares it: lower case, without spaces.
fn fold(name: &str) -> String {
    name.chars().filter(|c| !c.is_whitespace()).flat_map(char::to_lowercase).collect()
}

/// One family of a request.
#[derive(Clone, Debug)]
pub enum Wanted<'a> {
    /// A family by its name.
    Named(&'a str),
    /// `serif`.
    Serif,
    /// `sans-serif`.
    SansSerif,
    /// `monospace`.
    Monospace,
    /// `cursive`.
    Cursive,
    /// `fantasy`.
    Fantasy,
}

impl<'a> Wanted<'a> {
    /// A family as CSS spells it: the generic names (`serif`, `sans-serif`, `monospace`,
    /// `cursive`, `fantasy`) as generics, anything else as a name.
    pub fn parse(name: &'a str) -> Wanted<'a> {
        match name.trim() {
            "serif" => Wanted::Serif,
            "sans-serif" => Wanted::SansSerif,
            "monospace" => Wanted::Monospace,
            "cursive" => Wanted::Cursive,
            "fantasy" => Wanted::Fantasy,
            n => Wanted::Named(n),
        }
    }

    fn from_usvg(f: &'a usvg::FontFamily) -> Wanted<'a> {
        match f {
            usvg::FontFamily::Serif => Wanted::Serif,
            usvg::FontFamily::SansSerif => Wanted::SansSerif,
            usvg::FontFamily::Monospace => Wanted::Monospace,
            usvg::FontFamily::Cursive => Wanted::Cursive,
            usvg::FontFamily::Fantasy => Wanted::Fantasy,
            usvg::FontFamily::Named(n) if n == DEFAULT_FAMILY => Wanted::Named(BROWSER_DEFAULT),
            usvg::FontFamily::Named(n) => Wanted::Named(n),
        }
    }

    fn generic(&self) -> Option<Generic> {
        match self {
            Wanted::Named(_) => None,
            Wanted::Serif => Some(Generic::Serif),
            Wanted::SansSerif => Some(Generic::Sans),
            Wanted::Monospace => Some(Generic::Mono),
            Wanted::Cursive => Some(Generic::Cursive),
            Wanted::Fantasy => Some(Generic::Fantasy),
        }
    }
}

/// The families to try for a request, in order (see the module's rules).
fn candidates(families: &[Wanted]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let push = |out: &mut Vec<String>, n: &str| {
        if !out.iter().any(|m| fold(m) == fold(n)) {
            out.push(n.to_string());
        }
    };
    let mut defaults = Vec::new();
    for f in families {
        match f {
            Wanted::Named(n) => {
                push(&mut out, n);
                let key = fold(n);
                let group = METRIC_GROUPS.iter().find(|g| g.iter().any(|m| fold(m) == key));
                for m in group.into_iter().flat_map(|g| g.iter()) {
                    push(&mut out, m);
                }
                defaults.extend(generic_of(n));
            }
            g => {
                defaults.extend(g.generic());
                for m in g.generic().map_or(&[][..], preferred) {
                    push(&mut out, m);
                }
            }
        }
    }
    // Where the list says nothing of its class, sans-serif (`49-sansserif.conf`); and after
    // everything, sans-serif's list too.
    defaults.push(Generic::Sans);
    for g in defaults {
        for m in preferred(g) {
            push(&mut out, m);
        }
    }
    out
}

/// The system's fonts, loaded on first use and kept for the process.
pub fn system_fonts() -> &'static Arc<Database> {
    static DB: OnceLock<Arc<Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = Database::new();
        db.load_system_fonts();
        Arc::new(db)
    })
}

/// A database's families by their folded names, and the names in a fixed order.
struct Families {
    by_fold: HashMap<String, String>,
    sorted: Vec<String>,
}

impl Families {
    fn of(db: &Database) -> Families {
        let mut by_fold = HashMap::new();
        for face in db.faces() {
            for (n, _) in &face.families {
                by_fold.entry(fold(n)).or_insert_with(|| n.clone());
            }
        }
        let mut sorted: Vec<String> = by_fold.values().cloned().collect();
        sorted.sort();
        Families { by_fold, sorted }
    }
}

/// The face fontconfig's rules choose for `families` with this weight, style and stretch, among
/// the faces of `db`; `None` only where `db` has no face.
fn choose(db: &Database, families: &[Wanted], weight: u16, style: Style, stretch: Stretch) -> Option<ID> {
    static SYSTEM: OnceLock<Families> = OnceLock::new();
    let own;
    let installed = if std::ptr::eq(db, &**system_fonts()) {
        SYSTEM.get_or_init(|| Families::of(db))
    } else {
        own = Families::of(db);
        &own
    };
    let query = |name: &str| {
        db.query(&Query { families: &[Family::Name(name)], weight: Weight(weight), stretch, style })
    };
    candidates(families)
        .iter()
        .filter_map(|n| installed.by_fold.get(&fold(n)))
        .find_map(|exact| query(exact))
        .or_else(|| installed.sorted.iter().find_map(|n| query(n)))
}

fn style_of(s: usvg::FontStyle) -> Style {
    match s {
        usvg::FontStyle::Normal => Style::Normal,
        usvg::FontStyle::Italic => Style::Italic,
        usvg::FontStyle::Oblique => Style::Oblique,
    }
}

fn stretch_of(s: usvg::FontStretch) -> Stretch {
    use usvg::FontStretch as S;
    match s {
        S::UltraCondensed => Stretch::UltraCondensed,
        S::ExtraCondensed => Stretch::ExtraCondensed,
        S::Condensed => Stretch::Condensed,
        S::SemiCondensed => Stretch::SemiCondensed,
        S::Normal => Stretch::Normal,
        S::SemiExpanded => Stretch::SemiExpanded,
        S::Expanded => Stretch::Expanded,
        S::ExtraExpanded => Stretch::ExtraExpanded,
        S::UltraExpanded => Stretch::UltraExpanded,
    }
}

/// The face for a usvg font among `db`'s, by the module's rules: usvg's `select_font` in
/// `--text outline`, and the face text is measured in otherwise.
pub fn select(font: &usvg::Font, db: &Database) -> Option<ID> {
    let families: Vec<Wanted> = font.families().iter().map(Wanted::from_usvg).collect();
    let (weight, style, stretch) = (font.weight(), style_of(font.style()), stretch_of(font.stretch()));
    if !std::ptr::eq(db, &**system_fonts()) {
        return choose(db, &families, weight, style, stretch);
    }
    // The system's fonts do not change within the process: each font is chosen once.
    type Key = (Vec<String>, u16, Style, Stretch);
    static CHOSEN: OnceLock<Mutex<HashMap<Key, Option<ID>>>> = OnceLock::new();
    let key: Key = (families.iter().map(|f| format!("{f:?}")).collect(), weight, style, stretch);
    let chosen = CHOSEN.get_or_init(Default::default);
    if let Some(id) = chosen.lock().ok().and_then(|m| m.get(&key).copied()) {
        return id;
    }
    let id = choose(db, &families, weight, style, stretch);
    if let Ok(mut m) = chosen.lock() {
        m.insert(key, id);
    }
    id
}

/// The font a usvg font asks for first by name, and the installed family chosen for it, where
/// they differ and their widths differ too (not the same family, nor one metric group): text then
/// runs to the chosen font's widths, as a browser here would set it, not the layout's author's.
/// `None` where the first family is generic, is installed, or no font is.
pub fn substitute(font: &usvg::Font) -> Option<(String, String)> {
    let usvg::FontFamily::Named(wanted) = font.families().first()? else { return None };
    if wanted == DEFAULT_FAMILY {
        return None;
    }
    let db = system_fonts();
    let chosen = family_name(db.face(select(font, db)?)?)?;
    let (w, c) = (fold(wanted), fold(&chosen));
    let same_widths = w == c
        || METRIC_GROUPS.iter().any(|g| g.iter().any(|f| fold(f) == w) && g.iter().any(|f| fold(f) == c));
    (!same_widths).then(|| (wanted.trim().to_string(), chosen))
}

/// A face's family as fontconfig's `family[0]` gives it: its English name, else its first.
fn family_name(face: &fontdb::FaceInfo) -> Option<String> {
    face.families
        .iter()
        .find(|(_, l)| *l == fontdb::Language::English_UnitedStates)
        .or(face.families.first())
        .map(|(n, _)| n.clone())
}

/// An installed face, as [`matched_font`] names it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MatchedFont {
    /// Its family (the first name the font gives, as fontconfig's `family[0]`).
    pub family: String,
    /// Its CSS weight (400 regular, 700 bold).
    pub weight: u16,
    /// Whether it is italic or oblique.
    pub italic: bool,
}

/// The installed face fontconfig's rules choose for a CSS font (`families` as CSS spells them,
/// generics included; a CSS weight; italic or not), `None` where no font is installed.
///
/// ```
/// use penplot::input::svg::font_match::matched_font;
/// if let Some(f) = matched_font(&["Times", "serif"], 700, false) {
///     assert!(!f.family.is_empty());
/// }
/// ```
pub fn matched_font(families: &[&str], weight: u16, italic: bool) -> Option<MatchedFont> {
    let db = system_fonts();
    let wanted: Vec<Wanted> = families.iter().map(|f| Wanted::parse(f)).collect();
    let style = if italic { Style::Italic } else { Style::Normal };
    let id = choose(db, &wanted, weight, style, Stretch::Normal)?;
    let face = db.face(id)?;
    let family = family_name(face)?;
    Some(MatchedFont { family, weight: face.weight.0, italic: face.style != Style::Normal })
}

/// How a run of text is to be measured.
pub struct Run<'a> {
    /// The span's font.
    pub font: &'a usvg::Font,
    /// The span's font size, user units.
    pub size: f64,
    /// Whether kerning applies (`font-kerning`).
    pub kerning: bool,
    /// Whether small capitals are asked for (`font-variant: small-caps`).
    pub small_caps: bool,
}

/// The advance width of `text` set in the installed face fontconfig's rules choose for the run's
/// font, shaped as usvg shapes it (rustybuzz: kerning, ligatures), user units, without letter or
/// word spacing; characters the face lacks measured in a face that has them. `None` where no font
/// is installed (or the face cannot be read).
pub fn advance(run: &Run, text: &str) -> Option<f64> {
    let db = system_fonts();
    if db.is_empty() {
        return None;
    }
    let id = select(run.font, db)?;
    let (style, weight) = (style_of(run.font.style()), run.font.weight());
    db.with_face_data(id, |data, index| {
        let face = rustybuzz::Face::from_slice(data, index)?;
        let per_unit = run.size / f64::from(face.units_per_em().max(1));
        let mut buffer = rustybuzz::UnicodeBuffer::new();
        buffer.push_str(text);
        let mut features = Vec::new();
        if run.small_caps {
            features.push(rustybuzz::Feature::new(rustybuzz::ttf_parser::Tag::from_bytes(b"smcp"), 1, ..));
        }
        if !run.kerning {
            features.push(rustybuzz::Feature::new(rustybuzz::ttf_parser::Tag::from_bytes(b"kern"), 0, ..));
        }
        let out = rustybuzz::shape(&face, &features, buffer);
        let mut units = 0.0;
        let mut width = 0.0;
        for (info, pos) in out.glyph_infos().iter().zip(out.glyph_positions()) {
            if info.glyph_id != 0 {
                units += f64::from(pos.x_advance);
                continue;
            }
            let c = text.get(info.cluster as usize..).and_then(|s| s.chars().next());
            match c.and_then(|c| fallback_advance(db, id, c, style, weight)) {
                Some(w) => width += w * run.size,
                None => units += f64::from(pos.x_advance),
            }
        }
        Some(units * per_unit + width)
    })
    .flatten()
}

/// The advance per em of `c` in another face that has it, of the same style and weight where
/// one does (as usvg's fallback chooses), looked up once per character and style.
fn fallback_advance(db: &Database, base: ID, c: char, style: Style, weight: u16) -> Option<f64> {
    type Key = (char, bool, u16);
    static CACHE: OnceLock<Mutex<HashMap<Key, Option<f64>>>> = OnceLock::new();
    let key = (c, style != Style::Normal, weight);
    let cache = CACHE.get_or_init(Default::default);
    if let Some(v) = cache.lock().ok().and_then(|m| m.get(&key).copied()) {
        return v;
    }
    let per_em = |id: ID| {
        db.with_face_data(id, |data, index| {
            let f = rustybuzz::ttf_parser::Face::parse(data, index).ok()?;
            let g = f.glyph_index(c)?;
            Some(f64::from(f.glyph_hor_advance(g)?) / f64::from(f.units_per_em().max(1)))
        })
        .flatten()
    };
    let like = |f: &fontdb::FaceInfo| f.style == style && f.weight.0 == weight;
    let others = || db.faces().filter(|f| f.id != base);
    let v = others()
        .filter(|f| like(f))
        .find_map(|f| per_em(f.id))
        .or_else(|| others().find_map(|f| per_em(f.id)));
    if let Ok(mut m) = cache.lock() {
        m.insert(key, v);
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidates_follow_fontconfig_order() {
        let c = candidates(&[Wanted::Named("Times"), Wanted::Serif]);
        // The name itself, its metric aliases, then serif's list.
        assert_eq!(c[0], "Times");
        let pos = |n: &str| c.iter().position(|m| *m == n).unwrap();
        assert!(pos("Liberation Serif") < pos("DejaVu Serif"), "{c:?}");
        assert!(pos("DejaVu Serif") < pos("DejaVu Sans"), "{c:?}");
        let u = candidates(&[Wanted::Named("Some Unknown Font")]);
        assert_eq!(u[1], "Noto Sans", "{u:?}");
        assert_eq!(generic_of("courier new"), Some(Generic::Mono));
        assert_eq!(generic_of("Tinos"), Some(Generic::Serif));
        assert_eq!(generic_of("Arimo"), Some(Generic::Sans));
        assert_eq!(generic_of("TeX Gyre Pagella"), Some(Generic::Serif));
        assert_eq!(generic_of("ArialMT"), None);
        // An unknown name says nothing of the class: the serif of a family after it decides.
        let c = candidates(&[Wanted::Named("ArialMT"), Wanted::Named("Times")]);
        let pos = |n: &str| c.iter().position(|m| *m == n).unwrap();
        assert!(pos("DejaVu Serif") < pos("DejaVu Sans"), "{c:?}");
    }
}
