//! The stick figure of thesis sec. 4.8: the torso box, rotated by the torso sensor's full
//! orientation (heading, pitch *and* roll), places the shoulder and hip joints; each limb
//! segment then starts at its parent's end, `p_end = p_start + L·v`, with v the segment's limb
//! vector (sec. 4.7, roll ignored).
//!
//! Segment frames are the board frame of `docs/frames.md` as worn (the same as sim-bus's
//! skeleton): x along the segment away from the joint it hangs from (torso: pelvis → neck),
//! z out of the front of the body, y = z × x. For the torso, standing, that is x up, y to the
//! wearer's right, z forward; so in the torso frame the left shoulder is at
//! `(L/2, −W/2, 0)` from the box centre.
//!
//! ```
//! use fusion::body::{Body, BodyDimensions, Joint};
//! use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
//!
//! // Wearer facing north, standing straight: torso axes (up, east, north), limbs hanging.
//! let torso = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
//!     Matrix3::from_columns(&[Vector3::z(), Vector3::x(), Vector3::y()])));
//! let down = [0.0, 0.0, -1.0];
//! let pose = Body::new(BodyDimensions::default()).pose_from_vectors(&torso, &[down; 8]);
//! let wrist = pose.joint(Joint::LeftWrist);
//! // West of the centre (the wearer's left), 0.25 − 0.33 − 0.26 m high.
//! assert!((wrist[0] + 0.20).abs() < 1e-6 && (wrist[2] + 0.34).abs() < 1e-6);
//! ```

use nalgebra::{UnitQuaternion, Vector3};

pub mod alignment;
pub mod heading;
pub mod isb;
pub mod root;
pub use isb::{JointAngles, ShoulderAngles, ZxyAngles};

use frames::anthropometry::WINTER;
pub use frames::segment::{Joint, PerSegment, Segment, JOINT_COUNT, SEGMENT_COUNT};

/// Segment lengths and torso box, m.
///
/// Defaults: an adult of about 1.75 m, from the segment-length fractions of stature in
/// D. A. Winter, *Biomechanics and Motor Control of Human Movement* (after Drillis & Contini):
/// upper arm 0.186 H ≈ 0.33, forearm 0.146 H ≈ 0.26, thigh 0.245 H ≈ 0.43, shin 0.246 H ≈ 0.43,
/// pelvis-to-shoulder line ≈ 0.29 H ≈ 0.50; joint-centre widths 0.40 (shoulders) and 0.18
/// (hips), narrower than the bony breadths (0.259 H, 0.191 H). They equal sim-bus's skeleton
/// defaults so simulated truth and the figure line up.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct BodyDimensions {
    /// Torso box height: hip line to shoulder line.
    pub torso_length: f32,
    /// Torso box depth (front to back; for drawing only).
    pub torso_depth: f32,
    /// Shoulder joint to shoulder joint.
    pub shoulder_width: f32,
    /// Hip joint to hip joint.
    pub hip_width: f32,
    /// Shoulder to elbow.
    pub upper_arm: f32,
    /// Elbow to wrist.
    pub forearm: f32,
    /// Hip to knee.
    pub thigh: f32,
    /// Knee to ankle.
    pub shin: f32,
}

impl Default for BodyDimensions {
    fn default() -> Self {
        BodyDimensions {
            torso_length: 0.50,
            torso_depth: 0.20,
            shoulder_width: 0.40,
            hip_width: 0.18,
            upper_arm: 0.33,
            forearm: 0.26,
            thigh: 0.43,
            shin: 0.43,
        }
    }
}

/// Torso box depth as a fraction of stature (for drawing only): 0.20 m at 1.75 m.
const TORSO_DEPTH_FRACTION: f32 = 0.114;

impl BodyDimensions {
    /// A wearer of stature `height` m with Winter's mean proportions (the table shared with
    /// the simulated wearers, `frames::anthropometry::WINTER`).
    pub fn from_height(height: f32) -> BodyDimensions {
        let f = WINTER;
        let of = |fraction: f64| fraction as f32 * height;
        BodyDimensions {
            torso_length: of(f.torso),
            torso_depth: TORSO_DEPTH_FRACTION * height,
            shoulder_width: of(f.shoulder_width),
            hip_width: of(f.hip_width),
            upper_arm: of(f.upper_arm),
            forearm: of(f.forearm),
            thigh: of(f.thigh),
            shin: of(f.shin),
        }
    }

    /// Ankle joint above the sole for stature `height` m (Winter: 0.039 H).
    pub fn ankle_height(height: f32) -> f32 {
        WINTER.ankle_height as f32 * height
    }

    /// Length of a limb segment (the torso: its box height).
    pub fn length(&self, s: Segment) -> f32 {
        match s {
            Segment::Torso => self.torso_length,
            Segment::LeftUpperArm | Segment::RightUpperArm => self.upper_arm,
            Segment::LeftForearm | Segment::RightForearm => self.forearm,
            Segment::LeftThigh | Segment::RightThigh => self.thigh,
            Segment::LeftShin | Segment::RightShin => self.shin,
        }
    }
}

/// Joint positions, m, ENU, relative to the torso box centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Indexed by `Joint as usize`.
    pub joints: [[f32; 3]; JOINT_COUNT],
    /// The torso box's eight corners (for drawing).
    pub torso_corners: [[f32; 3]; 8],
}

impl Pose {
    /// A joint's position.
    pub fn joint(&self, j: Joint) -> [f32; 3] {
        self.joints[j as usize]
    }
}

