//! Walking with feet that stand on the floor: the pelvis follows a path across the room and
//! back, turning on the spot at each end, and each foot alternates between stance — its ankle
//! fixed above a footprint on the floor (z = 0 is the floor) — and swing to the next footprint.
//! The leg angles are found by inverse kinematics from the hip and ankle positions, with exact
//! derivatives ([`Ang`]), so the truth stays exact (the truth tests differentiate it).
//!
//! Gait: stride period `1/stride_hz`, stance 60 % of it (a typical walking duty factor,
//! Perry, *Gait Analysis*), left and right half a stride apart; a footprint is where the hip
//! is at its stance's midpoint; the swing foot moves on a minimum-jerk path lifted by
//! [`Walk::step_lift_m`]. The knee never straightens fully (the pelvis is lowered so that the
//! reach keeps at least [`Walk::min_knee_deg`]), which keeps the inverse kinematics regular.

use crate::math::Vec3;
use crate::skeleton::{LimbPose, Pose, Segment, Skeleton};
use crate::truth::{Ang, BodyState};
use crate::wearer::Wearer;

const DEG: f64 = core::f64::consts::PI / 180.0;
/// Most legs a walk has (no_std: fixed-size key tables).
pub const MAX_LEGS: usize = 16;
/// Stance fraction of the stride.
const STANCE: f64 = 0.6;

/// A point with exact time derivatives, ENU m.
pub type AngVec = [Ang; 3];

/// `v` (world axes, with derivatives) in the axes of a body with state `b`:
/// u = Rᵀv, u̇ = Rᵀ(v̇ − ω×v), ü = Rᵀ(v̈ − α×v − 2ω×v̇ + ω×(ω×v)).
fn in_body(b: &BodyState, v: &AngVec) -> AngVec {
    let p = Vec3::new(v[0].v, v[1].v, v[2].v);
    let d = Vec3::new(v[0].d, v[1].d, v[2].d);
    let dd = Vec3::new(v[0].dd, v[1].dd, v[2].dd);
    let w = b.omega;
    let u = b.rotation.tmul_vec(p);
    let ud = b.rotation.tmul_vec(d - w.cross(p));
    let udd = b
        .rotation
        .tmul_vec(dd - b.alpha.cross(p) - w.cross(d) * 2.0 + w.cross(w.cross(p)));
    [0, 1, 2].map(|i| Ang {
        v: u.get(i),
        d: ud.get(i),
        dd: udd.get(i),
    })
}

/// The hip and knee angles that put the ankle of a leg at `ankle` (ENU, with derivatives),
/// given the torso's state; `side` +1 left, −1 right (skeleton conventions).
pub fn leg_ik(sk: &Skeleton, torso: &BodyState, side: f64, ankle: &AngVec) -> LimbPose {
    let hip = torso.at_offset(Vec3::new(0.0, -side * 0.5 * sk.hip_width, 0.0));
    let rel: AngVec = [0, 1, 2].map(|i| Ang {
        v: ankle[i].v - hip.position.get(i),
        d: ankle[i].d - hip.velocity.get(i),
        dd: ankle[i].dd - hip.acceleration.get(i),
    });
    let t = in_body(torso, &rel);
    // Into the hanging limb's neutral frame (x down, y left, z forward): (−x, −y, z).
    let (dx, dy, dz) = (t[0].scale(-1.0), t[1].scale(-1.0), t[2]);
    let (l1, l2) = (sk.thigh_length, sk.shin_length);
    let r2 = dx.times(dx).plus(dy.times(dy)).plus(dz.times(dz));
    // |d|² = l1² + l2² + 2 l1 l2 cos k.
    let cos_k = r2
        .plus(Ang::constant(-(l1 * l1 + l2 * l2)))
        .scale(1.0 / (2.0 * l1 * l2));
    let knee = cos_k.acos();
    // Ankle in the thigh frame: v = (l1 + l2 cos k, 0, −l2 sin k); Rz(a)·Ry(−f)·v = d.
    let vx = knee.cos().scale(l2).plus(Ang::constant(l1));
    let vz = knee.sin().scale(-l2);
    let abduction = dy.atan2(dx);
    let u = dx.times(dx).plus(dy.times(dy)).sqrt();
    let flexion = dz.atan2(u).plus(vz.atan2(vx).scale(-1.0));
    LimbPose {
        flexion,
        abduction: abduction.scale(side),
        twist: Ang::default(),
        distal_flexion: knee,
    }
}

