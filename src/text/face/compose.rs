//! Unicode beyond the printable ASCII records: which record stands for a Greek or Cyrillic letter
//! in the faces that hold them, and how the characters the data lacks are built.
//!
//! The Hershey files hold 95 glyphs each. Latin faces get the letters of Latin-1 and Latin
//! Extended-A from a base letter and an accent drawn in the face's units (the accent centred over
//! the top of the letter's ink, so it follows an italic's slant; `i` and `j` lose their dot first),
//! the common typographic punctuation from the face's own marks (`‘` is the face's `` ` ``, `…` three
//! of its full stops), and Greek, Cyrillic and a few symbols from sibling faces. What cannot be
//! built faithfully is substituted by glyphs that read alike (`ß` → `ss`), and the layout warns.

use super::{Coverage, Face, Glyph, Script, UNITS_PER_CAP, X_HEIGHT};
use crate::geom::Point;
use std::collections::HashMap;

/// One Hershey font unit, in cap heights.
const U: f64 = 1.0 / UNITS_PER_CAP;

/// Greek capitals and small letters in alphabetical order, and the keys of alphabetical Greek
/// faces (A = Α … X = Ω).
const GREEK_UPPER: &str = "ΑΒΓΔΕΖΗΘΙΚΛΜΝΞΟΠΡΣΤΥΦΧΨΩ";
const GREEK_LOWER: &str = "αβγδεζηθικλμνξοπρστυφχψω";
const ALPHA_KEYS_UPPER: &str = "ABCDEFGHIJKLMNOPQRSTUVWX";
const ALPHA_KEYS_LOWER: &str = "abcdefghijklmnopqrstuvwx";
/// The same letters as the Symbol font puts them (C = Χ, F = Φ, Q = Θ, …).
const SYMBOL_GREEK_UPPER: &str = "ΑΒΧΔΕΦΓΗΙΚΛΜΝΟΠΘΡΣΤΥΩΞΨΖ";
const SYMBOL_GREEK_LOWER: &str = "αβχδεφγηικλμνοπθρστυωξψζ";
const SYMBOL_KEYS_UPPER: &str = "ABCDEFGHIKLMNOPQRSTUWXYZ";
const SYMBOL_KEYS_LOWER: &str = "abcdefghiklmnopqrstuwxyz";
/// The Russian alphabet and the keys of the Cyrillic face (Й is composed: its key holds И).
const CYRILLIC_UPPER: &str = "АБВГДЕЖЗИКЛМНОПРСТУФХЦЧШЩЪЫЬЭЮЯ";
const CYRILLIC_KEYS_UPPER: &str = "ABVGD[HZIKLMNOPRSTYFX`JQW]$_CU^";
const CYRILLIC_LOWER: &str = "абвгдежзийклмнопрстуфхцчшщъыьэюя";
const CYRILLIC_KEYS_LOWER: &str = "abvgd{hzieklmnoprstyfx%jqw|&~cu}";
/// Symbols of the symbol face and their keys.
const SYMBOLS: &str = "§♠♥♦♣★√ﬀﬁﬂﬃﬄ○□△◇☆●■";
const SYMBOL_KEYS: &str = "imnop~uxyz{|HIJKLPQ";

/// The accents, each drawn in Hershey units from an anchor on the letter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mark {
    Acute,
    Grave,
    Circumflex,
    Tilde,
    Diaeresis,
    Ring,
    Macron,
    Breve,
    Dot,
    Caron,
    DoubleAcute,
    /// The caron of ď, ť, ľ: an apostrophe after the letter.
    Apostrophe,
    Cedilla,
    CommaBelow,
    Ogonek,
}

impl Mark {
    fn below(self) -> bool {
        matches!(self, Mark::Cedilla | Mark::CommaBelow | Mark::Ogonek)
    }
}

