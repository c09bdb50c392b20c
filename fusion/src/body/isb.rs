//! Joint angles in the ISB conventions, from segment orientations (segment frame → ENU).
//!
//! ISB segment axes (Wu et al., *J. Biomech.* 35, 2002, lower limb; 38, 2005, upper limb):
//! X anterior, Y proximal (up the limb when standing), Z to the right. In our segment frames
//! (x along the segment away from its proximal joint, z out of the front, y = z × x; see the
//! module [`crate::body`]) that is, for a limb, X = z, Y = −x, Z = −y; for the torso (the
//! thorax), X = z, Y = x, Z = y. The joint coordinate systems, distal relative to proximal:
//!
//! | joint | sequence | angles (reported sign) |
//! |---|---|---|
//! | hip (thigh in pelvis/torso) | Z-X-Y | flexion (+), adduction (+), internal rotation (+) |
//! | knee (shin in thigh) | Z-X-Y (Grood & Suntay) | flexion (+, ISB's Z-angle negated), adduction (+), internal rotation (+) |
//! | shoulder (humerus in thorax) | Y-X-Y | plane of elevation, elevation (+, ISB's X-angle negated), axial rotation (internal +) |
//! | elbow (forearm in humerus) | Z-X-Y | flexion (+), carrying (adduction +), rotation |
//! | torso | — | inclination: angle of the torso's long axis from the vertical |
//!
//! The ISB frames are right-handed with Z to the right on both sides; for left joints the
//! adduction and rotation angles (and the shoulder's plane of elevation) are negated so that
//! a positive angle means the same anatomical movement on both sides. All angles in radians.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::Segment;

/// Z-X-Y Cardan angles of a hinge-like joint (hip, knee, elbow), rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ZxyAngles {
    /// About the proximal segment's medio-lateral Z axis: flexion positive.
    pub flexion: f32,
    /// About the floating X axis: adduction positive.
    pub adduction: f32,
    /// About the distal segment's long Y axis: internal rotation positive.
    pub rotation: f32,
}

/// Y-X-Y angles of the shoulder (humerus in thorax), rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ShoulderAngles {
    /// Plane of elevation (0: abduction in the frontal plane, 90°: forward flexion).
    pub plane_of_elevation: f32,
    /// Elevation: the angle of the humerus from hanging, 0..π.
    pub elevation: f32,
    /// Axial rotation, internal positive.
    pub axial_rotation: f32,
}

/// The joint angles of the figure; index 0 is left, 1 right.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointAngles {
    /// Shoulders.
    pub shoulders: [ShoulderAngles; 2],
    /// Elbows.
    pub elbows: [ZxyAngles; 2],
    /// Hips.
    pub hips: [ZxyAngles; 2],
    /// Knees.
    pub knees: [ZxyAngles; 2],
    /// The torso's long axis from the vertical, rad.
    pub torso_inclination: f32,
}

/// The ISB frame of a segment as a rotation matrix (columns X, Y, Z in ENU).
fn isb_frame(q: &UnitQuaternion<f32>, torso: bool) -> Matrix3<f32> {
    let r = q.to_rotation_matrix();
    let m = r.matrix();
    let (x, y, z): (Vector3<f32>, Vector3<f32>, Vector3<f32>) =
        (m.column(0).into(), m.column(1).into(), m.column(2).into());
    if torso {
        Matrix3::from_columns(&[z, x, y])
    } else {
        Matrix3::from_columns(&[z, -x, -y])
    }
}

/// Distal relative to proximal, in the ISB frames.
fn relative(
    proximal: &UnitQuaternion<f32>,
    distal: &UnitQuaternion<f32>,
    torso: bool,
) -> Matrix3<f32> {
    isb_frame(proximal, torso).transpose() * isb_frame(distal, false)
}

/// `R = Rz(a)·Rx(b)·Ry(g)` → (a, b, g).
fn zxy(r: &Matrix3<f32>) -> (f32, f32, f32) {
    let b = libm::asinf(r[(2, 1)].clamp(-1.0, 1.0));
    let g = libm::atan2f(-r[(2, 0)], r[(2, 2)]);
    let a = libm::atan2f(-r[(0, 1)], r[(1, 1)]);
    (a, b, g)
}

