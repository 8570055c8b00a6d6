//! The JHF format of the Hershey fonts (James Hurt's packed format), read into raw glyphs in font
//! units.
//!
//! A record is: columns 0–4 the glyph number, 5–7 the number of vertex pairs (the bearing pair
//! included), columns 8 and 9 the left and right bearings, then the vertices as pairs of characters.
//! Every coordinate is a character's code less the code of `R` (so `R` is 0, `F` is −12, `[` is 9);
//! the pair ` R` lifts the pen. y points down. A record longer than one line (as some copies wrap
//! them at 72 columns) continues on the next line: the parser joins lines until the record holds the
//! characters its count says.

/// One glyph as the file gives it: bearings and strokes in font units (x right, y down).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RawGlyph {
    /// The glyph number of the record (the files used here write 12345 for every record).
    pub number: u32,
    /// Left bearing: where the glyph's cell begins, relative to its origin.
    pub left: i32,
    /// Right bearing: where the cell ends; the advance is `right − left`.
    pub right: i32,
    /// The strokes: each a run of pen-down vertices.
    pub strokes: Vec<Vec<(i32, i32)>>,
}

/// The coordinate a character stands for (its code less that of `R`).
fn coord(c: u8) -> i32 {
    c as i32 - b'R' as i32
}

/// Parses a JHF file into its records, in file order. A malformed record is an error naming its
/// line: the record's count is not a number, or a character outside printable ASCII.
///
/// ```
/// // The example of the format's notes: an `H` with bearings −5 and 5 and three strokes.
/// let g = &penplot::text::jhf::parse("    8  9MWOMOV RUMUV ROQUQ\n")?[0];
/// assert_eq!((g.number, g.left, g.right), (8, -5, 5));
/// assert_eq!(g.strokes, vec![vec![(-3, -5), (-3, 4)], vec![(3, -5), (3, 4)], vec![(-3, -1), (3, -1)]]);
/// # Ok::<(), String>(())
/// ```
pub fn parse(text: &str) -> Result<Vec<RawGlyph>, String> {
    let mut out = Vec::new();
    let mut lines = text.lines().enumerate().peekable();
    while let Some((i, line)) = lines.next() {
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let mut rec = line.to_string();
        let count: usize = rec
            .get(5..8)
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| format!("line {}: no vertex count in columns 6–8", i + 1))?;
        if count == 0 {
            return Err(format!("line {}: a record needs at least its bearing pair", i + 1));
        }
        let want = 8 + 2 * count;
        // A wrapped record continues on the following lines.
        while rec.len() < want {
            match lines.next() {
                Some((_, more)) => rec.push_str(more.trim_end_matches('\r')),
                None => {
                    return Err(format!(
                        "line {}: the record holds {} vertex characters, its count says {}",
                        i + 1,
                        rec.len().saturating_sub(8),
                        2 * count
                    ))
                }
            }
        }
        let bytes = rec.as_bytes();
        if let Some(b) = bytes[8..want].iter().find(|b| !(b' '..=b'~').contains(*b)) {
            return Err(format!("line {}: character {b:#04x} is not a coordinate", i + 1));
        }
        let number = rec[..5].trim().parse().unwrap_or(0);
        let (left, right) = (coord(bytes[8]), coord(bytes[9]));
        let mut strokes: Vec<Vec<(i32, i32)>> = Vec::new();
        let mut cur: Vec<(i32, i32)> = Vec::new();
        for pair in bytes[10..want].chunks_exact(2) {
            if pair == b" R" {
                if !cur.is_empty() {
                    strokes.push(std::mem::take(&mut cur));
                }
            } else {
                cur.push((coord(pair[0]), coord(pair[1])));
            }
        }
        if !cur.is_empty() {
            strokes.push(cur);
        }
        out.push(RawGlyph { number, left, right, strokes });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn space_has_bearings_and_no_strokes() {
        let g = parse("12345  1JZ\n").unwrap();
        assert_eq!(g[0], RawGlyph { number: 12345, left: -8, right: 8, strokes: vec![] });
    }

    #[test]
    fn wrapped_records_are_joined() {
        let one = parse("12345  9MWOMOV RUMUV ROQUQ\n").unwrap();
        let wrapped = parse("12345  9MWOMOV RU\nMUV ROQUQ\n").unwrap();
        assert_eq!(one, wrapped);
    }

    #[test]
    fn malformed_records_are_errors() {
        assert!(parse("12345 xx JZ\n").unwrap_err().contains("line 1"));
        assert!(parse("12345  5JZAB\n").unwrap_err().contains("count says"));
        assert!(parse("12345  2JZ\tB\n").unwrap_err().contains("not a coordinate"));
        assert!(parse("12345  0\n").is_err());
    }

    #[test]
    fn single_point_strokes_are_kept() {
        // A dot drawn as one vertex is still a stroke (the pen touches the paper).
        let g = parse("12345  2JZRR\n").unwrap();
        assert_eq!(g[0].strokes, vec![vec![(0, 0)]]);
    }
}