/// Accented letters: (mark, pairs of the letter and its base).
const ACCENTED: &[(Mark, &str)] = &[
    (Mark::Acute, "ÁAáaÉEéeÍIíiÓOóoÚUúuÝYýyĆCćcĹLĺlŃNńnŔRŕrŚSśsŹZźz"),
    (Mark::Grave, "ÀAàaÈEèeÌIìiÒOòoÙUùu"),
    (Mark::Circumflex, "ÂAâaÊEêeÎIîiÔOôoÛUûuĈCĉcĜGĝgĤHĥhĴJĵjŜSŝsŴWŵwŶYŷy"),
    (Mark::Tilde, "ÃAãaÑNñnÕOõoĨIĩiŨUũu"),
    (Mark::Diaeresis, "ÄAäaËEëeÏIïiÖOöoÜUüuÿyŸY"),
    (Mark::Ring, "ÅAåaŮUůu"),
    (Mark::Macron, "ĀAāaĒEēeĪIīiŌOōoŪUūu"),
    (Mark::Breve, "ĂAăaĔEĕeĞGğgĬIĭiŎOŏoŬUŭu"),
    (Mark::Dot, "ĊCċcĖEėeĠGġgİIŻZżz"),
    (Mark::Caron, "ČCčcĎDĚEěeŇNňnŘRřrŠSšsŤTŽZžz"),
    (Mark::DoubleAcute, "ŐOőoŰUűu"),
    (Mark::Apostrophe, "ďdťtľlĽL"),
    (Mark::Cedilla, "ÇCçcŞSşsŢTţt"),
    (Mark::CommaBelow, "ĢGĶKķkĻLļlŅNņnŖRŗrȘSșsȚTțt"),
    (Mark::Ogonek, "ĄAąaĘEęeĮIįiŲUųu"),
];

/// Greek letters with tonos or dialytika, on their base letters.
const GREEK_ACCENTED: &[(Mark, &str)] =
    &[(Mark::Acute, "ΆΑΈΕΉΗΊΙΌΟΎΥΏΩάαέεήηίιόουυώω"), (Mark::Diaeresis, "ΪΙΫΥϊιϋυ")];

/// Characters stood in for by others that read alike, with a warning.
const SUBSTITUTES: &[(char, &str)] = &[
    ('ß', "ss"),
    ('ẞ', "SS"),
    ('Æ', "AE"),
    ('æ', "ae"),
    ('Œ', "OE"),
    ('œ', "oe"),
    ('Ĳ', "IJ"),
    ('ĳ', "ij"),
    ('Þ', "Th"),
    ('þ', "th"),
    ('ð', "d"),
    ('ſ', "s"),
    ('ŉ', "'n"),
    ('©', "(C)"),
    ('®', "(R)"),
    ('¦', "|"),
];

/// Characters that are another printable ASCII character (or a run of them) in every sense that
/// matters on paper: set with it, silently.
const SAME: &[(char, &str)] = &[
    ('\u{2010}', "-"),
    ('\u{2011}', "-"),
    ('\u{2012}', "-"),
    ('\u{2013}', "-"),
    ('\u{2212}', "-"),
    ('\u{2018}', "`"),
    ('\u{2019}', "'"),
    ('\u{201A}', ","),
    ('\u{201C}', "``"),
    ('\u{201D}', "\""),
    ('\u{201E}', ",,"),
    ('\u{2026}', "..."),
    ('\u{2032}', "'"),
    ('\u{2033}', "\""),
    ('\u{2044}', "/"),
    ('\u{02C6}', "^"),
    ('\u{02DC}', "~"),
    ('\u{2215}', "/"),
    ('\u{2217}', "*"),
];

/// Spaces of other widths, set as the face's space; and characters with no width at all (soft
/// hyphen, zero-width space and joiners, word joiner, byte-order mark), set as nothing.
const SPACES: &str = "\u{a0}\u{2000}\u{2001}\u{2002}\u{2003}\u{2004}\u{2005}\u{2006}\u{2007}\u{2008}\u{2009}\u{200A}\u{202F}\u{205F}\u{3000}";
const ZERO_WIDTH: &str = "\u{ad}\u{200B}\u{200C}\u{200D}\u{2060}\u{FEFF}";

/// What builds on a face's own records: its ASCII glyphs, and the map from other characters to keys.
struct Ctx<'a> {
    ascii: &'a [Glyph],
    keys: HashMap<char, char>,
}

