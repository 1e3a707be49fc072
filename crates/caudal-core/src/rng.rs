//! The one seeded random-number generator of the workspace, for everything that draws noise
//! or random starting points (synthetic measurements, pool recordings, tests): ChaCha8 from
//! `rand_chacha`, with independent streams of one seed (ChaCha's 64-bit stream number),
//! uniform numbers and standard normals by the Box–Muller transform.
//!
//! A seed gives the same numbers on every machine, whatever the thread count: each parallel
//! task draws from a stream of its own, never from a shared generator.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng as _, SeedableRng};

/// A seeded, reproducible generator of uniform and normal numbers.
#[derive(Clone, Debug)]
pub struct SeededRng {
    inner: ChaCha8Rng,
    /// The second normal of the last Box–Muller pair.
    spare: Option<f64>,
}

impl SeededRng {
    /// Stream 0 of `seed`.
    pub fn new(seed: u64) -> Self {
        Self::stream(seed, 0)
    }

    /// Stream `stream` of `seed`: streams of one seed are independent sequences.
    pub fn stream(seed: u64, stream: u64) -> Self {
        let mut inner = ChaCha8Rng::seed_from_u64(seed);
        inner.set_stream(stream);
        Self { inner, spare: None }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.inner.next_u64()
    }

    /// Uniform in (0, 1] (53 random bits; never 0, so its logarithm is finite).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        lo + u * (hi - lo)
    }

    /// Standard normal by the Box–Muller transform (both numbers of each pair are used).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * self.uniform()).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_has_zero_mean_and_unit_variance() {
        let mut r = SeededRng::new(7);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let m = xs.iter().sum::<f64>() / n as f64;
        let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64;
        assert!(m.abs() < 0.02 && (v - 1.0).abs() < 0.02, "{m} {v}");
    }

    #[test]
    fn a_seed_and_stream_repeat_and_streams_differ() {
        let draw = |seed, stream| {
            let mut r = SeededRng::stream(seed, stream);
            (0..8).map(|_| r.next_u64()).collect::<Vec<_>>()
        };
        assert_eq!(draw(3, 1), draw(3, 1));
        assert_ne!(draw(3, 1), draw(3, 2));
        assert_ne!(draw(3, 1), draw(4, 1));
    }

    #[test]
    fn uniforms_stay_in_their_intervals() {
        let mut r = SeededRng::new(11);
        for _ in 0..10_000 {
            let u = r.uniform();
            assert!(u > 0.0 && u <= 1.0);
            let w = r.uniform_in(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&w));
        }
    }
}