/// `R = Ry(a)·Rx(b)·Ry(g)` → (a, b, g), b in [0, π].
fn yxy(r: &Matrix3<f32>) -> (f32, f32, f32) {
    let b = libm::acosf(r[(1, 1)].clamp(-1.0, 1.0));
    if libm::sinf(b) < 1e-3 {
        // Arm hanging (or straight up): only a + g is defined — Y-X-Y's gimbal lock, which
        // makes the plane and the axial rotation ill-conditioned at small elevations
        // (Wu et al. 2005 discuss it); the plane is put at 0.
        return (0.0, b, libm::atan2f(r[(0, 2)], r[(0, 0)]));
    }
    let a = libm::atan2f(r[(0, 1)], r[(2, 1)]);
    let g = libm::atan2f(r[(1, 0)], -r[(1, 2)]);
    (a, b, g)
}

/// Hip, knee or elbow angles with the reported signs (module table).
fn hinge(
    proximal: &UnitQuaternion<f32>,
    distal: &UnitQuaternion<f32>,
    torso: bool,
    knee: bool,
    left: bool,
) -> ZxyAngles {
    let (a, b, g) = zxy(&relative(proximal, distal, torso));
    let side = if left { -1.0 } else { 1.0 };
    ZxyAngles {
        flexion: if knee { -a } else { a },
        adduction: side * b,
        rotation: side * g,
    }
}

/// The shoulder's angles (module table).
fn shoulder(
    thorax: &UnitQuaternion<f32>,
    humerus: &UnitQuaternion<f32>,
    left: bool,
) -> ShoulderAngles {
    let (a, b, g) = yxy(&relative(thorax, humerus, true));
    let side = if left { -1.0 } else { 1.0 };
    ShoulderAngles {
        plane_of_elevation: side * a,
        elevation: b,
        axial_rotation: side * g,
    }
}

impl JointAngles {
    /// The angles from the nine segment orientations (segment → ENU, by [`Segment::index`]).
    pub fn from_segments(s: &[UnitQuaternion<f32>; 9]) -> JointAngles {
        let seg = |x: Segment| &s[x.index()];
        let torso = seg(Segment::Torso);
        let up = torso * Vector3::x();
        JointAngles {
            shoulders: [
                shoulder(torso, seg(Segment::LeftUpperArm), true),
                shoulder(torso, seg(Segment::RightUpperArm), false),
            ],
            elbows: [
                hinge(
                    seg(Segment::LeftUpperArm),
                    seg(Segment::LeftForearm),
                    false,
                    false,
                    true,
                ),
                hinge(
                    seg(Segment::RightUpperArm),
                    seg(Segment::RightForearm),
                    false,
                    false,
                    false,
                ),
            ],
            hips: [
                hinge(torso, seg(Segment::LeftThigh), true, false, true),
                hinge(torso, seg(Segment::RightThigh), true, false, false),
            ],
            knees: [
                hinge(
                    seg(Segment::LeftThigh),
                    seg(Segment::LeftShin),
                    false,
                    true,
                    true,
                ),
                hinge(
                    seg(Segment::RightThigh),
                    seg(Segment::RightShin),
                    false,
                    true,
                    false,
                ),
            ],
            torso_inclination: libm::acosf(up.z.clamp(-1.0, 1.0)),
        }
    }