impl Ctx<'_> {
    /// The face's glyph for a printable ASCII character, or for a letter its keys map.
    fn get(&self, c: char) -> Option<&Glyph> {
        let c = self.keys.get(&c).copied().unwrap_or(c);
        let code = c as u32;
        if (32..127).contains(&code) {
            self.ascii.get((code - 32) as usize)
        } else {
            None
        }
    }

    /// The glyph of `c` to put an accent on: `i` and `j` without the dot above their x-height.
    fn base(&self, c: char) -> Option<Glyph> {
        let g = self.get(c)?;
        let mut g = g.clone();
        if matches!(c, 'i' | 'j') {
            let keep: Vec<Vec<Point>> =
                g.strokes.iter().filter(|s| s.iter().any(|p| p.y <= X_HEIGHT + U)).cloned().collect();
            if !keep.is_empty() {
                g.strokes = keep;
            }
        }
        Some(g)
    }

    /// The face's full stop, centred on the origin, to draw dots with.
    fn dot(&self) -> Vec<Vec<Point>> {
        match self.get('.') {
            Some(g) if !g.strokes.is_empty() => {
                let c = g.bounds().center();
                g.strokes.iter().map(|s| s.iter().map(|p| *p - c).collect()).collect()
            }
            _ => vec![vec![Point::new(-0.5 * U, 0.0), Point::new(0.5 * U, 0.0)]],
        }
    }

    /// `base` with `mark` added: above the top of its ink (centred on the top quarter of it, so
    /// an italic letter's accent leans with it), or below its foot.
    fn mark(&self, base: char, mark: Mark) -> Option<Glyph> {
        let mut g = self.base(base)?;
        let b = g.bounds();
        if b.is_empty() {
            return None;
        }
        let h = b.height();
        let band = |top: bool| {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in g.strokes.iter().flatten() {
                let inside = if top { p.y >= b.max.y - 0.25 * h } else { p.y <= b.min.y + 0.2 * h };
                if inside {
                    lo = lo.min(p.x);
                    hi = hi.max(p.x);
                }
            }
            (lo, hi)
        };
        let upper = base.is_uppercase();
        let strokes: Vec<Vec<Point>> = if mark.below() {
            let (lo, hi) = band(false);
            let anchor = match mark {
                Mark::Ogonek => Point::new(hi - U, b.min.y),
                _ => Point::new((lo + hi) / 2.0, b.min.y),
            };
            self.mark_strokes(mark, anchor)
        } else if mark == Mark::Apostrophe {
            let q = self.get('\'')?;
            let qb = q.bounds();
            let shift = Point::new(b.max.x + 1.5 * U - qb.min.x, b.max.y - qb.max.y);
            g.right += qb.width() + 1.5 * U;
            q.strokes.iter().map(|s| s.iter().map(|p| *p + shift).collect()).collect()
        } else {
            let (lo, hi) = band(true);
            let gap = if upper { 1.5 * U } else { 2.0 * U };
            self.mark_strokes(mark, Point::new((lo + hi) / 2.0, b.max.y + gap))
        };
        g.strokes.extend(strokes);
        Some(g)
    }

    /// The strokes of a mark at `a` (above marks rise from it, below marks hang from it).
    fn mark_strokes(&self, mark: Mark, a: Point) -> Vec<Vec<Point>> {
        let line = |pts: &[(f64, f64)]| -> Vec<Point> {
            pts.iter().map(|&(x, y)| a + Point::new(x * U, y * U)).collect()
        };
        let dot_at = |x: f64, y: f64| -> Vec<Vec<Point>> {
            let at = a + Point::new(x * U, y * U);
            self.dot().into_iter().map(|s| s.into_iter().map(|p| p * 0.8 + at).collect()).collect()
        };
        match mark {
            Mark::Acute => vec![line(&[(-1.0, 0.0), (2.0, 3.5)])],
            Mark::Grave => vec![line(&[(1.0, 0.0), (-2.0, 3.5)])],
            Mark::Circumflex => vec![line(&[(-3.0, 0.0), (0.0, 3.0), (3.0, 0.0)])],
            Mark::Caron => vec![line(&[(-3.0, 3.0), (0.0, 0.0), (3.0, 3.0)])],
            Mark::Breve => vec![line(&[
                (-3.0, 3.0),
                (-2.6, 1.6),
                (-1.6, 0.5),
                (0.0, 0.0),
                (1.6, 0.5),
                (2.6, 1.6),
                (3.0, 3.0),
            ])],
            Mark::Macron => vec![line(&[(-3.5, 1.0), (3.5, 1.0)])],
            Mark::Tilde => vec![line(&[
                (-3.5, 0.3),
                (-3.3, 1.5),
                (-2.5, 2.3),
                (-1.5, 2.3),
                (1.5, 0.7),
                (2.5, 0.7),
                (3.3, 1.5),
                (3.5, 2.7),
            ])],
            Mark::DoubleAcute => {
                vec![line(&[(-2.8, 0.0), (-0.5, 3.5)]), line(&[(0.5, 0.0), (2.8, 3.5)])]
            }
            Mark::Diaeresis => {
                let mut d = dot_at(-2.5, 1.0);
                d.extend(dot_at(2.5, 1.0));
                d
            }
            Mark::Dot => dot_at(0.0, 1.0),
            Mark::Ring => {
                let n = 12;
                vec![(0..=n)
                    .map(|k| {
                        let t = std::f64::consts::TAU * k as f64 / n as f64;
                        a + Point::new(1.8 * t.sin() * U, (1.8 + 1.8 * t.cos()) * U)
                    })
                    .collect()]
            }
            Mark::Cedilla => {
                vec![line(&[(0.5, 0.0), (0.5, -1.5), (2.0, -2.2), (2.0, -3.5), (0.8, -4.3), (-1.0, -4.3)])]
            }
            Mark::CommaBelow => match self.get(',') {
                Some(c) if !c.strokes.is_empty() => {
                    let cb = c.bounds();
                    let shift = a + Point::new(-cb.center().x, -1.5 * U - cb.max.y);
                    c.strokes.iter().map(|s| s.iter().map(|p| *p + shift).collect()).collect()
                }
                _ => vec![line(&[(0.5, -1.5), (-0.5, -4.0)])],
            },
            Mark::Ogonek => vec![line(&[(0.0, 0.0), (-1.5, -1.5), (-1.5, -3.0), (0.0, -4.0), (1.5, -3.5)])],
            Mark::Apostrophe => Vec::new(),
        }
    }

    /// Glyphs set one after the other as one glyph: each `(character, scale, raise)` scaled about
    /// its origin, raised by `raise` cap heights, its cell following the previous one's.
    fn parts(&self, parts: &[(char, f64, f64)]) -> Option<Glyph> {
        let mut out = Glyph::default();
        let mut x = 0.0;
        for (i, &(c, s, raise)) in parts.iter().enumerate() {
            let g = self.get(c)?;
            if i == 0 {
                out.left = g.left * s;
                x = g.left * s;
            }
            let dx = x - g.left * s;
            out.strokes.extend(g.mapped(|p| Point::new(p.x * s + dx, p.y * s + raise)).strokes);
            x += g.advance() * s;
        }
        out.right = x;
        Some(out)
    }

    /// `c` scaled by `s` about its ink's centre, then moved so that centre is at height `y`.
    fn centred(&self, c: char, s: f64, y: f64) -> Option<Glyph> {
        let g = self.get(c)?;
        let m = g.bounds().center();
        Some(g.mapped(|p| Point::new(m.x + (p.x - m.x) * s, y + (p.y - m.y) * s)))
    }

    /// A glyph of strokes in Hershey units (y up from the baseline) with bearings.
    fn own(strokes: &[&[(f64, f64)]], left: f64, right: f64) -> Glyph {
        Glyph {
            strokes: strokes
                .iter()
                .map(|s| s.iter().map(|&(x, y)| Point::new(x * U, y * U)).collect())
                .collect(),
            left: left * U,
            right: right * U,
        }
    }

    /// The characters built for a Latin face that are neither accented letters nor substitutes.
    fn latin_special(&self, c: char) -> Option<Glyph> {
        let with = |base: char, extra: &dyn Fn(&Glyph) -> Vec<Vec<Point>>| -> Option<Glyph> {
            let mut g = self.base(base)?;
            let more = extra(&g);
            g.strokes.extend(more);
            Some(g)
        };
        let hbar = |y: f64, x0: f64, x1: f64| vec![Point::new(x0, y), Point::new(x1, y)];
        let turned = |ch: char| -> Option<Glyph> {
            // Turned about its ink's centre, then lowered so its top sits at the x-height.
            let g = self.get(ch)?;
            let m = g.bounds().center();
            let t = g.mapped(|p| Point::new(2.0 * m.x - p.x, 2.0 * m.y - p.y));
            let top = t.bounds().max.y;
            Some(t.mapped(|p| Point::new(p.x, p.y - (top - X_HEIGHT))))
        };
        let spacing = |mark: Mark| -> Glyph {
            let mut g = Ctx::own(&[], -5.0, 5.0);
            g.strokes = self.mark_strokes(mark, Point::new(0.0, X_HEIGHT + 2.0 * U));
            g
        };
        match c {
            '¡' => turned('!'),
            '¿' => turned('?'),
            '¢' => with('c', &|g| {
                let b = g.bounds();
                vec![vec![
                    Point::new(b.center().x, b.min.y - 2.0 * U),
                    Point::new(b.center().x, b.max.y + 2.0 * U),
                ]]
            }),
            '£' => with('L', &|g| {
                let x = g.bounds().min.x;
                vec![hbar(0.45, x - 3.0 * U, x + 5.0 * U)]
            }),
            '¥' => with('Y', &|g| {
                let b = g.bounds();
                let (x0, x1) = (b.center().x - 4.0 * U, b.center().x + 4.0 * U);
                vec![hbar(0.22, x0, x1), hbar(0.4, x0, x1)]
            }),
            '€' => with('C', &|g| {
                let b = g.bounds();
                let (x0, x1) = (b.min.x - 3.0 * U, b.min.x + 0.6 * b.width());
                vec![hbar(0.42, x0, x1), hbar(0.58, x0, x1)]
            }),
            'Ø' | 'ø' => with(if c == 'Ø' { 'O' } else { 'o' }, &|g| {
                let b = g.bounds();
                vec![vec![b.min - Point::splat(U), b.max + Point::splat(U)]]
            }),
            'Đ' | 'Ð' => with('D', &|g| {
                let x = g.bounds().min.x;
                vec![hbar(0.5, x - 2.5 * U, x + 4.0 * U)]
            }),
            'đ' => with('d', &|g| {
                let b = g.bounds();
                vec![hbar(0.85, b.max.x - 4.0 * U, b.max.x + 2.0 * U)]
            }),
            'Ħ' => with('H', &|g| {
                let b = g.bounds();
                vec![hbar(0.78, b.min.x - 2.0 * U, b.max.x + 2.0 * U)]
            }),
            'ħ' => with('h', &|g| {
                let b = g.bounds();
                vec![hbar(0.85, b.min.x - 2.5 * U, b.min.x + 4.0 * U)]
            }),
            'Ŧ' | 'ŧ' => with(if c == 'Ŧ' { 'T' } else { 't' }, &|g| {
                let b = g.bounds();
                vec![hbar(0.45, b.center().x - 3.0 * U, b.center().x + 3.0 * U)]
            }),
            'Ł' | 'ł' => with(if c == 'Ł' { 'L' } else { 'l' }, &|g| {
                let b = g.bounds();
                let x = if c == 'Ł' { b.min.x } else { b.center().x };
                let y = if c == 'Ł' { 0.45 } else { 0.5 };
                vec![vec![Point::new(x - 3.0 * U, y - 2.0 * U), Point::new(x + 3.0 * U, y + 2.0 * U)]]
            }),
            'ı' => self.base('i'),
            'ȷ' => self.base('j'),
            '¬' => Some(Ctx::own(&[&[(-7.0, 9.0), (7.0, 9.0), (7.0, 5.0)]], -10.0, 10.0)),
            '°' => {
                let mut g = Ctx::own(&[], -5.0, 5.0);
                g.strokes = self.mark_strokes(Mark::Ring, Point::new(0.0, 1.0 - 3.6 * U));
                g.strokes = g
                    .strokes
                    .iter()
                    .map(|s| s.iter().map(|p| Point::new(p.x * 1.3, 1.0 + (p.y - 1.0) * 1.3)).collect())
                    .collect();
                Some(g)
            }
            '±' => {
                let mut g = self.centred('+', 0.8, 11.0 * U)?;
                let b = g.bounds();
                g.strokes.push(hbar(b.min.y - 2.0 * U, b.min.x, b.max.x));
                Some(g)
            }
            '×' => {
                let g = self.get('+')?;
                let m = g.bounds().center();
                let (s, c45) = (0.7, std::f64::consts::FRAC_1_SQRT_2);
                Some(g.mapped(|p| {
                    let d = (p - m) * s;
                    m + Point::new(c45 * (d.x - d.y), c45 * (d.x + d.y))
                }))
            }
            '÷' => {
                let mut g = self.get('-')?.clone();
                let m = g.bounds().center();
                for dy in [-5.0 * U, 5.0 * U] {
                    let at = m + Point::new(0.0, dy);
                    g.strokes.extend(self.dot().into_iter().map(|s| s.into_iter().map(|p| p + at).collect()));
                }
                Some(g)
            }
            '·' | '\u{2219}' | '\u{22C5}' => self.centred('.', 1.0, X_HEIGHT / 2.0),
            '•' => self.centred('.', 2.0, X_HEIGHT / 2.0),
            '¹' => self.parts(&[('1', 0.6, 0.5)]),
            '²' => self.parts(&[('2', 0.6, 0.5)]),
            '³' => self.parts(&[('3', 0.6, 0.5)]),
            'ª' => self.parts(&[('a', 0.6, 0.5)]),
            'º' => self.parts(&[('o', 0.6, 0.5)]),
            '¼' => self.parts(&[('1', 0.6, 0.5), ('/', 0.7, 0.05), ('4', 0.6, 0.0)]),
            '½' => self.parts(&[('1', 0.6, 0.5), ('/', 0.7, 0.05), ('2', 0.6, 0.0)]),
            '¾' => self.parts(&[('3', 0.6, 0.5), ('/', 0.7, 0.05), ('4', 0.6, 0.0)]),
            '™' => self.parts(&[('T', 0.6, 0.5), ('M', 0.6, 0.5)]),
            '«' => self.parts(&[('<', 0.55, 0.1), ('<', 0.55, 0.1)]),
            '»' => self.parts(&[('>', 0.55, 0.1), ('>', 0.55, 0.1)]),
            '‹' => self.parts(&[('<', 0.55, 0.1)]),
            '›' => self.parts(&[('>', 0.55, 0.1)]),
            '∞' => {
                // The face's 8 on its side, at the height of the small letters' middle.
                let g = self.get('8')?;
                let b = g.bounds();
                if b.is_empty() {
                    return None;
                }
                let (m, k) = (b.center(), 0.9);
                let mut inf = g.mapped(|p| {
                    let d = p - m;
                    Point::new(-d.y * k, X_HEIGHT / 2.0 + d.x * k)
                });
                let half = b.height() * k / 2.0;
                inf.left = -half - 2.0 * U;
                inf.right = half + 2.0 * U;
                Some(inf)
            }
            '—' | '―' => {
                let g = self.get('-')?;
                Some(Glyph {
                    strokes: g.mapped(|p| Point::new(p.x * 1.6, p.y)).strokes,
                    left: g.left * 1.6,
                    right: g.right * 1.6,
                })
            }
            '´' => Some(spacing(Mark::Acute)),
            '¨' => Some(spacing(Mark::Diaeresis)),
            '¯' => Some(spacing(Mark::Macron)),
            '˘' => Some(spacing(Mark::Breve)),
            '˙' => Some(spacing(Mark::Dot)),
            '˚' => Some(spacing(Mark::Ring)),
            '˝' => Some(spacing(Mark::DoubleAcute)),
            'ˇ' => Some(spacing(Mark::Caron)),
            '¸' => {
                let mut g = Ctx::own(&[], -5.0, 5.0);
                g.strokes = self.mark_strokes(Mark::Cedilla, Point::new(0.0, 0.0));
                Some(g)
            }
            _ => None,
        }
    }
}

