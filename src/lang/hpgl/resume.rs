//! Resuming an interrupted HP-GL job: the state the carried-out part left, written as HP-GL.

use super::{Event, Interpreter};

/// Instructions that draw, move the pen or select it: what the preamble replays as a position and
/// a pen, never as themselves.
const HPGL_MOTION: &[&[u8; 2]] = &[
    b"PA", b"PR", b"PU", b"PD", b"PE", b"CI", b"AA", b"AR", b"AT", b"RT", b"EA", b"ER", b"RA", b"RR", b"EP",
    b"FP", b"EW", b"WG", b"LB", b"CP", b"BZ", b"BR", b"PM", b"SP", b"IN", b"DF", b"XT", b"YT",
];

/// What to send before the rest of a job whose first part `before` was carried out: `ESC.K` and
/// `IN`, the pen, the position (in plotter units, before any scaling), the set-up instructions in
/// force (scaling, windows, line types, character sets…, as the interpreter kept them), the
/// relative mode and the pen state — every instruction that draws, moves or selects replayed as
/// a position and a pen, never as itself.
pub fn resume_preamble(data: &[u8]) -> Vec<Vec<u8>> {
    let mut setup: Vec<Vec<u8>> = Vec::new();
    let mut hp = Interpreter::new();
    hp.run(data, &mut |e| {
        if let Event::End { mnemonic: mn, start, end } = e {
            if &mn == b"IN" || &mn == b"DF" {
                setup.clear();
            } else if !HPGL_MOTION.contains(&&mn) && !mn.starts_with(b"O") {
                setup.push(data[start..end].to_vec());
            }
        }
    });
    let st = hp.state();
    // ESC.K first: it discards whatever the interrupted run left in the buffer and any instruction
    // cut off in mid-parameters, which the next letter would otherwise complete and carry out.
    let mut out = vec![b"\x1b.K".to_vec(), b"IN;".to_vec()];
    if let Some(p) = st.pen {
        out.push(format!("SP{p};").into_bytes());
    }
    // The position in plotter units, before any scaling is set up again.
    out.push(format!("PA;PU{},{};", trim_num(st.pos.x), trim_num(st.pos.y)).into_bytes());
    for mut s in setup {
        // Instructions ended by the next mnemonic get their own terminator here.
        if !s.ends_with(b";") {
            s.push(b';');
        }
        out.push(s);
    }
    if !st.absolute {
        out.push(b"PR;".to_vec());
    }
    if st.down {
        out.push(b"PD;".to_vec());
    }
    out
}

fn trim_num(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}
