//! Seeded standard-normal draws (Box–Muller), so initialisation is reproducible without another
//! dependency.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A standard normal draw.
pub(crate) fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    // 1 − U lies in (0, 1], so the logarithm is finite.
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
