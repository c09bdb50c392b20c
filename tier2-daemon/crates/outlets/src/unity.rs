//! From our frames (docs/frames.md) to Unity's, the coordinates VMC speaks.
//!
//! Our world is ENU and right-handed (x east, y north, z up). Unity's is left-handed: x right,
//! y up, z forward. With the wearer facing north at calibration, Unity's x is east, y up and
//! z north: the change of axes swaps y and z, a reflection `P` (det −1), which is exactly the
//! change of handedness. A vector maps as `v_u = P·v = (v.x, v.z, v.y)`; a rotation `R` as
//! `P·R·P`. For a unit quaternion `(w, x, y, z)` that is `(w, −x, −z, −y)`: the axis is a
//! pseudo-vector, reflected and flipped, the angle's sign turns with the handedness.
//!
//! Bones (VRM's normalised humanoid, which VMC assumes): each bone's rotation is the identity
//! in the T-pose with the model facing +z, and `/VMC/Ext/Bone/Pos` carries it local to the
//! parent bone. A segment orientation `q` (segment frame → ENU) becomes the bone's world
//! rotation `q·rest⁻¹` (its rotation away from the T-pose), then `parent⁻¹·child`.

use fusion::body::Segment;
use fusion::body::{PerSegment, SEGMENT_COUNT};
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// An ENU vector in Unity axes.
pub fn vector(v: Vector3<f32>) -> [f32; 3] {
    [v.x, v.z, v.y]
}

/// A rotation of ENU vectors as the same physical rotation of Unity vectors, as Unity's
/// `Quaternion(x, y, z, w)` component order.
pub fn rotation(q: &UnitQuaternion<f32>) -> [f32; 4] {
    let q = q.quaternion();
    [-q.i, -q.k, -q.j, q.w]
}

/// Unity's `(x, y, z, w)` back to a quaternion acting on Unity vectors (for tests and peers).
pub fn unity_quaternion(xyzw: [f32; 4]) -> UnitQuaternion<f32> {
    UnitQuaternion::new_normalize(Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2]))
}

/// The segment's frame (segment → ENU) in the T-pose facing north: arms out sideways, legs
/// straight down; z (out of the front of the body, fusion::body) north for every segment.
pub fn t_pose(segment: Segment) -> UnitQuaternion<f32> {
    let (e, n, u) = (Vector3::x(), Vector3::y(), Vector3::z());
    // Columns: the segment's x, y, z in ENU (y = z × x).
    let columns = match segment {
        Segment::Torso => [u, e, n],
        Segment::LeftUpperArm | Segment::LeftForearm => [-e, u, n],
        Segment::RightUpperArm | Segment::RightForearm => [e, -u, n],
        Segment::LeftThigh | Segment::LeftShin | Segment::RightThigh | Segment::RightShin => {
            [-u, -e, n]
        }
    };
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &columns,
    )))
}