/// The figure builder.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Body {
    /// Dimensions.
    pub dims: BodyDimensions,
}

impl Body {
    /// A figure with these dimensions.
    pub fn new(dims: BodyDimensions) -> Body {
        Body { dims }
    }

    /// The pose from all nine orientations (board → ENU, indexed by [`Segment::index`]). Limbs
    /// use only their limb vector (board x), the torso its full rotation.
    pub fn pose(&self, orientations: &[UnitQuaternion<f32>; 9]) -> Pose {
        let mut limbs = [[0.0; 3]; 8];
        for (i, q) in orientations[1..].iter().enumerate() {
            let v = q * Vector3::x();
            limbs[i] = [v.x, v.y, v.z];
        }
        self.pose_from_vectors(&orientations[0], &limbs)
    }

    /// The pose from the torso's orientation and the eight limb vectors (ENU, indexed by
    /// [`Segment::index`] − 1). Limb vectors are normalised; a zero or non-finite one is
    /// treated as pointing straight down.
    pub fn pose_from_vectors(&self, torso: &UnitQuaternion<f32>, limbs: &[[f32; 3]; 8]) -> Pose {
        let d = &self.dims;
        let (h, w, wh, dp) = (
            d.torso_length / 2.0,
            d.shoulder_width / 2.0,
            d.hip_width / 2.0,
            d.torso_depth / 2.0,
        );
        let place = |x: f32, y: f32, z: f32| {
            let p = torso * Vector3::new(x, y, z);
            [p.x, p.y, p.z]
        };
        let mut joints = [[0.0; 3]; JOINT_COUNT];
        joints[Joint::Neck as usize] = place(h, 0.0, 0.0);
        joints[Joint::Pelvis as usize] = place(-h, 0.0, 0.0);
        // Torso frame y is the wearer's right (module docs).
        joints[Joint::LeftShoulder as usize] = place(h, -w, 0.0);
        joints[Joint::RightShoulder as usize] = place(h, w, 0.0);
        joints[Joint::LeftHip as usize] = place(-h, -wh, 0.0);
        joints[Joint::RightHip as usize] = place(-h, wh, 0.0);
        let mut corners = [[0.0; 3]; 8];
        for (i, c) in corners.iter_mut().enumerate() {
            let sx = if i & 1 == 0 { -h } else { h };
            let sy = if i & 2 == 0 { -w } else { w };
            let sz = if i & 4 == 0 { -dp } else { dp };
            *c = place(sx, sy, sz);
        }
        // Parents come before children in Segment::ALL.
        for s in &Segment::ALL[1..] {
            let (start, end) = s.joints().unwrap_or((Joint::Neck, Joint::Neck));
            let v = unit_or_down(limbs[s.index() - 1]);
            let p = joints[start as usize];
            let l = d.length(*s);
            joints[end as usize] = [p[0] + l * v[0], p[1] + l * v[1], p[2] + l * v[2]];
        }
        Pose {
            joints,
            torso_corners: corners,
        }
    }
}

fn unit_or_down(v: [f32; 3]) -> [f32; 3] {
    let n = libm::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if n.is_finite() && n > 1e-12 {
        [v[0] / n, v[1] / n, v[2] / n]
    } else {
        [0.0, 0.0, -1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3};

    fn frame(x: Vector3<f32>, y: Vector3<f32>, z: Vector3<f32>) -> UnitQuaternion<f32> {
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[x, y, z]),
        ))
    }

    fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    #[test]
    fn chain_and_torso_roll() {
        let body = Body::default();
        // Facing north: torso (up, east, north).
        let torso = frame(Vector3::z(), Vector3::x(), Vector3::y());
        let down = [0.0, 0.0, -1.0];
        let p = body.pose_from_vectors(&torso, &[down; 8]);
        let d = body.dims;
        assert!((p.joint(Joint::LeftShoulder)[0] + d.shoulder_width / 2.0).abs() < 1e-6);
        assert!((p.joint(Joint::LeftShoulder)[2] - d.torso_length / 2.0).abs() < 1e-6);
        // p_end = p_start + L·v, along the chain.
        let e = p.joint(Joint::LeftElbow);
        let s = p.joint(Joint::LeftShoulder);
        assert!((s[2] - e[2] - d.upper_arm).abs() < 1e-6);
        assert!(
            (dist(p.joint(Joint::RightKnee), p.joint(Joint::RightAnkle)) - d.shin).abs() < 1e-6
        );
        // Torso roll (twist about its x, the spine) swings the shoulders: all three torso
        // angles matter.
        let twisted = torso * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.5);
        let q = body.pose_from_vectors(&twisted, &[down; 8]);
        assert!(dist(q.joint(Joint::LeftShoulder), p.joint(Joint::LeftShoulder)) > 0.05);
        assert!(dist(q.joint(Joint::LeftWrist), p.joint(Joint::LeftWrist)) > 0.05);
        // The same through orientations: a limb's roll does not matter.
        let limb = frame(-Vector3::z(), -Vector3::x(), Vector3::y());
        let limb_rolled = limb * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 1.0);
        let mut o = [limb; 9];
        o[0] = torso;
        let a = body.pose(&o);
        o[2] = limb_rolled;
        let b = body.pose(&o);
        assert!(dist(a.joint(Joint::LeftWrist), b.joint(Joint::LeftWrist)) < 1e-5);
        // Bad limb vectors do not poison the figure.
        let c = body.pose_from_vectors(&torso, &[[f32::NAN; 3]; 8]);
        assert!(c.joints.iter().flatten().all(|v| v.is_finite()));
    }
}
