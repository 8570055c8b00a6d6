#![no_main]
// Profile reader: any text gives a profile or an error, and a profile maps pages without a panic.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(p) = penplot::profile::Profile::parse(text, "fuzz.toml") {
            for paper in &p.papers {
                let m = penplot::output::PlotterMap::new(&p, paper, penplot::geom::PageSize::new(210.0, 297.0));
                let _ = m.to_device(glam_point());
                let _ = m.clip_rect();
            }
        }
    }
});

fn glam_point() -> penplot::geom::Point {
    penplot::geom::Point::new(10.0, 20.0)
}