/// Pairs of characters: `(a, b)` for the n-th char of each string.
fn zip(a: &'static str, b: &'static str) -> impl Iterator<Item = (char, char)> {
    a.chars().zip(b.chars())
}

/// Gives a Latin face's ASCII `-` and `'` the shapes they have in text fonts, keeping Hershey's
/// own glyphs for the characters they really are.
///
/// Hershey drew `-` as a minus sign, 18 units long, as wide as an en dash: set as a hyphen it
/// opens gaps in hyphenated words. It becomes a bar of [`HYPHEN_INK`] units (about a quarter em,
/// as DejaVu and Times draw theirs) with the face's bearings; U+2010 and U+2011 follow it, and the
/// long bar stays for the en dash, the figure dash and the minus sign (U+2013, U+2012, U+2212),
/// which `extras` built from it. Some faces drew `'` as a closing quote (a comma shape): it
/// becomes one mark of the face's own straight `"`, as a typewriter's apostrophe is; `’` (U+2019)
/// keeps the curly glyph.
pub(crate) fn typewriter_marks(ascii: &mut [Glyph], extra: &mut HashMap<char, (Glyph, Coverage)>) {
    let index = |c: char| (c as usize) - 32;
    if let Some(minus) = ascii.get(index('-')).cloned() {
        let b = minus.bounds();
        if !b.is_empty() && b.width() > HYPHEN_INK * U {
            let (m, k) = (b.center().x, HYPHEN_INK * U / b.width());
            let side = 3.0 * U;
            let mut hyphen = minus.mapped(|p| Point::new(m + (p.x - m) * k, p.y));
            hyphen.left = m - HYPHEN_INK * U / 2.0 - side;
            hyphen.right = m + HYPHEN_INK * U / 2.0 + side;
            for c in ['\u{2010}', '\u{2011}'] {
                extra.insert(c, (hyphen.clone(), Coverage::Composed));
            }
            ascii[index('-')] = hyphen;
        }
    }
    let (Some(quote), Some(pair)) = (ascii.get(index('\'')).cloned(), ascii.get(index('"'))) else {
        return;
    };
    let pb = pair.bounds();
    let left: Vec<Vec<Point>> =
        pair.strokes.iter().filter(|s| s.iter().all(|p| p.x < pb.center().x)).cloned().collect();
    // A straight mark's strokes run one way down; a comma-shaped one turns back up at its head.
    let straight = |s: &[Point]| s.windows(3).all(|w| (w[1].y - w[0].y) * (w[2].y - w[1].y) >= 0.0);
    if left.is_empty() || quote.strokes.iter().all(|s| straight(s)) {
        return;
    }
    let mut mark = Glyph { strokes: left, left: quote.left, right: quote.right };
    let (from, to) = (mark.bounds().center().x, (quote.left + quote.right) / 2.0);
    mark = mark.mapped(|p| Point::new(p.x - from + to, p.y));
    ascii[index('\'')] = mark;
}

