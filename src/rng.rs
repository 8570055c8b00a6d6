//! The seeded random numbers of penplot: one generator for every random choice — stochastic
//! L-systems, terrain, the simulators' fault injection — so a seed gives the same result on every
//! machine and in every version of Rust.

/// SplitMix64 (Steele, Lea and Flood, 2014): a 64-bit counter passed through a bijective mixer, so
/// every seed gives a full-period stream with good equidistribution for this use.
///
/// ```
/// let (mut a, mut b) = (penplot::rng::Rng(7), penplot::rng::Rng(7));
/// let x = a.next_f64();
/// assert!((0.0..1.0).contains(&x));
/// assert_eq!(x, b.next_f64());
/// ```
#[derive(Clone, Debug)]
pub struct Rng(pub u64);

impl Rng {
    /// A uniform number in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}
