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

/// Each line's ink box, for a label of H's (whose first stroke spans the line's height), in order.
fn line_boxes(data: &[u8]) -> Vec<[f64; 4]> {
    let p = parse_hpgl(data);
    let mut lines: Vec<[f64; 4]> = Vec::new();
    for (_, s) in &p.strokes {
        let b = s.iter().fold(EMPTY, |b, &q| grow(b, q));
        match lines.iter_mut().find(|l| b[1] >= l[1] - 1.0 && b[3] <= l[3] + 1.0) {
            Some(l) => *l = [l[0].min(b[0]), l[1].min(b[1]), l[2].max(b[2]), l[3].max(b[3])],
            None => lines.push(b),
        }
    }
    lines
}

#[test]
fn lo_places_each_line_of_a_label_by_its_own_length_and_a_buffered_one_as_a_block() {
    // SI0.5,1: capitals 200 × 400 in cells of 300 × 800. LO4, centre-bottom: given directly (LB),
    // "HH" (2 cells less the trailing 100: 500 across) and "HHHH" (1100) are each centred on the
    // pen, the second a line (800) below the first.
    let l = line_boxes(b"IN;SP1;SI0.5,1;LO4;PA5000,5000;LBHH\r\nHHHH\x03");
    assert_eq!(l.len(), 2, "{l:?}");
    assert!(close(l[0], [4750.0, 5000.0, 5250.0, 5400.0]), "{l:?}");
    assert!(close(l[1], [4450.0, 4200.0, 5550.0, 4600.0]), "{l:?}");
    // The same text buffered (BL) and printed (PB) is placed as a block: both lines start where
    // the longest is centred, and the block stands on the pen, its first line raised a line.
    let l = line_boxes(b"IN;SP1;SI0.5,1;LO4;PA5000,5000;BLHH\r\nHHHH\x03PB;");
    assert_eq!(l.len(), 2, "{l:?}");
    assert!(close(l[0], [4450.0, 5800.0, 4950.0, 6200.0]), "{l:?}");
    assert!(close(l[1], [4450.0, 5000.0, 5550.0, 5400.0]), "{l:?}");
    // BL alone draws nothing.
    assert!(parse_hpgl(b"IN;SP1;PA5000,5000;BLHH\x03").strokes.is_empty());
}

#[test]
fn relative_sizes_follow_p1_and_p2_and_in_restores_the_plotters_own() {
    use penplot::geom::Point;
    use penplot::lang::hpgl::Interpreter;
    let size = |hp: &mut Interpreter, data: &[u8]| {
        hp.run(data, &mut |_| {});
        hp.state().char_size
    };
    let mut hp = Interpreter::new();
    // SR 1,2 on P2 − P1 = 10000 × 7500, then on 20000 × 10000.
    assert_eq!(size(&mut hp, b"IN;SR1,2;"), Point::new(100.0, 150.0));
    assert_eq!(size(&mut hp, b"IP0,0,20000,10000;"), Point::new(200.0, 200.0));
    // An absolute size (SI) stays put when P1 and P2 move.
    assert_eq!(size(&mut hp, b"SI0.5,1;IP0,0,1000,1000;"), Point::new(200.0, 400.0));
    // A plotter whose P1 and P2 are (0, 0) and (33600, 47520): IN and IP; go back to them.
    let mut hp = Interpreter::with_scaling_points(Point::ZERO, Point::new(33600.0, 47520.0));
    hp.run(b"IP10,10,110,110;IN;", &mut |_| {});
    assert_eq!(hp.state().p1p2, (Point::ZERO, Point::new(33600.0, 47520.0)));
    assert_eq!(size(&mut hp, b"IP10,10,110,110;SR1,1;IP;"), Point::new(336.0, 475.2));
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

/// A box `[x0, y0, x1, y1]` grown to hold `p`.
fn grow(b: [f64; 4], p: penplot::geom::Point) -> [f64; 4] {
    [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)]
}

const EMPTY: [f64; 4] = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];

/// Each label of `data` as penplot draws it — its ink's box and its character cell (1.5 × the
/// width, 2 × the height of `SI`/`SR`, plotter units) — and the box of all the ink. penplot is set
/// up as the plotter hp2xx assumes: P1 and P2 at (0, 0) and (33600, 47520), A0 media
/// (`P1X_default`… in hp2xx's `hpgl.c`), which relative sizes (`SR`) are measured on.
fn labels_of(data: &[u8]) -> (Vec<([f64; 4], f64)>, [f64; 4]) {
    use penplot::geom::Point;
    use penplot::lang::hpgl::{Event, Interpreter};
    let mut hp = Interpreter::with_scaling_points(Point::ZERO, Point::new(33600.0, 47520.0));
    let mut labels: Vec<([f64; 4], f64)> = Vec::new();
    let mut all = EMPTY;
    for &b in data {
        let cell = hp.state().char_size;
        let cell = (1.5 * cell.x.abs()).max(2.0 * cell.y.abs());
        let mut in_label = false;
        hp.feed(b, &mut |e| match e {
            Event::Label(_) => {
                in_label = true;
                labels.push((EMPTY, cell));
            }
            Event::Move { from, to, down: true } => {
                all = grow(grow(all, from), to);
                if in_label {
                    if let Some(l) = labels.last_mut() {
                        l.0 = grow(grow(l.0, from), to);
                    }
                }
            }
            _ => {}
        });
    }
    labels.retain(|l| l.0[0].is_finite());
    (labels, all)
}

