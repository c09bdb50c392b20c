//! Boards that sit crooked: seeded mounting rotations and offsets on their segments, as straps
//! and sleeves sit in practice. [`Mounted`] wraps any motion and replaces its default mounts, so
//! a garment built on it (board `i` on body `i`, `BoardConfig::mount` left `None`) carries them.
//! [`Slipping`] makes them slip slowly: each board turns on its segment at a seeded, steady
//! rate (a few degrees over minutes, as a sleeve or strap creeps).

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

/// How fast the boards slip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipSpec {
    /// Largest slip rate, degrees per minute: each board turns at a rate uniform in
    /// [0, this] about an axis (segment axes) uniform on the sphere. Default 3.
    pub max_deg_per_min: f64,
}

impl Default for SlipSpec {
    fn default() -> Self {
        SlipSpec {
            max_deg_per_min: 3.0,
        }
    }
}

impl SlipSpec {
    /// Board `body`'s slip for `seed`: unit axis (segment axes) and rate, rad/s.
    pub fn draw(&self, seed: u64, body: usize) -> (Vec3, f64) {
        let mut r = Rng::new(rng::derive(seed, 0x5119_0000 + body as u64));
        let z = 2.0 * r.uniform() - 1.0;
        let lon = core::f64::consts::TAU * r.uniform();
        let rho = libm::sqrt((1.0 - z * z).max(0.0));
        let axis = Vec3::new(rho * libm::cos(lon), rho * libm::sin(lon), z);
        (axis, r.uniform() * self.max_deg_per_min.to_radians() / 60.0)
    }
}

/// A motion whose boards slip on their segments: body `i` as the boards see it is the inner
/// motion's segment turned by `axis · rate · t` (segment axes, [`SlipSpec::draw`]), with its
/// rates to match; the segments themselves, the truth, are [`Slipping::segment`].
#[derive(Debug, Clone)]
pub struct Slipping<M> {
    /// The motion.
    pub motion: M,
    /// Seed of the slips.
    pub seed: u64,
    /// How fast.
    pub spec: SlipSpec,
}

impl<M: Motion> Slipping<M> {
    /// The true segment (the inner motion's body).
    pub fn segment(&self, body: usize, t: f64) -> BodyState {
        self.motion.body(body, t)
    }

    /// The slip of board `body` at `t`: segment axes → the board's carrier axes.
    pub fn slip(&self, body: usize, t: f64) -> Mat3 {
        let (axis, rate) = self.spec.draw(self.seed, body);
        Mat3::axis_angle(axis, rate * t)
    }
}

impl<M: Motion> Motion for Slipping<M> {
    fn body_count(&self) -> usize {
        self.motion.body_count()
    }
    fn body(&self, body: usize, t: f64) -> BodyState {
        let s = self.motion.body(body, t);
        let (axis, rate) = self.spec.draw(self.seed, body);
        // R_c = R_s·S(t), S about a fixed segment axis at a steady rate:
        // ω_c = ω_s + R_s a θ̇, α_c = α_s + ω_s × (R_s a θ̇) (world axes).
        let w_slip = s.rotation.mul_vec(axis) * rate;
        BodyState {
            rotation: s.rotation.mul_mat(&Mat3::axis_angle(axis, rate * t)),
            omega: s.omega + w_slip,
            alpha: s.alpha + s.omega.cross(w_slip),
            ..s
        }
    }
    fn default_mount(&self, body: usize) -> Mount {
        self.motion.default_mount(body)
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

    #[test]
    fn slips_are_slow_seeded_and_their_rates_exact() {
        use crate::walk::Walk;
        let m = Slipping {
            motion: Walk::default(),
            seed: 3,
            spec: SlipSpec::default(),
        };
        let angle = |r: &Mat3| {
            libm::acos(((r.m[0][0] + r.m[1][1] + r.m[2][2] - 1.0) / 2.0).clamp(-1.0, 1.0))
        };
        let mut largest: f64 = 0.0;
        for b in 0..9 {
            // The carrier against the true segment: the slip's angle, growing steadily.
            let t = 60.0;
            let rel = m
                .segment(b, t)
                .rotation
                .transpose()
                .mul_mat(&m.body(b, t).rotation);
            let a = angle(&rel).to_degrees();
            assert!(a <= 3.0 + 1e-9, "board {b}: {a}° in a minute");
            largest = largest.max(a);
            // ω and α against finite differences of the rotation and of ω.
            let h = 1e-4;
            for k in 0..20 {
                let t = 4.0 + k as f64 * 1.7;
                // World rate from a central difference of a rotation.
                let rate = |f: &dyn Fn(f64) -> Mat3| {
                    let d = f(t - h).transpose().mul_mat(&f(t + h));
                    let wb = Vec3::new(
                        d.m[2][1] - d.m[1][2],
                        d.m[0][2] - d.m[2][0],
                        d.m[1][0] - d.m[0][1],
                    ) * (0.5 / (2.0 * h));
                    f(t).mul_vec(wb)
                };
                // The slip's part of ω against the difference of the two rates (the walk's own
                // ω has its own test; its difference error cancels).
                let fd = rate(&|t| m.body(b, t).rotation) - rate(&|t| m.segment(b, t).rotation);
                let got = m.body(b, t).omega - m.segment(b, t).omega;
                assert!(
                    (fd - got).norm() < 1e-7,
                    "board {b} t {t}: {fd:?} vs {got:?}"
                );
                // The slip's part of α against the finite difference of its part of ω (the
                // walk's own α has its own test).
                let slip_w = |t: f64| m.body(b, t).omega - m.segment(b, t).omega;
                let al = (slip_w(t + h) - slip_w(t - h)) * (1.0 / (2.0 * h));
                let got = m.body(b, t).alpha - m.segment(b, t).alpha;
                assert!(
                    (al - got).norm() < 1e-6,
                    "board {b} t {t}: {al:?} vs {got:?}"
                );
            }
        }
        assert!(largest > 1.0, "{largest}");
        let other = Slipping {
            seed: 4,
            ..m.clone()
        };
        assert_ne!(m.spec.draw(m.seed, 2), other.spec.draw(other.seed, 2));
    }
}