/// Walking across the room and back (module docs): stand `stand_s`, then `legs` straight walks
/// of `leg_m` at `speed` (1.5 s speed ramps), turning 180° clockwise on the spot in `turn_s`
/// between them, stepping all the while; stand `stand_s` at the end. Arms swing opposite to the
/// legs; the torso leans 3° forward while walking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walk {
    /// The wearer's skeleton.
    pub skeleton: Skeleton,
    /// Ankle joint above the sole (the floor), m.
    pub ankle_height: f64,
    /// Start facing, clockwise from north, rad.
    pub heading0: f64,
    /// Standing before and after, s (3).
    pub stand_s: f64,
    /// Straight walks (6, at most [`MAX_LEGS`]).
    pub legs: usize,
    /// Length of each, m (6).
    pub leg_m: f64,
    /// Cruising speed, m/s (1.0).
    pub speed: f64,
    /// Turn on the spot, s (3).
    pub turn_s: f64,
    /// Stride frequency, Hz (0.9).
    pub stride_hz: f64,
    /// Swing foot lift, m (0.05).
    pub step_lift_m: f64,
    /// Smallest knee flexion, degrees (6).
    pub min_knee_deg: f64,
}

/// Speed ramps at the start and end of each straight walk, s.
const RAMP_S: f64 = 1.5;

impl Default for Walk {
    fn default() -> Self {
        Walk::for_wearer(&Wearer::mean(1.75))
    }
}

impl Walk {
    /// The walk for a wearer.
    pub fn for_wearer(w: &Wearer) -> Walk {
        Walk {
            skeleton: w.skeleton(),
            ankle_height: w.ankle_height(),
            heading0: 0.0,
            stand_s: 3.0,
            legs: 6,
            leg_m: 6.0,
            speed: 1.0,
            turn_s: 3.0,
            stride_hz: 0.9,
            step_lift_m: 0.05,
            min_knee_deg: 6.0,
        }
    }

    fn legs(&self) -> usize {
        self.legs.clamp(1, MAX_LEGS)
    }
    fn leg_time(&self) -> f64 {
        self.leg_m / self.speed + RAMP_S
    }
    fn leg_start(&self, n: usize) -> f64 {
        self.stand_s + n as f64 * (self.leg_time() + self.turn_s)
    }
    /// When the last straight walk stops, s.
    pub fn walk_end_s(&self) -> f64 {
        self.leg_start(self.legs() - 1) + self.leg_time()
    }
    /// Distance the pelvis path covers, m.
    pub fn distance_m(&self) -> f64 {
        self.legs() as f64 * self.leg_m
    }
    fn stride_s(&self) -> f64 {
        1.0 / self.stride_hz
    }
    /// First left stance midpoint, s.
    fn gait_start(&self) -> f64 {
        self.stand_s + 0.3 * self.stride_s()
    }
    /// No stance midpoint after this, s.
    fn gait_end(&self) -> f64 {
        self.walk_end_s() + 0.5 * self.stride_s()
    }

    /// Facing, clockwise from north, rad.
    pub fn heading(&self, t: f64) -> Ang {
        let mut keys = [(0.0, 0.0); MAX_LEGS];
        let n = self.legs();
        for (k, key) in keys.iter_mut().enumerate().take(n) {
            let time = if k == 0 { 0.0 } else { self.leg_start(k) };
            *key = (time, k as f64 * core::f64::consts::PI);
        }
        Ang::keyframes(t, &keys[..n], self.turn_s).plus(Ang::constant(self.heading0))
    }