/// Corpus files whose labels penplot does not yet draw within a cell of hp2xx's, and why (the test
/// fails if one of them comes within a cell, so that the list only shrinks).
const NOT_YET: &[(&str, &str)] = &[
    // hp2xx leaves out the ink at negative plotter coordinates, even with `-N` (of the frame's
    // 11,440 × 7,700 units it draws 5,830 × 9,570), so the two drawings cannot be aligned on their
    // corners; its label is as long as penplot's (about 4,100 units).
    ("286x192.5_lh.hpg", "hp2xx cuts the frame at negative coordinates: no common corner to align on"),
    ("286x192.5_qh.hpg", "hp2xx cuts the frame at negative coordinates: no common corner to align on"),
    ("286x192.5_qh2.hpg", "hp2xx cuts the frame (larger than its PS) at negative coordinates"),
    // hp2xx's size after IN is its own, 0.5 % × 0.75 % of P2 − P1 and rescaled by every IP
    // (`init_text_par`), not HP's 0.19 × 0.27 cm: after this file's IP its lines are 150 units
    // apart against 216, and the lines of labels drift apart.
    ("cp.hp", "hp2xx's own default character size (0.5 % × 0.75 % of P2 − P1): lines 150 units apart, not 216"),
    ("dv.hpg", "vertical labels (DV 1) are stacked as hp2xx stacks them (0.8 cells), but its line feeds between stacked labels differ, which moves the rest of the file"),
];

/// hp2xx, an independent HP-GL interpreter with its own stroke font, draws the labels of every
/// corpus file that has them; at true size (`-t`, plotter units) its vector output, moved to the
/// same place as penplot's ink (it puts the drawing's corner at the origin), has each label's ink
/// within one character cell of penplot's on every side — on the first page (hp2xx draws only
/// that), in every file but those [`NOT_YET`] lists. Skipped, with a line, where hp2xx is not
/// installed (`.ci/run` installs it from the distribution).
#[test]
fn labels_land_where_hp2xx_draws_them_within_a_cell() {
    let on_path = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("hp2xx").is_file()));
    if !on_path {
        println!("skipped: hp2xx is not installed (Debian: apt-get install hp2xx)");
        return;
    }
    let corpus = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus/hpgl/hp2xx");
    let Ok(dir) = std::fs::read_dir(&corpus) else {
        println!("skipped: no corpus at {}", corpus.display());
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let mut files: Vec<_> = dir.filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    let (mut compared, mut labelled) = (0usize, 0usize);
    let mut far: Vec<String> = Vec::new();
    for path in files {
        let data = std::fs::read(&path).unwrap();
        if !data.windows(2).any(|w| w.eq_ignore_ascii_case(b"LB")) {
            continue;
        }
        // hp2xx draws the first page only: compare up to the first `PG`.
        let page_end = (0..data.len().saturating_sub(1))
            .find(|&i| {
                data[i..i + 2].eq_ignore_ascii_case(b"PG")
                    && (i == 0 || matches!(data[i - 1], b';' | b'\n' | b'\r' | b' '))
            })
            .unwrap_or(data.len());
        let (labels, ours) = labels_of(&data[..page_end]);
        if labels.is_empty() {
            continue;
        }
        let out = tmp.path().join("out.hpgl");
        let _ = std::fs::remove_file(&out);
        let run = std::process::Command::new("hp2xx")
            // `-N`: no page from `PS` (whose clipping would cut ink penplot keeps until a
            // device clips it, and so move the corner both drawings are aligned on).
            .args(["-q", "-t", "-N", "-m", "hpgl", "-f"])
            .arg(&out)
            .arg(&path)
            .output()
            .unwrap();
        let Ok(theirs) = std::fs::read(&out) else {
            println!(
                "{}: hp2xx wrote nothing ({})",
                path.display(),
                String::from_utf8_lossy(&run.stderr).trim()
            );
            continue;
        };
        let strokes = parse_hpgl(&theirs).strokes;
        let mut their_all = EMPTY;
        for (_, s) in &strokes {
            for &p in s {
                their_all = grow(their_all, p);
            }
        }
        let shift = penplot::geom::Point::new(ours[0] - their_all[0], ours[1] - their_all[1]);
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let (mut worst, mut missing) = (0.0f64, false);
        for (b, cell) in &labels {
            // hp2xx's ink inside the label's box grown by a cell.
            let mut h = EMPTY;
            for (_, s) in &strokes {
                for &p in s {
                    let q = p + shift;
                    if q.x >= b[0] - cell && q.x <= b[2] + cell && q.y >= b[1] - cell && q.y <= b[3] + cell {
                        h = grow(h, q);
                    }
                }
            }
            if !h[0].is_finite() {
                missing = true; // hp2xx drew nothing where this label is
                continue;
            }
            let off = (0..4).map(|i| (h[i] - b[i]).abs() / cell).fold(0.0, f64::max);
            worst = worst.max(off);
            compared += 1;
        }
        labelled += 1;
        println!("{name}: {} labels, the farthest side {worst:.2} cells from hp2xx's", labels.len());
        let known = NOT_YET.iter().find(|k| k.0 == name);
        match (worst > 1.0 || missing, known) {
            (true, None) => far.push(format!("{name} ({worst:.2} cells)")),
            (false, Some(_)) => far.push(format!("{name} is now within a cell: take it off NOT_YET")),
            (true, Some(k)) => println!("  not yet: {}", k.1),
            (false, None) => {}
        }
    }
    assert!(far.is_empty(), "{}", far.join(", "));
    println!("{compared} labels in {labelled} files compared with hp2xx");
    assert!(labelled >= 5, "only {labelled} corpus files with labels");
}

