//! Random straight lines 1–10 mm long on an A4 page (SplitMix64, seeded), shared by
//! `benches/ops.rs` and `examples/ops_scaling.rs`.

use penplot::geom::{Drawing, PageSize, Point, Polyline};

/// `n` random lines on A4, the same for the same seed.
pub fn random_lines(n: usize, seed: u64) -> Drawing {
    let mut s = seed;
    let mut r = move || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut d = Drawing::new(PageSize::new(210.0, 297.0));
    for _ in 0..n {
        let a = Point::new(r() * 210.0, r() * 297.0);
        let (len, ang) = (1.0 + 9.0 * r(), r() * std::f64::consts::TAU);
        d.add(1, Polyline::new(vec![a, a + Point::new(ang.cos(), ang.sin()) * len]));
    }
    d
}
