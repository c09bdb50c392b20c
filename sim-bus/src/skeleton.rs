//! The garment's nine segments as a kinematic tree rooted at the pelvis (thesis sec. 3.3:
//! torso, both upper arms, forearms, thighs and shins).
//!
//! Segment frames follow the board frame of `docs/frames.md`: **x along the segment, away from
//! the joint it hangs from** (torso: pelvis → neck, so up when standing; limbs: down when
//! hanging), **z out of the front of the body**, y = z × x. With the wearer standing and facing
//! north the torso's axes are (up, east, north) and every hanging limb's are (down, west, north).
//! Joint angles (all rad, each an [`Ang`] with exact derivatives):
//!
//! | joint | rotation in the parent-attached frame | positive means |
//! |---|---|---|
//! | pelvis | `Rz_world(−heading) · R_torso0 · Ry(−lean) · Rz(side_bend) · Rx(twist)` | facing clockwise from north; bending forward; bending right; chest turning left |
//! | shoulder | `Rz(±abduction) · Ry(−flexion) · Rx(twist)` | arm out sideways; arm raised forward |
//! | elbow | `Ry(−flexion)` | forearm raised forward |
//! | hip | `Rz(±abduction) · Ry(−flexion)` | leg out sideways; thigh raised forward |
//! | knee | `Ry(+flexion)` | shin swung back |
//!
//! (± is + on the left side, − on the right, so abduction is outwards on both sides.)

use crate::math::{Mat3, Vec3};
use crate::truth::{Ang, BodyState, Mount};

/// The nine garment segments — the body model's own type, so truth and estimate index alike;
/// a segment's index is the body index motions use.
pub use frames::segment::Segment;

/// Segment dimensions, m. Defaults are rounded adult anthropometric values for about 1.75 m
/// stature H (Winter, *Biomechanics and Motor Control of Human Movement*, segment-length
/// table: upper arm 0.186 H, forearm 0.146 H, thigh 0.245 H, shin 0.246 H, pelvis to neck
/// about 0.29 H). The shoulder and hip widths are joint-centre spacings, narrower than Winter's
/// outer breadths (0.259 H and 0.191 H): 0.40 m and 0.18 m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skeleton {
    /// Pelvis centre to the base of the neck (the shoulder line), m. Default 0.50.
    pub torso_length: f64,
    /// Shoulder to elbow, m. Default 0.33.
    pub upper_arm_length: f64,
    /// Elbow to wrist, m. Default 0.26.
    pub forearm_length: f64,
    /// Hip to knee, m. Default 0.43.
    pub thigh_length: f64,
    /// Knee to ankle, m. Default 0.43.
    pub shin_length: f64,
    /// Shoulder joint to shoulder joint, m. Default 0.40.
    pub shoulder_width: f64,
    /// Hip joint to hip joint, m. Default 0.18.
    pub hip_width: f64,
    /// Pelvis height when standing straight, m (thigh + shin + ankle to sole 0.08). Default 0.94.
    pub pelvis_height: f64,
    /// Distance of a board from its segment's axis (sewn on the front surface), m:
    /// torso 0.12, arms 0.05, legs 0.07.
    pub surface_offset: [f64; 3],
}

impl Default for Skeleton {
    fn default() -> Self {
        Skeleton {
            torso_length: 0.50,
            upper_arm_length: 0.33,
            forearm_length: 0.26,
            thigh_length: 0.43,
            shin_length: 0.43,
            shoulder_width: 0.40,
            hip_width: 0.18,
            pelvis_height: 0.94,
            surface_offset: [0.12, 0.05, 0.07],
        }
    }
}

/// Joint angles of one arm or leg.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimbPose {
    /// Shoulder / hip flexion (raise forward), rad.
    pub flexion: Ang,
    /// Shoulder / hip abduction (raise sideways, outwards), rad.
    pub abduction: Ang,
    /// Shoulder twist about the upper arm (unused for legs), rad.
    pub twist: Ang,
    /// Elbow flexion (forearm forward) or knee flexion (shin back), rad.
    pub distal_flexion: Ang,
}

/// A whole-body pose with its time derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Pelvis position, ENU m (x, y, z).
    pub root: [Ang; 3],
    /// Facing direction, clockwise from north, rad.
    pub heading: Ang,
    /// Torso forward bend, rad.
    pub lean: Ang,
    /// Torso bend to the right, rad.
    pub side_bend: Ang,
    /// Torso twist (chest turning left), rad.
    pub twist: Ang,
    /// Left arm.
    pub left_arm: LimbPose,
    /// Right arm.
    pub right_arm: LimbPose,
    /// Left leg.
    pub left_leg: LimbPose,
    /// Right leg.
    pub right_leg: LimbPose,
}

