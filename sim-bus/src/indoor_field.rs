//! An indoor magnetic environment (issue 17): the earth's field bent by steel in the floor and in
//! furniture along the walk, and a phone-sized magnet in a trouser pocket that moves with its
//! thigh. Every source is a point dipole ([`Dipole`]); positions and moments are drawn from a
//! seed, so a run is reproducible.
//!
//! The magnitudes are chosen to give the disturbances reported indoors, not fitted to a
//! building: reinforced-concrete floors bend the field by several µT to tens of µT within a few
//! tens of centimetres of the floor and by little at chest height (Le Grand & Thrun 2012,
//! "3-axis magnetic field mapping and fusion for indoor localization"; de Vries et al. 2009,
//! "Magnetic distortion in motion labs, implications for validating inertial magnetic sensors");
//! steel desks and cabinets by a few µT at arm's length; a phone's magnets by tens of µT at
//! ten centimetres. With the earth's 21 µT of horizontal field (50 µT at 65°), 5 µT across it
//! turns a compass heading by ≈ 13°.
//!
//! Layout (the walk of [`crate::walk::Walk`] goes north from the origin and back):
//! - **Floor**: a jittered 1-m grid of [`FLOOR_DIPOLES`] dipoles 0.1 m under the floor, x ∈
//!   [−1, 1] m, y ∈ [−1, 7] m; moments 2–5 A·m², mostly vertical (steel magnetised by the
//!   field's downward component, with a random tilt of up to 30°). Along the walk's strip that
//!   is ≈ 3 µT on average at mid-shin (≈ 0.3 m up; up to ≈ 10 µT over a dipole), ≈ 1 µT at
//!   mid-thigh and ≈ 0.5 µT at the chest (the floor alone; the unit test measures it).
//! - **Furniture**: [`FURNITURE_DIPOLES`] dipoles 0.6–1.0 m left or right of the path, y ∈
//!   [0.5, 5.5] m, 0.4–0.9 m high, moments 3–8 A·m² in random directions (≈ 2–6 µT at the
//!   hands and thighs as they pass).
//! - **Phone**: a 0.05–0.2 A·m² dipole in the right front trouser pocket, fixed in the right
//!   thigh's frame 0.12 m below the hip, 0.07 m in front and 0.05 m outwards, moment in a random
//!   direction of that frame: a hard-iron offset of ≈ 5–30 µT on the thigh board that turns with
//!   the thigh, less on the others as the hands and the other leg swing past.

use crate::math::{Mat3, Vec3};
use crate::rng::Rng;
use crate::skeleton::Segment;
use crate::truth::{BodyState, Dipole};

/// Floor dipoles.
pub const FLOOR_DIPOLES: usize = 27;
/// Furniture dipoles.
pub const FURNITURE_DIPOLES: usize = 4;

/// A magnet fixed in a segment's frame (a phone in a pocket).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarriedMagnet {
    /// The motion body (garment: [`Segment`] index) it moves with.
    pub body: usize,
    /// Its position in that body's axes, m.
    pub offset: Vec3,
    /// Its moment in that body's axes, A·m².
    pub moment: Vec3,
}

impl CarriedMagnet {
    /// Its field at `p` (ENU, µT) when its body has state `b`.
    pub fn field_at(&self, b: &BodyState, p: Vec3) -> Vec3 {
        Dipole {
            position: b.position + b.rotation.mul_vec(self.offset),
            moment: b.rotation.mul_vec(self.moment),
        }
        .field_at(p)
    }
}

/// The indoor field's sources (module docs), on top of the earth's field of the scene's
/// [`crate::truth::MagneticEnvironment`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndoorField {
    /// Steel in the floor.
    pub floor: [Dipole; FLOOR_DIPOLES],
    /// Steel furniture beside the walk.
    pub furniture: [Dipole; FURNITURE_DIPOLES],
    /// The phone in a pocket, if carried.
    pub phone: Option<CarriedMagnet>,
}

/// A unit vector uniform on the sphere.
fn direction(r: &mut Rng) -> Vec3 {
    let z = 2.0 * r.uniform() - 1.0;
    let phi = 2.0 * core::f64::consts::PI * r.uniform();
    let s = libm::sqrt((1.0 - z * z).max(0.0));
    Vec3::new(s * libm::cos(phi), s * libm::sin(phi), z)
}

fn between(r: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * r.uniform()
}

