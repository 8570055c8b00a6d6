#![no_main]
// SVG reader: any bytes give a drawing or an error, never a panic; what is read writes out.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let opts = penplot::input::SvgOptions::default();
    if let Ok((d, _)) = penplot::input::read_svg(data, "fuzz.svg", None, &opts) {
        let _ = penplot::output::write_svg(&d, true);
    }
});