/// Torso segment axes in ENU for a wearer facing north: x up, y east, z north.
fn torso_neutral() -> Mat3 {
    Mat3::from_cols(Vec3::Z, Vec3::X, Vec3::Y)
}

/// A hanging limb's neutral frame relative to the torso: x down, y to the wearer's left, z
/// forward — the torso frame turned half a revolution about its forward axis.
fn limb_neutral() -> Mat3 {
    Mat3 {
        m: [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]],
    }
}

impl Skeleton {
    /// Length of a segment, m.
    pub fn length(&self, s: Segment) -> f64 {
        match s {
            Segment::Torso => self.torso_length,
            Segment::LeftUpperArm | Segment::RightUpperArm => self.upper_arm_length,
            Segment::LeftForearm | Segment::RightForearm => self.forearm_length,
            Segment::LeftThigh | Segment::RightThigh => self.thigh_length,
            Segment::LeftShin | Segment::RightShin => self.shin_length,
        }
    }

    /// A standing pose: pelvis at `pelvis_height`, facing `heading` (rad), arms hanging.
    pub fn standing(&self, heading: f64) -> Pose {
        Pose {
            root: [
                Ang::constant(0.0),
                Ang::constant(0.0),
                Ang::constant(self.pelvis_height),
            ],
            heading: Ang::constant(heading),
            ..Pose::default()
        }
    }

    /// The default board mount: mid-segment on the front surface, board axes = segment axes.
    pub fn default_mount(&self, s: Segment) -> Mount {
        let surface = match s {
            Segment::Torso => self.surface_offset[0],
            Segment::LeftUpperArm
            | Segment::RightUpperArm
            | Segment::LeftForearm
            | Segment::RightForearm => self.surface_offset[1],
            _ => self.surface_offset[2],
        };
        let along = match s {
            // Chest board sits high on the torso.
            Segment::Torso => 0.75 * self.torso_length,
            _ => 0.5 * self.length(s),
        };
        Mount::at(Vec3::new(along, 0.0, surface))
    }

    fn torso(&self, pose: &Pose) -> BodyState {
        BodyState::default()
            .with_translation(pose.root[0], pose.root[1], pose.root[2])
            .then_axis(Vec3::Z, pose.heading.scale(-1.0))
            .then_const(&torso_neutral())
            .then_axis(Vec3::Y, pose.lean.scale(-1.0))
            .then_axis(Vec3::Z, pose.side_bend)
            .then_axis(Vec3::X, pose.twist)
    }

    /// The state of segment `s` (its origin is its proximal joint; the torso's is the pelvis).
    pub fn segment(&self, pose: &Pose, s: Segment) -> BodyState {
        let torso = self.torso(pose);
        let half_shoulder = 0.5 * self.shoulder_width;
        let half_hip = 0.5 * self.hip_width;
        // Left joints lie on the torso's −y side (y points to the wearer's right).
        let (limb, joint, side, distal_len) = match s {
            Segment::Torso => return torso,
            Segment::LeftUpperArm | Segment::LeftForearm => (
                &pose.left_arm,
                Vec3::new(self.torso_length, -half_shoulder, 0.0),
                1.0,
                self.upper_arm_length,
            ),
            Segment::RightUpperArm | Segment::RightForearm => (
                &pose.right_arm,
                Vec3::new(self.torso_length, half_shoulder, 0.0),
                -1.0,
                self.upper_arm_length,
            ),
            Segment::LeftThigh | Segment::LeftShin => (
                &pose.left_leg,
                Vec3::new(0.0, -half_hip, 0.0),
                1.0,
                self.thigh_length,
            ),
            Segment::RightThigh | Segment::RightShin => (
                &pose.right_leg,
                Vec3::new(0.0, half_hip, 0.0),
                -1.0,
                self.thigh_length,
            ),
        };
        let is_arm = matches!(
            s,
            Segment::LeftUpperArm
                | Segment::LeftForearm
                | Segment::RightUpperArm
                | Segment::RightForearm
        );
        let proximal = torso
            .at_offset(joint)
            .then_const(&limb_neutral())
            .then_axis(Vec3::Z, limb.abduction.scale(side))
            .then_axis(Vec3::Y, limb.flexion.scale(-1.0))
            .then_axis(Vec3::X, limb.twist);
        match s {
            Segment::LeftUpperArm
            | Segment::RightUpperArm
            | Segment::LeftThigh
            | Segment::RightThigh => proximal,
            _ => {
                let sign = if is_arm { -1.0 } else { 1.0 };
                proximal
                    .at_offset(Vec3::new(distal_len, 0.0, 0.0))
                    .then_axis(Vec3::Y, limb.distal_flexion.scale(sign))
            }
        }
    }
}
