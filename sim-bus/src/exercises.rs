//! Exercises with both feet on the floor: squats, arm raises and sitting down on a chair and
//! standing up again. The ankles stay fixed above their footprints (z = 0 is the floor) while
//! the pelvis moves; the legs' angles come from the walk's inverse kinematics with exact
//! derivatives ([`leg_ik`]), so the truth stays exact.
//!
//! | s | what |
//! |---|---|
//! | 0–8 | standing (the filters settle; the body calibration's N-pose could be taken here) |
//! | 8–20 | three squats: the pelvis down by 35 % of the leg and 10 cm back, the torso leaning 30° |
//! | 20–32 | arm raises: sideways to 90°, forward to 150°, then sideways again with the elbows bent |
//! | 32–44 | sitting down (the thighs level, 3 s seated, leaning 40° on the way) and standing up |
//! | 44–47 | standing |

use crate::math::Vec3;
use crate::skeleton::{Pose, Segment, Skeleton};
use crate::truth::Ang;
use crate::walk::{leg_ik, AngVec};
use crate::wearer::Wearer;

const DEG: f64 = core::f64::consts::PI / 180.0;
const INF: f64 = f64::INFINITY;

/// The exercises (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exercises {
    /// The wearer's skeleton.
    pub skeleton: Skeleton,
    /// Ankle joint above the sole (the floor), m.
    pub ankle_height: f64,
    /// Facing, clockwise from north, rad (default 40°).
    pub heading: f64,
}

impl Default for Exercises {
    fn default() -> Self {
        Exercises::for_wearer(&Wearer::mean(1.75))
    }
}

/// Keyframes of the squats (standing, down, standing values) and the chair (standing, seated,
/// standing), held before, between and after (the seated key twice, a slot the lean reuses).
fn keys(squat: [f64; 3], chair: [f64; 3]) -> [(f64, f64); 17] {
    let mut k = [(47.0, squat[0]); 17];
    k[0] = (0.0, squat[0]);
    k[1] = (8.0, squat[0]);
    for r in 0..3 {
        let t0 = 8.0 + 4.0 * r as f64;
        k[2 + 3 * r] = (t0 + 1.8, squat[1]);
        k[3 + 3 * r] = (t0 + 2.2, squat[1]);
        k[4 + 3 * r] = (t0 + 4.0, squat[2]);
    }
    k[11] = (32.0, chair[0]);
    k[12] = (35.0, chair[1]);
    k[13] = (35.0, chair[1]);
    k[14] = (38.0, chair[1]);
    k[15] = (41.0, chair[2]);
    k[16] = (47.0, chair[2]);
    k
}

/// Standing with this knee flexion, degrees (keeps the inverse kinematics regular).
const STAND_KNEE_DEG: f64 = 6.0;

impl Exercises {
    /// The exercises for a wearer.
    pub fn for_wearer(w: &Wearer) -> Exercises {
        Exercises {
            skeleton: w.skeleton(),
            ankle_height: w.ankle_height(),
            heading: 40.0 * DEG,
        }
    }

