#![no_main]
// HP-GL reader: any bytes are read without a panic, and what is read lands on a page.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let plot = penplot::input::parse_hpgl(data);
    let d = plot.to_drawing(None, 0.025);
    let _ = penplot::ops::Stats::of(&d);
});
