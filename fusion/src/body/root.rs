//! Where the body is: the pelvis placed from the legs. One foot at a time is the stance foot,
//! held where it touched the floor (its ankle at the ankle height above z = 0); the pelvis hangs
//! from it through the leg's segments. Stance passes to the other foot when that foot's ankle
//! is lower by [`STANCE_SWITCH_M`] and its shin is turning slower than [`STANCE_MAX_RATE`] (a
//! swinging shin turns fast, a planted one slowly) — the stance detection of foot-contact
//! methods such as Xsens MVN's and SlimeVR's, here from the shin sensors' orientations and
//! rates alone. Errors in the leg orientations make the pelvis drift: each step adds the
//! difference between the two legs' estimated vectors.

use nalgebra::{UnitQuaternion, Vector3};

use super::{Body, BodyDimensions, Joint};

/// The other ankle must be this much lower to take the stance, m (hysteresis against chatter
/// in double support).
pub const STANCE_SWITCH_M: f32 = 0.01;
/// A shin turning faster than this cannot take the stance, rad/s.
pub const STANCE_MAX_RATE: f32 = 4.0;

/// Which foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Foot {
    /// Left.
    Left = 0,
    /// Right.
    Right = 1,
}

/// The placed figure at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootEstimate {
    /// Pelvis (the torso's origin), ENU m, floor z = 0.
    pub pelvis: Vector3<f32>,
    /// The stance foot.
    pub stance: Foot,
    /// Both ankles, ENU m (left, right).
    pub ankles: [Vector3<f32>; 2],
    /// Stance changes so far.
    pub steps: u32,
}

/// Tracks the pelvis over the floor (module docs).
#[derive(Debug, Clone)]
pub struct RootTracker {
    body: Body,
    ankle_height: f32,
    /// Stance foot, its ankle's place, and the pelvis of the previous update.
    state: Option<(Foot, Vector3<f32>, Vector3<f32>)>,
    steps: u32,
}

impl RootTracker {
    /// A tracker for a wearer of these dimensions, ankle joints `ankle_height` m above the soles,
    /// starting with the pelvis above the origin.
    pub fn new(dims: BodyDimensions, ankle_height: f32) -> RootTracker {
        RootTracker {
            body: Body::new(dims),
            ankle_height,
            state: None,
            steps: 0,
        }
    }

    /// Place the figure from the nine segment orientations (segment → ENU, by
    /// `Segment::index`) and the shins' angular rates (left, right; rad/s, any frame).
    pub fn update(
        &mut self,
        segments: &[UnitQuaternion<f32>; 9],
        shin_rates: [f32; 2],
    ) -> RootEstimate {
        let pose = self.body.pose(segments);
        let v = |j: Joint| Vector3::from(pose.joint(j));
        let pelvis_rel = v(Joint::Pelvis);
        let rel = [
            v(Joint::LeftAnkle) - pelvis_rel,
            v(Joint::RightAnkle) - pelvis_rel,
        ];
        let (mut foot, mut anchor, last) = match self.state {
            Some(s) => s,
            None => {
                let f = if rel[0].z <= rel[1].z {
                    Foot::Left
                } else {
                    Foot::Right
                };
                let a = rel[f as usize];
                let anchor = Vector3::new(a.x, a.y, self.ankle_height);
                (f, anchor, anchor - a)
            }
        };
        let other = match foot {
            Foot::Left => Foot::Right,
            Foot::Right => Foot::Left,
        };
        let (o, s) = (other as usize, foot as usize);
        let rate_ok = shin_rates[o].is_finite() && shin_rates[o].abs() < STANCE_MAX_RATE;
        if rel[o].z < rel[s].z - STANCE_SWITCH_M && rate_ok {
            // From the previous pelvis: the old stance foot may already be lifting.
            let a = last + rel[o];
            foot = other;
            anchor = Vector3::new(a.x, a.y, self.ankle_height);
            self.steps += 1;
        }
        let pelvis = anchor - rel[foot as usize];
        if !pelvis.iter().all(|c| c.is_finite()) {
            // A non-finite orientation: keep the last placement rather than poison the track.
            return RootEstimate {
                pelvis: last,
                stance: foot,
                ankles: [last; 2],
                steps: self.steps,
            };
        }
        self.state = Some((foot, anchor, pelvis));
        RootEstimate {
            pelvis,
            stance: foot,
            ankles: [pelvis + rel[0], pelvis + rel[1]],
            steps: self.steps,
        }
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

    #[test]
    fn a_scissor_step_moves_the_pelvis_forward_by_the_step() {
        // Facing north; legs straight, one forward and one back by ±a about the wearer's left.
        let torso = frame(Vector3::z(), Vector3::x(), Vector3::y());
        let hanging = frame(-Vector3::z(), -Vector3::x(), Vector3::y());
        let legs = |a: f32| {
            let mut s = [hanging; 9];
            s[0] = torso;
            let fwd = hanging * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -a);
            let back = hanging * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a);
            s[5] = fwd;
            s[6] = fwd;
            s[7] = back;
            s[8] = back;
            s
        };
        let dims = BodyDimensions::default();
        let l = dims.thigh + dims.shin;
        let mut t = RootTracker::new(dims, 0.08);
        let first = t.update(&legs(0.0), [0.0; 2]);
        assert!((first.pelvis.z - (0.08 + l)).abs() < 1e-5);
        assert_eq!(first.stance, Foot::Left);
        // The planted left leg goes back: the pelvis moves north by l·sin a.
        let a = 0.3f32;
        let mut e = first;
        for k in 0..=20 {
            e = t.update(&legs(-a * k as f32 / 20.0), [0.0; 2]);
        }
        assert_eq!(e.stance, Foot::Left);
        assert!((e.pelvis.y - l * a.sin()).abs() < 1e-4, "{:?}", e.pelvis);
        assert!((e.ankles[0].z - 0.08).abs() < 1e-5);
        // The left knee bends (foot lifts): the right, forward, takes the stance there.
        let bend = |mut s: [UnitQuaternion<f32>; 9]| {
            s[6] = s[5] * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.8);
            s
        };
        e = t.update(&bend(legs(-a)), [2.0, 0.0]);
        assert_eq!((e.stance, e.steps), (Foot::Right, 1));
        // The right leg goes back through while the left swings: pelvis at 3·l·sin a.
        for k in 0..=40 {
            e = t.update(&bend(legs(-a + 2.0 * a * k as f32 / 40.0)), [2.0, 0.0]);
        }
        assert!(
            (e.pelvis.y - 3.0 * l * a.sin()).abs() < 1e-4,
            "{:?}",
            e.pelvis
        );
        assert!((e.ankles[1].z - 0.08).abs() < 1e-5 && e.pelvis.x.abs() < 1e-5);
        // A fast-turning shin cannot take the stance.
        let mut t2 = RootTracker::new(dims, 0.08);
        t2.update(&legs(0.0), [0.0; 2]);
        assert_eq!(t2.update(&bend(legs(0.0)), [0.0, 9.0]).stance, Foot::Left);
        assert_eq!(t2.update(&bend(legs(0.0)), [0.0, 1.0]).stance, Foot::Right);
    }
}