    /// Pelvis position on the floor plane (east, north), m.
    pub fn path(&self, t: f64) -> [Ang; 2] {
        let mut p = [Ang::default(); 2];
        for n in 0..self.legs() {
            let a = self.leg_start(n);
            let b = a + self.leg_time();
            let dist = Ang::ramp_integral(t, a, a + RAMP_S, self.speed).plus(Ang::ramp_integral(
                t,
                b - RAMP_S,
                b,
                -self.speed,
            ));
            let psi = self.heading0 + n as f64 * core::f64::consts::PI;
            p[0] = p[0].plus(dist.scale(libm::sin(psi)));
            p[1] = p[1].plus(dist.scale(libm::cos(psi)));
        }
        p
    }

    /// Walking envelope 0 → 1 around the start, 1 → 0 after the end.
    fn envelope(&self, t: f64) -> Ang {
        let (s, e) = (self.stand_s, self.gait_end() + 0.3 * self.stride_s());
        Ang::min_jerk(t, s - 0.8, s, 0.0, 1.0).plus(Ang::min_jerk(t, e, e + 0.8, 0.0, -1.0))
    }

    /// Hip to ankle when standing with the knee at its smallest flexion, m.
    fn standing_reach(&self) -> f64 {
        let (l1, l2) = (self.skeleton.thigh_length, self.skeleton.shin_length);
        libm::sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * libm::cos(self.min_knee_deg * DEG))
    }

    /// Pelvis height, m: standing, lowered while walking so the longest stance reach fits.
    pub fn pelvis_height(&self, t: f64) -> Ang {
        let r = self.standing_reach();
        let half_stance = 0.5 * self.speed * STANCE * self.stride_s() + 0.03;
        let drop = r - libm::sqrt(r * r - half_stance * half_stance);
        self.envelope(t)
            .scale(-drop)
            .plus(Ang::constant(self.ankle_height + r))
    }

    /// The footprint of a stance whose midpoint is at `m` (s): under the hip, on the floor
    /// (ankle height above it).
    fn footprint(&self, m: f64, side: f64) -> Vec3 {
        let p = self.path(m);
        let psi = self.heading(m).v;
        // The wearer's right, for facing ψ clockwise from north: (cos ψ, −sin ψ).
        let lateral = -side * 0.5 * self.skeleton.hip_width;
        Vec3::new(
            p[0].v + lateral * libm::cos(psi),
            p[1].v - lateral * libm::sin(psi),
            self.ankle_height,
        )
    }

    /// Whether the foot (`side` +1 left, −1 right) is in stance at `t`.
    pub fn in_stance(&self, t: f64, side: f64) -> bool {
        let (j, frac) = self.step_index(t, side);
        let last = self.last_stance(side);
        j < 0 || j > last || frac >= -0.3
    }

    /// (j, u − j) with u the time in strides since this foot's first stance midpoint: stance j
    /// covers u ∈ [j − 0.3, j + 0.3], the swing into it u ∈ [j − 0.7, j − 0.3).
    fn step_index(&self, t: f64, side: f64) -> (i64, f64) {
        let offset = if side > 0.0 { 0.0 } else { 0.5 };
        let u = (t - self.gait_start()) / self.stride_s() - offset;
        let j = libm::floor(u + 0.7);
        (j as i64, u - j)
    }

    fn last_stance(&self, side: f64) -> i64 {
        let offset = if side > 0.0 { 0.0 } else { 0.5 };
        libm::floor((self.gait_end() - self.gait_start()) / self.stride_s() - offset) as i64
    }

    fn stance_mid(&self, j: i64, side: f64) -> f64 {
        let offset = if side > 0.0 { 0.0 } else { 0.5 };
        self.gait_start() + (j as f64 + offset) * self.stride_s()
    }

    /// Footprint of stance `j` (before the first: standing at the start).
    fn footprint_of(&self, j: i64, side: f64) -> Vec3 {
        let j = j.min(self.last_stance(side));
        if j < 0 {
            self.footprint(0.0, side)
        } else {
            self.footprint(self.stance_mid(j, side), side)
        }
    }

    /// The ankle of a foot, ENU m with derivatives.
    pub fn ankle(&self, t: f64, side: f64) -> AngVec {
        let (j, frac) = self.step_index(t, side);
        if j < 0 || j > self.last_stance(side) || frac >= -0.3 {
            let f = self.footprint_of(j, side);
            return [f.x, f.y, f.z].map(Ang::constant);
        }
        let (from, to) = (self.footprint_of(j - 1, side), self.footprint_of(j, side));
        let mid = self.stance_mid(j, side);
        let (t0, t1) = (mid - 0.7 * self.stride_s(), mid - 0.3 * self.stride_s());
        let s = Ang {
            v: (t - t0) / (t1 - t0),
            d: 1.0 / (t1 - t0),
            dd: 0.0,
        };
        // Lift 64 s³(1 − s)³: C² at lift-off and touch-down, the full lift at mid-swing.
        let one_minus = s.scale(-1.0).plus(Ang::constant(1.0));
        let b = s.times(one_minus);
        let lift = b.times(b).times(b).scale(64.0 * self.step_lift_m);
        [
            Ang::min_jerk(t, t0, t1, from.x, to.x),
            Ang::min_jerk(t, t0, t1, from.y, to.y),
            lift.plus(Ang::constant(from.z)),
        ]
    }

    /// The pose at `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let sk = &self.skeleton;
        let e = self.envelope(t);
        let path = self.path(t);
        let mut p = Pose {
            root: [path[0], path[1], self.pelvis_height(t)],
            heading: self.heading(t),
            ..Pose::default()
        };
        let f = self.stride_hz;
        let phase = -core::f64::consts::TAU * f * self.gait_start();
        p.lean = e.scale(3.0 * DEG);
        p.twist = Ang::sine(t, 0.05, f, phase, 0.0).times(e);
        // Left arm forward while the left leg is behind (late left stance).
        p.left_arm.flexion = Ang::sine(t, 0.3, f, phase, 0.0).times(e);
        p.right_arm.flexion = p.left_arm.flexion.scale(-1.0);
        for arm in [&mut p.left_arm, &mut p.right_arm] {
            arm.abduction = Ang::constant(6.0 * DEG);
            arm.distal_flexion = e.scale(0.25).plus(Ang::constant(0.1));
        }
        let torso = sk.segment(&p, Segment::Torso);
        p.left_leg = leg_ik(sk, &torso, 1.0, &self.ankle(t, 1.0));
        p.right_leg = leg_ik(sk, &torso, -1.0, &self.ankle(t, -1.0));
        p
    }
}