    /// Every angle by name (`left_knee_flexion` …) in a fixed order, for tables and CSV.
    pub fn named(&self) -> [(&'static str, f32); 29] {
        let mut out = [("", 0.0); 29];
        let mut i = 0;
        let mut put = |name: &'static str, v: f32| {
            out[i] = (name, v);
            i += 1;
        };
        for k in 0..2 {
            let sh = &self.shoulders[k];
            let names = if k == 0 {
                [
                    "left_shoulder_plane",
                    "left_shoulder_elevation",
                    "left_shoulder_rotation",
                ]
            } else {
                [
                    "right_shoulder_plane",
                    "right_shoulder_elevation",
                    "right_shoulder_rotation",
                ]
            };
            put(names[0], sh.plane_of_elevation);
            put(names[1], sh.elevation);
            put(names[2], sh.axial_rotation);
        }
        let hinges: [(&[ZxyAngles; 2], [[&'static str; 3]; 2]); 3] = [
            (
                &self.elbows,
                [
                    [
                        "left_elbow_flexion",
                        "left_elbow_carrying",
                        "left_elbow_rotation",
                    ],
                    [
                        "right_elbow_flexion",
                        "right_elbow_carrying",
                        "right_elbow_rotation",
                    ],
                ],
            ),
            (
                &self.hips,
                [
                    [
                        "left_hip_flexion",
                        "left_hip_adduction",
                        "left_hip_rotation",
                    ],
                    [
                        "right_hip_flexion",
                        "right_hip_adduction",
                        "right_hip_rotation",
                    ],
                ],
            ),
            (
                &self.knees,
                [
                    [
                        "left_knee_flexion",
                        "left_knee_adduction",
                        "left_knee_rotation",
                    ],
                    [
                        "right_knee_flexion",
                        "right_knee_adduction",
                        "right_knee_rotation",
                    ],
                ],
            ),
        ];
        for (angles, names) in hinges {
            for k in 0..2 {
                put(names[k][0], angles[k].flexion);
                put(names[k][1], angles[k].adduction);
                put(names[k][2], angles[k].rotation);
            }
        }
        put("torso_inclination", self.torso_inclination);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn frame(x: Vector3<f32>, y: Vector3<f32>, z: Vector3<f32>) -> UnitQuaternion<f32> {
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[x, y, z]),
        ))
    }

    /// Facing north: torso (up, east, north); hanging limbs (down, west, north).
    fn standing() -> [UnitQuaternion<f32>; 9] {
        let torso = frame(Vector3::z(), Vector3::x(), Vector3::y());
        let limb = frame(-Vector3::z(), -Vector3::x(), Vector3::y());
        let mut s = [limb; 9];
        s[0] = torso;
        s
    }

    #[test]
    fn standing_is_zero_and_flexions_have_their_signs() {
        let a = JointAngles::from_segments(&standing());
        for (name, v) in a.named() {
            assert!(v.abs() < 1e-5, "{name} {v}");
        }
        // Flex the right hip 30° (thigh forward: about the limb's y, the wearer's left, by −30°
        // as the skeleton does), bend the right knee 50° (shin back), the left elbow 70°.
        let mut s = standing();
        let f = 30f32.to_radians();
        s[Segment::RightThigh.index()] *= UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -f);
        let k = 50f32.to_radians();
        s[Segment::RightShin.index()] =
            s[Segment::RightThigh.index()] * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), k);
        // Left arm out sideways 40° (about the limb's z, outwards on the left: +), the left
        // elbow bent 70° (forearm forward: about y by −70°, as the skeleton does).
        let ab = 40f32.to_radians();
        s[Segment::LeftUpperArm.index()] *= UnitQuaternion::from_axis_angle(&Vector3::z_axis(), ab);
        let e = 70f32.to_radians();
        s[Segment::LeftForearm.index()] = s[Segment::LeftUpperArm.index()]
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -e);
        let a = JointAngles::from_segments(&s);
        assert!((a.hips[1].flexion - f).abs() < 1e-5, "{:?}", a.hips[1]);
        assert!((a.knees[1].flexion - k).abs() < 1e-5, "{:?}", a.knees[1]);
        assert!(a.knees[1].adduction.abs() < 1e-5 && a.knees[1].rotation.abs() < 1e-5);
        assert!((a.elbows[0].flexion - e).abs() < 1e-4, "{:?}", a.elbows[0]);
        assert!(
            (a.shoulders[0].elevation - ab).abs() < 1e-5,
            "{:?}",
            a.shoulders[0]
        );
        // Abduction in the frontal plane: plane of elevation 0.
        assert!(
            a.shoulders[0].plane_of_elevation.abs() < 1e-4,
            "{:?}",
            a.shoulders[0]
        );
        // The same on the other side reads the same (mirrored signs).
        let mut m = standing();
        m[Segment::LeftThigh.index()] *= UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -f);
        m[Segment::LeftThigh.index()] *= UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2);
        m[Segment::RightThigh.index()] *= UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -f);
        m[Segment::RightThigh.index()] *= UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -0.2);
        let b = JointAngles::from_segments(&m);
        assert!((b.hips[0].flexion - b.hips[1].flexion).abs() < 1e-5);
        assert!(
            (b.hips[0].rotation - b.hips[1].rotation).abs() < 1e-5,
            "{:?}",
            b.hips
        );
        // A forward bend of the torso inclines it.
        let mut t = standing();
        t[0] *= UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -0.3);
        assert!((JointAngles::from_segments(&t).torso_inclination - 0.3).abs() < 1e-5);
    }
}
