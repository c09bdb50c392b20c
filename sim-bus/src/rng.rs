//! Seeded randomness, self-contained and no_std: SplitMix64 for seeding and for counter-based
//! draws, xoshiro256** for sequential streams. Every random thing in sim-bus comes from here, so
//! a seed reproduces a run bit for bit.

/// SplitMix64 finaliser: a good 64-bit mix, used to derive independent stream seeds.
pub const fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Derive the seed of a sub-stream (per board, per device, per purpose) from a parent seed.
pub const fn derive(seed: u64, tag: u64) -> u64 {
    mix64(seed ^ mix64(tag.wrapping_mul(0xD6E8_FEB8_6659_FD93)))
}

/// A uniform draw in [0, 1) from a 64-bit value (53 high bits).
fn unit(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal draw from two uniform bit patterns (Box–Muller).
fn normal_from(a: u64, b: u64) -> f64 {
    // 1 − u keeps the logarithm's argument in (0, 1].
    let u1 = 1.0 - unit(a);
    let u2 = unit(b);
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
}

/// Counter-based standard normal: the same `(key, index)` always gives the same value, so a
/// device's noise on sample `index` does not depend on how often or in which order it is read.
pub fn normal_at(key: u64, index: u64) -> f64 {
    let a = mix64(key ^ mix64(index.wrapping_mul(2)));
    let b = mix64(key ^ mix64(index.wrapping_mul(2).wrapping_add(1)));
    normal_from(a, b)
}

/// Two independent standard normals for `(key, index)` from one Box–Muller pair (cheaper than
/// two [`normal_at`] calls; a different stream from `normal_at`'s).
pub fn normal_pair_at(key: u64, index: u64) -> (f64, f64) {
    let a = mix64(key ^ mix64(index.wrapping_mul(2) ^ 0x5555_5555));
    let b = mix64(key ^ mix64(index.wrapping_mul(2).wrapping_add(1) ^ 0x5555_5555));
    let u1 = 1.0 - unit(a);
    let r = libm::sqrt(-2.0 * libm::log(u1));
    let (s, c) = libm::sincos(core::f64::consts::TAU * unit(b));
    (r * c, r * s)
}

/// Counter-based uniform draw in [0, 1).
pub fn uniform_at(key: u64, index: u64) -> f64 {
    unit(mix64(key ^ mix64(index ^ 0xA5A5_5A5A_0F0F_F0F0)))
}

/// xoshiro256** (Blackman & Vigna): a fast sequential generator, seeded through SplitMix64.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// A generator seeded from `seed` (any value, zero included).
    pub fn new(seed: u64) -> Rng {
        let mut z = seed;
        let mut s = [0u64; 4];
        for w in &mut s {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            *w = mix64(z);
        }
        Rng { s }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        unit(self.next_u64())
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        let a = self.next_u64();
        let b = self.next_u64();
        normal_from(a, b)
    }

    /// Normal with standard deviation `sd`, clamped to ±`limit` (datasheet min/max bounds).
    pub fn normal_clamped(&mut self, sd: f64, limit: f64) -> f64 {
        (self.normal() * sd).clamp(-limit, limit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_has_unit_variance_and_zero_mean() {
        let mut r = Rng::new(7);
        let n = 20_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
    }

    #[test]
    fn counter_draws_are_repeatable_and_distinct() {
        assert_eq!(normal_at(1, 5), normal_at(1, 5));
        assert_ne!(normal_at(1, 5), normal_at(1, 6));
        assert_ne!(normal_at(1, 5), normal_at(2, 5));
        let u = uniform_at(3, 9);
        assert!((0.0..1.0).contains(&u));
        assert_eq!(normal_pair_at(4, 2), normal_pair_at(4, 2));
        assert_ne!(normal_pair_at(4, 2), normal_pair_at(4, 3));
    }

    #[test]
    fn normal_pairs_are_uncorrelated_unit_normals() {
        let n = 20_000u64;
        let (mut sa, mut sb, mut sab) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let (a, b) = normal_pair_at(9, i);
            sa += a * a;
            sb += b * b;
            sab += a * b;
        }
        let n = n as f64;
        assert!((sa / n - 1.0).abs() < 0.05 && (sb / n - 1.0).abs() < 0.05);
        assert!((sab / n).abs() < 0.03);
    }
}