crate::motions::skeletal_motion!(Walk, |m| m.gait_end()
    + 0.3 * m.stride_s()
    + 0.8
    + m.stand_s);

/// The ankle of a shin state (its distal end), for tests and scoring.
pub fn ankle_of(sk: &Skeleton, shin: &BodyState) -> Vec3 {
    shin.at_offset(Vec3::new(sk.shin_length, 0.0, 0.0)).position
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::Motion;

    #[test]
    fn inverse_kinematics_puts_the_ankle_where_asked() {
        let w = Walk::default();
        for k in 0..600 {
            let t = 0.05 + k as f64 * 0.11;
            for (side, shin) in [(1.0, Segment::LeftShin), (-1.0, Segment::RightShin)] {
                let want = w.ankle(t, side);
                let got = ankle_of(&w.skeleton, &w.body(shin.index(), t));
                let err = (got - Vec3::new(want[0].v, want[1].v, want[2].v)).norm();
                assert!(err < 1e-9, "t={t} side {side}: {err}");
                let knee = w.pose(t);
                let kf = if side > 0.0 {
                    knee.left_leg.distal_flexion.v
                } else {
                    knee.right_leg.distal_flexion.v
                };
                assert!(
                    kf.to_degrees() > 3.0 && kf.to_degrees() < 90.0,
                    "t={t}: knee {kf}"
                );
            }
        }
    }

    #[test]
    fn stance_feet_stand_still_on_the_floor_and_the_pelvis_travels() {
        let w = Walk::default();
        let mut stance_samples = 0;
        for k in 0..6000 {
            let t = k as f64 * 0.011;
            for side in [1.0, -1.0] {
                let a = w.ankle(t, side);
                if w.in_stance(t, side) {
                    stance_samples += 1;
                    assert!((a[2].v - w.ankle_height).abs() < 1e-12);
                    assert!(a[0].d == 0.0 && a[1].d == 0.0 && a[2].d == 0.0);
                } else {
                    assert!(a[2].v >= w.ankle_height - 1e-12);
                }
            }
        }
        assert!(stance_samples > 6000);
        // Across the room and back: the pelvis path ends where it began (even legs).
        let end = w.path(w.duration());
        assert!(end[0].v.abs() < 1e-9 && end[1].v.abs() < 1e-9, "{end:?}");
        let far = w.path(w.leg_start(0) + w.leg_time());
        assert!((far[1].v - w.leg_m).abs() < 1e-9);
        assert!(w.duration() > 60.0);
    }
}