    /// Hip to ankle standing, m.
    fn standing_reach(&self) -> f64 {
        let (l1, l2) = (self.skeleton.thigh_length, self.skeleton.shin_length);
        libm::sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * libm::cos(STAND_KNEE_DEG * DEG))
    }

    /// Forward (east, north) of the facing.
    fn forward(&self) -> (f64, f64) {
        (libm::sin(self.heading), libm::cos(self.heading))
    }

    /// The pelvis' shift backwards and its height, m, with derivatives.
    fn pelvis(&self, t: f64) -> (Ang, Ang) {
        let sk = &self.skeleton;
        let stand = self.ankle_height + self.standing_reach();
        let squat = stand - 0.35 * (sk.thigh_length + sk.shin_length);
        // Seated: the thigh level above the knee, the knee above the ankle (a little short of
        // both, so the legs are not at full stretch).
        let seat = self.ankle_height + 0.95 * sk.shin_length;
        let seat_back = 0.9 * sk.thigh_length;
        let height = keys([stand, squat, stand], [stand, seat, stand]);
        let back = keys([0.0, 0.10, 0.0], [0.0, seat_back, 0.0]);
        (
            Ang::keyframes(t, &back, INF),
            Ang::keyframes(t, &height, INF),
        )
    }

    /// Whether the exercises are sitting (for scoring), at `t`.
    pub fn seated(&self, t: f64) -> bool {
        (35.0..=38.0).contains(&t)
    }

    /// The ankle of a foot (`side` +1 left, −1 right): fixed under its hip as it stands.
    pub fn ankle(&self, side: f64) -> Vec3 {
        let (fe, fn_) = self.forward();
        // The wearer's left, facing (fe, fn): (−fn, fe).
        let lateral = side * 0.5 * self.skeleton.hip_width;
        Vec3::new(-fn_ * lateral, fe * lateral, self.ankle_height)
    }

    /// The pose at `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let sk = &self.skeleton;
        let (back, height) = self.pelvis(t);
        let (fe, fn_) = self.forward();
        let mut p = sk.standing(self.heading);
        p.root = [back.scale(-fe), back.scale(-fn_), height];
        let mut lean = keys([0.0, 30.0, 0.0], [0.0, 12.0, 0.0]);
        // Leaning further on the way down to the chair and up from it.
        lean[13] = (33.5, 40.0);
        lean[16] = (39.5, 40.0);
        lean.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        p.lean = Ang::keyframes(t, &lean, INF).deg();
        let abduction = Ang::keyframes(
            t,
            &[
                (0.0, 3.0),
                (20.0, 3.0),
                (22.0, 90.0),
                (24.0, 3.0),
                (28.0, 3.0),
                (30.0, 90.0),
                (32.0, 3.0),
            ],
            INF,
        )
        .deg();
        let flexion = Ang::keyframes(
            t,
            &[(0.0, 0.0), (24.0, 0.0), (26.0, 150.0), (28.0, 0.0)],
            INF,
        )
        .deg();
        let elbow = Ang::keyframes(
            t,
            &[
                (0.0, 5.0),
                (28.0, 5.0),
                (30.0, 90.0),
                (32.0, 5.0),
                (33.5, 30.0),
                (35.0, 60.0),
                (38.0, 60.0),
                (41.0, 5.0),
            ],
            INF,
        )
        .deg();
        for arm in [&mut p.left_arm, &mut p.right_arm] {
            arm.abduction = abduction;
            arm.flexion = flexion;
            arm.distal_flexion = elbow;
        }
        let torso = sk.segment(&p, Segment::Torso);
        let fixed = |v: Vec3| -> AngVec { [v.x, v.y, v.z].map(Ang::constant) };
        p.left_leg = leg_ik(sk, &torso, 1.0, &fixed(self.ankle(1.0)));
        p.right_leg = leg_ik(sk, &torso, -1.0, &fixed(self.ankle(-1.0)));
        p
    }
}

crate::motions::skeletal_motion!(Exercises, |_| 47.0);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::Motion;
    use crate::walk::ankle_of;

    #[test]
    fn feet_stay_on_the_floor_through_squats_and_sitting() {
        let e = Exercises::default();
        let (mut deepest, mut lowest): (f64, f64) = (0.0, f64::MAX);
        for k in 0..4700 {
            let t = k as f64 * 0.01;
            for (side, shin) in [(1.0, Segment::LeftShin), (-1.0, Segment::RightShin)] {
                let got = ankle_of(&e.skeleton, &e.body(shin.index(), t));
                assert!((got - e.ankle(side)).norm() < 1e-9, "t={t} side {side}");
                let s = e.body(shin.index(), t);
                // The ankle is still: its velocity is zero (the derivatives are exact).
                let v = s
                    .at_offset(Vec3::new(e.skeleton.shin_length, 0.0, 0.0))
                    .velocity;
                assert!(v.norm() < 1e-9, "t={t}: {v:?}");
            }
            let p = e.pose(t);
            deepest = deepest.max(p.left_leg.distal_flexion.v.to_degrees());
            lowest = lowest.min(p.root[2].v);
        }
        // Squats and the chair bend the knees far; seated, the pelvis is near the seat.
        assert!(deepest > 80.0 && deepest < 120.0, "{deepest}");
        assert!(lowest < 0.55, "{lowest}");
        assert!(e.seated(36.0) && !e.seated(20.0));
    }

    #[test]
    fn rates_are_the_derivatives_of_the_rotations() {
        let e = Exercises::default();
        let h = 1e-5;
        for k in 0..90 {
            let t = 0.3 + k as f64 * 0.51;
            for b in 0..9 {
                let (a, c) = (e.body(b, t - h), e.body(b, t + h));
                let d = a.rotation.transpose().mul_mat(&c.rotation);
                let wb = Vec3::new(
                    d.m[2][1] - d.m[1][2],
                    d.m[0][2] - d.m[2][0],
                    d.m[1][0] - d.m[0][1],
                ) * (0.5 / (2.0 * h));
                let s = e.body(b, t);
                let w = s.rotation.mul_vec(wb);
                assert!(
                    (w - s.omega).norm() < 1e-5,
                    "t={t} body {b}: {w:?} vs {:?}",
                    s.omega
                );
                let acc = (c.velocity - a.velocity) * (1.0 / (2.0 * h));
                assert!(
                    (acc - s.acceleration).norm() < 1e-4 * (1.0 + acc.norm()),
                    "t={t} body {b}"
                );
            }
        }
    }
}
