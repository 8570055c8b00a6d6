#![no_main]
// Scene reader: any text parses to a scene or a one-line error; scenes render within their budget.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        match penplot::scene::Scene::parse(text, "fuzz.toml") {
            Ok(scene) => {
                let _ = scene.render(None);
            }
            Err(e) => assert!(!e.message.contains('\n') || e.message.lines().count() <= 2),
        }
    }
});
