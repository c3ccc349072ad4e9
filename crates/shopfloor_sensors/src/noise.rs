//! Draws from a sensor's own seeded stream: standard normals and uniforms, always the same
//! number per sample, so changing one noise setting never shifts the draws of another.

use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use shopfloor_core::rng::SimRng;

/// A standard normal draw.
pub fn normal(rng: &mut SimRng) -> f64 {
    StandardNormal.sample(rng)
}

/// A uniform draw in `[0, 1)`.
pub fn uniform(rng: &mut SimRng) -> f64 {
    rng.random::<f64>()
}