/// The ink of a hyphen, Hershey units (a bar about a quarter em long).
const HYPHEN_INK: f64 = 7.0;

/// The characters beyond printable ASCII that `face` covers, built from its records `ascii` (and
/// from its sibling faces, for a Latin face), each with how it was found.
pub(crate) fn extras(face: &Face, ascii: &[Glyph]) -> HashMap<char, (Glyph, Coverage)> {
    let mut keys = HashMap::new();
    match face.script {
        Script::GreekAlphabetical => {
            keys.extend(zip(GREEK_UPPER, ALPHA_KEYS_UPPER));
            keys.extend(zip(GREEK_LOWER, ALPHA_KEYS_LOWER));
            keys.extend([('ς', 'r'), ('ϑ', 'h'), ('ϕ', 'u'), ('µ', 'l')]);
        }
        Script::GreekSymbol => {
            keys.extend(zip(SYMBOL_GREEK_UPPER, SYMBOL_KEYS_UPPER));
            keys.extend(zip(SYMBOL_GREEK_LOWER, SYMBOL_KEYS_LOWER));
            keys.extend([('ς', 's'), ('ϑ', 'q'), ('ϕ', 'f'), ('µ', 'm')]);
        }
        Script::Cyrillic => {
            keys.extend(zip(CYRILLIC_UPPER, CYRILLIC_KEYS_UPPER));
            keys.extend(zip(CYRILLIC_LOWER, CYRILLIC_KEYS_LOWER));
        }
        Script::Symbols if face.name == "hershey-symbol" => keys.extend(zip(SYMBOLS, SYMBOL_KEYS)),
        Script::Latin | Script::Symbols => {}
    }
    let ctx = Ctx { ascii, keys };
    let mut out: HashMap<char, (Glyph, Coverage)> = HashMap::new();
    for (&c, _) in ctx.keys.iter() {
        if let Some(g) = ctx.get(c) {
            out.insert(c, (g.clone(), Coverage::Own));
        }
    }
    match face.script {
        Script::GreekAlphabetical | Script::GreekSymbol => {
            for (mark, pairs) in GREEK_ACCENTED {
                for (c, base) in pairs_of(pairs) {
                    if let Some(g) = ctx.mark(base, *mark) {
                        out.insert(c, (g, Coverage::Composed));
                    }
                }
            }
        }
        Script::Cyrillic => {
            for (c, base, mark) in
                [('Й', 'И', Mark::Breve), ('Ё', 'Е', Mark::Diaeresis), ('ё', 'е', Mark::Diaeresis)]
            {
                if let Some(g) = ctx.mark(base, mark) {
                    out.insert(c, (g, Coverage::Composed));
                }
            }
        }
        Script::Symbols => {}
        Script::Latin => {
            for (mark, pairs) in ACCENTED {
                for (c, base) in pairs_of(pairs) {
                    if let Some(g) = ctx.mark(base, *mark) {
                        out.insert(c, (g, Coverage::Composed));
                    }
                }
            }
            for c in (0xA0u32..0x250).chain(0x2000..0x2300).filter_map(char::from_u32) {
                if let Some(g) = ctx.latin_special(c) {
                    out.insert(c, (g, Coverage::Composed));
                }
            }
            for (c, s) in SAME {
                let parts: Vec<(char, f64, f64)> = s.chars().map(|ch| (ch, 1.0, 0.0)).collect();
                if let Some(g) = ctx.parts(&parts) {
                    out.insert(*c, (g, Coverage::Composed));
                }
            }
            for (c, s) in SUBSTITUTES {
                let parts: Vec<(char, f64, f64)> = s.chars().map(|ch| (ch, 1.0, 0.0)).collect();
                if let Some(g) = ctx.parts(&parts) {
                    out.insert(*c, (g, Coverage::Substituted(s)));
                }
            }
            // Greek (and the micro sign, a mu), Cyrillic and symbols from the sibling faces.
            let siblings = [face.greek, Some("hershey-cyrillic"), Some("hershey-symbol")];
            for sib in siblings.into_iter().flatten().filter_map(Face::by_name) {
                let chars: Vec<char> = match sib.script {
                    Script::Cyrillic => {
                        CYRILLIC_UPPER.chars().chain(CYRILLIC_LOWER.chars()).chain("ЙЁё".chars()).collect()
                    }
                    Script::Symbols => SYMBOLS.chars().collect(),
                    _ => GREEK_UPPER
                        .chars()
                        .chain(GREEK_LOWER.chars())
                        .chain("ςϑϕµ".chars())
                        .chain(GREEK_ACCENTED.iter().flat_map(|(_, p)| pairs_of(p).map(|(c, _)| c)))
                        .collect(),
                };
                for c in chars {
                    if out.contains_key(&c) {
                        continue;
                    }
                    if let Some((g, _)) = sib.glyph_ref(c) {
                        out.insert(c, (g.clone(), Coverage::Borrowed(sib.name)));
                    }
                }
            }
        }
    }
    if let Some(space) = ascii.first() {
        for c in SPACES.chars() {
            out.insert(c, (space.clone(), Coverage::Composed));
        }
    }
    for c in ZERO_WIDTH.chars() {
        out.insert(c, (Glyph::default(), Coverage::Composed));
    }
    out
}