impl IndoorField {
    /// The room and the phone of `seed` (module docs).
    pub fn drawn(seed: u64) -> IndoorField {
        let mut r = Rng::new(seed ^ 0x1d00_f1e1_d5ee_d017);
        let floor = core::array::from_fn(|i| {
            let (gx, gy) = ((i % 3) as f64 - 1.0, (i / 3) as f64 - 1.0);
            let position = Vec3::new(
                gx + between(&mut r, -0.3, 0.3),
                gy + between(&mut r, -0.3, 0.3),
                -0.1,
            );
            // Mostly down (magnetised by the field's vertical part), tilted by up to 30°.
            let tilt = Mat3::axis_angle(direction(&mut r), between(&mut r, 0.0, 30.0).to_radians());
            let moment = tilt.mul_vec(Vec3::new(0.0, 0.0, -1.0)) * between(&mut r, 2.0, 5.0);
            Dipole { position, moment }
        });
        let furniture = core::array::from_fn(|_| {
            let side = if r.uniform() < 0.5 { -1.0 } else { 1.0 };
            let position = Vec3::new(
                side * between(&mut r, 0.6, 1.0),
                between(&mut r, 0.5, 5.5),
                between(&mut r, 0.4, 0.9),
            );
            let moment = direction(&mut r) * between(&mut r, 3.0, 8.0);
            Dipole { position, moment }
        });
        let phone = CarriedMagnet {
            body: Segment::RightThigh as usize,
            // Thigh axes: x down the thigh, z out of its front, y = z × x (outwards on the
            // right leg).
            offset: Vec3::new(0.12, 0.05, 0.07),
            moment: direction(&mut r) * between(&mut r, 0.05, 0.2),
        };
        IndoorField {
            floor,
            furniture,
            phone: Some(phone),
        }
    }

    /// The disturbance at `p` (ENU, µT, without the earth's field); `body` gives the state of
    /// a motion body at the same instant (for the carried magnet; `None` if the motion has no
    /// such body).
    pub fn disturbance_at(&self, p: Vec3, body: impl Fn(usize) -> Option<BodyState>) -> Vec3 {
        let mut b = Vec3::ZERO;
        for d in self.floor.iter().chain(self.furniture.iter()) {
            b += d.field_at(p);
        }
        if let Some(m) = &self.phone {
            if let Some(s) = body(m.body) {
                b += m.field_at(&s, p);
            }
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_field_falls_off_with_height_and_phone_moves_with_its_thigh() {
        let f = IndoorField::drawn(7);
        assert_eq!(f, IndoorField::drawn(7));
        assert_ne!(f, IndoorField::drawn(8));
        let none = |_| None;
        // The floor alone: mean magnitude over the walk's strip at shin, thigh, chest height.
        let floor = IndoorField {
            furniture: [Dipole {
                position: Vec3::new(1e3, 0.0, 0.0),
                moment: Vec3::ZERO,
            }; FURNITURE_DIPOLES],
            phone: None,
            ..f
        };
        let mean_at = |z: f64| {
            let mut sum = 0.0;
            let n = 200;
            for k in 0..n {
                let p = Vec3::new(0.1 * ((k % 5) as f64 - 2.0), 6.0 * k as f64 / n as f64, z);
                sum += floor.disturbance_at(p, none).norm();
            }
            sum / n as f64
        };
        let (shin, thigh, chest) = (mean_at(0.3), mean_at(0.7), mean_at(1.4));
        eprintln!("mean disturbance: shin {shin:.2} thigh {thigh:.2} chest {chest:.2} µT");
        assert!(shin > 2.0 && shin < 10.0, "shin {shin}");
        assert!(thigh < shin / 2.5, "thigh {thigh}");
        assert!(chest < thigh, "chest {chest}");
        // The phone's field in its thigh's frame does not depend on where the thigh is.
        let phone = f.phone.unwrap();
        let sensor = Vec3::new(0.215, 0.0, 0.07);
        let at = |b: &BodyState| {
            let p = b.position + b.rotation.mul_vec(sensor);
            b.rotation.tmul_vec(phone.field_at(b, p))
        };
        let a = BodyState::default();
        let b = BodyState {
            rotation: Mat3::axis_angle(Vec3::new(0.3, 1.0, -0.2).normalized(), 1.1),
            position: Vec3::new(2.0, -1.0, 0.5),
            ..BodyState::default()
        };
        let (fa, fb) = (at(&a), at(&b));
        assert!((fa - fb).norm() < 1e-9);
        assert!(
            fa.norm() > 3.0 && fa.norm() < 60.0,
            "phone at the thigh board {}",
            fa.norm()
        );
    }
}
