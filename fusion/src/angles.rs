//! Heading/pitch/roll ↔ rotations, the compass frames' virtual boards, angle wrapping and the
//! limb vector of thesis sec. 4.7. Conventions: `docs/frames.md`
//! (`R(h, p, r) = Rz(π/2 − h) · Ry(−p) · Rx(r)`, board FLU → ENU).

use core::f32::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use protocol::CompassFrame;

use crate::compass::{frame_to_board, HeadingPitchRoll};

/// Wrap an angle to (−π, π].
#[inline]
pub fn wrap_pi(a: f32) -> f32 {
    if a > -PI && a <= PI {
        return a;
    }
    let w = a - TAU * libm::floorf((a + PI) / TAU);
    // floor puts w in [−π, π); map −π (and rounding spill) into (−π, π].
    if w <= -PI {
        w + TAU
    } else if w > PI {
        w - TAU
    } else {
        w
    }
}

/// Wrap an angle to [0, 2π).
#[inline]
pub fn wrap_2pi(a: f32) -> f32 {
    if (0.0..TAU).contains(&a) {
        return a;
    }
    let w = a - TAU * libm::floorf(a / TAU);
    if !(0.0..TAU).contains(&w) {
        0.0
    } else {
        w
    }
}

/// Bring any (heading, pitch, roll) triple to the canonical ranges of [`HeadingPitchRoll`]:
/// a pitch beyond ±90° (possible after a gyro step) is folded back with heading and roll turned
/// by 180°, which names the same rotation.
#[inline]
pub fn normalise(hpr: HeadingPitchRoll) -> HeadingPitchRoll {
    let HeadingPitchRoll {
        mut heading,
        mut pitch,
        mut roll,
    } = hpr;
    pitch = wrap_pi(pitch);
    if pitch > FRAC_PI_2 {
        pitch = PI - pitch;
        heading += PI;
        roll += PI;
    } else if pitch < -FRAC_PI_2 {
        pitch = -PI - pitch;
        heading += PI;
        roll += PI;
    }
    HeadingPitchRoll {
        heading: wrap_2pi(heading),
        pitch,
        roll: wrap_pi(roll),
    }
}

/// The rotation (virtual) board → ENU named by heading, pitch and roll:
/// `Rz(π/2 − h) · Ry(−p) · Rx(r)`.
pub fn hpr_to_quaternion(hpr: HeadingPitchRoll) -> UnitQuaternion<f32> {
    let z = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2 - hpr.heading);
    let y = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -hpr.pitch);
    let x = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), hpr.roll);
    z * y * x
}

/// Heading, pitch and roll of a rotation board → ENU (inverse of [`hpr_to_quaternion`]).
/// At pitch ±90° (gimbal lock) roll is set to 0 and the whole turn is given to heading.
pub fn quaternion_to_hpr(q: &UnitQuaternion<f32>) -> HeadingPitchRoll {
    rotation_to_hpr(&q.to_rotation_matrix().into_inner())
}

/// As [`quaternion_to_hpr`] for a rotation matrix (columns: board axes in ENU).
pub fn rotation_to_hpr(m: &Matrix3<f32>) -> HeadingPitchRoll {
    // Column 0 is the board x axis in ENU: (sin h·cos p, cos h·cos p, sin p).
    let (r00, r10, r20) = (m[(0, 0)], m[(1, 0)], m[(2, 0)]);
    let horiz = libm::sqrtf(r00 * r00 + r10 * r10);
    let pitch = libm::atan2f(r20, horiz);
    let (heading, roll) = if horiz > 1e-6 {
        // Row 2: (sin p, cos p·sin r, cos p·cos r).
        (libm::atan2f(r00, r10), libm::atan2f(m[(2, 1)], m[(2, 2)]))
    } else {
        // Gimbal lock: with r = 0 the y column is (−cos h, sin h, 0).
        (libm::atan2f(m[(1, 1)], -m[(0, 1)]), 0.0)
    };
    normalise(HeadingPitchRoll {
        heading,
        pitch,
        roll,
    })
}

/// `R_board←virtual` of a compass frame: its columns are the virtual board's forward, left and
/// up axes in board coordinates (`docs/frames.md`, table of compass frames).
pub fn board_from_virtual(frame: CompassFrame) -> Rotation3<f32> {
    let c = |v: [f32; 3]| Vector3::from(frame_to_board(v, frame));
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        c([1.0, 0.0, 0.0]),
        c([0.0, 1.0, 0.0]),
        c([0.0, 0.0, 1.0]),
    ]))
}