#[cfg(test)]
mod derivative_tests {
    use super::*;

    fn sig(t: f64) -> Ang {
        Ang::sine(t, 0.3, 0.7, 0.2, 0.4)
    }
    fn check(f: &dyn Fn(f64) -> Ang, what: &str) {
        // Small steps: near touch-down the knee's jerk reaches ~10⁴ rad/s³.
        let h = 2e-5;
        for k in 0..50 {
            let t = k as f64 * 0.13;
            let (a, b, c) = (f(t - h).v, f(t).v, f(t + h).v);
            let d = (c - a) / (2.0 * h);
            let dd = (c - 2.0 * b + a) / (h * h);
            let s = f(t);
            assert!(
                (d - s.d).abs() < 1e-6 * (1.0 + s.d.abs()),
                "{what} t={t}: d {d} vs {}",
                s.d
            );
            assert!(
                (dd - s.dd).abs() < 1e-2 * (1.0 + s.dd.abs()),
                "{what} t={t}: dd {dd} vs {}",
                s.dd
            );
        }
    }

    #[test]
    fn ang_functions_have_their_derivatives() {
        check(&|t| sig(t).sqrt(), "sqrt");
        check(&|t| sig(t).acos(), "acos");
        check(
            &|t| sig(t).atan2(Ang::sine(t, 0.5, 0.3, 1.0, -0.1)),
            "atan2",
        );
        check(&|t| sig(t).over(Ang::sine(t, 0.1, 0.3, 1.0, 1.0)), "over");
        let w = Walk::default();
        for side in [1.0, -1.0] {
            for i in 0..3 {
                check(&|t| w.ankle(t + 3.013, side)[i], "ankle");
            }
        }
        let torso = |t: f64| w.skeleton.segment(&w.pose(t), Segment::Torso);
        for i in 0..3 {
            check(
                &|t| in_body(&torso(t + 5.0), &w.ankle(t + 5.0, 1.0))[i],
                "in_body",
            );
        }
        check(&|t| w.pose(t + 5.0).left_leg.flexion, "flexion");
        check(&|t| w.pose(t + 5.0).left_leg.abduction, "abduction");
        check(&|t| w.pose(t + 5.0).left_leg.distal_flexion, "knee");
        check(&|t| w.heading(t + 20.0), "heading");
    }
}
