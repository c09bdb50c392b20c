//! Boards that sit crooked: seeded mounting rotations and offsets on their segments, as straps
//! and sleeves sit in practice. [`Mounted`] wraps any motion and replaces its default mounts, so
//! a garment built on it (board `i` on body `i`, `BoardConfig::mount` left `None`) carries them.

use crate::math::{Mat3, Vec3};
use crate::rng::{self, Rng};
use crate::truth::{BodyState, Motion, Mount};

/// How crooked the boards sit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountingSpec {
    /// Largest rotation of a board from its nominal mount, degrees: each board is turned by an
    /// angle uniform in [0, this] about an axis uniform on the sphere. Default 30.
    pub max_angle_deg: f64,
    /// Largest shift along the segment, m (uniform ±). Default 0.04.
    pub along_m: f64,
    /// Largest shift across the segment's front surface, m (uniform ±). Default 0.015.
    pub across_m: f64,
}

impl Default for MountingSpec {
    fn default() -> Self {
        MountingSpec {
            max_angle_deg: 30.0,
            along_m: 0.04,
            across_m: 0.015,
        }
    }
}

impl MountingSpec {
    /// Board `body`'s mount for `seed`: `nominal` turned and shifted (body axes).
    pub fn draw(&self, seed: u64, body: usize, nominal: Mount) -> Mount {
        let mut r = Rng::new(rng::derive(seed, 0x4D0_0000 + body as u64));
        // Uniform on the sphere: z uniform in [−1, 1], longitude uniform.
        let z = 2.0 * r.uniform() - 1.0;
        let lon = core::f64::consts::TAU * r.uniform();
        let rho = libm::sqrt((1.0 - z * z).max(0.0));
        let axis = Vec3::new(rho * libm::cos(lon), rho * libm::sin(lon), z);
        let angle = r.uniform() * self.max_angle_deg.to_radians();
        let along = (2.0 * r.uniform() - 1.0) * self.along_m;
        let across = (2.0 * r.uniform() - 1.0) * self.across_m;
        Mount {
            rotation: nominal.rotation.mul_mat(&Mat3::axis_angle(axis, angle)),
            offset: nominal.offset + Vec3::new(along, across, 0.0),
        }
    }
}

/// A motion whose boards sit crooked: the inner motion's bodies, with every default mount
/// redrawn by [`MountingSpec::draw`]. The bodies (segment frames, the truth) are unchanged.
#[derive(Debug, Clone)]
pub struct Mounted<M> {
    /// The motion.
    pub motion: M,
    /// Seed of the mounts (usually the garment's).
    pub seed: u64,
    /// How crooked.
    pub spec: MountingSpec,
}

impl<M: Motion> Motion for Mounted<M> {
    fn body_count(&self) -> usize {
        self.motion.body_count()
    }
    fn body(&self, body: usize, t: f64) -> BodyState {
        self.motion.body(body, t)
    }
    fn default_mount(&self, body: usize) -> Mount {
        self.spec
            .draw(self.seed, body, self.motion.default_mount(body))
    }
    fn duration(&self) -> f64 {
        self.motion.duration()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motions::StillPose;

    #[test]
    fn mounts_are_seeded_bounded_and_spread() {
        let m = Mounted {
            motion: StillPose::default(),
            seed: 5,
            spec: MountingSpec::default(),
        };
        let mut largest: f64 = 0.0;
        for seed in 0..40 {
            let m = Mounted { seed, ..m.clone() };
            for b in 0..9 {
                let nominal = m.motion.default_mount(b);
                let drawn = m.default_mount(b);
                let rel = nominal.rotation.transpose().mul_mat(&drawn.rotation);
                let angle = libm::acos(
                    ((rel.m[0][0] + rel.m[1][1] + rel.m[2][2] - 1.0) / 2.0).clamp(-1.0, 1.0),
                );
                assert!(angle.to_degrees() <= 30.0 + 1e-9);
                largest = largest.max(angle.to_degrees());
                assert!((drawn.offset - nominal.offset).norm() <= 0.05);
            }
        }
        assert!(largest > 25.0, "{largest}");
        assert_eq!(m.default_mount(3), m.clone().default_mount(3));
        assert_ne!(m.default_mount(3), m.default_mount(4));
    }
}