/// The (letter, base) pairs of a string of pairs.
fn pairs_of(s: &'static str) -> impl Iterator<Item = (char, char)> {
    let v: Vec<char> = s.chars().collect();
    (0..v.len() / 2).map(move |i| (v[2 * i], v[2 * i + 1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin1_letters_are_all_covered() {
        let f = Face::default_face();
        for c in (0xC0u32..=0xFF).filter_map(char::from_u32) {
            assert_ne!(f.coverage(c), Coverage::Missing, "{c}");
        }
    }

    #[test]
    fn dotless_i_takes_the_accent() {
        let f = Face::default_face();
        let i = f.glyph('i').unwrap();
        let ii = f.glyph('í').unwrap();
        // The dot is gone and one accent stroke is there instead.
        assert_eq!(ii.strokes.len(), i.strokes.len());
        assert!(ii.bounds().max.y < 1.0);
    }

    #[test]
    fn greek_faces_map_unicode_onto_their_keys() {
        let g = Face::by_name("greek").unwrap();
        assert_eq!(g.glyph('Ω'), g.glyph('X'));
        assert_eq!(g.glyph('ω'), g.glyph('x'));
        let s = Face::by_name("greek-symbol").unwrap();
        assert_eq!(s.glyph('Ω'), s.glyph('W'));
        assert_eq!(s.glyph('θ'), s.glyph('q'));
        // A Latin face borrows them, at the same size.
        let sans = Face::default_face();
        assert_eq!(sans.glyph('Ω'), g.glyph('X'));
        assert_eq!(sans.glyph('µ'), g.glyph('l'));
    }

    #[test]
    fn cyrillic_maps_the_russian_alphabet() {
        let c = Face::by_name("cyrillic").unwrap();
        for ch in CYRILLIC_UPPER.chars().chain(CYRILLIC_LOWER.chars()).chain("ЙЁё".chars()) {
            assert!(c.glyph(ch).is_some(), "{ch}");
        }
        assert_eq!(c.glyph('Ш'), c.glyph('Q'));
        assert_eq!(Face::default_face().coverage('Ж'), Coverage::Borrowed("hershey-cyrillic"));
    }

    #[test]
    fn key_tables_pair_up() {
        assert_eq!(GREEK_UPPER.chars().count(), ALPHA_KEYS_UPPER.len());
        assert_eq!(GREEK_LOWER.chars().count(), ALPHA_KEYS_LOWER.len());
        assert_eq!(SYMBOL_GREEK_UPPER.chars().count(), SYMBOL_KEYS_UPPER.len());
        assert_eq!(SYMBOL_GREEK_LOWER.chars().count(), SYMBOL_KEYS_LOWER.len());
        assert_eq!(CYRILLIC_UPPER.chars().count(), CYRILLIC_KEYS_UPPER.len());
        assert_eq!(CYRILLIC_LOWER.chars().count(), CYRILLIC_KEYS_LOWER.len());
        assert_eq!(SYMBOLS.chars().count(), SYMBOL_KEYS.len());
        for (_, p) in ACCENTED.iter().chain(GREEK_ACCENTED) {
            assert_eq!(p.chars().count() % 2, 0, "{p}");
        }
    }
}
