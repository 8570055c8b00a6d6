//! The number code of HP-GL/2's Polyline Encoded instruction (`PE`), both ways.
//!
//! `PE` packs each number as a sign-folded integer (`2|v|`, plus 1 when negative) written in base 64
//! or base 32 digits, least significant first: non-final digits are `63 + d`, the final digit is
//! `191 + d` (base 64, 8-bit bytes) or `95 + d` (base 32, 7-bit safe). Digits are self-terminating,
//! so no separators are needed (HP-GL/2 reference, "PE, Polyline Encoded").

/// The digit base of `PE` numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeBase {
    /// Base 64 (8-bit bytes; the default).
    B64,
    /// Base 32 (7-bit safe, selected by the `7` flag).
    B32,
}

impl PeBase {
    /// Bits per digit and the first final-digit byte.
    fn layout(self) -> (u32, u8) {
        match self {
            PeBase::B64 => (6, 191),
            PeBase::B32 => (5, 95),
        }
    }
}

/// Appends `v` in `PE` encoding.
///
/// ```
/// use penplot::lang::pe::{encode_number, PeBase};
/// let mut out = Vec::new();
/// encode_number(-1, PeBase::B64, &mut out); // folded: 3, one final digit 191 + 3
/// assert_eq!(out, [194]);
/// ```
pub fn encode_number(v: i64, base: PeBase, out: &mut Vec<u8>) {
    let mut n: u64 = if v < 0 { (v.unsigned_abs() << 1) | 1 } else { (v as u64) << 1 };
    let (bits, last_off) = base.layout();
    let mask = (1u64 << bits) - 1;
    loop {
        let d = (n & mask) as u8;
        n >>= bits;
        if n == 0 {
            out.push(last_off + d);
            return;
        }
        out.push(63 + d);
    }
}

/// What one byte of `PE` parameter data is, in a given base.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeByte {
    /// A digit that more digits follow.
    Digit(u8),
    /// The last digit of a number.
    Final(u8),
    /// A flag: `:` (pen), `<` (pen up), `>` (fraction bits), `=` (absolute), `7` (base 32).
    Flag(u8),
    /// Ignored: spaces, control characters, DEL, 128–160 and 255.
    Ignored,
    /// Anything else: not `PE` data (the instruction ended without its `;`).
    Other,
}

/// Classifies a byte of `PE` data. The eighth bit of a flag is disregarded; in base 32 the eighth
/// bit of every byte is.
pub fn classify(b: u8, base: PeBase) -> PeByte {
    if b <= 32 || b == 127 || (128..=160).contains(&b) || b == 255 {
        return PeByte::Ignored;
    }
    let b7 = b & 0x7f;
    let flag = |c: u8| matches!(c, b':' | b'<' | b'>' | b'=' | b'7');
    match base {
        PeBase::B32 => match b7 {
            63..=94 => PeByte::Digit(b7 - 63),
            95..=126 => PeByte::Final(b7 - 95),
            c if flag(c) => PeByte::Flag(c),
            _ => PeByte::Other,
        },
        PeBase::B64 => match b {
            63..=126 => PeByte::Digit(b - 63),
            191..=254 => PeByte::Final(b - 191),
            c if flag(c & 0x7f) => PeByte::Flag(c & 0x7f),
            _ => PeByte::Other,
        },
    }
}

/// A `PE` number with more digits than 64 bits hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Overlong;

/// Accumulates the digits of one `PE` number.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PeNumber {
    value: u64,
    shift: u32,
}

impl PeNumber {
    /// Adds a digit; at a final digit returns the number (sign unfolded).
    pub fn push(&mut self, digit: u8, last: bool, base: PeBase) -> Result<Option<i64>, Overlong> {
        let (bits, _) = base.layout();
        if self.shift > 60 {
            return Err(Overlong);
        }
        self.value |= (digit as u64) << self.shift;
        self.shift += bits;
        if !last {
            return Ok(None);
        }
        let v = std::mem::take(self).value;
        let mag = (v >> 1) as i64;
        Ok(Some(if v & 1 == 1 { -mag } else { mag }))
    }

    /// Whether digits are waiting for their final one.
    pub fn pending(&self) -> bool {
        self.shift > 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_in_both_bases() {
        for base in [PeBase::B64, PeBase::B32] {
            for v in [0i64, 1, -1, 31, -32, 1000, -123_456, 1 << 40, -(1 << 40)] {
                let mut out = Vec::new();
                encode_number(v, base, &mut out);
                let mut n = PeNumber::default();
                let mut got = None;
                for &b in &out {
                    match classify(b, base) {
                        PeByte::Digit(d) => assert_eq!(n.push(d, false, base), Ok(None)),
                        PeByte::Final(d) => got = n.push(d, true, base).unwrap(),
                        other => panic!("{other:?} in {out:?}"),
                    }
                }
                assert_eq!(got, Some(v), "{v} in {base:?}");
            }
        }
    }
}
