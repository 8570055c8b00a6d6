#![no_main]
// G-code reader: any text is read without a panic.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = penplot::input::parse_gcode(&text, None);
    if let Ok(p) = penplot::profile::Profile::find("marlin") {
        let _ = penplot::input::parse_gcode(&text, p.gcode.as_ref());
    }
});
