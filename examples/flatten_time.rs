//! Times penplot's cubic flattening alone (for profiling): `cargo run --release --example flatten_time`.
use glam::DVec2;
fn main() {
    let mut s = 42u64;
    let mut r = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 100.0
    };
    let curves: Vec<[DVec2; 4]> = (0..100_000).map(|_| [(); 4].map(|_| DVec2::new(r(), r()))).collect();
    let mut f = penplot::curve::Flattener::new(0.01);
    let mut out = Vec::new();
    let t = std::time::Instant::now();
    let mut n = 0;
    for _ in 0..5 {
        for c in &curves {
            out.clear();
            f.flatten_cubic(*c, &mut out);
            n += out.len();
        }
    }
    println!("{n} segments, {:.0} ns/curve", t.elapsed().as_nanos() as f64 / 500_000.0);
}
