//! A stand-in font for usvg, so that `<text>` survives into usvg's tree when it is to be set in
//! single-stroke faces.
//!
//! usvg keeps a text element only if it could lay it out with some font (it drops the element
//! otherwise), and its tree is where the SVG's text is found with everything resolved: CSS,
//! inheritance, `use`, `tspan` positions, `textPath`, transforms. So penplot gives usvg this one
//! font — every character mapped (a cmap format 13 range) to one box glyph — and reads from the
//! tree only the text, its chunks, spans, positions and styles; the font's metrics and outlines are
//! never drawn. The font is built here, byte by byte, as a minimal TrueType file: `cmap`, `glyf`,
//! `head`, `hhea`, `hmtx`, `loca`, `maxp` and `name` tables.

/// The family name the stand-in font is registered under.
pub const STAND_IN_FAMILY: &str = "penplot-stand-in";

fn u16be(v: &mut Vec<u8>, x: u16) {
    v.extend_from_slice(&x.to_be_bytes());
}

fn i16be(v: &mut Vec<u8>, x: i16) {
    v.extend_from_slice(&x.to_be_bytes());
}

fn u32be(v: &mut Vec<u8>, x: u32) {
    v.extend_from_slice(&x.to_be_bytes());
}

/// The TrueType table checksum: the sum of its big-endian 32-bit words, zero-padded.
fn checksum(data: &[u8]) -> u32 {
    data.chunks(4).fold(0u32, |sum, c| {
        let mut w = [0u8; 4];
        w[..c.len()].copy_from_slice(c);
        sum.wrapping_add(u32::from_be_bytes(w))
    })
}

/// The stand-in font's bytes: two glyphs (an empty `.notdef` and a 0.4 × 0.7 em box) at a
/// 1000-unit em, every code point from U+0000 to U+10FFFF mapped to the box.
pub fn stand_in_font() -> Vec<u8> {
    // head: version, revision, checksum adjustment, magic, flags, units per em, dates, bounds,
    // style, smallest size, direction hint, short loca offsets, glyph data format.
    let mut head = Vec::new();
    u32be(&mut head, 0x0001_0000);
    u32be(&mut head, 0x0001_0000);
    u32be(&mut head, 0);
    u32be(&mut head, 0x5F0F_3CF5);
    u16be(&mut head, 0);
    u16be(&mut head, 1000);
    head.extend_from_slice(&[0; 16]);
    for v in [0i16, 0, 450, 700] {
        i16be(&mut head, v);
    }
    u16be(&mut head, 0);
    u16be(&mut head, 8);
    i16be(&mut head, 2);
    i16be(&mut head, 0);
    i16be(&mut head, 0);

    // hhea: ascender 800, descender −200, and two horizontal metrics.
    let mut hhea = Vec::new();
    u32be(&mut hhea, 0x0001_0000);
    for v in [800i16, -200, 0] {
        i16be(&mut hhea, v);
    }
    u16be(&mut hhea, 500);
    for v in [0i16, 50, 450, 1, 0, 0, 0, 0, 0, 0, 0] {
        i16be(&mut hhea, v);
    }
    u16be(&mut hhea, 2);

    // maxp 1.0: two glyphs, the box's four points in one contour.
    let mut maxp = Vec::new();
    u32be(&mut maxp, 0x0001_0000);
    for v in [2u16, 4, 1, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0] {
        u16be(&mut maxp, v);
    }

    let mut hmtx = Vec::new();
    for (advance, lsb) in [(500u16, 0i16), (500, 50)] {
        u16be(&mut hmtx, advance);
        i16be(&mut hmtx, lsb);
    }

    // glyf: glyph 1 is one contour of four on-curve points, coordinates as 16-bit deltas.
    let mut glyf = Vec::new();
    for v in [1i16, 50, 0, 450, 700] {
        i16be(&mut glyf, v);
    }
    u16be(&mut glyf, 3);
    u16be(&mut glyf, 0);
    glyf.extend_from_slice(&[0x01; 4]);
    for dx in [50i16, 400, 0, -400] {
        i16be(&mut glyf, dx);
    }
    for dy in [0i16, 0, 700, 0] {
        i16be(&mut glyf, dy);
    }
    let mut loca = Vec::new();
    for off in [0u16, 0, (glyf.len() / 2) as u16] {
        u16be(&mut loca, off);
    }

    // cmap: one Windows full-repertoire subtable of format 13 (many-to-one ranges).
    let mut cmap = Vec::new();
    u16be(&mut cmap, 0);
    u16be(&mut cmap, 1);
    u16be(&mut cmap, 3);
    u16be(&mut cmap, 10);
    u32be(&mut cmap, 12);
    u16be(&mut cmap, 13);
    u16be(&mut cmap, 0);
    u32be(&mut cmap, 28);
    u32be(&mut cmap, 0);
    u32be(&mut cmap, 1);
    u32be(&mut cmap, 0);
    u32be(&mut cmap, 0x10_FFFF);
    u32be(&mut cmap, 1);

    // name: the family (1) and PostScript name (6), Windows Unicode, US English.
    let utf16: Vec<u8> = STAND_IN_FAMILY.encode_utf16().flat_map(|u| u.to_be_bytes()).collect();
    let mut name = Vec::new();
    u16be(&mut name, 0);
    u16be(&mut name, 2);
    u16be(&mut name, 6 + 2 * 12);
    for id in [1u16, 6] {
        for v in [3u16, 1, 0x409, id, utf16.len() as u16, 0] {
            u16be(&mut name, v);
        }
    }
    name.extend_from_slice(&utf16);

    let tables: [(&[u8; 4], Vec<u8>); 8] = [
        (b"cmap", cmap),
        (b"glyf", glyf),
        (b"head", head),
        (b"hhea", hhea),
        (b"hmtx", hmtx),
        (b"loca", loca),
        (b"maxp", maxp),
        (b"name", name),
    ];
    let mut out = Vec::new();
    u32be(&mut out, 0x0001_0000);
    u16be(&mut out, tables.len() as u16);
    // searchRange, entrySelector, rangeShift for 8 tables.
    for v in [128u16, 3, 0] {
        u16be(&mut out, v);
    }
    let mut offset = 12 + 16 * tables.len();
    let mut body = Vec::new();
    for (tag, data) in &tables {
        out.extend_from_slice(*tag);
        u32be(&mut out, checksum(data));
        u32be(&mut out, offset as u32);
        u32be(&mut out, data.len() as u32);
        body.extend_from_slice(data);
        while body.len() % 4 != 0 {
            body.push(0);
        }
        offset = 12 + 16 * tables.len() + body.len();
    }
    out.extend_from_slice(&body);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fontdb_reads_it_under_its_family_name() {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(stand_in_font());
        let face = db.faces().next().expect("the stand-in font is read");
        assert_eq!(face.families[0].0, STAND_IN_FAMILY);
        assert_eq!(face.post_script_name, STAND_IN_FAMILY);
    }
}