/// The board's orientation (board → ENU) from angles reported in `frame`:
/// `R(h, p, r) · R_board←virtual⁻¹`.
pub fn board_orientation(hpr: HeadingPitchRoll, frame: CompassFrame) -> UnitQuaternion<f32> {
    let v = hpr_to_quaternion(hpr);
    match frame {
        CompassFrame::Level => v,
        _ => v * UnitQuaternion::from_rotation_matrix(&board_from_virtual(frame)).inverse(),
    }
}

/// The angles a compass in `frame` would report for a board with orientation `q` (board → ENU).
pub fn angles_in_frame(q: &UnitQuaternion<f32>, frame: CompassFrame) -> HeadingPitchRoll {
    match frame {
        CompassFrame::Level => quaternion_to_hpr(q),
        _ => {
            let m = q.to_rotation_matrix() * board_from_virtual(frame);
            rotation_to_hpr(m.matrix())
        }
    }
}

/// Re-express angles reported in `from` as the angles of frame `to` (same physical board).
pub fn convert_frame(
    hpr: HeadingPitchRoll,
    from: CompassFrame,
    to: CompassFrame,
) -> HeadingPitchRoll {
    if from == to {
        return hpr;
    }
    angles_in_frame(&board_orientation(hpr, from), to)
}

/// Thesis sec. 4.7: the unit vector along the limb (board x) in ENU,
/// `(sin h·cos p, cos h·cos p, sin p)` — roll plays no part. The thesis writes the same vector
/// as (north, east, up) `[cos h·cos p, sin h·cos p, sin p]`.
pub fn limb_vector(heading: f32, pitch: f32) -> [f32; 3] {
    let (sh, ch) = libm::sincosf(heading);
    let (sp, cp) = libm::sincosf(pitch);
    [sh * cp, ch * cp, sp]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hpr(h: f32, p: f32, r: f32) -> HeadingPitchRoll {
        HeadingPitchRoll {
            heading: h.to_radians(),
            pitch: p.to_radians(),
            roll: r.to_radians(),
        }
    }

    fn close(a: HeadingPitchRoll, b: HeadingPitchRoll, tol_deg: f32) -> bool {
        let t = tol_deg.to_radians();
        wrap_pi(a.heading - b.heading).abs() < t
            && (a.pitch - b.pitch).abs() < t
            && wrap_pi(a.roll - b.roll).abs() < t
    }

    #[test]
    fn wraps() {
        assert_eq!(wrap_pi(PI), PI);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-6);
        assert!((wrap_pi(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-5);
        assert!((wrap_2pi(-0.1) - (TAU - 0.1)).abs() < 1e-6);
        assert!(wrap_2pi(TAU) == 0.0);
        assert!(wrap_pi(f32::NAN).is_nan());
    }

    #[test]
    fn quaternion_round_trip_and_limb_vector() {
        for &(h, p, r) in &[
            (0.0, 0.0, 0.0),
            (33.4, -0.3, 2.5),
            (120.0, 45.0, -30.0),
            (250.0, -60.0, 170.0),
            (359.0, 89.0, -179.0),
        ] {
            let a = hpr(h, p, r);
            let q = hpr_to_quaternion(a);
            assert!(close(quaternion_to_hpr(&q), a, 0.02), "{h} {p} {r}");
            let x = q * Vector3::x();
            let l = limb_vector(a.heading, a.pitch);
            for i in 0..3 {
                assert!((x[i] - l[i]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn normalise_folds_pitch() {
        let folded = normalise(hpr(10.0, 100.0, 5.0));
        assert!(close(folded, hpr(190.0, 80.0, -175.0), 1e-3));
        let q1 = hpr_to_quaternion(hpr(10.0, 100.0, 5.0));
        let q2 = hpr_to_quaternion(folded);
        assert!(q1.angle_to(&q2) < 1e-4);
    }

    #[test]
    fn upright_front_of_hanging_arm_is_level() {
        // Board x straight down, face (z) north: the upright-front virtual board is level,
        // heading 0 (docs/frames.md).
        let board = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[-Vector3::z(), -Vector3::x(), Vector3::y()]),
        ));
        let a = angles_in_frame(&board, CompassFrame::UprightFront);
        assert!(close(a, hpr(0.0, 0.0, 0.0), 1e-3), "{a:?}");
        let back = board_orientation(a, CompassFrame::UprightFront);
        assert!(back.angle_to(&board) < 1e-4);
        let lvl = convert_frame(a, CompassFrame::UprightFront, CompassFrame::Level);
        assert!((lvl.pitch.to_degrees() + 90.0).abs() < 0.01);
    }
}
