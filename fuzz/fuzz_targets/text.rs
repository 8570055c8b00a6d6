#![no_main]
// Text layout and the JHF parser: any text in any face, at any style the checks let through, sets
// without a panic; bad styles are one-line errors; any bytes parse to records or a one-line error.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if data.len() < 6 {
        return;
    }
    let faces = penplot::text::faces();
    let face = &faces[data[0] as usize % faces.len()];
    let num = |b: u8| (b as f64 - 128.0) / 4.0;
    let mut style = penplot::text::TextStyle::new(face, num(data[1]).abs() + 0.01);
    style.slant_deg = num(data[2]);
    style.rotate_deg = num(data[3]) * 10.0;
    style.letter_spacing = num(data[4]) / 10.0;
    style.align = [penplot::text::Align::Left, penplot::text::Align::Centre, penplot::text::Align::Right]
        [data[5] as usize % 3];
    let text = String::from_utf8_lossy(&data[6..]);
    let at = penplot::geom::Point::new(10.0, 20.0);
    for r in [
        penplot::text::layout(&text, at, &style),
        penplot::text::layout_on_path(&text, &[at, penplot::geom::Point::new(50.0, 30.0)], None, &style),
    ] {
        match r {
            Ok(t) => assert!(t.strokes.iter().all(|s| s.points.len() >= 2 && s.is_finite())),
            Err(e) => assert!(!e.message.contains('\n')),
        }
    }
    if let Err(e) = penplot::text::jhf::parse(&text) {
        assert!(!e.contains('\n'));
    }
});