/// `RO 90` turns the coordinate system on the paper within the plot size: its origin at the lower
/// right, its x axis up the paper; a label runs up the paper with it.
#[test]
fn ro_turns_the_plot_and_its_labels_on_the_paper() {
    let p = parse_hpgl(b"IN;PS10000,7000;RO90;SP1;PA0,0;PD100,0;PU;");
    assert_eq!(p.strokes.len(), 1);
    let s = &p.strokes[0].1;
    assert_eq!((s[0].x, s[0].y, s[1].x, s[1].y), (10000.0, 0.0, 10000.0, 100.0));
    // A label at the rotated origin: wider along the paper's y than its x.
    let b = bounds(b"IN;PS10000,7000;RO90;SP1;PA1000,1000;LBHHHHH\x03");
    assert!(b[3] - b[1] > 4.0 * (b[2] - b[0]), "{b:?}");
    // RO 0 (and IN) put it back.
    assert!(close(bounds(b"IN;RO90;RO0;SP1;PA0,0;PD100,0;"), [0.0, 0.0, 100.0, 0.0]));
    assert!(close(bounds(b"RO90;IN;SP1;PA0,0;PD100,0;"), [0.0, 0.0, 100.0, 0.0]));
}

/// `DV 1` stacks a label's characters downward, a line apart, the first on the pen.
#[test]
fn dv_stacks_the_characters_downward() {
    let flat = bounds(b"IN;SP1;SI0.5,1;PA1000,5000;LBHHH\x03");
    let tall = bounds(b"IN;SP1;SI0.5,1;DV1;PA1000,5000;LBHHH\x03");
    // Three capitals 400 tall, a cell (800) apart: 2 × 800 + 400 from the lowest to the first's top.
    assert!(close(tall, [1000.0, 3400.0, 1200.0, 5400.0]), "{tall:?}");
    assert!((flat[2] - flat[0]) > 3.0 * (tall[2] - tall[0]));
    // DV 0 lays them along the direction again.
    assert!(close(bounds(b"IN;SP1;SI0.5,1;DV1;DV0;PA1000,5000;LBHHH\x03"), flat));
}

/// `LO 11`–`19` stand the label as 1–9 do, half a character width and half its height further from
/// the pen (none along an axis it is centred on), as the 7475A manual has it.
#[test]
fn lo_eleven_to_nineteen_stand_half_a_character_off() {
    let at = |lo: u32| bounds(format!("IN;SP1;SI0.5,1;PA2000,2000;LO{lo};LBH\x03").as_bytes());
    // w = 200, h = 400: half is (100, 200).
    for (lo, d) in [
        (1, [100.0, 200.0]),
        (3, [100.0, -200.0]),
        (5, [0.0, 0.0]),
        (7, [-100.0, 200.0]),
        (9, [-100.0, -200.0]),
        (4, [0.0, 200.0]),
    ] {
        let (a, b) = (at(lo), at(lo + 10));
        assert!(
            close(b, [a[0] + d[0], a[1] + d[1], a[2] + d[0], a[3] + d[1]]),
            "LO{}: {a:?} → {b:?}",
            lo + 10
        );
    }
}