/// Each segment's bone rotation local to its parent bone, in ENU (convert with [`rotation`]).
/// A segment not yet seen holds its T-pose relative to its parent; a missing torso stands
/// upright facing north.
pub fn local_rotations(
    segments: &PerSegment<Option<UnitQuaternion<f32>>>,
) -> PerSegment<UnitQuaternion<f32>> {
    let mut world = [UnitQuaternion::identity(); SEGMENT_COUNT];
    for s in Segment::ALL {
        let parent = s
            .parent()
            .map_or(UnitQuaternion::identity(), |p| world[p.index()]);
        world[s.index()] = match segments[s.index()] {
            Some(q) => q * t_pose(s).inverse(),
            None => parent,
        };
    }
    let mut local = [UnitQuaternion::identity(); SEGMENT_COUNT];
    for s in Segment::ALL {
        let parent = s
            .parent()
            .map_or(UnitQuaternion::identity(), |p| world[p.index()]);
        local[s.index()] = parent.inverse() * world[s.index()];
    }
    local
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    fn close(a: [f32; 3], b: [f32; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn t_pose_frames_are_right_handed_rotations() {
        for s in Segment::ALL {
            let r = t_pose(s).to_rotation_matrix();
            assert!((r.matrix().determinant() - 1.0).abs() < 1e-5, "{s:?}");
            // Front of the body (segment z) is north for every segment.
            assert!(
                close(vector(t_pose(s) * Vector3::z()), [0.0, 0.0, 1.0]),
                "{s:?}"
            );
        }
    }

    #[test]
    fn rotation_is_the_same_physical_rotation_in_unity_axes() {
        // A few arbitrary rotations and vectors: rotate-then-convert = convert-then-rotate.
        let rotations = [
            UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0),
            UnitQuaternion::from_euler_angles(-2.9, 0.4, -0.7),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2),
        ];
        let vectors = [Vector3::new(1.0, 2.0, 3.0), Vector3::new(-0.5, 0.1, 0.9)];
        for q in &rotations {
            let u = unity_quaternion(rotation(q));
            for v in &vectors {
                let want = vector(q * v);
                let got = u * Vector3::from(vector(*v));
                assert!(close([got.x, got.y, got.z], want), "{q:?} {v:?}");
            }
        }
    }

    #[test]
    fn a_turn_to_the_left_is_a_negative_unity_yaw() {
        // East → north seen from above (counter-clockwise, +90° about ENU z) is Unity's
        // Quaternion.Euler(0, −90, 0): Unity's positive yaw turns forward (+z) towards right (+x).
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2);
        let [x, y, z, w] = rotation(&q);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(close([x, y, z], [0.0, -h, 0.0]) && (w - h).abs() < 1e-6);
    }

    #[test]
    fn t_pose_is_identity_and_a_raised_left_arm_points_forward_in_unity() {
        let mut segments: PerSegment<Option<UnitQuaternion<f32>>> = [None; SEGMENT_COUNT];
        for s in Segment::ALL {
            segments[s.index()] = Some(t_pose(s));
        }
        for (i, q) in local_rotations(&segments).iter().enumerate() {
            assert!(q.angle() < 1e-5, "segment {i} not identity in the T-pose");
        }
        // Left upper arm swung from pointing west to pointing north (forward), about up.
        let swing = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -FRAC_PI_2);
        segments[Segment::LeftUpperArm.index()] = Some(swing * t_pose(Segment::LeftUpperArm));
        let bent = local_rotations(&segments);
        // The forearm left pointing west is now bent 90° at the elbow.
        let elbow = bent[Segment::LeftForearm.index()].angle();
        assert!((elbow - FRAC_PI_2).abs() < 1e-5, "{elbow}");
        segments[Segment::LeftForearm.index()] = Some(swing * t_pose(Segment::LeftForearm));
        let local = local_rotations(&segments);
        let arm = unity_quaternion(rotation(&local[Segment::LeftUpperArm.index()]));
        // The T-pose left arm runs along Unity −x; now it must run along +z (forward).
        let v = arm * Vector3::new(-1.0, 0.0, 0.0);
        assert!(close([v.x, v.y, v.z], [0.0, 0.0, 1.0]), "{v:?}");
        // Swung with it, the forearm is straight: local identity.
        assert!(local[Segment::LeftForearm.index()].angle() < 1e-5);
    }

    #[test]
    fn a_turned_torso_carries_hanging_limbs() {
        // Whole body turned 90° to face east: hips carry the yaw, children stay local identity.
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -FRAC_PI_2);
        let segments = Segment::ALL.map(|s| Some(turn * t_pose(s)));
        let local = local_rotations(&segments);
        let hips = unity_quaternion(rotation(&local[0]));
        let f = hips * Vector3::z();
        assert!(close([f.x, f.y, f.z], [1.0, 0.0, 0.0]), "faces {f:?}");
        for q in &local[1..] {
            assert!(q.angle() < 1e-5);
        }
    }
}
