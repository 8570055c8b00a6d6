//! HP-GL labels drawn by the interpreter's character generator, against the label geometry of the
//! HP 7475A manual: `SI w,h` in centimetres (400 plotter units each) makes capitals `w` wide and `h`
//! tall, in cells 1.5 `w` across and 2 `h` high; `DI` turns the label, `LO` places it about the
//! pen, `SL` slants it, `CP` moves the pen by cells and lines, `ES` adds space.

use penplot::input::parse_hpgl;

/// The bounding box `[x0, y0, x1, y1]` of every stroke.
fn bounds(data: &[u8]) -> [f64; 4] {
    let p = parse_hpgl(data);
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for (_, s) in &p.strokes {
        for q in s {
            b = [b[0].min(q.x), b[1].min(q.y), b[2].max(q.x), b[3].max(q.y)];
        }
    }
    assert!(p.unsupported.is_empty(), "{:?}", p.unsupported);
    b
}

fn close(a: [f64; 4], b: [f64; 4]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6)
}

#[test]
fn capitals_fill_their_cells_as_the_manual_draws_them() {
    // SI0.5,1: w = 200 units, h = 400; three H's: 2 cells of 300 and one capital of 200 across.
    let b = bounds(b"IN;SP1;SI0.5,1;PA1000,1000;LBHHH\x03");
    assert!(close(b, [1000.0, 1000.0, 1800.0, 1400.0]), "{b:?}");
    // The pen ends after the third cell: the next stroke starts at x = 1000 + 3 × 300.
    let p = parse_hpgl(b"IN;SP1;SI0.5,1;PA1000,1000;LBHHH\x03PD;PR10,0;");
    let last = &p.strokes.last().unwrap().1;
    assert_eq!((last[0].x, last[0].y), (1900.0, 1000.0));
    // The default size after IN: 0.19 × 0.27 cm = 76 × 108 units.
    let b = bounds(b"IN;SP1;PA0,0;LBH\x03");
    assert!(close(b, [0.0, 0.0, 76.0, 108.0]), "{b:?}");
}

#[test]
fn direction_origin_and_slant_move_the_label() {
    // DI0,1: the label runs up the page; the capitals' height points to −x.
    let b = bounds(b"IN;SP1;SI0.5,1;DI0,1;PA1000,1000;LBHHH\x03");
    assert!(close(b, [600.0, 1000.0, 1000.0, 1800.0]), "{b:?}");
    // LO5: centred on the pen, both ways (800 × 400 about (1000, 1000)).
    let b = bounds(b"IN;SP1;SI0.5,1;LO5;PA1000,1000;LBHHH\x03");
    assert!(close(b, [600.0, 800.0, 1400.0, 1200.0]), "{b:?}");
    // LO9: right-top at the pen.
    let b = bounds(b"IN;SP1;SI0.5,1;LO9;PA1000,1000;LBHHH\x03");
    assert!(close(b, [200.0, 600.0, 1000.0, 1000.0]), "{b:?}");
    // SL1: 45°, the tops of the capitals shifted right by their height.
    let b = bounds(b"IN;SP1;SI0.5,1;SL1;PA1000,1000;LBH\x03");
    assert!(close(b, [1000.0, 1000.0, 1600.0, 1400.0]), "{b:?}");
}

#[test]
fn cp_moves_by_cells_and_lines_and_lines_break_labels() {
    let start = |data: &[u8]| {
        let p = parse_hpgl(data);
        let s = &p.strokes.last().unwrap().1;
        (s[0].x, s[0].y)
    };
    // Two cells right: 2 × 1.5 × 200.
    assert_eq!(start(b"IN;SP1;SI0.5,1;PA1000,1000;CP2,0;PD;PR10,0;"), (1600.0, 1000.0));
    // One line down: 2 × 400.
    assert_eq!(start(b"IN;SP1;SI0.5,1;PA1000,1000;CP0,-1;PD;PR10,0;"), (1000.0, 200.0));
    // ES1,0: a whole extra cell width between characters (cells of 2.5 w).
    assert_eq!(start(b"IN;SP1;SI0.5,1;ES1,0;PA1000,1000;CP1,0;PD;PR10,0;"), (1500.0, 1000.0));
    // CR LF in a label: the second line starts under the first, 2 h lower.
    let b = bounds(b"IN;SP1;SI0.5,1;PA1000,1000;LBHH\r\nH\x03");
    assert!(close(b, [1000.0, 200.0, 1500.0, 1400.0]), "{b:?}");
    // DT: another terminator; the label ends there and the rest is HP-GL again.
    let b = bounds(b"IN;SP1;SI0.5,1;DT#;PA1000,1000;LBH#PU;");
    assert!(close(b, [1000.0, 1000.0, 1200.0, 1400.0]), "{b:?}");
}

#[test]
fn hostile_labels_are_bounded() {
    // A huge size, a zero size, a label of a megabyte: no panic, nothing non-finite, bounded work.
    for data in [
        b"IN;SP1;SI99999999,99999999;PA0,0;LBH\x03".to_vec(),
        b"IN;SP1;SI-2,3;SR1e200,1e200;DI0,0;PA0,0;LBH\x03".to_vec(),
        b"IN;SP1;SI0,0;PA0,0;LBHH\x03".to_vec(),
        [b"IN;SP1;PA0,0;LB".to_vec(), vec![b'X'; 1 << 20], b"\x03".to_vec()].concat(),
    ] {
        let p = parse_hpgl(&data);
        assert!(p.strokes.iter().all(|(_, s)| s.iter().all(|q| q.is_finite())));
        assert!(p.strokes.len() <= 2 * 65_536);
    }
}
